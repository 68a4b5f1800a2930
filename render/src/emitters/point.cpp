// point: an isotropic point light.
static const char* kDoc = R"(point  (emitter)
  intensity  rgb | float   radiant intensity, W / sr per channel        required
  position   point         location, metres (or to_world's origin)      default 0, 0, 0
  to_world   transform     placement                                   default identity
Example: <emitter type="point"><point name="position" x="0" y="2" z="0"/><rgb name="intensity" value="5"/></emitter>)";

#include "lfsim/render/base/emitter.h"
#include "lfsim/render/registry.h"

namespace lfsim::render {
namespace {

class PointEmitter final : public Emitter {
 public:
  PointEmitter(Vec3 p, Color i) : p_(p), intensity_(i) {}
  std::optional<EmitterSample> sample(const Vec3& ref_p, const Vec2&) const override {
    Vec3 d = p_ - ref_p;
    const double dist2 = d.squaredNorm();
    if (dist2 == 0) return std::nullopt;
    EmitterSample s;
    s.dist = std::sqrt(dist2);
    s.wo = d / s.dist;
    s.radiance = intensity_ / dist2;
    s.pdf = 1.0;
    s.delta = true;
    return s;
  }
  bool is_delta() const override { return true; }
  EmitterParams batch_params() const override { return {EmitterParams::Kind::kPoint, intensity_, p_}; }
  bool emits() const override { return (intensity_ > 0).any(); }

 private:
  Vec3 p_;
  Color intensity_;
};

}  // namespace

LFSIM_EXPORT_PLUGIN(Emitter, "emitter", "point", kDoc, [](const scenes::SceneNode& n, Builder&) {
  if (!n.has("intensity")) n.fail("missing parameter 'intensity' (W / sr)");
  const Color i = n.get_rgb("intensity", Color::Zero());
  if (!emission_in_range(i)) n.fail(*n.find("intensity"), "intensity must be finite, non-negative and at most 1e30 per channel");
  const Mat4 m = n.get_transform("to_world", Mat4::Identity());
  const Vec3 p = n.get_point("position", Vec3::Zero());
  const Vec4 pw = m * Vec4(p.x(), p.y(), p.z(), 1.0);
  return std::make_shared<PointEmitter>(pw.head<3>(), i);
});

}  // namespace lfsim::render
