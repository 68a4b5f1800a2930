// Sample warps from the unit square.
#pragma once

#include <cmath>

#include "lfsim/render/types.h"

namespace lfsim::render {

// Concentric disk mapping (Shirley-Chiu), then Malley's method.
inline Vec2 square_to_disk_concentric(const Vec2& u) {
  const double x = 2 * u.x() - 1, y = 2 * u.y() - 1;
  if (x == 0 && y == 0) return Vec2::Zero();
  double r, phi;
  if (std::abs(x) > std::abs(y)) {
    r = x;
    phi = (kPi / 4) * (y / x);
  } else {
    r = y;
    phi = (kPi / 2) - (kPi / 4) * (x / y);
  }
  return Vec2(r * std::cos(phi), r * std::sin(phi));
}
inline Vec3 square_to_cosine_hemisphere(const Vec2& u) {
  const Vec2 d = square_to_disk_concentric(u);
  const double z = std::sqrt(std::max(0.0, 1 - d.squaredNorm()));
  return Vec3(d.x(), d.y(), z);
}
inline Vec3 square_to_uniform_sphere(const Vec2& u) {
  const double z = 1 - 2 * u.x();
  const double r = std::sqrt(std::max(0.0, 1 - z * z));
  const double phi = 2 * kPi * u.y();
  return Vec3(r * std::cos(phi), r * std::sin(phi), z);
}
inline constexpr double kUniformSpherePdf = 1.0 / (4.0 * kPi);
// Uniform point on a triangle (barycentrics b1, b2), low distortion map.
inline Vec2 square_to_triangle(const Vec2& u) {
  const double su = std::sqrt(u.x());
  return Vec2(1 - su, u.y() * su);
}

}  // namespace lfsim::render
