// Convex-polygon helpers for exact pixel-footprint filtering of printed
// patterns (TagMarker, AprilGrid).
#pragma once

#include <cmath>
#include <vector>

#include "lfsim/core/transform.h"

namespace lfsim::scenes::detail {

inline double polygon_area(const std::vector<Vec2>& p) {
  double a = 0;
  for (std::size_t i = 0, n = p.size(); i < n; ++i) {
    const Vec2& u = p[i];
    const Vec2& v = p[(i + 1) % n];
    a += u.x() * v.y() - u.y() * v.x();
  }
  return 0.5 * std::abs(a);
}

// Sutherland-Hodgman against one axis-aligned half-plane: keep
// sign * (coord(axis) - bound) <= 0.
inline void clip(const std::vector<Vec2>& in, int axis, double bound, double sign, std::vector<Vec2>& out) {
  out.clear();
  const std::size_t n = in.size();
  for (std::size_t i = 0; i < n; ++i) {
    const Vec2& a = in[i];
    const Vec2& b = in[(i + 1) % n];
    const double da = sign * (a[axis] - bound), db = sign * (b[axis] - bound);
    if (da <= 0) out.push_back(a);
    if ((da < 0 && db > 0) || (da > 0 && db < 0)) out.push_back(a + (b - a) * (da / (da - db)));
  }
}

// Area of the polygon inside the box [x0, x1] x [y0, y1]; a and b are scratch.
inline double area_in_box(const std::vector<Vec2>& polygon, double x0, double y0, double x1, double y1,
                          std::vector<Vec2>& a, std::vector<Vec2>& b) {
  clip(polygon, 0, x0, -1, a);
  clip(a, 0, x1, 1, b);
  clip(b, 1, y0, -1, a);
  clip(a, 1, y1, 1, b);
  return b.size() >= 3 ? polygon_area(b) : 0.0;
}

}  // namespace lfsim::scenes::detail
