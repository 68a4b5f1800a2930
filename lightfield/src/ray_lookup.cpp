// Single rays from a light slab (ray_lookup.h): the novel-view methods'
// per-pixel kernels, called ray by ray.
#include "lfsim/lightfield/ray_lookup.h"

#include <cmath>
#include <string>

#include "lfsim/core/error.h"
#include "lfsim/lightfield/build.h"
#include "render_common.h"

namespace lfsim::lightfield {

RayLookup::RayLookup(std::shared_ptr<const LightField> lf, const RayOptions& options)
    : lf_(std::move(lf)), options_(options) {
  LFSIM_CHECK(lf_ != nullptr);
  focal_depth_ = options.focal_depth.value_or(lf_->planes().focal_depth);
  if (!(focal_depth_ > 0) || !std::isfinite(focal_depth_))
    throw InputError("focal_depth " + std::to_string(focal_depth_) + ": expected a positive depth in metres");
  switch (options.method) {
    case Method::kDepth:
      throw InputError("method depth estimates a depth map for a whole image; single rays take nearest, "
                       "nearest-kdtree, quadrilinear, blend or refocus");
    case Method::kRefocus: {
      if (options.aperture < 0 || !std::isfinite(options.aperture))
        throw InputError("aperture " + std::to_string(options.aperture) + ": expected a radius >= 0 in metres");
      RenderOptions o;
      o.aperture = options.aperture;
      aperture_ = detail::refocus_radius(*lf_, o);
      index_ = std::make_unique<detail::ViewIndex>(*lf_);
      break;
    }
    case Method::kBlend:
      if (options.k < 1) throw InputError("k " + std::to_string(options.k) + ": expected at least 1 view to blend");
      index_ = std::make_unique<detail::ViewIndex>(*lf_);
      break;
    case Method::kNearestKdtree:
      tree_ = &lf_->ray_tree(options.max_memory > 0 ? options.max_memory : physical_memory() / 2);
      break;
    default:
      break;
  }
}

RayLookup::~RayLookup() = default;

bool RayLookup::radiance(const Vec3& origin, const Vec3& direction, float rgb[3], bool fill) const {
  const LightField& lf = *lf_;
  switch (options_.method) {
    case Method::kNearest:
      return detail::shade_ray(lf, true, origin, direction, focal_depth_, rgb, fill);
    case Method::kQuadrilinear:
      return detail::shade_ray(lf, false, origin, direction, focal_depth_, rgb, fill);
    case Method::kNearestKdtree:
      return detail::kdtree_ray(lf, *tree_, origin, direction, rgb, fill);
    default:
      break;
  }
  // refocus and blend: the ray's crossings, then the method's kernel; the
  // nearest data where the kernel finds none (as the image methods fill).
  Vec2 st;
  Vec3 point;
  if (!lf.cross(origin, direction, focal_depth_, &st, &point)) {
    if (fill) detail::fill_uncrossed(lf, origin, direction, focal_depth_, rgb);
    return false;
  }
  const bool covered = options_.method == Method::kRefocus
                           ? detail::refocus_ray(lf, *index_, aperture_, st, point, rgb)
                           : detail::blend_ray(lf, *index_, focal_depth_, options_.k, direction, st, point, rgb);
  if (covered) return true;
  if (fill) detail::fill_from_nearest(lf, st, point, rgb);
  return false;
}

}  // namespace lfsim::lightfield
