// Integrator interface. An integrator fills the pixels of one tile; tiles
// are disjoint, so output is independent of thread count and tile order.
#pragma once

#include <atomic>
#include <cstdint>
#include <string>
#include <vector>

#include "lfsim/render/types.h"

namespace lfsim::render {

class Scene;
class Sampler;

struct Tile {
  int x0, y0, x1, y1;  // pixel columns [x0, x1), rows [y0, y1)
};

// Float64 image, channels interleaved per pixel (pixel-major, row-major):
// an integrator writes all channels of a pixel into one cache line.
struct ImageBuffer {
  int width = 0, height = 0;
  std::vector<std::string> channels;
  std::vector<double> data;
  void resize(int w, int h, std::vector<std::string> names);
  double& at(int c, int x, int y) {
    return data[(static_cast<std::size_t>(y) * width + x) * channels.size() + c];
  }
  double at(int c, int x, int y) const {
    return data[(static_cast<std::size_t>(y) * width + x) * channels.size() + c];
  }
  int channel(const std::string& name) const;  // -1 when absent
};

struct RenderStats {
  std::atomic<std::uint64_t> rays{0};       // all rays traced (camera, bounce, shadow)
  std::atomic<std::uint64_t> samples{0};    // camera samples
  std::atomic<std::uint64_t> nonfinite{0};  // samples dropped for NaN/inf
  std::atomic<std::uint64_t> no_preimage{0};  // pixels outside the camera model's domain
};

class Integrator {
 public:
  virtual ~Integrator() = default;
  virtual std::string name() const = 0;
  virtual std::vector<std::string> channels() const { return {"R", "G", "B"}; }
  // Throws InputError (exit 2) when this integrator cannot render the scene
  // correctly: no integrator renders black where another renders light.
  virtual void check_scene(const Scene& scene) const {}
  virtual void render_tile(const Scene& scene, const Tile& tile, ImageBuffer& out,
                           RenderStats& stats) const = 0;
};

// Integrators that estimate radiance along camera rays, with filtered
// samples per pixel. Subclasses implement Li.
class SamplingIntegrator : public Integrator {
 public:
  void render_tile(const Scene& scene, const Tile& tile, ImageBuffer& out,
                   RenderStats& stats) const override;
  // *camera_hit (when given) says whether `ray` itself hit a surface: the
  // film's alpha, without tracing the camera ray a second time.
  virtual Color Li(const Scene& scene, const Ray& ray, Sampler& sampler, std::uint64_t& rays,
                   bool* camera_hit) const = 0;
};

}  // namespace lfsim::render
