// calibrate and verify on a dataset of ChArUco board images made here
// (boardcalib_images.h: the board warped by each view's homography, 4x
// supersampled): no camera in dataset.json, the board without a pose, so the
// board is the gauge and the intrinsics come from the board views. The
// stated covariances against the true errors (an honest-sigma check) and
// the board corners against truth.json's through verify.
#include <cmath>
#include <cstdio>
#include <filesystem>

#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <opencv2/imgcodecs.hpp>

#include "boardcalib_images.h"
#include "lfsim/calib/calibrate.h"
#include "lfsim/calib/verify.h"
#include "lfsim/core/json.h"
#include "lfsim/formats/calibration.h"
#include "lfsim/formats/dataset.h"
#include "lfsim/formats/truth.h"
#include "scratch_dir.h"

namespace lfsim::calib {
namespace {

namespace fs = std::filesystem;

constexpr int kW = 640, kH = 480;

// View v: the camera 0.42-0.5 m from the board's centre, tilted 20-35 deg
// in a direction that turns with v, rolled. Returns T_board_cam (= T_world_cam).
Rigid3 view_pose(const BoardLayout& b, int v, int views) {
  const Vec3 centre(b.squares_x * b.square / 2, b.squares_y * b.square / 2, 0);
  const double a = 2 * M_PI * v / views, tilt = (20 + 15 * (v % 2)) * M_PI / 180, dist = 0.42 + 0.04 * (v % 3);
  const Vec3 eye = centre + dist * Vec3(std::sin(tilt) * std::cos(a), std::sin(tilt) * std::sin(a), -std::cos(tilt));
  const Vec3 z = (centre - eye).normalized();
  const Vec3 down = Eigen::AngleAxisd(0.25 * std::sin(2 * a), z) * Vec3::UnitY();
  const Vec3 x = down.cross(z).normalized(), y = z.cross(x);
  Rigid3 T = Rigid3::Identity();
  T.linear().col(0) = x, T.linear().col(1) = y, T.linear().col(2) = z;
  T.translation() = eye;
  return T;
}

cv::Matx33d homography(const CameraModel& cam, const Rigid3& T_world_cam) {
  const Rigid3 T = T_world_cam.inverse();  // board -> camera
  const Mat3& R = T.linear();
  const Vec3& t = T.translation();
  const cv::Matx33d K(cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1);
  return K * cv::Matx33d(R(0, 0), R(0, 1), t(0), R(1, 0), R(1, 1), t(1), R(2, 0), R(2, 1), t(2));
}

// dataset.json (no camera, the board without a pose), the images, truth.json.
void write_dataset(const fs::path& dir, const BoardLayout& b, const CameraModel& cam, int views) {
  fs::create_directories(dir / "images");
  formats::Dataset ds;
  formats::Truth truth;
  truth.camera = cam;
  ds.boards.push_back({"board", b, std::nullopt});
  // The board's ArUco markers listed as tags of their dictionary's family,
  // as simulate lists them: calibrate leaves them out (the AprilTag library
  // cannot decode them) and uses the board. A checkerboard: one tag36h11
  // tag of known pose that no view sees (dataset.json needs a tag).
  if (b.is_charuco()) {
    ds.default_family = b.dictionary;
    for (int m = 0; m < b.marker_count(); ++m) ds.markers.push_back({m, b.dictionary, b.marker, std::nullopt});
  } else {
    Rigid3 far = Rigid3::Identity();
    far.translation() = Vec3(5, 5, 5);
    ds.markers.push_back({0, "tag36h11", 0.1, far});
  }
  truth.boards.push_back({"board", b, Rigid3::Identity()});
  for (int v = 0; v < views; ++v) {
    const std::string name = "view_" + std::to_string(v);
    const Rigid3 T = view_pose(b, v, views);
    cv::imwrite((dir / "images" / (name + ".png")).string(), test::render(b, homography(cam, T), kW, kH));
    ds.views.push_back({name, "images/" + name + ".png", {}, std::nullopt, std::nullopt});
    truth.views.push_back({name, T, 0.1 * v, std::nullopt, std::nullopt});
    formats::TruthBoardObservation o{name, 0, -1, {}, {}};
    for (int k = 0; k < b.inner_corner_count(); ++k) {
      o.corners_px.push_back(cam.project(T.inverse() * b.inner_corner(k)));
      o.visible.push_back(o.corners_px.back().has_value());
    }
    truth.board_observations.push_back(o);
  }
  write_json_file_atomic(dir / "dataset.json", formats::to_json(ds));
  write_json_file_atomic(dir / "truth.json", formats::to_json(truth));
}

TEST(BoardPipeline, CharucoOnlyDatasetCalibratesHonestly) {
  const lfsim::test::ScratchDir dir("boardcalib_pipeline");
  const BoardLayout b = test::charuco(7, 5);
  CameraModel cam = CameraModel::pinhole(kW, kH, 600, 598);
  cam.cx = 321.0, cam.cy = 238.5;
  constexpr int kViews = 8;
  write_dataset(dir.path(), b, cam, kViews);

  CalibrateOptions opt;
  opt.quiet = true;
  opt.detector.threads = 2;
  opt.estimate_distortion = false;  // the images are pinhole: fx, fy, cx, cy
  const CalibrationReport rep = calibrate(dir.path(), opt);
  ASSERT_TRUE(rep.failure.empty()) << rep.failure;
  std::printf("%s\n", rep.summary().c_str());
  EXPECT_EQ(rep.views_ok, kViews);
  ASSERT_FALSE(rep.warnings.empty());
  EXPECT_NE(rep.warnings[0].find("DICT_4X4_50"), std::string::npos) << rep.warnings[0];

  const formats::Calibration cal = formats::read_calibration(dir.path() / "calibration.json");
  const Json j = read_json_file(dir.path() / "calibration.json");
  EXPECT_EQ(cal.gauge.type, "board");
  EXPECT_EQ(cal.gauge.board, "board");
  EXPECT_FALSE(j.contains("board_gauge"));
  ASSERT_EQ(j.at("board_detections").size(), static_cast<std::size_t>(kViews));
  // Honest sigma: every view's 6-dof Mahalanobis distance within chi2_6's
  // 99.9 % (22.5), and the focal length within 4 stated sigma.
  double mean_d2 = 0, worst_deg = 0, worst_mm = 0;
  for (int v = 0; v < kViews; ++v) {
    const formats::ViewEstimate& e = cal.views[v];
    ASSERT_TRUE(e.T_world_cam && e.covariance) << e.name << ": " << e.note;
    const Rigid3 tru = view_pose(b, v, kViews);
    Eigen::Matrix<double, 6, 1> d;
    d.head<3>() = so3_log(tru.linear() * e.T_world_cam->linear().transpose());
    d.tail<3>() = tru.translation() - e.T_world_cam->translation();
    const double d2 = d.dot(e.covariance->ldlt().solve(d));
    mean_d2 += d2 / kViews;
    worst_deg = std::max(worst_deg, d.head<3>().norm() * 180 / M_PI);
    worst_mm = std::max(worst_mm, d.tail<3>().norm() * 1e3);
    EXPECT_LT(d2, 22.5) << e.name;
  }
  ASSERT_TRUE(cal.camera.sigma);
  const double z_fx = (cal.camera.model.fx - cam.fx) / (*cal.camera.sigma)[0];
  const double z_cx = (cal.camera.model.cx - cam.cx) / (*cal.camera.sigma)[2];
  std::printf("poses: worst %.4f deg, %.4f mm, mean d2 %.2f; fx %.3f (true %.1f, z %.2f), cx %.3f (z %.2f)\n",
              worst_deg, worst_mm, mean_d2, cal.camera.model.fx, cam.fx, z_fx, cal.camera.model.cx, z_cx);
  EXPECT_LT(std::abs(z_fx), 4);
  EXPECT_LT(std::abs(z_cx), 4);

  VerifyOptions vo;
  vo.quiet = true;
  const VerifyResult vr = verify(dir.path(), vo);
  std::printf("%s", vr.table.c_str());
  const Json& boards = vr.verification.at("boards");
  EXPECT_EQ(boards.at("detections_used").get<int>(), kViews);
  EXPECT_LT(boards.at("corner_error_px").at("median").get<double>(), 0.1);
  EXPECT_LT(boards.at("corner_error_px").at("max").get<double>(), 0.25);
}

// A checkerboard (7 x 6 squares: no symmetry) the same way: numbered from
// its black squares in every view, calibrated, its corners at truth.
TEST(BoardPipeline, CheckerboardDatasetCalibrates) {
  const lfsim::test::ScratchDir dir("boardcalib_checker");
  const BoardLayout b = test::checkerboard(7, 6);
  const CameraModel cam = CameraModel::pinhole(kW, kH, 600, 600);
  constexpr int kViews = 6;
  write_dataset(dir.path(), b, cam, kViews);
  CalibrateOptions opt;
  opt.quiet = true;
  opt.overlays = false;
  opt.detector.threads = 2;
  opt.estimate_distortion = false;
  const CalibrationReport rep = calibrate(dir.path(), opt);
  ASSERT_TRUE(rep.failure.empty()) << rep.failure;
  EXPECT_EQ(rep.views_ok, kViews);
  VerifyOptions vo;
  vo.quiet = true;
  const VerifyResult vr = verify(dir.path(), vo);
  const Json& boards = vr.verification.at("boards");
  std::printf("checkerboard 7x6, %d views: focal error %.4f %%, rotation max %.4f deg; corners median %.4f px, max %.4f px\n",
              kViews, vr.verification["intrinsics"]["focal_error_percent"].get<double>(),
              vr.verification["poses"]["rotation_deg"]["max"].get<double>(),
              boards["corner_error_px"]["median"].get<double>(), boards["corner_error_px"]["max"].get<double>());
  EXPECT_EQ(boards.at("detections_used").get<int>(), kViews);
  EXPECT_EQ(boards.at("corners").get<int>(), kViews * b.inner_corner_count());
  EXPECT_LT(boards.at("corner_error_px").at("median").get<double>(), 0.1);
  EXPECT_LT(vr.verification["poses"]["rotation_deg"]["max"].get<double>(), 0.3);
}

}  // namespace
}  // namespace lfsim::calib
