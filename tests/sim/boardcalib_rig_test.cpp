// OpenCV's ChArUco board in a simulated capture (scene charuco, rig
// charuco-handheld): a cut of the rig's views simulated, calibrated with the
// intrinsics unknown (the board's markers are tag36h11 codes, so tags and
// board enter together), and verified: every view's pose and the focal
// length within limits derived from the stated covariances (an honest-sigma
// check), the board's inner corners within about 0.1 px of truth.json's.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <Eigen/Dense>

#include "lfsim/core/json.h"
#include "lfsim/core/transform.h"
#include "run_lfsim.h"
#include "scratch_dir.h"

namespace lfsim::sim {
namespace {

namespace fs = std::filesystem;
using test::run_lfsim;
using test::ScratchDir;

// Four of the rig's 30 poses (0.43 and 0.75 m, tilted and rolled), its
// scene and settings, and `dataset` (e.g. no intrinsics).
std::string rig_text(const std::string& dataset) {
  std::ifstream in(std::string(LFSIM_TEST_DATA) + "/../../sim/rigs/charuco-handheld.yaml");
  std::vector<std::string> poses;
  for (std::string line; std::getline(in, line);)
    if (line.rfind("    - {position:", 0) == 0) poses.push_back(line);
  EXPECT_EQ(poses.size(), 30u);
  std::string text = "scene: charuco\nrender: {spp: 4, integrator: direct, seed: 1}\n" + dataset +
                     "path:\n  type: poses\n  poses:\n";
  for (int i : {1, 13, 17, 28}) text += poses.at(i) + "\n";
  return text;
}

Rigid3 pose_of(const Json& m) {
  Rigid3 T = Rigid3::Identity();
  T.matrix() = mat4_from_json(m, "pose");
  return T;
}

TEST(CharucoRig, CalibratesHonestlyWithBoardCornersAtTruth) {
  const ScratchDir dir("charuco_rig");
  std::ofstream(dir.path() / "rig.yaml") << rig_text("dataset: {intrinsics: false}\n");
  const fs::path ds = dir.path() / "ds", logs = dir.path() / "logs";
  auto r = run_lfsim({"simulate", (dir.path() / "rig.yaml").string(), "-o", ds.string(), "-q"}, logs);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = run_lfsim({"calibrate", ds.string(), "-q", "--no-overlays"}, logs);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  r = run_lfsim({"verify", ds.string(), "-q"}, logs);

  const Json truth = read_json_file(ds / "truth.json");
  const Json cal = read_json_file(ds / "calibration.json");
  const Json ver = read_json_file(ds / "verification.json");
  ASSERT_TRUE(cal.contains("board_detections"));
  // Honest sigma: each view's 6-dof Mahalanobis distance within chi2_6's
  // 99.9 % quantile, and fx within 4 stated sigma.
  double mean_d2 = 0;
  int posed = 0;
  for (std::size_t v = 0; v < cal.at("views").size(); ++v) {
    const Json& e = cal.at("views")[v];
    ASSERT_FALSE(e.at("covariance").is_null()) << e.dump();
    const Rigid3 est = pose_of(e.at("T_world_cam")), tru = pose_of(truth.at("views")[v].at("T_world_cam"));
    Eigen::Matrix<double, 6, 6> C;
    for (int i = 0; i < 6; ++i)
      for (int k = 0; k < 6; ++k) C(i, k) = e.at("covariance")[i][k].get<double>();
    Eigen::Matrix<double, 6, 1> d;
    d.head<3>() = so3_log(tru.linear() * est.linear().transpose());
    d.tail<3>() = tru.translation() - est.translation();
    const double d2 = d.dot(C.ldlt().solve(d));
    mean_d2 += d2, ++posed;
    EXPECT_LT(d2, 22.5) << e.at("name");
  }
  mean_d2 /= posed;
  const double fx = cal.at("camera").at("fx").get<double>(), fx_true = truth.at("camera").at("fx").get<double>();
  const double sigma_fx = cal.at("camera").at("sigma").at("fx").get<double>();
  const Json& b = ver.at("boards");
  std::printf("[charuco] 4 views: mean d2 %.2f, fx %.3f (true %.3f, %.2f sigma), rotation max %.4f deg, translation "
              "max %.3f mm; board corners median %.4f px, max %.4f px over %d corners\n",
              mean_d2, fx, fx_true, (fx - fx_true) / sigma_fx, ver["poses"]["rotation_deg"]["max"].get<double>(),
              ver["poses"]["translation_mm"]["max"].get<double>(), b["corner_error_px"]["median"].get<double>(),
              b["corner_error_px"]["max"].get<double>(), b["corners"].get<int>());
  EXPECT_LT(std::abs(fx - fx_true), 4 * sigma_fx);
  EXPECT_EQ(b.at("detections_used").get<int>(), 4);
  EXPECT_LT(b.at("corner_error_px").at("median").get<double>(), 0.1);
}

}  // namespace
}  // namespace lfsim::sim
