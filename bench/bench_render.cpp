// Renderer benchmarks (Google Benchmark). Speeds are reported against a
// baseline measured in the same run:
//  - the aov pass against raw Embree on the same scene and the same rays,
//    single rays against rtcIntersect1, 16-ray packets against rtcIntersect16
//    (one thread each: a per-core comparison), run one after the other
//    (ratios printed at the end) and interleaved pass by pass (AovVsEmbree:
//    robust to other work on the machine);
//  - whole renders (tagroom 1280x960 16 spp auto; cornellbox 600x600 path
//    64 spp) in seconds per image on all cores.
// Run: build/bench/lfsim_bench [--benchmark_filter=...]
#include <cmath>
#include <cstdio>
#include <ctime>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <benchmark/benchmark.h>
#include <embree3/rtcore.h>

#include "lfsim/render/integrators.h"
#include "lfsim/render/renderer.h"
#include "lfsim/render/scene.h"

using namespace lfsim;
using namespace lfsim::render;

namespace {

struct PrimaryRays {
  std::unique_ptr<Scene> scene;
  std::vector<RTCRayHit> single;
  std::vector<RTCRayHit16> packets;
  struct alignas(64) Valid { int v[16]; };  // rtcIntersect16 needs 64-byte alignment
  std::vector<Valid> valid;
  std::size_t count = 0;
};

// The tag room and its pixel-centre rays in the aov pass's order: 32x32
// tiles, 4x4 pixel blocks inside a tile (one 16-ray packet each).
PrimaryRays& primary_rays() {
  static PrimaryRays p = [] {
    PrimaryRays r;
    r.scene = load_scene("tagroom");
    const Sensor& s = r.scene->sensor();
    const int W = s.film.width, H = s.film.height, ts = 32;
    std::vector<Ray> rays;
    for (int ty = 0; ty < H; ty += ts)
      for (int tx = 0; tx < W; tx += ts)
        for (int by = ty; by < std::min(ty + ts, H); by += 4)
          for (int bx = tx; bx < std::min(tx + ts, W); bx += 4)
            for (int y = by; y < std::min(by + 4, H); ++y)
              for (int x = bx; x < std::min(bx + 4, W); ++x)
                if (auto ray = s.ray_for_pixel_centre(x, y)) rays.push_back(*ray);
    r.count = rays.size();
    for (const Ray& ray : rays) {
      RTCRayHit h{};
      h.ray.org_x = static_cast<float>(ray.o.x());
      h.ray.org_y = static_cast<float>(ray.o.y());
      h.ray.org_z = static_cast<float>(ray.o.z());
      h.ray.dir_x = static_cast<float>(ray.d.x());
      h.ray.dir_y = static_cast<float>(ray.d.y());
      h.ray.dir_z = static_cast<float>(ray.d.z());
      h.ray.tnear = 0;
      h.ray.tfar = std::numeric_limits<float>::infinity();
      h.ray.mask = 0xFFFFFFFFu;
      h.hit.geomID = RTC_INVALID_GEOMETRY_ID;
      r.single.push_back(h);
    }
    for (std::size_t start = 0; start < rays.size(); start += 16) {
      RTCRayHit16 pk{};
      PrimaryRays::Valid v{};
      for (int k = 0; k < 16; ++k) {
        const std::size_t i = std::min(start + k, rays.size() - 1);
        const RTCRayHit& h = r.single[i];
        v.v[k] = start + k < rays.size() ? -1 : 0;
        pk.ray.org_x[k] = h.ray.org_x, pk.ray.org_y[k] = h.ray.org_y, pk.ray.org_z[k] = h.ray.org_z;
        pk.ray.dir_x[k] = h.ray.dir_x, pk.ray.dir_y[k] = h.ray.dir_y, pk.ray.dir_z[k] = h.ray.dir_z;
        pk.ray.tnear[k] = 0;
        pk.ray.tfar[k] = std::numeric_limits<float>::infinity();
        pk.ray.mask[k] = 0xFFFFFFFFu;
        pk.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
      }
      r.packets.push_back(pk);
      r.valid.push_back(v);
    }
    return r;
  }();
  return p;
}

// The raw-Embree baseline: the rays traced with nothing else, one call per
// ray or per 16-ray packet.
void trace_raw(const PrimaryRays& p, std::vector<RTCRayHit>& rays) {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  for (RTCRayHit& h : rays) rtcIntersect1(p.scene->embree_scene(), &ctx, &h);
}
void trace_raw(const PrimaryRays& p, std::vector<RTCRayHit16>& packets) {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  for (std::size_t i = 0; i < packets.size(); ++i)
    rtcIntersect16(p.valid[i].v, p.scene->embree_scene(), &ctx, &packets[i]);
}

void BM_EmbreeRaw_Single(benchmark::State& state) {
  PrimaryRays& p = primary_rays();
  std::vector<RTCRayHit> work = p.single;
  for (auto _ : state) {
    state.PauseTiming();
    work = p.single;
    state.ResumeTiming();
    trace_raw(p, work);
    benchmark::DoNotOptimize(work.data());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * p.count));
}

void BM_EmbreeRaw_Packet16(benchmark::State& state) {
  PrimaryRays& p = primary_rays();
  std::vector<RTCRayHit16> work = p.packets;
  for (auto _ : state) {
    state.PauseTiming();
    work = p.packets;
    state.ResumeTiming();
    trace_raw(p, work);
    benchmark::DoNotOptimize(work.data());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * p.count));
}

void aov_pass(benchmark::State& state, bool packets) {
  PrimaryRays& p = primary_rays();
  auto integrator = make_aov(packets);
  RenderOptions opt;
  opt.threads = 1;
  opt.progress = false;
  RenderResult result;  // reused across iterations, as a rig's views reuse it
  render_into(*p.scene, *integrator, opt, result);
  for (auto _ : state) {
    render_into(*p.scene, *integrator, opt, result);
    benchmark::DoNotOptimize(result.image.data.data());
  }
  state.SetItemsProcessed(static_cast<std::int64_t>(state.iterations() * p.count));
}
void BM_AovPass_Single(benchmark::State& state) { aov_pass(state, false); }
void BM_AovPass_Packet16(benchmark::State& state) { aov_pass(state, true); }

// The same comparison with the two passes interleaved, each timed on this
// thread's CPU clock: on a machine shared with other work, both see the
// same conditions. Reports aov_vs_embree = Embree's time / the aov pass's
// time (the ratio of their ray rates).
double thread_seconds() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}
void interleaved(benchmark::State& state, bool packets) {
  PrimaryRays& p = primary_rays();
  auto integrator = make_aov(packets);
  RenderOptions opt;
  opt.threads = 1;
  opt.progress = false;
  RenderResult result;
  render_into(*p.scene, *integrator, opt, result);
  std::vector<RTCRayHit> single = p.single;
  std::vector<RTCRayHit16> work = p.packets;
  double embree_s = 0, aov_s = 0;
  for (auto _ : state) {
    if (packets) work = p.packets;
    else single = p.single;
    const double t0 = thread_seconds();
    if (packets) trace_raw(p, work);
    else trace_raw(p, single);
    const double t1 = thread_seconds();
    render_into(*p.scene, *integrator, opt, result);
    const double t2 = thread_seconds();
    embree_s += t1 - t0;
    aov_s += t2 - t1;
    benchmark::DoNotOptimize(work.data());
    benchmark::DoNotOptimize(single.data());
    benchmark::DoNotOptimize(result.image.data.data());
  }
  state.counters["aov_vs_embree"] = embree_s / aov_s;
  state.counters["embree_ms"] = 1e3 * embree_s / state.iterations();
  state.counters["aov_ms"] = 1e3 * aov_s / state.iterations();
}
void BM_AovVsEmbree_Single(benchmark::State& state) { interleaved(state, false); }
void BM_AovVsEmbree_Packet16(benchmark::State& state) { interleaved(state, true); }

void whole_render(benchmark::State& state, const char* scene_name, const char* integrator, int spp) {
  SceneOptions so;
  so.integrator_override = integrator;
  so.spp_override = spp;
  auto scene = load_scene(scene_name, so);
  RenderOptions opt;
  opt.progress = false;
  for (auto _ : state) {
    const RenderResult r = lfsim::render::render(*scene, opt);
    state.counters["Mrays_per_s"] = r.rays / r.seconds / 1e6;
    state.counters["Msamples_per_s"] = r.samples / r.seconds / 1e6;
    state.SetLabel(r.reason);
  }
}
void BM_Render_Tagroom_1280x960_16spp_auto(benchmark::State& s) { whole_render(s, "tagroom", "auto", 16); }
void BM_Render_Cornellbox_600x600_64spp_path(benchmark::State& s) { whole_render(s, "cornellbox", "path", 64); }

BENCHMARK(BM_EmbreeRaw_Single)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_AovPass_Single)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_EmbreeRaw_Packet16)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_AovPass_Packet16)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_AovVsEmbree_Single)->Unit(benchmark::kMillisecond)->MinTime(4.0);
BENCHMARK(BM_AovVsEmbree_Packet16)->Unit(benchmark::kMillisecond)->MinTime(4.0);
BENCHMARK(BM_Render_Tagroom_1280x960_16spp_auto)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_Render_Cornellbox_600x600_64spp_path)->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();

// Prints the ratios of each aov pass to its raw-Embree baseline after the run.
class RatioReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    ConsoleReporter::ReportRuns(runs);
    for (const Run& r : runs) {
      auto it = r.counters.find("items_per_second");
      if (it != r.counters.end()) rate_[r.benchmark_name()] = it->second.value;
    }
  }
  void Finalize() override {
    ConsoleReporter::Finalize();
    auto ratio = [&](const char* a, const char* b) {
      if (rate_.count(a) && rate_.count(b))
        std::printf("ratio %s / %s = %.3f  (%.2f vs %.2f Mrays/s)\n", a, b, rate_[a] / rate_[b], rate_[a] / 1e6,
                    rate_[b] / 1e6);
    };
    ratio("BM_AovPass_Single/min_time:2.000", "BM_EmbreeRaw_Single/min_time:2.000");
    ratio("BM_AovPass_Packet16/min_time:2.000", "BM_EmbreeRaw_Packet16/min_time:2.000");
  }

 private:
  std::map<std::string, double> rate_;
};

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 2;
  RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  return 0;
}
