// Initial estimates with OpenCV: per-view pose from the marker map
// (multi-tag PnP), single-tag IPPE ambiguity, marker layout when the map has
// no poses, and intrinsics when the dataset has none.
#pragma once

#include <string>
#include <vector>

#include "lfsim/calib/types.h"
#include "lfsim/core/camera.h"

namespace lfsim::calib {

struct PoseCandidate {
  Rigid3 T_world_cam;
  double rms_px = 0;
};

struct ViewPose {
  Status status = Status::kInsufficient;
  Rigid3 T_world_cam = Rigid3::Identity();
  double rms_px = 0;
  int tags = 0;    // direct detections with a known pose that were used
  int points = 0;  // corners used
  // Single-tag views: both IPPE solutions, best first. `ambiguous` stays true
  // until resolve_ambiguities() picks one from other observations.
  std::vector<PoseCandidate> candidates;
  bool ambiguous = false;
  std::string note;  // why a status is not ok, or how the ambiguity was resolved
};

// Pose of one view from its direct (non-mirrored) detections of tags whose
// T_world_tag is known: all corners of all such tags in one PnP (SQPnP or
// iterative from the best per-tag IPPE start), then Levenberg-Marquardt.
// One tag: both IPPE solutions are kept in `candidates`, `ambiguous` is set
// unless one solution's reprojection error is decisively lower.
// No usable tag: status kInsufficient.
ViewPose estimate_view_pose(const CameraModel& camera, const std::vector<TagDetection>& detections,
                            const std::vector<MarkerInfo>& markers);

// Picks the IPPE candidate of every ambiguous view using the other
// observations: the poses of the neighbouring views (in `poses` order, a
// sequence), never by chance. A view it cannot decide gets status
// kIllConditioned with a note, and keeps its lower-error candidate.
void resolve_ambiguities(std::vector<ViewPose>& poses);

// Marker layout when the map has no poses: tag poses from co-visibility
// (per-tag IPPE in each view, chained through a spanning tree of views and
// tags), gauge fixed by `gauge` (the tag id whose pose is the identity, or
// keeps its given pose when some poses are known).
struct LayoutInit {
  Status status = Status::kInsufficient;
  std::vector<std::optional<Rigid3>> T_world_tag;  // aligned with `markers`; nullopt: never seen
  int gauge_tag_id = -1;
  std::string note;
};
LayoutInit initialise_layout(const CameraModel& camera, const std::vector<ViewDetections>& views,
                             const std::vector<MarkerInfo>& markers);

// Intrinsics when the dataset has none: cv::calibrateCamera over planar
// groups of direct detections (tags sharing a plane in one view), pinhole
// plus k1, k2 initialisation. Refined later jointly by bundle adjustment.
struct IntrinsicsInit {
  Status status = Status::kInsufficient;
  CameraModel camera;
  double rms_px = 0;
  std::string note;
};
IntrinsicsInit initialise_intrinsics(int width, int height, const std::vector<ViewDetections>& views,
                                     const std::vector<MarkerInfo>& markers);

}  // namespace lfsim::calib
