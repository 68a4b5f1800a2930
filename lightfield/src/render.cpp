// Novel views: ray generation, the per-pixel methods and the fill of
// uncovered pixels (render.h).
#include "lfsim/lightfield/render.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "lfsim/core/error.h"
#include "render_linear.h"
#include "render_methods.h"
#include "render_simd.h"

namespace lfsim::lightfield {

namespace {

struct MethodName {
  Method m;
  const char* name;
};
constexpr MethodName kMethods[] = {{Method::kNearest, "nearest"},   {Method::kNearestKdtree, "nearest-kdtree"},
                                   {Method::kQuadrilinear, "quadrilinear"}, {Method::kBlend, "blend"},
                                   {Method::kDepth, "depth"},       {Method::kRefocus, "refocus"}};

}  // namespace

const char* method_name(Method m) {
  for (const MethodName& k : kMethods)
    if (k.m == m) return k.name;
  return "?";
}

std::optional<Method> method_from_name(const std::string& name) {
  for (const MethodName& k : kMethods)
    if (name == k.name) return k.m;
  return std::nullopt;
}

Method parse_method(const std::string& name, const std::string& what) {
  if (const std::optional<Method> m = method_from_name(name)) return *m;
  std::string names;
  for (const Method x : all_methods()) names += std::string(names.empty() ? "" : ", ") + method_name(x);
  throw InputError(what + " " + name + ": expected one of " + names);
}

const char* simd_target() { return detail::simd_target_name(); }

const std::vector<Method>& all_methods() {
  static const std::vector<Method> all = [] {
    std::vector<Method> v;
    for (const MethodName& k : kMethods) v.push_back(k.m);
    return v;
  }();
  return all;
}

namespace detail {

OutputRays::OutputRays(const CameraModel& camera, const Rigid3& T_world_cam)
    : camera_(camera), R_(T_world_cam.linear()), origin_(T_world_cam.translation()), distorted_(camera.has_distortion()) {
  camera_.Check();
  if (!distorted_) return;
  const double r = camera_.valid_radius();
  valid_r2_ = std::isinf(r) ? std::numeric_limits<double>::infinity() : r * r;
  nodes_x_ = (camera_.width - 1) / kStep + 2;
  nodes_y_ = (camera_.height - 1) / kStep + 2;
  nodes_.resize(std::size_t(nodes_x_) * nodes_y_);
  const Vec2 nan(std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::quiet_NaN());
  tbb::parallel_for(0, nodes_y_, [&](int j) {
    for (int i = 0; i < nodes_x_; ++i) {
      const std::optional<Vec2> xy = camera_.unproject_normalized(Vec2(i * kStep, j * kStep));
      nodes_[std::size_t(j) * nodes_x_ + i] = xy ? *xy : nan;
    }
  });
}

bool OutputRays::undistort(int x, int y, Vec2* xy) const {
  // Start: the bilinear interpolation of the surrounding nodes; then Newton
  // on distort(xy) = target, which from so close converges in two or three
  // steps. Anything unusual (a node without preimage, no convergence, beyond
  // the valid radius) takes the full search of CameraModel::undistort.
  const int i = x / kStep, j = y / kStep;
  const double ax = double(x - i * kStep) / kStep, ay = double(y - j * kStep) / kStep;
  const Vec2& n00 = nodes_[std::size_t(j) * nodes_x_ + i];
  const Vec2& n01 = nodes_[std::size_t(j) * nodes_x_ + i + 1];
  const Vec2& n10 = nodes_[std::size_t(j + 1) * nodes_x_ + i];
  const Vec2& n11 = nodes_[std::size_t(j + 1) * nodes_x_ + i + 1];
  const Vec2 target((x - camera_.cx) / camera_.fx, (y - camera_.cy) / camera_.fy);
  if (n00.allFinite() && n01.allFinite() && n10.allFinite() && n11.allFinite()) {
    Vec2 p = (1 - ay) * ((1 - ax) * n00 + ax * n01) + ay * ((1 - ax) * n10 + ax * n11);
    for (int it = 0; it < 6; ++it) {
      Mat2 J;
      const Vec2 e = camera_.distort(p, &J) - target;
      if (std::abs(e.x() * camera_.fx) < 1e-10 && std::abs(e.y() * camera_.fy) < 1e-10) {
        if (!(p.squaredNorm() <= valid_r2_)) break;
        *xy = p;
        return true;
      }
      p -= J.partialPivLu().solve(e);
    }
  }
  const std::optional<Vec2> u = camera_.undistort(target);
  if (!u) return false;
  *xy = *u;
  return true;
}

bool OutputRays::ray(int x, int y, Vec3* direction) const {
  Vec3 d;
  if (!distorted_) {
    d = Vec3((x - camera_.cx) / camera_.fx, (y - camera_.cy) / camera_.fy, 1.0);
  } else {
    Vec2 xy;
    if (!undistort(x, y, &xy)) return false;
    d = Vec3(xy.x(), xy.y(), 1.0);
  }
  *direction = R_ * d;
  return true;
}

bool fill_from_nearest(const LightField& lf, const Vec2& st, const Vec3& point, float rgb[3]) {
  // The views in order of distance on the camera plane; the first one that
  // sees the point with data, else the nearest view's closest pixel.
  const std::vector<ViewData>& views = lf.views();
  const std::vector<int> order = lf.nearest_views(st, static_cast<int>(views.size()));
  std::vector<std::optional<Vec2>> qs(order.size());  // each view projects the point once
  for (std::size_t k = 0; k < order.size(); ++k) {
    qs[k] = views[order[k]].project(point);
    if (qs[k] && views[order[k]].bilinear(*qs[k], rgb)) return true;
  }
  for (std::size_t k = 0; k < order.size(); ++k) {
    const std::optional<Vec2>& q = qs[k];
    if (q && lf.nearest_data(order[k], *q, rgb)) return true;
  }
  rgb[0] = rgb[1] = rgb[2] = 0;
  return false;
}

void fill_uncrossed(const LightField& lf, const Vec3& origin, const Vec3& dir, double depth, float rgb[3]) {
  const formats::SlabPlanes& p = lf.planes();
  fill_from_nearest(lf, Vec2((origin - p.origin).dot(p.s_axis), (origin - p.origin).dot(p.t_axis)), origin + dir * depth, rgb);
}

}  // namespace detail

namespace {

using detail::OutputRays;

// One pixel of nearest or quadrilinear; returns whether captured rays cover it.
// fill = false leaves rgb unset where the ray is not covered (single-ray
// callers that replace it).
template <bool kNearest>
bool shade(const LightField& lf, const Vec3& origin, const Vec3& dir, double depth, float rgb[3], bool fill = true) {
  Vec2 st;
  Vec3 point;
  if (!lf.cross(origin, dir, depth, &st, &point)) {
    // Parallel to the planes or looking away from the focal plane: no
    // captured ray is near; the nearest view in the ray's direction.
    if (fill) detail::fill_uncrossed(lf, origin, dir, depth, rgb);
    return false;
  }
  const std::vector<ViewData>& views = lf.views();
  if constexpr (kNearest) {
    const int v = lf.nearest_view(st);
    const std::optional<Vec2> q = views[v].project(point);
    if (q && views[v].nearest(*q, rgb)) return true;
    if (fill) detail::fill_from_nearest(lf, st, point, rgb);
    return false;
  } else {
    const CameraWeights w = lf.interpolation_weights(st);
    float acc[3] = {0, 0, 0}, wsum = 0;
    for (int k = 0; k < w.count; ++k) {
      if (w.weight[k] <= 0) continue;
      const ViewData& view = views[w.view[k]];
      const std::optional<Vec2> q = view.project(point);
      float c[3];
      if (!q || !view.bilinear(*q, c)) continue;
      acc[0] += w.weight[k] * c[0];
      acc[1] += w.weight[k] * c[1];
      acc[2] += w.weight[k] * c[2];
      wsum += w.weight[k];
    }
    if (wsum > 0) {
      for (int c = 0; c < 3; ++c) rgb[c] = acc[c] / wsum;
      return w.inside;
    }
    if (fill) detail::fill_from_nearest(lf, st, point, rgb);
    return false;
  }
}


// A pinhole output camera makes everything linear in the homogeneous pixel
// p = (x, y, 1): the ray d = B p (B = R K^-1), w = n . d, the camera-plane
// crossing st = (A_s p, A_t p) / w, and for every undistorted view the
// projection of the focal-plane point, q ~ H_i p with
// H_i = K_i (R_i o + t_i) n^T B + (D - h) K_i R_i B (h: the origin's height
// above the camera plane, D: the focal depth); the third component of H_i p
// is w times the point's depth in view i. Distorted views project the point
// P = o + (D - h) / w * B p through their full model.
class PinholeKernel {
 public:
  PinholeKernel(const LightField& lf, const CameraModel& cam, const Rigid3& T, double depth) : lf_(lf) {
    // The linear forms (render_linear.h, shared with blend and depth).
    const detail::LinearCamera lin(lf, cam, T);
    B_ = lin.B;
    o_ = lin.o;
    h_ = lin.h;
    Dh_ = depth - h_;
    aw_ = lin.aw;
    as_ = lin.as;
    at_ = lin.at;
    for (const ViewData& v : lf.views()) H_.push_back(lin.homography(v, depth));
    if (const auto& g = lf.header().grid; g && g->rows >= 2 && g->columns >= 2) grid_ = &*g;
  }

  // Inside a grid of at least 2x2 views: the four corner views of the cell
  // and their bilinear weights (as LightField::interpolation_weights gives
  // them, without the general case's clamping); false otherwise.
  bool grid_weights(const Vec2& st, int view[4], float weight[4]) const {
    if (!grid_) return false;
    const std::vector<double>& gs = grid_->s;
    const std::vector<double>& gt = grid_->t;
    if (!(st.x() >= gs.front() && st.x() <= gs.back() && st.y() >= gt.front() && st.y() <= gt.back())) return false;
    int c = 0, r = 0;
    while (c + 2 < static_cast<int>(gs.size()) && st.x() >= gs[c + 1]) ++c;
    while (r + 2 < static_cast<int>(gt.size()) && st.y() >= gt[r + 1]) ++r;
    const double as = (st.x() - gs[c]) / (gs[c + 1] - gs[c]), at = (st.y() - gt[r]) / (gt[r + 1] - gt[r]);
    const int n = grid_->columns;
    view[0] = grid_->index[r * n + c];
    view[1] = grid_->index[r * n + c + 1];
    view[2] = grid_->index[(r + 1) * n + c];
    view[3] = grid_->index[(r + 1) * n + c + 1];
    if (view[0] < 0 || view[1] < 0 || view[2] < 0 || view[3] < 0) return false;  // a hole: the triangulation
    weight[0] = static_cast<float>((1 - as) * (1 - at));
    weight[1] = static_cast<float>(as * (1 - at));
    weight[2] = static_cast<float>((1 - as) * at);
    weight[3] = static_cast<float>(as * at);
    return true;
  }

  // false: the ray misses the focal plane or runs parallel to the planes.
  // In the row kernels' order of operations (a + b x along the row, times
  // 1 / w), so that the SIMD nearest kernel can equal this path bit for bit.
  bool cross(double x, double y, Vec2* st, double* w) const {
    *w = (aw_.y() * y + aw_.z()) + aw_.x() * x;
    if (!(*w * Dh_ > 0)) return false;
    const double iw = 1 / *w;
    *st = Vec2(((as_.y() * y + as_.z()) + as_.x() * x) * iw, ((at_.y() * y + at_.z()) + at_.x() * x) * iw);
    return true;
  }
  // Row y's linear forms (render_simd.h).
  detail::QuadRow row_forms(int y, int width) const {
    detail::QuadRow row;
    row.y = y;
    row.width = width;
    row.w0 = aw_.y() * y + aw_.z();
    row.s0 = as_.y() * y + as_.z();
    row.t0 = at_.y() * y + at_.z();
    row.wx = aw_.x();
    row.sx = as_.x();
    row.tx = at_.x();
    row.Dh = Dh_;
    row.grid = grid_;
    row.views = &lf_.views();
    row.H = &H_;
    return row;
  }

  // Nearest on the grid for a row (the SIMD kernel, render_simd.h): served[x]
  // = 1 where it wrote rgb, 0 for the per-pixel paths; returns how many it served.
  int nearest_row(int y, int width, float* rgb, std::uint8_t* served) const {
    if (!grid_) {
      std::fill(served, served + width, 0);
      return 0;
    }
    detail::nearest_row_simd(row_forms(y, width), rgb, served);
    int n = 0;
    for (int x = 0; x < width; ++x) {
      if (served[x] != detail::kRowServed) served[x] = 0;
      n += served[x];
    }
    return n;
  }

  // Quadrilinear over one row of output pixels, for the pixels whose ray
  // crosses the camera plane inside the grid and whose four views are
  // undistorted: rgb written and served[x] = 1; the others (served[x] = 0)
  // are left to the per-pixel paths. With simd, the vectorised kernel takes
  // the runs of pixels that share a cell (render_simd.h) and the scalar one
  // below the rest; both decide and compute alike, bit for bit. Returns how
  // many pixels the vectorised kernel served.
  int quadrilinear_row(int y, int width, float* rgb, std::uint8_t* served, bool simd) const {
    if (!grid_) {
      std::fill(served, served + width, 0);
      return 0;
    }
    const detail::QuadRow row = row_forms(y, width);
    int simd_served = 0;
    if (simd) {
      detail::quadrilinear_row_simd(row, rgb, served);
      simd_served = static_cast<int>(std::count(served, served + width, detail::kRowServed));
    } else {
      std::fill(served, served + width, detail::kRowScalar);
    }
    quadrilinear_row_scalar(row, rgb, served);
    return simd_served;
  }

  // The scalar row kernel for the pixels marked kRowScalar. Along a row
  // every linear form is evaluated as a + b x, and the cell's four views are
  // set up once per run of pixels in the same cell.
  void quadrilinear_row_scalar(const detail::QuadRow& row, float* rgb, std::uint8_t* served) const {
    const std::vector<double>& gs = grid_->s;
    const std::vector<double>& gt = grid_->t;
    const int ncol = grid_->columns;
    detail::RowTap taps[4];
    int cell = -1, c = 0, r = 0;
    bool cell_ok = false;
    const auto& lut = srgb_decode_table();
    for (int x = 0; x < row.width; ++x) {
      if (served[x] != detail::kRowScalar) continue;
      served[x] = detail::kRowNotServed;
      const double w = row.w0 + row.wx * x;
      if (!(w * Dh_ > 0)) continue;
      const double iw = 1 / w;
      const double st_s = (row.s0 + row.sx * x) * iw, st_t = (row.t0 + row.tx * x) * iw;
      if (!(st_s >= gs.front() && st_s <= gs.back() && st_t >= gt.front() && st_t <= gt.back())) continue;
      while (c > 0 && st_s < gs[c]) --c;
      while (c + 2 < static_cast<int>(gs.size()) && st_s >= gs[c + 1]) ++c;
      while (r > 0 && st_t < gt[r]) --r;
      while (r + 2 < static_cast<int>(gt.size()) && st_t >= gt[r + 1]) ++r;
      if (r * ncol + c != cell) {
        cell = r * ncol + c;
        cell_ok = detail::cell_taps(row, r, c, taps);
      }
      if (!cell_ok) continue;
      // The cell's fractions through the reciprocal of its size, as the SIMD kernel does.
      const float as = static_cast<float>((st_s - gs[c]) * (1 / (gs[c + 1] - gs[c])));
      const float at = static_cast<float>((st_t - gt[r]) * (1 / (gt[r + 1] - gt[r])));
      const float wk[4] = {(1 - as) * (1 - at), as * (1 - at), (1 - as) * at, as * at};
      float acc0 = 0, acc1 = 0, acc2 = 0, wsum = 0;
      bool general = false;
      for (int k = 0; k < 4; ++k) {
        if (wk[k] <= 0) continue;
        const detail::RowTap& tp = taps[k];
        const double hz = tp.z0 + tp.zx * x;
        if (!(hz * w > 0)) continue;
        const double ih = 1 / hz;
        const double qx = (tp.x0 + tp.xx * x) * ih, qy = (tp.y0 + tp.yx * x) * ih;
        if (!(qx >= 0 && qy >= 0 && qx < tp.W - 1 && qy < tp.H - 1)) {
          general = true;  // near or beyond the image border: the general lookup
          break;
        }
        const int ix = static_cast<int>(qx), iy = static_cast<int>(qy);
        const std::uint8_t* p0 = tp.rgba + (static_cast<std::size_t>(iy) * tp.W + ix) * 4;
        const std::uint8_t* p1 = p0 + static_cast<std::size_t>(tp.W) * 4;
        if ((p0[3] & p0[7] & p1[3] & p1[7]) != 255) {
          general = true;
          break;
        }
        const float ax = static_cast<float>(qx - ix), ay = static_cast<float>(qy - iy);
        const float b00 = wk[k] * (1 - ax) * (1 - ay), b01 = wk[k] * ax * (1 - ay), b10 = wk[k] * (1 - ax) * ay,
                    b11 = wk[k] * ax * ay;
        acc0 += b00 * lut[p0[0]] + b01 * lut[p0[4]] + b10 * lut[p1[0]] + b11 * lut[p1[4]];
        acc1 += b00 * lut[p0[1]] + b01 * lut[p0[5]] + b10 * lut[p1[1]] + b11 * lut[p1[5]];
        acc2 += b00 * lut[p0[2]] + b01 * lut[p0[6]] + b10 * lut[p1[2]] + b11 * lut[p1[6]];
        wsum += wk[k];
      }
      if (general || !(wsum > 0)) continue;
      const float inv = 1 / wsum;
      rgb[3 * x] = acc0 * inv;
      rgb[3 * x + 1] = acc1 * inv;
      rgb[3 * x + 2] = acc2 * inv;
      served[x] = detail::kRowServed;
    }
  }

  // The focal-plane point's pixel in view i; false behind it or beyond its valid radius.
  bool project(int i, double x, double y, double w, Vec2* q) const {
    const ViewData& v = lf_.views()[i];
    if (v.distorted) {
      const Vec3 P = o_ + Dh_ / w * (B_ * Vec3(x, y, 1));
      const std::optional<Vec2> r = v.project(P);
      if (!r) return false;
      *q = *r;
      return true;
    }
    const Mat3& H = H_[i];
    const double hz = H(2, 0) * x + H(2, 1) * y + H(2, 2);
    if (!(hz * w > 0)) return false;
    *q = Vec2(H(0, 0) * x + H(0, 1) * y + H(0, 2), H(1, 0) * x + H(1, 1) * y + H(1, 2)) / hz;
    return true;
  }

 private:
  const LightField& lf_;
  Mat3 B_;
  Vec3 o_, aw_, as_, at_;
  double h_ = 0, Dh_ = 0;
  std::vector<Mat3> H_;
  const formats::SlabGrid* grid_ = nullptr;
};

// What the linear fast path made of a pixel.
enum class Shaded { kMiss, kFilled, kCovered };  // miss: the general path decides

template <bool kNearest>
Shaded shade_pinhole(const LightField& lf, const PinholeKernel& k, int x, int y, float rgb[3]) {
  Vec2 st;
  double w;
  if (!k.cross(x, y, &st, &w)) return Shaded::kMiss;
  const std::vector<ViewData>& views = lf.views();
  Vec2 q;
  if constexpr (kNearest) {
    // On a grid the nearest view is the cell's corner of largest bilinear
    // weight (the cell's quadrant that holds the point).
    int gv[4];
    float gw[4];
    int v;
    if (k.grid_weights(st, gv, gw)) {
      v = gv[0];
      float best = gw[0];
      for (int i = 1; i < 4; ++i)
        if (gw[i] > best) best = gw[i], v = gv[i];
    } else {
      v = lf.nearest_view(st);
    }
    if (k.project(v, x, y, w, &q) && views[v].nearest(q, rgb)) return Shaded::kCovered;
    return Shaded::kMiss;
  } else {
    CameraWeights cw;
    if (k.grid_weights(st, cw.view.data(), cw.weight.data()))
      cw.count = 4;
    else
      cw = lf.interpolation_weights(st);
    float acc[3] = {0, 0, 0}, wsum = 0;
    for (int i = 0; i < cw.count; ++i) {
      if (cw.weight[i] <= 0) continue;
      float c[3];
      if (!k.project(cw.view[i], x, y, w, &q) || !views[cw.view[i]].bilinear(q, c)) continue;
      acc[0] += cw.weight[i] * c[0];
      acc[1] += cw.weight[i] * c[1];
      acc[2] += cw.weight[i] * c[2];
      wsum += cw.weight[i];
    }
    if (!(wsum > 0)) return Shaded::kMiss;  // the general path fills it from the nearest data
    for (int c = 0; c < 3; ++c) rgb[c] = acc[c] / wsum;
    // Outside the views' hull the weights were clamped to it: filled, not covered.
    return cw.inside ? Shaded::kCovered : Shaded::kFilled;
  }
}

}  // namespace

bool detail::shade_ray(const LightField& lf, bool nearest, const Vec3& origin, const Vec3& dir, double depth,
                       float rgb[3], bool fill) {
  return nearest ? shade<true>(lf, origin, dir, depth, rgb, fill) : shade<false>(lf, origin, dir, depth, rgb, fill);
}

NovelView render_view(const LightField& lf, const CameraModel& camera, const Rigid3& T_world_cam,
                      const RenderOptions& o) {
  const OutputRays rays(camera, T_world_cam);
  const double depth = o.focal_depth.value_or(lf.planes().focal_depth);
  if (!(depth > 0) || !std::isfinite(depth))
    throw InputError("--focal-depth " + std::to_string(depth) + ": expected a positive depth in metres");
  NovelView out;
  out.width = camera.width;
  out.height = camera.height;
  const std::size_t npix = std::size_t(camera.width) * camera.height;
  out.rgb.assign(npix * 3, 0.f);
  out.coverage.assign(npix, 0);

  switch (o.method) {
    case Method::kNearest:
    case Method::kQuadrilinear: {
      const bool nearest = o.method == Method::kNearest;
      const Vec3 origin = T_world_cam.translation();
      std::optional<PinholeKernel> kernel;
      if (!camera.has_distortion()) kernel.emplace(lf, camera, T_world_cam, depth);
      std::atomic<std::uint64_t> simd_served{0};
      auto body = [&](const tbb::blocked_range<int>& rows) {
        std::vector<std::uint8_t> served(camera.width, 0);
        std::uint64_t by_simd = 0;
        for (int y = rows.begin(); y < rows.end(); ++y) {
          const std::size_t row = std::size_t(y) * camera.width;
          if (kernel && !nearest) by_simd += kernel->quadrilinear_row(y, camera.width, &out.rgb[row * 3], served.data(), o.simd);
          if (kernel && nearest && o.simd) by_simd += kernel->nearest_row(y, camera.width, &out.rgb[row * 3], served.data());
          for (int x = 0; x < camera.width; ++x) {
            const std::size_t i = row + x;
            if (served[x]) {
              out.coverage[i] = 255;
              continue;
            }
            float* rgb = &out.rgb[i * 3];
            // The linear fast path serves the covered pixels of a pinhole
            // output camera; everything else takes the general path.
            const Shaded fast = !kernel ? Shaded::kMiss
                                : nearest ? shade_pinhole<true>(lf, *kernel, x, y, rgb)
                                          : shade_pinhole<false>(lf, *kernel, x, y, rgb);
            if (fast != Shaded::kMiss) {
              out.coverage[i] = fast == Shaded::kCovered ? 255 : 0;
              continue;
            }
            Vec3 dir;
            if (!rays.ray(x, y, &dir)) continue;  // no preimage: black, uncovered
            const bool covered = nearest ? shade<true>(lf, origin, dir, depth, rgb) : shade<false>(lf, origin, dir, depth, rgb);
            out.coverage[i] = covered ? 255 : 0;
          }
        }
        simd_served += by_simd;
      };
      tbb::task_arena arena(o.threads > 0 ? o.threads : tbb::task_arena::automatic);
      arena.execute([&] { tbb::parallel_for(tbb::blocked_range<int>(0, camera.height, 8), body); });
      out.simd_pixels = simd_served;
      break;
    }
    default:
      detail::render_other(lf, rays, T_world_cam, depth, o, out);
      break;
  }
  out.uncovered = static_cast<std::uint64_t>(std::count(out.coverage.begin(), out.coverage.end(), 0));
  return out;
}

}  // namespace lfsim::lightfield
