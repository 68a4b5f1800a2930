// A partial marker map: some tags have T_world_tag in dataset.json, the
// others are estimated. The given poses fix the world frame and stay exactly
// as given; the estimated tags and the cameras come out in that frame and
// match truth within their stated sigma, with no alignment. Given poses that
// contradict the images are not answered `ok`. Datasets from the test
// synthesiser (tests/support).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <map>
#include <set>
#include <string>

#include "lfsim/calib/calibrate.h"
#include "lfsim/core/json.h"
#include "lfsim/formats/calibration.h"
#include "lfsim/formats/dataset.h"
#include "lfsim/formats/truth.h"
#include "scratch_dir.h"
#include "synth_dataset.h"

namespace lfsim::calib {
namespace {

namespace fs = std::filesystem;
using lfsim::test::ScratchDir;

using test::quiet_options;

CameraModel camera() { return CameraModel::pinhole(640, 480, 410, 410); }

// The room of 12 tags seen by 5 views; dataset.json keeps T_world_tag only
// for the ids in `given`.
void write_partial(const fs::path& dir, const std::set<int>& given) {
  test::SynthDatasetOptions o;
  o.image.filter = test::PixelFilter::kBox;
  o.image.noise_sigma = 0.01;
  test::write_synth_dataset(dir, camera(), test::room_views(5, 1.4), test::room_tags(12, 0.3), o);
  Json j = read_json_file(dir / "dataset.json");
  for (Json& t : j["markers"]["tags"])
    if (!given.count(t["id"].get<int>())) t.erase("T_world_tag");
  write_json_file_atomic(dir / "dataset.json", j);
}

template <int N>
double mahalanobis2(const Eigen::Matrix<double, N, 1>& e, const Eigen::MatrixXd& C) {
  return e.dot(Eigen::Matrix<double, N, N>(C).ldlt().solve(e));
}

// (omega, v) with R_true = Exp(omega) R_est, c_true = c_est + v.
Eigen::Matrix<double, 6, 1> pose_error(const Rigid3& tru, const Rigid3& est) {
  Eigen::Matrix<double, 6, 1> e;
  e << so3_log(tru.linear() * est.linear().transpose()), tru.translation() - est.translation();
  return e;
}

constexpr double kMaxD2 = 30;  // chi2(6): P(d2 > 30) = 4e-5

TEST(PartialLayout, GivenTagsHeldOthersEstimatedInTheGivenFrame) {
  const ScratchDir scratch("partial_layout");
  const std::set<int> given = {0, 1, 3, 4};
  write_partial(scratch.path(), given);
  const CalibrationReport r = calibrate(scratch.path(), quiet_options());
  ASSERT_TRUE(r.failure.empty()) << r.failure;
  const formats::Dataset ds = formats::read_dataset(scratch.path());
  const formats::Truth truth = *formats::read_truth(scratch.path());
  const formats::Calibration cal = formats::read_calibration(scratch.path() / "calibration.json");
  EXPECT_EQ(cal.gauge.type, "marker_map") << cal.gauge.note;
  EXPECT_TRUE(cal.solver.estimated_tags);

  std::map<int, Rigid3> given_pose, true_pose;
  for (const formats::MarkerInfo& m : ds.markers)
    if (m.T_world_tag) given_pose[m.id] = *m.T_world_tag;
  for (const formats::TruthTag& t : truth.tags) true_pose[t.id] = t.T_world_tag;
  ASSERT_EQ(given_pose.size(), given.size());

  int estimated = 0;
  for (const formats::TagEstimate& t : cal.tags) {
    if (!t.T_world_tag) continue;
    if (given.count(t.id)) {
      // Exactly as given (to the digits calibration.json keeps).
      EXPECT_LT((t.T_world_tag->matrix() - given_pose[t.id].matrix()).cwiseAbs().maxCoeff(), 1e-12) << t.id;
      EXPECT_EQ(t.status, Status::kOk) << t.id;
      continue;
    }
    ASSERT_EQ(t.status, Status::kOk) << t.id << ": " << t.note;
    ASSERT_TRUE(t.covariance) << t.id;
    const Eigen::Matrix<double, 6, 1> e = pose_error(true_pose[t.id], *t.T_world_tag);
    const double d2 = mahalanobis2<6>(e, *t.covariance);
    EXPECT_LT(d2, kMaxD2) << "tag " << t.id << ": error " << e.tail<3>().norm() * 1e3 << " mm";
    EXPECT_LT(e.tail<3>().norm(), 0.01) << "tag " << t.id;  // well under a tag side
    ++estimated;
  }
  EXPECT_GE(estimated, 4);

  int ok = 0;
  for (std::size_t v = 0; v < cal.views.size(); ++v) {
    const formats::ViewEstimate& ve = cal.views[v];
    if (ve.status != Status::kOk) continue;
    ++ok;
    ASSERT_TRUE(ve.covariance);
    const Eigen::Matrix<double, 6, 1> e = pose_error(truth.views[v].T_world_cam, *ve.T_world_cam);
    EXPECT_LT(mahalanobis2<6>(e, *ve.covariance), kMaxD2) << ve.name;
    EXPECT_LT(e.tail<3>().norm(), 0.005) << ve.name << ": compared with truth directly, no alignment";
  }
  EXPECT_EQ(ok, 5);
}

// One given tag 15 cm (half a side) away from where the images show it: the views that see
// it with another given tag cannot fit both (the given poses are held) and
// are inconsistent, never ok.
TEST(PartialLayout, ContradictingGivenTagsAreNotOk) {
  const ScratchDir scratch("partial_layout_contra");
  const std::set<int> given = {0, 1, 3, 4};
  write_partial(scratch.path(), given);
  Json j = read_json_file(scratch.path() / "dataset.json");
  for (Json& t : j["markers"]["tags"])
    if (t["id"].get<int>() == 3) t["T_world_tag"][0][3] = t["T_world_tag"][0][3].get<double>() + 0.15;
  write_json_file_atomic(scratch.path() / "dataset.json", j);
  const CalibrationReport r = calibrate(scratch.path(), quiet_options());
  const formats::Calibration cal = formats::read_calibration(scratch.path() / "calibration.json");
  std::map<std::string, std::set<int>> seen;
  for (const formats::Detection& d : cal.detections)
    if (d.used) seen[d.view].insert(d.tag);
  int contradicted = 0;
  for (const formats::ViewEstimate& v : cal.views) {
    const std::set<int>& s = seen[v.name];
    const bool sees_both = s.count(3) && (s.count(0) || s.count(1) || s.count(4));
    if (!sees_both) continue;
    ++contradicted;
    EXPECT_NE(v.status, Status::kOk) << v.name << " sees the moved tag and another given one";
  }
  EXPECT_GE(contradicted, 1);
  EXPECT_GE(r.views_inconsistent, contradicted);
}

// Given poses only for tags no view sees (1 and 4 face away from every
// camera here): they cannot fix the world frame. The layout is then
// estimated from a gauge tag, and the note says why.
TEST(PartialLayout, GivenTagsNeverSeenFallBackOnAGaugeTag) {
  const ScratchDir scratch("partial_layout_unseen");
  write_partial(scratch.path(), {1, 4});
  const CalibrationReport r = calibrate(scratch.path(), quiet_options());
  ASSERT_TRUE(r.failure.empty()) << r.failure;
  const formats::Calibration cal = formats::read_calibration(scratch.path() / "calibration.json");
  for (const formats::Detection& d : cal.detections) ASSERT_TRUE(d.tag != 1 && d.tag != 4) << d.view;
  EXPECT_EQ(cal.gauge.type, "tag");
  EXPECT_NE(cal.gauge.note.find("none of them seen directly"), std::string::npos) << cal.gauge.note;
  EXPECT_EQ(r.views_ok, 5);
}

}  // namespace
}  // namespace lfsim::calib
