// auto: picks the cheapest integrator that renders the scene correctly and
// says why (logged with every render).
static const char* kDoc = R"(auto  (integrator, the default)
  max_depth, rr_depth, hide_emitters   passed to the integrator chosen (see path)
Rules, in order: max_depth = 2 in a scene without mirrors or glass -> direct; max_depth = 1 -> path;
  otherwise a pilot render (a sparse 80 x 60 grid of pixels, 16 spp, both integrators on the same
  samples) measures the share of indirect light: below 0.5 % -> direct; else the one with the
  smaller expected relMSE x cost at the render's sample count: path's relMSE is its variance / spp,
  direct's the indirect light it leaves out (squared) plus its variance / spp; cost is rays per
  sample (counted, not timed, so the choice is reproducible). Few samples favour direct, many
  favour path. Mirrors and glass go through the same pilot: direct follows their specular chains
  (max_specular, see direct; at most max_depth - 2 when max_depth is set), and what it leaves out
  there (caustics, chains behind mixed surfaces) is indirect light the pilot measures.
Example: <integrator type="auto"/>)";

#include <algorithm>
#include <cstdio>
#include <string>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "light_sampling.h"

#include "lfsim/core/error.h"
#include "lfsim/render/integrators.h"
#include "lfsim/render/registry.h"

namespace lfsim::render {

PathParams read_path_params(const scenes::SceneNode& n);

void AutoIntegrator::render_tile(const Scene&, const Tile&, ImageBuffer&, RenderStats&) const {
  throw InternalError("the auto integrator must be resolved with choose_integrator() before rendering");
}

namespace {

constexpr double kIndirectThreshold = 0.005;
constexpr int kPilotW = 80, kPilotH = 60, kPilotSpp = 16;

// What the pilot measures, summed over its pixels. Per pixel, with the same
// samples for both integrators: d, p the direct and path sample means, their
// per-sample variances, and the paired variance of p - d. The reference
// radiance r is estimated by p. The normalisation (r^2 + 0.01) is relMSE's
// (Rousselle et al.), as the integrator study reports it.
struct PilotSums {
  double lum_direct = 0, lum_path = 0;  // mean luminances
  double var_direct = 0, var_path = 0;  // sum of per-sample variance / (r^2 + 0.01)
  double bias2 = 0;                     // sum of (p - d)^2 - var(p - d) / n, over (r^2 + 0.01)
  std::uint64_t rays_direct = 0, rays_path = 0, samples = 0, pixels = 0;
  void add(const PilotSums& o) {
    lum_direct += o.lum_direct, lum_path += o.lum_path, var_direct += o.var_direct, var_path += o.var_path;
    bias2 += o.bias2, rays_direct += o.rays_direct, rays_path += o.rays_path, samples += o.samples, pixels += o.pixels;
  }
};

PilotSums pilot(const Scene& scene, const SamplingIntegrator& direct, const SamplingIntegrator& path) {
  const Sensor& sensor = scene.sensor();
  // The grid covers the pixels rendered: the film's crop window, indexed
  // (for the sampler) by film pixel as the render does.
  const int W = sensor.film.window_width(), H = sensor.film.window_height();
  const int x0 = sensor.film.crop_x, y0 = sensor.film.crop_y, film_w = sensor.film.width;
  const int gx = kPilotW, gy = kPilotH, spp = kPilotSpp;
  std::vector<PilotSums> rows(gy);
  tbb::parallel_for(0, gy, [&](int j) {
    // The pilot's own seed, not the render's: auto's choice depends on the
    // scene and its sample count only, so renders that differ only in their
    // seed (independent renders for a variance estimate) use one integrator.
    Sampler sampler(0x9170u, spp);
    PilotSums& row = rows[j];
    const int y = y0 + std::min(H - 1, static_cast<int>((j + 0.5) * H / gy));
    for (int i = 0; i < gx; ++i) {
      const int x = x0 + std::min(W - 1, static_cast<int>((i + 0.5) * W / gx));
      double sd = 0, sp = 0, sdd = 0, spp2 = 0, sdiff2 = 0;
      int n = 0;
      for (int s = 0; s < spp; ++s) {
        sampler.start(static_cast<std::uint64_t>(y) * film_w + x, s);
        const Vec2 off = sampler.get2d() - Vec2::Constant(0.5);
        const auto ray = sensor.needs_lens_sample() ? sensor.ray_for_sample(Vec2(x, y) + off, sampler.get2d())
                                                    : sensor.ray_for_pixel(Vec2(x, y) + off);
        if (!ray) continue;
        Sampler s2 = sampler;
        const Color a = direct.Li(scene, *ray, sampler, row.rays_direct, nullptr);
        const Color b = path.Li(scene, *ray, s2, row.rays_path, nullptr);
        const double la = a.isFinite().all() ? luminance(a) : 0.0;
        const double lb = b.isFinite().all() ? luminance(b) : 0.0;
        sd += la, sp += lb, sdd += la * la, spp2 += lb * lb, sdiff2 += (lb - la) * (lb - la);
        ++n;
      }
      row.samples += n;
      if (n < 2) continue;
      const double md = sd / n, mp = sp / n;
      const double vd = std::max(0.0, (sdd - n * md * md) / (n - 1));
      const double vp = std::max(0.0, (spp2 - n * mp * mp) / (n - 1));
      const double vdiff = std::max(0.0, (sdiff2 - n * (mp - md) * (mp - md)) / (n - 1));
      const double norm = 1.0 / (mp * mp + 0.01);
      row.lum_direct += md, row.lum_path += mp;
      row.var_direct += vd * norm, row.var_path += vp * norm;
      row.bias2 += ((mp - md) * (mp - md) - vdiff / n) * norm;
      ++row.pixels;
    }
  });
  PilotSums total;
  for (const PilotSums& r : rows) total.add(r);
  return total;
}

}  // namespace

IntegratorChoice choose_integrator(const Scene& scene) {
  auto* a = dynamic_cast<const AutoIntegrator*>(scene.integrator.get());
  if (!a) return {scene.integrator, "integrator '" + scene.integrator->name() + "' given by the scene"};
  const PathParams& pp = a->params();
  DirectParams dp;
  dp.hide_emitters = pp.hide_emitters;
  // direct's paths: up to max_specular delta vertices, a diffuse one and the
  // light, so max_specular + 2 segments; never longer than path would trace.
  if (pp.max_depth >= 0) dp.max_specular = std::max(0, std::min(dp.max_specular, pp.max_depth - 2));
  const Shape* specular = nullptr;
  for (const auto& s : scene.shapes())
    if (s->bsdf && s->bsdf->has_delta()) {
      specular = s.get();
      break;
    }
  if (pp.max_depth == 2 && !specular)
    return {make_direct(dp), "auto chose direct: max_depth = 2 asks for direct light only"};
  if (pp.max_depth == 1) return {make_path(pp), "auto chose path: max_depth = 1 (emitters seen directly)"};
  require_emitters(scene, "auto");
  auto direct = std::static_pointer_cast<SamplingIntegrator>(make_direct(dp));
  auto path = std::static_pointer_cast<SamplingIntegrator>(make_path(pp));
  const PilotSums m = pilot(scene, *direct, *path);
  const double share = m.lum_path > 0 ? std::max(0.0, (m.lum_path - m.lum_direct) / m.lum_path) : 0.0;
  std::string pilot_desc = "pilot: " + std::to_string(kPilotW) + "x" + std::to_string(kPilotH) + " pixels, " +
                           std::to_string(kPilotSpp) + " spp";
  if (specular)
    pilot_desc += "; direct follows the specular chains of mirrors and glass (shape '" + specular->name +
                  "' is one), and the caustics it leaves out count as indirect light";
  char buf[768];
  if (share < kIndirectThreshold) {
    std::snprintf(buf, sizeof buf, "auto chose direct: indirect light is %.2f %% of the image (%s; threshold %.1f %%)",
                  100 * share, pilot_desc.c_str(), 100 * kIndirectThreshold);
    return {direct, buf};
  }
  // Expected error and cost of each at the render's sample count N: path is
  // unbiased, relMSE = var / N; direct misses the indirect light, relMSE =
  // bias^2 + var / N. Cost per sample: rays traced (render time follows it:
  // both integrators trace 3-5 Mrays/s on the built-in scenes). The more
  // efficient (1 / (relMSE x cost)) is chosen; everything is counted, not
  // timed, so the choice is reproducible.
  const int N = std::max(1, scene.sensor().sampler.sample_count);
  const double px = static_cast<double>(std::max<std::uint64_t>(m.pixels, 1));
  const double samples = static_cast<double>(std::max<std::uint64_t>(m.samples, 1));
  const double err_path = m.var_path / px / N;
  const double err_direct = std::max(0.0, m.bias2 / px) + m.var_direct / px / N;
  const double cost_path = m.rays_path / samples, cost_direct = m.rays_direct / samples;
  const bool pick_direct = err_direct * cost_direct < err_path * cost_path;
  std::snprintf(buf, sizeof buf,
                "auto chose %s: at %d spp its expected relMSE x rays per sample is %.3g x %.2f against %s's %.3g x %.2f "
                "(indirect light %.1f %% of the image, which direct leaves out; %s)",
                pick_direct ? "direct" : "path", N, pick_direct ? err_direct : err_path,
                pick_direct ? cost_direct : cost_path, pick_direct ? "path" : "direct",
                pick_direct ? err_path : err_direct, pick_direct ? cost_path : cost_direct, 100 * share,
                pilot_desc.c_str());
  if (pick_direct) return {direct, buf};
  return {path, buf};
}

LFSIM_EXPORT_PLUGIN(Integrator, "integrator", "auto", kDoc, [](const scenes::SceneNode& n, Builder&) {
  return std::make_shared<AutoIntegrator>(read_path_params(n));
});

}  // namespace lfsim::render
