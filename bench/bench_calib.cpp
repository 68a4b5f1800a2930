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
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <map>
#include <thread>
#include <unistd.h>

#include <apriltag/apriltag.h>
#include <apriltag/tag36h11.h>
#include <opencv2/imgcodecs.hpp>

#include "lfsim/calib/calibrate.h"
#include "lfsim/calib/verify.h"
#include "lfsim/core/json.h"
#include "lfsim/formats/dataset.h"
#include "lfsim/formats/truth.h"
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

}  // namespace

BENCHMARK(BM_Calibrate100Views)->Name("Calib/Calibrate100Views")->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_BundleAdjust)->Name("Calib/BundleAdjust")->Unit(benchmark::kSecond)->Iterations(1)->UseRealTime();
BENCHMARK(BM_SpeedVsError)
    ->Name("Calib/SpeedVsError")
    ->ArgsProduct({{1, 2, 3}, {1, 0}})
    ->Unit(benchmark::kSecond)
    ->Iterations(1)
    ->UseRealTime();
