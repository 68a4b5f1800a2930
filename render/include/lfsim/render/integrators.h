// The built-in integrators and auto's choice between them.
#pragma once

#include <cstdint>
#include <memory>
#include <string>

#include "lfsim/render/base/integrator.h"

namespace lfsim::render {

struct PathParams {
  int max_depth = -1;      // longest path in segments (Mitsuba), -1 = unlimited
  int rr_depth = 5;        // Russian roulette from this depth on
  bool hide_emitters = false;
  // Scenes the batched core serves (path_is_batched) go through it; false:
  // always the scalar loop (comparisons between the two).
  bool batched = true;
};
struct DirectParams {
  int emitter_samples = 1;
  int bsdf_samples = 1;
  int max_specular = 8;  // delta surfaces followed from the camera (direct.cpp)
  bool hide_emitters = false;
};

std::shared_ptr<Integrator> make_path(const PathParams& p);
// Whether path renders this scene with its batched core (SIMD shading of
// flat diffuse meshes under area and point lights): no mirrors or glass, no
// environment, only area lights on meshes of at most 16 triangles and point
// lights. The image is the scalar loop's up to float rounding.
bool path_is_batched(const Scene& scene);
// Lanes the batched core's SIMD kernels have shaded in this process (tests).
std::uint64_t path_kernel_lanes();
std::shared_ptr<Integrator> make_direct(const DirectParams& p);
// packets: trace primary rays as 16-ray packets (default) or one by one.
std::shared_ptr<Integrator> make_aov(bool packets = true);

// "auto": replaced before rendering by the cheapest integrator that renders
// the scene correctly (choose_integrator).
class AutoIntegrator final : public Integrator {
 public:
  explicit AutoIntegrator(PathParams p) : params_(p) {}
  std::string name() const override { return "auto"; }
  void render_tile(const Scene&, const Tile&, ImageBuffer&, RenderStats&) const override;
  const PathParams& params() const { return params_; }

 private:
  PathParams params_;
};

struct IntegratorChoice {
  std::shared_ptr<Integrator> integrator;
  std::string reason;
};
// The scene's integrator, or auto's pick with the reason (logged).
IntegratorChoice choose_integrator(const Scene& scene);

// AOV channel names, in order.
const std::vector<std::string>& aov_channels();

}  // namespace lfsim::render
