// lfsim calibrate / verify on the command line, on small rendered captures of
// the tag room: exit codes (0 passed, 1 a threshold exceeded, 2 bad input),
// the files written, and the sensor-model path (linear 16-bit images with a
// black level, which calibrate must linearise from dataset.json).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include "lfsim/core/json.h"
#include "run_lfsim.h"
#include "scratch_dir.h"

namespace lfsim {
namespace {

namespace fs = std::filesystem;
using test::run_lfsim;
using test::ScratchDir;

// A 3x2 grid of the tag room at 800x600 (direct lighting, 4 spp).
std::string small_rig(const std::string& extra) {
  return "scene: tagroom\n"
         "render: {spp: 4, integrator: direct, seed: 5}\n"
         "camera: {width: 800, height: 600, fx: 620, fy: 620, dist: [-0.05, 0.01, 0, 0, 0]}\n"
         "path: {type: grid, rows: 2, columns: 3, spacing: 0.15, centre: [0, 1.4, 1.2], target: [0, 1.0, -1.5],"
         " aim: target}\n" +
         extra;
}

// Simulates `rig_text` into <dir>/ds; stdout and stderr stay in `dir`.
fs::path simulate(const fs::path& dir, const std::string& rig_text) {
  std::ofstream(dir / "rig.yaml") << rig_text;
  const auto r = run_lfsim({"simulate", (dir / "rig.yaml").string(), "-o", (dir / "ds").string(), "-q"}, dir);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return dir / "ds";
}

TEST(CalibrateCli, CalibrateVerifyExitCodesAndFiles) {
  const ScratchDir dir("calcli_grid");
  const fs::path ds = simulate(dir.path(), small_rig(""));
  const fs::path logs = ds.parent_path();
  auto r = run_lfsim({"calibrate", ds.string()}, logs);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("calibrated 6 of 6 views"), std::string::npos) << r.out;
  EXPECT_TRUE(fs::exists(ds / "calibration.json"));
  for (int v = 0; v < 6; ++v) EXPECT_TRUE(fs::exists(ds / "overlay" / ("view_00" + std::to_string(v) + ".png")));

  r = run_lfsim({"verify", ds.string()}, logs);
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("PASSED"), std::string::npos) << r.out;
  const Json v = read_json_file(ds / "verification.json");
  EXPECT_TRUE(v["passed"].get<bool>());
  EXPECT_EQ(v["detection"]["false_detections"], 0);
  EXPECT_TRUE(fs::exists(ds / "verification.md"));
  EXPECT_TRUE(fs::exists(ds / "verification" / "rotation_error.png"));

  // An impossible threshold fails with exit 1 and names it.
  r = run_lfsim({"verify", ds.string(), "--threshold", "translation_mm_max=1e-9"}, logs);
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_NE(r.out.find("translation_mm_max"), std::string::npos) << r.out;
  // Thresholds from a file.
  std::ofstream(logs / "th.json") << R"({"rotation_deg_max": 1e-12})";
  r = run_lfsim({"verify", ds.string(), "--thresholds", (logs / "th.json").string()}, logs);
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;

  // Bad input: exit 2 with the reason.
  r = run_lfsim({"verify", ds.string(), "--threshold", "rotation=1"}, logs);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("unknown threshold 'rotation'"), std::string::npos) << r.err;
  r = run_lfsim({"verify", ds.string(), "--threshold", "rotation_deg_max=abc"}, logs);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  r = run_lfsim({"calibrate", logs.string()}, logs);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("not a dataset folder"), std::string::npos) << r.err;
  r = run_lfsim({"calibrate", ds.string(), "--decimate", "0.5"}, logs);
  EXPECT_EQ(r.exit_code, 2) << r.err;

  // Without truth.json: calibrate works, verify refuses (exit 2).
  fs::rename(ds / "truth.json", logs / "truth.json");
  r = run_lfsim({"verify", ds.string()}, logs);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("truth.json"), std::string::npos) << r.err;
  r = run_lfsim({"calibrate", ds.string(), "-q", "--no-overlays", "-o", (logs / "again.json").string()}, logs);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(logs / "again.json"));
}

TEST(CalibrateCli, SensorModelLinear16BitWithBlackLevel) {
  const ScratchDir dir("calcli_sensor");
  const fs::path ds = simulate(
      dir.path(), small_rig("sensor: {responsivity: 4e6, read_noise_e: 3, adc_bits: 12, black_level_dn: 64}\n"
                          "images: {encoding: linear, bits: 16}\n"));
  const fs::path logs = ds.parent_path();
  auto r = run_lfsim({"calibrate", ds.string(), "-q"}, logs);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // Shot and read noise at this responsivity put the corners at ~0.3 px.
  r = run_lfsim({"verify", ds.string(), "--threshold", "translation_mm_median=3", "--threshold", "recall_min=0.95"}, logs);
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
}

// Views of different orientation (an orbit with roll): a planar grid of
// parallel views leaves focal length and layout depth nearly degenerate.
//
// What is judged. Eight 4 spp views leave the estimate noisy: the principal
// point's stated sigma is 1.5-1.7 px and the view rotations' 0.3 deg (worst
// axis), and the errors of the views move together (mostly the principal
// point's). A fixed limit on one render seed's error therefore judges the
// draw, not the estimator: over render seeds 5-8 the same method gave
// rotation medians of 0.18 / 0.09 / 0.12 / 0.21 deg, and a limit of 0.15 deg
// passed two of them. Instead the test asks what an honest estimator must
// satisfy on any seed and what a good one achieves:
// - honest: every view's pose error within its stated covariance's "3 sigma"
//   (Mahalanobis d2 <= 20.06, the chi2 6-dof 99.73 % quantile; verify
//   computes it in the gauge frame the covariance is given in), and every
//   estimated intrinsic (fx, fy, cx, cy, k1, k2, p1, p2) within 3 of its
//   stated sigmas of truth, worked out here from truth.json;
// - good: the stated sigmas themselves bounded, so that a loose covariance
//   cannot pass the first check. Measured on seeds 5-8: cx, cy 1.46-1.74 px,
//   fx 0.10-0.12 %, view rotation 0.31-0.35 deg, position 12.9-14.9 mm; the
//   bounds are about 1.3 times the largest (2.25 px, 0.15 %, 0.45 deg, 19 mm),
//   so a covariance inflated 1.7 times (in variance) fails, and with them the
//   honest check keeps every error below 3 bounds (a focal length 0.5 % off
//   fails; a pose error fails at 3 sigma of its own, often better determined,
//   axes).
// - and verify's error limits at about 1.3 times the largest errors over
//   seeds 5-8, so that an estimate gone bad fails whatever it states.
// Measured on seed 5 (the one run, CI time being short): largest d2 9.2;
// intrinsics within 1.7 sigma; rotation median 0.18 deg; translation median
// 1.1 mm (max 1.8); focal 0.06 %. Seeds 6-8: rotation max 0.11 / 0.13 /
// 0.22 deg, translation max 2.6 / 7.1 / 3.8 mm, focal 0.05 / 0.27 / 0.11 %.
// On seeds 5-8 every d2 was below 16.0 and every intrinsic within 2.7 sigma.
// The rule is not a formality: with plateau levels from bilinear samples (the
// earlier refinement) seed 7's focal length is 3.4 sigma off.
TEST(CalibrateCli, UnknownIntrinsicsAndLayoutAreEstimated) {
  const ScratchDir dir("calcli_unknown");
  const fs::path ds = simulate(
      dir.path(), "scene: tagroom\nrender: {spp: 4, integrator: direct, seed: 5}\n"
                 "camera: {width: 800, height: 600, fx: 620, fy: 620, dist: [-0.05, 0.01, 0, 0, 0]}\n"
                 "path: {type: orbit, target: [0, 1.0, -0.7], radius: 2.0, views: 8, azimuth_deg: [-35, 35],"
                 " elevation_deg: [10, 30], roll_deg: [-25, 25]}\n"
                 "dataset: {intrinsics: false, marker_map: false}\n");
  const fs::path logs = ds.parent_path();
  auto r = run_lfsim({"calibrate", ds.string(), "-q"}, logs);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json cal = read_json_file(ds / "calibration.json");
  EXPECT_TRUE(cal["camera"]["estimated"].get<bool>());
  EXPECT_EQ(cal["gauge"]["type"], "tag");
  // verify's own limits at about 1.3 times the largest error measured over
  // seeds 5-8 (rotation median / max 0.215 / 0.221 deg, translation 6.7 /
  // 7.1 mm, focal 0.27 %): a regression of the estimate fails here whatever
  // its covariance states.
  r = run_lfsim({"verify", ds.string(), "--threshold", "rotation_deg_max=0.3", "--threshold",
                 "rotation_deg_median=0.28", "--threshold", "translation_mm_max=10", "--threshold",
                 "translation_mm_median=9", "--threshold", "focal_percent_max=0.4"},
                logs);
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  const Json v = read_json_file(ds / "verification.json");

  // Honest: every pose within 3 sigma (6 dof).
  constexpr double kChi2_6_3Sigma = 20.06;
  double d2_max = 0, d2_sum = 0;
  ASSERT_EQ(v["poses"]["per_view"].size(), 8u);
  for (const Json& row : v["poses"]["per_view"]) {
    ASSERT_TRUE(row.contains("mahalanobis_d2")) << row.dump();
    const double d2 = row["mahalanobis_d2"].get<double>();
    d2_max = std::max(d2_max, d2);
    EXPECT_LE(d2, kChi2_6_3Sigma) << row["name"] << ": pose error outside its stated covariance's 3 sigma";
    d2_sum += d2;
  }
  // Nor stated far too loose: an honest mean d2 is 6; the views' errors move
  // together, so the mean is about one draw (8.9-16 on seeds 5-8). Below 1,
  // the covariance would overstate the errors about 2.4 times (in sigma).
  EXPECT_GE(d2_sum / 8, 1.0) << "pose covariances far larger than the errors";
  // Honest: every intrinsic within 3 sigma of truth.
  const Json truth = read_json_file(ds / "truth.json");
  const Json& tc = truth["camera"];
  const Json& ec = cal["camera"];
  const Json& sg = ec["sigma"];
  double z_max = 0;
  const char* dist_names[5] = {"k1", "k2", "p1", "p2", "k3"};
  auto judge = [&](const std::string& k, double est, double tru) {
    const double s = sg[k].get<double>();
    if (k == "k3" && s == 0) return;  // held at 0, as given
    ASSERT_GT(s, 0) << k;
    z_max = std::max(z_max, std::abs(est - tru) / s);
    EXPECT_LE(std::abs(est - tru), 3 * s) << k << ": estimate " << est << ", truth " << tru << ", stated sigma " << s;
  };
  for (const char* k : {"fx", "fy", "cx", "cy"}) judge(k, ec[k].get<double>(), tc[k].get<double>());
  for (int i = 0; i < 5; ++i) judge(dist_names[i], ec["dist"][i].get<double>(), tc["dist"][i].get<double>());

  // Good: the stated sigmas bounded.
  EXPECT_LE(sg["cx"].get<double>(), 2.25);
  EXPECT_LE(sg["cy"].get<double>(), 2.25);
  EXPECT_LE(sg["fx"].get<double>() / ec["fx"].get<double>() * 100, 0.15);
  EXPECT_LE(sg["fy"].get<double>() / ec["fy"].get<double>() * 100, 0.15);
  double srot_max = 0, spos_max = 0;
  for (const Json& view : cal["views"]) {
    ASSERT_TRUE(view["sigma_rotation_deg"].is_number()) << view["name"];
    srot_max = std::max(srot_max, view["sigma_rotation_deg"].get<double>());
    spos_max = std::max(spos_max, view["sigma_position_mm"].get<double>());
  }
  EXPECT_LE(srot_max, 0.45);
  EXPECT_LE(spos_max, 19.0);
  std::printf("[calibrate cli] unknown intrinsics and layout, 8 orbit views: focal error %.4f %%, "
              "rotation median %.4f deg (max %.4f), translation median %.3f mm (max %.3f); largest d2 %.1f, "
              "intrinsics within %.2f sigma; stated sigma cx %.2f cy %.2f px, f %.3f %%, rotation %.3f deg, "
              "position %.1f mm\n",
              v["intrinsics"]["focal_error_percent"].get<double>(), v["poses"]["rotation_deg"]["median"].get<double>(),
              v["poses"]["rotation_deg"]["max"].get<double>(), v["poses"]["translation_mm"]["median"].get<double>(),
              v["poses"]["translation_mm"]["max"].get<double>(), d2_max, z_max, sg["cx"].get<double>(),
              sg["cy"].get<double>(), sg["fx"].get<double>() / ec["fx"].get<double>() * 100, srot_max, spos_max);
}

}  // namespace
}  // namespace lfsim
