// Pixel footprints carried along specular chains (types.h PixelFootprint),
// shared by the direct and path integrators.
#pragma once

#include <cmath>

#include "lfsim/render/types.h"

namespace lfsim::render {

// The pixel's corner rays reflected in the mirror's tangent plane at the
// hit (exact for flat mirrors); nullptr when a corner ray misses the plane.
inline const PixelFootprint* reflect_footprint(const PixelFootprint& in, const SurfaceInteraction& si,
                                               PixelFootprint& out) {
  const Vec3& n = si.ng;
  for (int k = 0; k < 4; ++k) {
    const double denom = in.d[k].dot(n);
    if (std::abs(denom) < 1e-12) return nullptr;
    const double t = (si.p - in.o[k]).dot(n) / denom;
    if (!(t > 0)) return nullptr;
    out.o[k] = in.o[k] + t * in.d[k];
    out.d[k] = in.d[k] - 2 * denom * n;
  }
  return &out;
}

}  // namespace lfsim::render
