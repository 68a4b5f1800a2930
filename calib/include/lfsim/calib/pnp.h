// Initial estimates with OpenCV: per-view pose from the marker map
// (multi-tag PnP), single-tag IPPE ambiguity, marker layout when the map has
// no poses, and intrinsics when the dataset has none.
#pragma once

#include <string>
#include <vector>

#include "lfsim/calib/types.h"
#include "lfsim/core/camera.h"

namespace lfsim::calib {

// Decision rules of this file, with the measurements behind them.
struct PnpOptions {
  // Single tag, IPPE: the lower-error solution is decisive only when the other's
  // rms exceeds max(decisive_ratio * best rms, decisive_floor_px). A ratio alone
  // is not enough: with 20 px tags and 0.3 px noise the wrong solution has the
  // lower error in up to 43 % of cases. With 4 corners the correct solution's
  // squared rms is sigma^2 chi2_2 / 4, so P(correct rms > F) = exp(-2 F^2 / sigma^2):
  // the floor of 1 px makes a false decision impossible in practice up to a
  // corner noise of sigma = 0.3 px (2e-10) and rare at 0.4 px (4e-6).
  double decisive_ratio = 4.0;
  double decisive_floor_px = 1.0;
  // resolve_ambiguities: the chosen candidate's rotation distance to the
  // neighbouring views must be below this fraction of the other candidate's.
  double neighbour_ratio = 1.0 / 3.0;
  // initialise_layout: two tag-pose hypotheses agree when their rotations differ
  // by less than this (radians) and their centres by less than
  // layout_agree_sizes tag sides.
  double layout_agree_rad = 5.0 * 3.14159265358979323846 / 180.0;
  double layout_agree_sizes = 2.0;
  // initialise_intrinsics: coplanarity of tags in one view (known map poses),
  // smallest tag side (px) used alone as a group, number of groups given to
  // the initial fit (its dense solver grows as the cube of the number of
  // groups), planes whose normals in the camera differ by less than
  // distinct_plane_rad count as one orientation, and the rms above which the
  // result is reported ill-conditioned.
  double coplanar_mm = 1.0;
  double coplanar_rad = 3.14159265358979323846 / 180.0;
  double min_group_tag_px = 30.0;
  int max_calibration_groups = 30;
  double distinct_plane_rad = 5.0 * 3.14159265358979323846 / 180.0;
  double max_intrinsics_rms_px = 2.0;
  // Throws InputError on non-positive or non-finite values.
  void Check() const;
};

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
ViewPose estimate_view_pose(const CameraModel& camera, const std::vector<TagDetection>& detections,
                            const std::vector<MarkerInfo>& markers, const PnpOptions& options);

// Picks the IPPE candidate of every ambiguous view using the other
// observations: the poses of the neighbouring views (in `poses` order, a
// sequence), never by chance. A view it cannot decide gets status
// kIllConditioned with a note, and keeps its lower-error candidate.
void resolve_ambiguities(std::vector<ViewPose>& poses);
void resolve_ambiguities(std::vector<ViewPose>& poses, const PnpOptions& options);

// Marker layout when the map has no poses (layout.cpp): tag poses from co-visibility
// (per-tag IPPE in each view, chained through a spanning tree of views and
// tags), gauge fixed by `gauge` (the tag id whose pose is the identity, or
// keeps its given pose when some poses are known).
// An IPPE choice the layout search made by reprojection error alone (no
// other view decided): a view posed from one tag (`posed_view`), or a tag
// placed from one view, with the RMS of the chosen and of the other solution.
struct ForcedIppeChoice {
  int view = -1;    // index into views
  int marker = -1;  // index into markers: the tag the choice was made on
  bool posed_view = false;
  double chosen_rms_px = 0, other_rms_px = 0;
};
struct LayoutInit {
  Status status = Status::kInsufficient;
  std::vector<std::optional<Rigid3>> T_world_tag;  // aligned with `markers`; nullopt: never seen
  int gauge_tag_id = -1;
  std::string note;
  std::vector<ForcedIppeChoice> forced;
};
LayoutInit initialise_layout(const CameraModel& camera, const std::vector<ViewDetections>& views,
                             const std::vector<MarkerInfo>& markers);
LayoutInit initialise_layout(const CameraModel& camera, const std::vector<ViewDetections>& views,
                             const std::vector<MarkerInfo>& markers, const PnpOptions& options);

// Intrinsics when the dataset has none: a Ceres fit (as cv::calibrateCamera
// with k3 fixed and no tangential terms, but bit-reproducible) over planar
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
IntrinsicsInit initialise_intrinsics(int width, int height, const std::vector<ViewDetections>& views,
                                     const std::vector<MarkerInfo>& markers, const PnpOptions& options);

}  // namespace lfsim::calib
