// path: unidirectional path tracer with next-event estimation, multiple
// importance sampling (power heuristic), Russian roulette and specular
// chains through mirrors and glass.
static const char* kDoc = R"(path  (integrator)
  max_depth      integer   longest path, segments (1: emitters seen, 2: direct light); -1 unlimited   default -1
  rr_depth       integer   Russian roulette from this depth on                                      default 5
  hide_emitters  boolean   emitters seen directly render black                                      default false
Example: <integrator type="path"><integer name="max_depth" value="8"/></integrator>)";

#include "footprint.h"
#include "light_sampling.h"

#include "lfsim/core/error.h"
#include "lfsim/render/integrators.h"
#include "lfsim/render/registry.h"

namespace lfsim::render {
namespace {

class PathIntegrator final : public SamplingIntegrator {
 public:
  explicit PathIntegrator(PathParams p) : p_(p) {}
  std::string name() const override { return "path"; }
  void check_scene(const Scene& scene) const override { require_emitters(scene, "path"); }

  Color Li(const Scene& scene, const Ray& camera_ray, Sampler& sampler, std::uint64_t& rays,
           bool* camera_hit) const override {
    Color L = Color::Zero(), beta = Color::Ones();
    Ray ray = camera_ray;
    bool specular = true;  // the camera "vertex" counts as specular: no MIS
    double prev_pdf = 0;
    Vec3 prev_p = ray.o;
    const int max_depth = p_.max_depth;
    PixelFootprint reflected[2];  // footprints after planar-mirror bounces (alternating)
    for (int depth = 0;; ++depth) {
      // A vertex at `depth` closes a path of depth + 1 segments.
      const bool emission_allowed = max_depth < 0 || depth < max_depth;
      SurfaceInteraction si;
      ++rays;
      const bool hit = scene.intersect(ray, &si);
      if (depth == 0 && camera_hit) *camera_hit = hit;
      if (!hit) {
        if (scene.environment() && emission_allowed && !(depth == 0 && p_.hide_emitters)) {
          const double w = specular ? 1.0 : mis_power(prev_pdf, light_pdf_env(scene, ray.d));
          L += beta * scene.environment()->eval_environment(ray.d) * w;
        }
        break;
      }
      if (si.shape->emitter && emission_allowed && !(depth == 0 && p_.hide_emitters)) {
        const Color Le = si.shape->emitter->eval_surface(si);
        if (!is_black(Le)) {
          const double w = specular ? 1.0 : mis_power(prev_pdf, light_pdf_area(scene, prev_p, si));
          L += beta * Le * w;
        }
      }
      if (max_depth >= 0 && depth + 2 > max_depth) break;
      const Bsdf& bsdf = *si.shape->bsdf;
      if (bsdf.reflects_nothing()) break;  // nothing leaves this surface but its emission
      if (!bsdf.is_delta()) L += beta * estimate_direct_light(scene, si, bsdf, sampler, rays);
      const double u1 = sampler.get1d();
      const Vec2 u2 = sampler.get2d();
      const auto bs = bsdf.sample(si, u1, u2);
      if (!bs) break;
      beta *= bs->weight;
      if (is_black(beta)) break;
      specular = bs->delta;
      prev_pdf = bs->pdf;
      prev_p = si.p;
      if (depth + 1 >= p_.rr_depth) {
        const double q = std::min(beta.maxCoeff(), 0.95);
        if (sampler.get1d() >= q) break;
        beta /= q;
      }
      const PixelFootprint* fp = nullptr;
      if (ray.footprint && bs->delta && !bs->transmission && bsdf.is_mirror_at(si))
        fp = reflect_footprint(*ray.footprint, si, reflected[depth & 1]);
      ray = Ray{si.spawn_origin(bs->wo), bs->wo, 0.0, kInf, fp};
    }
    return L;
  }

 private:
  PathParams p_;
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
