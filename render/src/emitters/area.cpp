// area: uniform emission from the front side of the shape it is nested in.
static const char* kDoc = R"(area  (emitter, nested in a shape)
  radiance   rgb | float   emitted radiance, W / (m^2 sr) per channel   required
Example: <shape type="rectangle"><emitter type="area"><rgb name="radiance" value="10"/></emitter></shape>)";

#include "../shapes/common.h"

#include "lfsim/core/error.h"
#include "lfsim/render/registry.h"

namespace lfsim::render {
namespace {

class AreaEmitter final : public ShapeEmitter {
 public:
  explicit AreaEmitter(Color radiance) : radiance_(radiance) {}
  Color radiance(const Vec3&, const Vec3&, bool) const override { return radiance_; }
  std::string what() const override { return "an area emitter"; }
  EmitterParams batch_params() const override { return {EmitterParams::Kind::kArea, radiance_, Vec3::Zero()}; }
  bool emits() const override { return (radiance_ > 0).any() && shape() && shape()->area() > 0; }

 private:
  Color radiance_;
};

}  // namespace

LFSIM_EXPORT_PLUGIN(Emitter, "emitter", "area", kDoc, [](const scenes::SceneNode& n, Builder&) {
  if (!n.has("radiance")) n.fail("missing parameter 'radiance' (W / (m^2 sr))");
  const Color r = n.get_rgb("radiance", Color::Zero());
  if (!emission_in_range(r)) n.fail(*n.find("radiance"), "radiance must be finite, non-negative and at most 1e30 per channel");
  return std::make_shared<AreaEmitter>(r);
});

}  // namespace lfsim::render
