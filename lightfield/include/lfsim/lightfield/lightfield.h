// An opened light slab ready for lookups (docs/lightfield.md): each view's
// camera and pose, its pixels in the mapped file, and the camera-plane index
// that answers which views surround a ray's (s, t).
#pragma once

#include <array>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <vector>

#include "lfsim/formats/slab.h"

namespace lfsim::lightfield {

namespace detail {
class RayTree;  // render_kdtree.cpp
}

// sRGB code value -> linear (IEC 61966-2-1), exact to float.
const std::array<float, 256>& srgb_decode_table();
// Linear -> sRGB code value, rounded to nearest (the inverse of the table
// above for every code value).
std::uint8_t srgb_encode(float linear);

struct ViewData {
  CameraModel camera;
  bool distorted = false;
  Mat3 R_cam_world;  // world -> camera
  Vec3 t_cam_world;
  Vec3 centre;       // world
  Vec2 st;
  const std::uint8_t* rgba = nullptr;  // width * height * 4, sRGB, alpha 0 = no data
  const float* depth = nullptr;        // z in this camera, 0 = unknown; may be null

  // World point -> pixel (OpenCV convention) through the full model;
  // nullopt behind the camera or beyond its valid radius.
  std::optional<Vec2> project(const Vec3& world) const;
  // Bilinear lookup of linear RGB at pixel q (taps outside the image or
  // masked are dropped and the rest renormalised); false when no tap has data.
  // The common case (all four taps inside and unmasked) inline, the rest in
  // bilinear_general.
  bool bilinear(const Vec2& q, float rgb[3]) const { return bilinear(q.x(), q.y(), rgb); }
  bool bilinear(double qx, double qy, float rgb[3]) const {
    const int w = camera.width, h = camera.height;
    if (qx >= 0 && qy >= 0 && qx < w - 1 && qy < h - 1) {
      const int x0 = static_cast<int>(qx), y0 = static_cast<int>(qy);  // non-negative: truncation is floor
      const std::uint8_t* p0 = rgba + (std::size_t(y0) * w + x0) * 4;
      const std::uint8_t* p1 = p0 + std::size_t(w) * 4;
      if ((p0[3] & p0[7] & p1[3] & p1[7]) == 255) {
        const float ax = static_cast<float>(qx - x0), ay = static_cast<float>(qy - y0);
        const float w00 = (1 - ax) * (1 - ay), w01 = ax * (1 - ay), w10 = (1 - ax) * ay, w11 = ax * ay;
        const auto& lut = srgb_decode_table();
        for (int c = 0; c < 3; ++c)
          rgb[c] = w00 * lut[p0[c]] + w01 * lut[p0[4 + c]] + w10 * lut[p1[c]] + w11 * lut[p1[4 + c]];
        return true;
      }
    }
    return bilinear_general(qx, qy, rgb);
  }
  bool bilinear_general(double qx, double qy, float rgb[3]) const;
  // The nearest pixel's linear RGB; false outside the image or masked.
  bool nearest(const Vec2& q, float rgb[3]) const;
};

ViewData view_data(const formats::SlabView& view, const std::uint8_t* rgba, const float* depth);

// Views around a point of the camera plane with their weights (summing to 1).
struct CameraWeights {
  int count = 0;
  std::array<int, 4> view{};
  std::array<float, 4> weight{};
  bool inside = true;  // false: (s, t) lay outside the views' hull and was clamped to it
};

class LightField {
 public:
  explicit LightField(std::shared_ptr<const formats::MappedSlab> slab);
  static LightField open(const std::filesystem::path& slab);

  const formats::SlabHeader& header() const { return slab_->header(); }
  const formats::SlabPlanes& planes() const { return slab_->header().planes; }
  const std::vector<ViewData>& views() const { return views_; }
  const formats::MappedSlab& slab() const { return *slab_; }

  // A world ray's crossing of the camera plane (s, t) and of the plane
  // parallel to it at `depth` (the world point); false when the ray is
  // parallel to the planes or meets the depth plane behind its origin.
  bool cross(const Vec3& origin, const Vec3& direction, double depth, Vec2* st, Vec3* point) const;

  int nearest_view(const Vec2& st) const;
  // Bilinear weights on a grid; barycentric over the Delaunay triangulation
  // of the views' st otherwise (one view: that view; two or collinear: the
  // segment). Points outside the hull are clamped to it.
  CameraWeights interpolation_weights(const Vec2& st) const;
  // The k views nearest to st (k <= size), nearest first.
  std::vector<int> nearest_views(const Vec2& st, int k) const;

  // The nearest-kdtree method's FLANN tree over every captured ray, built on
  // first use (thread-safe; copies of this object share it); InputError when
  // it would need more than max_bytes (render_kdtree.cpp).
  const detail::RayTree& ray_tree(std::uint64_t max_bytes) const;
  // The colour of view v's unmasked pixel nearest to pixel q (rounded, and
  // clamped into the image; nearest to the accuracy of OpenCV's 5x5 distance
  // metric, within about a pixel): q's own pixel where it has data. false when the
  // view has no unmasked pixel. For a masked view (a mirror facet's) the
  // nearest-pixel map is made on first use (OpenCV's labelled distance
  // transform), once, whichever thread asks first.
  bool nearest_data(int v, const Vec2& q, float rgb[3]) const;

 private:
  struct Lazy {
    std::once_flag once;
    std::shared_ptr<const detail::RayTree> ray_tree;
    // Per view: each pixel's nearest unmasked pixel (row-major index; empty:
    // the view has no mask, every pixel is its own), made on first use.
    std::unique_ptr<std::once_flag[]> nearest_once;
    std::vector<std::vector<std::int32_t>> nearest_pixel;
  };
  std::shared_ptr<Lazy> lazy_ = std::make_shared<Lazy>();
  std::shared_ptr<const formats::MappedSlab> slab_;
  std::vector<ViewData> views_;
  struct Triangle {
    std::array<int, 3> v;
  };
  std::vector<Triangle> triangles_;
  std::vector<std::array<int, 2>> hull_;  // boundary edges of the triangulation (view pairs)
  // A uniform raster over the views' st bounding box: per cell, the
  // triangles overlapping it and the views that may be nearest to a point in it.
  Vec2 lo_ = Vec2::Zero(), cell_ = Vec2::Ones();
  int nx_ = 1, ny_ = 1;
  std::vector<std::vector<int>> cell_triangles_, cell_nearest_;
  void build_index();
  CameraWeights triangulated_weights(const Vec2& st) const;
  int cell_of(const Vec2& st, int* cx, int* cy) const;
};

}  // namespace lfsim::lightfield
