// OpenCV's ChArUco board built from a BoardLayout (boards.cpp), for the
// detector and for a user's own OpenCV calibration on the same images.
#pragma once

#include <opencv2/aruco/charuco.hpp>

#include "lfsim/core/board.h"

namespace lfsim::calib {

// CharucoBoard::create's board (its private sizes set), whose public fields
// (objPoints, ids, chessboardCorners, nearestMarkerIdx, nearestMarkerCorners)
// are then filled from the layout: its markers (core/board.h, also the
// legacy pattern, which OpenCV 4.6 cannot create) and the nearest markers of
// each corner computed as CharucoBoard::_getNearestMarkerCorners does. For a
// non-legacy layout every field equals create's. Throws InputError for an
// unknown dictionary or a bad layout.
cv::Ptr<cv::aruco::CharucoBoard> opencv_charuco_board(const BoardLayout& layout);

}  // namespace lfsim::calib
