// The gate of `lfsim lightfield build` on a small calibrated grid of the tag
// room: with truth.json, a calibration that fails verification (one view
// moved 5 cm) refuses the build naming the failed check, and --force builds
// it recorded as FORCED; without truth.json (a "real photo" dataset), a view
// whose covariance is too loose (scaled 1e6), or a limit too tight, refuses
// naming the view, a null covariance refuses, the real covariance passes;
// the gate's ray error agrees with a Monte Carlo sampling of poses from the
// covariance.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>

#include <Eigen/Eigenvalues>

#include "lfsim/core/json.h"
#include "lfsim/formats/calibration.h"
#include "lfsim/lightfield/capture.h"
#include "run_lfsim.h"
#include "scratch_dir.h"
#include "shared_folder.h"

namespace lfsim {
namespace {

namespace fs = std::filesystem;
using test::run_lfsim;
using test::ScratchDir;

// A 3x3 grid at 10 cm, 320x240, direct lighting, 4 spp: simulated and
// calibrated once for all of the suite's test processes (ctest runs each
// test in its own), in a shared folder (tests/common/shared_folder.h) that
// is only read; every test works on its own copy.
class Gate : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    const std::string rig =
        "scene: tagroom\nrender: {spp: 4, integrator: direct, seed: 1}\n"
        "camera: {width: 320, height: 240, fx: 300, fy: 300}\n"
        "path: {type: grid, rows: 3, columns: 3, spacing: 0.1, centre: [0, 1.45, 1.35], target: [0, 0.95, -0.6],"
        " up: [0, 1, 0], aim: parallel}\n";
    master_ = test::shared_folder("gate_master", "lfsim simulate rig.yaml -o ds -q; lfsim calibrate ds -q\n" + rig,
                            [&](const fs::path& d) {
                              fs::create_directories(d);
                              std::ofstream(d / "rig.yaml") << rig;
                              auto r = run_lfsim({"simulate", (d / "rig.yaml").string(), "-o", (d / "ds").string(), "-q"}, d);
                              EXPECT_EQ(r.exit_code, 0) << r.err;
                              if (r.exit_code != 0) return false;
                              r = run_lfsim({"calibrate", (d / "ds").string(), "-q"}, d);
                              EXPECT_EQ(r.exit_code, 0) << r.err;
                              return r.exit_code == 0;
                            });
  }
  // A copy of the calibrated dataset in this test's folder.
  fs::path copy(const ScratchDir& dir) const {
    const fs::path ds = dir.path() / "ds";
    fs::copy(master_ / "ds", ds, fs::copy_options::recursive);
    return ds;
  }
  static inline fs::path master_;
};

// At this size the calibrated positions are off by ~2 mm (median), over
// verify's default 1 mm: the gate is run with the median relaxed, which also
// checks that the thresholds reach the gate.
const std::vector<std::string> kRelaxed = {"--threshold", "translation_mm_median=5"};

std::vector<std::string> build_args(const fs::path& ds, const fs::path& slab, std::vector<std::string> extra = {}) {
  std::vector<std::string> a = {"lightfield", "build", ds.string(), "-o", slab.string(), "-q"};
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

void edit_calibration(const fs::path& ds, const std::function<void(Json&)>& edit) {
  Json j = read_json_file(ds / "calibration.json");
  edit(j);
  std::ofstream(ds / "calibration.json") << j.dump(2);
}

TEST_F(Gate, FailedVerificationRefusesTheBuildAndForceRecordsIt) {
  const ScratchDir dir("gate_verify");
  const fs::path ds = copy(dir), logs = dir.path();
  std::vector<std::string> relaxed = kRelaxed;
  // The calibration as it is passes.
  auto r = run_lfsim(build_args(ds, logs / "ok.slab", relaxed), logs);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = run_lfsim({"lightfield", "info", (logs / "ok.slab").string()}, logs);
  EXPECT_EQ(r.out.find("FORCED"), std::string::npos) << r.out;

  // One view moved 5 cm along its optical axis (off the camera plane, so the
  // views still form a grid): verification fails on the largest position error.
  edit_calibration(ds, [](Json& j) {
    Json& T = j["views"][4]["T_world_cam"];
    for (int r = 0; r < 3; ++r) T[r][3] = T[r][3].get<double>() + 0.05 * T[r][2].get<double>();
  });
  r = run_lfsim(build_args(ds, logs / "bad.slab", relaxed), logs);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("verification failed: translation_mm_max"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("nothing was built"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(logs / "bad.slab"));

  relaxed.push_back("--force");
  r = run_lfsim(build_args(ds, logs / "bad.slab", relaxed), logs);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = run_lfsim({"lightfield", "info", (logs / "bad.slab").string()}, logs);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("FORCED"), std::string::npos) << r.out;
  r = run_lfsim({"lightfield", "info", (logs / "bad.slab").string(), "--json"}, logs);
  const Json info = Json::parse(r.out);
  EXPECT_TRUE(info["build"]["forced"].get<bool>());
  EXPECT_EQ(info["build"]["gate"]["type"], "verification");
  EXPECT_FALSE(info["build"]["gate"]["passed"].get<bool>());
}

TEST_F(Gate, WithoutTruthALooseCovarianceRefusesTheBuildNamingTheView) {
  const ScratchDir dir("gate_cov");
  const fs::path ds = copy(dir), logs = dir.path();
  fs::remove(ds / "truth.json");  // a "real photo" dataset

  // The real covariances pass; the slab records the covariance gate.
  auto r = run_lfsim({"lightfield", "build", ds.string(), "-o", (logs / "ok.slab").string()}, logs);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.err.find("gate: pose covariances"), std::string::npos) << r.err;
  r = run_lfsim({"lightfield", "info", (logs / "ok.slab").string(), "--json"}, logs);
  const Json info = Json::parse(r.out);
  const Json& g = info["build"]["gate"];
  EXPECT_EQ(g["type"], "covariance");
  EXPECT_TRUE(g["passed"].get<bool>());
  EXPECT_FALSE(info["build"]["forced"].get<bool>());
  EXPECT_EQ(g["max_ray_error_px"].get<double>(), 0.5);
  ASSERT_EQ(g["views"].size(), 9u);
  double worst = 0;
  for (const Json& v : g["views"]) {
    EXPECT_TRUE(v["passed"].get<bool>());
    worst = std::max(worst, v["ray_error_px"].get<double>());
  }
  EXPECT_GT(worst, 0.01);  // a real uncertainty, not zero

  // A limit under the real errors refuses every view, each named with its value.
  r = run_lfsim(build_args(ds, logs / "tight.slab", {"--max-ray-error-px", "0.001"}), logs);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  for (int i = 0; i < 9; ++i)
    EXPECT_NE(r.err.find("refused view_00" + std::to_string(i) + ": ray error "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("> 0.001 px"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(logs / "tight.slab"));

  // One view's covariance scaled by 1e6 (its sigma by 1e3): that view alone is refused.
  edit_calibration(ds, [](Json& j) {
    for (Json& row : j["views"][2]["covariance"])
      for (Json& x : row) x = x.get<double>() * 1e6;
  });
  r = run_lfsim(build_args(ds, logs / "loose.slab"), logs);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("refused view_002: ray error"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("1 of 9 views over the limit"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("refused view_001"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(logs / "loose.slab"));
  // --force builds it, recorded.
  r = run_lfsim(build_args(ds, logs / "loose.slab", {"--force"}), logs);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = run_lfsim({"lightfield", "info", (logs / "loose.slab").string()}, logs);
  EXPECT_NE(r.out.find("FORCED"), std::string::npos) << r.out;

  // A null covariance (undetermined) is refused too.
  edit_calibration(ds, [](Json& j) {
    for (Json& row : j["views"][2]["covariance"])
      for (Json& x : row) x = x.get<double>() * 1e-6;
    j["views"][7]["covariance"] = nullptr;
  });
  r = run_lfsim(build_args(ds, logs / "null.slab"), logs);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("refused view_007: no pose covariance (null: undetermined)"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("refused view_002"), std::string::npos) << r.err;
}

Mat3 so3(const Vec3& w) {
  const double a = w.norm();
  if (a < 1e-15) return Mat3::Identity();
  return Eigen::AngleAxisd(a, w / a).toRotationMatrix();
}

// The gate's ray error against Monte Carlo: poses drawn from each view's
// covariance (R = Exp(omega) R_est, c = c_est + v), the focal-plane points at
// the image centre and corners projected through each, the spread's largest
// standard deviation over the five points.
TEST_F(Gate, RayErrorAgreesWithMonteCarloSamplingOfThePoses) {
  const ScratchDir dir("gate_mc");
  const fs::path ds = copy(dir);
  fs::remove(ds / "truth.json");
  lightfield::Capture cap = lightfield::capture_from_dataset(ds, lightfield::PoseSource::kCalibration);
  const lightfield::CovarianceGate g = lightfield::covariance_gate(ds, {}, 0.5, std::nullopt, cap);
  EXPECT_TRUE(g.passed);
  const Json& gate = cap.gate;
  const double depth = gate["focal_depth_m"].get<double>();
  // No --focal-depth: the mean depth of the marker corners in front of the
  // cameras; the tag room's back wall is 1.5 m behind the origin, the grid at z = 1.35.
  EXPECT_EQ(gate["focal_depth_source"], "mean depth of the scene points");
  EXPECT_GT(depth, 1.0);
  EXPECT_LT(depth, 3.5);
  const formats::Calibration cal = formats::read_calibration(ds / "calibration.json");
  const CameraModel& K = cal.camera.model;
  std::mt19937_64 rng(11);
  std::normal_distribution<double> normal;
  const int samples = 20000;
  for (const int vi : {0, 4, 8}) {
    const formats::ViewEstimate& v = cal.views[vi];
    ASSERT_EQ(gate["views"][vi]["name"], v.name);
    const double gate_px = gate["views"][vi]["ray_error_px"].get<double>();
    // A square root of the covariance (it may be only semi-definite).
    const Eigen::SelfAdjointEigenSolver<formats::Mat6> es(*v.covariance);
    const formats::Mat6 L = es.eigenvectors() * es.eigenvalues().cwiseMax(0).cwiseSqrt().asDiagonal();
    const Mat3 R = v.T_world_cam->linear();
    const Vec3 c = v.T_world_cam->translation();
    const double W = K.width - 1, H = K.height - 1;
    double worst = 0;
    for (const Vec2& px : {Vec2(W / 2, H / 2), Vec2(0, 0), Vec2(W, 0), Vec2(W, H), Vec2(0, H)}) {
      const Vec2 xy = *K.unproject_normalized(px);
      const Vec3 P = *v.T_world_cam * Vec3(xy.x() * depth, xy.y() * depth, depth);
      Vec2 mean = Vec2::Zero();
      Mat2 second = Mat2::Zero();
      for (int s = 0; s < samples; ++s) {
        Eigen::Matrix<double, 6, 1> z;
        for (int k = 0; k < 6; ++k) z(k) = normal(rng);
        const Eigen::Matrix<double, 6, 1> delta = L * z;
        const Mat3 Rs = so3(delta.head<3>()) * R;
        const Vec3 cs = c + delta.tail<3>();
        const Vec2 q = *K.project(Rs.transpose() * (P - cs)) - px;
        mean += q;
        second += q * q.transpose();
      }
      mean /= samples;
      const Mat2 cov = second / samples - mean * mean.transpose();
      const Eigen::SelfAdjointEigenSolver<Mat2> e2(cov);
      worst = std::max(worst, std::sqrt(e2.eigenvalues()(1)));
    }
    std::printf("%s: gate ray error %.4f px, Monte Carlo (%d poses) %.4f px\n", v.name.c_str(), gate_px, samples, worst);
    EXPECT_NEAR(gate_px, worst, 0.05 * worst) << v.name;
  }
  // --focal-depth is used when given, and recorded.
  lightfield::Capture cap2 = lightfield::capture_from_dataset(ds, lightfield::PoseSource::kCalibration);
  (void)lightfield::covariance_gate(ds, {}, 0.5, 7.5, cap2);
  EXPECT_EQ(cap2.gate["focal_depth_m"].get<double>(), 7.5);
  EXPECT_EQ(cap2.gate["focal_depth_source"], "option");
}

}  // namespace
}  // namespace lfsim
