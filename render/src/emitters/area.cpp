// area: uniform emission from the front side of the shape it is nested in.
static const char* kDoc = R"(area  (emitter, nested in a shape)
  radiance   rgb | float   emitted radiance, W / (m^2 sr) per channel   required
Example: <shape type="rectangle"><emitter type="area"><rgb name="radiance" value="10"/></emitter></shape>)";

#include "../shapes/common.h"

#include "lfsim/core/error.h"
#include "lfsim/render/registry.h"

namespace lfsim::render {
namespace {

class AreaEmitter final : public Emitter {
 public:
  explicit AreaEmitter(Color radiance) : radiance_(radiance) {}
  bool on_shape() const override { return true; }
  void bind(const Shape* shape) override {
    if (shape_ && shape_ != shape)
      throw InputError("shape '" + shape->name + "' references an area emitter that already belongs to shape '" +
                       shape_->name + "'; an area emitter emits from one shape only");
    shape_ = shape;
  }

  std::optional<EmitterSample> sample(const Vec3& ref_p, const Vec2& u) const override {
    const AreaSample a = shape_->sample_area(u);
    Vec3 d = a.p - ref_p;
    const double dist2 = d.squaredNorm();
    if (dist2 == 0) return std::nullopt;
    const double dist = std::sqrt(dist2);
    d /= dist;
    const double cos_l = -a.n.dot(d);
    if (cos_l <= 0) return std::nullopt;  // one-sided: the back does not emit
    EmitterSample s;
    s.wo = d;
    s.dist = dist;
    s.radiance = radiance_;
    s.pdf = a.pdf * dist2 / cos_l;
    return s;
  }
  double pdf_area_hit(const Vec3& ref_p, const SurfaceInteraction& l) const override {
    const double cos_l = l.ng.dot(l.wi);
    if (cos_l <= 0) return 0.0;
    return (l.p - ref_p).squaredNorm() / (cos_l * shape_->area());
  }
  Color eval_surface(const SurfaceInteraction& l) const override {
    return l.ng.dot(l.wi) > 0 ? radiance_ : Color::Zero();
  }
  bool emits() const override { return (radiance_ > 0).any() && shape_ && shape_->area() > 0; }

 private:
  Color radiance_;
  const Shape* shape_ = nullptr;
};

}  // namespace

LFSIM_EXPORT_PLUGIN(Emitter, "emitter", "area", kDoc, [](const scenes::SceneNode& n, Builder&) {
  if (!n.has("radiance")) n.fail("missing parameter 'radiance' (W / (m^2 sr))");
  const Color r = n.get_rgb("radiance", Color::Zero());
  if ((r < 0).any() || !r.isFinite().all()) n.fail(*n.find("radiance"), "radiance must be finite and non-negative");
  return std::make_shared<AreaEmitter>(r);
});

}  // namespace lfsim::render
