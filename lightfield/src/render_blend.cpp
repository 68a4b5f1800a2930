// blend: unstructured lumigraph rendering (Buehler, Bosse, McMillan,
// Gortler and Cohen 2001). For each pixel, P is its ray's point on the focal
// plane; each view i gets the penalty
//   p_i = angle(desired ray, C_i -> P) + kDistanceWeight * |st_i - st| / depth
// (the angle taken as its chord, 2 sin(angle / 2))
// (radians: the angular penalty plus the distance on the camera plane seen
// from the focal plane), the k + 1 smallest are kept and the k best blended
// with w_i = (1 - p_i / p_{k+1}) / p_i, each view sampled bilinearly where
// it sees P. Candidates come from a FLANN query of the views' positions per
// tile (the k + 3 nearest of any pixel in it).
// As in Buehler et al.'s own renderer (which evaluates its "camera blending
// field" at the vertices of a screen mesh and interpolates it), a pinhole
// output camera evaluates the penalties exactly at the corners of each
// kBlendTileW x kBlendTileH tile and interpolates them bilinearly inside it (they vary
// smoothly with the pixel); the candidates that cannot be among a pixel's
// k + 1 best anywhere in the tile are dropped first (bounded by their corner
// values), and the undistorted views are sampled through the focal plane's
// homography (render_linear.h). A distorted output camera, or a tile whose
// corners do not all see the focal plane, takes exact per-pixel penalties.
// At a captured pose that view's penalty is 0 and it alone is taken.
#include <algorithm>
#include <cmath>
#include <optional>

#include "render_common.h"
#include "render_linear.h"

namespace lfsim::lightfield::detail {

namespace {

constexpr double kDistanceWeight = 0.5;
constexpr float kZeroPenalty = 1e-7f;
// The tiles: wide, so that each view's pixels are read along rows.
constexpr int kBlendTileW = 128, kBlendTileH = 8;

struct Blend {
  const LightField& lf;
  const OutputRays* rays;  // null for single rays (blend_ray)
  const std::vector<ViewData>& views;
  double focal_depth;
  int k, m;
  std::optional<LinearCamera> lin;  // a pinhole output camera
  std::vector<Mat3> H;              // per view: the focal plane's homography
};

// The candidates' penalties for a ray of direction `dir` (any length) whose
// focal-plane point is P and camera-plane crossing st.
void penalties(const Blend& b, const std::vector<int>& cand, const Vec3& dir, const Vec3& P, const Vec2& st,
               double* pen) {
  const Vec3 a = dir.normalized();
  for (std::size_t c = 0; c < cand.size(); ++c) {
    const ViewData& v = b.views[cand[c]];
    // The angle through its chord 2 sin(angle / 2): monotonic, equal to
    // the angle to 1e-4 below 2 degrees, and free of atan2.
    const double chord = (a - (P - v.centre).normalized()).norm();
    pen[c] = chord + kDistanceWeight * (v.st - st).norm() / b.focal_depth;
  }
}

// Picks the `top` smallest of the nc penalties (ties: the lower candidate,
// candidates coming in increasing view order) into sorted / order by insertion.
int smallest(const float* pen, int nc, int top, float* sorted, int* order) {
  int nt = 0;
  for (int c = 0; c < nc; ++c) {
    const float pc = pen[c];
    if (nt == top && !(pc < sorted[nt - 1])) continue;
    int j = nt < top ? nt++ : nt - 1;
    while (j > 0 && pc < sorted[j - 1]) {
      sorted[j] = sorted[j - 1];
      order[j] = order[j - 1];
      --j;
    }
    sorted[j] = pc;
    order[j] = c;
  }
  return nt;
}

// One pixel from its candidates' penalties: the k best blended with
// Buehler's weights; `look(view, rgb)` samples a view where it sees the
// pixel's focal-plane point. false: no view had data.
template <typename Look>
bool blend_pixel(const Blend& b, const int* cand, const float* pen, int nc, Look&& look, float rgb[3]) {
  float sorted[64], weight[64];
  int order[64];
  const int keep = std::min(b.k, nc);
  const int top = std::min(keep + 1, nc);
  smallest(pen, nc, top, sorted, order);
  // The (k+1)-th penalty; with no (k+1)-th view, twice the largest so
  // that every view keeps a weight.
  const float threshold = top > keep ? sorted[keep] : 2 * sorted[keep - 1];
  buehler_weights(sorted, keep, threshold, kZeroPenalty, weight);
  ColourSum sum;
  for (int j = 0; j < keep; ++j) {
    if (!(weight[j] > 0)) continue;
    float c[3];
    if (look(cand[order[j]], c)) sum.add(c, weight[j]);
  }
  return sum.write(rgb);
}

// blend_pixel for a known ranking: pen[0..keep) the k views' penalties (in
// increasing view order), pen[keep] the (k+1)-th's.
template <typename Look>
bool blend_fixed(const int* cand, const float* pen, int keep, Look&& look, float rgb[3]) {
  float weight[64];
  int zero = -1;  // a captured ray: the smallest penalty at or below kZeroPenalty takes all
  for (int j = 0; j < keep; ++j)
    if (pen[j] <= kZeroPenalty && (zero < 0 || pen[j] < pen[zero])) zero = j;
  if (zero >= 0) {
    std::fill(weight, weight + keep, 0.f);
    weight[zero] = 1;
  } else {
    buehler_weights(pen, keep, pen[keep], -1, weight);
  }
  ColourSum sum;
  for (int j = 0; j < keep; ++j) {
    if (!(weight[j] > 0)) continue;
    float c[3];
    if (look(cand[j], c)) sum.add(c, weight[j]);
  }
  return sum.write(rgb);
}

// A tile with exact per-pixel penalties (any output camera).
void tile_exact(const Blend& b, const ViewIndex& index, int x0, int y0, int x1, int y1, NovelView& out) {
  std::vector<PixelRay> px;
  px.reserve(std::size_t(x1 - x0) * (y1 - y0));
  std::vector<Vec2> st;
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) {
      px.push_back(pixel_ray(b.lf, *b.rays, x, y, b.focal_depth));
      if (px.back().crosses) st.push_back(px.back().st);
    }
  std::vector<int> cand;
  Vec2 centre;
  double radius;
  if (st_bounds(st, &centre, &radius)) tile_candidates(index, centre, radius, b.m, cand);
  const int nc = static_cast<int>(cand.size());
  std::vector<double> pd(nc);
  std::vector<float> pen(nc);
  std::size_t idx = 0;
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x, ++idx) {
      const PixelRay& r = px[idx];
      const std::size_t i = std::size_t(y) * out.width + x;
      float* rgb = &out.rgb[i * 3];
      if (!r.has_ray) continue;
      if (!r.crosses) {
        fill_uncrossed(b.lf, *b.rays, r.dir, b.focal_depth, rgb);
        continue;
      }
      penalties(b, cand, r.dir, r.point, r.st, pd.data());
      for (int c = 0; c < nc; ++c) pen[c] = static_cast<float>(pd[c]);
      auto look = [&](int v, float c[3]) {
        const std::optional<Vec2> q = b.views[v].project(r.point);
        return q && sample(b.views[v], q->x(), q->y(), c);
      };
      if (blend_pixel(b, cand.data(), pen.data(), nc, look, rgb)) {
        out.coverage[i] = 255;
      } else {
        fill_from_nearest(b.lf, r.st, r.point, rgb);
      }
    }
}

// When every corner ranks the same k views first (in any order) and the
// same view (k+1)-th, each with a relative margin, so does every pixel of the
// tile: bilinear interpolation keeps strict inequalities between the corner
// values. The pixels then need no ranking and no other candidate. Writes the
// k views' indices into best (increasing) and the (k+1)-th's into *next.
bool fixed_ranking(const std::vector<float>* corner, int nc, int keep, int* best, int* next) {
  constexpr float kMargin = 1 + 1e-4f;
  if (keep < 1 || keep + 1 > nc || keep > 62) return false;
  const int top = std::min(keep + 2, nc);
  for (int j = 0; j < 4; ++j) {
    float sorted[64];
    int order[64];
    smallest(corner[j].data(), nc, top, sorted, order);
    if (!(sorted[keep - 1] * kMargin < sorted[keep])) return false;
    if (top > keep + 1 && !(sorted[keep] * kMargin < sorted[keep + 1])) return false;
    std::sort(order, order + keep);
    if (j == 0) {
      std::copy(order, order + keep, best);
      *next = order[keep];
    } else if (!std::equal(order, order + keep, best) || order[keep] != *next) {
      return false;
    }
  }
  return true;
}

// Asks the caches for the two rows of an undistorted view's pixels that the
// output row y, pixels [x0, x1), will read (their homography's ends).
void prefetch_row(const ViewData& v, const Mat3& H, int x0, int x1, int y, const Vec3& aw) {
  if (v.distorted) return;
  double ax, ay, bx, by;
  if (!apply_homography(H, x0, y, aw.dot(Vec3(x0, y, 1)), &ax, &ay) ||
      !apply_homography(H, x1 - 1, y, aw.dot(Vec3(x1 - 1, y, 1)), &bx, &by))
    return;
  const int W = v.camera.width, Hh = v.camera.height;
  const double lo = std::floor(std::min(ax, bx)), hi = std::floor(std::max(ax, bx)) + 1;
  const double row = std::floor(0.5 * (ay + by));
  if (!(lo >= 0 && hi < W && row >= 0 && row + 1 < Hh) || hi - lo > 4 * (x1 - x0)) return;
  for (int r = 0; r < 2; ++r) {
    const std::uint8_t* p = v.rgba + ((std::size_t(row) + r) * W + std::size_t(lo)) * 4;
    const std::uint8_t* e = v.rgba + ((std::size_t(row) + r) * W + std::size_t(hi)) * 4;
    for (; p <= e + 63; p += 64) __builtin_prefetch(p);
  }
}

// A pinhole output camera's tile: penalties interpolated from the tile's
// corners (x0, y0) + {0, kBlendTileW} x {0, kBlendTileH}. false: a corner does not see the focal
// plane (the tile is left to tile_exact).
bool tile_linear(const Blend& b, const ViewIndex& index, int x0, int y0, int x1, int y1, NovelView& out) {
  const LinearCamera& L = *b.lin;
  const double Dh = b.focal_depth - L.h;
  struct Corner {
    Vec3 dir, P;
    Vec2 st;
  } corner[4];
  std::vector<Vec2> st;
  for (int j = 0; j < 4; ++j) {
    const Vec3 p(x0 + (j & 1) * kBlendTileW, y0 + (j >> 1) * kBlendTileH, 1);
    const double w = L.aw.dot(p);
    if (!(std::abs(w) > 1e-12) || !(Dh / w > 0)) return false;
    corner[j].dir = L.B * p;
    corner[j].st = Vec2(L.as.dot(p), L.at.dot(p)) / w;
    corner[j].P = L.o + Dh / w * corner[j].dir;
    st.push_back(corner[j].st);
  }
  // w is linear in the pixel: positive (times Dh) at the corners, so everywhere in the tile.
  std::vector<int> all, cand;
  Vec2 centre;
  double radius;
  st_bounds(st, &centre, &radius);
  tile_candidates(index, centre, radius, b.m, all);
  const int na = static_cast<int>(all.size());
  std::vector<double> pc(4 * std::size_t(na));
  for (int j = 0; j < 4; ++j) penalties(b, all, corner[j].dir, corner[j].P, corner[j].st, &pc[j * na]);
  // A candidate whose smallest corner penalty exceeds the top-th smallest of
  // the largest corner penalties is never among a pixel's top (bilinear
  // interpolation stays between the corner values).
  const int top = std::min(std::min(b.k, na) + 1, na);
  std::vector<double> hi(na), lo(na);
  for (int c = 0; c < na; ++c) {
    lo[c] = std::min({pc[c], pc[na + c], pc[2 * na + c], pc[3 * na + c]});
    hi[c] = std::max({pc[c], pc[na + c], pc[2 * na + c], pc[3 * na + c]});
  }
  std::vector<double> hs = hi;
  std::nth_element(hs.begin(), hs.begin() + (top - 1), hs.end());
  const double bound = hs[top - 1];
  std::vector<float> p00, p10, p01, p11;
  for (int c = 0; c < na; ++c)
    if (lo[c] <= bound) {
      cand.push_back(all[c]);
      p00.push_back(static_cast<float>(pc[c]));
      p10.push_back(static_cast<float>(pc[na + c]));
      p01.push_back(static_cast<float>(pc[2 * na + c]));
      p11.push_back(static_cast<float>(pc[3 * na + c]));
    }
  const int nc = static_cast<int>(cand.size());
  const std::vector<float> cp[4] = {p00, p10, p01, p11};
  const int keep = std::min(b.k, nc);
  int best[64], next = -1;
  const bool fixed = fixed_ranking(cp, nc, keep, best, &next);
  if (fixed) {  // the k views then the (k+1)-th first: the pixels interpolate only those
    std::vector<int> sel(best, best + keep);
    sel.push_back(next);
    std::vector<float> q[4];
    for (int j = 0; j < 4; ++j)
      for (int c : sel) q[j].push_back(cp[j][c]);
    std::vector<int> ids;
    for (int c : sel) ids.push_back(cand[c]);
    cand = ids;
    p00 = q[0], p10 = q[1], p01 = q[2], p11 = q[3];
  }
  const int ni = fixed ? keep + 1 : nc;  // penalties interpolated per pixel
  std::vector<float> left(ni), slope(ni), pen(ni);
  constexpr float inv_w = 1.f / kBlendTileW, inv_h = 1.f / kBlendTileH;
  for (int y = y0; y < y1; ++y) {
    const float ay = (y - y0) * inv_h;
    for (int c = 0; c < ni; ++c) {
      left[c] = p00[c] + ay * (p01[c] - p00[c]);
      slope[c] = (p10[c] + ay * (p11[c] - p10[c]) - left[c]) * inv_w;
    }
    if (fixed)
      for (int j = 0; j < keep; ++j) prefetch_row(b.views[cand[j]], b.H[cand[j]], x0, x1, y + 2, L.aw);
    for (int x = x0; x < x1; ++x) {
      const std::size_t i = std::size_t(y) * out.width + x;
      float* rgb = &out.rgb[i * 3];
      const float dx = static_cast<float>(x - x0);
      for (int c = 0; c < ni; ++c) pen[c] = left[c] + dx * slope[c];
      const Vec3 p(x, y, 1);
      const double w = L.aw.dot(p);
      auto point = [&] { return Vec3(L.o + Dh / w * (L.B * p)); };
      auto look = [&](int v, float c[3]) {
        const ViewData& view = b.views[v];
        if (!view.distorted) {
          double qx, qy;
          return apply_homography(b.H[v], x, y, w, &qx, &qy) && sample(view, qx, qy, c);
        }
        const std::optional<Vec2> q = view.project(point());
        return q && sample(view, q->x(), q->y(), c);
      };
      if (fixed ? blend_fixed(cand.data(), pen.data(), keep, look, rgb)
                : blend_pixel(b, cand.data(), pen.data(), nc, look, rgb)) {
        out.coverage[i] = 255;
      } else {
        fill_from_nearest(b.lf, Vec2(L.as.dot(p), L.at.dot(p)) / w, point(), rgb);
      }
    }
  }
  return true;
}

}  // namespace

bool blend_ray(const LightField& lf, const ViewIndex& index, double focal_depth, int k, const Vec3& dir,
               const Vec2& st, const Vec3& point, float rgb[3]) {
  const std::vector<ViewData>& views = lf.views();
  const int n = static_cast<int>(views.size());
  Blend b{lf, nullptr, views, focal_depth, std::min({k, n, 63}), 0, std::nullopt, {}};
  b.m = std::min(n, b.k + 3);
  thread_local std::vector<int> cand;
  thread_local std::vector<double> pd;
  thread_local std::vector<float> pen;
  tile_candidates(index, st, 0, b.m, cand);
  const int nc = static_cast<int>(cand.size());
  pd.resize(nc);
  pen.resize(nc);
  penalties(b, cand, dir, point, st, pd.data());
  for (int c = 0; c < nc; ++c) pen[c] = static_cast<float>(pd[c]);
  auto look = [&](int v, float c[3]) {
    const std::optional<Vec2> q = views[v].project(point);
    return q && sample(views[v], q->x(), q->y(), c);
  };
  return blend_pixel(b, cand.data(), pen.data(), nc, look, rgb);
}

void render_blend(const LightField& lf, const OutputRays& rays, const Rigid3& T_world_cam, double focal_depth,
                  const RenderOptions& o, NovelView& out) {
  const std::vector<ViewData>& views = lf.views();
  const int n = static_cast<int>(views.size());
  Blend b{lf, &rays, views, focal_depth, std::min({o.k, n, 63}), 0, std::nullopt, {}};
  b.m = std::min(n, b.k + 3);
  if (!rays.camera().has_distortion()) {
    b.lin.emplace(lf, rays.camera(), T_world_cam);
    for (const ViewData& v : views) b.H.push_back(b.lin->homography(v, focal_depth));
  }
  const ViewIndex index(lf);
  parallel_tiles(out.width, out.height, o.threads, [&](int x0, int y0, int x1, int y1) {
    if (!b.lin || !tile_linear(b, index, x0, y0, x1, y1, out)) tile_exact(b, index, x0, y0, x1, y1, out);
  }, kBlendTileW, kBlendTileH);
}

}  // namespace lfsim::lightfield::detail
