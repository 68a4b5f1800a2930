// Detection of printed boards (core/board.h) with OpenCV's own detectors, so
// that OpenCV's calibration and ours can be compared on the same images:
// ChArUco boards with cv::aruco::detectMarkers, refineDetectedMarkers and
// interpolateCornersCharuco (OpenCV 4.6: no CharucoDetector yet);
// checkerboards with cv::findChessboardCornersSB, its corner order mapped
// to the board's ids by the black squares seen in the image.
// docs/calibration.md "Boards".
#pragma once

#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "lfsim/calib/types.h"
#include "lfsim/core/board.h"
#include "lfsim/core/camera.h"

namespace lfsim::calib {

// One board seen in one image (direct views only).
struct BoardDetection {
  int board = -1;                // index into Dataset::boards
  std::vector<int> ids;          // inner-corner ids (core/board.h), ascending
  std::vector<Vec2> corners;     // OpenCV pixels, one per id
  int markers = 0;               // ChArUco: markers detected (after refinement)
  // Non-empty: the board was found but is left out, and why (a
  // checkerboard whose rotation the image cannot decide, too few corners,
  // corners inconsistent with the layout).
  std::string note;
  // Left out of the bundle adjustment as outliers (calibrate), by id index.
  std::vector<bool> rejected;
  bool usable() const { return note.empty() && !ids.empty(); }
};

struct BoardDetectorOptions {
  // Known intrinsics: interpolateCornersCharuco projects the corners
  // through the camera (its approximated-calibration method) and
  // refineDetectedMarkers uses them; nullptr: local homographies.
  const CameraModel* camera = nullptr;
  bool refine_markers = true;  // refineDetectedMarkers: markers missed by detectMarkers
  int min_corners = 4;         // fewer inner corners: left out (a pose needs 4)
};

// Every board of `layouts` found in an 8-bit grey image. Boards not seen
// are absent from the result; a board found but unusable is present with
// its note. `index` of BoardDetection::board is the position in `layouts`.
std::vector<BoardDetection> detect_boards(const cv::Mat& grey8, const std::vector<BoardLayout>& layouts,
                                          const BoardDetectorOptions& options = {});
// One board: empty ids (and no note) when not seen.
BoardDetection detect_board(const cv::Mat& grey8, const BoardLayout& layout, const BoardDetectorOptions& options = {});


// The rotations (in quarter turns of the printed board, 0..3) that map its
// squares' colours onto themselves, for a checkerboard's squares_x x
// squares_y: always 0; 2 when squares_x + squares_y is even; 1 and 3 for a
// square board with an odd number of squares per side. Such rotations
// cannot be told apart in an image.
std::vector<int> checkerboard_symmetries(const BoardLayout& layout);

}  // namespace lfsim::calib
