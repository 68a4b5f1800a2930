// Mitsuba's lookat (also the frame of the OpenCV sensor's lookat), written
// out for tests so that they do not trust the loader's transform code:
// columns z = toward the target, x = normalize(up x z), y = z x x.
#pragma once

#include "lfsim/core/transform.h"

namespace lfsim::test {

inline Rigid3 lookat_frame(const Vec3& origin, const Vec3& target, const Vec3& up) {
  const Vec3 z = (target - origin).normalized();
  const Vec3 x = up.cross(z).normalized();
  const Vec3 y = z.cross(x);
  Rigid3 T = Rigid3::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = y;
  T.linear().col(2) = z;
  T.translation() = origin;
  return T;
}

}  // namespace lfsim::test
