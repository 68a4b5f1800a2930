#include "lfsim/scenes/apriltag_marker.h"

#include <algorithm>
#include <cmath>

#include "lfsim/core/error.h"
#include "polygon.h"

namespace lfsim::scenes {

void TagMarker::Check() const {
  const TagFamilyInfo& f = tag_family(family);
  if (id < 0 || id >= f.ncodes)
    throw InputError("tag id " + std::to_string(id) + " is out of range for " + family + " (0.." +
                     std::to_string(f.ncodes - 1) + ")");
  if (!(size > 0) || !std::isfinite(size))
    throw InputError("tag size must be a positive length in metres");
  if (!(border >= 0) || !std::isfinite(border))
    throw InputError("tag border must be a non-negative length in metres");
  if (!(black >= 0 && black <= 1) || !(white >= 0 && white <= 1))
    throw InputError("tag reflectances 'black' and 'white' must lie in [0, 1]");
  load();
}

void TagMarker::load() const {
  if (pattern_) return;
  const TagFamilyInfo& f = tag_family(family);
  pattern_ = &tag_pattern(family, id);
  cells_ = f.total_width;
  printed_ = tag_printed_side(f, size);
}

double TagMarker::half_extent() const {
  load();
  return 0.5 * printed_ + border;
}

double TagMarker::reflectance(double x, double y) const {
  load();
  const double h = 0.5 * printed_;
  if (!(x >= -h && x < h && y >= -h && y < h)) return white;
  const int col = std::min(cells_ - 1, static_cast<int>(std::floor((x + h) / printed_ * cells_)));
  const int row = std::min(cells_ - 1, static_cast<int>(std::floor((y + h) / printed_ * cells_)));
  return (*pattern_)[row * cells_ + col] ? white : black;
}

using detail::clip;
using detail::polygon_area;

double TagMarker::average_reflectance(const std::vector<Vec2>& polygon) const {
  load();
  const double total = polygon_area(polygon);
  if (!(total > 0)) {
    Vec2 c = Vec2::Zero();
    for (const Vec2& p : polygon) c += p;
    c /= std::max<std::size_t>(1, polygon.size());
    return reflectance(c.x(), c.y());
  }
  const double h = 0.5 * printed_, cell = printed_ / cells_;
  Vec2 lo = polygon[0], hi = polygon[0];
  for (const Vec2& p : polygon) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  const int c0 = std::max(0, static_cast<int>(std::floor((lo.x() + h) / cell)));
  const int c1 = std::min(cells_ - 1, static_cast<int>(std::floor((hi.x() + h) / cell)));
  const int r0 = std::max(0, static_cast<int>(std::floor((lo.y() + h) / cell)));
  const int r1 = std::min(cells_ - 1, static_cast<int>(std::floor((hi.y() + h) / cell)));
  double black_area = 0;
  std::vector<Vec2> a, b;
  for (int r = r0; r <= r1; ++r)
    for (int c = c0; c <= c1; ++c) {
      if ((*pattern_)[r * cells_ + c]) continue;  // white cells count with the rest
      const double x0 = -h + c * cell, y0 = -h + r * cell;
      clip(polygon, 0, x0, -1, a);
      clip(a, 0, x0 + cell, 1, b);
      clip(b, 1, y0, -1, a);
      clip(a, 1, y0 + cell, 1, b);
      if (b.size() >= 3) black_area += polygon_area(b);
    }
  const double f = std::clamp(black_area / total, 0.0, 1.0);
  return f * black + (1 - f) * white;
}

Vec3 TagMarker::corner_world(int k) const { return T_world_tag * tag_corners(size)[k]; }

}  // namespace lfsim::scenes
