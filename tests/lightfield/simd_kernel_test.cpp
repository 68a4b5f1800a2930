// The SIMD quadrilinear and nearest kernels against the scalar ones, on
// every Highway target this CPU supports: the same pixels served and the same
// values to the last bit, on random poses over a synthetic 5x5 slab (with a
// masked patch and a distorted view, so every fallback is taken) and over
// views narrower than a vector's span; results independent of the thread
// count; and exactness at the captured poses.
#include <gtest/gtest.h>

// As lightfield/CMakeLists.txt compiles the kernel: with AVX-512 VBMI.
#define HWY_WANT_AVX3_DL
#include <hwy/targets.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>

#include "lfsim/formats/slab.h"
#include "lfsim/lightfield/build.h"
#include "lfsim/lightfield/lightfield.h"
#include "lfsim/lightfield/render.h"
#include "scratch_dir.h"

namespace lfsim::lightfield {
namespace {

constexpr int kGrid = 5;
constexpr double kSpacing = 0.02, kDepth = 2.0;

// Texture of the plane z = kDepth (as bench/bench_lightfield.cpp): smooth
// waves, a fine grating and a checkerboard's sharp edges.
double texture(double u, double v) {
  return 0.5 + 0.2 * std::sin(40 * u) * std::cos(33 * v) + 0.15 * std::sin(150 * u + 90 * v) +
         0.1 * ((int(std::floor(u * 12)) + int(std::floor(v * 12))) % 2);
}

Vec3 centre_of(int r, int c) { return Vec3((c - 2) * kSpacing, (r - 2) * kSpacing, 0); }

// A 5x5 grid of parallel pinhole views on the plane z = 0 looking along +z at
// the textured plane, each image the texture through its pixel centres,
// focal plane at the texture's depth. Options: view 0 distorted (its cells
// leave the row kernels), a patch of the central view masked (alpha 0).
// Views of kW x kH pixels (default 200 x 160, focal length 0.9 kW).
LightField grid_slab(const test::ScratchDir& dir, const std::string& name, bool distorted_corner, bool masked_patch,
                     int kW = 200, int kH = 160) {
  const double kF = 0.9 * kW;
  formats::SlabHeader h;
  h.planes.focal_depth = kDepth;
  h.planes.focal_depth_source = "option";
  std::vector<Vec2> st;
  for (int r = 0; r < kGrid; ++r)
    for (int c = 0; c < kGrid; ++c) {
      formats::SlabView v;
      v.name = "v" + std::to_string(r * kGrid + c);
      v.camera = CameraModel::pinhole(kW, kH, kF, kF);
      if (distorted_corner && r == 0 && c == 0) v.camera.dist[0] = 0.05;
      v.T_world_cam.translation() = centre_of(r, c);
      v.st = centre_of(r, c).head<2>();
      st.push_back(v.st);
      h.views.push_back(v);
    }
  h.grid = find_grid(st);
  EXPECT_TRUE(h.grid.has_value());
  h.provenance.input_type = "test";
  const formats::SlabHeader copy = h;
  const auto path = dir.path() / (name + ".slab");
  formats::write_slab(path, h, std::vector<bool>(h.views.size(), false),
                      [&](std::size_t i, std::uint8_t* rgba, float*) {
                        const CameraModel& cam = copy.views[i].camera;
                        const Vec3 o = copy.views[i].T_world_cam.translation();
                        for (int y = 0; y < kH; ++y)
                          for (int x = 0; x < kW; ++x) {
                            std::uint8_t* p = rgba + (std::size_t(y) * kW + x) * 4;
                            const double u = o.x() + kDepth * (x - cam.cx) / cam.fx;
                            const double w = o.y() + kDepth * (y - cam.cy) / cam.fy;
                            const std::uint8_t g = srgb_encode(static_cast<float>(texture(u, w)));
                            const bool hole = masked_patch && i == 12 && x >= kW * 9 / 20 && x < kW * 11 / 20 &&
                                              y >= kH * 7 / 16 && y < kH * 17 / 32;
                            p[0] = g;
                            p[1] = static_cast<std::uint8_t>(255 - g);
                            p[2] = static_cast<std::uint8_t>((g * 7) & 255);
                            p[3] = hole ? 0 : 255;
                          }
                      });
  return LightField::open(path);
}

Rigid3 pose(const Vec3& c, const Mat3& R) {
  Rigid3 T = Rigid3::Identity();
  T.linear() = R;
  T.translation() = c;
  return T;
}

// Whether the kernel vectorises on this CPU.
bool avx512() { return (hwy::SupportedTargets() & (HWY_AVX3 | HWY_AVX3_DL)) != 0; }

NovelView render(const LightField& lf, const CameraModel& cam, const Rigid3& T, Method m, bool simd, int threads) {
  RenderOptions o;
  o.method = m;
  o.simd = simd;
  o.threads = threads;
  return render_view(lf, cam, T, o);
}

// PSNR of an 8-bit sRGB encoding of `view` against the view's stored codes.
double psnr_against_captured(const NovelView& v, const ViewData& captured, bool* bit_exact) {
  double se = 0;
  *bit_exact = true;
  for (int i = 0; i < v.width * v.height; ++i)
    for (int c = 0; c < 3; ++c) {
      const int a = srgb_encode(v.rgb[3 * i + c]), b = captured.rgba[4 * i + c];
      se += double(a - b) * (a - b);
      if (a != b) *bit_exact = false;
    }
  const double mse = se / (3.0 * v.width * v.height);
  return mse == 0 ? 999 : 10 * std::log10(255.0 * 255.0 / mse);
}

// Renders random poses of `lf` with and without SIMD on every target; the
// output cameras are `scale` times the views' size.
void expect_simd_equals_scalar(const LightField& lf, Method method, double scale, double min_simd_fraction) {
  const std::vector<std::int64_t> targets = hwy::SupportedAndGeneratedTargets();
  ASSERT_FALSE(targets.empty());
  int vector_targets = 0;
  for (const std::int64_t target : targets) {
    hwy::SetSupportedTargetsForTest(target);
    std::mt19937 rng(15);
    std::uniform_real_distribution<double> st(-0.05, 0.05), z(-0.05, 0.1), angle(-0.12, 0.12);
    std::uint64_t simd_pixels = 0, pixels = 0, differing = 0, coverage_differs = 0;
    float max_diff = 0;
    for (int trial = 0; trial < 12; ++trial) {
      const Mat3 R = (Eigen::AngleAxisd(angle(rng), Vec3::UnitZ()) * Eigen::AngleAxisd(angle(rng), Vec3::UnitY()) *
                      Eigen::AngleAxisd(angle(rng), Vec3::UnitX()))
                         .toRotationMatrix();
      const Rigid3 T = pose(Vec3(st(rng), st(rng), z(rng)), R);
      const CameraModel cam = CameraModel::pinhole(int(scale * (171 + trial)), int(scale * 133), scale * (140 + 5 * trial),
                                                   scale * 150);
      const NovelView a = render(lf, cam, T, method, true, 2);
      const NovelView b = render(lf, cam, T, method, false, 2);
      ASSERT_EQ(a.rgb.size(), b.rgb.size());
      for (std::size_t i = 0; i < a.rgb.size(); ++i) {
        max_diff = std::max(max_diff, std::abs(a.rgb[i] - b.rgb[i]));
        if (std::memcmp(&a.rgb[i], &b.rgb[i], sizeof(float)) != 0) ++differing;
      }
      for (std::size_t i = 0; i < a.coverage.size(); ++i) coverage_differs += a.coverage[i] != b.coverage[i];
      EXPECT_EQ(b.simd_pixels, 0u);
      simd_pixels += a.simd_pixels;
      pixels += a.coverage.size();
    }
    const std::string name = std::string(hwy::TargetName(target)) + " " + method_name(method);
    EXPECT_EQ(differing, 0u) << name << ": max |SIMD - scalar| = " << max_diff;
    EXPECT_LE(max_diff, 1e-5f) << name;
    EXPECT_EQ(coverage_differs, 0u) << name;
    std::printf("%-20s SIMD served %.1f %% of %llu pixels, max |SIMD - scalar| = %g\n", name.c_str(),
                100.0 * simd_pixels / pixels, static_cast<unsigned long long>(pixels), max_diff);
    if (target == HWY_AVX3 || target == HWY_AVX3_DL) {
      ++vector_targets;
      // Many pixels of these poses (the others see past the grid or the
      // views' borders) lie in one cell with their vector neighbours: the
      // comparison above is about the SIMD kernel's values.
      EXPECT_GT(simd_pixels, min_simd_fraction * pixels) << name;
    } else {
      EXPECT_EQ(simd_pixels, 0u) << name << ": the kernel vectorises with AVX-512 only";
    }
  }
  hwy::SetSupportedTargetsForTest(0);
  if (vector_targets == 0) std::printf("no AVX-512 on this CPU: the SIMD kernel was not exercised\n");
}

TEST(SimdKernel, EqualsTheScalarKernelBitForBitOnEveryTarget) {
  test::ScratchDir dir("simd_kernel");
  const LightField lf = grid_slab(dir, "grid", true /* distorted view 0 */, true /* masked patch */);
  expect_simd_equals_scalar(lf, Method::kQuadrilinear, 1, 0.25);
  expect_simd_equals_scalar(lf, Method::kNearest, 1, 0.25);
}

// Views narrower than a vector's span of pixels: the contiguous loads must
// not leave the image (and the gathers take over).
TEST(SimdKernel, EqualsTheScalarKernelOnTinyViews) {
  test::ScratchDir dir("simd_tiny");
  const LightField lf = grid_slab(dir, "tiny", false, true, 14, 10);
  expect_simd_equals_scalar(lf, Method::kQuadrilinear, 0.3, 0.01);
  expect_simd_equals_scalar(lf, Method::kNearest, 0.3, 0.01);
}

TEST(SimdKernel, ResultIsIndependentOfTheThreadCount) {
  test::ScratchDir dir("simd_threads");
  const LightField lf = grid_slab(dir, "grid", false, true);
  const Rigid3 T = pose(Vec3(0.013, -0.007, 0.02), Eigen::AngleAxisd(0.05, Vec3(0.3, 1, 0.2).normalized()).toRotationMatrix());
  const CameraModel cam = CameraModel::pinhole(257, 190, 200, 200);
  for (Method m : {Method::kQuadrilinear, Method::kNearest}) {
    const NovelView one = render(lf, cam, T, m, true, 1);
    if (avx512()) {
      EXPECT_GT(one.simd_pixels, one.coverage.size() / 2) << method_name(m);
    }
    for (int threads : {2, 3, 7}) {
      const NovelView n = render(lf, cam, T, m, true, threads);
      EXPECT_EQ(std::memcmp(one.rgb.data(), n.rgb.data(), one.rgb.size() * sizeof(float)), 0)
          << method_name(m) << ", " << threads << " threads";
      EXPECT_EQ(one.coverage, n.coverage) << method_name(m) << ", " << threads << " threads";
      EXPECT_EQ(one.simd_pixels, n.simd_pixels);
    }
  }
}

TEST(SimdKernel, CapturedPosesReproduceTheirImages) {
  test::ScratchDir dir("simd_captured");
  const LightField lf = grid_slab(dir, "grid", false, false);
  for (int v : {12, 6, 18, 0, 24}) {
    const ViewData& view = lf.views()[v];
    const Rigid3 T = pose(view.centre, view.R_cam_world.transpose());
    const NovelView q = render(lf, view.camera, T, Method::kQuadrilinear, true, 2);
    bool exact = false;
    const double db = psnr_against_captured(q, view, &exact);
    EXPECT_GE(db, 50) << "view " << v;
    if (avx512()) {
      EXPECT_GT(q.simd_pixels, q.coverage.size() / 2) << "view " << v;
    }
    // nearest: bit-exact, SIMD on or off.
    const NovelView n = render(lf, view.camera, T, Method::kNearest, true, 2);
    const NovelView ns = render(lf, view.camera, T, Method::kNearest, false, 2);
    EXPECT_EQ(n.rgb, ns.rgb);
    if (avx512()) {
      EXPECT_GT(n.simd_pixels, n.coverage.size() / 2) << "view " << v;
    }
    psnr_against_captured(n, view, &exact);
    EXPECT_TRUE(exact) << "nearest at view " << v;
    psnr_against_captured(ns, view, &exact);
    EXPECT_TRUE(exact) << "nearest (scalar) at view " << v;
    std::printf("view %2d: quadrilinear %.1f dB (SIMD %.1f %%), nearest bit-exact (SIMD %.1f %%)\n", v, db,
                100.0 * q.simd_pixels / q.coverage.size(), 100.0 * n.simd_pixels / n.coverage.size());
  }
}

}  // namespace
}  // namespace lfsim::lightfield
