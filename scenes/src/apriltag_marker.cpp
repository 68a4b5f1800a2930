#include "lfsim/scenes/apriltag_marker.h"

#include <cmath>

#include "lfsim/core/error.h"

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

Vec3 TagMarker::corner_world(int k) const { return T_world_tag * tag_corners(size)[k]; }

}  // namespace lfsim::scenes
