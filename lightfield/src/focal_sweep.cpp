// Depth range and the default focal depth (focal_sweep.h).
#include "focal_sweep.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "lfsim/lightfield/lightfield.h"

namespace lfsim::lightfield::detail {

std::optional<std::array<double, 2>> depth_range(const Capture& cap, const formats::SlabPlanes& p) {
  if (cap.depth_range) return cap.depth_range;
  std::vector<double> d;
  for (const Vec3& x : cap.scene_points) {
    const double z = (x - p.origin).dot(p.normal);
    if (z > 1e-6 && std::isfinite(z)) d.push_back(z);
  }
  if (d.empty()) return std::nullopt;
  // A reconstruction's points have outliers: from 100 points on, the 1st to
  // 99th percentile; the markers' few corners are taken whole.
  std::sort(d.begin(), d.end());
  const std::size_t cut = d.size() >= 100 ? d.size() / 100 : 0;
  double lo = d[cut], hi = d[d.size() - 1 - cut];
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
  // The central view's lattice: each sample's ray and colour, which do not
  // depend on the depth.
  struct Sample {
    Vec3 d;
    double dn;
    float rc[3];
  };
  std::vector<Sample> lat;
  const Vec3 o = T.translation();
  const double h_o = (o - h.planes.origin).dot(h.planes.normal);
  for (int gy = 0; gy < lattice; ++gy)
    for (int gx = 0; gx < lattice; ++gx) {
      const Vec2 q((gx + 0.5) * ref.camera.width / lattice - 0.5, (gy + 0.5) * ref.camera.height / lattice - 0.5);
      const std::optional<Vec3> d_cam = ref.camera.unproject(q);
      if (!d_cam) continue;
      Sample s;
      s.d = T.linear() * *d_cam;
      s.dn = s.d.dot(h.planes.normal);
      if (!(s.dn > 1e-9) || !ref.bilinear(q, s.rc)) continue;
      lat.push_back(s);
    }
  auto consistency = [&](double depth) {
    double cost = 0;
    int samples = 0;
    for (const Sample& s : lat) {
        const Vec3 P = o + (depth - h_o) / s.dn * s.d;
        const float* rc = s.rc;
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
        // A sample no neighbour sees at this depth costs as much as a
        // disagreement: depths where the views barely overlap do not win.
        ++samples;
        if (m < 2) {
          cost += 0.01f;
          continue;
        }
        for (int j = 0; j < m; ++j)
          for (int k = 0; k < 3; ++k) {
            const float e = cols[j][k] - sum[k] / m;
            sq += e * e;
          }
        // Truncated: occlusions and specular highlights do not dominate.
        cost += std::min(sq / m, 0.01f);
      }
    return samples > 0 ? cost / samples : std::numeric_limits<double>::infinity();
  };
  // Coarse to fine in inverse depth: the best of the candidates, then twice
  // 16 steps between the best one's neighbours.
  std::vector<double> inv;
  for (double d : depths) inv.push_back(1 / d);
  double best_inv = inv[inv.size() / 2], best_cost = std::numeric_limits<double>::infinity();
  double step = inv.size() > 1 ? std::abs(inv[1] - inv[0]) : 0;
  for (double x : inv)
    if (const double c = consistency(1 / x); c < best_cost) best_cost = c, best_inv = x;
  const double inv_lo = std::min(inv.front(), inv.back()), inv_hi = std::max(inv.front(), inv.back());
  for (int level = 0; level < 2 && step > 0; ++level) {
    const double centre = best_inv;
    for (int k = -8; k <= 8; ++k) {
      const double x = centre + k * step / 8;
      if (k == 0 || x < inv_lo || x > inv_hi || !(x > 0)) continue;
      if (const double c = consistency(1 / x); c < best_cost) best_cost = c, best_inv = x;
    }
    step /= 8;
  }
  const double best = 1 / best_inv;
  return best;
}

}  // namespace lfsim::lightfield::detail
