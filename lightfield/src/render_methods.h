// Internal to the light-field renderer: output rays and the methods
// implemented in their own files (render.cpp dispatches).
#pragma once

#include "lfsim/lightfield/render.h"

namespace lfsim::lightfield::detail {

// The output camera's rays: world directions (not normalised) through each
// pixel centre, from the camera centre.
class OutputRays {
 public:
  OutputRays(const CameraModel& camera, const Rigid3& T_world_cam);
  // false when the pixel has no preimage (beyond the valid radius).
  bool ray(int x, int y, Vec3* direction) const;
  const CameraModel& camera() const { return camera_; }
  const Vec3& origin() const { return origin_; }

 private:
  CameraModel camera_;
  Mat3 R_;
  Vec3 origin_;
  bool distorted_;
  // A distorted camera: the undistorted normalised coordinates at every
  // kStep-th pixel (CameraModel::undistort), from which each pixel's Newton
  // iteration starts; NaN where a node has no preimage.
  static constexpr int kStep = 16;
  int nodes_x_ = 0, nodes_y_ = 0;
  std::vector<Vec2> nodes_;
  double valid_r2_ = 0;
  bool undistort(int x, int y, Vec2* xy) const;
};

// Fills rgb for a ray no method could serve: the nearest view (on the camera
// plane) that sees `point` with data, else the nearest view's closest pixel
// that has data (in a masked view, the nearest unmasked one).
// Returns false when not even that exists (rgb black).
bool fill_from_nearest(const LightField& lf, const Vec2& st, const Vec3& point, float rgb[3]);
// The same for a ray from `origin` that misses the planes (parallel to them,
// or looking away from the focal plane): the nearest data in the ray's
// direction, at the origin's own (s, t).
void fill_uncrossed(const LightField& lf, const Vec3& origin, const Vec3& dir, double depth, float rgb[3]);

// One ray of nearest or quadrilinear through their general path (any
// camera); true when captured rays cover it (ray_lookup.h). fill = false
// leaves rgb unset for a ray that is not covered.
bool shade_ray(const LightField& lf, bool nearest, const Vec3& origin, const Vec3& dir, double depth, float rgb[3],
               bool fill);

// nearest-kdtree, blend, depth and refocus; fills out.rgb, out.coverage (and
// out.depth for depth).
void render_other(const LightField& lf, const OutputRays& rays, const Rigid3& T_world_cam, double focal_depth,
                  const RenderOptions& options, NovelView& out);

}  // namespace lfsim::lightfield::detail
