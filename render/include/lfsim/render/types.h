// Shared value types of the renderer. All geometry is double precision:
// Embree (single precision) only finds which primitive a ray hits; the hit is
// then recomputed in double so that ground truth and tag edges are exact.
#pragma once

#include <array>

#include <cmath>
#include <limits>

#include <Eigen/Core>

#include "lfsim/core/transform.h"

namespace lfsim::render {

using Color = Eigen::Array3d;  // linear RGB radiance or reflectance

inline constexpr double kPi = 3.14159265358979323846;
inline constexpr double kInvPi = 1.0 / kPi;
inline constexpr double kInf = std::numeric_limits<double>::infinity();

// The rays through a pixel's four corners, in order around the pixel. With a
// box pixel filter a pixel integrates its footprint, so a texture that can
// integrate over a polygon (the AprilTag marker) filters it exactly instead
// of leaving the anti-aliasing of its edges to sampling. Carried along camera
// rays and their planar-mirror reflections.
struct PixelFootprint {
  std::array<Vec3, 4> o, d;
};

struct Ray {
  Vec3 o = Vec3::Zero();
  Vec3 d = Vec3::UnitZ();  // unit length
  double tmin = 0.0;
  double tmax = kInf;
  const PixelFootprint* footprint = nullptr;
};

// Orthonormal frame with z along n.
struct Frame {
  Vec3 s, t, n;
  Frame() : s(Vec3::UnitX()), t(Vec3::UnitY()), n(Vec3::UnitZ()) {}
  explicit Frame(const Vec3& normal);
  Vec3 to_local(const Vec3& v) const { return Vec3(v.dot(s), v.dot(t), v.dot(n)); }
  Vec3 to_world(const Vec3& v) const { return s * v.x() + t * v.y() + n * v.z(); }
};

class Shape;

// A ray-surface hit, recomputed in double precision.
struct SurfaceInteraction {
  Vec3 p = Vec3::Zero();   // world position
  Vec3 ng = Vec3::UnitZ(); // geometric normal (outward / front side)
  Frame sh;                // shading frame (z = shading normal, front side)
  Vec2 uv = Vec2::Zero();
  double t = 0.0;          // ray parameter of the hit
  Vec3 wi = Vec3::Zero();  // unit direction toward the ray's origin
  int shape_index = -1;
  int prim_index = -1;
  const Shape* shape = nullptr;
  const PixelFootprint* footprint = nullptr;  // from the ray, when it has one
  // Offset origin for a ray leaving the surface toward `dir` (avoids
  // re-hitting the same surface in Embree's single precision).
  Vec3 spawn_origin(const Vec3& dir) const;
};

inline double luminance(const Color& c) { return 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2]; }
inline bool is_black(const Color& c) { return c[0] == 0.0 && c[1] == 0.0 && c[2] == 0.0; }

// Power heuristic (beta = 2) for multiple importance sampling.
inline double mis_power(double pdf_a, double pdf_b) {
  const double a = pdf_a * pdf_a, b = pdf_b * pdf_b;
  return a + b > 0 ? a / (a + b) : 0.0;
}

}  // namespace lfsim::render
