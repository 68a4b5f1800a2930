// Light-field benchmarks (docs/lightfield.md): building a slab from PNG
// files, opening it, and rendering a novel view with each method, for the
// figures of the light-slab targets: 25 views of 1000x1000 on a 5x5 grid,
// a 1000x1000 novel view, on the threads the machine has.
//
//   lfsim_bench --benchmark_filter=LightField
#include <benchmark/benchmark.h>

#include <array>
#include <cmath>
#include <filesystem>
#include <memory>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "lfsim/core/error.h"
#include "lfsim/lightfield/build.h"
#include "lfsim/lightfield/lightfield.h"
#include "lfsim/lightfield/render.h"

namespace fs = std::filesystem;
using namespace lfsim;

namespace {

constexpr int kSize = 1000, kGrid = 5;
constexpr double kSpacing = 0.02, kDepth = 2.0;

// A textured plane at kDepth in front of a 5x5 grid of parallel cameras: each
// image is the texture seen through its pixel centres (exactly, no renderer).
double texture(double u, double v) {
  return 0.5 + 0.2 * std::sin(40 * u) * std::cos(33 * v) + 0.15 * std::sin(150 * u + 90 * v) +
         0.1 * ((int(std::floor(u * 12)) + int(std::floor(v * 12))) % 2);
}

struct Fixture {
  fs::path dir;
  lightfield::Capture capture;
  fs::path slab;
  std::unique_ptr<lightfield::LightField> lf;
  CameraModel camera = CameraModel::pinhole(kSize, kSize, 900, 900);
};

Fixture& fixture() {
  static Fixture f = [] {
    Fixture f;
    f.dir = fs::temp_directory_path() / "lfsim_bench_lightfield";
    fs::create_directories(f.dir);
    f.capture.input = f.dir.string();
    f.capture.input_type = "lfsim-dataset";
    f.capture.poses = "truth";
    for (int r = 0; r < kGrid; ++r)
      for (int c = 0; c < kGrid; ++c) {
        lightfield::PosedView v;
        v.name = "view_" + std::to_string(r * kGrid + c);
        v.camera = f.camera;
        v.T_world_cam = Rigid3::Identity();
        const Vec3 centre((c - 2) * kSpacing, (r - 2) * kSpacing, 0);
        v.T_world_cam.translation() = centre;
        v.image = f.dir / (v.name + ".png");
        if (!fs::exists(v.image)) {
          cv::Mat img(kSize, kSize, CV_8UC3);
          for (int y = 0; y < kSize; ++y)
            for (int x = 0; x < kSize; ++x) {
              const double u = centre.x() + kDepth * (x - f.camera.cx) / f.camera.fx;
              const double w = centre.y() + kDepth * (y - f.camera.cy) / f.camera.fy;
              const std::uint8_t g = lightfield::srgb_encode(static_cast<float>(texture(u, w)));
              img.at<cv::Vec3b>(y, x) = cv::Vec3b(g, static_cast<std::uint8_t>(255 - g), g);
            }
          cv::imwrite(v.image.string(), img);
        }
        f.capture.views.push_back(v);
      }
    f.slab = f.dir / "grid.slab";
    lightfield::BuildOptions o;
    o.focal_depth = kDepth;
    o.quiet = true;
    lightfield::build_slab(f.capture, f.slab, o);
    f.lf = std::make_unique<lightfield::LightField>(lightfield::LightField::open(f.slab));
    return f;
  }();
  return f;
}

void BM_Build(benchmark::State& state) {
  Fixture& f = fixture();
  lightfield::BuildOptions o;
  o.quiet = true;
  if (state.range(0)) o.focal_depth = kDepth;  // 0: the default plane sweep included
  const fs::path out = f.dir / "build.slab";
  for (auto _ : state) lightfield::build_slab(f.capture, out, o);
  fs::remove(out);
}

void BM_Open(benchmark::State& state) {
  Fixture& f = fixture();
  for (auto _ : state) {
    lightfield::LightField lf = lightfield::LightField::open(f.slab);
    benchmark::DoNotOptimize(lf.views().data());
  }
}

void render_bench(benchmark::State& state, lightfield::Method method, bool simd) {
  Fixture& f = fixture();
  lightfield::RenderOptions o;
  o.method = method;
  o.simd = simd;
  std::string label = std::string(lightfield::method_name(o.method)) + (simd ? std::string(" SIMD ") + lightfield::simd_target() : " (scalar kernel)");
  // range(1) = 1: the depth range given around the plane (the slab itself
  // knows none, so the sweep otherwise spans zero disparity to the views'
  // overlap limit).
  if (state.range(1)) {
    o.depth_range = std::array<double, 2>{1.0, 3.0};
    label += ", depth range 1-3 m";
  }
  state.SetLabel(label);
  // Between the four central views, 1 cm towards the plane.
  Rigid3 T = Rigid3::Identity();
  T.translation() = Vec3(0.5 * kSpacing, 0.5 * kSpacing, 0.01);
  try {
    lightfield::render_view(*f.lf, f.camera, T, o);  // warm: pages mapped, lazy indices built
  } catch (const InputError& e) {
    state.SkipWithError(e.what());
    return;
  }
  for (auto _ : state) benchmark::DoNotOptimize(lightfield::render_view(*f.lf, f.camera, T, o).rgb.data());
}

void BM_Render(benchmark::State& state) { render_bench(state, lightfield::all_methods()[state.range(0)], true); }

// The quadrilinear kernel without SIMD (RenderOptions::simd off), for comparison;
// the labels name the SIMD instruction set (lightfield::simd_target()).
void BM_RenderScalar(benchmark::State& state) { render_bench(state, lightfield::Method::kQuadrilinear, false); }

}  // namespace

BENCHMARK(BM_Build)->Name("LightField/BuildFromPng25x1000")->Arg(1)->Arg(0)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(3);
BENCHMARK(BM_Open)->Name("LightField/Open25x1000")->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_Render)->Name("LightField/Render1000")->ArgsProduct({{0, 1, 2, 3, 4, 5}, {0}})->Args({4, 1})->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_RenderScalar)->Name("LightField/Render1000ScalarQuadrilinear")->Args({2, 0})->Unit(benchmark::kMillisecond)->UseRealTime();
