// auto: picks the cheapest integrator that renders the scene correctly and
// says why (logged with every render).
static const char* kDoc = R"(auto  (integrator, the default)
  max_depth, rr_depth, hide_emitters   passed to the integrator chosen (see path)
Rules, in order: mirrors or glass in the scene -> path (specular chains);
  max_depth = 2 -> direct; otherwise a pilot render (a sparse 80 x 60 grid of pixels, 16 spp)
  measures the share of indirect light: below 0.5 % -> direct, else path.
Example: <integrator type="auto"/>)";

#include <cstdio>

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

// Mean luminance of direct and path over a sparse pixel grid, same samples.
std::pair<double, double> pilot(const Scene& scene, const SamplingIntegrator& direct,
                                const SamplingIntegrator& path, int gx, int gy, int spp) {
  const Sensor& sensor = scene.sensor();
  const int W = sensor.film.width, H = sensor.film.height;
  using Sum = std::pair<double, double>;
  std::vector<Sum> rows(gy, Sum{0, 0});
  tbb::parallel_for(0, gy, [&](int j) {
    Sampler sampler(sensor.sampler.seed ^ 0x9170u, spp);
    std::uint64_t rays = 0;
    const int y = std::min(H - 1, static_cast<int>((j + 0.5) * H / gy));
    for (int i = 0; i < gx; ++i) {
      const int x = std::min(W - 1, static_cast<int>((i + 0.5) * W / gx));
      for (int s = 0; s < spp; ++s) {
        sampler.start(static_cast<std::uint64_t>(y) * W + x, s);
        const Vec2 off = sampler.get2d() - Vec2::Constant(0.5);
        const auto ray = sensor.ray_for_pixel(Vec2(x, y) + off);
        if (!ray) continue;
        Sampler s2 = sampler;
        const Color a = direct.Li(scene, *ray, sampler, rays);
        const Color b = path.Li(scene, *ray, s2, rays);
        if (a.isFinite().all()) rows[j].first += luminance(a);
        if (b.isFinite().all()) rows[j].second += luminance(b);
      }
    }
  });
  Sum total{0, 0};
  for (const Sum& r : rows) total.first += r.first, total.second += r.second;
  return total;
}

}  // namespace

IntegratorChoice choose_integrator(const Scene& scene) {
  auto* a = dynamic_cast<const AutoIntegrator*>(scene.integrator.get());
  if (!a) return {scene.integrator, "integrator '" + scene.integrator->name() + "' given by the scene"};
  const PathParams& pp = a->params();
  DirectParams dp;
  dp.hide_emitters = pp.hide_emitters;
  for (const auto& s : scene.shapes())
    if (s->bsdf && s->bsdf->has_delta())
      return {make_path(pp), "auto chose path: shape '" + s->name +
                                 "' is a mirror or smooth glass, whose light needs specular chains"};
  if (pp.max_depth == 2) return {make_direct(dp), "auto chose direct: max_depth = 2 asks for direct light only"};
  if (pp.max_depth == 1) return {make_path(pp), "auto chose path: max_depth = 1 (emitters seen directly)"};
  require_emitters(scene, "auto");
  auto direct = std::static_pointer_cast<SamplingIntegrator>(make_direct(dp));
  auto path = std::static_pointer_cast<SamplingIntegrator>(make_path(pp));
  const auto [ld, lp] = pilot(scene, *direct, *path, 80, 60, 16);
  const double share = lp > 0 ? std::max(0.0, (lp - ld) / lp) : 0.0;
  char buf[256];
  if (share < kIndirectThreshold) {
    std::snprintf(buf, sizeof buf,
                  "auto chose direct: indirect light is %.2f %% of the image (pilot: 80x60 pixels, 16 spp; "
                  "threshold %.1f %%)", 100 * share, 100 * kIndirectThreshold);
    return {direct, buf};
  }
  std::snprintf(buf, sizeof buf,
                "auto chose path: indirect light is %.1f %% of the image (pilot: 80x60 pixels, 16 spp; "
                "direct suffices below %.1f %%)", 100 * share, 100 * kIndirectThreshold);
  return {path, buf};
}

void register_integrator_auto() {
  register_plugin<Integrator>("integrator", "auto", kDoc, [](const scenes::SceneNode& n, Builder&) {
    return std::make_shared<AutoIntegrator>(read_path_params(n));
  });
}

}  // namespace lfsim::render
