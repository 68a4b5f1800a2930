// ShapeEmitter (base/emitter.h): what the emitters on shapes share.
#include "lfsim/render/base/emitter.h"

#include <cmath>

#include "lfsim/core/error.h"
#include "lfsim/render/base/shape.h"

namespace lfsim::render {

void ShapeEmitter::bind(const Shape* shape) {
  if (shape_ && shape_ != shape)
    throw InputError("shape '" + shape->name + "' references " + what() + " that already belongs to shape '" +
                     shape_->name + "'; an emitter emits from one shape only");
  shape_ = shape;
}

std::optional<EmitterSample> ShapeEmitter::sample(const Vec3& ref_p, const Vec2& u) const {
  const AreaSample a = shape_->sample_area(u);
  Vec3 d = a.p - ref_p;
  const double dist2 = d.squaredNorm();
  if (dist2 == 0) return std::nullopt;
  const double dist = std::sqrt(dist2);
  d /= dist;
  const double cos_l = -a.n.dot(d);
  // One-sided: the back does not emit. A point in the shape's own plane sees
  // it edge-on (cos_l zero to rounding): no light.
  if (cos_l <= 1e-9) return std::nullopt;
  EmitterSample s;
  s.wo = d;
  s.dist = dist;
  s.radiance = radiance(a.p, d, true);
  s.pdf = a.pdf * dist2 / cos_l;
  return s;
}

double ShapeEmitter::pdf_area_hit(const Vec3& ref_p, const SurfaceInteraction& l) const {
  const double cos_l = l.ng.dot(l.wi);
  if (cos_l <= 1e-9) return 0.0;  // where sample() gives no light either
  return (l.p - ref_p).squaredNorm() / (cos_l * shape_->area());
}

Color ShapeEmitter::eval_surface(const SurfaceInteraction& l) const {
  return l.ng.dot(l.wi) > 0 ? radiance(l.p, -l.wi, false) : Color::Zero();
}

}  // namespace lfsim::render
