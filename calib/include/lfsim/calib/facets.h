// Mirror-array geometry: assigning mirrored detections to facets, each
// facet's virtual camera, the facet planes from the real and virtual cameras,
// and the real camera from mirror views alone (Takahashi, Nobuhara and
// Matsuyama, CVPR 2012). The joint refinement is bundle.h with facets.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "lfsim/calib/types.h"
#include "lfsim/core/camera.h"

namespace lfsim::calib {

// A facet's virtual camera: T_world_cam = M_f * T_world_virtual * F, where
// F = diag(-1, 1, 1, 1) flips the camera x axis. T_world_virtual is a proper
// rigid motion: the pose of the camera that sees the x-flipped image with
// intrinsics flipped_intrinsics(camera).
struct VirtualCamera {
  int facet = -1;
  Status status = Status::kInsufficient;
  Rigid3 T_world_virtual = Rigid3::Identity();
  double rms_px = 0;
  int tags = 0;
  std::string note;
};

// Intrinsics of the x-flipped image: cx' = W - 1 - cx, p2' = -p2.
CameraModel flipped_intrinsics(const CameraModel& camera);

// Assigns every mirrored detection of one image to a facet (sets
// TagDetection::facet, 0..facet_count-1). Detections are grouped by a common
// virtual camera; groups are numbered row-major, top-left first as the camera
// sees them (docs/design.md / docs/dataset.md facet order), or matched to the
// nominal layout when one is given together with a camera pose (each
// detection goes to the plane whose reflection reprojects it best). With a
// layout but no pose, and fewer groups than facets, the pose comes from the
// groups' virtual cameras (camera_from_virtual_cameras). Direct detections
// are left untouched; tags without a known pose take the facet of the
// nearest assigned detection in the image.
// Returns a note when the grouping is not unique (then facets stay -1): e.g.
// fewer groups than facets without a layout, since the empty facet cannot be
// identified and a shifted numbering would be silently wrong.
std::string assign_facets(const CameraModel& camera, const std::vector<MarkerInfo>& markers, int facet_count,
                          const std::vector<Plane>& nominal_layout, const std::optional<Rigid3>& T_world_cam,
                          std::vector<TagDetection>& detections);

// The facet through which the camera sees the scene at a pixel: the nearest
// of the facets (each its four corners in the world, a planar convex quad, as
// dataset.json mirrors.layout declares them) that the pixel's ray meets, so
// that a facet tilted towards the camera hides the edge of its neighbour,
// provided the ray reflected there meets no other facet (a neighbour tilted
// towards the scene hides part of what it shows; the tags lie beyond the
// array). -1 where the ray meets no facet (the gaps, the frame, beyond the
// array) or its reflection is blocked.
int facet_seen_at(const CameraModel& camera, const Rigid3& T_world_cam,
                  const std::vector<std::array<Vec3, 4>>& facet_corners_world, const Vec2& px);

// Where a mirrored detection lies against its facet (det.facet), by
// facet_seen_at on its detected quad grown on every side by margin_cells of
// the tag's cells plus margin_px (mapped through the quad's homography):
//   kInside   the grown quad is seen through its facet everywhere;
//   kCut      its centre is, but somewhere on the grown quad the camera sees
//             another facet or none: the tag is seen partly through its
//             facet and partly through a neighbour, the gap or the frame,
//             and its corners are not those of one reflection;
//   kOutside  not even its centre is (or a degenerate quad): the declared
//             facets disagree with the image (the detection was assigned to
//             this facet by its virtual camera), nothing to conclude.
// The default margin is what corner refinement reads beyond the quad
// (refine.h: the window to mid-cell of the white border, whole pixels
// there). `width_at_border` is the family's cells across the quad
// (core/apriltag.h).
enum class FacetBorder { kInside, kCut, kOutside };
FacetBorder facet_border_check(const CameraModel& camera, const Rigid3& T_world_cam,
                               const std::vector<std::array<Vec3, 4>>& facet_corners_world, const TagDetection& det,
                               int width_at_border, double margin_cells = 0.5, double margin_px = 1.0);

// What one mirrored detection tells about its facet's plane: the
// information matrix J^T J / sigma_px^2 of its four corners, the tag at its
// known pose reflected in `plane` and seen by the camera at T_world_cam,
// with respect to the plane's three degrees of freedom about `centre` (a
// point of the facet): rotations of the normal about two axes perpendicular
// to it (rad) and the shift along it (m). Summed over detections and
// inverted it is the plane's covariance with the poses held; zero when the
// tag has no known pose or a corner does not project.
Mat3 facet_plane_information(const CameraModel& camera, const Rigid3& T_world_cam,
                             const std::vector<MarkerInfo>& markers, const Plane& plane, const Vec3& centre,
                             const TagDetection& det, double sigma_px);

// Which of one facet's border-cut detections to leave out. Excluding a cut
// detection guards against its corners being no reflection in one plane,
// but costs the facet what it tells: on a small array a facet sees two or
// three tags, and with one left its offset trades against its tilt. So the
// cut detections (`cut`, their facet_plane_information, in order) go one by
// one, each only while the facet's remaining information (`all` less those
// gone) still determines each of its plane's three parameters to within
// `max_growth` times its sigma with every detection. `excluded` per cut
// detection; `growth` the largest sigma growth with those excluded (1 when
// none), `refused_growth` the largest of those refused (0 when none;
// infinity: the plane would not be determined at all).
struct BorderExclusions {
  std::vector<bool> excluded;
  double growth = 1, refused_growth = 0;
};
BorderExclusions choose_border_exclusions(const Mat3& all, const std::vector<Mat3>& cut, double max_growth);

// Virtual camera of `facet` from the mirrored detections assigned to it.
VirtualCamera estimate_virtual_camera(const CameraModel& camera, const std::vector<MarkerInfo>& markers,
                                      const std::vector<TagDetection>& detections, int facet);

// The plane that reflects the real camera into the virtual one (least squares
// over both poses' rotation and centre).
Plane plane_from_cameras(const Rigid3& T_world_cam, const Rigid3& T_world_virtual);

// The real camera from >= 3 virtual cameras with no direct view (Takahashi et
// al.: orthogonality of the mirror normals to the axes of the relative
// rotations), then the planes. Fewer than 3 facets, or nearly parallel
// normals: kInsufficient / kIllConditioned.
struct MirrorOnlyEstimate {
  Status status = Status::kInsufficient;
  Rigid3 T_world_cam = Rigid3::Identity();
  std::vector<Plane> planes;  // aligned with the input virtual cameras
  std::string note;
};
MirrorOnlyEstimate camera_from_virtual_cameras(const std::vector<Rigid3>& T_world_virtual);

}  // namespace lfsim::calib
