// plastic: smooth plastic, Mitsuba 3's model. A smooth dielectric coating
// (delta specular reflection with the dielectric Fresnel term) over a
// Lambertian base; light refracted into the coating scatters between the
// base and the underside of the interface before it leaves, which the
// model sums in closed form. One-sided (the back is black), as in Mitsuba.
static const char* kDoc = R"(plastic  (bsdf)
  diffuse_reflectance   rgb | float | texture  albedo of the base, in [0, 1]                default 0.5
  specular_reflectance  rgb | float | texture  scale of the coating's reflection (leave at 1
                                               for physical realism)                         default 1
  int_ior               float | string         interior IOR or a name (see dielectric)       default polypropylene (1.49)
  ext_ior               float | string         exterior IOR                                  default air (1.000277)
  nonlinear             boolean                account for the colour shift of internal
                                               scattering (rho / (1 - F_dr rho)) instead of
                                               preserving the base colour (rho / (1 - F_dr))  default false
Example: <bsdf type="plastic"><rgb name="diffuse_reflectance" value="0.1, 0.27, 0.36"/></bsdf>)";

// The diffuse lobe, with eta = int_ior / ext_ior, F_i = F(cos theta_i) and
// F_o = F(cos theta_o) the coating's Fresnel reflectance from outside:
//   f_d cos = rho' (1 - F_i)(1 - F_o) / eta^2 * cos theta_o / pi,
//   rho'    = rho / (1 - F_dr)        (default),  rho / (1 - rho F_dr)  (nonlinear),
// F_dr the interface's hemispherical reflectance seen from inside,
// 2 int_0^1 F_inside(mu) mu dmu. Summing the internal bounces exactly gives
// the nonlinear form; the default keeps the texture's colour. Both are
// energy conserving for rho = 1: the light leaving the base escapes with
// probability (1 - F_dr), and (1 - F_dr) eta^2 = 1 - F_dr,outside (the
// reciprocity of the interface), so the diffuse albedo is exactly (1 - F_i).
// Mitsuba approximates F_dr by a polynomial fit; here it is integrated.
//
// Lobe selection as Mitsuba: specular with probability proportional to
// F_i * s, diffuse proportional to (1 - F_i) * (1 - s), with the sampling
// weight s = mean(specular) / (mean(specular) + mean(diffuse)).

#include <algorithm>
#include <cmath>

#include "bsdfs.h"

#include "lfsim/render/registry.h"
#include "lfsim/render/warp.h"

namespace lfsim::render {
namespace {

double fresnel_diffuse_reflectance_inside(double eta) {
  // The side light enters the denser medium from has no total internal
  // reflection, so its integrand is smooth (Simpson converges fast); the
  // other side follows by reciprocity: 1 - F_dr,inside = (1 - F_dr,outside) / eta^2.
  const bool inside_denser = eta >= 1;
  constexpr int kIntervals = 2048;  // even
  double sum = 0;
  for (int i = 0; i <= kIntervals; ++i) {
    const double mu = static_cast<double>(i) / kIntervals;
    const double w = (i == 0 || i == kIntervals) ? 1 : (i % 2 ? 4 : 2);
    // From outside (cos > 0) when the inside is denser, else from inside.
    sum += w * 2 * mu * fresnel_dielectric(inside_denser ? mu : -mu, eta);
  }
  const double smooth = sum / (3.0 * kIntervals);
  return inside_denser ? 1 - (1 - smooth) / (eta * eta) : smooth;
}

class Plastic final : public Bsdf {
 public:
  Plastic(double eta, std::shared_ptr<const Texture> diffuse, std::shared_ptr<const Texture> specular, bool nonlinear)
      : eta_(eta), inv_eta2_(1 / (eta * eta)), fdr_int_(fresnel_diffuse_reflectance_inside(eta)),
        nonlinear_(nonlinear), diffuse_(std::move(diffuse)), specular_(std::move(specular)) {
    const double d = diffuse_->mean().mean(), s = specular_->mean().mean();
    specular_weight_ = d + s > 0 ? s / (d + s) : 0.5;
  }

  std::optional<BsdfSample> sample(const SurfaceInteraction& si, double u1, const Vec2& u2) const override {
    const Vec3& n = si.sh.n;
    const double ci = n.dot(si.wi);
    if (ci <= 0) return std::nullopt;
    const double f_i = fresnel_dielectric(ci, eta_);
    const double p_spec = prob_specular(f_i);
    BsdfSample s;
    if (u1 < p_spec) {
      s.wo = 2 * ci * n - si.wi;
      if (s.wo.dot(si.ng) * si.wi.dot(si.ng) <= 0) return std::nullopt;  // reflected into the surface
      s.delta = true;
      s.pdf = p_spec;
      s.weight = specular_->eval(si) * (f_i / p_spec);
      return s;
    }
    const Vec3 local = square_to_cosine_hemisphere(u2);
    if (local.z() <= 0) return std::nullopt;
    s.wo = si.sh.to_world(local);
    if (s.wo.dot(si.ng) * si.wi.dot(si.ng) <= 0) return std::nullopt;
    s.pdf = (1 - p_spec) * local.z() * kInvPi;
    if (!(s.pdf > 0)) return std::nullopt;
    s.weight = diffuse_term(si, f_i, local.z()) / s.pdf;
    return s;
  }

  Color eval(const SurfaceInteraction& si, const Vec3& wo) const override {
    const double ci = si.sh.n.dot(si.wi), co = si.sh.n.dot(wo);
    if (ci <= 0 || co <= 0 || wo.dot(si.ng) * si.wi.dot(si.ng) <= 0) return Color::Zero();
    return diffuse_term(si, fresnel_dielectric(ci, eta_), co);
  }

  double pdf(const SurfaceInteraction& si, const Vec3& wo) const override {
    const double ci = si.sh.n.dot(si.wi), co = si.sh.n.dot(wo);
    if (ci <= 0 || co <= 0 || wo.dot(si.ng) * si.wi.dot(si.ng) <= 0) return 0.0;
    return (1 - prob_specular(fresnel_dielectric(ci, eta_))) * co * kInvPi;
  }

  bool is_delta() const override { return false; }
  bool has_delta() const override { return true; }
  Color albedo_estimate() const override {
    const double f0 = fresnel_dielectric(1.0, eta_);
    return specular_->mean() * f0 + diffuse_->mean() * (1 - f0);
  }

 private:
  double prob_specular(double f_i) const {
    const double ps = f_i * specular_weight_, pd = (1 - f_i) * (1 - specular_weight_);
    return ps + pd > 0 ? ps / (ps + pd) : (f_i > 0 ? 1.0 : 0.0);
  }
  // f_d * cos theta_o (see the derivation above).
  Color diffuse_term(const SurfaceInteraction& si, double f_i, double co) const {
    const Color rho = diffuse_->eval(si);
    const Color rho_eff = nonlinear_ ? Color(rho / (1 - rho * fdr_int_)) : Color(rho / (1 - fdr_int_));
    const double f_o = fresnel_dielectric(co, eta_);
    return rho_eff * (inv_eta2_ * (1 - f_i) * (1 - f_o) * co * kInvPi);
  }

  double eta_, inv_eta2_, fdr_int_, specular_weight_ = 0.5;
  bool nonlinear_;
  std::shared_ptr<const Texture> diffuse_, specular_;
};

}  // namespace

CoatingParams read_coating(const scenes::SceneNode& n, Builder& b) {
  CoatingParams c;
  c.int_ior = read_ior(n, "int_ior", c.int_ior);
  c.ext_ior = read_ior(n, "ext_ior", c.ext_ior);
  c.diffuse = b.texture(n, "diffuse_reflectance", Color::Constant(0.5));
  if ((c.diffuse->mean() < 0).any() || (c.diffuse->mean() > 1).any())
    n.fail(*n.find("diffuse_reflectance"), "diffuse_reflectance must lie in [0, 1] (energy conservation)");
  c.specular = b.texture(n, "specular_reflectance", Color::Ones());
  if ((c.specular->mean() < 0).any())
    n.fail(*n.find("specular_reflectance"), "specular_reflectance must not be negative");
  c.nonlinear = n.get_boolean("nonlinear", false);
  return c;
}

LFSIM_EXPORT_PLUGIN(Bsdf, "bsdf", "plastic", kDoc, [](const scenes::SceneNode& n, Builder& b) {
  const CoatingParams c = read_coating(n, b);
  return std::make_shared<Plastic>(c.eta(), c.diffuse, c.specular, c.nonlinear);
});

}  // namespace lfsim::render
