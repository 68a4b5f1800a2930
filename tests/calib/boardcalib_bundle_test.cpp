// A board as one rigid object of the bundle adjustment (BundleProblem::
// tag_points): exact synthetic projections of its inner corners recovered
// from perturbed starting values, with known and unknown intrinsics, and
// its stated covariances against a Monte-Carlo spread at small noise.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "bundle_problems.h"

#include <Eigen/Dense>

#include "lfsim/calib/bundle.h"
#include "lfsim/core/apriltag.h"
#include "lfsim/core/error.h"

namespace lfsim::calib {
namespace {

using test::kDeg;
using test::look_rotation;
using test::make_pose;
using test::perturb;

// Inner corners of a squares_x x squares_y board, id r * (squares_x - 1) + c
// at ((c + 1) s, (r + 1) s, 0) (core/board.h), written out here.
std::vector<Vec3> board_points(int squares_x, int squares_y, double s) {
  std::vector<Vec3> pts;
  for (int r = 0; r + 1 < squares_y; ++r)
    for (int c = 0; c + 1 < squares_x; ++c) pts.emplace_back((c + 1) * s, (r + 1) * s, 0.0);
  return pts;
}

// One 9 x 7 board (3 cm squares) at the world origin seen by `views`
// cameras 0.45-0.6 m away with tilts up to ~35 deg, through a distorting
// 640 x 480 camera; every corner inside the image observed.
BundleProblem board_problem(int views) {
  BundleProblem pb;
  pb.camera = CameraModel::pinhole(640, 480, 520, 518);
  pb.camera.cx = 322.5, pb.camera.cy = 236.0;
  pb.camera.dist = {-0.12, 0.05, 0.0008, -0.0005, 0.0};
  pb.T_world_tag = {Rigid3::Identity()};
  pb.tag_size = {0.03};
  pb.tag_points = {board_points(9, 7, 0.03)};
  const Vec3 centre(0.15, 0.12, 0);
  for (int v = 0; v < views; ++v) {
    const double a = 2 * M_PI * v / views;
    const double tilt = (20 + 15 * (v % 2)) * kDeg;
    const double dist = 0.45 + 0.05 * (v % 3);
    const Vec3 eye = centre + dist * Vec3(std::sin(tilt) * std::cos(a), std::sin(tilt) * std::sin(a), -std::cos(tilt));
    const Vec3 down = Eigen::AngleAxisd(0.3 * std::sin(3 * a), Vec3::UnitZ()) * Vec3::UnitY();
    pb.T_world_cam.push_back(make_pose(look_rotation(eye, centre, down), eye));
  }
  for (int v = 0; v < views; ++v)
    for (int k = 0; k < static_cast<int>(pb.tag_points[0].size()); ++k) {
      const auto q = pb.camera.project(pb.T_world_cam[v].inverse() * pb.tag_points[0][k]);
      if (q && q->x() > 2 && q->y() > 2 && q->x() < 637 && q->y() < 477)
        pb.observations.push_back({v, 0, -1, k, *q});
    }
  return pb;
}

double intrinsics_err(const CameraModel& a, const CameraModel& b) {
  double e = std::abs(a.fx - b.fx) + std::abs(a.fy - b.fy) + std::abs(a.cx - b.cx) + std::abs(a.cy - b.cy);
  for (int i = 0; i < 5; ++i) e += 100 * std::abs(a.dist[i] - b.dist[i]);
  return e;
}

BundleOptions board_options(bool intrinsics) {
  BundleOptions opt;
  opt.estimate_tags = true;
  opt.gauge_tag = 0;  // the board fixes the world frame
  opt.estimate_intrinsics = intrinsics;
  if (intrinsics) opt.estimate_distortion = {true, true, true, true, false};
  opt.loss = "none";
  return opt;
}

TEST(BoardBundle, ExactProjectionsRecoveredWithUnknownIntrinsics) {
  const BundleProblem truth = board_problem(8);
  ASSERT_EQ(truth.observations.size(), 8u * 48u);  // every corner in every view
  BundleProblem pb = truth;
  std::mt19937_64 rng(5);
  for (Rigid3& T : pb.T_world_cam) T = perturb(T, rng, 2 * kDeg, 0.02);
  pb.camera.fx *= 1.04, pb.camera.fy *= 0.97, pb.camera.cx += 6, pb.camera.cy -= 4;
  pb.camera.dist = {0, 0, 0, 0, 0};
  const BundleResult r = bundle_adjust(pb, board_options(true));
  ASSERT_EQ(r.status, Status::kOk) << r.message;
  EXPECT_LT(r.rms_px, 1e-8);
  EXPECT_LT(intrinsics_err(r.camera, truth.camera), 1e-6);
  for (std::size_t v = 0; v < truth.T_world_cam.size(); ++v) {
    EXPECT_LT(rotation_angle_between(r.T_world_cam[v].linear(), truth.T_world_cam[v].linear()), 1e-9) << v;
    EXPECT_LT((r.T_world_cam[v].translation() - truth.T_world_cam[v].translation()).norm(), 1e-9) << v;
  }
  EXPECT_TRUE(r.T_world_tag[0].isApprox(Rigid3::Identity()));  // the gauge held
}

// A board estimated next to a tag whose pose is given (held): the board's
// pose, 30 cm to the side and turned, recovered from a perturbed start.
TEST(BoardBundle, BoardPoseEstimatedAgainstAHeldTag) {
  BundleProblem pb = board_problem(6);
  const Rigid3 T_world_board =
      make_pose(Eigen::AngleAxisd(0.2, Vec3(0.3, 1, 0.2).normalized()).toRotationMatrix(), Vec3(0.02, -0.01, 0.01));
  pb.T_world_tag = {Rigid3::Identity(), T_world_board};
  pb.tag_size = {0.08, 0.03};
  pb.tag_points = {{}, board_points(9, 7, 0.03)};  // tag 0: its 4 corners
  pb.observations.clear();
  for (int v = 0; v < 6; ++v) {
    for (int k = 0; k < 4; ++k)
      pb.observations.push_back(
          {v, 0, -1, k, *pb.camera.project(pb.T_world_cam[v].inverse() * tag_corners(0.08)[k])});
    for (int k = 0; k < 48; ++k)
      if (const auto q = pb.camera.project(pb.T_world_cam[v].inverse() * (T_world_board * pb.tag_points[1][k])))
        pb.observations.push_back({v, 1, -1, k, *q});
  }
  const BundleProblem truth = pb;
  std::mt19937_64 rng(7);
  pb.T_world_tag[1] = perturb(pb.T_world_tag[1], rng, 3 * kDeg, 0.02);
  for (Rigid3& T : pb.T_world_cam) T = perturb(T, rng, 1 * kDeg, 0.01);
  BundleOptions opt;
  opt.estimate_tags = true;
  opt.held_tags = {0};
  opt.loss = "none";
  const BundleResult r = bundle_adjust(pb, opt);
  ASSERT_EQ(r.status, Status::kOk) << r.message;
  EXPECT_EQ(r.tag_status[1], Status::kOk);
  EXPECT_LT(rotation_angle_between(r.T_world_tag[1].linear(), T_world_board.linear()), 1e-9);
  EXPECT_LT((r.T_world_tag[1].translation() - T_world_board.translation()).norm(), 1e-9);
  EXPECT_TRUE(r.T_world_tag[0].isApprox(truth.T_world_tag[0], 0));
}

TEST(BoardBundle, CornerIdBeyondTheBoardIsRefused) {
  BundleProblem pb = board_problem(3);
  pb.observations[0].corner = 48;
  EXPECT_THROW(bundle_adjust(pb, board_options(false)), InputError);
  pb.observations[0].corner = 47;
  pb.tag_points.push_back({});  // one point set per tag, no more
  EXPECT_THROW(bundle_adjust(pb, board_options(false)), InputError);
}

// The stated covariances against the spread of 60 solves with 0.02 px
// noise (the covariance scaled by that sigma, fixed_sigma_px): the mean
// squared Mahalanobis distance of a view's pose (6 dof) and the z-scores
// of fx and k1.
TEST(BoardBundle, CovarianceMatchesMonteCarloSpread) {
  constexpr double kSigma = 0.02;
  constexpr int kTrials = 60;
  const BundleProblem truth = board_problem(6);
  BundleOptions opt = board_options(true);
  opt.fixed_sigma_px = kSigma;
  std::mt19937_64 rng(11);
  std::normal_distribution<double> n(0.0, kSigma);
  double d2_view = 0, z2_fx = 0, z2_k1 = 0, stated_fx = 0;
  for (int t = 0; t < kTrials; ++t) {
    BundleProblem pb = truth;
    for (BundleObservation& o : pb.observations) o.px += Vec2(n(rng), n(rng));
    const BundleResult r = bundle_adjust(pb, opt);
    ASSERT_EQ(r.status, Status::kOk) << r.message;
    Eigen::Matrix<double, 6, 1> d;
    d.head<3>() = so3_log(truth.T_world_cam[2].linear() * r.T_world_cam[2].linear().transpose());
    d.tail<3>() = truth.T_world_cam[2].translation() - r.T_world_cam[2].translation();
    d2_view += d.dot(r.view_covariance[2].ldlt().solve(d)) / kTrials;
    z2_fx += std::pow(r.camera.fx - truth.camera.fx, 2) / r.camera_covariance(0, 0) / kTrials;
    z2_k1 += std::pow(r.camera.dist[0] - truth.camera.dist[0], 2) / r.camera_covariance(4, 4) / kTrials;
    stated_fx = std::sqrt(r.camera_covariance(0, 0));
  }
  std::printf("board bundle, %d trials at %.2f px: mean d2(view 2) %.2f (6 expected), z2(fx) %.2f, z2(k1) %.2f, "
              "stated sigma fx %.4f px\n",
              kTrials, kSigma, d2_view, z2_fx, z2_k1, stated_fx);
  // The means of 60 draws: chi2_6 / 60 has sd 0.45, chi2_1 / 60 sd 0.18 (3 sd allowed).
  EXPECT_NEAR(d2_view, 6.0, 1.35);
  EXPECT_NEAR(z2_fx, 1.0, 0.55);
  EXPECT_NEAR(z2_k1, 1.0, 0.55);
}

}  // namespace
}  // namespace lfsim::calib
