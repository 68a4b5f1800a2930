// checkerboard: two colours alternating on the unit squares of (u, v) space.
static const char* kDoc = R"(checkerboard  (texture)
  color0   rgb | float       colour of squares where frac(u) > 0.5 equals frac(v) > 0.5   default 0.4
  color1   rgb | float       the other squares                                          default 0.2
  to_uv    transform         applied to (u, v) first                                    default identity
Example: <texture type="checkerboard" name="reflectance"><transform name="to_uv"><scale value="8"/></transform></texture>)";

#include <cmath>

#include "lfsim/render/base/texture.h"
#include "lfsim/render/registry.h"

namespace lfsim::render {
namespace {

class Checkerboard final : public Texture {
 public:
  Checkerboard(Color c0, Color c1, Mat4 to_uv) : c0_(c0), c1_(c1), to_uv_(to_uv) {}
  Color eval(const SurfaceInteraction& si) const override {
    const Vec4 uv = to_uv_ * Vec4(si.uv.x(), si.uv.y(), 0, 1);
    const bool mu = uv.x() - std::floor(uv.x()) > 0.5;
    const bool mv = uv.y() - std::floor(uv.y()) > 0.5;
    return mu == mv ? c0_ : c1_;
  }
  Color mean() const override { return 0.5 * (c0_ + c1_); }

 private:
  Color c0_, c1_;
  Mat4 to_uv_;
};

}  // namespace

LFSIM_EXPORT_PLUGIN(Texture, "texture", "checkerboard", kDoc, [](const scenes::SceneNode& n, Builder&) {
  return std::make_shared<Checkerboard>(n.get_rgb("color0", Color::Constant(0.4)),
                                        n.get_rgb("color1", Color::Constant(0.2)),
                                        n.get_transform("to_uv", Mat4::Identity()));
});

}  // namespace lfsim::render
