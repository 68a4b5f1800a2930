// Internal to the novel-view methods nearest-kdtree, blend, depth and
// refocus (render_other.cpp and one file per method): the tiled pixel loop,
// the per-pixel ray, the views' index on the camera plane and the weights
// they share. Every pixel is computed on its own, so results do not depend
// on the thread count or the tiling order.
#pragma once

#include <algorithm>
#include <array>
#include <functional>
#include <vector>

#include "render_methods.h"

namespace lfsim::lightfield::detail {

// Output tiles of kTile x kTile pixels (or tile x tile_h), run in parallel on
// `threads` (0: all cores); fn(x0, y0, x1, y1) gets the half-open pixel box.
inline constexpr int kTile = 16;
void parallel_tiles(int width, int height, int threads, const std::function<void(int, int, int, int)>& fn,
                    int tile = kTile, int tile_h = 0);

// One output pixel's ray and its crossings of the slab's planes.
struct PixelRay {
  bool has_ray = false;  // the pixel has a preimage in the output camera
  bool crosses = false;  // the ray meets the camera plane and the focal plane ahead
  Vec3 dir = Vec3::Zero();
  Vec2 st = Vec2::Zero();
  Vec3 point = Vec3::Zero();  // on the plane at the requested depth
};
PixelRay pixel_ray(const LightField& lf, const OutputRays& rays, int x, int y, double depth);

// A pixel whose ray misses the planes (parallel to them, or looking away
// from the focal plane): the nearest data in the ray's direction, as the
// nearest and quadrilinear methods do; coverage 0.
void fill_uncrossed(const LightField& lf, const OutputRays& rays, const Vec3& dir, double depth, float rgb[3]);

// The views' st positions in a FLANN kd-tree (2-D, exact).
class ViewIndex {
 public:
  explicit ViewIndex(const LightField& lf);
  ~ViewIndex();
  ViewIndex(const ViewIndex&) = delete;
  ViewIndex& operator=(const ViewIndex&) = delete;
  // The views within `radius` of st, in increasing index order (appended to out after clearing it).
  void within(const Vec2& st, double radius, std::vector<int>& out) const;
  // The distance from st to its m-th nearest view (m clamped to the views).
  double kth_distance(const Vec2& st, int m) const;
  int size() const { return n_; }

 private:
  struct Impl;
  Impl* impl_;
  int n_;
};

// The views that can be among the m nearest (on the camera plane) of any
// pixel in a tile whose pixels' st lie within `radius` of `centre`: those
// within the centre's m-th nearest distance plus twice the radius.
void tile_candidates(const ViewIndex& index, const Vec2& centre, double radius, int m, std::vector<int>& out);

// The centre and radius of a set of st points (their bounding box's centre
// and half diagonal); false when the set is empty.
bool st_bounds(const std::vector<Vec2>& st, Vec2* centre, double* radius);

// Buehler et al.'s k-th nearest weighting: given `count` penalties sorted
// increasingly and the threshold penalty p_th (the (k+1)-th smallest),
// w_i = (1 - p_i / p_th) / p_i, normalised. A penalty at or below `zero`
// takes all the weight (the desired ray is a captured one); equal penalties
// at the threshold get equal weights. Writes count weights.
inline void buehler_weights(const float* penalty, int count, float threshold, float zero, float* weight) {
  if (count <= 0) return;
  if (penalty[0] <= zero) {
    weight[0] = 1;
    for (int i = 1; i < count; ++i) weight[i] = 0;
    return;
  }
  // (1 - p / p_th) / p = 1 / p - 1 / p_th: one division per view.
  const float inv_threshold = 1 / threshold;
  float sum = 0;
  for (int i = 0; i < count; ++i) {
    weight[i] = std::max(0.f, 1 / penalty[i] - inv_threshold);
    sum += weight[i];
  }
  if (!(sum > 0)) {  // every penalty at the threshold: equal weights
    for (int i = 0; i < count; ++i) weight[i] = 1.f / count;
    return;
  }
  const float inv = 1 / sum;
  for (int i = 0; i < count; ++i) weight[i] *= inv;
}

// The views' mean spacing on the camera plane: the mean distance of each
// view to its nearest neighbour (infinity with one view).
double mean_view_spacing(const LightField& lf);

// The bilinear lookup of the methods (ViewData::bilinear, fast path inline).
inline bool sample(const ViewData& v, double qx, double qy, float rgb[3]) { return v.bilinear(qx, qy, rgb); }

// Accumulates w * rgb.
struct ColourSum {
  float c[3] = {0, 0, 0};
  float w = 0;
  void add(const float rgb[3], float weight) {
    c[0] += weight * rgb[0];
    c[1] += weight * rgb[1];
    c[2] += weight * rgb[2];
    w += weight;
  }
  bool write(float rgb[3]) const {
    if (!(w > 0)) return false;
    for (int k = 0; k < 3; ++k) rgb[k] = c[k] / w;
    return true;
  }
};

// The per-ray kernels the image methods share with RayLookup (ray_lookup.h),
// for a ray that crosses the planes at st and meets the focal plane at point.
// refocus: the tent-weighted views within the grown radius (R from
// refocus_radius; infinite: every view, weight 1); `cand` must hold every view
// within max(R, 1.5 d_min) of st.
double refocus_radius(const LightField& lf, const RenderOptions& o);
bool refocus_sum(const LightField& lf, const std::vector<int>& cand, double R, bool all, const Vec2& st,
                 const Vec3& point, float rgb[3]);
bool refocus_ray(const LightField& lf, const ViewIndex& index, double R, const Vec2& st, const Vec3& point,
                 float rgb[3]);
// blend: Buehler et al.'s k best of the (k + 3) nearest views, exact penalties.
bool blend_ray(const LightField& lf, const ViewIndex& index, double focal_depth, int k, const Vec3& dir,
               const Vec2& st, const Vec3& point, float rgb[3]);
// nearest-kdtree: the colour of the nearest captured ray; false when the ray
// misses the planes or the nearest view does not see its focal-plane point
// (the method's coverage rule). fill = false: an uncovered ray is not
// looked up (rgb unset), which also spares the tree the queries far from
// every captured ray, its slowest.
bool kdtree_ray(const LightField& lf, const RayTree& tree, const Vec3& origin, const Vec3& dir, float rgb[3],
                bool fill);

void render_kdtree(const LightField& lf, const OutputRays& rays, double focal_depth, const RenderOptions& o, NovelView& out);
void render_blend(const LightField& lf, const OutputRays& rays, const Rigid3& T_world_cam, double focal_depth, const RenderOptions& o, NovelView& out);
void render_depth(const LightField& lf, const OutputRays& rays, const Rigid3& T_world_cam, double focal_depth,
                  const RenderOptions& o, NovelView& out);
void render_refocus(const LightField& lf, const OutputRays& rays, double focal_depth, const RenderOptions& o, NovelView& out);

}  // namespace lfsim::lightfield::detail
