// The dispatch to nearest-kdtree, blend, depth and refocus, and what they
// share (render_common.h).
#include <algorithm>
#include <cmath>
#include <limits>

#include <flann/flann.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "lfsim/core/error.h"
#include "render_common.h"

namespace lfsim::lightfield::detail {

void render_other(const LightField& lf, const OutputRays& rays, const Rigid3& T_world_cam, double focal_depth,
                  const RenderOptions& o, NovelView& out) {
  if (o.k < 1) throw InputError("--k " + std::to_string(o.k) + ": expected at least 1 view");
  if (!(o.aperture >= 0) || !std::isfinite(o.aperture))
    throw InputError("--aperture " + std::to_string(o.aperture) + ": expected a radius >= 0 in metres (0: the view spacing)");
  if (o.depth_range && !((*o.depth_range)[0] > 0 && (*o.depth_range)[1] > (*o.depth_range)[0] &&
                        std::isfinite((*o.depth_range)[1])))
    throw InputError("--depth-range: expected NEAR FAR with 0 < NEAR < FAR (metres)");
  switch (o.method) {
    case Method::kNearestKdtree: return render_kdtree(lf, rays, focal_depth, o, out);
    case Method::kBlend: return render_blend(lf, rays, T_world_cam, focal_depth, o, out);
    case Method::kDepth: return render_depth(lf, rays, T_world_cam, focal_depth, o, out);
    case Method::kRefocus: return render_refocus(lf, rays, focal_depth, o, out);
    default: LFSIM_CHECK(false);
  }
}

void parallel_tiles(int width, int height, int threads, const std::function<void(int, int, int, int)>& fn, int tile,
                    int tile_h) {
  if (tile_h <= 0) tile_h = tile;
  const int tx = (width + tile - 1) / tile, ty = (height + tile_h - 1) / tile_h;
  auto body = [&](const tbb::blocked_range<int>& r) {
    for (int t = r.begin(); t < r.end(); ++t) {
      const int x0 = (t % tx) * tile, y0 = (t / tx) * tile_h;
      fn(x0, y0, std::min(width, x0 + tile), std::min(height, y0 + tile_h));
    }
  };
  tbb::task_arena arena(threads > 0 ? threads : tbb::task_arena::automatic);
  arena.execute([&] { tbb::parallel_for(tbb::blocked_range<int>(0, tx * ty, 1), body); });
}

PixelRay pixel_ray(const LightField& lf, const OutputRays& rays, int x, int y, double depth) {
  PixelRay r;
  r.has_ray = rays.ray(x, y, &r.dir);
  if (r.has_ray) r.crosses = lf.cross(rays.origin(), r.dir, depth, &r.st, &r.point);
  return r;
}

void fill_uncrossed(const LightField& lf, const OutputRays& rays, const Vec3& dir, double depth, float rgb[3]) {
  fill_uncrossed(lf, rays.origin(), dir, depth, rgb);
}

struct ViewIndex::Impl {
  std::vector<double> st;  // n x 2
  std::unique_ptr<flann::Index<flann::L2<double>>> index;
};

ViewIndex::ViewIndex(const LightField& lf) : impl_(new Impl), n_(static_cast<int>(lf.views().size())) {
  for (const ViewData& v : lf.views()) {
    impl_->st.push_back(v.st.x());
    impl_->st.push_back(v.st.y());
  }
  impl_->index = std::make_unique<flann::Index<flann::L2<double>>>(flann::Matrix<double>(impl_->st.data(), n_, 2),
                                                                   flann::KDTreeSingleIndexParams(4));
  impl_->index->buildIndex();
}

ViewIndex::~ViewIndex() { delete impl_; }

void ViewIndex::within(const Vec2& st, double radius, std::vector<int>& out) const {
  out.clear();
  double q[2] = {st.x(), st.y()};
  std::vector<std::vector<std::size_t>> idx;
  std::vector<std::vector<double>> dist;
  flann::SearchParams sp(flann::FLANN_CHECKS_UNLIMITED);
  sp.cores = 1;
  // L2 is squared and FLANN takes the radius as a float: slack of a few
  // float steps so a view exactly at the radius is found.
  const double r2 = radius * radius * (1 + 1e-5) + 1e-24;
  impl_->index->radiusSearch(flann::Matrix<double>(q, 1, 2), idx, dist, static_cast<float>(r2), sp);
  for (std::size_t i : idx[0]) out.push_back(static_cast<int>(i));
  std::sort(out.begin(), out.end());
}

double ViewIndex::kth_distance(const Vec2& st, int m) const {
  m = std::clamp(m, 1, n_);
  double q[2] = {st.x(), st.y()};
  std::vector<std::size_t> idx(m);
  std::vector<double> dist(m);
  flann::Matrix<std::size_t> im(idx.data(), 1, m);
  flann::Matrix<double> dm(dist.data(), 1, m);
  flann::SearchParams sp(flann::FLANN_CHECKS_UNLIMITED);
  sp.cores = 1;
  impl_->index->knnSearch(flann::Matrix<double>(q, 1, 2), im, dm, m, sp);
  return std::sqrt(std::max(0.0, dist[m - 1]));
}

void tile_candidates(const ViewIndex& index, const Vec2& centre, double radius, int m, std::vector<int>& out) {
  index.within(centre, index.kth_distance(centre, m) + 2 * radius, out);
}

bool st_bounds(const std::vector<Vec2>& st, Vec2* centre, double* radius) {
  if (st.empty()) return false;
  Vec2 lo = st[0], hi = st[0];
  for (const Vec2& p : st) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  *centre = 0.5 * (lo + hi);
  *radius = 0.5 * (hi - lo).norm();
  return true;
}

double mean_view_spacing(const LightField& lf) {
  const std::vector<ViewData>& v = lf.views();
  if (v.size() < 2) return std::numeric_limits<double>::infinity();
  double sum = 0;
  for (std::size_t i = 0; i < v.size(); ++i) {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t j = 0; j < v.size(); ++j)
      if (j != i) best = std::min(best, (v[i].st - v[j].st).norm());
    sum += best;
  }
  return sum / v.size();
}

}  // namespace lfsim::lightfield::detail
