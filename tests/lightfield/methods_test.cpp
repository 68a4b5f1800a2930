// The novel-view methods against analytic truth: slabs synthesised from
// scenes of textured planes (lf_fixture.h), rendered at captured and novel
// poses, compared in 8-bit sRGB.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "lf_fixture.h"
#include "lfsim/core/error.h"
#include "run_lfsim.h"
#include "scratch_dir.h"

namespace lfsim::lightfield {
namespace {

using test::Image8;
using test::Scene;
using test::TexPlane;

const Method kAll[] = {Method::kNearest, Method::kNearestKdtree, Method::kQuadrilinear,
                       Method::kBlend,   Method::kDepth,         Method::kRefocus};

Rigid3 pose(const Vec3& t, double roll_deg = 0, double yaw_deg = 0) {
  Rigid3 T = Rigid3::Identity();
  T.linear() = (Eigen::AngleAxisd(yaw_deg * M_PI / 180, Vec3::UnitY()) * Eigen::AngleAxisd(roll_deg * M_PI / 180, Vec3::UnitZ()))
                   .toRotationMatrix();
  T.translation() = t;
  return T;
}

// Three planes at 1, 2 and 3 m (the last one the whole background).
Scene layered_scene(double fx, double min_px) {
  Scene s;
  s.planes.push_back(test::fronto_plane(3.0, fx, min_px, 0));
  TexPlane mid = test::fronto_plane(2.0, fx, min_px, 1);
  mid.p0 = Vec3(-0.25, 0.05, 2.0);
  mid.half_u = 0.4;
  mid.half_v = 0.45;
  s.planes.push_back(mid);
  TexPlane near = test::fronto_plane(1.0, fx, min_px, 2);
  near.p0 = Vec3(0.15, -0.08, 1.0);
  near.half_u = 0.12;
  near.half_v = 0.1;
  s.planes.push_back(near);
  return s;
}

Scene single_plane(double z, double fx, double min_px) {
  Scene s;
  s.planes.push_back(test::fronto_plane(z, fx, min_px, 3));
  return s;
}

NovelView render(const LightField& lf, Method m, const CameraModel& cam, const Rigid3& T, std::optional<double> focal = {},
                 int threads = 2) {
  RenderOptions o;
  o.method = m;
  o.focal_depth = focal;
  o.threads = threads;
  return render_view(lf, cam, T, o);
}

TEST(Methods, CapturedPoseReproducesTheImage) {
  test::ScratchDir dir("methods_exact");
  const CameraModel cam = CameraModel::pinhole(64, 48, 60, 60);
  const Scene scene = layered_scene(60, 5);
  const auto views = test::grid_views(5, 5, 0.02, cam);
  write_synth_slab(dir.path() / "a.slab", scene, views, 2.0, {1.0, 3.0}, false, 5, 5);
  const LightField lf = LightField::open(dir.path() / "a.slab");
  for (int vi : {12, 0, 18}) {
    const Image8 truth = test::render_truth(scene, cam, views[vi].T_world_cam);
    for (Method m : kAll) {
      const NovelView v = render(lf, m, cam, views[vi].T_world_cam);
      const double p = test::psnr(v, truth);
      std::printf("view %d %-14s %.2f dB, %llu uncovered\n", vi, method_name(m), p, (unsigned long long)v.uncovered);
      EXPECT_GE(p, 50.0) << method_name(m) << " at view " << vi;
      EXPECT_EQ(v.uncovered, 0u) << method_name(m);
      if (m == Method::kNearest || m == Method::kNearestKdtree) EXPECT_EQ(p, 99.0) << method_name(m) << ": not bit-exact";
    }
  }
}

TEST(Methods, Explore) {
  test::ScratchDir dir("methods_explore");
  const CameraModel cam = CameraModel::pinhole(128, 128, 112, 112);
  const Scene scene = layered_scene(112, 8);
  const auto views = test::grid_views(5, 5, 0.02, cam);
  write_synth_slab(dir.path() / "a.slab", scene, views, 1.8, {1.0, 3.0}, true, 5, 5);
  const LightField lf = LightField::open(dir.path() / "a.slab");
  const Rigid3 T = pose(Vec3(0.007, -0.013, 0.0));
  const Image8 truth = test::render_truth(scene, cam, T);
  const auto mask = test::central(cam.width, cam.height, 0.1);
  std::vector<bool> flat = mask;
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x)
      for (int dy = -3; dy <= 3; ++dy)
        for (int dx = -3; dx <= 3; ++dx) {
          const int xx = std::clamp(x + dx, 0, cam.width - 1), yy = std::clamp(y + dy, 0, cam.height - 1);
          if (truth.z[yy * cam.width + xx] != truth.z[y * cam.width + x]) flat[y * cam.width + x] = false;
        }
  const NovelView q = render(lf, Method::kQuadrilinear, cam, T);
  for (Method m : kAll) {
    const NovelView v = render(lf, m, cam, T);
    double dq = 0;
    for (std::size_t i = 0; i < v.rgb.size(); ++i) dq = std::max(dq, double(std::abs(v.rgb[i] - q.rgb[i])));
    std::printf("%-14s %.2f dB, away from edges %.2f dB, max diff to quadrilinear %.4f\n", method_name(m), test::psnr(v, truth, &mask), test::psnr(v, truth, &flat), dq);
  }
  RenderOptions o;
  o.method = Method::kDepth;
  o.depth_from_truth = true;
  const NovelView v = render_view(lf, cam, T, o);
  std::printf("depth truth %.2f dB, away from edges %.2f\n", test::psnr(v, truth, &mask), test::psnr(v, truth, &flat));
  o.depth_from_truth = false;
  const NovelView vs = render_view(lf, cam, T, o);
  int bad_t = 0, bad_s = 0, n = 0;
  for (std::size_t p = 0; p < truth.z.size(); ++p) {
    if (!mask[p]) continue;
    ++n;
    if (std::abs(v.depth[p] - truth.z[p]) > 0.01 * truth.z[p]) ++bad_t;
    if (std::abs(vs.depth[p] - truth.z[p]) > 0.05 * truth.z[p]) ++bad_s;
    if (p % 997 == 0) std::printf("z %.3f truth-mode %.3f sweep %.3f\n", truth.z[p], v.depth[p], vs.depth[p]);
  }
  std::printf("bad truth %d sweep %d of %d\n", bad_t, bad_s, n);
}

}  // namespace
}  // namespace lfsim::lightfield
