// calibration.json (format "lfsim-calibration", version 1;
// docs/calibration.md): the estimates of `lfsim calibrate` with their
// covariances and statuses, the detections used and the solver's report.
// One reader, one writer; verify and the light-field module read it here.
//
// The null rule (docs/design.md): an estimate or covariance that is not
// finite is written as null, the entity's status becomes ill_conditioned
// and its note says why. A calibration never states an uncertainty (zero
// or otherwise) that it does not have.
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "lfsim/formats/dataset.h"

namespace lfsim::formats {

using Mat6 = Eigen::Matrix<double, 6, 6>;
using Mat9 = Eigen::Matrix<double, 9, 9>;

// Estimators report status rather than throw when data are merely
// insufficient (STYLE.md): "ok", "ill_conditioned", "insufficient", and,
// for a view whose residuals contradict the corner noise model by orders of
// magnitude (docs/calibration.md "Consistency check"), "inconsistent".
enum class Status { kOk, kIllConditioned, kInsufficient, kInconsistent };
const char* status_name(Status s);
std::optional<Status> status_from_name(const std::string& name);

struct CameraEstimate {
  CameraModel model;
  bool estimated = false;
  std::optional<Status> status;        // with estimated
  std::optional<Mat9> covariance;      // (fx, fy, cx, cy, k1, k2, p1, p2, k3)
  std::optional<std::array<double, 9>> sigma;  // sqrt of the diagonal, same order
  std::string note;
};

// What fixes the world frame: "marker_map" (the poses in dataset.json),
// "tag" (that tag's T_world_tag is the identity) or "board" (that board's
// T_world_board is the identity; it is listed in Calibration::boards).
struct Gauge {
  std::string type = "marker_map";
  int tag = -1;  // with type "tag"
  std::string note;
  std::string board;  // with type "board": the board's name
};

struct ViewEstimate {
  std::string name;
  std::optional<Rigid3> T_world_cam;  // nullopt: no pose
  // Of delta = (omega rad, v m) in the world frame: R_true = Exp(omega) R_est,
  // c_true = c_est + v. Written (as null when absent) with every pose.
  std::optional<Mat6> covariance;
  std::optional<double> sigma_rotation_deg, sigma_position_mm, rms_px;  // with a pose
  Status status = Status::kInsufficient;
  int tags_used = 0;
  bool ippe_ambiguous = false;
  std::string note;
};

// An estimated tag (marker map without poses).
struct TagEstimate {
  int id = -1;
  std::string family;
  double size = 0;
  std::optional<Rigid3> T_world_tag;  // nullopt: never detected
  std::optional<Mat6> covariance;
  Status status = Status::kInsufficient;
  bool gauge = false;  // written as status "gauge"
  std::string note;
};

// A calibration board of dataset.json (docs/calibration.md "Boards"), as a
// tag: its pose, covariance (null: unknown; all zero: held or the gauge)
// and status.
struct BoardEstimate {
  std::string name;
  std::string type;                     // the layout's: "charuco", "checkerboard"
  std::optional<Rigid3> T_world_board;  // nullopt: not estimated (never detected)
  std::optional<Mat6> covariance;       // same convention as a tag's
  Status status = Status::kInsufficient;
  bool gauge = false;  // written as status "gauge"
  std::string note;    // written always (may be empty)
};

// One board found in one view: its inner corners by id, one entry of
// corners_px, reprojected_px and used per id.
struct BoardDetection {
  std::string view;
  std::string board;  // a name of Calibration::boards
  int markers = 0;    // ChArUco: markers detected
  std::vector<int> ids;
  std::vector<Vec2> corners_px;
  std::vector<std::optional<Vec2>> reprojected_px;  // nullopt: not reprojected
  std::vector<bool> used;
  std::string note;  // non-empty: why the detection is left out
};

struct FacetEstimate {
  int id = -1;
  std::optional<Plane> plane;              // nullopt: not estimated
  std::optional<Eigen::Matrix4d> covariance;  // (nx, ny, nz, d)
  std::optional<double> sigma_normal_deg, sigma_offset_mm;
  Status status = Status::kInsufficient;
  std::string note;
};

struct Detection {
  std::string view;
  int tag = -1;
  std::string family;
  bool mirrored = false;
  int facet = -1;  // -1: direct or unassigned
  std::array<Vec2, 4> corners_px{}, library_corners_px{};
  std::array<std::optional<Vec2>, 4> reprojected_px;
  bool refined = false;
  std::string refine_note;  // not refined: why (empty when refined)
  int hamming = 0;
  double decision_margin = 0;
  bool used = false;
  bool rejected_as_outlier = false;
};

// Corner noise of one class of detections (refined or library corners, a
// range of the shortest tag side).
struct NoiseClass {
  std::string corners;  // "refined" or "library"
  double shortest_side_px_from = 0;
  std::optional<double> shortest_side_px_to;  // nullopt: unbounded
  int detections = 0;
  std::optional<double> sigma_px;  // nullopt: no detections
};

struct SolverReport {
  Status status = Status::kInsufficient;
  std::string message;
  double rms_px = 0, sigma_px = 0;
  int iterations = 0, residuals = 0, parameters = 0;
  std::string loss;
  double loss_scale_px = 0;
  std::string derivatives;  // "analytic" or "automatic"
  std::vector<NoiseClass> noise_model;
  bool estimated_intrinsics = false, estimated_tags = false, estimated_facets = false;
};

struct DetectorSettings {
  std::string family;
  double decimate = 1, sigma = 0;
  int max_hamming = 2;
  bool mirrored = false, refine = true;
};

// The images' encoding as calibrate checked it against the tags' edges
// (docs/calibration.md "Encoding check"); "images" in calibration.json.
struct EncodingReport {
  std::string declared;  // dataset.json images.encoding: "srgb", "linear" or "auto"
  std::string used;      // the encoding the images were linearised with
  std::string likely;    // the encoding the edges indicate; empty: undetermined
  bool contradicted = false;  // declared srgb or linear, the images say otherwise
  int tags = 0;               // detections measured
  // Edge bias (px) per tone curve ("srgb", "linear", "gamma2.2"); empty: nothing measured.
  std::vector<std::pair<std::string, double>> edge_bias_px;
  std::string note;
};

struct CalibrationTimes {
  double load = 0, detection = 0, pnp = 0, intrinsics = 0, bundle_adjustment = 0, facets = 0, write = 0;
};

struct Calibration {
  CameraEstimate camera;
  Gauge gauge;
  std::vector<ViewEstimate> views;
  std::vector<TagEstimate> tags;      // written when not empty (estimated layout)
  std::vector<FacetEstimate> facets;  // written when not empty (mirror array)
  std::vector<Detection> detections;
  // Written, both, when `boards` is not empty (a dataset with boards).
  std::vector<BoardEstimate> boards;
  std::vector<BoardDetection> board_detections;
  SolverReport solver;
  DetectorSettings detector;
  CalibrationTimes times;
  std::optional<EncodingReport> images;  // written when present
  std::vector<std::string> warnings;     // as printed by calibrate; written always
};

// Throws InputError naming the file and the key path for anything malformed
// (also when the file does not exist).
Calibration read_calibration(const std::filesystem::path& file);
Calibration calibration_from_json(const Json& j, const std::string& file);

// Applies the null rule: whatever is not finite becomes null, with its
// entity's status ill_conditioned and a note.
Json to_json(const Calibration& calibration);
// Atomically; creates the folder.
void write_calibration(const std::filesystem::path& file, const Calibration& calibration);

}  // namespace lfsim::formats
