// Novel views from a light slab (docs/lightfield.md): any output camera
// (distortion included), pose and resolution; every pixel filled, the ones
// that no captured ray covers marked in the coverage mask.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "lfsim/lightfield/lightfield.h"

namespace lfsim::lightfield {

enum class Method { kNearest, kNearestKdtree, kQuadrilinear, kBlend, kDepth, kRefocus };
const char* method_name(Method m);
std::optional<Method> method_from_name(const std::string& name);
// method_from_name, or InputError "<what> <name>: expected one of nearest, ..."
// (what: the option or key that gave it, e.g. "--methods").
Method parse_method(const std::string& name, const std::string& what);
const std::vector<Method>& all_methods();

struct RenderOptions {
  Method method = Method::kQuadrilinear;
  std::optional<double> focal_depth;  // default: the slab's
  double aperture = 0;                // refocus: radius on the camera plane (metres); 0: the views' mean spacing
  int k = 4;                          // blend and depth: views blended
  bool depth_from_truth = false;      // depth: the slab's depth blocks instead of a plane sweep
  std::optional<std::array<double, 2>> depth_range;  // depth: near, far along the normal (default: the slab's)
  int threads = 0;                    // 0: all cores
  std::uint64_t max_memory = 0;       // nearest-kdtree: the ray tree's limit in bytes (0: half the physical memory)
  bool simd = true;                   // quadrilinear: false runs the scalar kernel alone (the same result, slower)
};

struct NovelView {
  int width = 0, height = 0;
  std::vector<float> rgb;          // linear, 3 per pixel, row-major
  std::vector<std::uint8_t> coverage;  // 255: covered by captured rays; 0: filled from the nearest data
  std::vector<float> depth;        // the depth method's depth map (z in the output camera), else empty
  std::uint64_t uncovered = 0;     // pixels with coverage 0
  std::uint64_t simd_pixels = 0;   // pixels the SIMD quadrilinear kernel served (the rest took the scalar paths)
};

// The instruction set the SIMD kernels of nearest and quadrilinear run with
// on this CPU (Highway's name: "AVX3_DL" for AVX-512 with VBMI, "AVX3"); below
// AVX-512 ("AVX2", "SSE4", ...) they leave every pixel to the scalar kernels.
const char* simd_target();

// Throws InputError for a method the slab cannot serve (depth_from_truth
// without depth blocks) or an invalid option.
NovelView render_view(const LightField& lf, const CameraModel& camera, const Rigid3& T_world_cam,
                      const RenderOptions& options);

}  // namespace lfsim::lightfield
