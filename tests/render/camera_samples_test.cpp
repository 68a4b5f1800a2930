// Sensor::rays_for_pixel_samples (base/sensor.h): a pixel's camera samples
// solved from its centre's preimage give the rays ray_for_pixel gives one by
// one through CameraModel::undistort, to the solvers' 1e-12 px; no preimage
// where it has none.
#include <gtest/gtest.h>

#include <cmath>
#include <optional>
#include <random>
#include <vector>

#include "lfsim/render/base/sensor.h"

namespace lfsim::render {
namespace {

struct Counts {
  int compared = 0, missing = 0;
};

// Pixels on a grid over the whole image (its border included), each with
// uniform sub-pixel offsets in [-0.5, 0.5)^2 and a few out to one pixel.
Counts compare_with_ray_for_pixel(const CameraModel& model, int step) {
  const Rigid3 T_world_cam = Rigid3(Eigen::AngleAxisd(0.3, Vec3(0.2, 1.0, -0.4).normalized()) *
                                    Eigen::Translation3d(0.1, -0.7, 2.0));
  const CameraSensor sensor(model, T_world_cam);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  constexpr int n = 20;
  std::vector<Vec2> offsets(n);
  std::vector<std::optional<Ray>> rays(n);
  Counts counts;
  const auto grid = [step](int size) {
    std::vector<int> v;
    for (int i = 0; i < size - 1; i += step) v.push_back(i);
    v.push_back(size - 1);
    return v;
  };
  for (const int y : grid(model.height)) {
    for (const int x : grid(model.width)) {
      for (int i = 0; i < n; ++i) offsets[i] = i < n - 4 ? Vec2(u(rng), u(rng)) : Vec2(i & 1 ? 1.0 : -1.0, i & 2 ? 1.0 : -1.0);
      sensor.rays_for_pixel_samples(x, y, offsets.data(), n, rays.data());
      for (int i = 0; i < n; ++i) {
        const Vec2 pixel = Vec2(x, y) + offsets[i];
        const std::optional<Ray> want = sensor.ray_for_pixel(pixel);
        EXPECT_EQ(rays[i].has_value(), want.has_value()) << "pixel " << pixel.transpose();
        if (rays[i].has_value() != want.has_value()) return counts;
        if (!want) {
          ++counts.missing;
          continue;
        }
        ++counts.compared;
        EXPECT_EQ(rays[i]->o, want->o);
        EXPECT_LE((rays[i]->d - want->d).norm(), 1e-12) << "pixel " << pixel.transpose();
        EXPECT_NEAR(rays[i]->d.norm(), 1.0, 1e-15);
        // Independently: the direction projects back onto the pixel.
        const auto q = model.project(T_world_cam.inverse().linear() * rays[i]->d);
        EXPECT_TRUE(q.has_value());
        if (!q) return counts;
        EXPECT_LE((*q - pixel).norm(), 1e-9) << "pixel " << pixel.transpose();
      }
      if (::testing::Test::HasFailure()) return counts;
    }
  }
  return counts;
}

TEST(CameraSamples, TagroomDistortionMatchesRayForPixel) {
  CameraModel m = CameraModel::pinhole(1280, 960, 820, 820);
  m.dist = {-0.08, 0.02, 0, 0, 0};
  const Counts c = compare_with_ray_for_pixel(m, 37);
  EXPECT_GT(c.compared, 15000);
  EXPECT_EQ(c.missing, 0);
}

TEST(CameraSamples, StrongDistortionWithTangentialTermsMatchesRayForPixel) {
  CameraModel m = CameraModel::pinhole(640, 480, 400, 410);
  m.cx = 330.2, m.cy = 231.7;
  m.dist = {-0.28, 0.09, 0.002, -0.0015, -0.012};
  const Counts c = compare_with_ray_for_pixel(m, 23);
  EXPECT_GT(c.compared, 8000);
}

// Barrel distortion strong enough that the image corners lie beyond the
// valid radius: there both give no ray, and the samples on either side of
// that edge agree with ray_for_pixel.
TEST(CameraSamples, PixelsBeyondTheValidRadiusHaveNoRay) {
  CameraModel m = CameraModel::pinhole(640, 480, 250, 250);
  m.dist = {-0.25, 0.0, 0, 0, 0};
  const Counts c = compare_with_ray_for_pixel(m, 11);
  EXPECT_GT(c.missing, 100);
  EXPECT_GT(c.compared, 10000);
}

TEST(CameraSamples, PinholeIsRayForPixel) {
  const CameraModel m = CameraModel::pinhole(64, 48, 50, 50);
  const Counts c = compare_with_ray_for_pixel(m, 5);
  EXPECT_GT(c.compared, 1000);
}

}  // namespace
}  // namespace lfsim::render
