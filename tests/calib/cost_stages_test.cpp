// calibrate's per-view stages run on the detector's threads (detection,
// PnP, the encoding check, the overlays) and only the last bundle
// adjustment computes covariances: the outputs must not depend on the
// thread count, and the stage parts (StageTimes::Parts) must count what ran.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "lfsim/calib/calibrate.h"
#include "lfsim/core/json.h"
#include "scratch_dir.h"
#include "synth_dataset.h"

namespace lfsim::calib {
namespace {

namespace fs = std::filesystem;
using lfsim::test::ScratchDir;

std::string file_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

// A small tag room: 5 views, 640 x 480.
void write_room(const fs::path& dir) {
  CameraModel cam = CameraModel::pinhole(640, 480, 410, 410);
  cam.dist = {-0.08, 0.02, 0, 0, 0};
  test::SynthDatasetOptions o;
  o.image.noise_sigma = 0.004;
  test::write_synth_dataset(dir, cam, test::room_views(5, 1.0), test::room_tags(9, 0.16), o);
}

CalibrateOptions with_overlays(const fs::path& dir, int threads, const std::string& name) {
  CalibrateOptions o = test::quiet_options();
  o.detector.threads = threads;
  o.bundle.threads = threads;
  o.overlays = true;
  o.output = dir / (name + ".json");
  o.overlay_dir = dir / (name + "_overlay");
  return o;
}

TEST(CostStages, OverlaysAndCalibrationDoNotDependOnTheThreadCount) {
  const ScratchDir scratch("cost_threads");
  const fs::path& dir = scratch.path();
  write_room(dir);
  const CalibrateOptions one = with_overlays(dir, 1, "one"), two = with_overlays(dir, 2, "two");
  const CalibrationReport r1 = calibrate(dir, one);
  const CalibrationReport r2 = calibrate(dir, two);
  ASSERT_TRUE(r1.failure.empty()) << r1.failure;
  ASSERT_EQ(r1.views_ok, 5);
  Json j1 = read_json_file(one.output), j2 = read_json_file(two.output);
  j1.erase("times_s");
  j2.erase("times_s");
  EXPECT_EQ(j1.dump(), j2.dump());
  int overlays = 0;
  for (const fs::directory_entry& e : fs::directory_iterator(one.overlay_dir)) {
    const fs::path other = two.overlay_dir / e.path().filename();
    ASSERT_TRUE(fs::exists(other)) << other;
    EXPECT_EQ(file_bytes(e.path()), file_bytes(other)) << e.path().filename();
    ++overlays;
  }
  EXPECT_EQ(overlays, 5);
  EXPECT_EQ(r2.views_ok, r1.views_ok);
}

TEST(CostStages, PartsCountTheStagesThatRan) {
  const ScratchDir scratch("cost_parts");
  const fs::path& dir = scratch.path();
  write_room(dir);
  // Known camera and map: one detection pass; the initial solve and one per
  // noise-model pass (two), no corner refit.
  CalibrateOptions o = with_overlays(dir, 2, "known");
  const CalibrationReport known = calibrate(dir, o);
  ASSERT_TRUE(known.failure.empty()) << known.failure;
  const StageTimes::Parts& p = known.times.parts;
  EXPECT_EQ(p.detection_passes, 1);
  EXPECT_EQ(p.solves, 3);
  EXPECT_EQ(p.refit, 0.0);
  EXPECT_GT(p.read_cpu, 0.0);
  EXPECT_GT(p.library_cpu, 0.0);
  EXPECT_GT(p.refine_cpu, 0.0);
  EXPECT_GT(p.overlays, 0.0);
  EXPECT_GT(p.json, 0.0);
  EXPECT_GT(p.overlays_cpu, 0.0);
  // The process's CPU time holds its threads' parts.
  EXPECT_GE(p.cpu, p.read_cpu + p.library_cpu + p.refine_cpu + p.overlays_cpu);
  EXPECT_LE(p.overlays, known.times.write);
  EXPECT_LE(p.solve + p.covariance, known.times.bundle);
  EXPECT_NE(known.summary(false).find("stages: detection CPU"), std::string::npos) << known.summary(false);
  // The covariance of the last solve is the one written.
  const Json cal = read_json_file(o.output);
  ASSERT_TRUE(cal["views"][0]["covariance"].is_array()) << cal["views"][0].dump();
  EXPECT_GT(cal["views"][0]["covariance"][0][0].get<double>(), 0.0);

  // Estimated intrinsics: the corners refitted through them, solved again.
  o = with_overlays(dir, 2, "intrinsics");
  o.overlays = false;
  o.estimate_intrinsics = true;
  const CalibrationReport est = calibrate(dir, o);
  ASSERT_TRUE(est.failure.empty()) << est.failure;
  EXPECT_EQ(est.times.parts.solves, 4);
  EXPECT_GT(est.times.parts.refit, 0.0);
  EXPECT_EQ(est.times.parts.overlays, 0.0);
}

}  // namespace
}  // namespace lfsim::calib
