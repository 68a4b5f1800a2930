// A posed capture: what every input of `lfsim lightfield build` becomes
// (an lfsim dataset with its calibration or truth, a mirror-array dataset's
// virtual views, a COLMAP text model, an HCI benchmark folder) before the
// slab is built from it (docs/lightfield.md).
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "lfsim/core/camera.h"
#include "lfsim/core/json.h"
#include "lfsim/core/transform.h"

namespace lfsim::lightfield {

struct PosedView {
  std::string name;
  // The camera of the image as the slab stores it: for a flipped view, the
  // model of the left-right flipped photo (cx' = W - 1 - cx, p2' = -p2), so
  // that T_world_cam is a proper rigid motion.
  CameraModel camera;
  Rigid3 T_world_cam = Rigid3::Identity();
  std::filesystem::path image;
  bool flip = false;        // flip the photo left-right (a mirror facet's virtual view)
  std::vector<Vec2> mask;   // polygon in the stored (flipped) image's pixels; empty: the whole image
  int facet = -1;           // the mirror facet of a virtual view, else -1
  std::string photo;        // a virtual view: the dataset view of its photo
  // An EXR with a "depth" channel (z in this camera's frame, 0 for misses),
  // e.g. a simulated dataset's aov/<view>.exr; for `--depth-from truth`.
  std::optional<std::filesystem::path> depth_aov;
};

struct Capture {
  std::string input;       // as given
  std::string input_type;  // "lfsim-dataset", "lfsim-mirror-dataset", "colmap", "hci"
  std::string poses;       // "calibration", "truth", "colmap", "hci"
  std::string encoding = "srgb";  // of the images: "srgb" or "linear"
  std::vector<PosedView> views;
  // What the input knows of the scene's extent: world points (marker
  // corners, COLMAP's 3-D points) and/or a depth range along the camera
  // plane's normal (metres, near < far).
  std::vector<Vec3> scene_points;
  std::optional<std::array<double, 2>> depth_range;
  Json gate = Json::object();  // what the gate checked and decided
  bool forced = false;
  std::vector<std::string> notes;  // views left out and why, conversions made
};

enum class PoseSource { kCalibration, kTruth };

// An lfsim dataset folder: poses from its calibration.json (`calibration`,
// the camera model as calibrated) or from truth.json. Views whose
// calibration status is not ok are left out with a note. A mirror-array
// dataset (facets in dataset.json) gives one flipped virtual view per facet
// and photo. Does not gate: the command line verifies first (docs/lightfield.md).
// Throws InputError when the dataset, its calibration or truth is missing or
// malformed, or when no view is left.
Capture capture_from_dataset(const std::filesystem::path& dataset, PoseSource poses,
                             const std::filesystem::path& calibration = {});

// A folder that is not an lfsim dataset: a COLMAP text model (cameras.txt,
// images.txt; images in `images` when given, else INPUT/images, else the
// images/ folder of COLMAP's project layout) or an HCI 4D light-field
// benchmark scene (parameters.cfg, input_Cam%03d.png). InputError naming
// the file and what was expected otherwise.
Capture capture_from_folder(const std::filesystem::path& folder, const std::filesystem::path& images = {});

// The gate without truth (docs/lightfield.md): each view's pose covariance
// turned into the ray error it causes at the focal plane (pixels, the
// largest 1-sigma semi-axis over the image centre and corners). Views over
// max_ray_error_px are refused, and so is a view without a covariance
// (null: undetermined). A mirror facet's view adds its facet plane's
// covariance. One refused view fails the gate (the command line then
// refuses the whole build unless --force). Returns one line per refused view
// (empty: all passed) and records the decision in capture.gate:
// {"type": "covariance", "max_ray_error_px", "focal_depth_m",
//  "focal_depth_source", "calibration", "views": [{name, ray_error_px or
//  null, passed, note}], "passed"}. The focal depth: `focal_depth`, else the
// mean depth of capture.scene_points in front of the views, else the middle
// of capture.depth_range, else 2 m.
struct CovarianceGate {
  bool passed = true;
  std::vector<std::string> refused;  // "view_012: ray error 0.830 px > 0.500 px"
  double worst_px = 0;
  std::string summary;  // one line: the focal depth, the worst error, the limit
};
CovarianceGate covariance_gate(const std::filesystem::path& dataset, const std::filesystem::path& calibration,
                               double max_ray_error_px, std::optional<double> focal_depth, Capture& capture);

}  // namespace lfsim::lightfield
