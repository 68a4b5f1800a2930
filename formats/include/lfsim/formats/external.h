// Other programs' outputs that `lfsim verify --poses / --detections` judges
// against truth (docs/calibration.md "Verifying another tracker"). The one
// home of their parsers, as of every file format lfsim reads:
//  - TUM RGB-D trajectory text: "timestamp tx ty tz qx qy qz qw" per line,
//    '#' comments; timestamp in seconds, (t, q) the camera's pose in the world
//    (T_world_cam: t the optical centre, q the Hamilton quaternion of the
//    rotation from camera to world).
//  - EuRoC / ASL csv (state_groundtruth_estimate0/data.csv and the same
//    layout written by trackers): "#timestamp [ns], p_RS_R_x [m], p_RS_R_y [m],
//    p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z []" followed by
//    any further numeric columns (the ground truth's velocity and biases,
//    ignored). Timestamp an integer in nanoseconds; (p, q) is T_R_S, read as
//    T_world_cam (no body-to-camera extrinsic is applied).
//  - COLMAP images.txt: two lines per image, "IMAGE_ID QW QX QY QZ TX TY TZ
//    CAMERA_ID NAME" (q, t: cam_from_world, i.e. T_cam_world) and the points
//    line (X Y POINT3D_ID triples, possibly empty); '#' comments.
//  - detections, JSON ("lfsim-detections" version 1) or CSV
//    ("view,tag,x0,y0,x1,y1,x2,y2,x3,y3"): a view (its name or image file),
//    a tag id and its four corners in lfsim's corner order (docs/design.md,
//    Markers), in pixels of the stated convention.
// Every reader refuses what it cannot read with an InputError naming the
// file, the line (or key path) and what was expected.
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "lfsim/core/transform.h"

namespace lfsim::formats {

enum class PoseFormat { kTum, kEuroc, kColmap, kLfsim };
const char* pose_format_name(PoseFormat f);  // "tum", "euroc", "colmap", "lfsim"
// Throws InputError naming `where` for anything else.
PoseFormat pose_format_from_name(const std::string& name, const std::string& where);

// The format of a poses file from its name and content, and a sentence saying
// how it was decided. By name: "images.txt" is COLMAP, ".json" lfsim's
// calibration.json. Otherwise by the first line that is not blank or a
// comment: 8 numbers separated by white space are TUM; comma-separated
// fields (at least 8, the first an integer) are EuRoC. The EuRoC header
// "#timestamp [ns], p_RS_R_x ..." decides EuRoC on its own. Throws
// InputError (file, line) when no rule applies.
PoseFormat guess_pose_format(const std::filesystem::path& file, std::string* how);

struct StampedPose {
  double time_s = 0;
  Rigid3 T_world_cam = Rigid3::Identity();
  int line = 0;  // in the file, for messages
};

struct NamedPose {
  std::string name;  // COLMAP's NAME, relative to its image path
  Rigid3 T_world_cam = Rigid3::Identity();
  int line = 0;
};

// Quaternions are normalised after checking that their norm is within 1e-3
// of 1 (text rounding). Timestamps must increase strictly.
std::vector<StampedPose> read_tum_trajectory(const std::filesystem::path& file);
std::vector<StampedPose> read_euroc_trajectory(const std::filesystem::path& file);
// Names must be unique.
std::vector<NamedPose> read_colmap_images(const std::filesystem::path& file);

// Where the centre of pixel (row i, column j) lies in a detection file:
// OpenCV's (x = j, y = i; docs/conventions.md), or half a pixel further
// (x = j + 0.5, y = i + 0.5: COLMAP, Mitsuba, AprilTag 3 at quad_decimate 1).
enum class PixelConvention { kOpenCv, kPlusHalf };
const char* pixel_convention_name(PixelConvention c);  // "opencv", "plus-half"
PixelConvention pixel_convention_from_name(const std::string& name, const std::string& where);

// The order of a detection's four corners in the file: lfsim's (AprilTag's
// p[k]; docs/design.md, Markers), or OpenCV ArUco's (cv::aruco::detectMarkers
// with DICT_APRILTAG_36h11, top-left first, clockwise in ArUco's own frame),
// whose corner (5 - k) % 4 is lfsim's corner k (tests/calib/pipeline_test.cpp
// and verify_external_test.cpp measure it on rendered tags).
enum class CornerOrder { kLfsim, kAruco };
const char* corner_order_name(CornerOrder o);  // "lfsim", "aruco"
CornerOrder corner_order_from_name(const std::string& name, const std::string& where);

struct ExternalDetection {
  std::string view;  // as in the file: a view name or an image file name
  int tag = -1;
  std::array<Vec2, 4> corners_px{};  // lfsim's order, OpenCV's pixels (converted on reading)
  std::string where;                 // "file:line" or "file: detections[3]"
};

// JSON when the file name ends in ".json", CSV otherwise. `convention` is the
// one the command line states; a JSON file may state its own
// ("pixel_convention"), which must then agree when `convention_given`.
// `applied` (optional) gets the convention the corners were converted from.
// Corners in `order` are put in lfsim's.
std::vector<ExternalDetection> read_detections(const std::filesystem::path& file, PixelConvention convention,
                                               bool convention_given, PixelConvention* applied = nullptr,
                                               CornerOrder order = CornerOrder::kLfsim);

}  // namespace lfsim::formats
