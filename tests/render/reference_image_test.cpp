// lfsim's path tracer against reference images from an independent renderer,
// Blender Cycles (tests/data/reference/, made by
// scripts/reference/cycles_reference.py), in scenes where the two renderers'
// models coincide exactly: Lambertian, smooth glass and mirror surfaces,
// one-sided area lights, a pinhole camera and a box pixel filter. Both images
// are noisy; the comparison (tests/common/image_compare.h) is a chi-square
// test of block means with both variances, plus a Bonferroni bound on the
// worst block, at a false-alarm probability of 1e-4. On failure the
// difference image and the z map are written (EXR and PNG) and their paths
// printed: to $LFSIM_TEST_OUTPUT_DIR when set, else to the test's temporary
// folder.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>

#include "image_compare.h"
#include "shared_folder.h"
#include "lfsim/render/image_io.h"
#include "lfsim/render/renderer.h"
#include "lfsim/render/scene.h"

namespace lfsim::render {
namespace {

namespace fs = std::filesystem;
using test::BlockComparison;
using test::compare_blocks;
using test::NoisyImage;

const fs::path kReferenceDir = fs::path(LFSIM_TEST_DATA) / "reference";
constexpr int kBlock = 8;         // 8 x 8 px: 256 blocks of a 128 x 128 image
constexpr double kAlpha = 1e-4;   // false-alarm probability of one comparison
constexpr int kParts = 4;         // independently seeded lfsim renders (3 dof per pixel)

fs::path output_dir() {
  const char* env = std::getenv("LFSIM_TEST_OUTPUT_DIR");
  return env && *env ? fs::path(env) : fs::path(testing::TempDir()) / "lfsim_reference_images";
}

struct LfsimRender {
  std::vector<ImageBuffer> parts;
  NoisyImage image;
  double seconds = 0;
  int spp = 0;
};

// kParts renders of spp_per_part samples with seeds 1..kParts.
LfsimRender render_parts(Scene& scene, int spp_per_part) {
  LfsimRender r;
  RenderOptions ro;
  ro.progress = false;
  ro.quiet = true;
  for (int k = 0; k < kParts; ++k) {
    scene.sensor().sampler.sample_count = spp_per_part;
    scene.sensor().sampler.seed = 1 + k;
    RenderResult res = render_with(scene, *scene.integrator, ro);
    EXPECT_EQ(res.integrator, "path");
    EXPECT_EQ(res.nonfinite, 0u) << "NaN or infinite samples";
    r.seconds += res.seconds;
    r.parts.push_back(std::move(res.image));
  }
  r.spp = kParts * spp_per_part;
  r.image = test::noisy_from_parts(r.parts);
  return r;
}

std::unique_ptr<Scene> load_reference_scene(const std::string& scene_name) {
  return load_scene((kReferenceDir / (scene_name + ".xml")).string());
}

// A part as raw float64 samples (exact, unlike an EXR's float32 or half):
// width, height, channel names, then the data.
void write_part(const fs::path& file, const ImageBuffer& im) {
  std::ofstream out(file, std::ios::binary);
  out << im.width << " " << im.height << " " << im.channels.size();
  for (const std::string& c : im.channels) out << " " << c;
  out << "\n";
  out.write(reinterpret_cast<const char*>(im.data.data()), static_cast<std::streamsize>(im.data.size() * sizeof(double)));
}

ImageBuffer read_part(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  int w = 0, h = 0;
  std::size_t nc = 0;
  in >> w >> h >> nc;
  std::vector<std::string> names(nc);
  for (std::string& c : names) in >> c;
  in.get();  // the newline
  ImageBuffer im;
  im.resize(w, h, names);
  in.read(reinterpret_cast<char*>(im.data.data()), static_cast<std::streamsize>(im.data.size() * sizeof(double)));
  EXPECT_TRUE(in.good() && w > 0 && h > 0) << file << ": truncated";
  return im;
}

// Cached per scene for the tests of this file. `shared`: rendered once for
// all of this file's test processes (ctest runs each test in its own) into
// a shared folder (tests/common/shared_folder.h), for scenes that several
// tests compare; every process then reads the same parts.
const LfsimRender& render_lfsim(const std::string& scene_name, int spp_per_part, bool shared = false) {
  static std::map<std::string, std::unique_ptr<LfsimRender>> cache;
  auto& slot = cache[scene_name];
  if (slot) return *slot;
  if (!shared) {
    std::unique_ptr<Scene> scene = load_reference_scene(scene_name);
    slot = std::make_unique<LfsimRender>(render_parts(*scene, spp_per_part));
  } else {
    const std::string key = scene_name + ": " + std::to_string(kParts) + " parts of " + std::to_string(spp_per_part) +
                            " spp, seeds 1..; " + test::shared_folder_detail::file_identity(kReferenceDir / (scene_name + ".xml"));
    const fs::path dir = test::shared_folder("reference_" + scene_name, key, [&](const fs::path& d) {
      std::unique_ptr<Scene> scene = load_reference_scene(scene_name);
      const LfsimRender r = render_parts(*scene, spp_per_part);
      fs::create_directories(d);
      for (int k = 0; k < kParts; ++k) write_part(d / ("part" + std::to_string(k) + ".f64"), r.parts[k]);
      std::ofstream(d / "seconds.txt") << r.seconds;
      return !::testing::Test::HasFailure();  // render_parts checks the integrator and the samples
    });
    slot = std::make_unique<LfsimRender>();
    for (int k = 0; k < kParts; ++k) slot->parts.push_back(read_part(dir / ("part" + std::to_string(k) + ".f64")));
    std::ifstream(dir / "seconds.txt") >> slot->seconds;
    slot->spp = kParts * spp_per_part;
    slot->image = test::noisy_from_parts(slot->parts);
  }
  std::printf("[reference] %s: lfsim path %d spp (%d parts) in %.2f s\n", scene_name.c_str(), slot->spp, kParts,
              slot->seconds);
  return *slot;
}

// Samples per part. The Cornell box is diffuse: 4 x 64 spp (a few seconds
// on 2 cores) give blocks a relative noise of 0.5 %. The spheres' caustics
// need 4 x 512 (fewer leave blocks whose four parts all missed the rare
// caustic paths: lfsim darker there than its own variance estimate admits;
// at 4 x 128, mean z^2 1.35 and max |z| 5.3, at 4 x 512 1.06 to 1.17 and
// 3.7 to 4.3 depending on the seeds, at 8 x 512 1.10 and 3.2).
constexpr int kCboxSpp = 64;
constexpr int kSpheresSpp = 512;

// The stored Cycles reference: mean and per-pixel standard deviation of the
// mean (the script's two halves), squared into a variance.
NoisyImage cycles_reference(const std::string& scene_name) {
  NoisyImage ref;
  ref.mean = read_image(kReferenceDir / (scene_name + "_ref.exr"));
  ref.var = read_image(kReferenceDir / (scene_name + "_std.exr"));
  for (double& v : ref.var.data) v *= v;
  return ref;
}

// Reports the comparison; when it says "different", writes its images.
void report(const BlockComparison& r, const std::string& name) {
  std::printf("[reference] %s: %s\n", name.c_str(), r.summary().c_str());
  if (r.pass()) return;
  for (const fs::path& p : test::write_comparison_images(r, output_dir(), name))
    std::printf("[reference] %s: wrote %s\n", name.c_str(), p.string().c_str());
}

// lfsim's render of a reference scene against its stored Cycles reference:
// both the chi-square and the largest-|z| test must pass.
void expect_matches_cycles(const std::string& scene_name, int spp_per_part, bool shared = false) {
  const LfsimRender& l = render_lfsim(scene_name, spp_per_part, shared);
  const BlockComparison r = compare_blocks(l.image, cycles_reference(scene_name), kBlock, kAlpha);
  report(r, scene_name);
  EXPECT_TRUE(r.chi2_ok()) << scene_name << ": " << r.summary();
  EXPECT_TRUE(r.max_ok()) << scene_name << ": " << r.summary();
}

// --- the statistics themselves, against tabulated values -------------------

TEST(ReferenceImageStatistics, QuantilesMatchTables) {
  // Standard normal (Abramowitz and Stegun, table 26.5).
  EXPECT_NEAR(test::normal_upper_quantile(0.025), 1.959964, 1e-6);
  EXPECT_NEAR(test::normal_upper_quantile(0.5e-4), 3.890592, 1e-6);
  EXPECT_NEAR(test::normal_upper_quantile(1e-6), 4.753424, 1e-6);
  // Chi-square, 100 and 500 degrees of freedom (NIST/SEMATECH handbook 1.3.6.7.4;
  // the cube-root approximation is good to a few 1e-4 relative there).
  EXPECT_NEAR(test::chi2_upper_quantile(100, 0.05), 124.342, 0.05);
  EXPECT_NEAR(test::chi2_upper_quantile(100, 0.95), 77.929, 0.05);
  EXPECT_NEAR(test::chi2_upper_quantile(100, 0.001), 149.449, 0.1);
}

// Gaussian noise of known variance: the comparison accepts two draws of one
// image and rejects a 1 % offset at a noise level that makes it visible.
TEST(ReferenceImageStatistics, AcceptsSameMeanRejectsOffset) {
  const int W = 64, H = 64;
  std::uint64_t state = 12345;
  auto gauss = [&]() {  // Box-Muller on a 64-bit LCG
    auto u = [&]() {
      state = state * 6364136223846793005ull + 1442695040888963407ull;
      return ((state >> 11) + 0.5) / 9007199254740992.0;
    };
    const double a = u(), b = u();
    return std::sqrt(-2 * std::log(a)) * std::cos(2 * kPi * b);
  };
  auto draw = [&](double scale, double sigma) {
    NoisyImage im;
    im.mean.resize(W, H, {"R", "G", "B"});
    im.var.resize(W, H, {"R", "G", "B"});
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x)
        for (int c = 0; c < 3; ++c) {
          const double truth = 0.2 + 0.6 * x / W + 0.1 * c;
          im.mean.at(c, x, y) = scale * truth + sigma * gauss();
          im.var.at(c, x, y) = sigma * sigma;
        }
    return im;
  };
  const NoisyImage a = draw(1.0, 0.02), b = draw(1.0, 0.02), c = draw(1.01, 0.02);
  const BlockComparison same = compare_blocks(a, b, kBlock, kAlpha);
  EXPECT_TRUE(same.pass()) << same.summary();
  EXPECT_EQ(same.n, 3 * 64);
  // 1 % of ~0.55 against sigma 0.02 / 8 per block, both images: z ~ 1.6 a block.
  const BlockComparison off = compare_blocks(c, b, kBlock, kAlpha);
  EXPECT_FALSE(off.chi2_ok()) << off.summary();
}

// --- lfsim against Cycles ---------------------------------------------------

// The built-in Cornell box (scenes/data/cornellbox.xml) at 128 x 128 with a
// box filter: diffuse walls and boxes, one area light, all of its light
// transport (the indirect part is 22 % of the image).
TEST(ReferenceImage, CornellBoxMatchesCycles) { expect_matches_cycles("cbox", kCboxSpp, true); }

// The same room with a smooth glass sphere (IOR 1.5) and a mirror sphere:
// specular chains, reflected and refracted views of the light, caustics.
// About 50 s: label `slow` (LFSIM_TEST_SLOW=1); the default run keeps the
// Cornell box's comparison and the closed-form dielectric and mirror tests.
TEST(ReferenceImageSlow, GlassAndMirrorSpheresMatchCycles) { expect_matches_cycles("cbox_spheres", kSpheresSpp); }

// --- the comparison can fail ------------------------------------------------

// Two independent halves of lfsim's own render must agree: the variance
// estimate and the independence of pixels hold.
TEST(ReferenceImage, LfsimHalvesAgreeWithEachOther) {
  const LfsimRender& l = render_lfsim("cbox", kCboxSpp, true);
  const NoisyImage a = test::noisy_from_parts({l.parts[0], l.parts[1]});
  const NoisyImage b = test::noisy_from_parts({l.parts[2], l.parts[3]});
  const BlockComparison r = compare_blocks(a, b, kBlock, kAlpha);
  report(r, "cbox_lfsim_halves");
  EXPECT_TRUE(r.pass()) << r.summary();
}

// lfsim's render 3 % too bright (as from a light 3 % brighter: the image is
// linear in the emitted radiance) must be rejected, and its images written.
TEST(ReferenceImage, RejectsAnImageThreePercentTooBright) {
  const LfsimRender& l = render_lfsim("cbox", kCboxSpp, true);
  NoisyImage bright = l.image;
  for (double& v : bright.mean.data) v *= 1.03;
  for (double& v : bright.var.data) v *= 1.03 * 1.03;
  for (const char* suffix : {"_diff.exr", "_diff.png", "_z.exr", "_z.png"})  // none left from an earlier run
    fs::remove(output_dir() / (std::string("cbox_3_percent_too_bright") + suffix));
  const BlockComparison r = compare_blocks(bright, cycles_reference("cbox"), kBlock, kAlpha);
  report(r, "cbox_3_percent_too_bright");
  EXPECT_FALSE(r.chi2_ok()) << r.summary();
  EXPECT_NEAR(r.mean_diff_rel, 0.03, 0.005) << r.summary();
  for (const char* suffix : {"_diff.exr", "_diff.png", "_z.exr", "_z.png"})
    EXPECT_TRUE(fs::exists(output_dir() / (std::string("cbox_3_percent_too_bright") + suffix))) << suffix;
}

// The camera half a pixel off (Mitsuba's pixel centres at +0.5 taken for
// OpenCV's at 0, the mistake docs/design.md "Mitsuba sensors" warns about) moves
// every edge of the image and must be rejected.
TEST(ReferenceImage, RejectsACameraHalfAPixelOff) {
  std::unique_ptr<Scene> scene = load_reference_scene("cbox");
  const Sensor& s = scene->sensor();
  ASSERT_NE(s.camera_model(), nullptr);
  CameraModel shifted = *s.camera_model();
  shifted.cx += 0.5;
  auto sensor = std::make_shared<CameraSensor>(shifted, s.T_world_cam());
  sensor->film = s.film;
  sensor->sampler = s.sampler;
  scene->set_sensor(sensor);
  const LfsimRender l = render_parts(*scene, kCboxSpp);
  const BlockComparison r = compare_blocks(l.image, cycles_reference("cbox"), kBlock, kAlpha);
  report(r, "cbox_half_pixel_off");
  EXPECT_FALSE(r.max_ok()) << r.summary();
  EXPECT_FALSE(r.chi2_ok()) << r.summary();
}

// Cycles against a second, independently seeded Cycles reference: the
// check of the test's own null hypothesis after the references are
// regenerated. Give the folder of the second render (same script, other
// --seed) in LFSIM_CYCLES_SECOND_REFERENCE; skipped otherwise.
TEST(ReferenceImage, CyclesAgainstSecondCyclesRender) {
  const char* env = std::getenv("LFSIM_CYCLES_SECOND_REFERENCE");
  if (!env || !*env) GTEST_SKIP() << "LFSIM_CYCLES_SECOND_REFERENCE not set";
  for (const std::string name : {"cbox", "cbox_spheres"}) {
    NoisyImage other;
    other.mean = read_image(fs::path(env) / (name + "_ref.exr"));
    other.var = read_image(fs::path(env) / (name + "_std.exr"));
    for (double& v : other.var.data) v *= v;
    const BlockComparison r = compare_blocks(other, cycles_reference(name), kBlock, kAlpha);
    report(r, name + "_cycles_vs_cycles");
    EXPECT_TRUE(r.pass()) << name << ": " << r.summary();
  }
}

}  // namespace
}  // namespace lfsim::render
