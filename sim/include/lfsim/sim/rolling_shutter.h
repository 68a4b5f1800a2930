// Rolling shutter: image row r is exposed (its exposure centred) at
// t_frame_start + r * line_delay_s, at the camera pose of that time along
// the path. A static world point is seen in the row whose pose projects it
// onto that row; rolling_projection finds that row by a fixed-point solve.
#pragma once

#include <functional>
#include <optional>

#include "lfsim/core/camera.h"
#include "lfsim/core/transform.h"

namespace lfsim::sim {

struct RollingProjection {
  // Converged, and the fixed point lies on the image (film y in [-0.5, H - 0.5]).
  bool on_image = false;
  bool converged = false;     // false: no fixed point found (the rule below)
  std::optional<Vec2> px;     // the projection at the solved row's time (converged only)
  double row = 0;             // continuous film row y of the fixed point
  Rigid3 T_world_cam = Rigid3::Identity();  // the pose at that time
  int iterations = 0;
};

// Solves y = project(pose(t_frame_start + y * line_delay_s), X_world).y by
// iterating y <- project(pose(t0 + y * delay)).y from the projection at the
// middle row's time, to |step| <= 1e-9 px. It converges whenever the image
// moves less than one row per line delay (|dy/dt| * delay < 1), which any
// camera slower than one row per row does. Rules:
// - a point with no projection (behind the camera, or beyond the distortion's
//   valid radius) at an iterate has none: converged false, px nullopt;
// - no convergence in 100 iterations: converged false, px nullopt (the
//   corner is then reported without a pixel position, not visible);
// - a fixed point above or below the image lands on no row: converged true,
//   on_image false, px set (outside the image).
// With line_delay_s = 0 this is project(pose(t_frame_start)) exactly.
RollingProjection rolling_projection(const CameraModel& camera, const std::function<Rigid3(double)>& pose_at,
                                     double t_frame_start, double line_delay_s, const Vec3& X_world);

}  // namespace lfsim::sim
