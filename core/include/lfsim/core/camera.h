// The one camera model (docs/design.md): OpenCV pinhole K = [fx 0 cx; 0 fy cy; 0 0 1]
// with Brown-Conrady distortion (k1, k2, p1, p2, k3) exactly as
// cv::projectPoints. Pixels in the OpenCV convention: the centre of pixel
// (row i, column j) is at (x=j, y=i). Camera frame x right, y down, z forward.
//
// Every module (ray generation, ground truth, calibration, slabs) projects and
// unprojects through this class. The one other copy of the distortion formula
// is the bundle adjustment's templated one (lfsim/calib/internal/bundle_costs.h
// under calib/include), which Ceres differentiates automatically;
// tests/calib/bundle_costs_test.cpp holds it to this implementation.
//
// Valid radius: the radial factor r_d = r (1 + k1 r^2 + k2 r^4 + k3 r^6) of the
// undistorted normalised radius r stops increasing at some r_max (infinity when
// it never does). Points beyond r_max would fold back into the image, so
// project() rejects them and unproject() only searches r <= r_max.
#pragma once

#include <array>
#include <optional>

#include <Eigen/Core>

#include "lfsim/core/transform.h"

namespace lfsim {

struct CameraModel {
  int width = 0;
  int height = 0;
  double fx = 0, fy = 0, cx = 0, cy = 0;
  std::array<double, 5> dist{0, 0, 0, 0, 0};  // k1, k2, p1, p2, k3

  // Throws InputError unless width, height > 0, fx, fy > 0 and finite values.
  void Check() const;
  bool has_distortion() const;

  // Largest undistorted normalised radius (sqrt(x^2+y^2) with x = X/Z) where
  // d r_d / d r > 0 still holds; +infinity when the radial map is monotonic.
  double valid_radius() const;

  // Normalised undistorted (x, y) -> normalised distorted coordinates, with
  // optional Jacobian d(distorted)/d(undistorted).
  Vec2 distort(const Vec2& xy, Mat2* dd_dxy = nullptr) const;
  // Inverse of distort(): Newton with backtracking from the radial-only
  // solution (path following as a fallback for strong tangential terms);
  // residual below 1e-9 px (in pixel units through fx, fy) or nullopt when the
  // point has no preimage inside the valid radius.
  std::optional<Vec2> undistort(const Vec2& distorted) const;

  // Camera-frame point -> pixel. nullopt when z <= 0 or the point lies beyond
  // the valid radius. Jacobians (optional): dq_dp (2x3) with respect to the
  // point, dq_dintrinsics (2x9) with respect to (fx, fy, cx, cy, k1, k2, p1, p2, k3).
  std::optional<Vec2> project(const Vec3& p_cam,
                              Eigen::Matrix<double, 2, 3>* dq_dp = nullptr,
                              Eigen::Matrix<double, 2, 9>* dq_dintrinsics = nullptr) const;
  // Projection without the valid-radius and z checks (for solvers that must
  // see a smooth function); identical to cv::projectPoints.
  Vec2 project_unchecked(const Vec3& p_cam) const;

  // Pixel -> unit-length ray direction in the camera frame (z > 0). nullopt
  // when the pixel has no preimage inside the valid radius.
  std::optional<Vec3> unproject(const Vec2& pixel) const;
  // Pixel -> normalised undistorted (x, y) at z = 1.
  std::optional<Vec2> unproject_normalized(const Vec2& pixel) const;

  // Centred principal point helper: cx = W/2 - 0.5 (OpenCV pixel centres).
  static CameraModel pinhole(int width, int height, double fx, double fy);
};

}  // namespace lfsim
