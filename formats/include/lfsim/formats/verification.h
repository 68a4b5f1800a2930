// verification.json (format "lfsim-verification", version 1;
// docs/calibration.md): a calibration's errors against truth, the honesty
// of its stated uncertainty and each threshold with its verdict. Written by
// `lfsim verify`; the light-field module reads the verdict. One reader, one
// writer. Values that could not be computed (no data) are null (nullopt).
#pragma once

#include <cstddef>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "lfsim/core/json.h"

namespace lfsim::formats {

struct ErrorSpread {  // median, 95th percentile, maximum
  std::optional<double> median, p95, max;
};
struct ErrorRange {  // median, maximum
  std::optional<double> median, max;
};

struct ViewError {
  std::string name, status;
  std::optional<double> rotation_error_deg, translation_error_mm, rms_px, mahalanobis_d2;
};

struct FacetError {
  int id = -1;
  std::string status;
  std::optional<double> normal_error_deg, offset_error_mm;
};

struct PoseErrors {
  int views = 0, without_pose = 0;
  std::map<std::string, int> status;  // views per calibration status
  ErrorSpread rotation_deg, translation_mm;
  std::vector<ViewError> per_view;
};

struct IntrinsicsErrors {
  std::optional<double> focal_error_percent, cx_error_px, cy_error_px;
};

struct FacetErrors {
  ErrorRange normal_error_deg, offset_error_mm;
  int wrong_facet_assignments = 0;
  std::vector<FacetError> per_facet;
};

struct CornerErrors {
  std::optional<double> refined_median, refined_p95, library_median, library_p95;
  std::size_t corners = 0;
};

struct DetectionErrors {
  int eligible = 0, recalled = 0;
  std::optional<double> recall;
  int false_detections = 0;
  CornerErrors corner_error_px;
};

// Pose errors against the 6-DoF covariance: chi-square(6) distances.
struct MahalanobisCheck {
  std::size_t poses = 0;
  double mean_d2 = 0;  // expected 6
  double within_68 = 0, within_95 = 0, within_99_7 = 0;
};

// Normalised errors (error / stated sigma) of one group of components;
// an honest Gaussian covariance gives 68.27 / 95.45 / 99.73 %.
struct SigmaCheck {
  std::size_t components = 0;
  std::optional<double> within_1_sigma, within_2_sigma, within_3_sigma;
  std::optional<MahalanobisCheck> mahalanobis;
};

struct UncertaintyCheck {
  SigmaCheck poses, intrinsics, facets;
  std::string note;
};

// Statistics of one error as evo reports them (RMSE, mean, median, population
// std, min, max); null with no errors.
struct ErrorStatistics {
  std::size_t count = 0;
  std::optional<double> rmse, mean, median, std, min, max;
};

// `verify --poses`: another program's poses, their matching to the views and
// the trajectory metrics as evo defines them (docs/calibration.md,
// "Verifying another tracker").
struct TrajectoryErrors {
  std::string poses_file;
  std::string format;       // tum, euroc, colmap, lfsim
  std::string format_note;  // how the format was decided
  std::string matching;     // how poses were matched to views
  int views = 0, matched = 0;
  std::string alignment;    // none, se3, sim3
  Mat4 T_truth_estimate = Mat4::Identity();  // the alignment [s R, t; 0 1]
  double scale = 1;
  ErrorStatistics ate_translation_m, ate_rotation_deg;
  std::string rpe_unit = "frames";  // frames or m
  double rpe_delta = 1;
  ErrorStatistics rpe_translation_m, rpe_rotation_deg;
};

// `verify --detections`: whose corners the detection errors judge.
struct ExternalDetectionsInfo {
  std::string file;
  std::string pixel_convention;  // opencv or plus-half
  int detections = 0;
  std::string corner_order = "lfsim";  // lfsim or aruco
};

struct Verification {
  bool passed = false;
  std::vector<std::string> failures;
  std::vector<std::string> calibrations;                  // the calibration files pooled
  std::map<std::string, std::optional<double>> thresholds;  // nullopt: not checked
  PoseErrors poses;
  std::optional<IntrinsicsErrors> intrinsics;  // when the intrinsics were estimated
  std::optional<FacetErrors> facets;           // mirror arrays
  double reprojection_rms_px = 0;
  DetectionErrors detection;
  UncertaintyCheck uncertainty;
  std::optional<TrajectoryErrors> trajectory;               // with --poses
  std::optional<ExternalDetectionsInfo> external_detections;  // with --detections
};

Verification read_verification(const std::filesystem::path& file);
Verification verification_from_json(const Json& j, const std::string& file);

Json to_json(const Verification& verification);
void write_verification(const std::filesystem::path& file, const Verification& verification);

}  // namespace lfsim::formats
