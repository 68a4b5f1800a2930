// An opened light slab: views, pixel lookups and the camera-plane index
// (lightfield.h).
#include "lfsim/lightfield/lightfield.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <opencv2/imgproc.hpp>

#include "lfsim/core/error.h"
#include "lfsim/render/image_io.h"

namespace lfsim::lightfield {

const std::array<float, 256>& srgb_decode_table() {
  static const std::array<float, 256> table = [] {
    std::array<float, 256> t{};
    for (int i = 0; i < 256; ++i) t[i] = static_cast<float>(render::srgb_to_linear(i / 255.0));
    return t;
  }();
  return table;
}

std::uint8_t srgb_encode(float linear) {
  const double c = render::linear_to_srgb(std::clamp(static_cast<double>(linear), 0.0, 1.0));
  return static_cast<std::uint8_t>(std::lround(std::clamp(c, 0.0, 1.0) * 255.0));
}

std::optional<Vec2> ViewData::project(const Vec3& world) const {
  const Vec3 p = R_cam_world * world + t_cam_world;
  if (!(p.z() > 0)) return std::nullopt;
  if (!distorted) return Vec2(camera.fx * p.x() / p.z() + camera.cx, camera.fy * p.y() / p.z() + camera.cy);
  return camera.project(p);
}

bool ViewData::bilinear_general(double qx, double qy, float rgb[3]) const {
  const Vec2 q(qx, qy);
  const int w = camera.width, h = camera.height;
  if (!(q.x() > -1 && q.y() > -1 && q.x() < w && q.y() < h)) return false;
  const double fx = std::floor(q.x()), fy = std::floor(q.y());
  const int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
  const float ax = static_cast<float>(q.x() - fx), ay = static_cast<float>(q.y() - fy);
  const auto& lut = srgb_decode_table();
  float acc[3] = {0, 0, 0}, wsum = 0;
  const float wx[2] = {1 - ax, ax}, wy[2] = {1 - ay, ay};
  for (int dy = 0; dy < 2; ++dy) {
    const int y = y0 + dy;
    if (y < 0 || y >= h || wy[dy] == 0) continue;
    for (int dx = 0; dx < 2; ++dx) {
      const int x = x0 + dx;
      if (x < 0 || x >= w || wx[dx] == 0) continue;
      const std::uint8_t* p = rgba + (static_cast<std::size_t>(y) * w + x) * 4;
      if (p[3] == 0) continue;
      const float wt = wx[dx] * wy[dy];
      acc[0] += wt * lut[p[0]];
      acc[1] += wt * lut[p[1]];
      acc[2] += wt * lut[p[2]];
      wsum += wt;
    }
  }
  if (!(wsum > 0)) return false;
  const float inv = 1 / wsum;
  rgb[0] = acc[0] * inv;
  rgb[1] = acc[1] * inv;
  rgb[2] = acc[2] * inv;
  return true;
}

bool ViewData::nearest(const Vec2& q, float rgb[3]) const {
  const double rx = std::floor(q.x() + 0.5), ry = std::floor(q.y() + 0.5);
  if (!(rx >= 0 && ry >= 0 && rx < camera.width && ry < camera.height)) return false;
  const std::uint8_t* p = rgba + (static_cast<std::size_t>(ry) * camera.width + static_cast<std::size_t>(rx)) * 4;
  if (p[3] == 0) return false;
  const auto& lut = srgb_decode_table();
  rgb[0] = lut[p[0]];
  rgb[1] = lut[p[1]];
  rgb[2] = lut[p[2]];
  return true;
}

ViewData view_data(const formats::SlabView& sv, const std::uint8_t* rgba, const float* depth) {
  ViewData v;
  v.camera = sv.camera;
  v.distorted = sv.camera.has_distortion();
  const Rigid3 T_cam_world = sv.T_world_cam.inverse();
  v.R_cam_world = T_cam_world.linear();
  v.t_cam_world = T_cam_world.translation();
  v.centre = sv.T_world_cam.translation();
  v.st = sv.st;
  v.rgba = rgba;
  v.depth = depth;
  return v;
}

LightField::LightField(std::shared_ptr<const formats::MappedSlab> slab) : slab_(std::move(slab)) {
  const formats::SlabHeader& h = slab_->header();
  views_.reserve(h.views.size());
  for (std::size_t i = 0; i < h.views.size(); ++i) views_.push_back(view_data(h.views[i], slab_->pixels(i), slab_->depth(i)));
  lazy_->nearest_once = std::make_unique<std::once_flag[]>(views_.size());
  lazy_->nearest_pixel.resize(views_.size());
  build_index();
}

bool LightField::nearest_data(int v, const Vec2& q, float rgb[3]) const {
  const ViewData& view = views_[v];
  const int w = view.camera.width, h = view.camera.height;
  const int x = static_cast<int>(std::clamp(std::floor(q.x() + 0.5), 0.0, w - 1.0));
  const int y = static_cast<int>(std::clamp(std::floor(q.y() + 0.5), 0.0, h - 1.0));
  std::size_t i = std::size_t(y) * w + x;
  if (view.rgba[i * 4 + 3] == 0) {
    std::call_once(lazy_->nearest_once[v], [&] {
      // distanceTransform measures to the zero pixels: the unmasked ones.
      cv::Mat masked(h, w, CV_8U), distance, labels;
      for (std::size_t k = 0; k < std::size_t(w) * h; ++k) masked.data[k] = view.rgba[k * 4 + 3] == 0 ? 255 : 0;
      if (cv::countNonZero(masked) == w * h) return;  // no data at all: the map stays empty
      cv::distanceTransform(masked, distance, labels, cv::DIST_L2, cv::DIST_MASK_5, cv::DIST_LABEL_PIXEL);
      std::vector<std::int32_t> pixel_of_label(std::size_t(w) * h + 1, -1);
      for (int k = 0; k < w * h; ++k)
        if (masked.data[k] == 0) pixel_of_label[labels.at<int>(k)] = k;
      std::vector<std::int32_t>& map = lazy_->nearest_pixel[v];
      map.resize(std::size_t(w) * h);
      for (int k = 0; k < w * h; ++k) map[k] = pixel_of_label[labels.at<int>(k)];
    });
    const std::vector<std::int32_t>& map = lazy_->nearest_pixel[v];
    if (map.empty() || map[i] < 0) return false;
    i = static_cast<std::size_t>(map[i]);
  }
  const auto& lut = srgb_decode_table();
  for (int c = 0; c < 3; ++c) rgb[c] = lut[view.rgba[i * 4 + c]];
  return true;
}

LightField LightField::open(const std::filesystem::path& slab) { return LightField(formats::MappedSlab::open(slab)); }

bool LightField::cross(const Vec3& o, const Vec3& d, double depth, Vec2* st, Vec3* point) const {
  const formats::SlabPlanes& p = planes();
  const double dn = d.dot(p.normal);
  if (!(std::abs(dn) > 1e-12)) return false;
  const double h = (o - p.origin).dot(p.normal);  // the origin's height above the camera plane
  const double lambda_st = -h / dn;
  const Vec3 x_st = o + lambda_st * d - p.origin;
  *st = Vec2(x_st.dot(p.s_axis), x_st.dot(p.t_axis));
  const double lambda_uv = (depth - h) / dn;
  if (!(lambda_uv > 0)) return false;
  *point = o + lambda_uv * d;
  return true;
}

namespace {

// Barycentric coordinates of p in triangle (a, b, c).
Eigen::Vector3d barycentric(const Vec2& p, const Vec2& a, const Vec2& b, const Vec2& c) {
  const Vec2 v0 = b - a, v1 = c - a, v2 = p - a;
  const double den = v0.x() * v1.y() - v1.x() * v0.y();
  const double l1 = (v2.x() * v1.y() - v1.x() * v2.y()) / den;
  const double l2 = (v0.x() * v2.y() - v2.x() * v0.y()) / den;
  return {1 - l1 - l2, l1, l2};
}

}  // namespace

void LightField::build_index() {
  const int n = static_cast<int>(views_.size());
  Vec2 lo = views_[0].st, hi = views_[0].st;
  for (const ViewData& v : views_) {
    lo = lo.cwiseMin(v.st);
    hi = hi.cwiseMax(v.st);
  }
  const Vec2 span = (hi - lo).cwiseMax(1e-9);
  const double pad = 1e-6 * std::max(span.x(), span.y());
  lo_ = lo - Vec2(pad, pad);
  const Vec2 size = span + Vec2(2 * pad, 2 * pad);
  const int cells = std::clamp(static_cast<int>(std::ceil(2 * std::sqrt(double(n)))), 1, 64);
  nx_ = size.x() >= size.y() ? cells : std::max(1, static_cast<int>(cells * size.x() / size.y()));
  ny_ = size.y() >= size.x() ? cells : std::max(1, static_cast<int>(cells * size.y() / size.x()));
  cell_ = Vec2(size.x() / nx_, size.y() / ny_);

  // Delaunay triangulation (not needed on a grid, but cheap and used when a
  // grid lookup falls outside). Vertices map back to views by position.
  // A grid with holes interpolates bilinearly where a cell has its four
  // views and through the triangulation elsewhere.
  const auto& grid = header().grid;
  const bool holes = grid && std::find(grid->index.begin(), grid->index.end(), -1) != grid->index.end();
  if (n >= 3 && (!grid || holes)) {
    // The points triangulated: the views' st, or on a grid with holes their
    // lattice coordinates (column, row) with a small fixed perturbation. A
    // lattice is full of co-circular quadruples, whose Delaunay diagonal
    // would otherwise follow the noise of calibrated positions (two builds
    // of one capture from calibrated and exact poses interpolated between
    // different views); the lattice's integer coordinates make the choice
    // canonical. Weights are still barycentric in the views' true st.
    std::vector<Vec2> at;
    for (const ViewData& v : views_) at.push_back(v.st);
    Vec2 alo = lo_, asize = size;
    if (grid) {
      for (int k = 0; k < static_cast<int>(grid->index.size()); ++k) {
        const int v = grid->index[k];
        if (v < 0) continue;
        const int r = k / grid->columns, c = k % grid->columns;
        at[v] = Vec2(c + 1e-3 * ((7 * c + 13 * r) % 11) / 11.0, r + 1e-3 * ((11 * c + 3 * r) % 13) / 13.0);
      }
      alo = Vec2(0, 0);
      asize = Vec2(grid->columns, grid->rows);
    }
    // Subdiv2D takes an integer rectangle: triangulate in a scaled frame
    // (the points' box mapped to [1000, 2000]^2 inside [0, 3000]^2).
    const double scale = 1000 / std::max(asize.x(), asize.y());
    auto to_sub = [&](const Vec2& x) {
      return cv::Point2f(static_cast<float>(1000 + (x.x() - alo.x()) * scale), static_cast<float>(1000 + (x.y() - alo.y()) * scale));
    };
    cv::Subdiv2D sub(cv::Rect(0, 0, 3000, 3000));
    for (const Vec2& p : at) sub.insert(to_sub(p));
    std::vector<cv::Vec6f> tris;
    sub.getTriangleList(tris);
    auto view_at = [&](float x, float y) {
      int best = -1;
      double bd = std::numeric_limits<double>::infinity();
      for (int i = 0; i < n; ++i) {
        const cv::Point2f p = to_sub(at[i]);
        const double d = (p.x - x) * (p.x - x) + (p.y - y) * (p.y - y);
        if (d < bd) bd = d, best = i;
      }
      return bd <= 1e-4 ? best : -1;
    };
    for (const cv::Vec6f& t : tris) {
      Triangle tri{{view_at(t[0], t[1]), view_at(t[2], t[3]), view_at(t[4], t[5])}};
      if (tri.v[0] < 0 || tri.v[1] < 0 || tri.v[2] < 0) continue;
      const Vec2 a = views_[tri.v[0]].st, b = views_[tri.v[1]].st, c = views_[tri.v[2]].st;
      const double area = std::abs((b - a).x() * (c - a).y() - (c - a).x() * (b - a).y());
      if (area <= 1e-12 * size.squaredNorm()) continue;
      triangles_.push_back(tri);
    }
    // Boundary edges: used by exactly one triangle.
    std::vector<std::array<int, 2>> edges;
    for (const Triangle& t : triangles_)
      for (int k = 0; k < 3; ++k) edges.push_back({std::min(t.v[k], t.v[(k + 1) % 3]), std::max(t.v[k], t.v[(k + 1) % 3])});
    std::sort(edges.begin(), edges.end());
    for (std::size_t i = 0; i < edges.size();) {
      std::size_t j = i;
      while (j < edges.size() && edges[j] == edges[i]) ++j;
      if (j - i == 1) hull_.push_back(edges[i]);
      i = j;
    }
  }
  if (triangles_.empty() && n >= 2 && !grid) {
    // Collinear views (or two): the "hull" is the chain of consecutive views
    // along their line.
    const Vec2 axis = (views_[nearest_views(views_[0].st, n).back()].st - views_[0].st).normalized();
    std::vector<int> order(n);
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](int a, int b) { return views_[a].st.dot(axis) < views_[b].st.dot(axis); });
    for (int i = 0; i + 1 < n; ++i) hull_.push_back({order[i], order[i + 1]});
  }
  cell_triangles_.assign(std::size_t(nx_) * ny_, {});
  cell_nearest_.assign(std::size_t(nx_) * ny_, {});
  for (int cy = 0; cy < ny_; ++cy)
    for (int cx = 0; cx < nx_; ++cx) {
      const Vec2 a = lo_ + Vec2(cx * cell_.x(), cy * cell_.y()), b = a + cell_;
      auto& tl = cell_triangles_[std::size_t(cy) * nx_ + cx];
      for (std::size_t t = 0; t < triangles_.size(); ++t) {
        Vec2 tlo = views_[triangles_[t].v[0]].st, thi = tlo;
        for (int k = 1; k < 3; ++k) {
          tlo = tlo.cwiseMin(views_[triangles_[t].v[k]].st);
          thi = thi.cwiseMax(views_[triangles_[t].v[k]].st);
        }
        if (tlo.x() <= b.x() && thi.x() >= a.x() && tlo.y() <= b.y() && thi.y() >= a.y()) tl.push_back(int(t));
      }
      // Views that can be nearest somewhere in the cell: their smallest
      // distance to the cell is at most the smallest largest distance.
      std::vector<double> dmin(n), dmax(n);
      double bound = std::numeric_limits<double>::infinity();
      for (int i = 0; i < n; ++i) {
        const Vec2 p = views_[i].st;
        const Vec2 near = p.cwiseMax(a).cwiseMin(b);
        const Vec2 far((p.x() - a.x() > b.x() - p.x()) ? a.x() : b.x(), (p.y() - a.y() > b.y() - p.y()) ? a.y() : b.y());
        dmin[i] = (p - near).norm();
        dmax[i] = (p - far).norm();
        bound = std::min(bound, dmax[i]);
      }
      auto& nl = cell_nearest_[std::size_t(cy) * nx_ + cx];
      for (int i = 0; i < n; ++i)
        if (dmin[i] <= bound * (1 + 1e-12)) nl.push_back(i);
    }
}

int LightField::cell_of(const Vec2& st, int* cx, int* cy) const {
  const Vec2 r = (st - lo_).cwiseQuotient(cell_);
  if (!(r.x() >= 0 && r.y() >= 0 && r.x() < nx_ && r.y() < ny_)) return -1;
  *cx = static_cast<int>(r.x());
  *cy = static_cast<int>(r.y());
  return *cy * nx_ + *cx;
}

int LightField::nearest_view(const Vec2& st) const {
  int cx, cy;
  const int c = cell_of(st, &cx, &cy);
  int best = 0;
  double bd = std::numeric_limits<double>::infinity();
  auto consider = [&](int i) {
    const double d = (views_[i].st - st).squaredNorm();
    if (d < bd) bd = d, best = i;
  };
  if (c >= 0)
    for (int i : cell_nearest_[c]) consider(i);
  else
    for (int i = 0; i < static_cast<int>(views_.size()); ++i) consider(i);
  return best;
}

std::vector<int> LightField::nearest_views(const Vec2& st, int k) const {
  std::vector<int> idx(views_.size());
  std::iota(idx.begin(), idx.end(), 0);
  k = std::clamp(k, 0, static_cast<int>(idx.size()));
  std::partial_sort(idx.begin(), idx.begin() + k, idx.end(), [&](int a, int b) {
    const double da = (views_[a].st - st).squaredNorm(), db = (views_[b].st - st).squaredNorm();
    return da < db || (da == db && a < b);
  });
  idx.resize(k);
  return idx;
}

CameraWeights LightField::interpolation_weights(const Vec2& st) const {
  CameraWeights w;
  const int n = static_cast<int>(views_.size());
  if (n == 1) {
    w.count = 1;
    w.view[0] = 0;
    w.weight[0] = 1;
    w.inside = (st - views_[0].st).norm() <= 1e-9;
    return w;
  }
  if (const auto& grid = header().grid) {
    // Bilinear on the grid: the cell of (s, t), clamped to the outer cells.
    auto locate = [](const std::vector<double>& axis, double x, int* i0, double* a, bool* inside) {
      const int m = static_cast<int>(axis.size());
      if (m == 1) {
        *i0 = 0;
        *a = 0;
        *inside = *inside && std::abs(x - axis[0]) <= 1e-9;
        return;
      }
      if (x < axis.front() || x > axis.back()) *inside = false;
      const double xc = std::clamp(x, axis.front(), axis.back());
      // The last node at or below xc, at most m - 2 (grids are small: a scan).
      int i = 0;
      while (i < m - 2 && axis[i + 1] <= xc) ++i;
      *i0 = i;
      *a = (xc - axis[i]) / (axis[i + 1] - axis[i]);
    };
    int c0, r0;
    double as, at;
    locate(grid->s, st.x(), &c0, &as, &w.inside);
    locate(grid->t, st.y(), &r0, &at, &w.inside);
    const int c1 = std::min(c0 + 1, grid->columns - 1), r1 = std::min(r0 + 1, grid->rows - 1);
    const int vs[4] = {grid->index[r0 * grid->columns + c0], grid->index[r0 * grid->columns + c1],
                       grid->index[r1 * grid->columns + c0], grid->index[r1 * grid->columns + c1]};
    const double ws[4] = {(1 - as) * (1 - at), as * (1 - at), (1 - as) * at, as * at};
    bool complete = true;
    for (int k = 0; k < 4; ++k) complete = complete && (vs[k] >= 0 || ws[k] <= 0);
    if (!complete) return triangulated_weights(st);
    for (int k = 0; k < 4; ++k) {
      if (ws[k] <= 0) continue;
      int slot = -1;
      for (int m = 0; m < w.count; ++m)
        if (w.view[m] == vs[k]) slot = m;
      if (slot < 0) {
        slot = w.count++;
        w.view[slot] = vs[k];
        w.weight[slot] = 0;
      }
      w.weight[slot] += static_cast<float>(ws[k]);
    }
    return w;
  }
  return triangulated_weights(st);
}

CameraWeights LightField::triangulated_weights(const Vec2& st) const {
  CameraWeights w;
  if (!triangles_.empty()) {
    int cx, cy;
    const int c = cell_of(st, &cx, &cy);
    if (c >= 0)
      for (int t : cell_triangles_[c]) {
        const Triangle& tri = triangles_[t];
        const Eigen::Vector3d b = barycentric(st, views_[tri.v[0]].st, views_[tri.v[1]].st, views_[tri.v[2]].st);
        if (b.minCoeff() >= -1e-12) {
          for (int k = 0; k < 3; ++k) {
            w.view[k] = tri.v[k];
            w.weight[k] = static_cast<float>(std::max(0.0, b[k]));
          }
          w.count = 3;
          const float s = w.weight[0] + w.weight[1] + w.weight[2];
          for (int k = 0; k < 3; ++k) w.weight[k] /= s;
          return w;
        }
      }
  }
  // Outside the hull (or no triangulation: collinear views): the nearest
  // point of the hull's edges (build_index: the chain along the line).
  double bd = std::numeric_limits<double>::infinity();
  for (const auto& e : hull_) {
    const Vec2 a = views_[e[0]].st, b = views_[e[1]].st, ab = b - a;
    const double len2 = ab.squaredNorm();
    const double u = len2 > 0 ? std::clamp((st - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
    const double d = (a + u * ab - st).squaredNorm();
    if (d < bd) {
      bd = d;
      w.count = 2;
      w.view = {e[0], e[1], 0, 0};
      w.weight = {static_cast<float>(1 - u), static_cast<float>(u), 0, 0};
    }
  }
  w.inside = bd <= 1e-18 + 1e-12 * cell_.squaredNorm();
  return w;
}

}  // namespace lfsim::lightfield
