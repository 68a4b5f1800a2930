// Depth range and the default focal depth (focal_sweep.h).
#include "focal_sweep.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "lfsim/lightfield/lightfield.h"

namespace lfsim::lightfield::detail {

std::optional<std::array<double, 2>> depth_range(const Capture& cap, const formats::SlabPlanes& p) {
  if (cap.depth_range) return cap.depth_range;
  double lo = std::numeric_limits<double>::infinity(), hi = 0;
  for (const Vec3& x : cap.scene_points) {
    const double d = (x - p.origin).dot(p.normal);
    if (!(d > 1e-6) || !std::isfinite(d)) continue;
    lo = std::min(lo, d);
    hi = std::max(hi, d);
  }
  if (!(hi > 0)) return std::nullopt;
  if (!(hi > lo * 1.001)) {
    lo *= 0.9;
    hi *= 1.1;
  }
  return std::array<double, 2>{lo, hi};
}

std::optional<std::array<double, 2>> depth_range_from_depth(const formats::SlabHeader& h, const std::uint8_t* base) {
  std::vector<double> d;
  for (const formats::SlabView& v : h.views) {
    if (!v.depth) continue;
    const float* z = reinterpret_cast<const float*>(base + v.depth->offset);
    const std::size_t n = std::size_t(v.camera.width) * v.camera.height;
    for (std::size_t i = 0; i < n; i += 61) {
      if (!(z[i] > 0)) continue;
      const Vec2 q(double(i % v.camera.width), double(i / v.camera.width));
      const std::optional<Vec2> xy = v.camera.unproject_normalized(q);
      if (!xy) continue;
      const Vec3 X = v.T_world_cam * (double(z[i]) * Vec3(xy->x(), xy->y(), 1));
      const double depth = (X - h.planes.origin).dot(h.planes.normal);
      if (depth > 1e-6) d.push_back(depth);
    }
  }
  if (d.size() < 10) return std::nullopt;
  std::sort(d.begin(), d.end());
  const double lo = d[d.size() / 200], hi = d[d.size() - 1 - d.size() / 200];
  if (!(hi > lo)) return std::nullopt;
  return std::array<double, 2>{lo, hi};
}

namespace {

int central_view(const formats::SlabHeader& h) {
  int best = 0;
  for (std::size_t i = 1; i < h.views.size(); ++i)
    if (h.views[i].st.squaredNorm() < h.views[best].st.squaredNorm()) best = int(i);
  return best;
}

}  // namespace

std::vector<double> sweep_depths(const formats::SlabHeader& h, int steps) {
  double inv_near, inv_far;
  if (h.planes.depth_range) {
    inv_near = 1 / (*h.planes.depth_range)[0];
    inv_far = 1 / (*h.planes.depth_range)[1];
  } else {
    // Disparity d = b f / z: neighbours stop overlapping at d = width.
    const formats::SlabView& c = h.views[central_view(h)];
    double b = std::numeric_limits<double>::infinity();
    for (const formats::SlabView& v : h.views)
      if (&v != &c) b = std::min(b, (v.st - c.st).norm());
    if (!std::isfinite(b) || b <= 0) b = 0.1;
    const double z_near = b * c.camera.fx / c.camera.width;
    inv_near = 1 / z_near;
    inv_far = inv_near * 1e-3;
  }
  std::vector<double> out;
  for (int k = 0; k < steps; ++k) {
    const double a = steps == 1 ? 0.5 : double(k) / (steps - 1);
    out.push_back(1 / (inv_near + a * (inv_far - inv_near)));
  }
  return out;
}

double sweep_focal_depth(const formats::SlabHeader& h, const std::uint8_t* base) {
  const int n = static_cast<int>(h.views.size());
  const std::vector<double> depths = sweep_depths(h, 64);
  if (n == 1) return depths[depths.size() / 2];
  std::vector<ViewData> views;
  for (const formats::SlabView& v : h.views) views.push_back(view_data(v, base + v.pixels.offset, nullptr));
  const int c = central_view(h);
  std::vector<int> others;
  for (int i = 0; i < n; ++i)
    if (i != c) others.push_back(i);
  std::sort(others.begin(), others.end(), [&](int a, int b) {
    return (views[a].st - views[c].st).squaredNorm() < (views[b].st - views[c].st).squaredNorm();
  });
  others.resize(std::min<std::size_t>(others.size(), 4));
  const ViewData& ref = views[c];
  const Rigid3 T = h.views[c].T_world_cam;
  const int lattice = 64;
  double best = depths[depths.size() / 2], best_cost = std::numeric_limits<double>::infinity();
  for (double depth : depths) {
    double cost = 0;
    int samples = 0;
    for (int gy = 0; gy < lattice; ++gy)
      for (int gx = 0; gx < lattice; ++gx) {
        const Vec2 q((gx + 0.5) * ref.camera.width / lattice - 0.5, (gy + 0.5) * ref.camera.height / lattice - 0.5);
        const std::optional<Vec3> d_cam = ref.camera.unproject(q);
        if (!d_cam) continue;
        const Vec3 d = T.linear() * *d_cam, o = T.translation();
        const double dn = d.dot(h.planes.normal);
        if (!(dn > 1e-9)) continue;
        const Vec3 P = o + (depth - (o - h.planes.origin).dot(h.planes.normal)) / dn * d;
        float rc[3];
        if (!ref.bilinear(q, rc)) continue;
        float sum[3] = {rc[0], rc[1], rc[2]}, sq = 0;
        int m = 1;
        float cols[5][3];
        for (int k = 0; k < 3; ++k) cols[0][k] = rc[k];
        for (int i : others) {
          const std::optional<Vec2> qi = views[i].project(P);
          if (!qi || !views[i].bilinear(*qi, cols[m])) continue;
          for (int k = 0; k < 3; ++k) sum[k] += cols[m][k];
          ++m;
        }
        if (m < 2) continue;
        for (int j = 0; j < m; ++j)
          for (int k = 0; k < 3; ++k) {
            const float e = cols[j][k] - sum[k] / m;
            sq += e * e;
          }
        // Truncated: occlusions and specular highlights do not dominate.
        cost += std::min(sq / m, 0.01f);
        ++samples;
      }
    if (samples < lattice * lattice / 20) continue;  // the views barely overlap at this depth
    cost /= samples;
    if (cost < best_cost) best_cost = cost, best = depth;
  }
  return best;
}

}  // namespace lfsim::lightfield::detail
