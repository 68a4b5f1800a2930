// depth: depth-aware rendering. Per output pixel, the k views nearest to its
// ray's (s, t) on the camera plane; a winner-take-all plane sweep over
// kSweepSteps depths (uniform in inverse depth over the depth range) whose
// cost is the colour variance across those views at the ray's point,
// averaged over a window. The sweep runs coarse to fine: a coarse sweep of
// the tile (every kCoarse-th pixel, all depths) picks the depths worth
// sweeping; the fine sweep evaluates them on nodes every kFine-th pixel,
// averages each node's cost over its 3x3 nodes (7x7 pixels) and takes the
// best depth, refined by a parabola through its neighbours' costs. A pixel
// takes its depth from the nodes around it: interpolated where they agree,
// and where they do not (a depth edge) the one of their depths on which the
// pixel's own views agree best. The views are then blended at the point at
// that depth (Buehler's k-th nearest weights of their camera-plane
// distance), leaving out those whose colour disagrees with the views' median
// by more than kOcclusion (they see an occluder).
// With depth_from_truth the depth comes from the slab's depth blocks
// instead: the ray is marched through the views' depth maps, each proposes
// its first continuous crossing of its surface, the nearest proposal the
// views support is taken, and each view contributes only the bilinear taps
// whose depth agrees with the point's.
#include <algorithm>
#include <cmath>
#include <limits>

#include "focal_sweep.h"
#include "lfsim/core/error.h"
#include "render_common.h"

namespace lfsim::lightfield::detail {

namespace {

constexpr int kSweepSteps = 32;     // candidate depths of the sweep
constexpr int kTruthSteps = 96;     // march samples along the ray (truth)
constexpr int kDepthTile = 48;
constexpr int kCoarse = 8;          // the coarse sweep's pixel step
constexpr int kFine = 3;            // the fine sweep's pixel step (its nodes)
constexpr int kNodeHalo = 1;        // the cost window in nodes either side (7x7 pixels)
constexpr double kAgree = 2;        // sweep steps within which the nodes around a pixel agree
constexpr int kKeep = 1;            // depths kept either side of a coarse winner
constexpr float kTruncate = 0.02f;  // variance cap: an occluded view costs at most this
constexpr float kOcclusion = 0.08f; // linear colour distance from the median that marks a view occluded
constexpr float kZeroDistance = 1e-9f;
constexpr double kVisibleRel = 0.02;  // truth: relative depth agreement that puts a point on a view's surface
constexpr double kWiden = 0.1;        // sweep: the depth range widened by this much of its inverse span
constexpr double kTruthWiden = 0.75;  // truth march: farther still

// A tile with its halo: per pixel the ray, the nearest views and their distances.
struct Tile {
  int x0, y0, x1, y1;  // the halo box
  int w, h;
  int k;   // views blended
  int kc;  // views compared by the sweep and the truth march: k, but at least two
  int k1;  // views kept per pixel: one more than both where there are that many (the weights' threshold)
  std::vector<PixelRay> px;
  std::vector<int> near;     // k1 per pixel, nearest first
  std::vector<float> dist;   // k1 per pixel
};

struct Ctx {
  const LightField& lf;
  const OutputRays& rays;
  const std::vector<ViewData>& views;
  double focal_depth;
  double h;  // the output centre's height above the camera plane
  Vec3 normal;
  std::vector<Vec3> cam_origin;  // per view: the output centre in that view's camera frame
};

bool point_at(const Ctx& c, const PixelRay& r, double depth, Vec3* P) {
  const double dn = r.dir.dot(c.normal);
  const double lambda = (depth - c.h) / dn;
  if (!(lambda > 0) || !std::isfinite(lambda)) return false;
  *P = c.rays.origin() + lambda * r.dir;
  return true;
}

void select_views(const Ctx& c, const ViewIndex& index, int k, Tile& t) {
  std::vector<Vec2> st;
  for (const PixelRay& r : t.px)
    if (r.crosses) st.push_back(r.st);
  std::vector<int> cand;
  Vec2 centre;
  double radius;
  const int n = static_cast<int>(c.views.size());
  t.k = std::min({k, n, 63});
  t.kc = std::min({std::max(k, 2), n, 63});
  t.k1 = std::min(std::max(t.k, t.kc) + 1, n);
  if (st_bounds(st, &centre, &radius)) tile_candidates(index, centre, radius, t.k1, cand);
  LFSIM_CHECK(st.empty() || cand.size() >= std::size_t(t.k1));
  t.near.assign(t.px.size() * t.k1, 0);
  t.dist.assign(t.px.size() * t.k1, 0.f);
  // Per pixel the k1 nearest candidates by squared distance (ties: the
  // lower view, candidates coming in increasing order), by insertion.
  std::vector<double> cs, ct;
  for (int v : cand) cs.push_back(c.views[v].st.x()), ct.push_back(c.views[v].st.y());
  double d2[64];
  int id[64];
  for (std::size_t p = 0; p < t.px.size(); ++p) {
    if (!t.px[p].crosses) continue;
    const double s = t.px[p].st.x(), tt = t.px[p].st.y();
    int nt = 0;
    for (std::size_t j = 0; j < cand.size(); ++j) {
      const double e = (cs[j] - s) * (cs[j] - s) + (ct[j] - tt) * (ct[j] - tt);
      if (nt == t.k1 && !(e < d2[nt - 1])) continue;
      int q = nt < t.k1 ? nt++ : nt - 1;
      for (; q > 0 && e < d2[q - 1]; --q) d2[q] = d2[q - 1], id[q] = id[q - 1];
      d2[q] = e;
      id[q] = cand[j];
    }
    for (int j = 0; j < t.k1; ++j) {
      t.near[p * t.k1 + j] = id[j];
      t.dist[p * t.k1 + j] = static_cast<float>(std::sqrt(d2[j]));
    }
  }
}

// The truncated colour variance of kc views at the point a_v + lambda b_v
// (each view's camera frame); NaN where fewer than two views see it.
inline float variance(const ViewData* const* view, const Vec3* a, const Vec3* b, int kc, double lambda) {
  float sum[3] = {0, 0, 0}, sq = 0;
  int m = 0;
  for (int v = 0; v < kc; ++v) {
    const Vec3 pc = a[v] + lambda * b[v];
    if (!(pc.z() > 0)) continue;
    const CameraModel& cam = view[v]->camera;
    float col[3];
    if (!view[v]->distorted) {
      const double iz = 1 / pc.z();
      if (!sample(*view[v], cam.fx * pc.x() * iz + cam.cx, cam.fy * pc.y() * iz + cam.cy, col)) continue;
    } else {
      const std::optional<Vec2> q = cam.project(pc);
      if (!q || !sample(*view[v], q->x(), q->y(), col)) continue;
    }
    for (int ch = 0; ch < 3; ++ch) {
      sum[ch] += col[ch];
      sq += col[ch] * col[ch];
    }
    ++m;
  }
  if (m < 2) return std::numeric_limits<float>::quiet_NaN();
  const float var = (sq - (sum[0] * sum[0] + sum[1] * sum[1] + sum[2] * sum[2]) / m) / m;
  return std::min(std::max(var, 0.f), kTruncate);
}

// The colour variance of pixel p's k views at each depth j where use[j]
// (NaN where fewer than two views see the point) into cost[j * stride].
// Each view's camera-frame point is a + lambda b along the ray.
void pixel_cost(const Ctx& c, const Tile& t, std::size_t p, const std::vector<double>& depths,
                const std::vector<char>& use, float* cost, std::size_t stride) {
  const PixelRay& r = t.px[p];
  if (!r.crosses) return;
  const double dn = r.dir.dot(c.normal);
  const ViewData* view[64];
  Vec3 a[64], b[64];
  for (int v = 0; v < t.kc; ++v) {
    view[v] = &c.views[t.near[p * t.k1 + v]];
    a[v] = c.cam_origin[t.near[p * t.k1 + v]];
    b[v] = view[v]->R_cam_world * r.dir;
  }
  for (std::size_t j = 0; j < depths.size(); ++j) {
    if (!use[j]) continue;
    const double lambda = (depths[j] - c.h) / dn;
    if (!(lambda > 0)) continue;
    const float var = variance(view, a, b, t.kc, lambda);
    if (var == var) cost[j * stride] = var;
  }
}

// cost[j * pixels.size() + i]: pixel_cost of pixels[i] at the depths j in
// use, depth by depth (each depth reads its views' images along rows, which
// is kinder to the caches than all depths pixel by pixel).
void costs(const Ctx& c, const Tile& t, const std::vector<std::size_t>& pixels, const std::vector<double>& depths,
           const std::vector<char>& use, std::vector<float>& cost) {
  const std::size_t np = pixels.size();
  const int kc = t.kc;
  cost.assign(depths.size() * np, std::numeric_limits<float>::quiet_NaN());
  std::vector<const ViewData*> view(np * kc);
  std::vector<Vec3> a(np * kc), b(np * kc);
  std::vector<double> dn(np, std::numeric_limits<double>::quiet_NaN());
  for (std::size_t i = 0; i < np; ++i) {
    const PixelRay& r = t.px[pixels[i]];
    if (!r.crosses) continue;
    dn[i] = r.dir.dot(c.normal);
    for (int v = 0; v < kc; ++v) {
      const int vi = t.near[pixels[i] * t.k1 + v];
      view[i * kc + v] = &c.views[vi];
      a[i * kc + v] = c.cam_origin[vi];
      b[i * kc + v] = c.views[vi].R_cam_world * r.dir;
    }
  }
  for (std::size_t j = 0; j < depths.size(); ++j) {
    if (!use[j]) continue;
    for (std::size_t i = 0; i < np; ++i) {
      const double lambda = (depths[j] - c.h) / dn[i];
      if (!(lambda > 0)) continue;  // NaN too: no crossing
      const float var = variance(&view[i * kc], &a[i * kc], &b[i * kc], kc, lambda);
      if (var == var) cost[j * np + i] = var;
    }
  }
}

// The depths worth sweeping in a tile: a coarse sweep over every
// kCoarse-th pixel (all depths, cost summed over 3x3 coarse neighbours)
// picks its winners; they and kKeep depths either side are kept. All of
// them when no coarse pixel has a cost.
std::vector<char> select_planes(const Ctx& c, const Tile& t, const std::vector<double>& depths) {
  const int nd = static_cast<int>(depths.size());
  const int cw = (t.w + kCoarse - 1) / kCoarse, ch = (t.h + kCoarse - 1) / kCoarse;
  const std::size_t nc = std::size_t(cw) * ch;
  std::vector<char> all(nd, 1), use(nd, 0);
  std::vector<std::size_t> pixels;
  for (int cy = 0; cy < ch; ++cy)
    for (int cx = 0; cx < cw; ++cx) pixels.push_back(std::size_t(cy * kCoarse) * t.w + cx * kCoarse);
  std::vector<float> cost;
  costs(c, t, pixels, depths, all, cost);
  bool any = false;
  for (int cy = 0; cy < ch; ++cy)
    for (int cx = 0; cx < cw; ++cx) {
      int bj = -1;
      float bc = std::numeric_limits<float>::infinity();
      for (int j = 0; j < nd; ++j) {
        float sum = 0, n = 0;
        for (int y = std::max(0, cy - 1); y <= std::min(ch - 1, cy + 1); ++y)
          for (int x = std::max(0, cx - 1); x <= std::min(cw - 1, cx + 1); ++x) {
            const float v = cost[j * nc + std::size_t(y) * cw + x];
            if (v == v) sum += v, n += 1;
          }
        if (n > 0 && sum / n < bc) bc = sum / n, bj = j;
      }
      if (bj < 0) continue;
      any = true;
      for (int j = std::max(0, bj - kKeep); j <= std::min(nd - 1, bj + kKeep); ++j) use[j] = 1;
    }
  return any ? use : all;
}

// The fine sweep's nodes: every kFine-th pixel of the tile with its halo.
struct Nodes {
  int w, h;
  std::size_t count() const { return std::size_t(w) * h; }
  std::size_t pixel(const Tile& t, int nx, int ny) const { return std::size_t(ny * kFine) * t.w + nx * kFine; }
};

Nodes nodes_of(const Tile& t) { return {(t.w + kFine - 1) / kFine, (t.h + kFine - 1) / kFine}; }

// cost[j * nodes + n]: pixel_cost over the nodes at the selected depths.
void sweep_cost(const Ctx& c, const Tile& t, const Nodes& g, const std::vector<double>& depths,
                const std::vector<char>& use, std::vector<float>& cost) {
  std::vector<std::size_t> pixels;
  for (int ny = 0; ny < g.h; ++ny)
    for (int nx = 0; nx < g.w; ++nx) pixels.push_back(g.pixel(t, nx, ny));
  costs(c, t, pixels, depths, use, cost);
}

// Box-filters each depth's node cost over the window (2 kNodeHalo + 1 nodes
// a side, NaN entries left out) and returns per node the best depth refined
// by a parabola through its neighbours' costs (0: none).
std::vector<double> node_depths(const Nodes& g, const std::vector<double>& depths, const std::vector<char>& use,
                                const std::vector<float>& cost) {
  const int nd = static_cast<int>(depths.size());
  const std::size_t nn = g.count();
  std::vector<float> hs(nn), hc(nn), agg(std::size_t(nd) * nn, std::numeric_limits<float>::infinity());
  for (int j = 0; j < nd; ++j) {
    if (!use[j]) continue;
    const float* cj = &cost[j * nn];
    for (int y = 0; y < g.h; ++y)
      for (int x = 0; x < g.w; ++x) {
        float sum = 0, n = 0;
        for (int dx = std::max(0, x - kNodeHalo); dx <= std::min(g.w - 1, x + kNodeHalo); ++dx) {
          const float v = cj[y * g.w + dx];
          if (v == v) sum += v, n += 1;
        }
        hs[y * g.w + x] = sum;
        hc[y * g.w + x] = n;
      }
    float* aj = &agg[j * nn];
    for (int y = 0; y < g.h; ++y)
      for (int x = 0; x < g.w; ++x) {
        float sum = 0, n = 0;
        for (int dy = std::max(0, y - kNodeHalo); dy <= std::min(g.h - 1, y + kNodeHalo); ++dy) {
          sum += hs[dy * g.w + x];
          n += hc[dy * g.w + x];
        }
        if (n > 0) aj[y * g.w + x] = sum / n;
      }
  }
  std::vector<double> best(nn, 0.0);
  for (std::size_t p = 0; p < nn; ++p) {
    int bj = -1;
    float bc = std::numeric_limits<float>::infinity();
    for (int j = 0; j < nd; ++j)
      if (agg[j * nn + p] < bc) bc = agg[j * nn + p], bj = j;
    if (bj < 0) continue;
    double inv = 1 / depths[bj];
    if (bj > 0 && bj + 1 < nd) {
      const double a = agg[(bj - 1) * nn + p], b = bc, cc = agg[(bj + 1) * nn + p];
      const double den = a - 2 * b + cc;
      if (den > 0 && std::isfinite(a) && std::isfinite(cc)) {
        const double delta = std::clamp(0.5 * (a - cc) / den, -0.5, 0.5);
        inv += delta * (delta > 0 ? 1 / depths[bj + 1] - inv : inv - 1 / depths[bj - 1]);
      }
    }
    best[p] = 1 / inv;
  }
  return best;
}

// A pixel's depth from the nodes around it: where they agree (their inverse
// depths within one sweep step `step_inv`), bilinear in inverse depth; at a
// depth edge (they disagree, or some have none), the node depth at which the
// pixel's own views agree best (edge-aware upsampling). 0: none.
double pixel_depth(const Ctx& c, const Tile& t, const Nodes& g, const std::vector<double>& node, int lx, int ly,
                   double step_inv) {
  const int nx0 = lx / kFine, ny0 = ly / kFine;
  const int nx1 = std::min(nx0 + (lx % kFine != 0), g.w - 1), ny1 = std::min(ny0 + (ly % kFine != 0), g.h - 1);
  const double ax = nx1 > nx0 ? double(lx - nx0 * kFine) / kFine : 0;
  const double ay = ny1 > ny0 ? double(ly - ny0 * kFine) / kFine : 0;
  const double d[4] = {node[std::size_t(ny0) * g.w + nx0], node[std::size_t(ny0) * g.w + nx1],
                       node[std::size_t(ny1) * g.w + nx0], node[std::size_t(ny1) * g.w + nx1]};
  const double wt[4] = {(1 - ax) * (1 - ay), ax * (1 - ay), (1 - ax) * ay, ax * ay};
  double lo = std::numeric_limits<double>::infinity(), hi = -lo, inv = 0;
  bool all = true;
  for (int i = 0; i < 4; ++i) {
    if (!(wt[i] > 0)) continue;
    if (!(d[i] > 0)) {
      all = false;
      continue;
    }
    lo = std::min(lo, 1 / d[i]);
    hi = std::max(hi, 1 / d[i]);
    inv += wt[i] / d[i];
  }
  if (all && hi - lo <= step_inv) return 1 / inv;
  std::vector<double> cand;
  for (int i = 0; i < 4; ++i)
    if (wt[i] > 0 && d[i] > 0 && std::find(cand.begin(), cand.end(), d[i]) == cand.end()) cand.push_back(d[i]);
  if (cand.empty()) return 0;
  float cost[4];
  std::fill(cost, cost + 4, std::numeric_limits<float>::quiet_NaN());
  pixel_cost(c, t, std::size_t(ly) * t.w + lx, cand, std::vector<char>(cand.size(), 1), cost, 1);
  int best = 0;
  for (int i = 1; i < static_cast<int>(cand.size()); ++i)
    if (cost[i] < cost[best] || (cost[best] != cost[best] && cost[i] == cost[i])) best = i;
  return cand[best];
}

// The view's depth map at the nearest pixel of q (0: none there).
float depth_at(const ViewData& v, const Vec2& q) {
  const double rx = std::floor(q.x() + 0.5), ry = std::floor(q.y() + 0.5);
  if (!(rx >= 0 && ry >= 0 && rx < v.camera.width && ry < v.camera.height)) return 0;
  return v.depth[static_cast<std::size_t>(ry) * v.camera.width + static_cast<std::size_t>(rx)];
}

// f = (the point's z in the view) - (the view's depth there); NaN when the
// view has no depth there.
double surface_gap(const ViewData& v, const Vec3& P) {
  const std::optional<Vec2> q = v.project(P);
  if (!q) return std::numeric_limits<double>::quiet_NaN();
  const float z = depth_at(v, *q);
  if (!(z > 0)) return std::numeric_limits<double>::quiet_NaN();
  return (v.R_cam_world * P + v.t_cam_world).z() - z;
}

// Truth: each of the pixel's views proposes the depth at which the ray first
// crosses its surface continuously (not across one of its occluding
// edges); the nearest proposal that the views support is taken: more of
// them find the point on their surface (within kVisibleRel) than see
// through it to something farther (a view that sees the point occluded is
// neutral). Views sample their depth maps at pixels, so near an edge or on
// a grazing surface one view alone can be wrong either way. 0: no proposal.
double truth_depth(const Ctx& c, const Tile& t, std::size_t p, const std::vector<double>& march) {
  const PixelRay& r = t.px[p];
  double proposal[64];
  int np = 0;
  for (int v = 0; v < t.kc; ++v) {
    const ViewData& view = c.views[t.near[p * t.k1 + v]];
    auto gap = [&](double depth) {
      Vec3 P;
      return point_at(c, r, depth, &P) ? surface_gap(view, P) : std::numeric_limits<double>::quiet_NaN();
    };
    double prev = gap(march[0]);
    for (std::size_t j = 1; j < march.size(); ++j) {
      const double cur = gap(march[j]);
      if (prev < 0 && cur >= 0) {
        double lo = 1 / march[j - 1], hi = 1 / march[j];  // inverse depths, lo in front
        for (int it = 0; it < 20; ++it) {  // the bracket to 1e-6 of its width
          const double mid = 0.5 * (lo + hi), g = gap(1 / mid);
          if (g < 0) lo = mid;
          else hi = mid;  // NaN too: stay on the near side
        }
        const double d = 1 / hi;
        if (std::abs(gap(d)) <= kVisibleRel * d) {
          proposal[np++] = d;
          break;
        }
      }
      prev = cur;
    }
  }
  std::sort(proposal, proposal + np);
  for (int i = 0; i < np; ++i) {
    Vec3 P;
    if (!point_at(c, r, proposal[i], &P)) continue;
    int on = 0, through = 0;
    for (int v = 0; v < t.kc; ++v) {
      const ViewData& view = c.views[t.near[p * t.k1 + v]];
      const double g = surface_gap(view, P), z = (view.R_cam_world * P + view.t_cam_world).z();
      if (std::abs(g) <= kVisibleRel * z) ++on;
      else if (g < 0) ++through;
    }
    if (on > through) return proposal[i];
  }
  return np > 0 ? proposal[0] : 0.0;
}

// Truth: bilinear lookup at q over the taps whose depth agrees with z, the
// point's depth in the view (taps of unknown depth count as agreeing): the
// taps across an occluding edge are left out. false: no tap agrees.
bool bilinear_visible(const ViewData& v, const Vec2& q, double z, float rgb[3]) {
  const int w = v.camera.width, h = v.camera.height;
  if (!(q.x() > -1 && q.y() > -1 && q.x() < w && q.y() < h)) return false;
  const double fx = std::floor(q.x()), fy = std::floor(q.y());
  const int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
  const double ax = q.x() - fx, ay = q.y() - fy;
  const double wx[2] = {1 - ax, ax}, wy[2] = {1 - ay, ay};
  const auto& lut = srgb_decode_table();
  ColourSum sum;
  for (int dy = 0; dy < 2; ++dy)
    for (int dx = 0; dx < 2; ++dx) {
      const int x = x0 + dx, y = y0 + dy;
      if (x < 0 || y < 0 || x >= w || y >= h || wx[dx] * wy[dy] == 0) continue;
      const std::size_t i = std::size_t(y) * w + x;
      const std::uint8_t* p = v.rgba + i * 4;
      const float d = v.depth[i];
      if (p[3] == 0 || (d > 0 && std::abs(d - z) > kVisibleRel * z)) continue;
      const float c[3] = {lut[p[0]], lut[p[1]], lut[p[2]]};
      sum.add(c, static_cast<float>(wx[dx] * wy[dy]));
    }
  return sum.write(rgb);
}

// Whether the seen views' colours span at most kOcclusion in every channel:
// then each lies within kOcclusion of their median, and none is occluded.
bool within_spread(const float (*col)[3], const bool* seen, int k) {
  float lo[3] = {1e30f, 1e30f, 1e30f}, hi[3] = {-1e30f, -1e30f, -1e30f};
  for (int v = 0; v < k; ++v)
    if (seen[v])
      for (int ch = 0; ch < 3; ++ch) lo[ch] = std::min(lo[ch], col[v][ch]), hi[ch] = std::max(hi[ch], col[v][ch]);
  return hi[0] - lo[0] <= kOcclusion && hi[1] - lo[1] <= kOcclusion && hi[2] - lo[2] <= kOcclusion;
}

// Blends the pixel's views at P; returns whether any view saw it.
bool blend_at(const Ctx& c, const Tile& t, std::size_t p, const Vec3& P, bool truth, float rgb[3]) {
  float col[64][3], w[64], pen[64];
  bool seen[64], keep[64];
  const int k = t.k;  // 1 <= k <= k1 <= 64
  const float* dist = &t.dist[p * t.k1];
  std::copy(dist, dist + k, pen);
  const float threshold = t.k1 > k ? dist[k] : 2 * dist[k - 1];
  buehler_weights(pen, k, threshold, kZeroDistance, w);
  int m = 0;
  for (int v = 0; v < k; ++v) {
    const ViewData& view = c.views[t.near[p * t.k1 + v]];
    seen[v] = keep[v] = false;
    if (!(w[v] > 0)) continue;
    const Vec3 pc = view.R_cam_world * P + view.t_cam_world;
    if (!(pc.z() > 0)) continue;
    const CameraModel& cam = view.camera;
    std::optional<Vec2> q;
    if (!view.distorted)
      q = Vec2(cam.fx * pc.x() / pc.z() + cam.cx, cam.fy * pc.y() / pc.z() + cam.cy);
    else
      q = cam.project(pc);
    if (!q) continue;
    // Truth: a view sees P where its depth map agrees (occluded otherwise).
    if (truth && bilinear_visible(view, *q, pc.z(), col[v])) {
      seen[v] = keep[v] = true;
    } else if (sample(view, q->x(), q->y(), col[v])) {
      seen[v] = true;
      keep[v] = !truth;
    }
    if (seen[v]) ++m;
  }
  if (m == 0) return false;
  if (truth) {
  } else if (m > 2 && !within_spread(col, seen, k)) {
    float med[3];
    for (int ch = 0; ch < 3; ++ch) {
      float vals[64];
      int nv = 0;
      for (int v = 0; v < k; ++v)
        if (seen[v]) vals[nv++] = col[v][ch];
      std::nth_element(vals, vals + nv / 2, vals + nv);
      med[ch] = vals[nv / 2];
    }
    for (int v = 0; v < k; ++v)
      if (seen[v])
        keep[v] = std::max({std::abs(col[v][0] - med[0]), std::abs(col[v][1] - med[1]), std::abs(col[v][2] - med[2])}) <=
                  kOcclusion;
  }
  ColourSum sum, all;
  for (int v = 0; v < k; ++v) {
    if (!seen[v]) continue;
    all.add(col[v], w[v]);
    if (keep[v]) sum.add(col[v], w[v]);
  }
  if (sum.write(rgb)) return true;
  if (truth) {
    // Disoccluded: none of the pixel's views sees P; the nearest one that does.
    for (int v : c.lf.nearest_views(t.px[p].st, static_cast<int>(c.views.size()))) {
      const ViewData& view = c.views[v];
      const std::optional<Vec2> q = view.project(P);
      if (q && bilinear_visible(view, *q, (view.R_cam_world * P + view.t_cam_world).z(), rgb)) return true;
    }
  }
  return all.write(rgb);
}

// Candidate depths, nearest first, uniform in inverse depth over the depth
// range (options, else the slab's) widened on each side by `widen` times its
// inverse span, so that surfaces at its ends (or somewhat past them: the
// range an input knows may be its markers' and scene bounds', not every
// surface's) lie inside it.
std::vector<double> candidate_depths(const LightField& lf, const RenderOptions& o, int steps, double widen) {
  std::vector<double> d = o.depth_range ? std::vector<double>{(*o.depth_range)[0], (*o.depth_range)[1]}
                                        : sweep_depths(lf.header(), 2);
  const double inv_span = 1 / d.front() - 1 / d.back();
  const double inv_near = 1 / d.front() + widen * inv_span;
  const double inv_far = std::max(1 / d.back() - widen * inv_span, 0.05 / d.back());
  d.clear();
  for (int j = 0; j < steps; ++j) d.push_back(1 / (inv_near + (inv_far - inv_near) * j / (steps - 1)));
  return d;
}

}  // namespace

void render_depth(const LightField& lf, const OutputRays& rays, const Rigid3& T_world_cam, double focal_depth,
                  const RenderOptions& o, NovelView& out) {
  const std::vector<ViewData>& views = lf.views();
  if (o.depth_from_truth)
    for (std::size_t i = 0; i < views.size(); ++i)
      if (!views[i].depth)
        throw InputError(lf.slab().path().string() + ": --depth-from truth: view " + lf.header().views[i].name +
                         " has no depth block; simulate the dataset with `aov: true` and build the slab again, or use "
                         "--depth-from sweep");
  const formats::SlabPlanes& planes = lf.planes();
  Ctx c{lf, rays, views, focal_depth, (rays.origin() - planes.origin).dot(planes.normal), planes.normal, {}};
  for (const ViewData& v : views) c.cam_origin.push_back(v.R_cam_world * rays.origin() + v.t_cam_world);
  // The truth march goes well past the range (the depth maps know better).
  const std::vector<double> depths = o.depth_from_truth ? candidate_depths(lf, o, kTruthSteps, kTruthWiden)
                                                        : candidate_depths(lf, o, kSweepSteps, kWiden);
  const double step_inv = kAgree * (1 / depths[0] - 1 / depths[1]);
  const ViewIndex index(lf);
  const Mat3 R_cam_world = T_world_cam.linear().transpose();
  const int W = out.width, H = out.height;
  out.depth.assign(std::size_t(W) * H, 0.f);
  parallel_tiles(W, H, o.threads, [&](int ix0, int iy0, int ix1, int iy1) {
    Tile t;
    const int halo = o.depth_from_truth ? 0 : kNodeHalo * kFine;
    t.x0 = std::max(0, ix0 - halo), t.y0 = std::max(0, iy0 - halo);
    t.x1 = std::min(W, ix1 + halo), t.y1 = std::min(H, iy1 + halo);
    t.w = t.x1 - t.x0, t.h = t.y1 - t.y0;
    t.px.reserve(std::size_t(t.w) * t.h);
    for (int y = t.y0; y < t.y1; ++y)
      for (int x = t.x0; x < t.x1; ++x) t.px.push_back(pixel_ray(lf, rays, x, y, focal_depth));
    select_views(c, index, o.k, t);
    std::vector<double> node;
    const Nodes g = nodes_of(t);
    if (!o.depth_from_truth) {
      std::vector<float> cost;
      const std::vector<char> use = select_planes(c, t, depths);
      sweep_cost(c, t, g, depths, use, cost);
      node = node_depths(g, depths, use, cost);
    }
    for (int y = iy0; y < iy1; ++y)
      for (int x = ix0; x < ix1; ++x) {
        const std::size_t i = std::size_t(y) * W + x;
        const std::size_t p = std::size_t(y - t.y0) * t.w + (x - t.x0);
        const PixelRay& r = t.px[p];
        float* rgb = &out.rgb[i * 3];
        if (!r.has_ray) continue;
        if (!r.crosses) {
          fill_uncrossed(lf, rays, r.dir, focal_depth, rgb);
          continue;
        }
        double d = o.depth_from_truth ? truth_depth(c, t, p, depths)
                                      : pixel_depth(c, t, g, node, x - t.x0, y - t.y0, step_inv);
        if (!(d > 0)) d = focal_depth;
        Vec3 P;
        if (point_at(c, r, d, &P) && blend_at(c, t, p, P, o.depth_from_truth, rgb)) {
          out.coverage[i] = 255;
          out.depth[i] = static_cast<float>((R_cam_world * (P - rays.origin())).z());
        } else {
          fill_from_nearest(lf, r.st, r.point, rgb);
        }
      }
  }, kDepthTile);
}

}  // namespace lfsim::lightfield::detail
