#include "lfsim/render/types.h"

#include "lfsim/render/base/integrator.h"

namespace lfsim::render {

// Branchless orthonormal basis (Duff et al. 2017, "Building an Orthonormal
// Basis, Revisited").
Frame::Frame(const Vec3& normal) : n(normal) {
  const double sign = std::copysign(1.0, n.z());
  const double a = -1.0 / (sign + n.z());
  const double b = n.x() * n.y() * a;
  s = Vec3(1.0 + sign * n.x() * n.x() * a, sign * b, -sign * n.x());
  t = Vec3(b, sign + n.y() * n.y() * a, -n.y());
}

Vec3 SurfaceInteraction::spawn_origin(const Vec3& dir) const {
  // Embree intersects in single precision: its hit lies within a few ulps of
  // the surface at the scene's scale. The new ray starts a margin above that
  // away from the surface, moved *along its own direction*: the ray's line is
  // exactly the one through the hit point, so reflections and refractions
  // are not shifted sideways. Near grazing, the step along the ray is capped
  // (at 20 margins) and a small push along the normal takes over.
  const double scale = 1.0 + p.cwiseAbs().maxCoeff();
  const double eps = 2e-5 * scale;
  const double c = dir.dot(ng);
  const double ac = std::abs(c);
  if (ac >= 0.05) return p + (eps / ac) * dir;
  return p + (20 * eps) * dir + (c >= 0 ? eps : -eps) * ng;
}

void ImageBuffer::resize(int w, int h, std::vector<std::string> names) {
  width = w;
  height = h;
  channels = std::move(names);
  data.assign(static_cast<std::size_t>(w) * h * channels.size(), 0.0);
}

int ImageBuffer::channel(const std::string& name) const {
  for (std::size_t c = 0; c < channels.size(); ++c)
    if (channels[c] == name) return static_cast<int>(c);
  return -1;
}

}  // namespace lfsim::render
