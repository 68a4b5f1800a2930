// conductor: smooth conductor (a perfect mirror with the default material).
#include "lfsim/render/internal/microfacet.h"  // LFSIM_CONDUCTOR_MATERIALS_DOC, parse_conductor_ior

static const char* kDoc = R"(conductor  (bsdf)
  material             string      a named conductor (list below) or "none" = perfect
                                   reflector (eta 0, k 1)                      default none
  eta                  rgb | float real part of the complex IOR (instead of material)  default 0
  k                    rgb | float imaginary part of the complex IOR                   default 1
  specular_reflectance rgb | float scale factor                               default 1
)" LFSIM_CONDUCTOR_MATERIALS_DOC R"(Example: <bsdf type="conductor"/>  (an ideal mirror))";

#include <cmath>

#include "bsdfs.h"

#include "lfsim/render/registry.h"

namespace lfsim::render {

namespace {

class Conductor final : public Bsdf {
 public:
  Conductor(bool perfect, Color eta, Color k, std::shared_ptr<const Texture> scale)
      : perfect_(perfect), eta_(eta), k_(k), scale_(std::move(scale)) {}

  std::optional<BsdfSample> sample(const SurfaceInteraction& si, double,
                                   const Vec2&) const override {
    const double c = si.sh.n.dot(si.wi);
    if (c <= 0) return std::nullopt;
    BsdfSample s;
    s.wo = 2 * c * si.sh.n - si.wi;
    if (s.wo.dot(si.ng) * si.wi.dot(si.ng) <= 0) return std::nullopt;  // reflected into the surface
    s.delta = true;
    s.pdf = 1.0;
    Color f = Color::Ones();
    if (!perfect_)
      for (int ch = 0; ch < 3; ++ch) f[ch] = fresnel_conductor(c, eta_[ch], k_[ch]);
    s.weight = f * scale_->eval(si);
    return s;
  }
  Color eval(const SurfaceInteraction&, const Vec3&) const override { return Color::Zero(); }
  double pdf(const SurfaceInteraction&, const Vec3&) const override { return 0.0; }
  bool is_delta() const override { return true; }
  bool is_mirror() const override { return true; }
  Color albedo_estimate() const override { return scale_->mean(); }

 private:
  bool perfect_;
  Color eta_, k_;
  std::shared_ptr<const Texture> scale_;
};

}  // namespace

LFSIM_EXPORT_PLUGIN(Bsdf, "bsdf", "conductor", kDoc, [](const scenes::SceneNode& n, Builder& b) {
  bool perfect = true;
  Color eta, k;
  parse_conductor_ior(n, &perfect, &eta, &k);
  auto scale = b.texture(n, "specular_reflectance", Color::Ones());
  return std::make_shared<Conductor>(perfect, eta, k, scale);
});

}  // namespace lfsim::render
