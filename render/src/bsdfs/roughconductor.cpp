// roughconductor: rough conductor, a microfacet BRDF (Walter et al. 2007,
// "Microfacet models for refraction through rough surfaces") with the
// complex Fresnel term of a metal, as Mitsuba 3's roughconductor. One-sided:
// black from below the shading normal (wrap it in twosided for both sides).
#include "lfsim/render/internal/microfacet.h"  // LFSIM_MICROFACET_DOC, LFSIM_CONDUCTOR_MATERIALS_DOC

static const char* kDoc = R"(roughconductor  (bsdf)
  material             string      a named conductor (list below) or "none" = perfect
                                   reflector (F = 1)                           default none
  eta                  rgb | float real part of the complex IOR (instead of material)  default 0
  k                    rgb | float imaginary part of the complex IOR                   default 1
  specular_reflectance rgb | float | texture   scale factor                   default 1
)" LFSIM_MICROFACET_DOC LFSIM_CONDUCTOR_MATERIALS_DOC R"(  roughness below 1e-4 is clamped to 1e-4 (use conductor for a mirror)
Example: <bsdf type="roughconductor"><string name="material" value="Au"/>
           <string name="distribution" value="ggx"/><float name="alpha" value="0.2"/></bsdf>)";

#include <cmath>

#include "bsdfs.h"

#include "lfsim/render/registry.h"

namespace lfsim::render {
namespace {

// f(wi, wo) |cos theta_o| = F(wi·h) D(h) G(wi, wo, h) / (4 cos theta_i),
// h = normalize(wi + wo); sampled by drawing h from the microfacet
// distribution and reflecting wi about it (pdf of wo: pdf(h) / (4 wi·h)).
class RoughConductor final : public Bsdf {
 public:
  RoughConductor(const Microfacet& mf, bool perfect, Color eta, Color k, std::shared_ptr<const Texture> scale)
      : mf_(mf), perfect_(perfect), eta_(eta), k_(k), scale_(std::move(scale)) {}

  std::optional<BsdfSample> sample(const SurfaceInteraction& si, double, const Vec2& u2) const override {
    const Vec3 wi = si.sh.to_local(si.wi);
    if (!(wi.z() > 0)) return std::nullopt;
    const Vec3 m = mf_.sample(wi, u2);
    const Vec3 wo = 2 * wi.dot(m) * m - wi;
    if (!(wo.z() > 0)) return std::nullopt;
    BsdfSample s;
    s.wo = si.sh.to_world(wo).normalized();
    if (s.wo.dot(si.ng) * si.wi.dot(si.ng) <= 0) return std::nullopt;  // through the geometric surface
    s.pdf = pdf_local(wi, wo);
    if (!(s.pdf > 0)) return std::nullopt;
    s.weight = eval_local(wi, wo) * scale_->eval(si) / s.pdf;
    return s;
  }
  Color eval(const SurfaceInteraction& si, const Vec3& wo) const override {
    if (wo.dot(si.ng) * si.wi.dot(si.ng) <= 0) return Color::Zero();
    const Color f = eval_local(si.sh.to_local(si.wi), si.sh.to_local(wo));
    return is_black(f) ? f : Color(f * scale_->eval(si));
  }
  double pdf(const SurfaceInteraction& si, const Vec3& wo) const override {
    if (wo.dot(si.ng) * si.wi.dot(si.ng) <= 0) return 0.0;
    return pdf_local(si.sh.to_local(si.wi), si.sh.to_local(wo));
  }
  bool is_delta() const override { return false; }
  Color albedo_estimate() const override { return scale_->mean() * fresnel(1.0); }

 private:
  Color fresnel(double c) const {
    if (perfect_) return Color::Ones();
    Color f;
    for (int ch = 0; ch < 3; ++ch) f[ch] = fresnel_conductor(c, eta_[ch], k_[ch]);
    return f;
  }
  Color eval_local(const Vec3& wi, const Vec3& wo) const {
    if (!(wi.z() > 0) || !(wo.z() > 0)) return Color::Zero();
    const Vec3 h = (wi + wo).normalized();
    const double dg = mf_.D(h) * mf_.G(wi, wo, h);
    if (!(dg > 0)) return Color::Zero();
    return fresnel(wi.dot(h)) * (dg / (4 * wi.z()));
  }
  double pdf_local(const Vec3& wi, const Vec3& wo) const {
    if (!(wi.z() > 0) || !(wo.z() > 0)) return 0.0;
    const Vec3 h = (wi + wo).normalized();
    const double c = wi.dot(h);
    return c > 0 ? mf_.pdf(wi, h) / (4 * c) : 0.0;
  }

  Microfacet mf_;
  bool perfect_;
  Color eta_, k_;
  std::shared_ptr<const Texture> scale_;
};

}  // namespace

LFSIM_EXPORT_PLUGIN(Bsdf, "bsdf", "roughconductor", kDoc, [](const scenes::SceneNode& n, Builder& b) {
  bool perfect = true;
  Color eta, k;
  parse_conductor_ior(n, &perfect, &eta, &k);
  const Microfacet mf = parse_microfacet(n);
  auto scale = b.texture(n, "specular_reflectance", Color::Ones());
  return std::make_shared<RoughConductor>(mf, perfect, eta, k, scale);
});

}  // namespace lfsim::render
