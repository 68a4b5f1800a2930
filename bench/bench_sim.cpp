// Simulation throughput: views of one rig, split into the fixed cost paid
// once (scene load, BVH build, ground truth) and the cost per view.
//   BM_Simulate_Scaling/N: N views of a tagroom grid at 320x240, direct, 4 spp.
//   BM_Simulate_TagroomGrid_1280x960_16spp_auto: 5 of the 25 tagroom-grid views
//     (shard 1/5), the rig's own settings; counters give views/s.
//   BM_Simulate_TagroomMirrors: the one tagroom-mirrors image.
#include <benchmark/benchmark.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "lfsim/sim/rig.h"
#include "lfsim/sim/simulate.h"

namespace fs = std::filesystem;
using namespace lfsim;

namespace {

fs::path scratch(const std::string& name) {
  const fs::path p = fs::temp_directory_path() / ("lfsim_bench_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  return p;
}

void run(benchmark::State& state, const sim::Rig& rig, int shard, int shard_count) {
  double setup = 0, per_view = 0;
  int views = 0;
  for (auto _ : state) {
    const fs::path out = scratch(rig.name);
    sim::SimulateOptions o;
    o.output = out;
    o.shard = shard;
    o.shard_count = shard_count;
    o.quiet = true;
    const sim::SimulateReport r = sim::simulate(rig, o);
    setup = r.setup_s;
    views = r.views_rendered;
    per_view = r.render_s / std::max(1, r.views_rendered);
    fs::remove_all(out);
  }
  state.counters["views"] = views;
  state.counters["setup_s"] = setup;
  state.counters["s_per_view"] = per_view;
  state.counters["views_per_s"] = per_view > 0 ? 1 / per_view : 0;
}

void BM_Simulate_Scaling(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const int cols = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(n))));
  const int rows = (n + cols - 1) / cols;
  const fs::path dir = scratch("rig");
  fs::create_directories(dir);
  const fs::path file = dir / "scaling.yaml";
  std::ofstream(file) << "scene: tagroom\nrender: {spp: 4, integrator: direct, seed: 1}\n"
                         "camera: {width: 320, height: 240, fx: 205, fy: 205, dist: [-0.08, 0.02, 0, 0, 0]}\n"
                         "path: {type: grid, rows: " << rows << ", columns: " << cols
                      << ", spacing: 0.02, centre: [0, 1.45, 1.35], target: [0, 0.95, -0.6]}\n";
  sim::Rig rig = sim::load_rig(file.string());
  rig.views.resize(n);
  run(state, rig, 1, 1);
  fs::remove_all(dir);
}

void BM_Simulate_TagroomGrid_1280x960_16spp_auto(benchmark::State& state) {
  run(state, sim::load_rig("tagroom-grid"), 1, 5);
}

void BM_Simulate_TagroomMirrors(benchmark::State& state) { run(state, sim::load_rig("tagroom-mirrors"), 1, 1); }

}  // namespace

BENCHMARK(BM_Simulate_Scaling)->Arg(1)->Arg(4)->Arg(9)->Arg(100)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_Simulate_TagroomGrid_1280x960_16spp_auto)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_Simulate_TagroomMirrors)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
