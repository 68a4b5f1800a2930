// The PnP helpers of pnp.cpp that the layout initialisation (layout.cpp)
// shares. Frames, pixels and corner order: docs/conventions.md.
#pragma once

#include <array>
#include <limits>
#include <vector>

#include "lfsim/calib/pnp.h"

namespace lfsim::calib::pnp_internal {

inline constexpr double kInf = std::numeric_limits<double>::infinity();

bool finite_pose(const Rigid3& T);
// Area of the quad (shoelace), px^2.
double quad_area_px(const std::array<Vec2, 4>& c);
// A direct detection of a marker of the map with a usable size and a quad
// that is not collapsed; nullptr otherwise.
const MarkerInfo* usable_marker(const TagDetection& det, const std::vector<MarkerInfo>& markers);

struct Solution {
  Rigid3 T_cam_obj = Rigid3::Identity();
  double rms = kInf;
};
// Both IPPE_SQUARE solutions T_cam_tag of one tag, each refined, best first.
std::vector<Solution> ippe_square(const CameraModel& camera, const TagDetection& det, double size);
// The best solution's error is decisively lower (PnpOptions::decisive_ratio, decisive_floor_px).
bool decisive(const std::vector<Solution>& sols, const PnpOptions& o);

// One observed tag with its pose in the world (known or hypothesised).
struct KnownTag {
  const TagDetection* det;
  double size;
  Rigid3 T_world_tag;
};
// Core of estimate_view_pose, shared with initialise_layout.
ViewPose solve_view(const CameraModel& camera, const std::vector<KnownTag>& tags, const PnpOptions& o);

// Weighted mean of poses: quaternions aligned to the first, normalised sum.
Rigid3 mean_pose(const std::vector<Rigid3>& poses, const std::vector<double>& weights);

// Pose of one tag from its corners in several posed views (Levenberg-Marquardt).
struct PosedCorners {
  Rigid3 T_cam_world;
  const TagDetection* det;
};
Rigid3 refine_tag(const CameraModel& camera, const std::vector<PosedCorners>& seen, double size, const Rigid3& start);

}  // namespace lfsim::calib::pnp_internal
