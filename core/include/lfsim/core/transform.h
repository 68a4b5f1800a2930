// Rigid transforms named by direction (docs/design.md: T_a_b maps frame-b
// coordinates to frame a, p_world = T_world_cam * p_cam) and general affine
// scene transforms. Conventions in one place: docs/conventions.md.
#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace lfsim {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;
using Vec4 = Eigen::Vector4d;
using Mat2 = Eigen::Matrix2d;
using Mat3 = Eigen::Matrix3d;
using Mat4 = Eigen::Matrix4d;

// A proper rigid motion (rotation + translation). Use for poses: T_world_cam.
using Rigid3 = Eigen::Isometry3d;
// A general affine map (Mitsuba's to_world may scale or shear).
using Affine3 = Eigen::Affine3d;

// Mitsuba's camera frame (x left, y up, z forward) to the OpenCV camera frame
// (x right, y down, z forward): T_world_cv = T_world_mitsuba * kMitsubaToOpenCv.
Mat4 mitsuba_to_opencv();

// True when `m` is a rigid motion to `tol` (orthonormal rotation with det +1,
// last row 0 0 0 1).
bool is_rigid(const Mat4& m, double tol = 1e-9);
// Converts, or returns false when `m` is not rigid within tol.
bool to_rigid(const Mat4& m, Rigid3* out, double tol = 1e-9);

// Rotation-vector (axis * angle) exponential and logarithm.
Mat3 so3_exp(const Vec3& omega);
Vec3 so3_log(const Mat3& rotation);
// Angle of the rotation taking a to b, radians.
double rotation_angle_between(const Mat3& a, const Mat3& b);

// Mitsuba's lookat: z toward target, x = normalize(up x z) ("left"),
// y = z x x; origin at `origin`. Throws InputError-free: caller validates.
Mat4 look_at(const Vec3& origin, const Vec3& target, const Vec3& up);

}  // namespace lfsim
