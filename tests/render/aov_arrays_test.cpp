// The aov pass's SIMD kernels (render/src/aov_kernels.cpp) on every Highway
// target the CPU has, against the scalar code they stand for:
//  - Sensor::centre_ray_arrays gives the rays of rays_for_pixel_centres bit
//    for bit (the centre table's rotation in SIMD for a distorted camera,
//    the generic transposition for a pinhole and a perspective sensor), for
//    any row segment (whole vectors and a tail) and where pixels have no
//    preimage;
//  - the aov images of a distorted and a perspective scene are the same bits
//    on each target, with packets and with single rays, and every hit pixel
//    is the full interaction of its centre ray (Scene::intersect), bit for bit.
#include <gtest/gtest.h>

#include <cstring>
#include <fstream>
#include <hwy/targets.h>
#include <memory>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "lfsim/core/camera.h"
#include "lfsim/core/transform.h"
#include "lfsim/render/base/sensor.h"
#include "lfsim/render/integrators.h"
#include "lfsim/render/renderer.h"
#include "lfsim/render/scene.h"
#include "lfsim/scenes/loader.h"

namespace lfsim::render {
namespace {

bool same(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

struct Arrays {
  std::vector<double> v[8];
  std::vector<char> ok;
  explicit Arrays(int n) : ok(n, 7) {
    for (auto& a : v) a.assign(n, -123.0);
  }
  RayArrays view() {
    return {v[0].data(), v[1].data(), v[2].data(), v[3].data(), v[4].data(), v[5].data(), v[6].data(), v[7].data(),
            ok.data()};
  }
};

// Compares centre_ray_arrays with rays_for_pixel_centres on segments of
// every row; returns the number of rays without a preimage seen.
int expect_same_rays(const Sensor& s, int width, int height, const std::string& what) {
  int missing = 0;
  for (int y = 0; y < height; ++y)
    for (const auto& [x0, x1] : {std::pair{0, width}, std::pair{3, width - 2}, std::pair{5, 6}}) {
      const int n = x1 - x0;
      std::vector<Ray> rays(n);
      std::unique_ptr<bool[]> ok(new bool[n]);
      s.rays_for_pixel_centres(y, x0, x1, rays.data(), ok.get());
      Arrays a(n);
      s.centre_ray_arrays(y, x0, x1, a.view());
      for (int i = 0; i < n; ++i) {
        const std::string where = what + " pixel " + std::to_string(x0 + i) + ", " + std::to_string(y);
        EXPECT_EQ(a.ok[i], ok[i] ? 1 : 0) << where;
        if (!ok[i]) {
          ++missing;
          continue;
        }
        const Ray& r = rays[i];
        const double want[8] = {r.o.x(), r.o.y(), r.o.z(), r.d.x(), r.d.y(), r.d.z(), r.tmin, r.tmax};
        for (int q = 0; q < 8; ++q)
          if (!same(a.v[q][i], want[q])) {
            ADD_FAILURE() << where << " element " << q << ": " << a.v[q][i] << " != " << want[q];
            return missing;
          }
      }
    }
  return missing;
}

std::vector<std::int64_t> targets() { return hwy::SupportedAndGeneratedTargets(); }

TEST(AovArrays, CentreRayArraysAreTheRowsRaysOnEveryTarget) {
  CameraModel cam = CameraModel::pinhole(37, 11, 30, 31);
  cam.cx = 17.3;
  cam.cy = 5.2;
  cam.dist[0] = -0.2;
  cam.dist[1] = 0.05;
  cam.dist[3] = 0.001;
  CameraModel wild = cam;  // barrel distortion that folds back: corners without a preimage
  wild.dist = {};
  wild.dist[0] = -0.9;
  CameraModel pin = cam;
  pin.dist = {};
  const Rigid3 T = Rigid3(Eigen::AngleAxisd(0.7, Vec3(1, -2, 3).normalized())) * Eigen::Translation3d(0.25, -1, 2);
  const auto perspective = load_scene("balls-tags");
  for (const std::int64_t target : targets()) {
    hwy::SetSupportedTargetsForTest(target);
    const std::string name = hwy::TargetName(target);
    expect_same_rays(CameraSensor(cam, T), cam.width, cam.height, name + " distorted");
    expect_same_rays(CameraSensor(pin, T), pin.width, pin.height, name + " pinhole");
    EXPECT_GT(expect_same_rays(CameraSensor(wild, T), wild.width, wild.height, name + " folded"), 0) << name;
    const Sensor& ps = perspective->sensor();
    expect_same_rays(ps, ps.film.width, 8, name + " perspective");
  }
  hwy::SetSupportedTargetsForTest(0);
}

// The scalar arithmetic CameraSensor::rays_for_pixel_samples' SIMD Newton
// (aov_kernels.h) repeats lane by lane: Newton on distort(xy) = target from
// the first-order seed at the pixel centre, to 1e-12 px, at most 6 steps,
// each lowering the residual; then the ray through xy.
std::optional<Ray> scalar_sample_ray(const CameraModel& m, const Rigid3& T, double s_lim, const Vec2& centre,
                                     const Vec2& offset) {
  const Vec2 target_c((centre.x() - m.cx) / m.fx, (centre.y() - m.cy) / m.fy);
  const std::optional<Vec2> xy_c = m.undistort(target_c);
  Mat2 J = Mat2::Zero();
  if (xy_c) m.distort(*xy_c, &J);
  const double det_c = J.determinant();
  const Vec2 pixel = centre + offset;
  const Vec2 target((pixel.x() - m.cx) / m.fx, (pixel.y() - m.cy) / m.fy);
  if (!xy_c || !std::isfinite(det_c) || det_c == 0.0) return std::nullopt;
  Vec2 xy = *xy_c + Mat2(J.inverse()) * (target - target_c);
  double cost = kInf;
  for (int it = 0; it < 6; ++it) {
    const Vec2 f = m.distort(xy, &J) - target;
    const double ex = m.fx * f.x(), ey = m.fy * f.y();
    const double c = ex * ex + ey * ey;
    if (!(c < cost)) return std::nullopt;
    if (c <= 1e-24) {
      if (!(xy.squaredNorm() < s_lim)) return std::nullopt;
      Ray r;
      r.o = T.translation();
      r.d = (T.linear() * Vec3(xy.x(), xy.y(), 1.0).normalized()).normalized();
      return r;
    }
    cost = c;
    const double det = J(0, 0) * J(1, 1) - J(0, 1) * J(1, 0);
    if (!std::isfinite(det) || det == 0.0) return std::nullopt;
    xy -= Vec2(J(1, 1) * f.x() - J(0, 1) * f.y(), J(0, 0) * f.y() - J(1, 0) * f.x()) / det;
  }
  return std::nullopt;
}

// The rays of a pixel's samples: on every SIMD target the same bits as the
// scalar Newton where it converges, and the full undistortion's ray
// (ray_for_pixel) where it does not; every ray reprojects onto its sample.
TEST(AovArrays, SampleRaysAreTheScalarNewtonsOnEveryTarget) {
  CameraModel cam = CameraModel::pinhole(64, 48, 40, 41);
  cam.cx = 30.3;
  cam.cy = 25.6;
  cam.dist = {-0.25, 0.08, 0.002, -0.003, 0.01};
  CameraModel wild = cam;  // folds back near the corners: samples without a preimage
  wild.dist = {-0.9, 0, 0, 0, 0};
  const Rigid3 T = Rigid3(Eigen::AngleAxisd(0.7, Vec3(1, -2, 3).normalized())) * Eigen::Translation3d(0.25, -1, 2);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  // More than one of the caller's 64-sample chunks, more than one vector and
  // a remainder on every target.
  std::vector<Vec2> offsets(71);
  for (Vec2& o : offsets) o = Vec2(u(rng), u(rng));
  offsets[0] = Vec2::Zero();
  for (const bool folded : {false, true}) {
    const CameraModel& m = folded ? wild : cam;
    const CameraSensor sensor(m, T);
    const double r = m.valid_radius();
    const double s_lim = 0.999 * r * r;  // CameraSensor's margin inside the valid radius
    int scalar = 0, fallback = 0, none = 0;
    for (const std::int64_t target : targets()) {
      hwy::SetSupportedTargetsForTest(target);
      const std::string name = hwy::TargetName(target);
      for (int y = 0; y < m.height; y += 5)
        for (int x = y % 3; x < m.width; x += 4) {
          std::vector<std::optional<Ray>> rays(offsets.size());
          sensor.rays_for_pixel_samples(x, y, offsets.data(), static_cast<int>(offsets.size()), rays.data());
          for (std::size_t i = 0; i < offsets.size(); ++i) {
            const Vec2 pixel = Vec2(x, y) + offsets[i];
            const std::string where = name + " pixel " + std::to_string(x) + ", " + std::to_string(y) + " sample " +
                                      std::to_string(i);
            std::optional<Ray> want = scalar_sample_ray(m, T, s_lim, Vec2(x, y), offsets[i]);
            (want ? scalar : fallback) += target == targets().front();
            if (!want) want = sensor.ray_for_pixel(pixel);
            ASSERT_EQ(rays[i].has_value(), want.has_value()) << where;
            if (!want) {
              none += target == targets().front();
              continue;
            }
            for (int k = 0; k < 3; ++k) {
              ASSERT_TRUE(same(rays[i]->o[k], want->o[k])) << where;
              ASSERT_TRUE(same(rays[i]->d[k], want->d[k])) << where << " direction " << k;
            }
            const std::optional<Vec2> back = m.project(T.inverse().linear() * rays[i]->d);
            ASSERT_TRUE(back) << where;
            EXPECT_LT((*back - pixel).norm(), 1e-8) << where;
          }
        }
    }
    EXPECT_GT(scalar, 1000) << folded;
    if (folded) {
      // Both ways past the Newton: samples the full undistortion still
      // finds a preimage for, and samples without one.
      EXPECT_GT(none, 0);
      EXPECT_GT(fallback, none);
    }
  }
  hwy::SetSupportedTargetsForTest(0);
}

ImageBuffer render_aov(const Scene& scene, bool packets) {
  RenderOptions opts;
  opts.threads = 1;
  opts.tile_size = 32;
  opts.progress = false;
  opts.quiet = true;
  return render_with(scene, *make_aov(packets), opts).image;
}

// The tag room seen from a camera turned about all three axes (the built-in
// one turns about x only, which leaves zeros in its rotation).
std::unique_ptr<Scene> turned_tagroom() {
  std::ifstream in(std::string(LFSIM_SCENE_DIR) + "/tagroom.xml");
  std::stringstream ss;
  ss << in.rdbuf();
  std::string xml = ss.str();
  const std::string pose = R"(<lookat origin="0, 1.45, 1.35" target="0, 0.95, -0.6" up="0, -1, 0"/>)";
  const auto at = xml.find(pose);
  EXPECT_NE(at, std::string::npos);
  if (at == std::string::npos) return nullptr;
  xml.replace(at, pose.size(), R"(<lookat origin="0.3, 1.4, 1.2" target="-0.5, 0.8, -0.6" up="0.15, -1, 0.1"/>)");
  return build_scene(*scenes::load_scene_string(xml, LFSIM_SCENE_DIR), SceneOptions{});
}

TEST(AovArrays, ImagesAreTheSameBitsOnEveryTarget) {
  for (const char* name : {"tagroom turned", "balls-tags"}) {
    const auto scene = std::string(name) == "tagroom turned" ? turned_tagroom() : load_scene(name);
    ASSERT_TRUE(scene);
    const Sensor& sensor = scene->sensor();
    const Rigid3 T_cam_world = sensor.T_world_cam().inverse();
    std::unique_ptr<ImageBuffer> ref;
    for (const std::int64_t target : targets()) {
      hwy::SetSupportedTargetsForTest(target);
      const std::string where = std::string(name) + " on " + hwy::TargetName(target);
      for (bool packets : {true, false}) {
        if (!packets && ref && target != targets().front()) continue;  // single rays: the widest target
        const ImageBuffer img = render_aov(*scene, packets);
        if (!ref) {
          ref = std::make_unique<ImageBuffer>(img);
          // The first: against the full interaction of each centre ray.
          const int c_depth = img.channel("depth"), c_px = img.channel("position.X"), c_nx = img.channel("normal.X");
          int hits = 0;
          for (int y = 1; y < img.height; y += 11)
            for (int x = y % 7; x < img.width; x += 7) {
              const auto ray = sensor.ray_for_pixel_centre(x, y);
              SurfaceInteraction si;
              if (!ray || !scene->intersect(*ray, &si)) continue;
              ++hits;
              ASSERT_TRUE(same(img.at(c_depth, x, y), (T_cam_world * si.p).z())) << where << " " << x << ", " << y;
              for (int k = 0; k < 3; ++k) {
                ASSERT_TRUE(same(img.at(c_px + k, x, y), si.p[k])) << where << " " << x << ", " << y;
                ASSERT_TRUE(same(img.at(c_nx + k, x, y), si.ng[k])) << where << " " << x << ", " << y;
              }
            }
          EXPECT_GT(hits, 100) << where;
          continue;
        }
        EXPECT_EQ(std::memcmp(img.data.data(), ref->data.data(), img.data.size() * sizeof(double)), 0)
            << where << (packets ? ", packets" : ", single rays");
      }
    }
    hwy::SetSupportedTargetsForTest(0);
  }
}

}  // namespace
}  // namespace lfsim::render
