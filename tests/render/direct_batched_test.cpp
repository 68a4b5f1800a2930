// The direct integrator on the batched core (render/src/path_wavefront.h):
// byte-identical output across threads and tile sizes, the scalar direct
// integrator's image up to float rounding (both draw the same random numbers
// in the same dimension order), a bounded difference between Highway's SIMD
// targets, and a tag seen in a mirror that agrees with the scalar loop to
// float rounding in every pixel (pixel footprints reflected exactly: without
// them the tag's edges would be point-sampled and differ by far more).
#include <gtest/gtest.h>

#include <hwy/targets.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>

#include "lfsim/render/integrators.h"
#include "lfsim/render/renderer.h"
#include "lfsim/render/scene.h"
#include "lfsim/scenes/loader.h"

namespace lfsim::render {
namespace {

const std::string kWall = "<bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"0.7, 0.6, 0.5\"/></bsdf>";

std::string sensor_xml(const std::string& lookat, double fov, int w, int h, int spp, int seed) {
  return "<sensor type=\"perspective\"><float name=\"fov\" value=\"" + std::to_string(fov) +
         "\"/><transform name=\"to_world\">" + lookat +
         "</transform><sampler type=\"independent\"><integer name=\"sample_count\" value=\"" + std::to_string(spp) +
         "\"/><integer name=\"seed\" value=\"" + std::to_string(seed) + "\"/></sampler><film type=\"hdrfilm\">"
         "<integer name=\"width\" value=\"" + std::to_string(w) + "\"/><integer name=\"height\" value=\"" +
         std::to_string(h) + "\"/><string name=\"pixel_format\" value=\"rgba\"/><rfilter type=\"box\"/></film></sensor>";
}

// A room of constant diffuse walls (the kernels' surfaces), a mirror on the
// left wall that shows the AprilTag and the room, a thin glass pane and a
// smooth glass block (dielectrics: followed per path), a two-sided board
// (the scalar vertex), a ceiling panel and a point light. No right or front
// wall: some camera rays miss (the alpha channel).
std::string room_xml(int spp, int seed) {
  return "<scene version=\"3.0.0\">" +
         sensor_xml("<lookat origin=\"0.3, 0, 2.5\" target=\"-0.2, 0, 0\" up=\"0, 1, 0\"/>", 60, 40, 30, spp, seed) +
         "<shape type=\"rectangle\"><transform name=\"to_world\"><rotate x=\"1\" angle=\"-90\"/><translate y=\"-1\"/></transform>" + kWall + "</shape>"
         "<shape type=\"rectangle\"><transform name=\"to_world\"><rotate x=\"1\" angle=\"90\"/><translate y=\"1\"/></transform>" + kWall + "</shape>"
         "<shape type=\"rectangle\"><transform name=\"to_world\"><translate z=\"-1\"/></transform>" + kWall + "</shape>"
         "<shape type=\"rectangle\"><transform name=\"to_world\"><scale value=\"0.8\"/><rotate y=\"1\" angle=\"90\"/>"
         "<translate x=\"-0.99\"/></transform><bsdf type=\"conductor\"><float name=\"specular_reflectance\" "
         "value=\"0.85\"/></bsdf></shape>"
         "<shape type=\"rectangle\"><transform name=\"to_world\"><rotate y=\"1\" angle=\"90\"/><translate x=\"-1\"/></transform>"
         "<bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"0.6, 0.1, 0.1\"/></bsdf></shape>"
         "<shape type=\"cube\"><transform name=\"to_world\"><scale value=\"0.2\"/><rotate y=\"1\" angle=\"20\"/>"
         "<translate x=\"0.5\" y=\"-0.8\" z=\"-0.2\"/></transform><bsdf type=\"dielectric\"/></shape>"
         "<shape type=\"rectangle\"><transform name=\"to_world\"><scale value=\"0.25\"/><rotate y=\"1\" angle=\"-30\"/>"
         "<translate x=\"0.1\" y=\"-0.6\" z=\"0.3\"/></transform><bsdf type=\"thindielectric\"/></shape>"
         "<shape type=\"rectangle\"><transform name=\"to_world\"><scale value=\"0.3\"/><rotate y=\"1\" angle=\"-40\"/>"
         "<translate x=\"0.4\" y=\"0.3\" z=\"-0.5\"/></transform><bsdf type=\"twosided\"><bsdf type=\"diffuse\">"
         "<rgb name=\"reflectance\" value=\"0.5\"/></bsdf></bsdf></shape>"
         "<shape type=\"apriltag\"><integer name=\"id\" value=\"3\"/><float name=\"size\" value=\"0.5\"/>"
         "<transform name=\"to_world\"><lookat origin=\"0.3, -0.2, -0.999\" target=\"0.3, -0.2, -2\" up=\"0, -1, 0\"/></transform></shape>"
         "<shape type=\"rectangle\"><transform name=\"to_world\"><scale value=\"0.3\"/><rotate x=\"1\" angle=\"90\"/>"
         "<translate y=\"0.99\"/></transform><bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"0.8\"/></bsdf>"
         "<emitter type=\"area\"><rgb name=\"radiance\" value=\"9, 8, 7\"/></emitter></shape>"
         "<emitter type=\"point\"><point name=\"position\" x=\"0.6\" y=\"0.5\" z=\"0.5\"/>"
         "<rgb name=\"intensity\" value=\"0.4, 0.5, 0.6\"/></emitter>"
         "</scene>";
}

// The camera at the origin looks along +z into a mirror (z = 2) that fills
// its view; the mirror shows an AprilTag behind the camera (z = -0.5, facing
// the mirror) that fills the mirrored view, lit by a point light between
// camera and mirror. Every pixel is a tag seen through the mirror.
std::string mirrored_tag_xml(int spp) {
  return "<scene version=\"3.0.0\">" +
         sensor_xml("<lookat origin=\"0, 0, 0\" target=\"0, 0, 1\" up=\"0, 1, 0\"/>", 20, 48, 36, spp, 7) +
         "<shape type=\"rectangle\"><transform name=\"to_world\"><scale value=\"2\"/><rotate y=\"1\" angle=\"180\"/>"
         "<translate z=\"2\"/></transform><bsdf type=\"conductor\"><float name=\"specular_reflectance\" "
         "value=\"0.8\"/></bsdf></shape>"
         "<shape type=\"apriltag\"><integer name=\"id\" value=\"5\"/><float name=\"size\" value=\"1.2\"/>"
         "<transform name=\"to_world\"><lookat origin=\"0.05, -0.03, -0.5\" target=\"0.05, -0.03, -1.5\" up=\"0, -1, 0\"/>"
         "</transform></shape>"
         "<emitter type=\"point\"><point name=\"position\" x=\"0\" y=\"0.3\" z=\"1\"/>"
         "<rgb name=\"intensity\" value=\"2\"/></emitter>"
         "</scene>";
}

std::unique_ptr<Scene> make_scene(const std::string& xml) {
  const scenes::NodePtr root = scenes::load_scene_string(xml, std::filesystem::temp_directory_path());
  return build_scene(*root, SceneOptions{});
}

RenderOptions options(int threads, int tile_size) {
  RenderOptions o;
  o.threads = threads;
  o.tile_size = tile_size;
  o.progress = false;
  o.quiet = true;
  return o;
}

ImageBuffer render_direct(const Scene& scene, bool batched, int threads = 2, int tile = 32, DirectParams p = {}) {
  p.batched = batched;
  return render_with(scene, *make_direct(p), options(threads, tile)).image;
}

bool identical(const ImageBuffer& a, const ImageBuffer& b) {
  return a.data.size() == b.data.size() &&
         std::memcmp(a.data.data(), b.data.data(), a.data.size() * sizeof(double)) == 0;
}

struct Difference {
  double mean_a = 0, mean_b = 0;  // image means
  double close = 0;               // fraction of values within rel of each other
  double max_rel = 0;             // largest |a - b| / max(|a|, 1e-3)
};
Difference compare(const ImageBuffer& a, const ImageBuffer& b, double rel) {
  Difference d;
  std::size_t n_close = 0;
  for (std::size_t i = 0; i < a.data.size(); ++i) {
    d.mean_a += a.data[i], d.mean_b += b.data[i];
    const double r = std::abs(a.data[i] - b.data[i]) / std::max(std::abs(a.data[i]), 1e-3);
    n_close += r <= rel;
    d.max_rel = std::max(d.max_rel, r);
  }
  d.mean_a /= a.data.size(), d.mean_b /= b.data.size();
  d.close = double(n_close) / a.data.size();
  return d;
}

TEST(DirectBatched, ServesMirrorsAndGlassWithOneSampleOfEach) {
  auto scene = make_scene(room_xml(4, 1));
  EXPECT_TRUE(direct_is_batched(*scene, DirectParams{}));
  EXPECT_FALSE(path_is_batched(*scene));  // path leaves delta surfaces to its scalar loop
  DirectParams two;
  two.emitter_samples = 2;
  EXPECT_FALSE(direct_is_batched(*scene, two));
}

TEST(DirectBatched, BitIdenticalAcrossThreadsAndTiles) {
  for (int spp : {16, 12}) {  // a power of two (SIMD draws) and not (Kensler's permutation)
    auto scene = make_scene(room_xml(spp, 3));
    const ImageBuffer ref = render_direct(*scene, true, 1, 32);
    for (int threads : {1, 2})
      for (int tile : {32, 7, 1}) {
        EXPECT_TRUE(identical(render_direct(*scene, true, threads, tile), ref))
            << spp << " spp, " << threads << " threads, tile " << tile;
      }
    auto other = make_scene(room_xml(spp, 4));  // the comparison can fail
    EXPECT_FALSE(identical(render_direct(*other, true), ref));
  }
}

TEST(DirectBatched, MatchesTheScalarDirectIntegrator) {
  for (int spp : {16, 12}) {
    auto scene = make_scene(room_xml(spp, 5));
    const std::uint64_t lanes_before = batched_kernel_lanes();
    const ImageBuffer batched = render_direct(*scene, true);
    const std::uint64_t kernel_lanes = batched_kernel_lanes() - lanes_before;
    const ImageBuffer scalar = render_direct(*scene, false);
    EXPECT_EQ(batched_kernel_lanes() - lanes_before, kernel_lanes);  // the scalar loop runs no kernel
    // Most camera paths end on the walls: kernel lanes, at least one per
    // sample on a wall, of 40 x 30 x spp samples.
    EXPECT_GT(kernel_lanes, 40u * 30u * spp / 4) << spp << " spp";
    EXPECT_FALSE(identical(batched, scalar));  // float, not double: not the same bits
    const Difference d = compare(batched, scalar, 1e-4);
    std::printf("[direct batched] %d spp: %llu kernel lanes, image mean %.6f (scalar %.6f), %.1f %% of values "
                "within 1e-4\n",
                spp, static_cast<unsigned long long>(kernel_lanes), d.mean_a, d.mean_b, 100 * d.close);
    // Same random numbers: paths only part where float rounding flips a
    // decision (a shadow ray grazing an edge).
    EXPECT_GT(d.close, 0.95) << spp << " spp";
    EXPECT_NEAR(d.mean_a / d.mean_b, 1.0, 5e-4) << spp << " spp";
  }
}

// hide_emitters (the panel seen directly black, but not in the mirror) and
// max_specular (0: the mirror and glass black; 1: no glass block seen
// through the pane) as the scalar loop has them.
TEST(DirectBatched, MatchesTheScalarDirectIntegratorWithHiddenEmittersAndShortChains) {
  auto scene = make_scene(room_xml(16, 8));
  for (const auto& [hide, max_specular] : {std::pair{true, 8}, std::pair{false, 0}, std::pair{false, 1}}) {
    DirectParams p;
    p.hide_emitters = hide;
    p.max_specular = max_specular;
    const ImageBuffer batched = render_direct(*scene, true, 2, 32, p), scalar = render_direct(*scene, false, 2, 32, p);
    const Difference d = compare(batched, scalar, 1e-4);
    EXPECT_GT(d.close, 0.95) << "hide_emitters " << hide << ", max_specular " << max_specular;
    EXPECT_NEAR(d.mean_a / d.mean_b, 1.0, 5e-4) << "hide_emitters " << hide << ", max_specular " << max_specular;
  }
  // The comparisons can tell the settings apart: without chains the mirror
  // and glass render black.
  DirectParams none;
  none.max_specular = 0;
  const Difference chains = compare(render_direct(*scene, true), render_direct(*scene, true, 2, 32, none), 1e-4);
  EXPECT_GT(chains.mean_a, 1.05 * chains.mean_b);
}

// The tag seen in the mirror: shaded by the scalar vertex on the chain's
// double-precision ray with its reflected footprint, so every pixel is the
// scalar loop's up to the float the core keeps a path's radiance in.
TEST(DirectBatched, TagSeenInAMirrorMatchesTheScalarLoopInEveryPixel) {
  auto scene = make_scene(mirrored_tag_xml(8));
  ASSERT_TRUE(direct_is_batched(*scene, DirectParams{}));
  const ImageBuffer batched = render_direct(*scene, true), scalar = render_direct(*scene, false);
  const Difference d = compare(batched, scalar, 1e-6);
  std::printf("[direct batched] mirrored tag: image mean %.6f (scalar %.6f), largest relative difference %.2g\n",
              d.mean_a, d.mean_b, d.max_rel);
  EXPECT_LT(d.max_rel, 1e-6);
  // The tag's black and white both fill part of the view (the comparison
  // covers edges, where footprints matter).
  double lo = 1e9, hi = 0;
  for (int y = 0; y < 36; ++y)
    for (int x = 0; x < 48; ++x) lo = std::min(lo, batched.at(1, x, y)), hi = std::max(hi, batched.at(1, x, y));
  EXPECT_LT(lo, 0.2 * hi);
}

TEST(DirectBatched, HighwayTargetsAgree) {
  auto scene = make_scene(room_xml(16, 6));
  const std::vector<std::int64_t> targets = hwy::SupportedAndGeneratedTargets();
  ASSERT_GE(targets.size(), 2u);  // x86-64: at least SSE4 (or SSSE3) and the scalar fallback
  hwy::SetSupportedTargetsForTest(targets.back());  // the narrowest vectors
  const ImageBuffer base = render_direct(*scene, true);
  for (const std::int64_t target : targets) {
    hwy::SetSupportedTargetsForTest(target);
    const ImageBuffer img = render_direct(*scene, true);
    const Difference d = compare(img, base, 1e-4);
    std::printf("[direct batched] %-8s against %-8s: image mean %.6f vs %.6f, %.1f %% of values within 1e-4\n",
                hwy::TargetName(target), hwy::TargetName(targets.back()), d.mean_a, d.mean_b, 100 * d.close);
    EXPECT_GT(d.close, 0.95) << hwy::TargetName(target);
    EXPECT_NEAR(d.mean_a / d.mean_b, 1.0, 5e-4) << hwy::TargetName(target);
  }
  hwy::SetSupportedTargetsForTest(0);
}

}  // namespace
}  // namespace lfsim::render
