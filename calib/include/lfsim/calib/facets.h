// Mirror-array geometry: assigning mirrored detections to facets, each
// facet's virtual camera, the facet planes from the real and virtual cameras,
// and the real camera from mirror views alone (Takahashi, Nobuhara and
// Matsuyama, CVPR 2012). The joint refinement is bundle.h with facets.
#pragma once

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
