// The radiance of single rays from a light slab, for callers that trace
// their own rays (the light-field emitter, lightfield/src/emitters): each
// novel-view method's rule for one pixel, for the methods that need no pass
// over a whole image (every method but depth, which estimates a depth map
// per image). A ray gives the colour `lfsim lightfield render` gives the
// pixel whose ray it is: the same per-pixel rule (the image renderer's
// linear fast paths for a pinhole camera agree with it to rounding; blend's
// candidates are the ray's own k + 3 nearest views, not its tile's). Const after construction and safe to call from any
// number of threads without a lock.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>

#include "lfsim/lightfield/render.h"

namespace lfsim::lightfield {

namespace detail {
class ViewIndex;
class RayTree;
}  // namespace detail

struct RayOptions {
  Method method = Method::kQuadrilinear;
  std::optional<double> focal_depth;  // default: the slab's
  double aperture = 0;                // refocus (RenderOptions::aperture)
  int k = 4;                          // blend (RenderOptions::k)
  std::uint64_t max_memory = 0;       // nearest-kdtree (RenderOptions::max_memory)
};

class RayLookup {
 public:
  // InputError for the depth method, an invalid option, or (nearest-kdtree)
  // a ray tree above the memory limit; the tree is built here, not on the
  // first ray.
  RayLookup(std::shared_ptr<const LightField> lf, const RayOptions& options);
  ~RayLookup();
  RayLookup(const RayLookup&) = delete;
  RayLookup& operator=(const RayLookup&) = delete;

  // The linear RGB radiance along the line through `origin` with direction
  // `direction` (any length; toward the focal plane, as a novel view's rays
  // go). true when captured rays cover the ray (NovelView::coverage 255);
  // false: with `fill`, rgb holds what a novel view fills such a pixel with
  // (the nearest data); without, rgb is left as it was (cheaper: callers
  // that replace it need not search for the nearest data).
  bool radiance(const Vec3& origin, const Vec3& direction, float rgb[3], bool fill = true) const;

  const LightField& light_field() const { return *lf_; }
  Method method() const { return options_.method; }
  double focal_depth() const { return focal_depth_; }

 private:
  std::shared_ptr<const LightField> lf_;
  RayOptions options_;
  double focal_depth_ = 1;
  double aperture_ = 0;  // refocus: the resolved radius (infinite: every view)
  std::unique_ptr<detail::ViewIndex> index_;  // refocus, blend
  const detail::RayTree* tree_ = nullptr;     // nearest-kdtree
};

}  // namespace lfsim::lightfield
