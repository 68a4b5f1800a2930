// Internal to the capture readers.
#pragma once

#include <array>

#include "lfsim/formats/calibration.h"
#include "lfsim/formats/dataset.h"
#include "lfsim/formats/truth.h"
#include "lfsim/lightfield/capture.h"

namespace lfsim::lightfield::detail {

// The four corners of a tag of side `size` (docs/conventions.md order).
std::array<Vec3, 4> tag_corners(const Rigid3& T_world_tag, double size);

// The reflection through plane n.x = d: [I - 2 n n^T, 2 d n; 0 1].
Mat4 reflection(const formats::Plane& plane);
// The model of the left-right flipped image: cx' = W - 1 - cx, p2' = -p2.
CameraModel flipped_camera(const CameraModel& camera);
// The proper pose of the flipped image seen through the mirror:
// M T_world_cam diag(-1, 1, 1, 1) (mirror_views.cpp derives it).
Rigid3 virtual_pose(const formats::Plane& plane, const Rigid3& T_world_cam);

// A mirror-array dataset's virtual views (one per facet and photo) with the
// facet planes of the pose source: calibration (calibration.json facets,
// camera poses) or truth.
void add_mirror_views(const formats::Dataset& dataset, const formats::Truth* truth,
                      const formats::Calibration* calibration, PoseSource source, Capture& capture);

// A COLMAP text model (colmap_import.cpp) and an HCI benchmark scene folder
// (hci_import.cpp); capture_from_folder chooses between them.
Capture capture_from_colmap(const std::filesystem::path& folder, const std::filesystem::path& images);
Capture capture_from_hci(const std::filesystem::path& folder);

// The ray error of the covariance gate: the largest 1-sigma semi-axis
// (pixels) over `points` of the image of each world point in the camera
// (T_world_cam, its 6x6 covariance of delta = (omega, v), calibration.h),
// the worst point's. With a plane, the camera sees the points through that
// mirror (at M P) and the plane's (nx, ny, nz, d) covariance adds,
// uncorrelated with the pose. nullopt when a point does not project.
std::optional<double> ray_error_px(const CameraModel& camera, const Rigid3& T_world_cam, const formats::Mat6& covariance,
                                   const std::vector<Vec3>& points, const formats::Plane* plane,
                                   const Eigen::Matrix4d* plane_covariance);

}  // namespace lfsim::lightfield::detail
