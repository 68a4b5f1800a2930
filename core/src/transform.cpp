#include "lfsim/core/transform.h"

#include <cmath>

namespace lfsim {

Mat4 mitsuba_to_opencv() {
  Mat4 m = Mat4::Identity();
  m(0, 0) = -1.0;
  m(1, 1) = -1.0;
  return m;
}

bool is_rigid(const Mat4& m, double tol) {
  const Mat3 r = m.topLeftCorner<3, 3>();
  if ((r.transpose() * r - Mat3::Identity()).cwiseAbs().maxCoeff() > tol) return false;
  if (std::abs(r.determinant() - 1.0) > tol) return false;
  return std::abs(m(3, 0)) <= tol && std::abs(m(3, 1)) <= tol && std::abs(m(3, 2)) <= tol &&
         std::abs(m(3, 3) - 1.0) <= tol;
}

bool to_rigid(const Mat4& m, Rigid3* out, double tol) {
  if (!is_rigid(m, tol)) return false;
  out->setIdentity();
  out->linear() = m.topLeftCorner<3, 3>();
  out->translation() = m.topRightCorner<3, 1>();
  return true;
}

Mat3 so3_exp(const Vec3& omega) {
  const double theta = omega.norm();
  if (theta < 1e-12) {
    Mat3 w;
    w << 0, -omega.z(), omega.y(), omega.z(), 0, -omega.x(), -omega.y(), omega.x(), 0;
    return Mat3::Identity() + w;
  }
  return Eigen::AngleAxisd(theta, omega / theta).toRotationMatrix();
}

Vec3 so3_log(const Mat3& rotation) {
  const Eigen::AngleAxisd aa(rotation);
  return aa.axis() * aa.angle();
}

double rotation_angle_between(const Mat3& a, const Mat3& b) {
  return Eigen::AngleAxisd(a.transpose() * b).angle();
}

Mat4 look_at(const Vec3& origin, const Vec3& target, const Vec3& up) {
  const Vec3 dir = (target - origin).normalized();
  const Vec3 left = up.cross(dir).normalized();
  const Vec3 new_up = dir.cross(left);
  Mat4 m = Mat4::Identity();
  m.block<3, 1>(0, 0) = left;
  m.block<3, 1>(0, 1) = new_up;
  m.block<3, 1>(0, 2) = dir;
  m.block<3, 1>(0, 3) = origin;
  return m;
}

}  // namespace lfsim
