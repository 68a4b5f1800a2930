// lfsim calibrate / verify on the command line, on small rendered captures of
// the tag room: exit codes (0 passed, 1 a threshold exceeded, 2 bad input),
// the files written, and the sensor-model path (linear 16-bit images with a
// black level, which calibrate must linearise from dataset.json).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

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
  // Measured: translation median 0.87 mm, max 1.88 mm; rotation median
  // 0.066 deg, max 0.079 deg; focal error 0.10 %. The thresholds are 2 to 3
  // times those: a 10 mm error in one view, or a focal length 0.5 % off, fails.
  r = run_lfsim({"verify", ds.string(), "--threshold", "translation_mm_max=4", "--threshold",
                 "translation_mm_median=2", "--threshold", "rotation_deg_median=0.15", "--threshold",
                 "rotation_deg_max=0.2", "--threshold", "focal_percent_max=0.3"},
                logs);
  const Json v = read_json_file(ds / "verification.json");
  std::printf("[calibrate cli] unknown intrinsics and layout, 8 orbit views: focal error %.4f %%, "
              "rotation median %.4f deg (max %.4f), translation median %.3f mm (max %.3f)\n",
              v["intrinsics"]["focal_error_percent"].get<double>(), v["poses"]["rotation_deg"]["median"].get<double>(),
              v["poses"]["rotation_deg"]["max"].get<double>(), v["poses"]["translation_mm"]["median"].get<double>(),
              v["poses"]["translation_mm"]["max"].get<double>());
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
}

}  // namespace
}  // namespace lfsim
