// thindielectric: a thin, smooth dielectric sheet (a window pane, a soap
// film) as Mitsuba 3 models it: both faces coincide, so light is either
// reflected (the sum of all its internal bounces) or passes straight
// through without being displaced. Both sides behave alike.
static const char* kDoc = R"(thindielectric  (bsdf)
  int_ior                float | string    interior IOR or a name (see dielectric)  default bk7 (1.5046)
  ext_ior                float | string    exterior IOR                             default air (1.000277)
  specular_reflectance   rgb | float | texture  scale of the reflected part         default 1
  specular_transmission  rgb | float | texture  scale of the transmitted part       default 1
Example: <bsdf type="thindielectric"><string name="int_ior" value="bk7"/></bsdf>)";

// With R the Fresnel reflectance of one face at the angle of incidence and
// T = 1 - R, a ray bounces inside the sheet and the reflected series is
//   R' = R + T^2 R (1 + R^2 + R^4 + ...) = R + T^2 R / (1 - R^2),
// the transmitted share T' = 1 - R'. The sheet neither absorbs nor scales
// radiance (it leaves into the medium it came from), so R' + T' = 1.

#include <cmath>

#include "bsdfs.h"

#include "lfsim/render/registry.h"

namespace lfsim::render {
namespace {

class ThinDielectric final : public Bsdf {
 public:
  ThinDielectric(double eta, std::shared_ptr<const Texture> r, std::shared_ptr<const Texture> t)
      : eta_(eta), refl_(std::move(r)), trans_(std::move(t)) {}

  std::optional<BsdfSample> sample(const SurfaceInteraction& si, double u1, const Vec2&) const override {
    const Vec3& n = si.sh.n;
    const double ci = n.dot(si.wi);
    if (ci == 0) return std::nullopt;
    const double r = reflectance(std::abs(ci));
    BsdfSample s;
    s.delta = true;
    if (u1 < r) {
      s.wo = 2 * ci * n - si.wi;
      if (s.wo.dot(si.ng) * si.wi.dot(si.ng) <= 0) return std::nullopt;  // reflected through the sheet
      s.pdf = r;
      s.weight = refl_->eval(si);
    } else {
      s.wo = -si.wi;
      s.pdf = 1 - r;
      s.transmission = true;
      s.weight = trans_->eval(si);
    }
    return s;
  }
  Color eval(const SurfaceInteraction&, const Vec3&) const override { return Color::Zero(); }
  double pdf(const SurfaceInteraction&, const Vec3&) const override { return 0.0; }
  bool is_delta() const override { return true; }
  Color albedo_estimate() const override {
    const double r = reflectance(1.0);
    return refl_->mean() * r + trans_->mean() * (1 - r);
  }

 private:
  // R' at |cos theta| = c (the same from both sides: a symmetric slab).
  double reflectance(double c) const {
    const double r = fresnel_dielectric(c, eta_);
    if (r >= 1) return 1.0;  // total internal reflection (ext_ior > int_ior)
    const double t = 1 - r;
    return r + t * t * r / (1 - r * r);
  }

  double eta_;
  std::shared_ptr<const Texture> refl_, trans_;
};

}  // namespace

LFSIM_EXPORT_PLUGIN(Bsdf, "bsdf", "thindielectric", kDoc, [](const scenes::SceneNode& n, Builder& b) {
  const double int_ior = read_ior(n, "int_ior", 1.5046);
  const double ext_ior = read_ior(n, "ext_ior", 1.000277);
  auto r = b.texture(n, "specular_reflectance", Color::Ones());
  auto t = b.texture(n, "specular_transmission", Color::Ones());
  if ((r->mean() < 0).any()) n.fail(*n.find("specular_reflectance"), "specular_reflectance must not be negative");
  if ((t->mean() < 0).any())
    n.fail(*n.find("specular_transmission"), "specular_transmission must not be negative");
  return std::make_shared<ThinDielectric>(int_ior / ext_ior, r, t);
});

}  // namespace lfsim::render
