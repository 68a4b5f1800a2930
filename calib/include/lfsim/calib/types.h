// Shared calibration types: detections, mirror planes, estimator status.
// Frames, pixels and corner order: docs/conventions.md.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "lfsim/core/transform.h"
#include "lfsim/formats/calibration.h"
#include "lfsim/formats/dataset.h"

namespace lfsim::calib {

using Mat6 = Eigen::Matrix<double, 6, 6>;

// Estimators report status rather than throw when data are merely insufficient
// (STYLE.md). Written to calibration.json as "ok", "ill_conditioned", "insufficient".
using formats::Status;
using formats::status_name;

// A marker of the marker map (dataset.json "markers").
using formats::MarkerInfo;
// nullptr when (id, family) is not in the map.
const MarkerInfo* find_marker(const std::vector<MarkerInfo>& markers, int id, const std::string& family);

// One AprilTag seen in one image.
struct TagDetection {
  int id = -1;
  std::string family;
  // Seen through a mirror (found on the x-flipped image). Corner k is still
  // physical corner k of the tag (conventions.md), in the unflipped image.
  bool mirrored = false;
  // Facet the detection was assigned to (-1: direct view or unassigned).
  int facet = -1;
  // OpenCV pixel convention, unflipped image. `corners` is the refined
  // position when refinement succeeded, otherwise the library's corner.
  std::array<Vec2, 4> corners;
  std::array<Vec2, 4> corners_library;  // library corners mapped to OpenCV pixels
  bool refined = false;
  // Not refined: why (refine_quad's reason, or refinement switched off).
  std::string refine_note;
  // RMS distance (px) of the edge points to each fitted side line (refined only).
  std::array<double, 4> edge_rms_px{0, 0, 0, 0};
  // Refined only: the corners' correlation structure from the side fits
  // (RefinedQuad::corner_cov_unit, px^2 for unit noise relative to the contrast).
  Eigen::Matrix<double, 8, 8> corner_cov_unit = Eigen::Matrix<double, 8, 8>::Identity();
  int hamming = 0;
  double decision_margin = 0;
  // Left out of the bundle adjustment as an outlier (calibrate: a corner's
  // residual beyond 5 robust sigmas of all residuals).
  bool rejected = false;
};

struct ViewDetections {
  std::string view;
  std::vector<TagDetection> tags;
  double seconds = 0;  // detection + refinement wall time for this image
  // CPU time of its parts (the worker thread's): decoding and linearising
  // the image (load_grey), the AprilTag library's detection (both passes
  // with mirrored tags), refinement.
  double read_seconds = 0, library_seconds = 0, refine_seconds = 0;
};

// A mirror plane n . x = d, n unit and out of the reflecting side.
using formats::Plane;
// M = [I - 2 n n^T, 2 d n; 0 0 0 1] (conventions.md "Mirrors").
Mat4 reflection(const Plane& plane);

}  // namespace lfsim::calib
