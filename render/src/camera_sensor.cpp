// CameraSensor (base/sensor.h), the pixel footprint every sensor shares, and
// the film and sampler children each sensor plugin reads (sensors/sensors.h).
#include "lfsim/render/base/sensor.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <map>
#include <mutex>

#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "lfsim/core/error.h"
#include "lfsim/render/registry.h"
#include "aov_kernels.h"
#include "sensors/sensors.h"

namespace lfsim::render {

// Camera-frame directions through the W x H pixel centres.
struct CameraSensor::CentreTable {
  int width = 0;
  std::vector<Vec3> dirs;  // unit (unproject normalises)
  std::vector<char> valid;
};

struct CameraSensor::CentreState {
  // Set once under the mutex; later calls are a single acquire load
  // (std::call_once sets up thread-local state on every call).
  std::atomic<const CentreTable*> table{nullptr};
  std::shared_ptr<const CentreTable> owner;
  std::mutex mutex;
};

// Camera-frame directions through the (W + 1) x (H + 1) pixel corners.
struct CameraSensor::CornerTable {
  int width = 0;
  std::vector<Vec3> dirs;
  std::vector<char> valid;
};

struct CameraSensor::CornerState {
  std::atomic<const CornerTable*> table{nullptr};
  std::shared_ptr<const CornerTable> owner;
  std::mutex mutex;
};

CameraSensor::CameraSensor(const CameraModel& model, const Rigid3& T_world_cam)
    : model_(model), T_world_cam_(T_world_cam), centres_(std::make_shared<CentreState>()),
      corners_(std::make_shared<CornerState>()) {
  model_.Check();
  distorted_ = model_.has_distortion();
  // A margin inside the valid radius: there valid_radius()'s rounding cannot
  // decide what CameraModel::undistort's exact test would reject.
  const double r = distorted_ ? model_.valid_radius() : kInf;
  s_local_ = 0.999 * r * r;
}

void CameraSensor::set_row_poses(std::vector<Rigid3> T_world_cam_rows) {
  LFSIM_CHECK(T_world_cam_rows.empty() || T_world_cam_rows.size() == static_cast<std::size_t>(model_.height));
  rows_ = std::move(T_world_cam_rows);
}

const Rigid3& CameraSensor::film_pose(double y) const {
  if (rows_.empty()) return T_world_cam_;
  // Row r covers film y in [r - 0.5, r + 0.5); clamped before the cast.
  const double r = std::floor(std::clamp(y + 0.5, 0.0, static_cast<double>(model_.height - 1)));
  return rows_[static_cast<std::size_t>(r)];
}

std::optional<Ray> CameraSensor::ray_for_pixel_centre(int x, int y) const {
  if (!distorted_) return ray_for_pixel(Vec2(x, y));
  const CentreTable& t = centre_table();
  const std::size_t k = static_cast<std::size_t>(y) * t.width + x;
  if (!t.valid[k]) return std::nullopt;
  const Rigid3& T = row_pose(y);
  Ray r;
  r.o = T.translation();
  r.d = T.linear() * t.dirs[k];
  return r;
}

void CameraSensor::rays_for_pixel_centres(int y, int x0, int x1, Ray* rays, bool* ok) const {
  // The same arithmetic as ray_for_pixel(_centre), term for term: the rays
  // are bit-identical. (Neither a Matrix3d nor the 3x3 block of the pose
  // vectorises a 3-row product: each coefficient is the same scalar sum.)
  const Vec3 o = row_pose(y).translation();
  const Mat3 R = row_pose(y).linear();
  if (!distorted_) {
    const double v = (y - model_.cy) / model_.fy;
    for (int x = x0; x < x1; ++x, ++rays, ++ok) {
      rays->o = o;
      rays->d = (R * Vec3((x - model_.cx) / model_.fx, v, 1.0)).normalized();
      rays->tmin = 0;
      rays->tmax = kInf;
      rays->footprint = nullptr;
      *ok = true;
    }
    return;
  }
  const CentreTable& t = centre_table();
  const std::size_t row = static_cast<std::size_t>(y) * t.width;
  const Vec3* dirs = t.dirs.data() + row;
  const char* valid = t.valid.data() + row;
  for (int x = x0; x < x1; ++x, ++rays, ++ok) {
    *ok = valid[x];
    rays->o = o;
    rays->d = *ok ? Vec3(R * dirs[x]) : Vec3(Vec3::UnitZ());
    rays->tmin = 0;
    rays->tmax = kInf;
    rays->footprint = nullptr;
  }
}

void Sensor::rays_for_pixel_centres(int y, int x0, int x1, Ray* rays, bool* ok) const {
  for (int x = x0; x < x1; ++x, ++rays, ++ok) {
    const auto r = ray_for_pixel_centre(x, y);
    *ok = r.has_value();
    *rays = r ? *r : Ray();
  }
}

void Sensor::centre_ray_arrays(int y, int x0, int x1, const RayArrays& out) const {
  constexpr int kChunk = 64;
  Ray rays[kChunk];
  bool ok[kChunk];
  for (int xs = x0; xs < x1; xs += kChunk) {
    const int n = std::min(kChunk, x1 - xs);
    rays_for_pixel_centres(y, xs, xs + n, rays, ok);
    for (int i = 0, k = xs - x0; i < n; ++i, ++k) {
      const Ray& r = rays[i];
      out.ox[k] = r.o.x(), out.oy[k] = r.o.y(), out.oz[k] = r.o.z();
      out.dx[k] = r.d.x(), out.dy[k] = r.d.y(), out.dz[k] = r.d.z();
      out.tmin[k] = r.tmin, out.tmax[k] = r.tmax;
      out.ok[k] = ok[i];
    }
  }
}

void CameraSensor::centre_ray_arrays(int y, int x0, int x1, const RayArrays& out) const {
  if (!distorted_) {
    Sensor::centre_ray_arrays(y, x0, x1, out);
    return;
  }
  // rays_for_pixel_centres' arithmetic lane by lane (aov_kernels.h).
  const CentreTable& t = centre_table();
  const std::size_t k = static_cast<std::size_t>(y) * t.width + x0;
  const Mat3 R = row_pose(y).linear();
  const double Rr[9] = {R(0, 0), R(0, 1), R(0, 2), R(1, 0), R(1, 1), R(1, 2), R(2, 0), R(2, 1), R(2, 2)};
  const Vec3 o = row_pose(y).translation();
  const double oo[3] = {o.x(), o.y(), o.z()};
  static_assert(sizeof(Vec3) == 3 * sizeof(double));
  aov_kernels::centre_rays(Rr, oo, t.dirs[k].data(), t.valid.data() + k, x1 - x0, out);
  // The aov pass goes down a tile in bands of 4 rows: the table is read from
  // memory (a pass reads it once), fetched a band ahead.
  if (y + 4 < model_.height) {
    const std::size_t k4 = k + 4 * static_cast<std::size_t>(t.width);
    const char* b = reinterpret_cast<const char*>(t.dirs.data() + k4);
    for (std::size_t i = 0; i < (x1 - x0) * sizeof(Vec3); i += 64) __builtin_prefetch(b + i);
    __builtin_prefetch(b + (x1 - x0) * sizeof(Vec3) - 1);
    __builtin_prefetch(t.valid.data() + k4);
  }
}

std::optional<Ray> CameraSensor::ray_for_pixel(const Vec2& pixel) const {
  const Rigid3& T = film_pose(pixel.y());
  Ray r;
  r.o = T.translation();
  if (!model_.has_distortion()) {
    // The pinhole's ray, normalised once (unproject normalises too).
    r.d = (T.linear() * Vec3((pixel.x() - model_.cx) / model_.fx, (pixel.y() - model_.cy) / model_.fy, 1.0))
              .normalized();
    return r;
  }
  const std::optional<Vec3> d_cam = model_.unproject(pixel);
  if (!d_cam) return std::nullopt;
  r.d = (T.linear() * *d_cam).normalized();
  return r;
}

void Sensor::rays_for_pixel_samples(int x, int y, const Vec2* offsets, int n, std::optional<Ray>* rays) const {
  for (int i = 0; i < n; ++i) rays[i] = ray_for_pixel(Vec2(x, y) + offsets[i]);
}

void CameraSensor::rays_for_pixel_samples(int x, int y, const Vec2* offsets, int n, std::optional<Ray>* rays) const {
  if (!distorted_) return Sensor::rays_for_pixel_samples(x, y, offsets, n, rays);
  // The centre's preimage and the inverse Jacobian there: a first-order
  // seed, within (offset)^2 times the distortion's curvature of the root.
  const Vec2 centre = Vec2(x, y);
  const Vec2 target_c((centre.x() - model_.cx) / model_.fx, (centre.y() - model_.cy) / model_.fy);
  const std::optional<Vec2> xy_c = model_.undistort(target_c);
  Mat2 J = Mat2::Zero();
  if (xy_c) model_.distort(*xy_c, &J);
  const double det = J.determinant();
  if (!xy_c || !std::isfinite(det) || det == 0.0) return Sensor::rays_for_pixel_samples(x, y, offsets, n, rays);
  const Mat2 J_inv = J.inverse();
  aov_kernels::SampleNewton s;
  s.fx = model_.fx, s.fy = model_.fy, s.cx = model_.cx, s.cy = model_.cy;
  s.k1 = model_.dist[0], s.k2 = model_.dist[1], s.p1 = model_.dist[2], s.p2 = model_.dist[3], s.k3 = model_.dist[4];
  s.s_lim = s_local_;
  s.x = centre.x(), s.y = centre.y();
  s.tcx = target_c.x(), s.tcy = target_c.y();
  s.xcx = xy_c->x(), s.xcy = xy_c->y();
  s.J_inv[0] = J_inv(0, 0), s.J_inv[1] = J_inv(0, 1), s.J_inv[2] = J_inv(1, 0), s.J_inv[3] = J_inv(1, 1);
  constexpr int kChunk = 64;
  alignas(64) double ox[kChunk], oy[kChunk], sx[kChunk], sy[kChunk], ok[kChunk];
  for (int i0 = 0; i0 < n; i0 += kChunk) {
    const int m = std::min(kChunk, n - i0);
    for (int i = 0; i < m; ++i) ox[i] = offsets[i0 + i].x(), oy[i] = offsets[i0 + i].y();
    aov_kernels::sample_newton(s, ox, oy, m, sx, sy, ok);
    for (int i = 0; i < m; ++i) {
      const Vec2 pixel = centre + offsets[i0 + i];
      if (!ok[i]) {
        rays[i0 + i] = ray_for_pixel(pixel);
        continue;
      }
      const Rigid3& T = film_pose(pixel.y());
      Ray r;
      r.o = T.translation();
      r.d = (T.linear() * Vec3(sx[i], sy[i], 1.0).normalized()).normalized();
      rays[i0 + i] = r;
    }
  }
}

bool Sensor::pixel_footprint(int x, int y, PixelFootprint* fp) const {
  static const double cx[4] = {-0.5, 0.5, 0.5, -0.5}, cy[4] = {-0.5, -0.5, 0.5, 0.5};
  for (int k = 0; k < 4; ++k) {
    const auto r = ray_for_pixel(Vec2(x + cx[k], y + cy[k]));
    if (!r) return false;
    fp->o[k] = r->o;
    fp->d[k] = r->d;
  }
  return true;
}

namespace {

using CornerKey = std::array<double, 11>;

CornerKey corner_key(const CameraModel& m) {
  return {double(m.width), double(m.height), m.fx, m.fy, m.cx, m.cy, m.dist[0], m.dist[1], m.dist[2], m.dist[3], m.dist[4]};
}

std::shared_ptr<CameraSensor::CornerTable> build_corner_table(const CameraModel& m) {
  auto table = std::make_shared<CameraSensor::CornerTable>();
  table->width = m.width + 1;
  const std::size_t n = static_cast<std::size_t>(m.width + 1) * (m.height + 1);
  table->dirs.resize(n);
  table->valid.resize(n);
  // Isolated: while waiting, this thread must not pick up another tile, which
  // would ask for this table again under the locks held here.
  tbb::this_task_arena::isolate([&] {
    tbb::parallel_for(0, m.height + 1, [&](int yy) {
      for (int xx = 0; xx <= m.width; ++xx) {
        const auto d = m.unproject(Vec2(xx - 0.5, yy - 0.5));
        const std::size_t k = static_cast<std::size_t>(yy) * (m.width + 1) + xx;
        table->valid[k] = d.has_value();
        if (d) table->dirs[k] = *d;
      }
    });
  });
  return table;
}

// A few recent intrinsics; a rig renders hundreds of views of one camera.
std::shared_ptr<const CameraSensor::CornerTable> shared_corner_table(const CameraModel& m) {
  static std::mutex mutex;
  static std::map<CornerKey, std::shared_ptr<CameraSensor::CornerTable>> cache;
  std::lock_guard<std::mutex> lock(mutex);
  const CornerKey key = corner_key(m);
  auto it = cache.find(key);
  if (it != cache.end()) return it->second;
  if (cache.size() >= 4) cache.clear();
  return cache[key] = build_corner_table(m);
}

std::shared_ptr<CameraSensor::CentreTable> build_centre_table(const CameraModel& m) {
  auto table = std::make_shared<CameraSensor::CentreTable>();
  table->width = m.width;
  const std::size_t n = static_cast<std::size_t>(m.width) * m.height;
  table->dirs.resize(n);
  table->valid.resize(n);
  // Isolated, as the corner table: no other tile is picked up under the locks.
  tbb::this_task_arena::isolate([&] {
    tbb::parallel_for(0, m.height, [&](int yy) {
      for (int xx = 0; xx < m.width; ++xx) {
        const auto d = m.unproject(Vec2(xx, yy));
        const std::size_t k = static_cast<std::size_t>(yy) * m.width + xx;
        table->valid[k] = d.has_value();
        if (d) table->dirs[k] = *d;
      }
    });
  });
  return table;
}

std::shared_ptr<const CameraSensor::CentreTable> shared_centre_table(const CameraModel& m) {
  static std::mutex mutex;
  static std::map<CornerKey, std::shared_ptr<CameraSensor::CentreTable>> cache;
  std::lock_guard<std::mutex> lock(mutex);
  const CornerKey key = corner_key(m);
  auto it = cache.find(key);
  if (it != cache.end()) return it->second;
  if (cache.size() >= 4) cache.clear();
  return cache[key] = build_centre_table(m);
}

}  // namespace

const CameraSensor::CentreTable& CameraSensor::centre_table() const {
  CentreState& st = *centres_;
  const CentreTable* t = st.table.load(std::memory_order_acquire);
  if (!t) {
    std::lock_guard<std::mutex> lock(st.mutex);
    t = st.table.load(std::memory_order_relaxed);
    if (!t) {
      st.owner = shared_centre_table(model_);
      t = st.owner.get();
      st.table.store(t, std::memory_order_release);
    }
  }
  return *t;
}

bool CameraSensor::pixel_footprint(int x, int y, PixelFootprint* fp) const {
  CornerState& st = *corners_;
  const CornerTable* t = st.table.load(std::memory_order_acquire);
  if (!t) {
    std::lock_guard<std::mutex> lock(st.mutex);
    t = st.table.load(std::memory_order_relaxed);
    if (!t) {
      st.owner = shared_corner_table(model_);
      t = st.owner.get();
      st.table.store(t, std::memory_order_release);
    }
  }
  static const int dx[4] = {0, 1, 1, 0}, dy[4] = {0, 0, 1, 1};
  const Rigid3& T = row_pose(y);
  for (int k = 0; k < 4; ++k) {
    const std::size_t i = static_cast<std::size_t>(y + dy[k]) * t->width + (x + dx[k]);
    if (!t->valid[i]) return false;
    fp->o[k] = T.translation();
    fp->d[k] = T.linear() * t->dirs[i];
  }
  return true;
}

void read_film_and_sampler(const scenes::SceneNode& n, Builder& b, Sensor& sensor) {
  if (auto film = n.child_of("film")) {
    sensor.film = *b.create<FilmSpec>(film);
  } else {
    sensor.film = FilmSpec{};
    sensor.film.filter = b.default_filter();
  }
  if (auto s = n.child_of("sampler")) sensor.sampler = *b.create<SamplerSpec>(s);
}

}  // namespace lfsim::render
