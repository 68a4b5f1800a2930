#include "lfsim/calib/types.h"

namespace lfsim::calib {

const MarkerInfo* find_marker(const std::vector<MarkerInfo>& markers, int id, const std::string& family) {
  for (const MarkerInfo& m : markers)
    if (m.id == id && m.family == family) return &m;
  return nullptr;
}

Mat4 reflection(const Plane& plane) {
  Mat4 m = Mat4::Identity();
  m.topLeftCorner<3, 3>() -= 2.0 * plane.n * plane.n.transpose();
  m.topRightCorner<3, 1>() = 2.0 * plane.d * plane.n;
  return m;
}

}  // namespace lfsim::calib
