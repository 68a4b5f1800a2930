// Poses for synthetic calibration problems: a pose from its parts, a camera
// looking at a point (OpenCV axes), and Gaussian 3-vectors (perturbations).
#pragma once

#include <random>

#include "lfsim/core/transform.h"

namespace lfsim::test {

inline Rigid3 make_pose(const Mat3& R, const Vec3& t) {
  Rigid3 T = Rigid3::Identity();
  T.linear() = R;
  T.translation() = t;
  return T;
}

// OpenCV-style frame at `centre` looking at `target`: z forward, y along `down`.
inline Mat3 look_rotation(const Vec3& centre, const Vec3& target, const Vec3& down) {
  const Vec3 z = (target - centre).normalized();
  const Vec3 y = (down - down.dot(z) * z).normalized();
  Mat3 R;
  R.col(0) = y.cross(z);
  R.col(1) = y;
  R.col(2) = z;
  return R;
}

// Three draws in x, y, z order (each a separate statement: argument
// evaluation order is unspecified, and the draws must not depend on it).
inline Vec3 gauss3(std::mt19937_64& rng, double sigma) {
  std::normal_distribution<double> n(0.0, sigma);
  const double x = n(rng), y = n(rng), z = n(rng);
  return Vec3(x, y, z);
}

}  // namespace lfsim::test
