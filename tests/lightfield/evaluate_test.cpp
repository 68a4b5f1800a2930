// Evaluation against the truth: PSNR and SSIM against hand-derived values
// and a direct (window-by-window) SSIM, the held-out list, and `lfsim
// lightfield evaluate` on a small simulated grid (files, JSON, refusals).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <memory>
#include <random>

#include "lfsim/core/error.h"
#include "lfsim/core/json.h"
#include "lfsim/lightfield/evaluate.h"
#include "run_lfsim.h"
#include "scratch_dir.h"
#include "shared_folder.h"

namespace lfsim::lightfield {
namespace {

namespace fs = std::filesystem;

Rgb8Image constant(int w, int h, std::uint8_t v) {
  Rgb8Image im;
  im.width = w;
  im.height = h;
  im.rgb.assign(std::size_t(w) * h * 3, v);
  return im;
}

// Smooth texture plus seeded noise, in [40, 215] so that offsets of up to
// 40 never clip.
Rgb8Image textured(int w, int h, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> noise(-20, 20);
  Rgb8Image im = constant(w, h, 0);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < 3; ++c) {
        const double v = 127 + 60 * std::sin(0.4 * x + c) * std::cos(0.3 * y - c) + noise(rng);
        im.rgb[(std::size_t(y) * w + x) * 3 + c] = static_cast<std::uint8_t>(std::clamp(v, 40.0, 215.0));
      }
  return im;
}

// SSIM computed directly from its definition: for every pixel whose 11x11
// window lies inside the image, the Gaussian-weighted means, variances and
// covariance summed over the window; averaged, then over the channels.
double ssim_direct(const Rgb8Image& a, const Rgb8Image& b) {
  const double C1 = std::pow(0.01 * 255, 2), C2 = std::pow(0.03 * 255, 2);
  double g[11][11], gsum = 0;
  for (int i = 0; i < 11; ++i)
    for (int j = 0; j < 11; ++j) gsum += g[i][j] = std::exp(-((i - 5) * (i - 5) + (j - 5) * (j - 5)) / (2 * 1.5 * 1.5));
  double total = 0;
  for (int c = 0; c < 3; ++c) {
    double sum = 0;
    int count = 0;
    for (int y = 5; y < a.height - 5; ++y)
      for (int x = 5; x < a.width - 5; ++x) {
        double mx = 0, my = 0, sxx = 0, syy = 0, sxy = 0;
        for (int i = 0; i < 11; ++i)
          for (int j = 0; j < 11; ++j) {
            const std::size_t k = (std::size_t(y + i - 5) * a.width + (x + j - 5)) * 3 + c;
            const double w = g[i][j] / gsum, u = a.rgb[k], v = b.rgb[k];
            mx += w * u, my += w * v, sxx += w * u * u, syy += w * v * v, sxy += w * u * v;
          }
        sxx -= mx * mx, syy -= my * my, sxy -= mx * my;
        sum += (2 * mx * my + C1) * (2 * sxy + C2) / ((mx * mx + my * my + C1) * (sxx + syy + C2));
        ++count;
      }
    total += sum / count;
  }
  return total / 3;
}

// ---------------------------------------------------------------- measures

TEST(EvaluatePsnr, HandDerivedValues) {
  const Rgb8Image a = constant(10, 10, 100);
  EXPECT_TRUE(std::isinf(psnr(a, a)) && psnr(a, a) > 0);
  // Every value off by one: MSE 1, PSNR 20 log10(255) = 48.1308 dB.
  EXPECT_NEAR(psnr(a, constant(10, 10, 101)), 48.130803608679, 1e-9);
  // One value of 300 off by 10: MSE 100 / 300, PSNR 10 log10(255^2 * 3).
  Rgb8Image b = a;
  b.rgb[137] = 110;
  EXPECT_NEAR(psnr(a, b), 10 * std::log10(65025.0 * 3), 1e-9);
  EXPECT_NEAR(psnr(a, b), 52.9020, 1e-4);
  // Symmetric.
  EXPECT_EQ(psnr(a, b), psnr(b, a));
  // Black against white: MSE 255^2, 0 dB.
  EXPECT_NEAR(psnr(constant(4, 3, 0), constant(4, 3, 255)), 0.0, 1e-12);
}

TEST(EvaluateSsim, IdenticalImagesAreOne) {
  const Rgb8Image a = textured(40, 30, 1);
  EXPECT_NEAR(ssim(a, a), 1.0, 1e-12);
  const Rgb8Image c = constant(40, 30, 77);
  EXPECT_NEAR(ssim(c, c), 1.0, 1e-12);
}

TEST(EvaluateSsim, ConstantOffsetOfConstantImagesIsTheClosedForm) {
  // Constant x = a, y = a + c: variances and covariance vanish, so SSIM is
  // the luminance term (2 a (a + c) + C1) / (a^2 + (a + c)^2 + C1).
  const double C1 = std::pow(0.01 * 255, 2);
  for (const auto& [a, c] : {std::pair{100, 20}, std::pair{30, 1}, std::pair{200, -50}}) {
    const double expected = (2.0 * a * (a + c) + C1) / (double(a) * a + double(a + c) * (a + c) + C1);
    EXPECT_NEAR(ssim(constant(32, 24, a), constant(32, 24, a + c)), expected, 1e-9) << a << " + " << c;
  }
  EXPECT_NEAR(ssim(constant(32, 24, 100), constant(32, 24, 120)), 24006.5025 / 24406.5025, 1e-9);
}

TEST(EvaluateSsim, MatchesTheDirectWindowSums) {
  const Rgb8Image x = textured(37, 29, 2);
  // A constant offset of a textured image: the structure term is exactly 1,
  // what remains is the luminance term of the local means.
  Rgb8Image y = x;
  for (auto& v : y.rgb) v = static_cast<std::uint8_t>(v + 25);
  EXPECT_NEAR(ssim(x, y), ssim_direct(x, y), 1e-9);
  EXPECT_LT(ssim(x, y), 1.0);
  // Independent noise: both terms.
  const Rgb8Image z = textured(37, 29, 3);
  EXPECT_NEAR(ssim(x, z), ssim_direct(x, z), 1e-9);
  EXPECT_LT(ssim(x, z), 0.95);
  // One channel changed: the mean of (1, 1, that channel's SSIM).
  Rgb8Image w = x;
  for (std::size_t i = 1; i < w.rgb.size(); i += 3) w.rgb[i] = z.rgb[i];
  EXPECT_NEAR(ssim(x, w), ssim_direct(x, w), 1e-9);
  EXPECT_GT(ssim(x, w), ssim(x, z));
}

TEST(EvaluateErrorImage, IsTheAbsoluteDifferenceTimesFourClamped) {
  Rgb8Image a = constant(2, 1, 100), b = constant(2, 1, 100);
  a.rgb = {100, 110, 0, 100, 200, 255};
  b.rgb = {100, 100, 10, 163, 100, 0};
  const Rgb8Image e = error_image(a, b);
  EXPECT_EQ(e.rgb, (std::vector<std::uint8_t>{0, 40, 40, 252, 255, 255}));
}

// ---------------------------------------------------------------- --holdout

TEST(EvaluateHoldout, NamesIndicesRangesAndEvery) {
  std::vector<std::string> names;
  for (int i = 0; i < 12; ++i) names.push_back("v" + std::to_string(i));
  using V = std::vector<std::string>;
  EXPECT_EQ(parse_holdout("v3", names), V{"v3"});
  EXPECT_EQ(parse_holdout("5,v3,5", names), (V{"v3", "v5"}));  // dataset order, no duplicates
  EXPECT_EQ(parse_holdout("0-2,11", names), (V{"v0", "v1", "v2", "v11"}));
  EXPECT_EQ(parse_holdout("every:5", names), (V{"v0", "v5", "v10"}));
  EXPECT_EQ(parse_holdout("every:5:2", names), (V{"v2", "v7"}));
  for (const char* bad : {"v12", "12", "x", "", "3,", "every:0", "every:", "every:2:12", "4-2", "-3", "0-11", "every:1"}) {
    EXPECT_THROW(parse_holdout(bad, names), InputError) << bad;
  }
  try {
    parse_holdout("view_99", names);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("'view_99'"), std::string::npos) << e.what();
  }
  try {
    parse_holdout("0-11", names);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("all 12 views"), std::string::npos) << e.what();
  }
}

// ---------------------------------------------------------------- the command

// A 5x5 grid at 2 cm of the tag room, 320x240 (direct lighting, 4 spp),
// simulated and calibrated once for the suite: once for all of its test
// processes (ctest runs each test in its own), in a shared folder
// (tests/common/shared_folder.h) that the tests only read.
class EvaluateCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = std::make_unique<test::ScratchDir>("evaluate_cli");
    const std::string rig = "scene: tagroom\n"
                            "render: {spp: 4, integrator: direct, seed: 1}\n"
                            "camera: {width: 320, height: 240, fx: 300, fy: 300}\n"
                            "path: {type: grid, rows: 5, columns: 5, spacing: 0.02, centre: [0, 1.45, 1.35],"
                            " target: [0, 0.95, -0.6], up: [0, 1, 0], aim: parallel}\n";
    const std::string how = "lfsim simulate rig.yaml -o ds -q; lfsim calibrate ds -q --no-overlays\n";
    ds_ = test::shared_folder("evaluate_cli", how + rig, [&](const fs::path& d) {
      fs::create_directories(d);
      std::ofstream(d / "rig.yaml") << rig;
      auto r = test::run_lfsim({"simulate", (d / "rig.yaml").string(), "-o", (d / "ds").string(), "-q"}, d / "sim");
      EXPECT_EQ(r.exit_code, 0) << r.err;
      if (r.exit_code != 0) return false;
      r = test::run_lfsim({"calibrate", (d / "ds").string(), "-q", "--no-overlays"}, d / "cal");
      EXPECT_EQ(r.exit_code, 0) << r.err;
      return r.exit_code == 0;
    }) / "ds";
  }
  static void TearDownTestSuite() { dir_.reset(); }
  static fs::path ds() { return ds_; }
  static fs::path scratch(const std::string& name) { return dir_->path() / name; }
  static std::unique_ptr<test::ScratchDir> dir_;
  static fs::path ds_;
};
fs::path EvaluateCli::ds_;
std::unique_ptr<test::ScratchDir> EvaluateCli::dir_;

const Json* find_method(const Json& list, const std::string& name) {
  for (const Json& m : list)
    if (m["method"] == name) return &m;
  return nullptr;
}

TEST_F(EvaluateCli, CentreViewHeldOutBothPoseSources) {
  const fs::path out = scratch("eval_centre");
  const auto r = test::run_lfsim({"lightfield", "evaluate", ds().string(), "--holdout", "view_012", "-o", out.string()},
                                 scratch("eval_centre_logs"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* f : {"evaluation.md", "evaluation.json", "psnr.png", "calibration.slab", "truth.slab"})
    EXPECT_TRUE(fs::is_regular_file(out / f)) << f;
  const Json j = read_json_file(out / "evaluation.json");
  EXPECT_EQ(j["format"], "lfsim-lightfield-evaluation");
  EXPECT_EQ(j["holdout"], Json::array({"view_012"}));
  EXPECT_EQ(j["reference_poses"], "truth");
  EXPECT_EQ(j["verification_enforced"], false);
  EXPECT_TRUE(j["verification"].is_object() && j["verification"].contains("passed")) << j["verification"].dump();
  ASSERT_EQ(j["runs"].size(), 2u);
  EXPECT_EQ(j["runs"][0]["poses"], "calibration");
  EXPECT_EQ(j["runs"][1]["poses"], "truth");
  EXPECT_EQ(j["runs"][1]["focal_depth_from_first_build"], true);
  EXPECT_EQ(j["runs"][0]["slab_info"]["planes"]["focal_depth_m"], j["runs"][1]["slab_info"]["planes"]["focal_depth_m"]);
  EXPECT_EQ(j["methods"].size(), all_methods().size());
  int available = 0;
  for (const Json& run : j["runs"]) {
    EXPECT_EQ(run["slab_info"]["views"]["count"], 24);
    ASSERT_EQ(run["views"].size(), 1u);
    const Json& methods = run["views"][0]["methods"];
    for (const Json& m : methods) {
      if (!m["available"].get<bool>()) {
        EXPECT_FALSE(m["reason"].get<std::string>().empty());
        continue;
      }
      ++available;
      ASSERT_TRUE(m["psnr_db"].is_number()) << m.dump();
      EXPECT_TRUE(std::isfinite(m["psnr_db"].get<double>()) && m["psnr_db"].get<double>() > 10) << m.dump();
      EXPECT_GT(m["ssim"].get<double>(), 0.0);
      EXPECT_LE(m["ssim"].get<double>(), 1.0);
      EXPECT_GE(m["render_ms"].get<double>(), 0.0);
      EXPECT_TRUE(fs::is_regular_file(out / m["error_image"].get<std::string>())) << m.dump();
      EXPECT_TRUE(fs::is_regular_file(out / m["image"].get<std::string>())) << m.dump();
    }
    // Measured on this textured scene: nearest 22.8 dB, quadrilinear 25.0 dB
    // (it interpolates across the gap the held-out view leaves; nearest
    // takes one neighbour's rays).
    const Json* n = find_method(methods, "nearest");
    const Json* q = find_method(methods, "quadrilinear");
    ASSERT_TRUE(n && q);
    EXPECT_GT((*q)["psnr_db"].get<double>(), (*n)["psnr_db"].get<double>() + 1.0) << run["poses"];
  }
  EXPECT_GE(available, 4);  // nearest and quadrilinear, both pose sources
  // The PSNR lost to calibration is the difference of the runs' means.
  const Json* loss = find_method(j["calibration_loss"], "quadrilinear");
  ASSERT_TRUE(loss && (*loss)["psnr_lost_db"].is_number());
  const double cal = find_method(j["runs"][0]["summary"], "quadrilinear")->at("psnr_mean_db").get<double>();
  const double tru = find_method(j["runs"][1]["summary"], "quadrilinear")->at("psnr_mean_db").get<double>();
  EXPECT_NEAR((*loss)["psnr_lost_db"].get<double>(), tru - cal, 1e-12);

  // The files agree with the numbers: the written view read back against
  // the held-out image gives the JSON's PSNR, and the error image is
  // |difference| x 4.
  const Json& m = *find_method(j["runs"][1]["views"][0]["methods"], "quadrilinear");
  const Rgb8Image view = read_srgb8(out / m["image"].get<std::string>(), "srgb");
  const Rgb8Image ref = read_srgb8(ds() / "images" / "view_012.png", "srgb");
  EXPECT_DOUBLE_EQ(psnr(view, ref), m["psnr_db"].get<double>());
  const Rgb8Image err = read_srgb8(out / m["error_image"].get<std::string>(), "srgb");
  ASSERT_EQ(err.rgb.size(), ref.rgb.size());
  for (std::size_t i = 0; i < err.rgb.size(); ++i)
    ASSERT_EQ(err.rgb[i], std::min(255, 4 * std::abs(int(view.rgb[i]) - int(ref.rgb[i])))) << i;
  const std::string md = test::read_text(out / "evaluation.md");
  EXPECT_NE(md.find("| quadrilinear |"), std::string::npos) << md;
  EXPECT_NE(md.find("lost to calibration"), std::string::npos) << md;
  EXPECT_NE(md.find("not enforced"), std::string::npos) << md;
}

TEST_F(EvaluateCli, SameResultWhateverTheThreadCount) {
  std::string bytes[2];
  for (int t = 1; t <= 2; ++t) {
    const fs::path out = scratch("eval_threads_" + std::to_string(t));
    const auto r = test::run_lfsim({"lightfield", "evaluate", ds().string(), "--holdout", "6,18", "--poses", "truth",
                                    "--methods", "nearest,quadrilinear", "-t", std::to_string(t), "-o", out.string(), "-q"},
                                   out.string() + "_logs");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_EQ(r.out, "");  // -q
    const Json j = read_json_file(out / "evaluation.json");
    ASSERT_EQ(j["runs"].size(), 1u);
    EXPECT_EQ(j["holdout"], Json::array({"view_006", "view_018"}));
    EXPECT_TRUE(j["calibration_loss"].empty());
    for (const Json& v : j["runs"][0]["views"])
      for (const Json& m : v["methods"]) bytes[t - 1] += test::read_text(out / m["image"].get<std::string>()) + m["psnr_db"].dump();
  }
  EXPECT_FALSE(bytes[0].empty());
  EXPECT_TRUE(bytes[0] == bytes[1]);
}

TEST_F(EvaluateCli, WithoutTruthTheCalibratedPosesAreTheReference) {
  // A copy of the dataset without truth.json: the held-out view is rendered
  // at its calibrated pose, nothing is verified, one build.
  const fs::path copy = scratch("no_truth");
  fs::copy(ds(), copy, fs::copy_options::recursive);
  fs::remove(copy / "truth.json");
  const fs::path out = scratch("eval_no_truth");
  auto r = test::run_lfsim({"lightfield", "evaluate", copy.string(), "--holdout", "view_012", "--methods", "quadrilinear",
                            "-o", out.string()},
                           scratch("eval_no_truth_logs"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("quadrilinear"), std::string::npos) << r.out;
  const Json j = read_json_file(out / "evaluation.json");
  EXPECT_EQ(j["reference_poses"], "calibration");
  EXPECT_TRUE(j["verification"].is_null());
  ASSERT_EQ(j["runs"].size(), 1u);
  EXPECT_EQ(j["runs"][0]["poses"], "calibration");
  EXPECT_EQ(j["runs"][0]["slab_info"]["build"]["gate"]["enforced"], false);
  EXPECT_TRUE(j["runs"][0]["views"][0]["methods"][0]["psnr_db"].is_number());
  EXPECT_NE(test::read_text(out / "evaluation.md").find("not verified"), std::string::npos);
  // Exact poses need truth.json.
  const fs::path out2 = scratch("eval_no_truth_2");
  r = test::run_lfsim({"lightfield", "evaluate", copy.string(), "--holdout", "view_012", "--poses", "truth", "-o", out2.string()},
                      scratch("eval_no_truth_logs"));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("truth.json"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out2));
}

// Without a marker map the calibration's world is its gauge tag's frame:
// the held-out truth poses must be taken into it. In the wrong frame the
// calibrated run's novel views miss the scene (measured: 10.5 dB against
// 24.6 dB from exact poses; in its own frame 21.3 dB, the rest being this
// small grid's calibration error of about 18 mm).
TEST(EvaluateFrames, CalibrationInAGaugeTagFrame) {
  test::ScratchDir dir("evaluate_gauge_frame");
  const fs::path d = dir.path();
  std::ofstream(d / "rig.yaml") << "scene: tagroom\n"
                                   "render: {spp: 4, integrator: direct, seed: 1}\n"
                                   "camera: {width: 320, height: 240, fx: 300, fy: 300}\n"
                                   "path: {type: grid, rows: 5, columns: 5, spacing: 0.02, centre: [0, 1.45, 1.35],"
                                   " target: [0, 0.95, -0.6], up: [0, 1, 0], aim: parallel}\n"
                                   "dataset: {marker_map: false}\n";
  auto r = test::run_lfsim({"simulate", (d / "rig.yaml").string(), "-o", (d / "ds").string(), "-q"}, d / "sim");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = test::run_lfsim({"calibrate", (d / "ds").string(), "-q", "--no-overlays"}, d / "cal");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_EQ(read_json_file(d / "ds" / "calibration.json")["gauge"]["type"], "tag");
  r = test::run_lfsim({"lightfield", "evaluate", (d / "ds").string(), "--holdout", "view_012", "--methods", "quadrilinear",
                       "-o", (d / "ev").string(), "-q"},
                      d / "ev_logs");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json j = read_json_file(d / "ev" / "evaluation.json");
  double psnr[2] = {0, 0};
  for (const Json& run : j["runs"]) psnr[run["poses"] == "truth"] = run["views"][0]["methods"][0]["psnr_db"].get<double>();
  EXPECT_GT(psnr[0], psnr[1] - 6.0) << "calibrated " << psnr[0] << " dB, exact " << psnr[1] << " dB";
}

TEST_F(EvaluateCli, BadInputExitsTwoWithNothingWritten) {
  const fs::path out = scratch("eval_bad");
  struct Case {
    std::vector<std::string> args;
    const char* message;
  };
  const std::vector<Case> cases = {
      {{"--holdout", "view_099"}, "'view_099'"},
      {{"--holdout", "25"}, "'25'"},
      {{"--holdout", "0-24"}, "all 25 views"},
      {{"--holdout", "every:1"}, "all 25 views"},
      {{"--holdout", "view_012", "--methods", "nearest,bogus"}, "--methods bogus"},
      {{"--holdout", "view_012", "--poses", "exact"}, "--poses exact"},
      {{"--holdout", "view_012", "--poses", "both", "--calibration", (out.parent_path() / "none.json").string()}, "none.json"},
  };
  for (const Case& c : cases) {
    std::vector<std::string> args = {"lightfield", "evaluate", ds().string(), "-o", out.string()};
    args.insert(args.end(), c.args.begin(), c.args.end());
    const auto r = test::run_lfsim(args, scratch("eval_bad_logs"));
    EXPECT_EQ(r.exit_code, 2) << c.args[1] << ": " << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out)) << c.args[1];
  }
  EXPECT_FALSE(fs::exists(ds() / "evaluation"));
}

}  // namespace
}  // namespace lfsim::lightfield
