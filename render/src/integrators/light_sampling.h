// Next-event estimation shared by the direct and path integrators.
#pragma once

#include <cstdint>

#include "lfsim/render/base/bsdf.h"
#include "lfsim/render/base/emitter.h"
#include "lfsim/render/sampler.h"
#include "lfsim/render/scene.h"

namespace lfsim::render {

// One light sample at si (emitter picked uniformly), MIS-weighted against
// BSDF sampling with the power heuristic. n_light / n_bsdf are the sample
// counts of each strategy (Veach's weights with counts).
inline Color estimate_direct_light(const Scene& scene, const SurfaceInteraction& si, const Bsdf& bsdf,
                                   Sampler& sampler, std::uint64_t& rays, double n_light = 1,
                                   double n_bsdf = 1) {
  const auto& emitters = scene.emitters();
  const double u_pick = sampler.get1d();
  const Vec2 u = sampler.get2d();
  if (emitters.empty()) return Color::Zero();
  const std::size_t n = emitters.size();
  const std::size_t k = std::min<std::size_t>(static_cast<std::size_t>(u_pick * n), n - 1);
  const double sel = 1.0 / static_cast<double>(n);
  const Emitter& e = *emitters[k];
  const auto es = e.sample(si.p, u);
  if (!es || es->pdf <= 0 || is_black(es->radiance)) return Color::Zero();
  const Color f = bsdf.eval(si, es->wo);
  if (is_black(f)) return Color::Zero();
  Ray shadow;
  shadow.o = si.spawn_origin(es->wo);
  shadow.d = es->wo;
  shadow.tmin = 0;
  shadow.tmax = kInf;
  if (!std::isinf(es->dist)) {
    // Aim from the offset origin at the light point itself and stop short of
    // it by a relative margin well above Embree's single-precision error, so
    // that the light's own surface never shadows it.
    const Vec3 to_light = si.p + es->dist * es->wo - shadow.o;
    const double len = to_light.norm();
    shadow.d = to_light / len;
    shadow.tmax = len * (1 - 1e-4);
  }
  ++rays;
  if (scene.occluded(shadow)) return Color::Zero();
  const double light_pdf = es->pdf * sel;
  const double w = es->delta ? 1.0 : mis_power(n_light * light_pdf, n_bsdf * bsdf.pdf(si, es->wo));
  return f * es->radiance * (w / (light_pdf * n_light));
}

// Emitter selection pdf times the emitter's own solid-angle pdf for a BSDF
// sampled ray from ref_p that hit an area light at `hit`.
inline double light_pdf_area(const Scene& scene, const Vec3& ref_p, const SurfaceInteraction& hit) {
  return hit.shape->emitter->pdf_area_hit(ref_p, hit) / static_cast<double>(scene.emitters().size());
}
inline double light_pdf_env(const Scene& scene, const Vec3& dir) {
  return scene.environment()->pdf_direction(dir) / static_cast<double>(scene.emitters().size());
}

// The light-transport integrators need something that emits.
void require_emitters(const Scene& scene, const std::string& integrator);

}  // namespace lfsim::render
