// Synthetic bundle-adjustment problems (projections without images) shared
// by the bundle tests: a room of tags seen by cameras near the origin, exact
// corner pixels from the conventions' projection, seeded noise and pose
// perturbations.
#pragma once

#include <array>
#include <optional>
#include <random>

#include "random_poses.h"

#include "lfsim/calib/bundle.h"
#include "lfsim/core/apriltag.h"
#include "lfsim/core/transform.h"

namespace lfsim::calib::test {

using lfsim::test::gauss3;
using lfsim::test::look_rotation;
using lfsim::test::make_pose;

inline constexpr double kDeg = M_PI / 180.0;

inline Rigid3 perturb(const Rigid3& T, std::mt19937_64& rng, double rot_sigma, double pos_sigma) {
  const Mat3 R = so3_exp(gauss3(rng, rot_sigma)) * T.linear();
  return make_pose(R, T.translation() + gauss3(rng, pos_sigma));
}

// Pixel of tag corner seen by view v (optionally through a facet), as the
// conventions define it: project(K, T_cam_world * M_f * X).
inline std::optional<Vec2> corner_pixel(const BundleProblem& pb, int v, int t, int f, int k) {
  Vec3 X = pb.T_world_tag[t] * tag_corners(pb.tag_size[t])[k];
  if (f >= 0) X = (reflection(pb.facets[f]) * X.homogeneous()).head<3>();
  return pb.camera.project(pb.T_world_cam[v].inverse() * X);
}

// Adds the 4 corners of (v, t, f) when all are inside the image (5 px margin).
inline bool observe(BundleProblem& pb, int v, int t, int f) {
  std::array<Vec2, 4> q;
  for (int k = 0; k < 4; ++k) {
    const auto p = corner_pixel(pb, v, t, f, k);
    if (!p || p->x() < 5 || p->y() < 5 || p->x() > pb.camera.width - 6 || p->y() > pb.camera.height - 6)
      return false;
    q[k] = *p;
  }
  for (int k = 0; k < 4; ++k) pb.observations.push_back({v, t, f, k, q[k]});
  return true;
}

inline void add_noise(BundleProblem& pb, std::mt19937_64& rng, double sigma_px) {
  std::normal_distribution<double> n(0.0, sigma_px);
  for (BundleObservation& o : pb.observations) {
    const double dx = n(rng), dy = n(rng);
    o.px += Vec2(dx, dy);
  }
}

// A room: tags 0.1-0.16 m at 1-3 m from cameras near the origin, each view
// sees the tags whose corners land in the 1280x960 image.
inline BundleProblem make_room(std::uint64_t seed, int n_tags, int n_views, const Vec3& origin = Vec3::Zero()) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  BundleProblem pb;
  pb.camera = CameraModel::pinhole(1280, 960, 820, 822);
  for (int t = 0; t < n_tags; ++t) {
    const Vec3 P(1.4 * u(rng), 0.9 * u(rng), 2.0 + 0.9 * u(rng));
    const Mat3 R = so3_exp(gauss3(rng, 15 * kDeg)) * look_rotation(Vec3::Zero(), P, Vec3::UnitY());
    pb.T_world_tag.push_back(make_pose(R, P + origin));
    pb.tag_size.push_back(0.13 + 0.03 * u(rng));
  }
  for (int v = 0; v < n_views; ++v) {
    const Vec3 c(0.4 * u(rng), 0.3 * u(rng), 0.3 * u(rng));
    const Vec3 target(0.5 * u(rng), 0.3 * u(rng), 2.0);
    const Vec3 down = so3_exp(Vec3(0, 0, 10 * kDeg * u(rng))) * Vec3::UnitY();
    pb.T_world_cam.push_back(make_pose(look_rotation(c, target, down), c + origin));
  }
  for (int v = 0; v < n_views; ++v)
    for (int t = 0; t < n_tags; ++t) observe(pb, v, t, -1);
  return pb;
}

}  // namespace lfsim::calib::test
