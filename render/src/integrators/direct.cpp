// direct: direct illumination only (one diffuse bounce), with light and BSDF
// sampling combined by multiple importance sampling.
static const char* kDoc = R"(direct  (integrator)
  emitter_samples  integer   light samples per camera sample         default 1
  bsdf_samples     integer   BSDF samples per camera sample          default 1
  hide_emitters    boolean   emitters seen directly render black     default false
Refuses scenes with mirrors or glass (exit 2): light through them needs path.
Example: <integrator type="direct"><integer name="emitter_samples" value="4"/></integrator>)";

#include "light_sampling.h"

#include "lfsim/core/error.h"
#include "lfsim/render/integrators.h"
#include "lfsim/render/registry.h"

namespace lfsim::render {
namespace {

class DirectIntegrator final : public SamplingIntegrator {
 public:
  explicit DirectIntegrator(DirectParams p) : p_(p) {}
  std::string name() const override { return "direct"; }
  void check_scene(const Scene& scene) const override {
    require_emitters(scene, "direct");
    for (const auto& s : scene.shapes())
      if (s->bsdf && s->bsdf->has_delta())
        throw InputError(scene.source.string() + ": integrator 'direct' cannot render shape '" + s->name +
                         "': its BSDF is a mirror or smooth glass, whose light arrives along specular paths "
                         "that direct illumination does not follow; use 'path' or 'auto'");
  }

  Color Li(const Scene& scene, const Ray& ray, Sampler& sampler, std::uint64_t& rays,
           bool* camera_hit) const override {
    SurfaceInteraction si;
    ++rays;
    const bool hit = scene.intersect(ray, &si);
    if (camera_hit) *camera_hit = hit;
    if (!hit) {
      if (scene.environment() && !p_.hide_emitters) return scene.environment()->eval_environment(ray.d);
      return Color::Zero();
    }
    Color L = Color::Zero();
    if (si.shape->emitter && !p_.hide_emitters) L += si.shape->emitter->eval_surface(si);
    const Bsdf& bsdf = *si.shape->bsdf;
    if (bsdf.reflects_nothing()) return L;  // nothing is reflected: its emission alone
    const double nl = p_.emitter_samples, nb = p_.bsdf_samples;
    for (int k = 0; k < p_.emitter_samples; ++k) L += estimate_direct_light(scene, si, bsdf, sampler, rays, nl, nb);
    for (int k = 0; k < p_.bsdf_samples; ++k) {
      const double u1 = sampler.get1d();
      const Vec2 u2 = sampler.get2d();
      const auto bs = bsdf.sample(si, u1, u2);
      if (!bs) continue;
      SurfaceInteraction hit;
      ++rays;
      const Ray r{si.spawn_origin(bs->wo), bs->wo, 0.0, kInf};
      if (!scene.intersect(r, &hit)) {
        if (scene.environment()) {
          const double w = mis_power(nb * bs->pdf, nl * light_pdf_env(scene, r.d));
          L += bs->weight * scene.environment()->eval_environment(r.d) * (w / nb);
        }
        continue;
      }
      if (hit.shape->emitter) {
        const Color Le = hit.shape->emitter->eval_surface(hit);
        if (!is_black(Le)) {
          const double w = mis_power(nb * bs->pdf, nl * light_pdf_area(scene, si.p, hit));
          L += bs->weight * Le * (w / nb);
        }
      }
    }
    return L;
  }

 private:
  DirectParams p_;
};

}  // namespace

std::shared_ptr<Integrator> make_direct(const DirectParams& p) { return std::make_shared<DirectIntegrator>(p); }

void require_emitters(const Scene& scene, const std::string& integrator) {
  for (const auto& e : scene.emitters())
    if (e->emits()) return;
  throw InputError(scene.source.string() + ": the scene has no emitter with non-zero emission, so integrator '" +
                   integrator + "' would render a black image; add an emitter (area, point, constant)");
}

LFSIM_EXPORT_PLUGIN(Integrator, "integrator", "direct", kDoc, [](const scenes::SceneNode& n, Builder&) {
  DirectParams p;
  p.emitter_samples = static_cast<int>(n.get_integer("emitter_samples", 1));
  p.bsdf_samples = static_cast<int>(n.get_integer("bsdf_samples", 1));
  if (p.emitter_samples < 0 || p.bsdf_samples < 0 || p.emitter_samples + p.bsdf_samples == 0)
    n.fail("emitter_samples and bsdf_samples must be >= 0 and not both 0");
  p.hide_emitters = n.get_boolean("hide_emitters", false);
  return make_direct(p);
});

}  // namespace lfsim::render
