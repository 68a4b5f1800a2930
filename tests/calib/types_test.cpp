// Mirror reflection matrix against its defining properties.
#include <gtest/gtest.h>

#include "lfsim/calib/types.h"

namespace lfsim::calib {
namespace {

TEST(Reflection, FixesPlanePointsAndIsAnInvolution) {
  Plane p;
  p.n = Vec3(1, 2, 2) / 3.0;
  p.d = 0.7;
  const Mat4 m = reflection(p);
  const Vec3 on_plane = p.n * p.d + Vec3(2, -1, 0).normalized().cross(p.n) * 0.3;
  EXPECT_LT(((m * on_plane.homogeneous()).head<3>() - on_plane).norm(), 1e-12);
  const Vec3 off = on_plane + 0.25 * p.n;
  EXPECT_LT(((m * off.homogeneous()).head<3>() - (on_plane - 0.25 * p.n)).norm(), 1e-12);
  EXPECT_LT((m * m - Mat4::Identity()).norm(), 1e-12);
  const Mat3 linear = m.topLeftCorner<3, 3>();
  EXPECT_NEAR(linear.determinant(), -1.0, 1e-12);
}

}  // namespace
}  // namespace lfsim::calib
