// Calibration throughput and accuracy on datasets written by the test-only
// image synthesiser (tests/support/synth_dataset.h): the 3.2 m tag room
// (room_tags(15, 0.16), room_views(n, 1.8)), 1280x960, Gaussian pixel filter
// (sigma 0.6 px, 4x4 samples), 1 % noise. Datasets are written once per run
// into a temp folder (not timed) and removed at exit.
//   Calib/Calibrate100Views: calibrate() on 100 views (2 detector threads, 2
//     bundle threads, no overlays), per-stage times; baseline: the AprilTag
//     library alone (apriltag_detector_detect, tag36h11, quad_decimate 1,
//     nthreads 2, refine_edges 1) over the same 100 PNGs read with cv::imread.
//     library_detect_s times the detect calls only (library_imread_s is the
//     decode), whereas detection_s includes lfsim's own PNG load. Then verify():
//     pose errors and corner errors (refined, library) against truth.
//   Calib/BundleAdjust: calibrate() twice on 30 views, intrinsics fixed (taken
//     from dataset.json) and estimated; the bundle stage time of each.
//   Calib/SpeedVsError/<decimate>/<refine>: 20 views; per_image_ms is the
//     detection stage (PNG load + detection + refinement) per image.
//   Calib/CalibrateVsLibrary: rendered images (the tag room, 100 views on an
//     orbit, 1280x960, `direct` at 4 spp; kRenderedRig), rendered once into
//     <temp>/lfsim_bench_calib_cache/orbit100 and kept there for later runs
//     (a changed rig text renders again). Each iteration runs, back to
//     back, the AprilTag library alone and then calibrate() as
//     `lfsim calibrate -t 2` runs it (overlays and calibration.json written
//     into a temp folder). The library's baseline detects the very 8-bit
//     images calibrate gives it (load_grey, decoded before timing) with
//     calibrate's settings (family, max_hamming, quad_decimate, quad_sigma,
//     refine_edges 1) on 2 threads, two ways: one detector with nthreads 2
//     over the images in turn, and 2 TBB workers with a detector each
//     (nthreads 1, as calibrate runs it); library_s is the faster.
//     ratio = calibrate_s / library_s (target <= 1.5); cpu_ratio the same
//     for process CPU time; *_no_overlays for calibrate --no-overlays;
//     cpu_over_own_library: calibrate's CPU time over the CPU time of the
//     library's detection inside it (StageTimes::Parts), the measure a busy
//     machine disturbs least (both parts of one run). The
//     argument is the number of rounds (library, library, calibrate,
//     calibrate --no-overlays, back to back); each time is the fastest of
//     its rounds. The stage times and their parts (StageTimes::Parts) are
//     those of the fastest calibrate, also printed as its summary.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <fstream>
#include <sstream>
#include <thread>
#include <sys/resource.h>
#include <unistd.h>

#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
#include <opencv2/imgcodecs.hpp>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "lfsim/calib/calibrate.h"
#include "lfsim/calib/verify.h"
#include "lfsim/core/apriltag.h"
#include "lfsim/core/json.h"
#include "lfsim/formats/dataset.h"
#include "lfsim/formats/truth.h"
#include "lfsim/sim/rig.h"
#include "lfsim/sim/simulate.h"
#include "synth_dataset.h"

namespace fs = std::filesystem;
using namespace lfsim;
using namespace lfsim::calib;

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

double jd(const Json& j) { return j.is_number() ? j.get<double>() : NAN; }

CameraModel room_camera() {
  CameraModel c = CameraModel::pinhole(1280, 960, 820, 820);
  c.dist = {-0.08, 0.02, 0, 0, 0};
  return c;
}

// Temp datasets, written on first use and removed when the program exits.
struct Datasets {
  fs::path root = fs::temp_directory_path() / ("lfsim_bench_calib_" + std::to_string(::getpid()));
  std::map<int, fs::path> by_views;
  ~Datasets() {
    std::error_code ec;
    fs::remove_all(root, ec);
  }
};
Datasets& datasets() {
  static Datasets d;
  return d;
}

// The synthesiser is serial; the views are split into two halves written in
// parallel into part folders and merged (dataset.json views, truth.json views
// and observations, images). Each half has its own noise seed.
fs::path room_dataset(int views) {
  Datasets& d = datasets();
  if (auto it = d.by_views.find(views); it != d.by_views.end()) return it->second;
  const fs::path folder = d.root / ("room" + std::to_string(views));
  fs::remove_all(folder);
  const CameraModel cam = room_camera();
  const auto tags = test::room_tags(15, 0.16);
  const auto all = test::room_views(views, 1.8);
  test::SynthDatasetOptions o;
  o.image.filter = test::PixelFilter::kGaussian;
  o.image.gaussian_sigma_px = 0.6;
  o.image.samples = 4;
  o.image.noise_sigma = 0.01;

  constexpr int kParts = 2;
  std::vector<std::thread> workers;
  for (int p = 0; p < kParts; ++p) {
    const std::size_t a = all.size() * p / kParts, b = all.size() * (p + 1) / kParts;
    workers.emplace_back([&, p, a, b] {
      test::SynthDatasetOptions po = o;
      po.image.seed = o.image.seed + 7919u * p;
      const std::vector<test::SynthView> part(all.begin() + a, all.begin() + b);
      test::write_synth_dataset(folder / ("part" + std::to_string(p)), cam, part, tags, po);
    });
  }
  for (std::thread& t : workers) t.join();

  fs::create_directories(folder / "images");
  formats::Dataset ds;
  formats::Truth truth;
  for (int p = 0; p < kParts; ++p) {
    const fs::path pf = folder / ("part" + std::to_string(p));
    const formats::Dataset pds = formats::read_dataset(pf);
    const formats::Truth ptruth = formats::read_truth(pf).value();
    if (p == 0) {
      ds = pds;
      truth = ptruth;
    } else {
      ds.views.insert(ds.views.end(), pds.views.begin(), pds.views.end());
      truth.views.insert(truth.views.end(), ptruth.views.begin(), ptruth.views.end());
      truth.observations.insert(truth.observations.end(), ptruth.observations.begin(), ptruth.observations.end());
    }
    for (const fs::directory_entry& e : fs::directory_iterator(pf / "images"))
      fs::rename(e.path(), folder / "images" / e.path().filename());
    fs::remove_all(pf);
  }
  formats::write_dataset(folder, ds);
  formats::write_truth(folder, truth);
  d.by_views[views] = folder;
  return folder;
}

using test::quiet_options;

VerifyResult verify_quiet(const fs::path& ds) {
  VerifyOptions vo;
  vo.quiet = true;
  return verify(ds, vo);
}

// The AprilTag library on its own over the dataset's images, in dataset order.
struct LibraryTiming {
  double imread_s = 0, detect_s = 0;
  int detections = 0;
};
LibraryTiming library_detect(const fs::path& folder) {
  const formats::Dataset ds = formats::read_dataset(folder);
  LibraryTiming out;
  auto t0 = Clock::now();
  std::vector<cv::Mat> images;
  for (const formats::ViewInfo& v : ds.views)
    images.push_back(cv::imread((folder / v.file).string(), cv::IMREAD_GRAYSCALE));
  out.imread_s = since(t0);

  apriltag_family_t* family = tag36h11_create();
  apriltag_detector_t* det = apriltag_detector_create();
  apriltag_detector_add_family(det, family);
  det->quad_decimate = 1.0f;
  det->nthreads = 2;
  det->refine_edges = 1;
  t0 = Clock::now();
  for (cv::Mat& m : images) {
    image_u8_t im{m.cols, m.rows, static_cast<int32_t>(m.step[0]), m.data};
    zarray_t* dets = apriltag_detector_detect(det, &im);
    out.detections += zarray_size(dets);
    apriltag_detections_destroy(dets);
  }
  out.detect_s = since(t0);
  apriltag_detector_destroy(det);
  tag36h11_destroy(family);
  return out;
}

void BM_Calibrate100Views(benchmark::State& state) {
  const int n = 100;
  const fs::path ds = room_dataset(n);
  const CalibrateOptions o = quiet_options();
  CalibrationReport rep;
  for (auto _ : state) rep = calibrate(ds, o);
  const LibraryTiming lib = library_detect(ds);
  const VerifyResult r = verify_quiet(ds);
  const Json& p = r.verification["poses"];
  const Json& d = r.verification["detection"];

  state.counters["views_ok"] = rep.views_ok;
  state.counters["total_s"] = rep.times.total();
  state.counters["detection_s"] = rep.times.detection;
  state.counters["pnp_s"] = rep.times.pnp;
  state.counters["bundle_s"] = rep.times.bundle;
  state.counters["per_image_ms"] = 1e3 * rep.times.total() / std::max(1, rep.views);
  state.counters["library_imread_s"] = lib.imread_s;
  state.counters["library_detect_s"] = lib.detect_s;
  state.counters["detection_over_library"] = lib.detect_s > 0 ? rep.times.detection / lib.detect_s : NAN;
  state.counters["detections"] = rep.detections;
  state.counters["library_detections"] = lib.detections;
  state.counters["rotation_median_deg"] = jd(p["rotation_deg"]["median"]);
  state.counters["translation_median_mm"] = jd(p["translation_mm"]["median"]);
  state.counters["corner_refined_median_px"] = jd(d["corner_error_px"]["refined_median"]);
  state.counters["corner_library_median_px"] = jd(d["corner_error_px"]["library_median"]);
}

void BM_BundleAdjust(benchmark::State& state) {
  const fs::path ds = room_dataset(30);
  CalibrationReport fixed, with;
  for (auto _ : state) {
    CalibrateOptions o = quiet_options();
    fixed = calibrate(ds, o);
    o.estimate_intrinsics = true;
    with = calibrate(ds, o);
  }
  state.counters["bundle_s_fixed_intrinsics"] = fixed.times.bundle;
  state.counters["bundle_s_with_intrinsics"] = with.times.bundle;
  state.counters["intrinsics_s"] = with.times.intrinsics;
  state.counters["rms_px_fixed"] = fixed.rms_px;
  state.counters["rms_px_with"] = with.rms_px;
}

void BM_SpeedVsError(benchmark::State& state) {
  const fs::path ds = room_dataset(20);
  CalibrateOptions o = quiet_options();
  o.detector.decimate = static_cast<double>(state.range(0));
  o.detector.refine = state.range(1) != 0;
  CalibrationReport rep;
  for (auto _ : state) rep = calibrate(ds, o);
  const VerifyResult r = verify_quiet(ds);
  const Json& p = r.verification["poses"];
  const Json& d = r.verification["detection"];
  state.counters["per_image_ms"] = 1e3 * rep.times.detection / std::max(1, rep.views);
  state.counters["total_s"] = rep.times.total();
  state.counters["corner_median_px"] = jd(d["corner_error_px"]["refined_median"]);
  state.counters["rotation_median_deg"] = jd(p["rotation_deg"]["median"]);
  state.counters["translation_median_mm"] = jd(p["translation_mm"]["median"]);
  state.counters["recall"] = jd(d["recall"]);
}

// The rendered capture of Calib/CalibrateVsLibrary.
constexpr const char* kRenderedRig =
    "# tagroom-orbit100: 100 views on an arc around the table, rising and rolling (-20 to 20 deg), 1280x960, "
    "direct lighting at 4 spp\n"
    "parameters: {views: 100, spp: 4}\n"
    "scene: tagroom\n"
    "render: {spp: $spp, integrator: direct, seed: 2}\n"
    "path:\n"
    "  type: orbit\n"
    "  target: [0, 1.0, -0.7]\n"
    "  radius: 2.0\n"
    "  views: $views\n"
    "  azimuth_deg: [-35, 35]\n"
    "  elevation_deg: [15, 30]\n"
    "  roll_deg: [-20, 20]\n";

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

// The cached rendered dataset: rendered (or a killed render resumed) when
// dataset.json is missing; rendered anew when the rig text changed.
fs::path rendered_dataset() {
  const fs::path cache = fs::temp_directory_path() / "lfsim_bench_calib_cache";
  const fs::path rig_file = cache / "orbit100.yaml", folder = cache / "orbit100";
  fs::create_directories(cache);
  if (!fs::exists(rig_file) || read_text(rig_file) != kRenderedRig) {
    fs::remove_all(folder);
    std::ofstream(rig_file, std::ios::binary) << kRenderedRig;
  }
  if (fs::exists(folder / "dataset.json")) return folder;
  sim::SimulateOptions so;
  so.output = folder;
  so.threads = 2;
  so.quiet = true;
  std::fprintf(stderr, "rendering %s (100 views, minutes; cached for later runs)\n", folder.string().c_str());
  sim::simulate(sim::load_rig(rig_file.string()), so);
  return folder;
}

double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_stime.tv_sec + 1e-6 * (u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

// One AprilTag detector with calibrate's settings (detect.cpp).
struct LibraryDetector {
  std::shared_ptr<apriltag_family_t> family;
  apriltag_detector_t* det = nullptr;
  LibraryDetector(const DetectorOptions& o, int nthreads) : family(make_apriltag_family(o.family)) {
    det = apriltag_detector_create();
    apriltag_detector_add_family_bits(det, family.get(), o.max_hamming);
    det->quad_decimate = static_cast<float>(o.decimate);
    det->quad_sigma = static_cast<float>(o.sigma);
    det->refine_edges = 1;
    det->nthreads = nthreads;
  }
  ~LibraryDetector() { apriltag_detector_destroy(det); }
  int detect(const GreyImage& g) const {
    image_u8_t im{g.width, g.height, g.width, const_cast<std::uint8_t*>(g.encoded.data())};
    zarray_t* dets = apriltag_detector_detect(det, &im);
    const int n = zarray_size(dets);
    apriltag_detections_destroy(dets);
    return n;
  }
};

struct Timed {
  double wall = 0, cpu = 0;
  int detections = 0;
};

// The library over `images` on `threads` threads: one detector with
// nthreads = threads (workers = false), or `threads` TBB workers with one
// single-threaded detector each. The detectors are made before timing.
Timed library_pass(const std::vector<GreyImage>& images, const DetectorOptions& o, int threads, bool workers) {
  Timed t;
  if (!workers) {
    const LibraryDetector det(o, threads);
    const double c0 = cpu_seconds();
    const auto t0 = Clock::now();
    for (const GreyImage& g : images) t.detections += det.detect(g);
    t.wall = since(t0);
    t.cpu = cpu_seconds() - c0;
    return t;
  }
  tbb::task_arena arena(threads);
  std::vector<std::unique_ptr<LibraryDetector>> dets;
  for (int i = 0; i < threads; ++i) dets.push_back(std::make_unique<LibraryDetector>(o, 1));
  std::vector<int> found(images.size(), 0);
  const double c0 = cpu_seconds();
  const auto t0 = Clock::now();
  arena.execute([&] {
    tbb::parallel_for(std::size_t{0}, images.size(), [&](std::size_t i) {
      found[i] = dets[static_cast<std::size_t>(tbb::this_task_arena::current_thread_index())]->detect(images[i]);
    });
  });
  t.wall = since(t0);
  t.cpu = cpu_seconds() - c0;
  for (int n : found) t.detections += n;
  return t;
}

void BM_CalibrateVsLibrary(benchmark::State& state) {
  constexpr int kThreads = 2;
  const fs::path ds = rendered_dataset();
  const fs::path out = datasets().root / "vs_library";
  fs::create_directories(out);
  CalibrateOptions o;  // as `lfsim calibrate -t 2 -o ... --overlay ...` sets them
  o.quiet = true;
  o.detector.threads = kThreads;
  o.bundle.threads = kThreads;
  o.output = out / "calibration.json";
  o.overlay_dir = out / "overlay";
  // The detector settings calibrate uses on this dataset.
  const Dataset dataset = load_dataset(ds);
  DetectorOptions lib = o.detector;
  lib.family = dataset.default_family;
  std::vector<GreyImage> images;
  for (const ViewInfo& v : dataset.views) images.push_back(load_grey(v.image, dataset.images));

  // Rounds of the four runs back to back; each time is the fastest of its
  // rounds (the machine is shared: the minimum is the least disturbed).
  const int rounds = static_cast<int>(state.range(0));
  Timed one, workers, cal, bare;
  CalibrationReport rep, rep_bare;
  const auto keep_min = [](Timed& best, const Timed& t) {
    if (best.wall == 0 || t.wall < best.wall) best = t;
  };
  for (auto _ : state) {
    for (int r = 0; r < rounds; ++r) {
      keep_min(one, library_pass(images, lib, kThreads, false));
      keep_min(workers, library_pass(images, lib, kThreads, true));
      for (const bool overlays : {true, false}) {
        CalibrateOptions oo = o;
        oo.overlays = overlays;
        Timed t;
        const double c0 = cpu_seconds();
        const auto t0 = Clock::now();
        CalibrationReport r = calibrate(ds, oo);
        t.wall = since(t0);
        t.cpu = cpu_seconds() - c0;
        Timed& best = overlays ? cal : bare;
        if (best.wall == 0 || t.wall < best.wall) (overlays ? rep : rep_bare) = r;
        keep_min(best, t);
      }
    }
  }
  const Timed& base = one.wall <= workers.wall ? one : workers;
  const StageTimes& t = rep.times;
  state.counters["views"] = rep.views;
  state.counters["views_ok"] = rep.views_ok;
  state.counters["detections"] = rep.detections;
  state.counters["library_detections"] = base.detections;
  state.counters["library_nthreads2_s"] = one.wall;
  state.counters["library_workers2_s"] = workers.wall;
  state.counters["library_s"] = base.wall;
  state.counters["calibrate_s"] = cal.wall;
  state.counters["calibrate_no_overlays_s"] = bare.wall;
  state.counters["ratio"] = cal.wall / base.wall;
  state.counters["ratio_no_overlays"] = bare.wall / base.wall;
  state.counters["cpu_ratio"] = cal.cpu / base.cpu;
  state.counters["cpu_ratio_no_overlays"] = bare.cpu / base.cpu;
  state.counters["detection_s"] = t.detection;
  state.counters["pnp_s"] = t.pnp;
  state.counters["bundle_s"] = t.bundle;
  state.counters["write_s"] = t.write;
  state.counters["read_cpu_s"] = t.parts.read_cpu;
  state.counters["library_cpu_s"] = t.parts.library_cpu;
  state.counters["refine_cpu_s"] = t.parts.refine_cpu;
  state.counters["encoding_check_s"] = t.parts.encoding_check;
  state.counters["solves"] = t.parts.solves;
  state.counters["solve_s"] = t.parts.solve;
  state.counters["covariance_s"] = t.parts.covariance;
  state.counters["overlays_s"] = t.parts.overlays;
  state.counters["json_s"] = t.parts.json;
  state.counters["overlays_cpu_s"] = t.parts.overlays_cpu;
  state.counters["library_cpu_baseline_s"] = base.cpu;
  state.counters["calibrate_cpu_s"] = cal.cpu;
  // Within the one calibrate run: its CPU time over its own AprilTag CPU
  // time (both under the same load), with and without the overlays' part.
  state.counters["cpu_over_own_library"] = t.parts.cpu / t.parts.library_cpu;
  state.counters["cpu_over_own_library_no_overlays"] = (t.parts.cpu - t.parts.overlays_cpu) / t.parts.library_cpu;
  std::printf("Calib/CalibrateVsLibrary (fastest of %d rounds): library %.2f s, CPU %.2f s (nthreads 2: %.2f s, "
              "2 workers: %.2f s), calibrate %.2f s, CPU %.2f s (ratio %.2f, CPU ratio %.2f), without overlays %.2f s, "
              "CPU %.2f s (ratio %.2f, CPU ratio %.2f); within calibrate: CPU / its AprilTag CPU %.2f, "
              "less the overlays %.2f\n%s\n",
              rounds, base.wall, base.cpu, one.wall, workers.wall, cal.wall, cal.cpu, cal.wall / base.wall,
              cal.cpu / base.cpu, bare.wall, bare.cpu, bare.wall / base.wall, bare.cpu / base.cpu,
              t.parts.cpu / t.parts.library_cpu, (t.parts.cpu - t.parts.overlays_cpu) / t.parts.library_cpu,
              rep.summary(false).c_str());
}

}  // namespace

BENCHMARK(BM_CalibrateVsLibrary)
    ->Name("Calib/CalibrateVsLibrary")
    ->Arg(3)  // rounds
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->UseRealTime();
BENCHMARK(BM_Calibrate100Views)->Name("Calib/Calibrate100Views")->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_BundleAdjust)->Name("Calib/BundleAdjust")->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_SpeedVsError)
    ->Name("Calib/SpeedVsError")
    ->ArgsProduct({{1, 2, 3}, {1, 0}})
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->UseRealTime();
