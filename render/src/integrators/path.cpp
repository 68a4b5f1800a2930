// path: unidirectional path tracer with next-event estimation, multiple
// importance sampling (power heuristic), Russian roulette and specular
// chains through mirrors and glass. Scenes without mirrors, glass or an
// environment, lit by area and point lights, go through the batched core
// (path_wavefront.h: Embree packets, SIMD shading of constant diffuse flat
// meshes, the scalar vertex below for every other surface).
static const char* kDoc = R"(path  (integrator)
  max_depth      integer   longest path, segments (1: emitters seen, 2: direct light); -1 unlimited   default -1
  rr_depth       integer   Russian roulette from this depth on                                      default 5
  hide_emitters  boolean   emitters seen directly render black                                      default false
Example: <integrator type="path"><integer name="max_depth" value="8"/></integrator>)";

#include "footprint.h"
#include "light_sampling.h"
#include "path_wavefront.h"

#include "lfsim/core/error.h"
#include "lfsim/render/integrators.h"
#include "lfsim/render/registry.h"

namespace lfsim::render {

// One vertex of the path tracer: the ray `ray` (depth `depth`) hit si.
// Adds the emission seen there and next-event estimation to st.L, samples
// the BSDF and returns the continuation ray, or nullopt where the path ends.
// Li's loop and the batched tracer's scalar lanes (path_wavefront.cpp) share it.
std::optional<Ray> path_vertex(const PathParams& p, const Scene& scene, const Ray& ray,
                               const SurfaceInteraction& si, int depth, PathState& st, Sampler& sampler,
                               std::uint64_t& rays, PixelFootprint* reflected) {
  const int max_depth = p.max_depth;
  // A vertex at `depth` closes a path of depth + 1 segments.
  const bool emission_allowed = max_depth < 0 || depth < max_depth;
  if (si.shape->emitter && emission_allowed && !(depth == 0 && p.hide_emitters)) {
    const Color Le = si.shape->emitter->eval_surface(si);
    if (!is_black(Le)) {
      const double w = st.specular ? 1.0 : mis_power(st.prev_pdf, light_pdf_area(scene, st.prev_p, si));
      st.L += st.beta * Le * w;
    }
  }
  if (max_depth >= 0 && depth + 2 > max_depth) return std::nullopt;
  const Bsdf& bsdf = *si.shape->bsdf;
  if (bsdf.reflects_nothing()) return std::nullopt;  // nothing leaves this surface but its emission
  if (!bsdf.is_delta()) st.L += st.beta * estimate_direct_light(scene, si, bsdf, sampler, rays);
  const double u1 = sampler.get1d();
  const Vec2 u2 = sampler.get2d();
  const auto bs = bsdf.sample(si, u1, u2);
  if (!bs) return std::nullopt;
  st.beta *= bs->weight;
  if (is_black(st.beta)) return std::nullopt;
  st.specular = bs->delta;
  st.prev_pdf = bs->pdf;
  st.prev_p = si.p;
  if (depth + 1 >= p.rr_depth) {
    const double q = std::min(st.beta.maxCoeff(), 0.95);
    if (sampler.get1d() >= q) return std::nullopt;
    st.beta /= q;
  }
  const PixelFootprint* fp = nullptr;
  if (ray.footprint && bs->delta && !bs->transmission && bsdf.is_mirror_at(si))
    fp = reflect_footprint(*ray.footprint, si, *reflected);
  return Ray{si.spawn_origin(bs->wo), bs->wo, 0.0, kInf, fp};
}

namespace {

class PathIntegrator final : public SamplingIntegrator {
 public:
  explicit PathIntegrator(PathParams p) : p_(p) {}
  std::string name() const override { return "path"; }
  void check_scene(const Scene& scene) const override { require_emitters(scene, "path"); }

  // Scenes the batched tracer serves (path_wavefront.h) go through it; the
  // others, and auto's pilot (which calls Li), through the scalar loop.
  void render_tile(const Scene& scene, const Tile& tile, ImageBuffer& out, RenderStats& stats) const override {
    if (!p_.batched || !render_tile_wavefront(p_, scene, tile, out, stats, tables_))
      SamplingIntegrator::render_tile(scene, tile, out, stats);
  }

  Color Li(const Scene& scene, const Ray& camera_ray, Sampler& sampler, std::uint64_t& rays,
           bool* camera_hit) const override {
    PathState st;
    Ray ray = camera_ray;
    PixelFootprint reflected[2];  // footprints after planar-mirror bounces (alternating)
    for (int depth = 0;; ++depth) {
      SurfaceInteraction si;
      ++rays;
      const bool hit = scene.intersect(ray, &si);
      if (depth == 0 && camera_hit) *camera_hit = hit;
      if (!hit) {
        const bool emission_allowed = p_.max_depth < 0 || depth < p_.max_depth;
        if (scene.environment() && emission_allowed && !(depth == 0 && p_.hide_emitters)) {
          const double w = st.specular ? 1.0 : mis_power(st.prev_pdf, light_pdf_env(scene, ray.d));
          st.L += st.beta * scene.environment()->eval_environment(ray.d) * w;
        }
        break;
      }
      const auto next = path_vertex(p_, scene, ray, si, depth, st, sampler, rays, &reflected[depth & 1]);
      if (!next) break;
      ray = *next;
    }
    return st.L;
  }

 private:
  PathParams p_;
  WavefrontCache tables_;  // the batched core's tables of the scene it renders
};

}  // namespace

std::shared_ptr<Integrator> make_path(const PathParams& p) { return std::make_shared<PathIntegrator>(p); }

PathParams read_path_params(const scenes::SceneNode& n) {
  PathParams p;
  p.max_depth = static_cast<int>(n.get_integer("max_depth", -1));
  if (p.max_depth < -1 || p.max_depth == 0) n.fail(*n.find("max_depth"), "max_depth must be -1 (unlimited) or >= 1");
  p.rr_depth = static_cast<int>(n.get_integer("rr_depth", 5));
  if (p.rr_depth < 1) n.fail(*n.find("rr_depth"), "rr_depth must be >= 1");
  p.hide_emitters = n.get_boolean("hide_emitters", false);
  return p;
}

LFSIM_EXPORT_PLUGIN(Integrator, "integrator", "path", kDoc, [](const scenes::SceneNode& n, Builder&) {
  return make_path(read_path_params(n));
});

}  // namespace lfsim::render
