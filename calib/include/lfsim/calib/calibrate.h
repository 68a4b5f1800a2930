// The calibration pipeline behind `lfsim calibrate`: detection, initial poses,
// intrinsics, bundle adjustment, mirror facets; writes calibration.json and an
// overlay image per view. Never reads truth.json.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "lfsim/calib/bundle.h"
#include "lfsim/calib/dataset.h"
#include "lfsim/calib/detect.h"
#include "lfsim/calib/pnp.h"

namespace lfsim::calib {

struct CalibrateOptions {
  // detector.family empty (the default here): the marker map's default family.
  CalibrateOptions() { detector.family.clear(); }
  DetectorOptions detector;
  BundleOptions bundle;         // loss, derivatives, threads; what is estimated follows the dataset
  bool estimate_intrinsics = false;   // also when dataset.json has a camera
  bool estimate_distortion = true;    // with intrinsics: k1, k2, p1, p2 (k3 only with estimate_k3)
  bool estimate_k3 = false;
  // Refined corners enter the bundle adjustment with the correlation of
  // their side fits (RefinedQuad::corner_cov_unit), not as independent
  // points: the stated covariances are then honest (measured: 1-sigma
  // fractions near 68 % instead of 85 %). false: independent corners.
  bool correlated_corners = true;
  bool overlays = true;               // <overlay_dir>/<view>.png
  double overlay_residual_gain = 50;  // residual vectors drawn this many times longer
  // calibration.json path (default <dataset>/calibration.json). Its folder
  // must exist: calibrate never creates it (InputError naming it).
  std::filesystem::path output;
  // Folder of the overlays (default <dataset>/overlay, wherever `output`
  // goes); created when missing, but its parent must exist.
  std::filesystem::path overlay_dir;
  bool quiet = false;
  // The images' encoding instead of dataset.json images.encoding: "srgb",
  // "linear" or "auto" (docs/dataset.md); empty: the dataset's.
  std::string encoding;
  void Check() const;
};

struct StageTimes {
  double load = 0, detection = 0, pnp = 0, intrinsics = 0, bundle = 0, facets = 0, write = 0;
  double total() const { return load + detection + pnp + intrinsics + bundle + facets + write; }
  // Where the stages above spend their time (not in total(), not in
  // calibration.json; summary() prints them). The per-view parts of
  // detection run on the detector's threads: read_cpu, library_cpu and
  // refine_cpu are those threads' CPU seconds summed over views and
  // detection passes (a thread waiting for a core does not count). cpu is
  // the process's CPU time over the whole calibrate, overlays_cpu over the
  // overlays; the rest are wall times.
  struct Parts {
    int detection_passes = 0;  // 2 when images.encoding "auto" chose another encoding
    int images_decoded = 0;    // image files decoded (ViewImages): once each within its budget
    double read_cpu = 0;       // PNG decode (once per run: ViewImages) and linearisation
    double library_cpu = 0;    // the AprilTag library's detection
    double refine_cpu = 0;     // edge refinement
    double encoding_check = 0; // the encoding check
    int solves = 0;            // bundle adjustments run
    double solve = 0, covariance = 0, refit = 0;  // within bundle
    double overlays = 0, overlays_cpu = 0, json = 0;  // within write
    double cpu = 0;
  } parts;
};

struct CalibrationReport {
  std::filesystem::path calibration_json;
  // views_ok: calibrated and consistent with the noise model; views_inconsistent:
  // calibrated, status inconsistent (docs/calibration.md "Consistency check").
  int views = 0, views_ok = 0, views_inconsistent = 0, detections = 0, mirrored = 0;
  double rms_px = 0;  // NaN: undetermined (nothing solved, or no residual degree of freedom)
  // Empty on success. Otherwise why the calibration failed, with the
  // evident cause: no tag of the marker map detected (the family tried
  // against the detector's others; calibration.json is then not written,
  // calibration_json empty), no view calibrated, or no view consistent.
  // `lfsim calibrate` prints it and exits 1.
  std::string failure;
  StageTimes times;
  std::vector<std::string> warnings;  // also in calibration.json ("warnings", notes and statuses)
  // dataset.json images.encoding "auto": what the encoding check chose and
  // why (docs/calibration.md "Encoding check"); empty otherwise.
  std::string encoding_note;
  // A few lines for the terminal; with_warnings: and "warning: ..." lines.
  std::string summary(bool with_warnings = true) const;
};

// Where calibrate writes: calibration.json (options.output, default
// <dataset>/calibration.json) and the overlays (options.overlay_dir, default
// <dataset>/overlay whatever options.output says). Throws InputError, before
// anything is computed or written, for an output that is a folder or in a
// folder that does not exist (never created), and, with overlays, for an
// overlay folder that is a file or whose parent does not exist.
struct CalibrateOutputs {
  std::filesystem::path json, overlays;
};
CalibrateOutputs calibrate_outputs(const CalibrateOptions& options, const Dataset& dataset);

CalibrationReport calibrate(const std::filesystem::path& dataset_folder, const CalibrateOptions& options);

}  // namespace lfsim::calib
