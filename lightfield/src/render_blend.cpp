// blend: unstructured lumigraph rendering (Buehler, Bosse, McMillan,
// Gortler and Cohen 2001). For each pixel, P is its ray's point on the focal
// plane; each view i gets the penalty
//   p_i = angle(desired ray, C_i -> P) + kDistanceWeight * |st_i - st| / depth
// (the angle taken as its chord, 2 sin(angle / 2))
// (radians: the angular penalty plus the distance on the camera plane seen
// from the focal plane), the k + 1 smallest are kept and the k best blended
// with w_i = (1 - p_i / p_{k+1}) / p_i, each view sampled bilinearly where
// it sees P. Candidates come from a FLANN query of the views' positions per
// tile (the k + 3 nearest of any pixel in it), the penalties are exact.
// At a captured pose that view's penalty is 0 and it alone is taken.
#include <algorithm>
#include <cmath>
#include <numeric>

#include "render_common.h"

namespace lfsim::lightfield::detail {

namespace {

constexpr double kDistanceWeight = 0.5;
constexpr float kZeroPenalty = 1e-7f;

}  // namespace

void render_blend(const LightField& lf, const OutputRays& rays, double focal_depth, const RenderOptions& o,
                  NovelView& out) {
  const std::vector<ViewData>& views = lf.views();
  const int n = static_cast<int>(views.size());
  const int k = std::min(o.k, n);
  const int m = std::min(n, k + 3);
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
    std::vector<int> cand, order;
    std::vector<float> pen, sorted_pen, weight;
    Vec2 centre;
    double radius;
    if (st_bounds(st, &centre, &radius)) tile_candidates(index, centre, radius, m, cand);
    const int nc = static_cast<int>(cand.size());
    pen.resize(nc);
    order.resize(nc);
    sorted_pen.resize(nc);
    weight.resize(nc);
    std::size_t idx = 0;
    for (int y = y0; y < y1; ++y)
      for (int x = x0; x < x1; ++x, ++idx) {
        const PixelRay& r = px[idx];
        const std::size_t i = std::size_t(y) * W + x;
        float* rgb = &out.rgb[i * 3];
        if (!r.has_ray) continue;
        if (!r.crosses) {
          fill_uncrossed(lf, rays, r.dir, focal_depth, rgb);
          continue;
        }
        const Vec3 a = r.dir.normalized();
        for (int c = 0; c < nc; ++c) {
          const ViewData& v = views[cand[c]];
          // The angle through its chord 2 sin(angle / 2): monotonic, equal to
          // the angle to 1e-4 below 2 degrees, and free of atan2.
          const double chord = (a - (r.point - v.centre).normalized()).norm();
          pen[c] = static_cast<float>(chord + kDistanceWeight * (v.st - r.st).norm() / focal_depth);
        }
        std::iota(order.begin(), order.end(), 0);
        const int keep = std::min(k, nc);
        const int top = std::min(keep + 1, nc);
        std::partial_sort(order.begin(), order.begin() + top, order.end(), [&](int p, int q) {
          return pen[p] < pen[q] || (pen[p] == pen[q] && cand[p] < cand[q]);
        });
        for (int j = 0; j < top; ++j) sorted_pen[j] = pen[order[j]];
        // The (k+1)-th penalty; with no (k+1)-th view, twice the largest so
        // that every view keeps a weight.
        const float threshold = top > keep ? sorted_pen[keep] : 2 * sorted_pen[keep - 1];
        buehler_weights(sorted_pen.data(), keep, threshold, kZeroPenalty, weight.data());
        ColourSum sum;
        for (int j = 0; j < keep; ++j) {
          if (!(weight[j] > 0)) continue;
          const ViewData& v = views[cand[order[j]]];
          const std::optional<Vec2> q = v.project(r.point);
          float c[3];
          if (q && sample(v, q->x(), q->y(), c)) sum.add(c, weight[j]);
        }
        if (sum.write(rgb)) {
          out.coverage[i] = 255;
        } else {
          fill_from_nearest(lf, r.st, r.point, rgb);
        }
      }
  });
}

}  // namespace lfsim::lightfield::detail
