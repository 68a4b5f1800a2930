// roughdielectric: rough dielectric interface (frosted glass), reflection
// and refraction through microfacets (Walter et al. 2007, "Microfacet
// models for refraction through rough surfaces"), as Mitsuba 3's
// roughdielectric. Both sides are active: from inside, eta is inverted.
#include "lfsim/render/internal/microfacet.h"  // LFSIM_MICROFACET_DOC

static const char* kDoc = R"(roughdielectric  (bsdf)
  int_ior                float | string  interior IOR or a name (bk7, water, ...)  default bk7 (1.5046)
  ext_ior                float | string  exterior IOR                              default air (1.000277)
  specular_reflectance   rgb | float | texture  scale of the reflected part       default 1
  specular_transmission  rgb | float | texture  scale of the transmitted part     default 1
)" LFSIM_MICROFACET_DOC R"(  roughness below 1e-4 is clamped to 1e-4 (use dielectric for smooth glass);
  int_ior must differ from ext_ior
Example: <bsdf type="roughdielectric"><string name="distribution" value="ggx"/>
           <float name="alpha" value="0.3"/><string name="int_ior" value="bk7"/></bsdf>)";

#include <cmath>

#include "bsdfs.h"

#include "lfsim/render/registry.h"

namespace lfsim::render {
namespace {

// Everything below works in the local frame flipped so that wi is on top
// (wu.z > 0); e is the relative IOR of the far side over wi's side.
//  reflection (wo.z > 0):   h = normalize(wi + wo),
//    f |cos o| = F D G / (4 cos i),            pdf = pdf(h) F / (4 wi·h)
//  transmission (wo.z < 0): h = ±normalize(wi + e wo), h.z > 0,
//    Walter's f_t |cos o| = (1 - F) D G |wi·h| |wo·h| e^2 / (cos i (wi·h + e wo·h)^2)
//    conserves energy; radiance arriving from the far side is scaled by 1/e^2
//    (as dielectric.cpp does), which cancels the e^2:
//    f |cos o| = (1 - F) D G |wi·h| |wo·h| / (cos i (wi·h + e wo·h)^2),
//    pdf = pdf(h) (1 - F) e^2 |wo·h| / (wi·h + e wo·h)^2   (dh/dwo, Walter eq. 17).
// F is fresnel_dielectric(wi·h, e); the lobe is picked with probability F.
class RoughDielectric final : public Bsdf {
 public:
  RoughDielectric(const Microfacet& mf, double eta, std::shared_ptr<const Texture> r,
                  std::shared_ptr<const Texture> t)
      : mf_(mf), eta_(eta), refl_(std::move(r)), trans_(std::move(t)) {}

  std::optional<BsdfSample> sample(const SurfaceInteraction& si, double u1, const Vec2& u2) const override {
    const Vec3 wi = si.sh.to_local(si.wi);
    if (wi.z() == 0) return std::nullopt;
    const double sgn = wi.z() > 0 ? 1.0 : -1.0, e = wi.z() > 0 ? eta_ : 1.0 / eta_;
    const Vec3 wu = sgn * wi;
    const Vec3 m = mf_.sample(wu, u2);
    const double ci = wu.dot(m);
    if (!(ci > 0)) return std::nullopt;
    const double f = fresnel_dielectric(ci, e);
    Vec3 wou;
    if (u1 < f) {
      wou = 2 * ci * m - wu;
      if (!(wou.z() > 0)) return std::nullopt;
    } else {
      const double s2t = (1 - ci * ci) / (e * e);
      if (s2t >= 1) return std::nullopt;
      wou = -wu / e + (ci / e - std::sqrt(1 - s2t)) * m;
      if (!(wou.z() < 0)) return std::nullopt;
    }
    BsdfSample s;
    s.wo = si.sh.to_world(sgn * wou).normalized();
    s.transmission = wou.z() < 0;
    if (!geometry_agrees(si, s.wo, s.transmission)) return std::nullopt;
    double pdf = 0;
    const double v = eval_up(wu, sgn * si.sh.to_local(s.wo), e, &pdf);
    if (!(pdf > 0)) return std::nullopt;
    s.pdf = pdf;
    s.weight = (s.transmission ? trans_ : refl_)->eval(si) * (v / pdf);
    return s;
  }
  Color eval(const SurfaceInteraction& si, const Vec3& wo) const override {
    double pdf = 0;
    bool transmission = false;
    const double v = eval_world(si, wo, &pdf, &transmission);
    if (!(v > 0)) return Color::Zero();
    return (transmission ? trans_ : refl_)->eval(si) * v;
  }
  double pdf(const SurfaceInteraction& si, const Vec3& wo) const override {
    double pdf = 0;
    bool transmission = false;
    eval_world(si, wo, &pdf, &transmission);
    return pdf;
  }
  bool is_delta() const override { return false; }
  Color albedo_estimate() const override { return Color::Ones(); }

 private:
  // Reflection or transmission as the shading frame says must be what the
  // geometric normal says too (no light through the geometric surface on a
  // reflection, nor around it on a transmission).
  static bool geometry_agrees(const SurfaceInteraction& si, const Vec3& wo, bool transmission) {
    const double g = wo.dot(si.ng) * si.wi.dot(si.ng);
    return transmission ? g < 0 : g > 0;
  }
  double eval_world(const SurfaceInteraction& si, const Vec3& wo, double* pdf, bool* transmission) const {
    *pdf = 0;
    const Vec3 wi = si.sh.to_local(si.wi), wl = si.sh.to_local(wo);
    if (wi.z() == 0 || wl.z() == 0) return 0.0;
    *transmission = wi.z() * wl.z() < 0;
    if (!geometry_agrees(si, wo, *transmission)) return 0.0;
    const double sgn = wi.z() > 0 ? 1.0 : -1.0;
    return eval_up(sgn * wi, sgn * wl, wi.z() > 0 ? eta_ : 1.0 / eta_, pdf);
  }
  // f |cos o| (without the texture scale) and the pdf, in the flipped frame.
  double eval_up(const Vec3& wu, const Vec3& wo, double e, double* pdf) const {
    *pdf = 0;
    if (!(wu.z() > 0) || wo.z() == 0) return 0.0;
    const bool reflect = wo.z() > 0;
    Vec3 h = reflect ? Vec3(wu + wo) : Vec3(wu + e * wo);
    const double len = h.norm();
    if (!(len > 1e-12)) return 0.0;
    h /= len;
    if (h.z() < 0) h = -h;
    const double dg = mf_.D(h) * mf_.G(wu, wo, h);  // 0 unless wu·h > 0 and (wo·h) wo.z > 0
    if (!(dg > 0)) return 0.0;
    const double ci = wu.dot(h), co = wo.dot(h);
    const double f = fresnel_dielectric(ci, e);
    const double pm = mf_.pdf(wu, h);
    if (reflect) {
      *pdf = pm * f / (4 * ci);
      return f * dg / (4 * wu.z());
    }
    const double denom2 = len * len;  // (wi·h + e wo·h)^2
    *pdf = pm * (1 - f) * e * e * std::abs(co) / denom2;
    return (1 - f) * dg * ci * std::abs(co) / (wu.z() * denom2);
  }

  Microfacet mf_;
  double eta_;  // int_ior / ext_ior
  std::shared_ptr<const Texture> refl_, trans_;
};

}  // namespace

LFSIM_EXPORT_PLUGIN(Bsdf, "bsdf", "roughdielectric", kDoc, [](const scenes::SceneNode& n, Builder& b) {
  const double int_ior = read_ior(n, "int_ior", 1.5046);
  const double ext_ior = read_ior(n, "ext_ior", 1.000277);
  if (std::abs(int_ior / ext_ior - 1) < 1e-6)
    n.fail(*n.find(n.has("ext_ior") ? "ext_ior" : "int_ior"),
           "int_ior equals ext_ior: an index-matched rough interface refracts nothing (its transmission "
           "is a delta, which this microfacet model cannot represent)");
  const Microfacet mf = parse_microfacet(n);
  auto r = b.texture(n, "specular_reflectance", Color::Ones());
  auto t = b.texture(n, "specular_transmission", Color::Ones());
  return std::make_shared<RoughDielectric>(mf, int_ior / ext_ior, r, t);
});

}  // namespace lfsim::render
