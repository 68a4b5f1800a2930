// The novel-view methods against analytic truth: slabs synthesised from
// scenes of textured planes (lf_fixture.h), rendered at captured and novel
// poses, compared in 8-bit sRGB.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>

#include <opencv2/imgcodecs.hpp>

#include "lf_fixture.h"
#include "lfsim/core/error.h"
#include "lfsim/lightfield/build.h"
#include "lfsim/lightfield/capture.h"
#include "lfsim/render/image_io.h"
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
      if (m == Method::kNearest || m == Method::kNearestKdtree) {
        EXPECT_EQ(p, 99.0) << method_name(m) << ": not bit-exact";
      }
    }
  }
}

// Pixels at least `r` pixels from a depth edge of the truth, inside `mask`.
std::vector<bool> away_from_edges(const Image8& truth, const std::vector<bool>& mask, int r) {
  std::vector<bool> flat = mask;
  for (int y = 0; y < truth.height; ++y)
    for (int x = 0; x < truth.width; ++x)
      for (int dy = -r; dy <= r; ++dy)
        for (int dx = -r; dx <= r; ++dx) {
          const int xx = std::clamp(x + dx, 0, truth.width - 1), yy = std::clamp(y + dy, 0, truth.height - 1);
          if (truth.z[yy * truth.width + xx] != truth.z[y * truth.width + x]) flat[y * truth.width + x] = false;
        }
  return flat;
}

std::vector<bool> covered(const NovelView& v) {
  std::vector<bool> m(v.coverage.size());
  for (std::size_t i = 0; i < m.size(); ++i) m[i] = v.coverage[i] == 255;
  return m;
}

// A textured plane exactly at the focal depth: every view agrees there, so
// interpolating methods are exact up to the image resampling.
TEST(Methods, PlaneAtTheFocalDepthFromNovelPoses) {
  test::ScratchDir dir("methods_plane");
  const CameraModel cam = CameraModel::pinhole(96, 96, 90, 90);
  const Scene scene = single_plane(1.5, 90, 10);
  const auto views = test::grid_views(5, 5, 0.02, cam);
  write_synth_slab(dir.path() / "a.slab", scene, views, 1.5, {1.0, 3.0}, false, 5, 5);
  const LightField lf = LightField::open(dir.path() / "a.slab");
  const auto mask = test::central(cam.width, cam.height, 0.1);
  for (const Rigid3& T : {pose(Vec3(0.005, 0.011, 0)), pose(Vec3(-0.017, -0.002, 0.01)), pose(Vec3(0.031, 0.0, -0.02))}) {
    const Image8 truth = test::render_truth(scene, cam, T);
    std::map<Method, double> p;
    for (Method m : kAll) {
      p[m] = test::psnr(render(lf, m, cam, T), truth, &mask);
      std::printf("at (%.3f, %.3f, %.3f) %-14s %.2f dB\n", T.translation().x(), T.translation().y(), T.translation().z(),
                  method_name(m), p[m]);
    }
    EXPECT_GE(p[Method::kQuadrilinear], 45.0);
    EXPECT_GE(p[Method::kRefocus], 45.0);
    EXPECT_GE(p[Method::kBlend], 45.0);
    EXPECT_GE(p[Method::kDepth], 40.0);
    // The nearest ray is a pixel of a neighbouring view: less sharp.
    EXPECT_LT(p[Method::kNearest], p[Method::kQuadrilinear] - 3);
    // depth with k = 1: the sweep still compares two views, and the nearest
    // view alone, warped by the depth found, is as sharp (not the focal
    // depth given, which is wrong here).
    RenderOptions o;
    o.method = Method::kDepth;
    o.k = 1;
    o.focal_depth = 2.5;
    const double p1 = test::psnr(render_view(lf, cam, T, o), truth, &mask);
    std::printf("  depth, k = 1: %.2f dB\n", p1);
    EXPECT_GE(p1, 45.0);
  }
}

// Distorted input cameras (k1, k2) and a distorted output camera, all
// sampled through their full models.
TEST(Methods, DistortedInputAndOutputCameras) {
  test::ScratchDir dir("methods_distorted");
  CameraModel in = CameraModel::pinhole(96, 80, 85, 85);
  in.dist = {-0.12, 0.03, 0, 0, 0};
  CameraModel outcam = CameraModel::pinhole(80, 80, 70, 70);
  outcam.dist = {0.08, 0, 0.001, -0.001, 0};
  const Scene scene = single_plane(1.2, 85, 10);
  const auto views = test::grid_views(5, 5, 0.02, in);
  write_synth_slab(dir.path() / "a.slab", scene, views, 1.2, {1.0, 3.0}, false, 5, 5);
  const LightField lf = LightField::open(dir.path() / "a.slab");
  // At a captured pose through the input model itself: exact.
  const Image8 own = test::render_truth(scene, in, views[6].T_world_cam);
  for (Method m : kAll) {
    const double p = test::psnr(render(lf, m, in, views[6].T_world_cam), own);
    EXPECT_GE(p, 50.0) << method_name(m);
    if (m == Method::kNearest || m == Method::kNearestKdtree) {
      EXPECT_EQ(p, 99.0) << method_name(m);
    }
  }
  const Rigid3 T = pose(Vec3(0.012, -0.007, 0.005));
  const Image8 truth = test::render_truth(scene, outcam, T);
  const auto mask = test::central(outcam.width, outcam.height, 0.1);
  for (Method m : kAll) {
    const double p = test::psnr(render(lf, m, outcam, T), truth, &mask);
    std::printf("distorted %-14s %.2f dB\n", method_name(m), p);
    if (m != Method::kNearest && m != Method::kNearestKdtree) {
      EXPECT_GE(p, m == Method::kDepth ? 40.0 : 45.0) << method_name(m);
    }
  }
}

// A rotated output camera (roll 30 deg, yaw 10 deg): the 2016 study's
// restriction to cameras looking along the normal is gone. Where the view
// looks past every captured view's footprint it is filled and marked.
TEST(Methods, RotatedOutputCamera) {
  test::ScratchDir dir("methods_rotated");
  const CameraModel cam = CameraModel::pinhole(96, 96, 90, 90);
  const Scene scene = single_plane(1.5, 90, 10);
  const auto views = test::grid_views(5, 5, 0.02, cam);
  write_synth_slab(dir.path() / "a.slab", scene, views, 1.5, {1.0, 3.0}, false, 5, 5);
  const LightField lf = LightField::open(dir.path() / "a.slab");
  const Rigid3 T = pose(Vec3(0.006, -0.004, 0), 30, 10);
  const Image8 truth = test::render_truth(scene, cam, T);
  for (Method m : kAll) {
    const NovelView v = render(lf, m, cam, T);
    const auto cov = covered(v);
    const double frac = double(std::count(cov.begin(), cov.end(), true)) / cov.size();
    const double p = test::psnr(v, truth, &cov);
    std::printf("rotated %-14s %.2f dB over the %.1f %% covered\n", method_name(m), p, 100 * frac);
    EXPECT_GT(frac, 0.6) << method_name(m);
    EXPECT_LT(frac, 1.0) << method_name(m) << ": the yawed view sees past the captured footprints";
    if (m != Method::kNearest && m != Method::kNearestKdtree) {
      EXPECT_GE(p, m == Method::kDepth ? 40.0 : 45.0) << method_name(m);
    }
    // Every pixel filled: the texture is nowhere black.
    for (std::size_t i = 0; i < v.rgb.size(); i += 3)
      ASSERT_GT(v.rgb[i] + v.rgb[i + 1] + v.rgb[i + 2], 0.01f) << method_name(m) << " pixel " << i / 3;
  }
}

// Depth from the slab's depth blocks against the plane sweep.
TEST(Methods, DepthFromTruthAgainstSweep) {
  test::ScratchDir dir("methods_truth");
  const CameraModel cam = CameraModel::pinhole(160, 160, 140, 140);
  const Scene scene = layered_scene(140, 6);
  const auto views = test::grid_views(5, 5, 0.02, cam);
  write_synth_slab(dir.path() / "a.slab", scene, views, 1.8, {1.0, 3.0}, true, 5, 5);
  const LightField lf = LightField::open(dir.path() / "a.slab");
  for (const Rigid3& T : {pose(Vec3(0.007, -0.013, 0)), pose(Vec3(-0.01, 0.004, 0.02))}) {
    const Image8 truth = test::render_truth(scene, cam, T);
    const auto mask = test::central(cam.width, cam.height, 0.1);
    const auto flat = away_from_edges(truth, mask, 3);
    RenderOptions o;
    o.method = Method::kDepth;
    o.threads = 2;
    o.depth_from_truth = true;
    const NovelView vt = render_view(lf, cam, T, o);
    o.depth_from_truth = false;
    const NovelView vs = render_view(lf, cam, T, o);
    ASSERT_EQ(vt.depth.size(), truth.z.size());
    int good_t = 0, good_s = 0, n = 0;
    for (std::size_t p = 0; p < truth.z.size(); ++p) {
      if (!mask[p]) continue;
      ++n;
      good_t += std::abs(vt.depth[p] - truth.z[p]) <= 0.01 * truth.z[p];
      good_s += std::abs(vs.depth[p] - truth.z[p]) <= 0.05 * truth.z[p];
    }
    const double pt = test::psnr(vt, truth, &mask), ps = test::psnr(vs, truth, &mask);
    const double ft = test::psnr(vt, truth, &flat), fs = test::psnr(vs, truth, &flat);
    std::printf("truth depth: %.1f %% within 1 %%, %.2f dB (%.2f dB away from edges); sweep: %.1f %% within 5 %%, %.2f dB "
                "(%.2f dB)\n", 100.0 * good_t / n, pt, ft, 100.0 * good_s / n, ps, fs);
    EXPECT_GE(good_t, 0.98 * n);
    EXPECT_GE(good_s, 0.75 * n);
    // Away from depth edges the depth no longer limits: both at the
    // resampling floor (42-44 dB here). At the edges the views' depth maps
    // are pixel-quantised (a ray within half a pixel of an edge may be given
    // either side), which costs the truth route more than the sweep's blend
    // (reached: 40.1 and 35.8 dB against 38.9 and 38.1 dB).
    EXPECT_GE(ft, 40.0);
    EXPECT_GE(ft, fs - 0.5);
    EXPECT_GE(pt, 34.0);
  }
}

// The same comparison on simulated renders (aov depth layers): a 3x3 grid
// at 2 cm of the tag room; the slab built from the eight outer views, the
// centre view rendered and compared with its image.
TEST(Methods, DepthFromTruthOnASimulatedDataset) {
  test::ScratchDir dir("methods_sim");
  std::ofstream(dir.path() / "rig.yaml")
      << "scene: tagroom\nrender: {spp: 64, integrator: direct, seed: 1}\ncamera: {width: 128, height: 96, fx: 120, fy: 120}\n"
         "path: {type: grid, rows: 3, columns: 3, spacing: 0.02, centre: [0, 1.45, 1.35], target: [0, 0.95, -0.6], "
         "up: [0, 1, 0], aim: parallel}\naov: true\n";
  const auto ds = dir.path() / "ds";
  const test::LfsimRun sim = test::run_lfsim({"simulate", (dir.path() / "rig.yaml").string(), "-o", ds.string(), "-q"},
                                             dir.path() / "sim");
  ASSERT_EQ(sim.exit_code, 0) << sim.err;
  Capture cap = capture_from_dataset(ds, PoseSource::kTruth);
  ASSERT_EQ(cap.views.size(), 9u);
  const std::size_t mid = 4;
  const PosedView centre = cap.views[mid];
  cap.views.erase(cap.views.begin() + mid);
  BuildOptions bo;
  bo.quiet = true;
  const auto slab = dir.path() / "a.slab";
  build_slab(cap, slab, bo);
  const cv::Mat truth_img = cv::imread(centre.image.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(truth_img.empty());
  Image8 truth;
  truth.width = truth_img.cols;
  truth.height = truth_img.rows;
  for (int y = 0; y < truth.height; ++y)
    for (int x = 0; x < truth.width; ++x)
      for (int k = 0; k < 3; ++k) truth.rgb.push_back(truth_img.at<cv::Vec3b>(y, x)[2 - k]);
  const LightField lf = LightField::open(slab);
  RenderOptions o;
  o.method = Method::kDepth;
  o.threads = 2;
  const auto mask = test::central(truth.width, truth.height, 0.1);
  const NovelView vs = render_view(lf, centre.camera, centre.T_world_cam, o);
  o.depth_from_truth = true;
  const NovelView vt = render_view(lf, centre.camera, centre.T_world_cam, o);
  const double ps = test::psnr(vs, truth, &mask), pt = test::psnr(vt, truth, &mask);
  const double pq = test::psnr(render(lf, Method::kQuadrilinear, centre.camera, centre.T_world_cam), truth, &mask);
  const double pn = test::psnr(render(lf, Method::kNearest, centre.camera, centre.T_world_cam), truth, &mask);
  // The depth used against the centre view's own aov depth.
  const render::ImageBuffer aov = render::read_image(*centre.depth_aov);
  const int c = aov.channel("depth");
  ASSERT_GE(c, 0);
  int good_t = 0, good_s = 0, n = 0;
  for (int y = 0; y < truth.height; ++y)
    for (int x = 0; x < truth.width; ++x) {
      const double z = aov.at(c, x, y);
      if (!(z > 0)) continue;
      ++n;
      good_t += std::abs(vt.depth[std::size_t(y) * truth.width + x] - z) <= 0.02 * z;
      good_s += std::abs(vs.depth[std::size_t(y) * truth.width + x] - z) <= 0.05 * z;
    }
  std::printf("simulated 3x3 grid, centre view from the other 8: depth from truth %.2f dB (%.1f %% of depths within 2 %%), "
              "sweep %.2f dB (%.1f %% within 5 %%), quadrilinear %.2f dB, nearest %.2f dB\n",
              pt, 100.0 * good_t / n, ps, 100.0 * good_s / n, pq, pn);
  // Reached: truth 38.9 dB (99.8 % of depths within 2 %), sweep 38.1 dB,
  // quadrilinear 41.9 dB, nearest 37.7 dB. These renders are sharp for
  // their 128x96 pixels, so bilinear resampling dominates: warped by the
  // exact aov depth a neighbour reproduces the centre at only ~40 dB, while
  // the slab's focal depth (2.54 m) happens to give its neighbours a
  // disparity of almost exactly one pixel, where bilinear lookups hit pixel
  // centres (quadrilinear there beats the exact depth).
  EXPECT_GE(good_t, 0.97 * n);
  EXPECT_GE(pt, pn + 0.5);
  EXPECT_GE(ps, pn);
  EXPECT_GE(pt, ps - 0.5);
}

// Refusals and clamps through the command line.
TEST(Methods, CommandLineOptions) {
  test::ScratchDir dir("methods_cli");
  const CameraModel cam = CameraModel::pinhole(32, 24, 30, 30);
  const Scene scene = single_plane(1.5, 30, 6);
  const auto views = test::grid_views(3, 3, 0.02, cam);
  const auto slab = dir.path() / "a.slab";
  write_synth_slab(slab, scene, views, 1.5, {1.0, 3.0}, false, 3, 3);
  formats::NovelCameras cams;
  cams.views.push_back({"", cam, pose(Vec3(0.005, 0.003, 0))});
  formats::write_novel_cameras(dir.path() / "cam.json", cams);
  const auto out = dir.path() / "v.png";
  auto run = [&](std::vector<std::string> extra, const std::string& tag) {
    std::vector<std::string> args = {"lightfield", "render", slab.string(), "-o", out.string(), "--camera",
                                     (dir.path() / "cam.json").string(), "-q"};
    args.insert(args.end(), extra.begin(), extra.end());
    return test::run_lfsim(args, dir.path() / tag);
  };
  const test::LfsimRun truth = run({"--method", "depth", "--depth-from", "truth"}, "truth");
  EXPECT_EQ(truth.exit_code, 2) << truth.err;
  EXPECT_NE(truth.err.find("aov: true"), std::string::npos) << truth.err;
  EXPECT_NE(truth.err.find("a.slab"), std::string::npos) << truth.err;
  EXPECT_FALSE(std::filesystem::exists(out));
  // k above the number of views: all of them.
  for (const char* m : {"blend", "depth"}) {
    const test::LfsimRun r = run({"--method", m, "--k", "30"}, std::string("k_") + m);
    EXPECT_EQ(r.exit_code, 0) << m << ": " << r.err;
    EXPECT_TRUE(std::filesystem::exists(out)) << m;
    std::filesystem::remove(out);
  }
  const test::LfsimRun ap = run({"--method", "refocus", "--aperture", "0.05"}, "aperture");
  EXPECT_EQ(ap.exit_code, 0) << ap.err;
  // The library's own refusals: the ray tree's memory limit.
  const LightField lf = LightField::open(slab);
  RenderOptions o;
  o.method = Method::kNearestKdtree;
  o.max_memory = 1000;
  try {
    render_view(lf, cam, views[0].T_world_cam, o);
    ADD_FAILURE() << "the ray tree was built above its memory limit";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("GiB"), std::string::npos) << e.what();
  }
  o.max_memory = 0;  // the limit did not poison the light field: built on the next call
  const NovelView v = render_view(lf, cam, views[0].T_world_cam, o);
  EXPECT_EQ(v.uncovered, 0u);
  o.method = Method::kDepth;
  o.depth_from_truth = true;
  EXPECT_THROW(render_view(lf, cam, views[0].T_world_cam, o), InputError);
}

// An irregular capture (no grid: views jittered off a 5x5 lattice, some
// tilted), where quadrilinear goes through the Delaunay triangulation and
// blend is at home.
TEST(Methods, IrregularCapture) {
  test::ScratchDir dir("methods_irregular");
  const CameraModel cam = CameraModel::pinhole(192, 192, 180, 180);
  auto views = test::grid_views(5, 5, 0.02, cam);
  for (std::size_t i = 0; i < views.size(); ++i) {
    const double a = 0.37 * i, b = 1.3 * i;
    views[i].T_world_cam = pose(views[i].T_world_cam.translation() + Vec3(0.006 * std::sin(a * 7), 0.006 * std::cos(b * 3), 0),
                                3 * std::sin(b), 2 * std::cos(a));
  }
  for (bool layered : {false, true}) {
    const Scene scene = layered ? layered_scene(180, 5) : single_plane(1.5, 180, 10);
    const auto slab = dir.path() / (layered ? "layered.slab" : "plane.slab");
    write_synth_slab(slab, scene, views, 1.5, {1.0, 3.0}, false);
    const LightField lf = LightField::open(slab);
    ASSERT_FALSE(lf.header().grid);
    const Rigid3 T = pose(Vec3(0.003, -0.008, 0.005));
    const Image8 truth = test::render_truth(scene, cam, T);
    const auto mask = test::central(cam.width, cam.height, 0.1);
    std::map<Method, double> p;
    for (Method m : kAll) {
      p[m] = test::psnr(render(lf, m, cam, T), truth, &mask);
      std::printf("irregular, %s: %-14s %.2f dB\n", layered ? "planes at 1-3 m" : "plane at the focal depth", method_name(m), p[m]);
    }
    if (!layered) {
      for (Method m : {Method::kQuadrilinear, Method::kBlend, Method::kRefocus}) EXPECT_GE(p[m], 45.0) << method_name(m);
      EXPECT_GE(p[Method::kDepth], 40.0);
    } else {
      // Reached: nearest 29.4, blend 33.4, quadrilinear 34.1, depth 38.0 dB.
      EXPECT_GE(p[Method::kBlend], p[Method::kNearest] + 3);
      EXPECT_GE(p[Method::kDepth], p[Method::kBlend] + 3);
    }
  }
}

// One view, and two (collinear): every method renders, every pixel filled.
TEST(Methods, OneAndTwoViews) {
  const CameraModel cam = CameraModel::pinhole(40, 30, 36, 36);
  const Scene scene = single_plane(1.5, 36, 8);
  for (int n : {1, 2}) {
    test::ScratchDir dir("methods_few");
    const auto views = test::grid_views(1, n, 0.02, cam);
    write_synth_slab(dir.path() / "a.slab", scene, views, 1.5, {1.0, 3.0}, false);
    const LightField lf = LightField::open(dir.path() / "a.slab");
    const Rigid3 T = pose(Vec3(0.004, 0.003, 0));
    const Image8 truth = test::render_truth(scene, cam, T);
    for (Method m : kAll) {
      const NovelView v = render(lf, m, cam, T);
      for (std::size_t i = 0; i < v.rgb.size(); i += 3)
        ASSERT_GT(v.rgb[i] + v.rgb[i + 1] + v.rgb[i + 2], 0.01f) << n << " views, " << method_name(m) << " pixel " << i / 3;
      // Captured pose: still exact.
      EXPECT_GE(test::psnr(render(lf, m, cam, views[0].T_world_cam), test::render_truth(scene, cam, views[0].T_world_cam)), 50.0)
          << n << " views, " << method_name(m);
    }
  }
}

// The same result whatever the number of threads.
TEST(Methods, IndependentOfThreads) {
  test::ScratchDir dir("methods_threads");
  const CameraModel cam = CameraModel::pinhole(70, 50, 60, 60);
  const Scene scene = layered_scene(60, 5);
  const auto views = test::grid_views(4, 4, 0.02, cam);
  write_synth_slab(dir.path() / "a.slab", scene, views, 1.8, {1.0, 3.0}, true, 4, 4);
  const LightField lf = LightField::open(dir.path() / "a.slab");
  const Rigid3 T = pose(Vec3(0.004, -0.009, 0.01), 5, 3);
  for (Method m : kAll) {
    const NovelView a = render(lf, m, cam, T, {}, 1), b = render(lf, m, cam, T, {}, 2);
    EXPECT_EQ(a.rgb, b.rgb) << method_name(m);
    EXPECT_EQ(a.coverage, b.coverage) << method_name(m);
    EXPECT_EQ(a.depth, b.depth) << method_name(m);
  }
}

// The target scene: a 5x5 grid at 2 cm, 512x512, textured planes at 1, 2 and
// 3 m; novel views inside the grid and one 3 cm towards the scene.
TEST(Methods, GridTarget) {
  test::ScratchDir dir("methods_grid");
  const double fx = 450;
  const CameraModel cam = CameraModel::pinhole(512, 512, fx, fx);
  const Scene scene = layered_scene(fx, 5);
  const auto views = test::grid_views(5, 5, 0.02, cam);
  write_synth_slab(dir.path() / "a.slab", scene, views, 1.8, {1.0, 3.0}, false, 5, 5);
  const LightField lf = LightField::open(dir.path() / "a.slab");
  const std::vector<Rigid3> novel = {pose(Vec3(0.01, 0.01, 0)), pose(Vec3(-0.013, 0.005, 0)), pose(Vec3(0.003, -0.017, 0)),
                                     pose(Vec3(0.004, 0.002, 0.03))};
  std::vector<Image8> truth;
  for (const Rigid3& T : novel) truth.push_back(test::render_truth(scene, cam, T));
  auto mean_psnr = [&](Method m, std::optional<double> focal) {
    double sum = 0;
    for (std::size_t i = 0; i < novel.size(); ++i) {
      const NovelView v = render(lf, m, cam, novel[i], focal);
      const double p = test::psnr(v, truth[i]);
      std::printf("  %s view %zu: %.2f dB\n", method_name(m), i, p);
      sum += p;
    }
    return sum / novel.size();
  };
  double best_quad = 0, best_focal = 0;
  for (int j = 0; j < 7; ++j) {
    const double focal = 1 / (1.0 - j * (1.0 - 1 / 3.0) / 6);
    double sum = 0;
    for (std::size_t i = 0; i < novel.size(); ++i) sum += test::psnr(render(lf, Method::kQuadrilinear, cam, novel[i], focal), truth[i]);
    if (sum / novel.size() > best_quad) best_quad = sum / novel.size(), best_focal = focal;
  }
  const double nearest = mean_psnr(Method::kNearest, {});
  const double blend = mean_psnr(Method::kBlend, best_focal);
  const double refocus = mean_psnr(Method::kRefocus, best_focal);
  const double depth = mean_psnr(Method::kDepth, {});
  std::printf("grid target, mean PSNR: nearest %.2f dB, quadrilinear %.2f dB (best focal depth %.3f m), blend %.2f dB, "
              "refocus %.2f dB, depth %.2f dB\n", nearest, best_quad, best_focal, blend, refocus, depth);
  // Reached here: nearest 24.4, quadrilinear 33.0 (at 2.4 m), depth 38.3 dB.
  EXPECT_GE(depth, 36.0);
  EXPECT_GE(best_quad, nearest + 6);
  EXPECT_GE(blend, nearest + 6);
  EXPECT_GT(depth, best_quad + 3);
}

}  // namespace
}  // namespace lfsim::lightfield
