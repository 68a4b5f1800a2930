// Trajectory metrics (calib/trajectory.h) against values computed by hand on
// trajectories of 3 to 5 poses: Umeyama alignment with a known scale, ATE,
// RPE by frames and by distance (evo's pair choice), evo's statistics, and
// timestamp matching with and without a tolerance.
#include <cmath>
#include <vector>

#include <gtest/gtest.h>

#include "lfsim/calib/trajectory.h"
#include "lfsim/core/error.h"

namespace lfsim::calib {
namespace {

Rigid3 pose(const Vec3& c, const Mat3& R = Mat3::Identity()) {
  Rigid3 T = Rigid3::Identity();
  T.linear() = R;
  T.translation() = c;
  return T;
}
Mat3 rz(double deg) { return Eigen::AngleAxisd(deg * M_PI / 180, Vec3::UnitZ()).toRotationMatrix(); }

// Four true poses at the corners of a 2 m square (centroid (1, 1, 0), each
// corner sqrt(2) from it), each with its own orientation.
std::vector<Rigid3> square_truth() {
  return {pose({0, 0, 0}, rz(0)), pose({2, 0, 0}, rz(30)), pose({0, 2, 0}, rz(60)), pose({2, 2, 0}, rz(90))};
}

// The estimate in another frame at half the scale: truth = 2 R0 c_est + t0,
// R_true = R0 R_est.
std::vector<Rigid3> half_scale_estimate(const std::vector<Rigid3>& truth, const Mat3& R0, const Vec3& t0) {
  std::vector<Rigid3> est;
  for (const Rigid3& T : truth) est.push_back(pose(R0.transpose() * (T.translation() - t0) / 2, R0.transpose() * T.linear()));
  return est;
}

TEST(TrajectoryMetrics, Sim3AlignmentRecoversAKnownScaleAndLeavesNoError) {
  const std::vector<Rigid3> truth = square_truth();
  const Mat3 R0 = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  const Vec3 t0(0.5, -3, 2);
  const std::vector<Rigid3> est = half_scale_estimate(truth, R0, t0);
  const Similarity s = align_trajectory(truth, est, Alignment::kSim3, "test");
  EXPECT_NEAR(s.scale, 2.0, 1e-12);
  EXPECT_LT((s.R - R0).norm(), 1e-12);
  EXPECT_LT((s.t - t0).norm(), 1e-12);
  std::vector<Rigid3> aligned;
  for (const Rigid3& T : est) aligned.push_back(s.apply(T));
  const AbsoluteError ate = absolute_trajectory_error(truth, aligned);
  EXPECT_LT(ate.translation.max, 1e-12);
  EXPECT_LT(ate.rotation.max, 1e-9);
}

TEST(TrajectoryMetrics, Se3AlignmentOfAHalfScaleEstimateLeavesHalfEachCornersDistanceFromTheCentroid) {
  // The best rigid fit of c_est = (c - t0) R0 / 2 puts the estimate's
  // centroid on the truth's and turns it back by R0: each aligned centre is
  // then c_bar + (c - c_bar) / 2, off by |c - c_bar| / 2 = sqrt(2) / 2.
  const std::vector<Rigid3> truth = square_truth();
  const Mat3 R0 = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  const std::vector<Rigid3> est = half_scale_estimate(truth, R0, Vec3(0.5, -3, 2));
  const Similarity s = align_trajectory(truth, est, Alignment::kSe3, "test");
  EXPECT_EQ(s.scale, 1.0);
  EXPECT_LT((s.R - R0).norm(), 1e-9);
  std::vector<Rigid3> aligned;
  for (const Rigid3& T : est) aligned.push_back(s.apply(T));
  const AbsoluteError ate = absolute_trajectory_error(truth, aligned);
  const double expected = std::sqrt(2.0) / 2;
  EXPECT_NEAR(ate.translation.rmse, expected, 1e-9);
  EXPECT_NEAR(ate.translation.median, expected, 1e-9);
  EXPECT_NEAR(ate.translation.max, expected, 1e-9);
  EXPECT_LT(ate.rotation.max, 1e-7);  // the rotations are exact once turned by R0

  // No alignment: the errors are the raw distances |c_est - c_true|.
  const AbsoluteError raw = absolute_trajectory_error(truth, est);
  for (std::size_t i = 0; i < truth.size(); ++i)
    EXPECT_NEAR(raw.translation_m[i], (est[i].translation() - truth[i].translation()).norm(), 1e-15);
}

TEST(TrajectoryMetrics, AlignmentNeedsThreePosesAndDistinctCentres) {
  const std::vector<Rigid3> two = {pose({0, 0, 0}), pose({1, 0, 0})};
  EXPECT_THROW(align_trajectory(two, two, Alignment::kSe3, "test"), InputError);
  const Similarity none = align_trajectory(two, two, Alignment::kNone, "test");
  EXPECT_EQ(none.scale, 1.0);
  const std::vector<Rigid3> same = {pose({1, 1, 1}), pose({1, 1, 1}), pose({1, 1, 1})};
  EXPECT_THROW(align_trajectory(same, same, Alignment::kSim3, "test"), InputError);
  // Centres on a line (a `line` path, a one-row grid): any rotation about the
  // line fits them, so the alignment is refused; off the line it is not.
  std::vector<Rigid3> line = {pose({0, 0, 0}, rz(0)), pose({1, 0, 0}, rz(10)), pose({2, 0, 0}, rz(20)),
                              pose({3, 0, 0}, rz(30))};
  EXPECT_THROW(align_trajectory(line, line, Alignment::kSe3, "test"), InputError);
  EXPECT_THROW(align_trajectory(line, line, Alignment::kSim3, "test"), InputError);
  EXPECT_EQ(align_trajectory(line, line, Alignment::kNone, "test").scale, 1.0);
  line[3] = pose({3, 0.01, 0}, rz(30));
  const Similarity bent = align_trajectory(line, line, Alignment::kSe3, "test");
  EXPECT_LT((bent.R - Mat3::Identity()).norm(), 1e-9);
}

TEST(TrajectoryMetrics, StatisticsAreEvos) {
  const ErrorStatistics s = error_statistics({1, 2, 3, 4});
  EXPECT_EQ(s.count, 4u);
  EXPECT_NEAR(s.rmse, std::sqrt(7.5), 1e-15);  // (1 + 4 + 9 + 16) / 4
  EXPECT_DOUBLE_EQ(s.mean, 2.5);
  EXPECT_DOUBLE_EQ(s.median, 2.5);
  EXPECT_NEAR(s.std, std::sqrt(1.25), 1e-15);  // population std, as np.std
  EXPECT_EQ(s.min, 1);
  EXPECT_EQ(s.max, 4);
  EXPECT_TRUE(std::isnan(error_statistics({}).rmse));
}

TEST(TrajectoryMetrics, RelativePoseErrorByFramesOnAHandMadeTrajectory) {
  // Truth: 1 m steps along x. Estimate: steps of 1.1, 1.0 and 1.2 m, so the
  // relative translation errors of consecutive frames are 0.1, 0 and 0.2 m.
  const std::vector<Rigid3> truth = {pose({0, 0, 0}), pose({1, 0, 0}), pose({2, 0, 0}), pose({3, 0, 0})};
  const std::vector<Rigid3> est = {pose({0, 0, 0}), pose({1.1, 0, 0}), pose({2.1, 0, 0}), pose({3.3, 0, 0})};
  const RelativeError r = relative_pose_error(truth, est, RpeOptions{});
  ASSERT_EQ(r.pairs.size(), 3u);
  EXPECT_NEAR(r.translation_m[0], 0.1, 1e-12);
  EXPECT_NEAR(r.translation_m[1], 0.0, 1e-12);
  EXPECT_NEAR(r.translation_m[2], 0.2, 1e-12);
  EXPECT_NEAR(r.translation.rmse, std::sqrt(0.05 / 3), 1e-12);
  EXPECT_NEAR(r.translation.median, 0.1, 1e-12);
  EXPECT_NEAR(r.translation.max, 0.2, 1e-12);
  EXPECT_LT(r.rotation.max, 1e-12);
  // RPE ignores a rigid change of the estimate's world frame.
  const Rigid3 W = pose({5, -2, 1}, Eigen::AngleAxisd(1.1, Vec3(0, 1, 1).normalized()).toRotationMatrix());
  std::vector<Rigid3> moved;
  for (const Rigid3& T : est) moved.push_back(W * T);
  EXPECT_NEAR(relative_pose_error(truth, moved, RpeOptions{}).translation.rmse, r.translation.rmse, 1e-12);
}

TEST(TrajectoryMetrics, RelativePoseErrorSeesARotationAndItsEffectOnTheNextStep) {
  // The estimate turns by 10 deg about z between frames 1 and 2 and keeps
  // the true centres. Pair (1, 2): E = (I, 0) rotated by 10 deg. Pair (2, 3):
  // no relative rotation, but the step (1, 0, 0) seen from the turned frame
  // is (cos 10, -sin 10, 0): off by 2 sin 5 deg.
  const std::vector<Rigid3> truth = {pose({0, 0, 0}), pose({1, 0, 0}), pose({2, 0, 0}), pose({3, 0, 0})};
  const std::vector<Rigid3> est = {pose({0, 0, 0}), pose({1, 0, 0}), pose({2, 0, 0}, rz(10)), pose({3, 0, 0}, rz(10))};
  const RelativeError r = relative_pose_error(truth, est, RpeOptions{});
  ASSERT_EQ(r.pairs.size(), 3u);
  EXPECT_NEAR(r.rotation_deg[0], 0, 1e-9);
  EXPECT_NEAR(r.rotation_deg[1], 10, 1e-9);
  EXPECT_NEAR(r.rotation_deg[2], 0, 1e-9);
  EXPECT_NEAR(r.translation_m[1], 0, 1e-12);
  EXPECT_NEAR(r.translation_m[2], 2 * std::sin(5 * M_PI / 180), 1e-12);
}

TEST(TrajectoryMetrics, RelativePosePairsByFrameDeltaAndByDistanceAsEvoChoosesThem) {
  std::vector<Rigid3> truth;
  for (int i = 0; i < 5; ++i) truth.push_back(pose({double(i), 0, 0}));
  RpeOptions by2;
  by2.delta = 2;
  const RelativeError r2 = relative_pose_error(truth, truth, by2);
  EXPECT_EQ(r2.pairs, (std::vector<std::pair<int, int>>{{0, 2}, {2, 4}}));
  // By distance: a pose is chosen once 2 m have been travelled since the last
  // chosen one, counted from the start (evo's filter_pairs_by_path): 2 and 4.
  RpeOptions metres;
  metres.unit = RpeOptions::Unit::kMetres;
  metres.delta = 2;
  const RelativeError rm = relative_pose_error(truth, truth, metres);
  EXPECT_EQ(rm.pairs, (std::vector<std::pair<int, int>>{{2, 4}}));
  RpeOptions bad;
  bad.delta = 1.5;
  EXPECT_THROW(bad.Check("--rpe-delta"), InputError);
}

TEST(TrajectoryMetrics, TimestampMatchingWithAndWithoutTolerance) {
  const std::vector<double> views = {0, 0.1, 0.2, 0.3};
  const std::vector<double> poses = {0.004, 0.098, 0.25, 0.305};
  // Within 10 ms: view 2's nearest pose is 50 ms away.
  EXPECT_EQ(match_by_time(views, poses, 0.01), (std::vector<int>{0, 1, -1, 3}));
  // A wide tolerance matches it too.
  EXPECT_EQ(match_by_time(views, poses, 1.0), (std::vector<int>{0, 1, 2, 3}));
  // Zero tolerance: only equal times.
  EXPECT_EQ(match_by_time(views, {0.0, 0.1000001, 0.2}, 0.0), (std::vector<int>{0, -1, 2, -1}));
  // One pose nearest to two views goes to the nearer one.
  EXPECT_EQ(match_by_time(views, {0.0, 0.3}, 1.0), (std::vector<int>{0, -1, -1, 1}));
  // An offset added to the poses' times.
  EXPECT_EQ(match_by_time(views, {1000.0, 1000.1, 1000.2, 1000.3}, 1e-6, -1000.0), (std::vector<int>{0, 1, 2, 3}));
}

}  // namespace
}  // namespace lfsim::calib
