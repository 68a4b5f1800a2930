// AprilTag 3 detection (detect.h): a RAII wrapper that checks its options
// itself (the library prints to stdout and returns nothing when
// misconfigured), the OpenCV pixel convention, mirrored tags found on the
// x-flipped image, and sub-pixel refinement (refine.h).
//
// Pixel convention (docs/conventions.md): the library's corners sit at
// x_cv + 0.5, y_cv + 0.5. On the flipped image (x' = W - 1 - x) the library
// works in flipped pixels, so x_cv = W - 1 - (x_lib' - 0.5) = W - 0.5 - x_lib'
// and y_cv = y_lib - 0.5 (measured in tests/sim/detection_vs_truth_test.cpp).
// A tag seen through a mirror reads correctly on the flipped image and its
// detection corner k there is physical corner k.
#include "lfsim/calib/detect.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>

#include <time.h>
#include <unistd.h>

#include <apriltag/apriltag.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "lfsim/core/apriltag.h"
#include "lfsim/core/error.h"

namespace lfsim::calib {
namespace {

// Same physical quad: every corner of a has a corner of b within tol (the
// direct reading of a mirrored code lists the corners in another order).
bool same_quad(const std::array<Vec2, 4>& a, const std::array<Vec2, 4>& b, double tol) {
  for (const Vec2& p : a) {
    double best = 1e300;
    for (const Vec2& q : b) best = std::min(best, (p - q).norm());
    if (best > tol) return false;
  }
  return true;
}

// CPU time of the calling thread: the per-view parts are timed with it, so
// that a thread waiting for a core on a busy machine does not count.
double thread_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double shortest_side(const std::array<Vec2, 4>& c) {
  double s = 1e300;
  for (int k = 0; k < 4; ++k) s = std::min(s, (c[(k + 1) % 4] - c[k]).norm());
  return s;
}

}  // namespace

void DetectorOptions::Check() const {
  auto bad = [](const std::string& what) { throw InputError("detector options: " + what); };
  try {
    tag_family(family);  // throws for an unknown name, listing the known ones
  } catch (const InputError& e) {
    bad(e.what());
  }
  if (!(decimate >= 1.0 && decimate <= 16.0)) bad("decimate must lie in [1, 16]");
  if (!(sigma >= 0.0 && sigma <= 10.0)) bad("sigma must lie in [0, 10] px");
  if (threads < 0) bad("threads must be >= 0 (0: all cores)");
  // The library's quick-decode table grows combinatorially with the bits;
  // it accepts at most 3.
  if (max_hamming < 0 || max_hamming > 3) bad("max_hamming must lie in [0, 3]");
  refine_options.Check();
}

struct TagDetector::Impl {
  DetectorOptions options;
  std::shared_ptr<apriltag_family_t> family;
  apriltag_detector_t* detector = nullptr;

  struct Raw {
    int id;
    int hamming;
    double margin;
    std::array<Vec2, 4> cv;
    bool mirrored;
  };

  std::vector<Raw> run(const std::uint8_t* data, int width, int height, bool flipped) const {
    // The library only reads through the struct, so it may wrap our buffer.
    image_u8_t im{width, height, width, const_cast<std::uint8_t*>(data)};
    zarray_t* dets = apriltag_detector_detect(detector, &im);
    std::vector<Raw> out;
    for (int i = 0; i < zarray_size(dets); ++i) {
      apriltag_detection_t* d = nullptr;
      zarray_get(dets, i, &d);
      Raw r{d->id, d->hamming, d->decision_margin, {}, flipped};
      for (int k = 0; k < 4; ++k)
        r.cv[k] = flipped ? Vec2(width - 0.5 - d->p[k][0], d->p[k][1] - 0.5) : Vec2(d->p[k][0] - 0.5, d->p[k][1] - 0.5);
      out.push_back(r);
    }
    apriltag_detections_destroy(dets);
    return out;
  }
};

TagDetector::TagDetector(const DetectorOptions& options) : impl_(std::make_unique<Impl>()) {
  options.Check();
  impl_->options = options;
  impl_->family = make_apriltag_family(options.family);
  impl_->detector = apriltag_detector_create();
  if (!impl_->detector) throw InternalError("AprilTag: could not create the detector for " + options.family);
  apriltag_detector_add_family_bits(impl_->detector, impl_->family.get(), options.max_hamming);
  impl_->detector->quad_decimate = static_cast<float>(options.decimate);
  impl_->detector->quad_sigma = static_cast<float>(options.sigma);
  impl_->detector->refine_edges = 1;
  impl_->detector->nthreads = 1;
}

TagDetector::~TagDetector() {
  if (!impl_) return;
  apriltag_detector_destroy(impl_->detector);  // before the family it references (released with impl_)
}

int TagDetector::min_image_side() const {
  return static_cast<int>(std::ceil(impl_->family->total_width * impl_->options.decimate));
}

std::vector<TagDetection> TagDetector::detect(const GreyImage& image, ViewDetections* times) const {
  const std::size_t n = static_cast<std::size_t>(image.width) * image.height;
  if (image.width <= 0 || image.height <= 0 || image.encoded.size() != n)
    throw InputError("detect: image of " + std::to_string(image.width) + " x " + std::to_string(image.height) +
                     " px with " + std::to_string(image.encoded.size()) + " encoded pixels");
  const DetectorOptions& o = impl_->options;
  // No tag fits in fewer pixels than its printed cells, and the library
  // crashes on images only a few pixels high (its threshold tiles).
  const int min_side = min_image_side();
  if (image.width < min_side || image.height < min_side) {
    char decimate[32];
    std::snprintf(decimate, sizeof decimate, "%g", o.decimate);
    throw InputError("image of " + std::to_string(image.width) + " x " + std::to_string(image.height) +
                     " px is too small to hold a " + o.family + " tag: at least " + std::to_string(min_side) +
                     " x " + std::to_string(min_side) + " px (the family's " +
                     std::to_string(impl_->family->total_width) + " cells at decimate " + decimate + ")");
  }
  const double t_library = thread_cpu_seconds();
  std::vector<Impl::Raw> raw = impl_->run(image.encoded.data(), image.width, image.height, false);
  if (o.mirrored) {
    std::vector<std::uint8_t> flipped(n);
    for (int y = 0; y < image.height; ++y) {
      const std::uint8_t* src = image.encoded.data() + static_cast<std::size_t>(y) * image.width;
      std::uint8_t* dst = flipped.data() + static_cast<std::size_t>(y) * image.width;
      std::reverse_copy(src, src + image.width, dst);
    }
    std::vector<Impl::Raw> mirrored = impl_->run(flipped.data(), image.width, image.height, true);
    // The same quad read both ways: the reading with fewer corrected bits
    // wins, a tie keeps neither (a mirrored tagStandard41h12 code can decode
    // directly as a valid id with corrected bits).
    std::vector<char> drop_direct(raw.size(), 0), drop_mirrored(mirrored.size(), 0);
    for (std::size_t i = 0; i < raw.size(); ++i)
      for (std::size_t j = 0; j < mirrored.size(); ++j) {
        const double tol = std::max(3.0, 0.1 * shortest_side(raw[i].cv));
        if (!same_quad(raw[i].cv, mirrored[j].cv, tol)) continue;
        if (raw[i].hamming <= mirrored[j].hamming) drop_mirrored[j] = 1;
        if (mirrored[j].hamming <= raw[i].hamming) drop_direct[i] = 1;
      }
    std::vector<Impl::Raw> kept;
    for (std::size_t i = 0; i < raw.size(); ++i)
      if (!drop_direct[i]) kept.push_back(raw[i]);
    for (std::size_t j = 0; j < mirrored.size(); ++j)
      if (!drop_mirrored[j]) kept.push_back(mirrored[j]);
    raw.swap(kept);
  }
  const double t_refine = thread_cpu_seconds();
  RefineOptions refine_options = o.refine_options;
  std::vector<TagDetection> out;
  out.reserve(raw.size());
  for (const Impl::Raw& r : raw) {
    TagDetection d;
    d.id = r.id;
    d.family = o.family;
    d.mirrored = r.mirrored;
    d.corners_library = r.cv;
    d.corners = r.cv;
    d.hamming = r.hamming;
    d.decision_margin = r.margin;
    if (!o.refine) {
      d.refine_note = "refinement off (--no-refine)";
    } else if (image.linear.empty()) {
      d.refine_note = "no linear image to refine on";
    } else if (std::optional<RefinedQuad> q = refine_quad(image, r.cv, refine_options, &d.refine_note)) {
      d.corners = q->corners;
      d.edge_rms_px = q->edge_rms_px;
      d.corner_cov_unit = q->corner_cov_unit;
      d.refined = true;
    }
    out.push_back(d);
  }
  if (times) {
    times->library_seconds = t_refine - t_library;
    times->refine_seconds = thread_cpu_seconds() - t_refine;
  }
  // Deterministic order: direct before mirrored, then id, then position.
  std::sort(out.begin(), out.end(), [](const TagDetection& a, const TagDetection& b) {
    if (a.mirrored != b.mirrored) return !a.mirrored;
    if (a.id != b.id) return a.id < b.id;
    if (a.corners_library[0].x() != b.corners_library[0].x()) return a.corners_library[0].x() < b.corners_library[0].x();
    return a.corners_library[0].y() < b.corners_library[0].y();
  });
  return out;
}

std::vector<ViewDetections> detect_views(const Dataset& dataset, const DetectorOptions& options, bool quiet,
                                         ViewImages* images) {
  options.Check();
  std::vector<ViewDetections> out(dataset.views.size());
  if (dataset.views.empty()) return out;
  const bool progress = !quiet && isatty(STDERR_FILENO);
  std::atomic<std::size_t> done{0};
  std::mutex print_mutex;
  tbb::enumerable_thread_specific<std::unique_ptr<TagDetector>> detectors;
  tbb::task_arena arena(options.threads > 0 ? options.threads : tbb::task_arena::automatic);
  arena.execute([&] {
    tbb::parallel_for(std::size_t{0}, dataset.views.size(), [&](std::size_t i) {
      std::unique_ptr<TagDetector>& det = detectors.local();
      if (!det) det = std::make_unique<TagDetector>(options);
      const ViewInfo& view = dataset.views[i];
      const auto t0 = std::chrono::steady_clock::now();
      const double c0 = thread_cpu_seconds();
      const GreyImage image = images ? grey_image(images->get(i), dataset.images, view.image)
                                     : load_grey(view.image, dataset.images);
      ViewDetections& v = out[i];
      v.view = view.name;
      v.read_seconds = thread_cpu_seconds() - c0;
      try {
        v.tags = det->detect(image, &v);
      } catch (const InputError& e) {
        throw InputError(view.image.string() + ": " + e.what());
      }
      v.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const std::size_t k = ++done;
      if (progress) {
        std::lock_guard<std::mutex> lock(print_mutex);
        std::fprintf(stderr, "\rdetect %zu/%zu views", k, dataset.views.size());
        if (k == dataset.views.size()) std::fprintf(stderr, "\n");
        std::fflush(stderr);
      }
    });
  });
  return out;
}

}  // namespace lfsim::calib
