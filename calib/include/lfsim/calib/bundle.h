// Bundle adjustment with Ceres: camera poses, optionally intrinsics and
// distortion, tag poses (unknown marker map) and mirror planes, robust loss,
// and a covariance for every estimated block (ceres::Covariance).
//
// Pose parameterisation and covariance convention (docs/design.md): each camera is
// (R_world_cam, c) with c the centre in the world frame; the covariance is
// that of delta = (omega in rad, v in m) in the world frame with
// R_true = Exp(omega) R_est and c_true = c_est + v. Tag poses likewise
// (R_world_tag, origin). A mirror plane's covariance is over (n, d) in
// ambient coordinates (4x4, rank 3).
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "lfsim/calib/types.h"
#include "lfsim/core/camera.h"

namespace lfsim::calib {

struct BundleObservation {
  int view = 0;    // index into BundleProblem::T_world_cam
  int tag = 0;     // index into BundleProblem::T_world_tag
  int facet = -1;  // index into BundleProblem::facets; -1: direct view
  // 0..3 (tag_corners order), or, for a tag with tag_points, an index
  // into them (a board's inner-corner id).
  int corner = 0;
  Vec2 px;         // OpenCV pixels, unflipped image
  // Relative weight, 1 / (this corner's sigma in units of the common sigma):
  // residuals are multiplied by it, so sigma_px is the scale of a weight-1 corner.
  double weight = 1.0;
  // Index into BundleProblem::group_sqrt_info, or -1. A group is the four
  // corners (0..3, in order, consecutive) of one detection, whose errors are
  // correlated; its 8 residuals (x0, y0, ..., y3) are whitened together by
  // the group's square-root information and `weight` is not used. The
  // robust loss then acts on the group's whole squared norm: one bad corner
  // down-weights its detection.
  int group = -1;
};

struct BundleProblem {
  CameraModel camera;
  std::vector<Rigid3> T_world_cam;  // initial values, one per view
  std::vector<Rigid3> T_world_tag;  // one per tag
  std::vector<double> tag_size;     // one per tag
  // The known points of each tag in its own frame: empty (or empty for a
  // tag) = its 4 corners, tag_corners(tag_size). A board (core/board.h) is
  // one rigid object with its inner corners here, observed by corner id.
  // Its tag_size only needs to be positive (it is not used).
  std::vector<std::vector<Vec3>> tag_points;
  std::vector<Plane> facets;        // initial planes
  std::vector<BundleObservation> observations;
  // S with S^T S = inverse corner covariance, in units of the common sigma.
  std::vector<Eigen::Matrix<double, 8, 8>> group_sqrt_info;
};

struct BundleOptions {
  bool estimate_intrinsics = false;  // fx, fy, cx, cy
  // Which of (k1, k2, p1, p2, k3) are estimated (only with estimate_intrinsics).
  std::array<bool, 5> estimate_distortion{false, false, false, false, false};
  bool estimate_tags = false;  // tag poses (unknown marker map)
  int gauge_tag = -1;          // with estimate_tags: this tag's pose is held fixed (or held_tags)
  // With estimate_tags: tags whose poses are given (a partial marker map),
  // held fixed; they fix the world frame, so no gauge_tag is needed.
  std::vector<int> held_tags;
  // > 0: covariances are scaled by fixed_sigma_px^2 instead of the posterior
  // variance: the observation weights are absolute (a weight-1 corner has
  // this sigma), as when the noise model takes its priors (noise_model.h).
  double fixed_sigma_px = 0;
  bool estimate_facets = false;
  bool estimate_views = true;  // false: camera poses fixed (e.g. facet-only refinement)
  std::string loss = "huber";  // "none", "huber", "cauchy"
  double loss_scale_px = 1.0;  // where the robust loss starts to bend
  bool analytic_derivatives = true;  // false: ceres::AutoDiffCostFunction
  bool covariance = true;
  int max_iterations = 200;
  int threads = 1;  // kept for the interface: solver and covariance run on one thread (bit-identical results)
  void Check() const;
};

struct BundleResult {
  Status status = Status::kInsufficient;
  std::string message;  // solver report, or why the status is not ok
  CameraModel camera;
  // 9x9 over (fx, fy, cx, cy, k1, k2, p1, p2, k3); zero rows/columns for fixed ones.
  Eigen::Matrix<double, 9, 9> camera_covariance = Eigen::Matrix<double, 9, 9>::Zero();
  std::vector<Rigid3> T_world_cam;
  std::vector<Mat6> view_covariance;
  std::vector<Status> view_status;
  std::vector<double> view_rms_px;  // per view reprojection RMS (unweighted)
  std::vector<Rigid3> T_world_tag;
  std::vector<Mat6> tag_covariance;
  // kInsufficient: an estimated tag with fewer than 4 usable corners (held at
  // its initial pose); the gauge tag and held or fixed tags report kOk.
  std::vector<Status> tag_status;
  std::vector<Plane> facets;
  std::vector<Eigen::Matrix4d> facet_covariance;
  std::vector<Status> facet_status;
  double rms_px = 0;          // all observations
  double sigma_px = 0;        // posterior scale of a weight-1 residual, sqrt(sum (w r)^2 / (m - p)); scales covariances
  // The covariance step succeeded. Where it did not, and for a block whose
  // status is kIllConditioned, the covariance above is unknown (its zeros
  // state nothing): calibration.json writes null for it, never zero.
  bool covariance_known = false;
  int iterations = 0;
  int residuals = 0, parameters = 0;
  double seconds = 0;
  double solve_seconds = 0, covariance_seconds = 0;  // parts of seconds
};

// Precision: the problem is centred (the mean camera centre subtracted from
// every position) before solving and restored afterwards, so a world origin
// far from the scene costs no digits.
BundleResult bundle_adjust(const BundleProblem& problem, const BundleOptions& options);

}  // namespace lfsim::calib
