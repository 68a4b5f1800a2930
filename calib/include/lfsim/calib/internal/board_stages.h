// The printed boards (dataset.json "boards") in the calibration pipeline
// (calibrate.cpp; docs/calibration.md "Boards"): detection per view,
// initial intrinsics from the board views, board poses and the poses of
// views that see boards only, and their JSON in calibration.json.
//
// Internal interface of lfsim_calib; not part of the library's public API.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "lfsim/calib/boards.h"
#include "lfsim/calib/dataset.h"
#include "lfsim/calib/pnp.h"
#include "lfsim/core/json.h"

namespace lfsim::calib {

// Per view (dataset order), the boards found in it.
struct BoardDetections {
  std::vector<std::vector<BoardDetection>> views;
  int found = 0, usable = 0;  // board detections, and those with no note
};

// Every view's boards, on `threads` threads (0: all cores); the 8-bit grey
// image the tag detector sees (GreyImage::encoded) from `images`.
BoardDetections detect_view_boards(const Dataset& ds, ViewImages& images, const CameraModel* camera, int threads);

// Intrinsics from the usable board views: cv::initCameraMatrix2D (principal
// point at the centre, no distortion), then cv::calibrateCamera with the
// distortion fixed at zero over up to 20 views, as a start for the bundle
// adjustment. kInsufficient (with the note) without a usable board view.
IntrinsicsInit board_intrinsics(const Dataset& ds, int width, int height, const BoardDetections& boards);

// A board's pose in a camera from its detected corners (cv::solvePnP IPPE,
// then Levenberg-Marquardt); nullopt when it fails. `rms_px` its reprojection RMS.
std::optional<Rigid3> board_pose_in_camera(const CameraModel& camera, const BoardLayout& layout,
                                           const BoardDetection& d, double* rms_px = nullptr);

// 4b. The boards' poses: given ones held (unless an estimated tag layout's
// gauge tag already fixes the frame: then they are estimated, noted), the
// others chained through the views that see them, alternating with the
// poses of views that see boards but no tag of known pose (`poses`
// updated). With nothing else to fix the world frame, the lowest board
// seen is the gauge, at the identity.
struct BoardPoses {
  std::vector<std::optional<Rigid3>> T_world_board;  // per dataset board; nullopt: never placed
  std::vector<bool> held;                             // given and held fixed
  int gauge = -1;                                     // board index fixing the frame, or -1
  std::vector<std::string> notes;                     // per board
  int views_posed = 0;                                // views posed from boards
};
BoardPoses initial_board_poses(const Dataset& ds, const CameraModel& camera, const BoardDetections& boards,
                               bool tags_fix_frame, std::vector<ViewPose>& poses);

}  // namespace lfsim::calib
