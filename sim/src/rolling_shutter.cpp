#include "lfsim/sim/rolling_shutter.h"

#include <cmath>

namespace lfsim::sim {

RollingProjection rolling_projection(const CameraModel& camera, const std::function<Rigid3(double)>& pose_at,
                                     double t_frame_start, double line_delay_s, const Vec3& X_world) {
  constexpr int kMaxIterations = 100;
  constexpr double kTolerancePx = 1e-9;
  RollingProjection out;
  const auto project_at = [&](double row, Rigid3* T) {
    *T = pose_at(t_frame_start + row * line_delay_s);
    return camera.project(T->inverse() * X_world);
  };
  // The middle row's time: within half a frame of every row's.
  double row = line_delay_s > 0 ? 0.5 * (camera.height - 1) : 0.0;
  Rigid3 T;
  for (int it = 1; it <= kMaxIterations; ++it) {
    const std::optional<Vec2> q = project_at(row, &T);
    out.iterations = it;
    if (!q) return out;
    const double step = q->y() - row;
    row = q->y();
    if (line_delay_s == 0 || std::abs(step) <= kTolerancePx) {
      // The pose of the converged row, and the projection from it.
      const std::optional<Vec2> p = line_delay_s == 0 ? q : project_at(row, &T);
      if (!p) return out;
      out.converged = true;
      out.px = p;
      out.row = row;
      out.T_world_cam = T;
      out.on_image = row >= -0.5 && row <= camera.height - 0.5;
      return out;
    }
  }
  return out;
}

}  // namespace lfsim::sim
