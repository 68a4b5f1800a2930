// nearest-kdtree: the 2016 study's method, kept as the reference for its
// behaviour and cost. Every captured ray (every unmasked pixel of every view)
// is a point (s, t, u, v): its crossings of the camera plane and of the
// slab's focal plane, in metres along the planes' axes. One FLANN kd-tree
// (exact single tree) holds them all, built once per LightField on first
// use; each output pixel takes the colour of the single nearest ray.
// Queries run concurrently (FLANN's searches are const), one batch per tile.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>

#include <flann/flann.hpp>
#include <tbb/parallel_for.h>

#include "lfsim/core/error.h"
#include "lfsim/lightfield/build.h"
#include "render_common.h"

namespace lfsim::lightfield {

namespace detail {

class RayTree {
 public:
  // Bytes per ray: the point (4 floats), its colour, FLANN's point pointer
  // and index, and a share of the tree's nodes (a leaf per ~10 rays).
  static constexpr std::uint64_t kBytesPerRay = 16 + 4 + 8 + 4 + 16;

  static std::uint64_t bytes_needed(const LightField& lf) {
    std::uint64_t px = 0;
    for (const ViewData& v : lf.views()) px += std::uint64_t(v.camera.width) * v.camera.height;
    return px * kBytesPerRay;
  }

  explicit RayTree(const LightField& lf) {
    const std::vector<ViewData>& views = lf.views();
    const std::size_t nv = views.size();
    std::vector<std::size_t> start(nv + 1, 0), used(nv, 0);
    for (std::size_t i = 0; i < nv; ++i) start[i + 1] = start[i] + std::size_t(views[i].camera.width) * views[i].camera.height;
    points_.resize(start[nv] * 4);
    colour_.resize(start[nv]);
    tbb::parallel_for(std::size_t(0), nv, [&](std::size_t i) { used[i] = fill_view(lf, i, &points_[start[i] * 4], &colour_[start[i]]); });
    // Close the gaps the masked pixels left, in view order.
    std::size_t n = 0;
    for (std::size_t i = 0; i < nv; ++i) {
      std::copy_n(&points_[start[i] * 4], used[i] * 4, &points_[n * 4]);
      std::copy_n(&colour_[start[i]], used[i], &colour_[n]);
      n += used[i];
    }
    if (n == 0) throw InputError(lf.slab().path().string() + ": nearest-kdtree: the slab has no unmasked pixel");
    points_.resize(n * 4);  // no shrink_to_fit: that would copy, doubling the peak
    colour_.resize(n);
    index_ = std::make_unique<flann::Index<flann::L2<float>>>(flann::Matrix<float>(points_.data(), n, 4),
                                                              flann::KDTreeSingleIndexParams(10, false));
    index_->buildIndex();
  }

  // The point of a ray; false when it misses the planes.
  static bool point(const LightField& lf, const Vec3& origin, const Vec3& dir, float out[4], Vec2* st_out = nullptr,
                    Vec3* P_out = nullptr) {
    const formats::SlabPlanes& p = lf.planes();
    Vec2 st;
    Vec3 P;
    if (!lf.cross(origin, dir, p.focal_depth, &st, &P)) return false;
    if (st_out) *st_out = st;
    if (P_out) *P_out = P;
    const Vec3 r = P - p.origin;
    out[0] = static_cast<float>(st.x());
    out[1] = static_cast<float>(st.y());
    out[2] = static_cast<float>(r.dot(p.s_axis));
    out[3] = static_cast<float>(r.dot(p.t_axis));
    return true;
  }

  // The nearest ray's RGBA for one point (4 floats).
  std::uint32_t query_one(float pt[4]) const {
    std::size_t idx = 0;
    float dist = 0;
    flann::Matrix<std::size_t> im(&idx, 1, 1);
    flann::Matrix<float> dm(&dist, 1, 1);
    flann::SearchParams sp(flann::FLANN_CHECKS_UNLIMITED);
    sp.cores = 1;
    index_->knnSearch(flann::Matrix<float>(pt, 1, 4), im, dm, 1, sp);
    return colour_[idx];
  }

  // Nearest ray of each of `count` points (4 floats each): its RGBA.
  void query(float* pts, std::size_t count, std::vector<std::size_t>& idx, std::vector<float>& dist,
             std::uint32_t* rgba) const {
    if (count == 0) return;
    idx.resize(count);
    dist.resize(count);
    flann::Matrix<std::size_t> im(idx.data(), count, 1);
    flann::Matrix<float> dm(dist.data(), count, 1);
    flann::SearchParams sp(flann::FLANN_CHECKS_UNLIMITED);
    sp.cores = 1;
    index_->knnSearch(flann::Matrix<float>(pts, count, 4), im, dm, 1, sp);
    for (std::size_t i = 0; i < count; ++i) rgba[i] = colour_[idx[i]];
  }

 private:
  std::vector<float> points_;
  std::vector<std::uint32_t> colour_;  // the ray's pixel, RGBA bytes
  std::unique_ptr<flann::Index<flann::L2<float>>> index_;

  static std::size_t fill_view(const LightField& lf, std::size_t i, float* pts, std::uint32_t* colour) {
    const ViewData& v = lf.views()[i];
    const formats::SlabView& sv = lf.header().views[i];
    const OutputRays rays(sv.camera, sv.T_world_cam);
    std::size_t n = 0;
    for (int y = 0; y < v.camera.height; ++y)
      for (int x = 0; x < v.camera.width; ++x) {
        const std::uint8_t* p = v.rgba + (std::size_t(y) * v.camera.width + x) * 4;
        Vec3 d;
        if (p[3] == 0 || !rays.ray(x, y, &d) || !point(lf, rays.origin(), d, pts + n * 4)) continue;
        std::memcpy(&colour[n], p, 4);
        ++n;
      }
    return n;
  }
};

}  // namespace detail

const detail::RayTree& LightField::ray_tree(std::uint64_t max_bytes) const {
  std::call_once(lazy_->once, [&] {
    const std::uint64_t need = detail::RayTree::bytes_needed(*this);
    if (need > max_bytes) {
      char buf[256];
      std::snprintf(buf, sizeof buf,
                    ": nearest-kdtree: the tree over every captured ray would need %.2f GiB, above the limit of "
                    "%.2f GiB (RenderOptions::max_memory, default half the physical memory); --method nearest finds the same rays without a tree",
                    need / 1073741824.0, max_bytes / 1073741824.0);
      throw InputError(slab().path().string() + buf);
    }
    lazy_->ray_tree = std::make_shared<const detail::RayTree>(*this);
  });
  return *lazy_->ray_tree;
}

namespace detail {

bool kdtree_ray(const LightField& lf, const RayTree& tree, const Vec3& origin, const Vec3& dir, float rgb[3],
                bool fill) {
  float pt[4];
  Vec2 st;
  Vec3 P;
  if (!RayTree::point(lf, origin, dir, pt, &st, &P)) {
    if (fill) fill_uncrossed(lf, origin, dir, lf.planes().focal_depth, rgb);
    return false;
  }
  const ViewData& v = lf.views()[lf.nearest_view(st)];
  const std::optional<Vec2> q = v.project(P);
  float tmp[3];
  const bool covered = q && v.nearest(*q, tmp);
  if (!covered && !fill) return false;
  const std::uint32_t c = tree.query_one(pt);
  const std::uint8_t* b = reinterpret_cast<const std::uint8_t*>(&c);
  const auto& lut = srgb_decode_table();
  for (int k = 0; k < 3; ++k) rgb[k] = lut[b[k]];
  return covered;
}

void render_kdtree(const LightField& lf, const OutputRays& rays, double, const RenderOptions& o, NovelView& out) {
  const RayTree& tree = lf.ray_tree(o.max_memory > 0 ? o.max_memory : physical_memory() / 2);
  const std::vector<ViewData>& views = lf.views();
  const double depth = lf.planes().focal_depth;
  const auto& lut = srgb_decode_table();
  const int W = out.width;
  parallel_tiles(out.width, out.height, o.threads, [&](int x0, int y0, int x1, int y1) {
    const std::size_t cap = std::size_t(x1 - x0) * (y1 - y0);
    std::vector<float> pts(cap * 4);
    std::vector<std::size_t> pix, idx;
    std::vector<float> dist;
    std::vector<std::uint32_t> rgba(cap);
    pix.reserve(cap);
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) {
        const std::size_t i = std::size_t(y) * W + x;
        Vec3 d;
        if (!rays.ray(x, y, &d)) continue;
        Vec2 st;
        Vec3 P;
        if (!RayTree::point(lf, rays.origin(), d, &pts[pix.size() * 4], &st, &P)) {
          fill_uncrossed(lf, rays, d, depth, &out.rgb[i * 3]);
          continue;
        }
        pix.push_back(i);
        // Covered as for `nearest`: the nearest view sees the focal-plane point.
        const ViewData& v = views[lf.nearest_view(st)];
        const std::optional<Vec2> q = v.project(P);
        float tmp[3];
        if (q && v.nearest(*q, tmp)) out.coverage[i] = 255;
      }
    tree.query(pts.data(), pix.size(), idx, dist, rgba.data());
    for (std::size_t j = 0; j < pix.size(); ++j) {
      const std::uint8_t* c = reinterpret_cast<const std::uint8_t*>(&rgba[j]);
      for (int k = 0; k < 3; ++k) out.rgb[pix[j] * 3 + k] = lut[c[k]];
    }
  });
}

}  // namespace detail

}  // namespace lfsim::lightfield
