// The fast paths of blend and depth against what they shortcut: blend's
// penalties interpolated across a tile (pinhole output camera) against the
// exact per-pixel penalties (taken for a distorted output camera, here one
// with a distortion too small to move any ray), and depth's decimated sweep
// against the plane's known depth.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "lf_fixture.h"
#include "scratch_dir.h"

namespace lfsim::lightfield {
namespace {

// A jittered, slightly rotated 5x4 capture (no grid) of a textured plane.
std::vector<test::SynthView> irregular_views(const CameraModel& cam) {
  std::vector<test::SynthView> views = test::grid_views(4, 5, 0.02, cam);
  for (std::size_t i = 0; i < views.size(); ++i) {
    Rigid3& T = views[i].T_world_cam;
    T.translation() += Vec3(0.004 * std::sin(3.1 * i), 0.004 * std::cos(1.7 * i), 0);
    T.linear() = Eigen::AngleAxisd(0.01 * std::sin(2.3 * i), Vec3::UnitY()).toRotationMatrix();
  }
  return views;
}

test::Image8 to_image(const NovelView& v) {
  test::Image8 im;
  im.width = v.width;
  im.height = v.height;
  for (float c : v.rgb) im.rgb.push_back(srgb_encode(c));
  return im;
}

TEST(RenderFastPaths, BlendInterpolatedPenaltiesMatchExact) {
  test::ScratchDir dir("fast_paths_blend");
  const CameraModel cam = CameraModel::pinhole(200, 160, 170, 170);
  test::Scene scene;
  scene.planes.push_back(test::fronto_plane(1.6, 170, 4, 7));
  test::write_synth_slab(dir.path() / "a.slab", scene, irregular_views(cam), 1.6, {1.0, 3.0}, false);
  const LightField lf = LightField::open(dir.path() / "a.slab");
  CameraModel nearly = cam;
  nearly.dist = {1e-13, 0, 0, 0, 0};  // the exact path, rays unchanged to 1e-13 px
  ASSERT_TRUE(nearly.has_distortion());
  for (int k : {2, 4, 6}) {
    // Off the camera plane, rotated: rankings change across the image.
    Rigid3 T = Rigid3::Identity();
    T.linear() = (Eigen::AngleAxisd(0.15, Vec3::UnitZ()) * Eigen::AngleAxisd(0.05, Vec3::UnitY())).toRotationMatrix();
    T.translation() = Vec3(0.013, 0.021, 0.02);
    RenderOptions o;
    o.method = Method::kBlend;
    o.k = k;
    const NovelView fast = render_view(lf, cam, T, o), exact = render_view(lf, nearly, T, o);
    std::size_t differ = 0, covered = 0;
    for (std::size_t i = 0; i < fast.coverage.size(); ++i) {
      differ += fast.coverage[i] != exact.coverage[i];
      covered += fast.coverage[i] != 0;
    }
    // Near a change of ranking the two may disagree on which views see the
    // point, so that one fills a pixel from the nearest data: rarely.
    EXPECT_LE(differ, covered / 500) << "k = " << k;
    double worst = 0;
    for (std::size_t i = 0; i < fast.rgb.size(); ++i) worst = std::max(worst, double(std::abs(fast.rgb[i] - exact.rgb[i])));
    const double p = test::psnr(fast, to_image(exact));
    std::printf("blend k=%d: interpolated vs exact penalties %.2f dB, largest difference %.4f (linear), %zu of %zu "
                "pixels' coverage differs\n", k, p, worst, differ, covered);
    EXPECT_GE(p, 55.0) << "k = " << k;
    EXPECT_LE(worst, 0.05) << "k = " << k;
  }
}

TEST(RenderFastPaths, DepthSweepFindsAPlaneBetweenItsSteps) {
  test::ScratchDir dir("fast_paths_depth");
  const CameraModel cam = CameraModel::pinhole(160, 120, 150, 150);
  const double z = 1.83;  // not one of the sweep's depths
  test::Scene scene;
  scene.planes.push_back(test::fronto_plane(z, 150, 3, 5));
  test::write_synth_slab(dir.path() / "a.slab", scene, test::grid_views(5, 5, 0.02, cam), 2.4, {1.0, 3.0}, false, 5, 5);
  const LightField lf = LightField::open(dir.path() / "a.slab");
  Rigid3 T = Rigid3::Identity();
  T.translation() = Vec3(0.007, -0.011, 0.01);
  RenderOptions o;
  o.method = Method::kDepth;
  const NovelView v = render_view(lf, cam, T, o);
  // The output camera looks along +z from z = 0.01: the plane lies at z - 0.01.
  std::vector<double> err;
  for (int y = 12; y < cam.height - 12; ++y)
    for (int x = 16; x < cam.width - 16; ++x) err.push_back(std::abs(v.depth[std::size_t(y) * cam.width + x] - (z - 0.01)));
  std::sort(err.begin(), err.end());
  const double median = err[err.size() / 2], p90 = err[err.size() * 9 / 10];
  std::printf("depth on a plane at %.2f m: median error %.4f m, 90th percentile %.4f m\n", z, median, p90);
  // One sweep step is about 0.086 m of depth here (32 steps uniform in
  // inverse depth over 1-3 m widened by 10 %: 0.026 / m, times z^2). The
  // sweep at every pixel over a 5x5 window measured 0.051 and 0.076 m.
  EXPECT_LE(median, 0.06);
  EXPECT_LE(p90, 0.1);
}

}  // namespace
}  // namespace lfsim::lightfield
