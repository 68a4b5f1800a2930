// roughplastic: rough plastic, Mitsuba 3's model. A rough dielectric coating
// (a microfacet reflection lobe with the dielectric Fresnel term) over a
// Lambertian base with internal scattering, the rough counterpart of
// `plastic`. One-sided (the back is black), as in Mitsuba. Isotropic only.
#include "lfsim/render/internal/microfacet.h"  // LFSIM_MICROFACET_DOC

static const char* kDoc = R"(roughplastic  (bsdf)
  diffuse_reflectance   rgb | float | texture  albedo of the base, in [0, 1]              default 0.5
  specular_reflectance  rgb | float | texture  scale of the coating's reflection         default 1
  int_ior               float | string         interior IOR or a name (see dielectric)     default polypropylene (1.49)
  ext_ior               float | string         exterior IOR (must differ from int_ior)     default air (1.000277)
  nonlinear             boolean                colour shift of internal scattering (see plastic)  default false
)" LFSIM_MICROFACET_DOC R"(  anisotropic roughness (alpha_u != alpha_v) is refused, as in Mitsuba 3
Example: <bsdf type="roughplastic"><string name="distribution" value="ggx"/>
           <float name="alpha" value="0.2"/><rgb name="diffuse_reflectance" value="0.1, 0.3, 0.5"/></bsdf>)";

// In the local frame (z the shading normal), with h = normalize(wi + wo):
//   f cos = s F(wi·h) D(h) G(wi, wo, h) / (4 cos_i)                         (coating)
//         + rho' / (pi eta^2) T(cos_i) T(cos_o) cos_o                       (base)
//   rho'  = rho / (1 - R_in)  or, nonlinear, rho / (1 - rho R_in).
// T(mu) = the albedo of the coating's (single-scattering) transmission lobe
// at cos_i = mu, the share of light that enters; R_in = 2 int_0^1
// R_inside(mu) mu dmu, the albedo of its reflection lobe seen from inside
// (relative IOR 1 / eta), averaged over the hemisphere. As Mitsuba 3, T is
// tabulated at 64 values of mu in [0, 1] and interpolated linearly. Both
// are integrated once per instance over the visible-normal distribution
// (visible_albedo below), accurate at any roughness. Light the single-
// scattering lobes lose to masking is lost here too: the model darkens
// with roughness (white furnace, rho = 1: 0.99 at beckmann alpha 0.1 and
// normal incidence, 0.93 at 85 degrees; 0.55 to 0.42 at ggx alpha 0.5).
// Lobe selection as Mitsuba: specular proportional to (1 - T(cos_i)) s_w,
// diffuse to T(cos_i) (1 - s_w), s_w = mean(s) / (mean(s) + mean(rho)).

#include <algorithm>
#include <array>
#include <cmath>

#include "bsdfs.h"

#include "lfsim/render/registry.h"
#include "lfsim/render/warp.h"

namespace lfsim::render {
namespace {

constexpr int kTableSize = 64;

// Quadrature over the visible normals D_wi(m) of a dielectric interface of
// relative IOR eta seen at cos theta = mu (mu > 0), on a midpoint grid in
// the sample space of Microfacet::sample (which maps it onto D_wi):
//   reflection albedo    int D_wi(m) F(wi·m) G1(reflect(wi, m), m) dm,
//   transmission albedo  int D_wi(m) (1 - F(wi·m)) G1(refract(wi, m), m) dm
// (Mitsuba 3's eval_reflectance / eval_transmittance). The Fresnel term of
// a ray leaving the denser side has the sharp edge of total internal
// reflection: a finer grid there.
double visible_albedo(const Microfacet& visible, double mu, double eta, bool transmission) {
  const Vec3 wi(std::sqrt(std::max(0.0, 1 - mu * mu)), 0.0, mu);
  const int n = eta > 1 ? 32 : 64;
  double sum = 0;
  for (int a = 0; a < n; ++a)
    for (int b = 0; b < n; ++b) {
      const Vec3 m = visible.sample(wi, Vec2((a + 0.5) / n, (b + 0.5) / n));
      const double c = wi.dot(m);
      if (!(c > 0)) continue;
      double cos_t = 0;
      const double f = fresnel_dielectric(c, eta, &cos_t);
      if (!transmission) {
        const Vec3 wo = 2 * c * m - wi;
        if (wo.z() > 0) sum += f * visible.G1(wo, m);
      } else if (f < 1) {
        // fresnel_dielectric's cos_t is signed opposite to c (into the far side).
        const Vec3 wt = (-wi / eta + (c / eta + cos_t) * m).normalized();
        if (wt.z() < 0) sum += (1 - f) * visible.G1(wt, m);
      }
    }
  return sum / (n * n);
}

class RoughPlastic final : public Bsdf {
 public:
  RoughPlastic(const Microfacet& mf, double eta, std::shared_ptr<const Texture> diffuse,
               std::shared_ptr<const Texture> specular, bool nonlinear)
      : mf_(mf), eta_(eta), inv_eta2_(1 / (eta * eta)), nonlinear_(nonlinear), diffuse_(std::move(diffuse)),
        specular_(std::move(specular)) {
    const double d = diffuse_->mean().mean(), s = specular_->mean().mean();
    specular_weight_ = d + s > 0 ? s / (d + s) : 0.5;
    Microfacet visible = mf_;
    visible.sample_visible = true;
    for (int i = 0; i < kTableSize; ++i) {
      const double mu = std::max(1e-6, static_cast<double>(i) / (kTableSize - 1));
      transmittance_[i] = std::clamp(visible_albedo(visible, mu, eta_, true), 0.0, 1.0);
    }
    // R_in = 2 int_0^1 R(mu) mu dmu. For smooth-ish coatings R(mu) has the
    // edge of total internal reflection at mu_c = sqrt(1 - 1 / eta^2), with a
    // square-root onset above it: midpoint rules on [0, mu_c] and, in t with
    // mu = mu_c + (1 - mu_c) t^2 (which removes the square root), on [mu_c, 1].
    const double mu_c = eta_ > 1 ? std::sqrt(1 - 1 / (eta_ * eta_)) : 0.0;
    double r = 0;
    constexpr int kBelow = 16, kAbove = 32;
    for (int i = 0; i < kBelow && mu_c > 0; ++i) {
      const double mu = (i + 0.5) / kBelow * mu_c;
      r += 2 * mu * visible_albedo(visible, mu, 1 / eta_, false) * (mu_c / kBelow);
    }
    for (int i = 0; i < kAbove; ++i) {
      const double t = (i + 0.5) / kAbove, mu = mu_c + (1 - mu_c) * t * t;
      r += 2 * mu * visible_albedo(visible, mu, 1 / eta_, false) * (2 * (1 - mu_c) * t / kAbove);
    }
    internal_reflectance_ = std::clamp(r, 0.0, 1.0 - 1e-9);
  }

  std::optional<BsdfSample> sample(const SurfaceInteraction& si, double u1, const Vec2& u2) const override {
    const Vec3 wi = si.sh.to_local(si.wi);
    if (!(wi.z() > 0)) return std::nullopt;
    Vec3 wo;
    if (u1 < prob_specular(wi.z())) {
      const Vec3 m = mf_.sample(wi, u2);
      wo = 2 * wi.dot(m) * m - wi;
    } else {
      wo = square_to_cosine_hemisphere(u2);
    }
    if (!(wo.z() > 0)) return std::nullopt;
    BsdfSample s;
    s.wo = si.sh.to_world(wo).normalized();
    if (s.wo.dot(si.ng) * si.wi.dot(si.ng) <= 0) return std::nullopt;  // through the geometric surface
    const Vec3 wol = si.sh.to_local(s.wo);
    s.pdf = pdf_local(wi, wol);
    if (!(s.pdf > 0)) return std::nullopt;
    s.weight = eval_local(si, wi, wol) / s.pdf;
    return s;
  }
  Color eval(const SurfaceInteraction& si, const Vec3& wo) const override {
    if (wo.dot(si.ng) * si.wi.dot(si.ng) <= 0) return Color::Zero();
    return eval_local(si, si.sh.to_local(si.wi), si.sh.to_local(wo));
  }
  double pdf(const SurfaceInteraction& si, const Vec3& wo) const override {
    if (wo.dot(si.ng) * si.wi.dot(si.ng) <= 0) return 0.0;
    return pdf_local(si.sh.to_local(si.wi), si.sh.to_local(wo));
  }
  bool is_delta() const override { return false; }
  Color albedo_estimate() const override {
    const double t = transmittance(1.0);
    return specular_->mean() * (1 - t) + diffuse_->mean() * t;
  }

 private:
  double transmittance(double mu) const {  // linear interpolation in the table, as Mitsuba
    const double x = std::clamp(mu, 0.0, 1.0) * (kTableSize - 1);
    const int i = std::min(static_cast<int>(x), kTableSize - 2);
    const double w = x - i;
    return (1 - w) * transmittance_[i] + w * transmittance_[i + 1];
  }
  double prob_specular(double cos_i) const {
    const double t = transmittance(cos_i);
    const double ps = (1 - t) * specular_weight_, pd = t * (1 - specular_weight_);
    return ps + pd > 0 ? ps / (ps + pd) : (specular_weight_ > 0 ? 1.0 : 0.0);
  }
  Color eval_local(const SurfaceInteraction& si, const Vec3& wi, const Vec3& wo) const {
    if (!(wi.z() > 0) || !(wo.z() > 0)) return Color::Zero();
    Color f = Color::Zero();
    const Vec3 h = (wi + wo).normalized();
    const double dg = mf_.D(h) * mf_.G(wi, wo, h);
    if (dg > 0) f += specular_->eval(si) * (fresnel_dielectric(wi.dot(h), eta_) * dg / (4 * wi.z()));
    const Color rho = diffuse_->eval(si);
    const Color rho_eff =
        nonlinear_ ? Color(rho / (1 - rho * internal_reflectance_)) : Color(rho / (1 - internal_reflectance_));
    f += rho_eff * (kInvPi * inv_eta2_ * transmittance(wi.z()) * transmittance(wo.z()) * wo.z());
    return f;
  }
  double pdf_local(const Vec3& wi, const Vec3& wo) const {
    if (!(wi.z() > 0) || !(wo.z() > 0)) return 0.0;
    const double ps = prob_specular(wi.z());
    const Vec3 h = (wi + wo).normalized();
    const double c = wi.dot(h);
    const double p_spec = c > 0 ? mf_.pdf(wi, h) / (4 * c) : 0.0;
    return ps * p_spec + (1 - ps) * wo.z() * kInvPi;
  }

  Microfacet mf_;
  double eta_, inv_eta2_, specular_weight_ = 0.5, internal_reflectance_ = 0;
  bool nonlinear_;
  std::shared_ptr<const Texture> diffuse_, specular_;
  std::array<double, kTableSize> transmittance_{};
};

}  // namespace

LFSIM_EXPORT_PLUGIN(Bsdf, "bsdf", "roughplastic", kDoc, [](const scenes::SceneNode& n, Builder& b) {
  const CoatingParams c = read_coating(n, b);
  if (c.int_ior == c.ext_ior)
    n.fail(*n.find(n.has("int_ior") ? "int_ior" : "ext_ior"),
           "int_ior and ext_ior must differ (a coating without an interface reflects nothing)");
  const Microfacet mf = parse_microfacet(n);
  if (!mf.isotropic())
    n.fail(*n.find("alpha_u"), "roughplastic supports isotropic roughness only (give alpha), as Mitsuba 3");
  return std::make_shared<RoughPlastic>(mf, c.eta(), c.diffuse, c.specular, c.nonlinear);
});

}  // namespace lfsim::render
