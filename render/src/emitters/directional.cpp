// directional: a distant light from one direction, Mitsuba 3's directional
// emitter (sunlight without the sun's size).
static const char* kDoc = R"(directional  (emitter)
  irradiance  rgb | float   irradiance on a surface facing the light, W / m^2 per channel   default 1
  direction   vector        direction the light travels (towards the scene), world frame    default 0, 0, 1
  to_world    transform     alternative to direction: the light travels along this frame's +z
A diffuse surface of reflectance rho whose normal makes angle theta with
-direction has radiance rho / pi * irradiance * cos(theta). A delta light at
infinity: it is sampled, never hit; shadow rays run to infinity.
Example: <emitter type="directional"><vector name="direction" x="0" y="-1" z="-1"/><rgb name="irradiance" value="3"/></emitter>)";

#include <cmath>

#include "lfsim/render/base/emitter.h"
#include "lfsim/render/registry.h"

namespace lfsim::render {
namespace {

class DirectionalEmitter final : public Emitter {
 public:
  DirectionalEmitter(Vec3 direction, Color e) : to_light_(-direction), irradiance_(e) {}
  std::optional<EmitterSample> sample(const Vec3&, const Vec2&) const override {
    EmitterSample s;
    s.wo = to_light_;
    s.dist = kInf;
    s.radiance = irradiance_;
    s.pdf = 1.0;
    s.delta = true;
    return s;
  }
  bool is_delta() const override { return true; }
  bool emits() const override { return (irradiance_ > 0).any(); }

 private:
  Vec3 to_light_;
  Color irradiance_;
};

}  // namespace

LFSIM_EXPORT_PLUGIN(Emitter, "emitter", "directional", kDoc, [](const scenes::SceneNode& n, Builder&) {
  const Color e = n.get_rgb("irradiance", Color::Ones());
  if (!emission_in_range(e)) n.fail(*n.find("irradiance"), "irradiance must be finite, non-negative and at most 1e30 per channel");
  Vec3 d(0, 0, 1);
  if (n.has("direction") && n.has("to_world"))
    n.fail(*n.find("to_world"), "give either 'direction' or 'to_world', not both (as in Mitsuba 3)");
  if (n.has("direction")) {
    d = n.get_vector("direction", d);
    if (!(d.norm() > 0) || !d.allFinite()) n.fail(*n.find("direction"), "direction must be a nonzero vector");
  } else if (n.has("to_world")) {
    d = n.get_transform("to_world", Mat4::Identity()).topLeftCorner<3, 3>() * Vec3(0, 0, 1);
    if (!(d.norm() > 0) || !d.allFinite()) n.fail(*n.find("to_world"), "to_world maps +z to a zero vector");
  }
  return std::make_shared<DirectionalEmitter>(d.normalized(), e);
});

}  // namespace lfsim::render
