// Trajectory metrics as the `evo` tool defines them (evo/core/metrics.py,
// filters.py, geometry.py), for `lfsim verify --poses` (docs/calibration.md
// "Verifying another tracker"):
//  - alignment: Umeyama's least-squares fit of the estimated camera centres
//    onto the true ones, rigid (SE(3)) or with a scale (Sim(3)); the
//    estimate is mapped by it (R_i' = R_a R_i, c_i' = s R_a c_i + t_a);
//  - ATE (evo's APE, translation part): |c_i' - c_i_true| per pose, and the
//    rotation angle of R_true^T R_i' (evo's rotation_angle_deg);
//  - RPE: for pose pairs (i, j), E = (Q_i^-1 Q_j)^-1 (P_i^-1 P_j) with Q the
//    truth and P the aligned estimate; the translation error is |t(E)|, the
//    rotation error the angle of R(E). Pairs as evo's consecutive pairs: by
//    frames, (0, d), (d, 2d), ...; by distance, the poses where the path
//    travelled since the last chosen pose first reaches d (evo's
//    filter_pairs_by_path), measured here along the true path (evo's
//    --pairs_from_reference).
//  - statistics as evo's: RMSE, mean, median, population std, min, max.
#pragma once

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "lfsim/core/transform.h"

namespace lfsim::calib {

enum class Alignment { kNone, kSe3, kSim3 };
const char* alignment_name(Alignment a);  // "none", "se3", "sim3"
// Throws InputError naming `where` for anything else.
Alignment alignment_from_name(const std::string& name, const std::string& where);

// p_true ~ scale * R * p_est + t.
struct Similarity {
  double scale = 1;
  Mat3 R = Mat3::Identity();
  Vec3 t = Vec3::Zero();
  Rigid3 apply(const Rigid3& T_world_cam_est) const;
  Mat4 matrix() const;  // [s R, t; 0, 1]
};

// The fit of the estimated camera centres onto the true ones (Eigen::umeyama).
// kNone gives the identity. SE(3) and Sim(3) need at least 3 poses; fewer, or
// centres that leave the fit undetermined (all in one point, or a scale that
// is not finite and positive), throw InputError with `what` in the message.
Similarity align_trajectory(const std::vector<Rigid3>& truth, const std::vector<Rigid3>& estimate, Alignment a,
                            const std::string& what);

struct ErrorStatistics {
  std::size_t count = 0;
  double rmse = 0, mean = 0, median = 0, std = 0, min = 0, max = 0;  // NaN when count is 0
};
ErrorStatistics error_statistics(const std::vector<double>& errors);

struct AbsoluteError {
  std::vector<double> translation_m, rotation_deg;  // per pose
  ErrorStatistics translation, rotation;
};
// truth[i] against estimate[i] (already aligned).
AbsoluteError absolute_trajectory_error(const std::vector<Rigid3>& truth, const std::vector<Rigid3>& estimate);

struct RpeOptions {
  enum class Unit { kFrames, kMetres };
  Unit unit = Unit::kFrames;
  double delta = 1;  // frames (an integer >= 1) or metres (> 0)
  // Throws InputError naming `where` (the option) for a delta out of range.
  void Check(const std::string& where) const;
};

struct RelativeError {
  std::vector<std::pair<int, int>> pairs;
  std::vector<double> translation_m, rotation_deg;  // per pair
  ErrorStatistics translation, rotation;
};
RelativeError relative_pose_error(const std::vector<Rigid3>& truth, const std::vector<Rigid3>& estimate,
                                  const RpeOptions& options);

// Each view (its time) gets the pose whose time (+ offset) is nearest, when
// within `tolerance_s`; a pose nearest to two views goes to the nearer (the
// earlier view on a tie) and the other is left without. Returns, per view,
// the pose index or -1. Pose times must be sorted (they increase).
std::vector<int> match_by_time(const std::vector<double>& view_times, const std::vector<double>& pose_times,
                               double tolerance_s, double offset_s = 0);

}  // namespace lfsim::calib
