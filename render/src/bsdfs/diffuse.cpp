// diffuse: ideal Lambertian reflector, one-sided (the back side is black,
// as in Mitsuba 3; wrap it in `twosided` for both sides).
static const char* kDoc = R"(diffuse  (bsdf)
  reflectance  rgb | float | texture   albedo in [0, 1]     default 0.5
Example: <bsdf type="diffuse"><rgb name="reflectance" value="0.8, 0.2, 0.2"/></bsdf>)";

#include "bsdfs.h"

#include "lfsim/render/registry.h"
#include "lfsim/render/warp.h"

namespace lfsim::render {
namespace {

class Diffuse final : public Bsdf {
 public:
  explicit Diffuse(std::shared_ptr<const Texture> r) : reflectance_(std::move(r)) {}

  std::optional<BsdfSample> sample(const SurfaceInteraction& si, double,
                                   const Vec2& u2) const override {
    if (si.sh.n.dot(si.wi) <= 0) return std::nullopt;
    const Vec3 local = square_to_cosine_hemisphere(u2);
    if (local.z() <= 0) return std::nullopt;
    BsdfSample s;
    s.wo = si.sh.to_world(local);
    if (s.wo.dot(si.ng) * si.wi.dot(si.ng) <= 0) return std::nullopt;  // through the geometric surface
    s.pdf = local.z() * kInvPi;
    s.weight = reflectance_->eval(si);
    return s;
  }
  Color eval(const SurfaceInteraction& si, const Vec3& wo) const override {
    const double ci = si.sh.n.dot(si.wi), co = si.sh.n.dot(wo);
    if (ci <= 0 || co <= 0 || wo.dot(si.ng) * si.wi.dot(si.ng) <= 0) return Color::Zero();
    return reflectance_->eval(si) * (kInvPi * co);
  }
  double pdf(const SurfaceInteraction& si, const Vec3& wo) const override {
    const double ci = si.sh.n.dot(si.wi), co = si.sh.n.dot(wo);
    if (ci <= 0 || co <= 0 || wo.dot(si.ng) * si.wi.dot(si.ng) <= 0) return 0.0;
    return co * kInvPi;
  }
  bool is_delta() const override { return false; }
  Color albedo_estimate() const override { return reflectance_->mean(); }
  bool reflects_nothing() const override { return reflectance_->is_constant() && (reflectance_->mean() == 0).all(); }
  bool constant_diffuse(Color* reflectance) const override {
    if (!reflectance_->is_constant() || reflects_nothing()) return false;
    *reflectance = reflectance_->mean();
    return true;
  }

 private:
  std::shared_ptr<const Texture> reflectance_;
};

}  // namespace

std::shared_ptr<const Bsdf> make_diffuse(std::shared_ptr<const Texture> reflectance) {
  return std::make_shared<Diffuse>(std::move(reflectance));
}

LFSIM_EXPORT_PLUGIN(Bsdf, "bsdf", "diffuse", kDoc, [](const scenes::SceneNode& n, Builder& b) {
  auto r = b.texture(n, "reflectance", Color::Constant(0.5));
  if ((r->mean() < 0).any() || (r->mean() > 1).any())
    n.fail("reflectance must lie in [0, 1] (energy conservation)");
  return std::const_pointer_cast<Bsdf>(make_diffuse(r));
});

}  // namespace lfsim::render
