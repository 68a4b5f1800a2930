// constant: a uniform environment of constant radiance from every direction.
static const char* kDoc = R"(constant  (emitter)
  radiance   rgb | float   radiance of the environment, W / (m^2 sr)     default 1
Example: <emitter type="constant"><rgb name="radiance" value="1"/></emitter>)";

#include "lfsim/render/base/emitter.h"
#include "lfsim/render/registry.h"
#include "lfsim/render/warp.h"

namespace lfsim::render {
namespace {

class ConstantEmitter final : public Emitter {
 public:
  explicit ConstantEmitter(Color r) : radiance_(r) {}
  std::optional<EmitterSample> sample(const Vec3&, const Vec2& u) const override {
    EmitterSample s;
    s.wo = square_to_uniform_sphere(u);
    s.dist = kInf;
    s.radiance = radiance_;
    s.pdf = kUniformSpherePdf;
    return s;
  }
  double pdf_direction(const Vec3&) const override { return kUniformSpherePdf; }
  Color eval_environment(const Vec3&) const override { return radiance_; }
  bool is_environment() const override { return true; }
  bool emits() const override { return (radiance_ > 0).any(); }

 private:
  Color radiance_;
};

}  // namespace

LFSIM_EXPORT_PLUGIN(Emitter, "emitter", "constant", kDoc, [](const scenes::SceneNode& n, Builder&) {
  const Color r = n.get_rgb("radiance", Color::Ones());
  if (!emission_in_range(r)) n.fail(*n.find("radiance"), "radiance must be finite, non-negative and at most 1e30 per channel");
  return std::make_shared<ConstantEmitter>(r);
});

}  // namespace lfsim::render
