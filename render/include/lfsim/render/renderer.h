// Rendering a scene into an image buffer: TBB over tiles, progress on a
// terminal, a summary line.
#pragma once

#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "lfsim/render/base/integrator.h"
#include "lfsim/render/scene.h"

namespace lfsim::render {

struct RenderOptions {
  int threads = 0;            // 0 = all cores
  int tile_size = 32;
  bool progress = true;       // progress bar when stderr is a terminal
  bool quiet = false;         // no integrator choice or summary on stderr
  // Called with (tiles done, tiles) about five times a second and once at the
  // end, from a thread of its own (not a render thread); must not throw.
  std::function<void(std::size_t done, std::size_t total)> on_progress;
};

struct RenderResult {
  ImageBuffer image;
  std::string integrator;     // what ran
  std::string reason;         // why (auto's explanation)
  double seconds = 0;
  std::uint64_t rays = 0, samples = 0, nonfinite = 0, no_preimage = 0;
  std::vector<std::string> notes;  // what emitters reported about this render (Emitter::take_note)
  std::string summary() const;
};

// Resolves "auto" (integrators.h), says which integrator runs and why
// (stderr, unless quiet), and renders.
RenderResult render(const Scene& scene, const RenderOptions& options = {});
// Renders with a given integrator instance.
RenderResult render_with(const Scene& scene, const Integrator& integrator,
                         const RenderOptions& options = {});
// Same, into `result`, reusing its image buffer when the size and channels
// match (every integrator writes every pixel): repeated renders of one
// camera (a rig's views) skip allocating and clearing the image.
void render_into(const Scene& scene, const Integrator& integrator, const RenderOptions& options,
                 RenderResult& result);

}  // namespace lfsim::render
