// direct: direct illumination only (one diffuse bounce), with light and BSDF
// sampling combined by multiple importance sampling, seen through chains of
// mirrors and smooth glass.
static const char* kDoc = R"(direct  (integrator)
  emitter_samples  integer   light samples per camera sample                          default 1
  bsdf_samples     integer   BSDF samples per camera sample                           default 1
  max_specular     integer   delta surfaces (mirror, smooth or thin glass) followed   default 8
                             from the camera before the first non-delta one; 0: none
  hide_emitters    boolean   emitters seen directly render black                      default false
Camera paths continue through surfaces whose BSDF is delta only (conductor,
dielectric, thindielectric) with the lobe's weight, adding the emission they
reach (weight 1: light sampling cannot produce those paths). At the first
non-delta surface, direct light as without mirrors: emitter and BSDF samples
combined by MIS. A surface with delta and non-delta lobes (plastic, a mirror
with a painted back, a cut-out mask) gets direct light on its non-delta lobes,
and a BSDF sample that picks a delta lobe adds the emitter it hits with weight
1; the chain ends there. Left out, as all indirect light: caustics (light
reaching a diffuse surface through a mirror or glass) and what lies behind a
mixed surface's delta lobe or beyond max_specular (black). The default 8 holds
a mirror seen in a mirror through a glass pane (2 interfaces each) with room
for internal reflections; it costs only where chains are that long.
Example: <integrator type="direct"><integer name="emitter_samples" value="4"/></integrator>)";

#include "footprint.h"
#include "light_sampling.h"
#include "path_wavefront.h"

#include "lfsim/core/error.h"
#include "lfsim/render/integrators.h"
#include "lfsim/render/registry.h"

namespace lfsim::render {
namespace {

// Light arriving at si straight from the emitters: emitter and BSDF
// samples, MIS-weighted; a BSDF sample in a delta lobe (of a mixed
// surface) adds what it hits with weight 1. Each term is added to L
// times beta (the chain's weight; exactly 1 without a chain, so that
// scenes without delta surfaces render as they did before chains).
void add_direct_light(const DirectParams& p, const Scene& scene, const SurfaceInteraction& si, const Bsdf& bsdf,
                      const Color& beta, Sampler& sampler, std::uint64_t& rays, Color& L) {
  const double nl = p.emitter_samples, nb = p.bsdf_samples;
  for (int k = 0; k < p.emitter_samples; ++k)
    L += beta * estimate_direct_light(scene, si, bsdf, sampler, rays, nl, nb);
  for (int k = 0; k < p.bsdf_samples; ++k) {
    const double u1 = sampler.get1d();
    const Vec2 u2 = sampler.get2d();
    const auto bs = bsdf.sample(si, u1, u2);
    if (!bs) continue;
    SurfaceInteraction hit;
    ++rays;
    const Ray r{si.spawn_origin(bs->wo), bs->wo, 0.0, kInf};
    if (!scene.intersect(r, &hit)) {
      if (scene.environment()) {
        const double w = bs->delta ? 1.0 : mis_power(nb * bs->pdf, nl * light_pdf_env(scene, r.d));
        L += beta * (bs->weight * scene.environment()->eval_environment(r.d) * (w / nb));
      }
      continue;
    }
    if (hit.shape->emitter) {
      const Color Le = hit.shape->emitter->eval_surface(hit);
      if (!is_black(Le)) {
        const double w = bs->delta ? 1.0 : mis_power(nb * bs->pdf, nl * light_pdf_area(scene, si.p, hit));
        L += beta * (bs->weight * Le * (w / nb));
      }
    }
  }
}

}  // namespace

// One vertex of direct's camera path: the ray `ray` (depth `depth`, the
// number of delta surfaces before it) hit si. Adds the emission seen there
// and, at a non-delta surface, the direct light to L (times beta); at a
// delta surface, samples one lobe into beta and returns the continuation
// ray (its footprint reflected into *reflected at a planar mirror), nullopt
// where the path ends. Li's loop and the batched core's scalar lanes
// (path_wavefront.cpp) share it.
std::optional<Ray> direct_vertex(const DirectParams& p, const Scene& scene, const Ray& ray,
                                 const SurfaceInteraction& si, int depth, Color& beta, Color& L, Sampler& sampler,
                                 std::uint64_t& rays, PixelFootprint* reflected) {
  const bool show_emitters = depth > 0 || !p.hide_emitters;
  if (si.shape->emitter && show_emitters) L += beta * si.shape->emitter->eval_surface(si);
  const Bsdf& bsdf = *si.shape->bsdf;
  if (bsdf.reflects_nothing()) return std::nullopt;  // nothing is reflected: its emission alone
  if (!bsdf.is_delta()) {
    add_direct_light(p, scene, si, bsdf, beta, sampler, rays, L);
    return std::nullopt;
  }
  // A delta surface: one sampled lobe (reflection or refraction by its
  // Fresnel weight) continues the chain.
  if (depth >= p.max_specular) return std::nullopt;
  const double u1 = sampler.get1d();
  const Vec2 u2 = sampler.get2d();
  const auto bs = bsdf.sample(si, u1, u2);
  if (!bs) return std::nullopt;
  beta *= bs->weight;
  if (is_black(beta)) return std::nullopt;
  const PixelFootprint* fp = nullptr;
  if (ray.footprint && !bs->transmission && bsdf.is_mirror_at(si)) fp = reflect_footprint(*ray.footprint, si, *reflected);
  return Ray{si.spawn_origin(bs->wo), bs->wo, 0.0, kInf, fp};
}

namespace {

class DirectIntegrator final : public SamplingIntegrator {
 public:
  explicit DirectIntegrator(DirectParams p) : p_(p) {}
  std::string name() const override { return "direct"; }
  void check_scene(const Scene& scene) const override { require_emitters(scene, "direct"); }

  // Scenes the batched core serves (path_wavefront.h) go through it; the
  // others, and auto's pilot (which calls Li), through the scalar loop.
  void render_tile(const Scene& scene, const Tile& tile, ImageBuffer& out, RenderStats& stats) const override {
    if (!p_.batched || !render_tile_wavefront_direct(p_, scene, tile, out, stats, tables_))
      SamplingIntegrator::render_tile(scene, tile, out, stats);
  }

  Color Li(const Scene& scene, const Ray& camera_ray, Sampler& sampler, std::uint64_t& rays,
           bool* camera_hit) const override {
    Color L = Color::Zero(), beta = Color::Ones();
    Ray ray = camera_ray;
    PixelFootprint reflected[2];  // footprints after planar-mirror bounces (alternating)
    for (int depth = 0;; ++depth) {
      SurfaceInteraction si;
      ++rays;
      const bool hit = scene.intersect(ray, &si);
      if (depth == 0 && camera_hit) *camera_hit = hit;
      if (!hit) {
        const bool show_emitters = depth > 0 || !p_.hide_emitters;
        if (scene.environment() && show_emitters) L += beta * scene.environment()->eval_environment(ray.d);
        return L;
      }
      const auto next = direct_vertex(p_, scene, ray, si, depth, beta, L, sampler, rays, &reflected[depth & 1]);
      if (!next) return L;
      ray = *next;
    }
  }

 private:
  DirectParams p_;
  WavefrontCache tables_;  // the batched core's tables of the scene it renders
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
  p.max_specular = static_cast<int>(n.get_integer("max_specular", p.max_specular));
  if (p.max_specular < 0) n.fail(*n.find("max_specular"), "max_specular must be >= 0");
  p.hide_emitters = n.get_boolean("hide_emitters", false);
  return make_direct(p);
});

}  // namespace lfsim::render
