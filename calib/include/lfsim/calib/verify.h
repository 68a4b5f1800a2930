// `lfsim verify`: calibration.json against truth.json. Pose, intrinsics and
// facet errors; detection recall, false detections and corner error; and the
// honesty of the stated uncertainty (per component, the fraction of errors
// within 1/2/3 predicted sigma; per pose, the 6-DoF Mahalanobis distance
// against chi-square(6)). Several calibrations of re-noised copies of one
// capture can be pooled to judge the covariance, as mrcal does.
#pragma once

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "lfsim/calib/trajectory.h"
#include "lfsim/core/json.h"
#include "lfsim/formats/external.h"

namespace lfsim::calib {

// Pass/fail limits. Each is checked only when finite; defaults suit the
// built-in rigs rendered for calibration (docs/calibration.md).
struct Thresholds {
  double rotation_deg_median = 0.05;
  double rotation_deg_max = 0.5;
  double translation_mm_median = 1.0;
  double translation_mm_max = 10.0;
  double focal_percent_max = 0.5;        // |fx - fx_true| / fx_true (and fy), when estimated
  double facet_normal_deg_max = 0.1;
  double facet_offset_mm_max = 1.0;
  double reprojection_rms_px_max = 0.5;
  double recall_min = 0.9;               // of eligible truth observations
  double false_detections_max = 0;
  // key=value (keys as above); throws InputError naming `where`.
  void set(const std::string& key, double value, const std::string& where);
  static std::vector<std::string> keys();
  void load(const std::filesystem::path& json_file);  // {"key": value, ...}
};

// Another program's output to judge instead of (or beside) calibration.json
// (docs/calibration.md "Verifying another tracker"). With `poses`, the pose
// errors are those of these poses (after `align`, except for lfsim's own
// calibration.json, judged as verify judges it) and the trajectory metrics
// are reported; with `detections`, the detection errors are those of these
// corners. What is not given is not judged: poses alone skip the detection
// and reprojection checks, detections alone the pose checks.
struct ExternalInputs {
  std::filesystem::path poses;                      // empty: none
  std::optional<formats::PoseFormat> poses_format;  // nullopt: guessed (guess_pose_format)
  double time_tolerance_s = 0.01;  // TUM, EuRoC: |t_pose + offset - t_view| at most this (evo's default)
  double time_offset_s = 0;        // added to the file's timestamps before matching
  Alignment align = Alignment::kSe3;
  RpeOptions rpe;
  std::filesystem::path detections;  // empty: none
  formats::PixelConvention pixel_convention = formats::PixelConvention::kOpenCv;
  bool pixel_convention_given = false;
  formats::CornerOrder corner_order = formats::CornerOrder::kLfsim;
  bool any() const { return !poses.empty() || !detections.empty(); }
  void Check() const;  // InputError naming the option
};

struct VerifyOptions {
  Thresholds thresholds;
  ExternalInputs external;
  std::vector<std::filesystem::path> calibrations;  // empty: <dataset>/calibration.json
  std::filesystem::path output_dir;                 // empty: the dataset folder
  bool quiet = false;
};

struct VerifyResult {
  Json verification;      // what verification.json holds
  std::string table;      // the terminal table
  bool passed = false;
  std::vector<std::string> failures;  // "rotation_deg_median 0.07 > 0.05"
};

// Throws InputError when the dataset has no truth.json (it can be calibrated,
// not verified) or the calibration is missing or malformed.
VerifyResult verify(const std::filesystem::path& dataset_folder, const VerifyOptions& options);

}  // namespace lfsim::calib
