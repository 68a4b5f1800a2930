// AprilTag 3 detection (RAII wrapper), conversion to the OpenCV pixel
// convention, mirrored tags, and sub-pixel refinement (refine.h).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "lfsim/calib/dataset.h"
#include "lfsim/calib/refine.h"
#include "lfsim/calib/types.h"

namespace lfsim::calib {

struct DetectorOptions {
  std::string family = "tag36h11";
  // quad_decimate: detect quads on an image decimated by this factor. Faster,
  // loses small tags; corners come from refinement at full resolution anyway.
  double decimate = 1.0;
  // quad_sigma: Gaussian blur (px) before quad detection; helps noisy images.
  double sigma = 0.0;
  // Worker threads for a batch of images (0: all cores); one detector per thread.
  int threads = 0;
  // Largest number of corrected bits accepted (the library's default family
  // setting is 2; 1 rejects most false decodes of mirrored codes).
  int max_hamming = 2;
  // Also search the x-flipped image for mirrored tags (mirror-array captures).
  bool mirrored = false;
  // Sub-pixel refinement of the corners (refine.h); off: the library's corners.
  bool refine = true;
  RefineOptions refine_options;
  void Check() const;  // throws InputError
};

// One AprilTag library detector (not thread-safe: use one per thread).
class TagDetector {
 public:
  explicit TagDetector(const DetectorOptions& options);
  ~TagDetector();
  TagDetector(const TagDetector&) = delete;
  TagDetector& operator=(const TagDetector&) = delete;

  // All tags in one image: direct ones, and mirrored ones when
  // options.mirrored. Where the same quad decodes both ways (a mirrored
  // tagStandard41h12 code can decode as a valid id with corrected bits) the
  // reading with fewer corrected bits wins; ties keep neither.
  // Throws InputError for an image narrower or lower than min_image_side().
  // With `times`, its library_seconds and refine_seconds are set.
  std::vector<TagDetection> detect(const GreyImage& image, ViewDetections* times = nullptr) const;
  // The family's printed width in cells times the decimation, in pixels: no
  // tag fits in a smaller image.
  int min_image_side() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Detects every view of a dataset in parallel (one detector per thread),
// with a progress bar on a terminal unless quiet. Output order = views order.
// The images come from `images` when given (decoded once for the whole run),
// else each is read with load_grey.
std::vector<ViewDetections> detect_views(const Dataset& dataset, const DetectorOptions& options,
                                         bool quiet, ViewImages* images = nullptr);

}  // namespace lfsim::calib
