// dielectric: smooth dielectric interface (glass), reflection and refraction
// chosen by the Fresnel term.
static const char* kDoc = R"(dielectric  (bsdf)
  int_ior                float | string  interior IOR or a name (bk7, water, ...)  default bk7 (1.5046)
  ext_ior                float | string  exterior IOR                              default air (1.000277)
  specular_reflectance   rgb | float     scale of the reflected part              default 1
  specular_transmission  rgb | float     scale of the transmitted part            default 1
Example: <bsdf type="dielectric"><float name="int_ior" value="1.5"/></bsdf>)";

#include <cmath>

#include "bsdfs.h"

#include "lfsim/render/registry.h"

namespace lfsim::render {

namespace {

class Dielectric final : public Bsdf {
 public:
  Dielectric(double eta, std::shared_ptr<const Texture> r, std::shared_ptr<const Texture> t)
      : eta_(eta), refl_(std::move(r)), trans_(std::move(t)) {}

  std::optional<BsdfSample> sample(const SurfaceInteraction& si, double u1,
                                   const Vec2&) const override {
    const Vec3& n = si.sh.n;
    const double ci = n.dot(si.wi);
    double ct = 0;
    const double f = fresnel_dielectric(ci, eta_, &ct);
    BsdfSample s;
    s.delta = true;
    if (u1 < f) {
      s.wo = 2 * ci * n - si.wi;
      s.pdf = f;
      s.weight = refl_->eval(si);
    } else {
      // Refraction: wo = -wi / e + (ci / e + ct) n with ct signed opposite to ci.
      const double e = ci >= 0 ? eta_ : 1.0 / eta_;
      s.wo = (-si.wi / e + (ci / e + ct) * n).normalized();
      s.pdf = 1 - f;
      s.transmission = true;
      // Radiance is scaled by (n_camera_side / n_far_side)^2 across the interface.
      s.weight = trans_->eval(si) / (e * e);
    }
    return s;
  }
  Color eval(const SurfaceInteraction&, const Vec3&) const override { return Color::Zero(); }
  double pdf(const SurfaceInteraction&, const Vec3&) const override { return 0.0; }
  bool is_delta() const override { return true; }
  Color albedo_estimate() const override { return Color::Ones(); }

 private:
  double eta_;
  std::shared_ptr<const Texture> refl_, trans_;
};

}  // namespace

LFSIM_EXPORT_PLUGIN(Bsdf, "bsdf", "dielectric", kDoc, [](const scenes::SceneNode& n, Builder& b) {
  const double int_ior = read_ior(n, "int_ior", 1.5046);
  const double ext_ior = read_ior(n, "ext_ior", 1.000277);
  auto r = b.texture(n, "specular_reflectance", Color::Ones());
  auto t = b.texture(n, "specular_transmission", Color::Ones());
  return std::make_shared<Dielectric>(int_ior / ext_ior, r, t);
});

}  // namespace lfsim::render
