// refocus: synthetic-aperture refocusing (Isaksen, McMillan and Gortler
// 2000). Each pixel's ray meets the camera plane at (s, t) and the focal
// plane at P; the views within the aperture radius R of (s, t) are averaged,
// each sampled bilinearly where it sees P, with a tent weight 1 - d / R of
// their distance d on the camera plane. R = 0 asks for the views' mean
// spacing: on a regular grid the neighbours then lie on the kernel's edge
// (weight 0), so a captured pose gives back its own image. Where no view lies
// within R (a pose midway between grid views, or outside the views), the
// kernel grows continuously to R_eff = max(R, 1.5 d_min), d_min the nearest
// view's distance, so the nearest views are averaged rather than dropped.
#include <algorithm>
#include <cmath>
#include <limits>

#include "render_common.h"

namespace lfsim::lightfield::detail {

bool refocus_sum(const LightField& lf, const std::vector<int>& cand, double R, bool all, const Vec2& st,
                 const Vec3& point, float rgb[3]) {
  const std::vector<ViewData>& views = lf.views();
  ColourSum sum;
  double d_min = std::numeric_limits<double>::infinity();
  for (int v : cand) d_min = std::min(d_min, (views[v].st - st).norm());
  const double R_eff = std::max(R, 1.5 * d_min);
  for (int v : cand) {
    const double d = (views[v].st - st).norm();
    const float w = all ? 1.f : static_cast<float>(1 - d / R_eff);
    if (!(w > 0)) continue;
    const std::optional<Vec2> q = views[v].project(point);
    float c[3];
    if (q && sample(views[v], q->x(), q->y(), c)) sum.add(c, w);
  }
  return sum.write(rgb);
}

double refocus_radius(const LightField& lf, const RenderOptions& o) {
  const double R = o.aperture > 0 ? o.aperture : mean_view_spacing(lf);
  return R > 0 ? R : 1e-9;  // every view at one point: the nearest alone
}

bool refocus_ray(const LightField& lf, const ViewIndex& index, double R, const Vec2& st, const Vec3& point,
                 float rgb[3]) {
  thread_local std::vector<int> cand;
  const bool all = !std::isfinite(R);
  if (all) {
    cand.resize(lf.views().size());
    for (std::size_t i = 0; i < cand.size(); ++i) cand[i] = static_cast<int>(i);
  } else {
    // The views the grown kernel reaches: within max(R, 1.5 d_min), d_min the nearest view's distance.
    index.within(st, std::max(R, 1.5 * index.kth_distance(st, 1)), cand);
  }
  return refocus_sum(lf, cand, R, all, st, point, rgb);
}

void render_refocus(const LightField& lf, const OutputRays& rays, double focal_depth, const RenderOptions& o,
                    NovelView& out) {
  const std::vector<ViewData>& views = lf.views();
  const double R = refocus_radius(lf, o);
  const bool all = !std::isfinite(R);
  const ViewIndex index(lf);
  const int W = out.width;
  parallel_tiles(out.width, out.height, o.threads, [&](int x0, int y0, int x1, int y1) {
    std::vector<PixelRay> px;
    px.reserve(std::size_t(x1 - x0) * (y1 - y0));
    std::vector<Vec2> st;
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x) {
        px.push_back(pixel_ray(lf, rays, x, y, focal_depth));
        if (px.back().crosses) st.push_back(px.back().st);
      }
    std::vector<int> cand;
    Vec2 centre;
    double radius;
    if (all) {
      for (int i = 0; i < static_cast<int>(views.size()); ++i) cand.push_back(i);
    } else if (st_bounds(st, &centre, &radius)) {
      // Every view the grown kernel can reach from some pixel of the tile:
      // d_min <= (distance of the view nearest the tile's centre) + radius.
      double reach = std::numeric_limits<double>::infinity();
      for (const ViewData& v : views) reach = std::min(reach, (v.st - centre).norm());
      index.within(centre, std::max(R, 1.5 * (reach + radius)) + radius, cand);
    }
    std::size_t k = 0;
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x, ++k) {
        const PixelRay& r = px[k];
        const std::size_t i = std::size_t(y) * W + x;
        float* rgb = &out.rgb[i * 3];
        if (!r.has_ray) continue;  // no preimage: black, uncovered
        if (!r.crosses) {
          fill_uncrossed(lf, rays, r.dir, focal_depth, rgb);
          continue;
        }
        if (refocus_sum(lf, cand, R, all, r.st, r.point, rgb)) {
          out.coverage[i] = 255;
        } else {
          fill_from_nearest(lf, r.st, r.point, rgb);
        }
      }
  });
}

}  // namespace lfsim::lightfield::detail
