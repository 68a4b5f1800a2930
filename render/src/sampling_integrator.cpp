// SamplingIntegrator (base/integrator.h): the tile loop shared by the
// integrators that estimate radiance along camera rays.
#include <cmath>

#include "lfsim/render/base/integrator.h"
#include "lfsim/render/base/filter.h"
#include "lfsim/render/sampler.h"
#include "lfsim/render/scene.h"

namespace lfsim::render {

void SamplingIntegrator::render_tile(const Scene& scene, const Tile& tile, ImageBuffer& out,
                                     RenderStats& stats) const {
  const Sensor& sensor = scene.sensor();
  const int spp = sensor.sampler.sample_count;
  const Filter& filter = *sensor.film.filter;
  Sampler sampler(sensor.sampler.seed, spp);
  std::uint64_t rays = 0, nonfinite = 0, no_preimage = 0;
  // A box filter of radius 1/2 is the pixel's area: footprints are exact.
  const bool footprints = scene.has_markers() && filter.name() == "box" && filter.radius() == 0.5;
  PixelFootprint fp;
  // Tiles are in film pixels; the image is the film's crop window. Alpha
  // (R, G, B, A) counts the samples whose camera ray hits a surface.
  const int ox = sensor.film.crop_x, oy = sensor.film.crop_y;
  const bool lens = sensor.needs_lens_sample(), alpha = out.channels.size() == 4;
  for (int y = tile.y0; y < tile.y1; ++y) {
    for (int x = tile.x0; x < tile.x1; ++x) {
      const std::uint64_t pixel = static_cast<std::uint64_t>(y) * sensor.film.width + x;
      Color sum = Color::Zero();
      int missing = 0, hits = 0;
      bool have_fp = false;
      if (footprints) have_fp = sensor.pixel_footprint(x, y, &fp);
      for (int s = 0; s < spp; ++s) {
        sampler.start(pixel, s);
        const Vec2 offset = filter.sample(sampler.get2d());
        auto ray = lens ? sensor.ray_for_sample(Vec2(x, y) + offset, sampler.get2d())
                        : sensor.ray_for_pixel(Vec2(x, y) + offset);
        if (!ray) {
          ++missing;
          continue;
        }
        if (have_fp) ray->footprint = &fp;
        bool hit = false;
        const Color L = Li(scene, *ray, sampler, rays, alpha ? &hit : nullptr);
        hits += hit;
        if (!L.isFinite().all()) {
          ++nonfinite;
          continue;
        }
        sum += L;
      }
      if (missing == spp) ++no_preimage;
      // Samples without a preimage carry no light: the pixel integrates the
      // part of its footprint the camera model covers.
      const Color v = missing < spp ? Color(sum / (spp - missing)) : Color(Color::Zero());
      for (int c = 0; c < 3; ++c) out.at(c, x - ox, y - oy) = v[c];
      if (alpha) out.at(3, x - ox, y - oy) = missing < spp ? double(hits) / (spp - missing) : 0.0;
    }
  }
  stats.rays += rays;
  stats.samples += static_cast<std::uint64_t>(spp) * (tile.x1 - tile.x0) * (tile.y1 - tile.y0);
  stats.nonfinite += nonfinite;
  stats.no_preimage += no_preimage;
}

}  // namespace lfsim::render
