// The lightfield emitter (lightfield/src/emitters/lightfield.cpp) in the
// red-ball scenes: a 3x3 capture of the built-in redball-grid rig, built into
// a slab, shown by scene redball-lightfield(-glass). The truths: the captured
// view itself at its own pose; an exact render of the red-ball scene, and
// `lfsim lightfield render`'s novel view, at a pose no view holds; light
// sampling against BSDF sampling of the same emitter; 1/spp variance; the
// fallback exactly where no captured ray lies; one image whatever the thread
// count; the 2016 study's scene spelling.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <memory>

#include "lfsim/core/error.h"
#include "lfsim/lightfield/evaluate.h"
#include "lfsim/lightfield/ray_lookup.h"
#include "lfsim/lightfield/render.h"
#include "lfsim/render/base/sensor.h"
#include "lfsim/render/image_io.h"
#include "lfsim/render/renderer.h"
#include "lfsim/render/scene.h"
#include "run_lfsim.h"
#include "scratch_dir.h"
#include "shared_folder.h"

namespace fs = std::filesystem;

namespace lfsim::test {
namespace {

constexpr int kRes = 96;

void spit(const fs::path& p, const std::string& s) { std::ofstream(p, std::ios::binary) << s; }

struct Rendered {
  render::RenderResult result;
  fs::path png;  // the radiance as the command line writes it (8-bit sRGB)
};

class LightFieldEmitter : public ::testing::Test {
 protected:
  // The 3x3 red-ball capture and its slab, made once for all of the suite's
  // test processes (ctest runs each test in its own) in a shared folder
  // (tests/common/shared_folder.h) that the tests only read; what they
  // write goes to root_.
  static void SetUpTestSuite() {
    scratch_ = std::make_unique<ScratchDir>("lightfield_emitter");
    root_ = scratch_->path();
    const std::vector<std::string> sim_args = {"simulate", "redball-grid", "-D", "side=3", "-D",
                                               "res=" + std::to_string(kRes), "-D", "spp=16", "-q"};
    const std::vector<std::string> build_args = {"lightfield", "build", "ds", "--poses", "truth", "-o", "rb.slab", "-q"};
    std::string key;
    for (const auto& a : sim_args) key += a + " ";
    key += "-o ds; ";
    for (const auto& a : build_args) key += a + " ";
    shared_ = shared_folder("lightfield_emitter", key, [&](const fs::path& d) {
      fs::create_directories(d);
      std::vector<std::string> args = sim_args;
      args.insert(args.end(), {"-o", (d / "ds").string()});
      const LfsimRun sim = run_lfsim(args, d / "logs_sim");
      EXPECT_EQ(sim.exit_code, 0) << sim.err;
      if (sim.exit_code != 0) return false;
      const LfsimRun b = run_lfsim({"lightfield", "build", (d / "ds").string(), "--poses", "truth", "-o",
                                    (d / "rb.slab").string(), "-q"},
                                   d / "logs_build");
      EXPECT_EQ(b.exit_code, 0) << b.err;
      return b.exit_code == 0;
    });
  }
  static void TearDownTestSuite() { scratch_.reset(); }
  static fs::path slab() { return shared_ / "rb.slab"; }

  // Renders `scene` with the defines (slab and res added) and writes the PNG.
  static Rendered render_scene(const std::string& scene, std::map<std::string, std::string> defines,
                               const std::string& tag, int threads = 0) {
    render::SceneOptions so;
    if (scene.rfind("redball-lightfield", 0) == 0) defines.emplace("slab", slab().string());
    defines.emplace("res", std::to_string(kRes));
    so.load.defines = defines;
    const auto s = render::load_scene(scene, so);
    render::RenderOptions ro;
    ro.quiet = true;
    ro.progress = false;
    ro.threads = threads;
    Rendered r{render::render(*s, ro), root_ / (tag + ".png")};
    if (r.result.image.channels.size() == 3) render::write_image(r.png, r.result.image);
    return r;
  }
  static lightfield::Rgb8Image srgb8(const fs::path& png) { return lightfield::read_srgb8(png, "srgb"); }

  static inline std::unique_ptr<ScratchDir> scratch_;
  static inline fs::path root_;    // this process's scratch folder
  static inline fs::path shared_;  // ds/ and rb.slab, shared
};

// What `lfsim lightfield render` makes of the slab through the red-ball
// scene's own camera moved by (dx, dy).
lightfield::Rgb8Image novel_view(const fs::path& slab, double dx, double dy, lightfield::Method m, const fs::path& png) {
  render::SceneOptions so;
  so.load.defines = {{"res", std::to_string(kRes)}, {"dx", std::to_string(dx)}, {"dy", std::to_string(dy)}};
  const auto scene = render::load_scene("redball", so);
  const CameraModel* camera = scene->sensor().camera_model();
  EXPECT_NE(camera, nullptr);
  const lightfield::LightField lf = lightfield::LightField::open(slab);
  lightfield::RenderOptions o;
  o.method = m;
  const lightfield::NovelView v = lightfield::render_view(lf, *camera, scene->sensor().T_world_cam(), o);
  render::ImageBuffer img;
  img.resize(v.width, v.height, {"R", "G", "B"});
  for (std::size_t i = 0; i < v.rgb.size(); ++i) img.data[i] = v.rgb[i];
  render::write_image(png, img);
  return lightfield::read_srgb8(png, "srgb");
}

TEST_F(LightFieldEmitter, AtTheCapturedPositionEveryIntegratorGivesTheCapturedView) {
  // The centre of the 3x3 grid is the scene's camera: view_004.
  const auto captured = srgb8(shared_ / "ds" / "images" / "view_004.png");
  for (const std::string integrator : {"direct", "path", "auto"}) {
    const Rendered r = render_scene("redball-lightfield", {{"integrator", integrator}}, "captured_" + integrator);
    EXPECT_EQ(r.result.nonfinite, 0u);
    EXPECT_GE(lightfield::psnr(srgb8(r.png), captured), 45.0) << integrator;
  }
}

TEST_F(LightFieldEmitter, FromAMovedPositionItMatchesTheNovelViewAgainstTheExactRender) {
  // Midway between four views: no view holds these rays.
  const std::map<std::string, std::string> moved = {{"dx", "0.01"}, {"dy", "0.01"}};
  std::map<std::string, std::string> exact = moved;
  exact["integrator"] = "path";
  exact["spp"] = "64";
  const auto truth = srgb8(render_scene("redball", exact, "exact_moved").png);
  for (const auto m : {lightfield::Method::kQuadrilinear, lightfield::Method::kBlend, lightfield::Method::kRefocus,
                       lightfield::Method::kNearest}) {
    std::map<std::string, std::string> d = moved;
    d["method"] = lightfield::method_name(m);
    const double emitter = lightfield::psnr(srgb8(render_scene("redball-lightfield", d, "moved").png), truth);
    const double view =
        lightfield::psnr(novel_view(slab(), 0.01, 0.01, m, root_ / "novel.png"), truth);
    EXPECT_NEAR(emitter, view, 0.5) << lightfield::method_name(m);
    EXPECT_GT(view, 15.0) << lightfield::method_name(m);  // a real image, not a blank one
  }
}

TEST_F(LightFieldEmitter, SeenInAMirrorItGivesTheCapturedViewFlipped) {
  // A mirror in the plane z = 1.8 facing -z, and a camera at (0, 1, 1.4)
  // looking +z into it: its mirror image is the capture's centre camera at
  // (0, 1, 2.2) looking -z, so the reflected rays are that view's rays and
  // the image is that view left-right flipped.
  spit(root_ / "mirror.xml", R"(<scene version="3.0.0">
  <integrator type="path"/>
  <sensor type="perspective">
    <float name="fov" value="50"/>
    <transform name="to_world"><lookat origin="0, 1, 1.4" target="0, 1, 3" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="16"/></sampler>
    <film type="hdrfilm"><integer name="width" value=")" + std::to_string(kRes) + R"("/><integer name="height" value=")" +
                                   std::to_string(kRes) + R"("/>
      <rfilter type="gaussian"><float name="stddev" value="0.01"/></rfilter></film>
  </sensor>
  <shape type="rectangle">
    <transform name="to_world"><rotate y="1" angle="180"/><translate y="1" z="1.8"/></transform>
    <bsdf type="conductor"/>
  </shape>
  <shape type="rectangle">
    <transform name="to_world"><scale value="0.7"/><translate y="1" z="1.2"/></transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>
    <emitter type="lightfield"><string name="filename" value=")" + slab().string() + R"("/></emitter>
  </shape>
</scene>
)");
  render::RenderOptions ro;
  ro.quiet = true;
  ro.progress = false;
  const auto r = render::render(*render::load_scene((root_ / "mirror.xml").string()), ro);
  render::write_image(root_ / "mirror.png", r.image);
  lightfield::Rgb8Image flipped = srgb8(shared_ / "ds" / "images" / "view_004.png");
  const lightfield::Rgb8Image orig = flipped;
  for (int y = 0; y < flipped.height; ++y)
    for (int x = 0; x < flipped.width; ++x)
      for (int c = 0; c < 3; ++c)
        flipped.rgb[(std::size_t(y) * flipped.width + x) * 3 + c] =
            orig.rgb[(std::size_t(y) * orig.width + (orig.width - 1 - x)) * 3 + c];
  EXPECT_GE(lightfield::psnr(srgb8(root_ / "mirror.png"), flipped), 45.0);
  EXPECT_LT(lightfield::psnr(srgb8(root_ / "mirror.png"), orig), 30.0);  // the flip is real
}

TEST_F(LightFieldEmitter, TheSameImageWhateverTheThreadCount) {
  const Rendered one = render_scene("redball-lightfield-glass", {{"integrator", "path"}}, "t1", 1);
  const Rendered two = render_scene("redball-lightfield-glass", {{"integrator", "path"}}, "t2", 2);
  EXPECT_EQ(one.result.image.data, two.result.image.data);
}

TEST_F(LightFieldEmitter, TheGlassBallSceneIsFiniteAndItsNoiseFallsAsOneOverRootSpp) {
  // Per-pixel variance from two seeds: E[(a - b)^2] / 2 = var / spp.
  std::vector<double> var;
  for (const int spp : {4, 16, 64}) {
    const auto a = render_scene("redball-lightfield-glass", {{"spp", std::to_string(spp)}}, "g_a").result;
    render::SceneOptions so;
    so.load.defines = {{"slab", slab().string()}, {"res", std::to_string(kRes)}, {"spp", std::to_string(spp)}};
    so.seed_override = 7;
    const auto s = render::load_scene("redball-lightfield-glass", so);
    render::RenderOptions ro;
    ro.quiet = true;
    ro.progress = false;
    const auto b = render::render(*s, ro);
    ASSERT_EQ(a.image.data.size(), b.image.data.size());
    EXPECT_EQ(a.nonfinite + b.nonfinite, 0u);
    double sum = 0;
    for (std::size_t i = 0; i < a.image.data.size(); ++i) {
      ASSERT_TRUE(std::isfinite(a.image.data[i]) && std::isfinite(b.image.data[i]));
      sum += 0.5 * (a.image.data[i] - b.image.data[i]) * (a.image.data[i] - b.image.data[i]);
    }
    var.push_back(sum / a.image.data.size());
  }
  ASSERT_GT(var[0], 0.0);
  // Four times the samples: at most a quarter of the variance (1/sqrt(spp)
  // noise, within the estimate's scatter). The sampler is a scrambled Sobol
  // sequence, which does better where the integrand is smooth (measured
  // about 10x and 8x here); a plateau (bias, a stuck firefly) would stay
  // near 1, and nothing converges faster than 1/spp^2 per pixel.
  EXPECT_GE(var[0] / var[1], 3.0);
  EXPECT_GE(var[1] / var[2], 3.0);
  EXPECT_LE(var[0] / var[1], 16.0);
  EXPECT_LE(var[1] / var[2], 16.0);
}

// direct follows the glass ball's refraction as a specular chain, so all
// three integrators render it (auto by its pilot).
TEST_F(LightFieldEmitter, TheGlassBallSceneRendersWithPathAutoAndDirect) {
  for (const std::string integrator : {"path", "auto", "direct"}) {
    const Rendered r = render_scene("redball-lightfield-glass", {{"integrator", integrator}}, "glass_" + integrator);
    double mean = 0;
    for (double v : r.result.image.data) mean += v;
    EXPECT_GT(mean / r.result.image.data.size(), 0.05) << integrator;  // not black
    if (integrator != "auto") {
      EXPECT_EQ(r.result.integrator, integrator);
    }
  }
}

TEST_F(LightFieldEmitter, AovCoverageIsOneOnTheCoveredScreenAndZeroOutsideTheCapture) {
  const auto covered = render_scene("redball-lightfield", {{"integrator", "aov"}}, "aov_c").result.image;
  const int c = covered.channel("emitter.coverage");
  ASSERT_GE(c, 0);
  int ones = 0;
  for (int y = 0; y < kRes; ++y)
    for (int x = 0; x < kRes; ++x) ones += covered.at(c, x, y) == 1;
  EXPECT_GT(ones, kRes * kRes * 9 / 10);
  // 0.15 m sideways (the grid spans 0.04 m): the screen still fills the
  // view, no captured ray is near.
  const auto away = render_scene("redball-lightfield", {{"integrator", "aov"}, {"dx", "0.15"}}, "aov_a").result.image;
  for (int y = 0; y < kRes; ++y)
    for (int x = 0; x < kRes; ++x) ASSERT_EQ(away.at(c, x, y), 0) << x << "," << y;
}

// A scene of our own around the slab: the screen of redball-lightfield.xml,
// with `emitter_params` in its emitter, and optionally a floor it lights.
std::string screen_scene(const fs::path& slab, const std::string& emitter_params, bool floor,
                         const std::string& integrator = "<integrator type=\"path\"/>", double dx = 0) {
  return R"(<scene version="3.0.0">
  )" + integrator + R"(
  <sensor type="perspective">
    <float name="fov" value="50"/>
    <transform name="to_world"><lookat origin=")" + std::to_string(dx) + (floor ? R"(, 1.6, 2.6" target="0, 0.5, 1.2")" : R"(, 1, 2.2" target=")" + std::to_string(dx) + R"(, 1, 0")") + R"( up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="64"/></sampler>
    <film type="hdrfilm"><integer name="width" value="48"/><integer name="height" value="48"/><rfilter type="box"/></film>
  </sensor>
  <shape type="rectangle" id="screen">
    <transform name="to_world"><scale value="0.7"/><translate y="1" z="1.2"/></transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>
    <emitter type="lightfield"><string name="filename" value=")" + slab.string() + R"("/>)" + emitter_params + R"(</emitter>
  </shape>)" + (floor ? R"(
  <shape type="rectangle" id="floor">
    <transform name="to_world"><scale value="1"/><rotate x="1" angle="-90"/><scale value="0.8"/><translate y="0.5" z="2.0"/></transform>
  </shape>)" : "") + "\n</scene>\n";
}

TEST_F(LightFieldEmitter, RaysOutsideTheCaptureGetTheFallbackExactlyAndAreCounted) {
  spit(root_ / "fallback.xml", screen_scene(slab(), R"(<rgb name="fallback" value="0.25, 0.5, 0.125"/>)", false, "<integrator type=\"path\"/>", 0.15));
  render::RenderOptions ro;
  ro.quiet = true;
  ro.progress = false;
  const auto r = render::render(*render::load_scene((root_ / "fallback.xml").string()), ro);
  for (int y = 0; y < r.image.height; ++y)
    for (int x = 0; x < r.image.width; ++x) {
      ASSERT_DOUBLE_EQ(r.image.at(0, x, y), 0.25);
      ASSERT_DOUBLE_EQ(r.image.at(1, x, y), 0.5);
      ASSERT_DOUBLE_EQ(r.image.at(2, x, y), 0.125);
    }
  ASSERT_EQ(r.notes.size(), 1u);
  EXPECT_NE(r.notes[0].find("rb.slab"), std::string::npos) << r.notes[0];
  EXPECT_NE(r.notes[0].find("fallback radiance"), std::string::npos) << r.notes[0];
  // The capture position's rays are all covered: nothing to report.
  spit(root_ / "covered.xml", screen_scene(slab(), "", false));
  EXPECT_TRUE(render::render(*render::load_scene((root_ / "covered.xml").string()), ro).notes.empty());
}

TEST_F(LightFieldEmitter, LightSamplingAgreesWithBsdfSamplingOnAPatchItLights) {
  // direct with light samples only and with BSDF samples only: two
  // estimators of the same light, one through sample() and the pdf, one
  // through eval_surface() of the rays that happen to hit the screen. The
  // patch lies at the capture's camera plane, inside the grid, facing the
  // screen: nearly half the lines from it to the screen are captured rays,
  // so both estimators see the slab's radiance as well as its fallback.
  const std::string params = R"(<rgb name="fallback" value="0.3"/>)";
  double mean[2] = {0, 0};
  for (int k = 0; k < 2; ++k) {
    const std::string xml = std::string(R"(<scene version="3.0.0">
  <integrator type="direct"><integer name="emitter_samples" value=")") + (k == 0 ? "1" : "0") +
                            R"("/><integer name="bsdf_samples" value=")" + (k == 0 ? "0" : "1") + R"("/></integrator>
  <sensor type="perspective">
    <float name="fov" value="8"/>
    <transform name="to_world"><lookat origin="0, 1, 2.0" target="0, 1, 3" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="256"/></sampler>
    <film type="hdrfilm"><integer name="width" value="32"/><integer name="height" value="32"/><rfilter type="box"/></film>
  </sensor>
  <shape type="rectangle" id="screen">
    <transform name="to_world"><scale value="0.7"/><translate y="1" z="1.2"/></transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>
    <emitter type="lightfield"><string name="filename" value=")" + slab().string() + R"("/>)" + params + R"(</emitter>
  </shape>
  <shape type="rectangle" id="patch">
    <transform name="to_world"><scale value="0.015"/><rotate y="1" angle="180"/><translate y="1" z="2.19"/></transform>
  </shape>
</scene>
)";
    spit(root_ / "patch.xml", xml);
    render::RenderOptions ro;
    ro.quiet = true;
    ro.progress = false;
    const auto r = render::render(*render::load_scene((root_ / "patch.xml").string()), ro);
    double sum = 0;
    for (double v : r.image.data) sum += v;
    mean[k] = sum / r.image.data.size();
    if (k == 0) {
      // The light samples' share outside the capture, from the render's note.
      double share = 0;
      if (!r.notes.empty()) {
        const std::string& note = r.notes[0];
        const std::size_t at = note.find("light samples toward shading points (");
        ASSERT_NE(at, std::string::npos) << note;
        share = std::stod(note.substr(at + std::string("light samples toward shading points (").size()));
      }
      EXPECT_LT(share, 75.0) << "a good part of the light samples must be captured rays";  // measured: 55 % outside
    }
  }
  ASSERT_GT(mean[0], 0.005);
  EXPECT_NEAR(mean[1] / mean[0], 1.0, 0.03) << mean[0] << " " << mean[1];
}

TEST_F(LightFieldEmitter, TheStudysSceneLoadsWithADatasetFolderOrASlabNamedFromTheRoot) {
  // The 2016 study's spelling: version 0.5.0, toWorld, the light field named
  // "/Lightfield" (a folder beside the scene in its set-up).
  const std::string scene = R"(<scene version="0.5.0">
  <integrator type="path"/>
  <sensor type="perspective">
    <float name="fov" value="50"/>
    <transform name="toWorld"><lookat origin="0, 1, 2.2" target="0, 1, 0" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sampleCount" value="4"/></sampler>
    <film type="hdrfilm"><integer name="width" value="48"/><integer name="height" value="48"/></film>
  </sensor>
  <shape type="rectangle">
    <transform name="toWorld"><scale value="0.7"/><translate y="1" z="1.2"/></transform>
    <emitter type="lightfield"><string name="filename" value="/Lightfield"/></emitter>
  </shape>
</scene>
)";
  render::RenderOptions ro;
  ro.quiet = true;
  ro.progress = false;
  double means[2];
  for (int k = 0; k < 2; ++k) {
    const fs::path dir = root_ / (k == 0 ? "study_folder" : "study_slab");
    fs::create_directories(dir);
    if (k == 0) fs::copy(shared_ / "ds", dir / "Lightfield", fs::copy_options::recursive);
    else fs::copy_file(slab(), dir / "Lightfield");
    spit(dir / "scene.xml", scene);
    const auto r = render::render(*render::load_scene((dir / "scene.xml").string()), ro);
    double sum = 0;
    for (double v : r.image.data) sum += v;
    means[k] = sum / r.image.data.size();
    EXPECT_GT(means[k], 0.05) << dir;
  }
  // The folder is built with the same truth poses and focal sweep as the slab.
  EXPECT_NEAR(means[0], means[1], 1e-6 * means[1]);
}

TEST_F(LightFieldEmitter, BadParametersAreRefusedAtTheirLine) {
  struct Case {
    std::string params, expect;
  };
  const std::vector<Case> cases = {
      {R"(<string name="method" value="depth"/>)", "depth estimates a depth map"},
      {R"(<string name="method" value="bicubic"/>)", "expected nearest, nearest-kdtree"},
      {R"(<string name="fallback" value="black"/>)", "or the string nearest"},
      {R"(<float name="scale" value="-1"/>)", "scale must be finite and non-negative"},
      {R"(<float name="focal_depth" value="0"/>)", "focal_depth must be a positive depth"},
      {R"(<float name="aperture" value="0.1"/>)", "aperture"},
  };
  for (const Case& c : cases) {
    spit(root_ / "bad.xml", screen_scene(slab(), c.params, false));
    try {
      render::load_scene((root_ / "bad.xml").string());
      ADD_FAILURE() << c.params << " was accepted";
    } catch (const InputError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(c.expect), std::string::npos) << what;
      EXPECT_NE(what.find("bad.xml:"), std::string::npos) << what;  // file and line
    }
  }
  // A folder whose dataset.json is broken: the message names that file.
  fs::create_directories(root_ / "broken");
  spit(root_ / "broken" / "dataset.json", "{\n  \"format\": ");
  spit(root_ / "broken.xml", screen_scene(root_ / "broken", "", false));
  try {
    render::load_scene((root_ / "broken.xml").string());
    ADD_FAILURE() << "a broken dataset folder was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("dataset.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("broken.xml:"), std::string::npos) << e.what();
  }
  // Not a slab: the file is named with what was expected; exit 2 from the command line.
  spit(root_ / "not.slab", "hello");
  spit(root_ / "notslab.xml", screen_scene(root_ / "not.slab", "", false));
  const LfsimRun r = run_lfsim({"render", (root_ / "notslab.xml").string(), "-o", (root_ / "x.png").string()}, root_ / "logs_bad");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("not.slab"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(root_ / "x.png"));
}

TEST_F(LightFieldEmitter, ListedAmongThePlugins) {
  const LfsimRun r = run_lfsim({"render", "--list-plugins"}, root_ / "logs_list");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_NE(r.out.find("lightfield  (emitter, nested in a shape)"), std::string::npos);
}

// RayLookup against render_view: the same colour and coverage pixel for
// pixel through a distorted camera (render_view's general path), for every
// method RayLookup serves.
TEST_F(LightFieldEmitter, RayLookupGivesTheNovelViewsPixels) {
  auto lf = std::make_shared<const lightfield::LightField>(lightfield::LightField::open(slab()));
  CameraModel cam = lf->header().views[4].camera;
  cam.dist[0] = -0.05;  // distorted: render_view takes its per-pixel path
  Rigid3 T = lf->header().views[4].T_world_cam;
  T.translation() += Vec3(0.007, -0.004, 0);
  for (const auto m : {lightfield::Method::kNearest, lightfield::Method::kQuadrilinear, lightfield::Method::kRefocus,
                       lightfield::Method::kBlend, lightfield::Method::kNearestKdtree}) {
    lightfield::RenderOptions o;
    o.method = m;
    const lightfield::NovelView v = lightfield::render_view(*lf, cam, T, o);
    lightfield::RayOptions ro;
    ro.method = m;
    const lightfield::RayLookup lookup(lf, ro);
    int differ = 0;
    for (int y = 0; y < cam.height; ++y)
      for (int x = 0; x < cam.width; ++x) {
        const auto d = cam.unproject(Vec2(x, y));
        if (!d) continue;
        float rgb[3];
        const bool covered = lookup.radiance(T.translation(), T.linear() * *d, rgb);
        const std::size_t i = std::size_t(y) * cam.width + x;
        EXPECT_EQ(covered, v.coverage[i] == 255) << x << "," << y;
        for (int k = 0; k < 3; ++k) differ += std::abs(rgb[k] - v.rgb[i * 3 + k]) > 1e-5f;
      }
    // Rounding of the ray's direction may tip a few nearest choices.
    EXPECT_LE(differ, cam.width * cam.height / 200) << lightfield::method_name(m);
  }
}

}  // namespace
}  // namespace lfsim::test
