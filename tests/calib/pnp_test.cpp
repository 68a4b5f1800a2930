// Initial estimates (pnp.h) on synthetic projections with seeded Gaussian
// corner noise: a room of 14 tags on three walls and a leaning board, seen by
// a realistic distorted camera from a 5x5 grid and an orbit.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <random>

#include "lfsim/calib/pnp.h"
#include "lfsim/core/apriltag.h"

#include "lookat_frame.h"

namespace lfsim::calib {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kDeg = kPi / 180.0;

CameraModel test_camera() {
  CameraModel c = CameraModel::pinhole(1280, 960, 820.0, 818.0);
  c.cx += 3.0;
  c.cy -= 2.0;
  c.dist = {-0.1, 0.02, 0.0, 0.0, 0.0};
  return c;
}

// OpenCV camera at `origin` looking at `target`, image rows along world +y (y down).
Rigid3 look_at_cv(const Vec3& origin, const Vec3& target) {
  return test::lookat_frame(origin, target, Vec3::UnitY());
}

// Tag whose z axis (into the surface) is `into`, rotated by `spin` in its plane.
Rigid3 tag_pose(const Vec3& centre, const Vec3& into, const Vec3& x_hint, double spin) {
  const Vec3 z = into.normalized();
  Vec3 x = (x_hint - x_hint.dot(z) * z).normalized();
  x = Eigen::AngleAxisd(spin, z) * x;
  Rigid3 T = Rigid3::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = z.cross(x);
  T.linear().col(2) = z;
  T.translation() = centre;
  return T;
}

MarkerInfo marker(int id, double size, const Rigid3& T_world_tag) {
  MarkerInfo m;
  m.id = id;
  m.family = "tag36h11";
  m.size = size;
  m.T_world_tag = T_world_tag;
  return m;
}

// 14 tags: 5 on the back wall (z = 3), 3 on each side wall (x = -+1.8), 3 on a
// board leaning back by 30 deg. World y is down.
std::vector<MarkerInfo> room() {
  std::vector<MarkerInfo> m;
  int id = 3;  // the gauge is the lowest observed id, not 0
  const double sizes[] = {0.10, 0.12, 0.14, 0.16, 0.11, 0.13, 0.15};
  int s = 0;
  auto next_size = [&] { return sizes[s++ % 7]; };
  const double back_x[] = {-1.2, -0.6, 0.0, 0.6, 1.2};
  const double back_y[] = {-0.4, 0.2, -0.1, 0.3, -0.3};
  for (int i = 0; i < 5; ++i)
    m.push_back(marker(id++, next_size(), tag_pose(Vec3(back_x[i], back_y[i], 3.0), Vec3::UnitZ(), Vec3::UnitX(), 0.1 * i)));
  for (int i = 0; i < 3; ++i)
    m.push_back(marker(id++, next_size(), tag_pose(Vec3(-1.8, -0.2 + 0.2 * i, 1.2 + 0.7 * i), -Vec3::UnitX(), Vec3::UnitZ(), -0.2 * i)));
  for (int i = 0; i < 3; ++i)
    m.push_back(marker(id++, next_size(), tag_pose(Vec3(1.8, 0.1 - 0.2 * i, 1.3 + 0.7 * i), Vec3::UnitX(), -Vec3::UnitZ(), 0.15 * i)));
  // Board: normal tilted 30 deg up from -z (printed faces look up toward the cameras).
  const Vec3 into = Vec3(0, -std::sin(30 * kDeg), std::cos(30 * kDeg));
  for (int i = 0; i < 3; ++i)
    m.push_back(marker(id++, next_size(), tag_pose(Vec3(-0.35 + 0.35 * i, 0.6, 1.9 + 0.02 * i), into, Vec3::UnitX(), 0.3 * i)));
  return m;
}

std::vector<Rigid3> grid_views() {
  std::vector<Rigid3> v;
  for (int i = 0; i < 5; ++i)
    for (int j = 0; j < 5; ++j) {
      const Vec3 c(-0.8 + 0.4 * j, -0.4 + 0.2 * i, -0.4 + 0.05 * (i + j));
      v.push_back(look_at_cv(c, Vec3(0.15 * (j - 2), 0.1, 2.4)));
    }
  return v;
}

std::vector<Rigid3> orbit_views() {
  std::vector<Rigid3> v;
  const Vec3 centre(0, 0.1, 2.0);
  for (int k = 0; k < 12; ++k) {
    const double a = (-55 + 10 * k) * kDeg;
    v.push_back(look_at_cv(centre + 1.5 * Vec3(std::sin(a), -0.25, -std::cos(a)), centre));
  }
  return v;
}

// Projections of the visible tags (whole quad inside the image, printed face
// toward the camera, view ray within 80 deg of the normal) plus noise.
std::vector<TagDetection> observe(const CameraModel& cam, const Rigid3& T_world_cam, const std::vector<MarkerInfo>& markers,
                                  double sigma_px, std::mt19937& rng, double max_angle = 80 * kDeg) {
  std::normal_distribution<double> noise(0.0, 1.0);
  std::vector<TagDetection> out;
  const Rigid3 T_cam_world = T_world_cam.inverse();
  for (const MarkerInfo& m : markers) {
    const Rigid3& T = *m.T_world_tag;
    const Vec3 to_cam = T_world_cam.translation() - T.translation();
    const double cos_a = -T.linear().col(2).dot(to_cam.normalized());
    if (cos_a < std::cos(max_angle)) continue;
    TagDetection d;
    d.id = m.id;
    d.family = m.family;
    bool ok = true;
    const auto corners = tag_corners(m.size);
    for (int k = 0; k < 4; ++k) {
      const auto q = cam.project(T_cam_world * (T * corners[k]));
      if (!q || q->x() < 0 || q->y() < 0 || q->x() > cam.width - 1 || q->y() > cam.height - 1) {
        ok = false;
        break;
      }
      d.corners[k] = *q + sigma_px * Vec2(noise(rng), noise(rng));
    }
    if (!ok) continue;
    d.corners_library = d.corners;
    out.push_back(d);
  }
  return out;
}

double rot_err(const Rigid3& a, const Rigid3& b) { return rotation_angle_between(a.linear(), b.linear()); }
double pos_err(const Rigid3& a, const Rigid3& b) { return (a.translation() - b.translation()).norm(); }

bool all_finite(const ViewPose& vp) {
  bool ok = vp.T_world_cam.matrix().allFinite() && std::isfinite(vp.rms_px);
  for (const PoseCandidate& c : vp.candidates) ok &= c.T_world_cam.matrix().allFinite() && std::isfinite(c.rms_px);
  return ok;
}

// The candidate nearer the truth in rotation.
int nearest_candidate(const ViewPose& vp, const Rigid3& truth) {
  if (vp.candidates.size() < 2) return 0;
  return rot_err(vp.candidates[0].T_world_cam, truth) <= rot_err(vp.candidates[1].T_world_cam, truth) ? 0 : 1;
}

// ---------------------------------------------------------------------------
TEST(EstimateViewPose, NoiseFreeMultiTagRecoversTruth) {
  const CameraModel cam = test_camera();
  const auto markers = room();
  std::mt19937 rng(1);
  auto views = grid_views();
  const auto orbit = orbit_views();
  views.insert(views.end(), orbit.begin(), orbit.end());
  double worst_rot = 0, worst_pos = 0;
  int used = 0;
  for (const Rigid3& truth : views) {
    const auto dets = observe(cam, truth, markers, 0.0, rng);
    ASSERT_GE(dets.size(), 2u);
    const ViewPose vp = estimate_view_pose(cam, dets, markers);
    ASSERT_EQ(vp.status, Status::kOk) << vp.note;
    EXPECT_FALSE(vp.ambiguous);
    EXPECT_EQ(vp.tags, int(dets.size()));
    EXPECT_EQ(vp.points, 4 * int(dets.size()));
    EXPECT_LT(vp.rms_px, 1e-6);
    worst_rot = std::max(worst_rot, rot_err(vp.T_world_cam, truth));
    worst_pos = std::max(worst_pos, pos_err(vp.T_world_cam, truth));
    ++used;
  }
  std::printf("noise-free multi-tag over %d views: worst rotation %.2e rad, centre %.2e m\n", used, worst_rot, worst_pos);
  EXPECT_LT(worst_rot, 1e-6);
  EXPECT_LT(worst_pos, 1e-6);
}

TEST(EstimateViewPose, MultiTagIsMuchMoreAccurateThanSingleTag) {
  const CameraModel cam = test_camera();
  const auto markers = room();
  std::mt19937 rng(2);
  auto views = grid_views();
  const auto orbit = orbit_views();
  views.insert(views.end(), orbit.begin(), orbit.end());
  // Single tag: the largest tag of each view, and the better of its two IPPE
  // candidates (the comparison is about noise, not ambiguity).
  double multi_pos = 0, multi_rot = 0, single_pos = 0, single_rot = 0;
  int n = 0;
  for (int rep = 0; rep < 3; ++rep)
    for (const Rigid3& truth : views) {
      const auto dets = observe(cam, truth, markers, 0.1, rng);
      const ViewPose vp = estimate_view_pose(cam, dets, markers);
      ASSERT_EQ(vp.status, Status::kOk) << vp.note;
      ASSERT_GE(vp.tags, 2);
      multi_pos += std::pow(pos_err(vp.T_world_cam, truth), 2);
      multi_rot += std::pow(rot_err(vp.T_world_cam, truth), 2);
      const TagDetection* largest = &dets[0];
      for (const TagDetection& d : dets) {
        auto area = [](const TagDetection& t) {
          return std::abs((t.corners[2] - t.corners[0]).x() * (t.corners[3] - t.corners[1]).y() -
                          (t.corners[2] - t.corners[0]).y() * (t.corners[3] - t.corners[1]).x());
        };
        if (area(d) > area(*largest)) largest = &d;
      }
      const ViewPose one = estimate_view_pose(cam, {*largest}, markers);
      ASSERT_TRUE(all_finite(one));
      ASSERT_FALSE(one.candidates.empty());
      const Rigid3& T = one.candidates[nearest_candidate(one, truth)].T_world_cam;
      single_pos += std::pow(pos_err(T, truth), 2);
      single_rot += std::pow(rot_err(T, truth), 2);
      ++n;
    }
  const double pos_ratio = std::sqrt(single_pos / multi_pos), rot_ratio = std::sqrt(single_rot / multi_rot);
  std::printf("0.1 px noise, %d views, rms errors: multi-tag %.3g mm %.3g deg; largest tag alone %.3g mm %.3g deg; "
              "ratio %.1f (centre), %.1f (rotation)\n",
              n, 1e3 * std::sqrt(multi_pos / n), std::sqrt(multi_rot / n) / kDeg, 1e3 * std::sqrt(single_pos / n),
              std::sqrt(single_rot / n) / kDeg, pos_ratio, rot_ratio);
  EXPECT_GT(pos_ratio, 8.0);
  EXPECT_GT(rot_ratio, 8.0);
}

// A 20 px tag, nearly fronto-parallel, 0.3 px noise: the wrong IPPE solution
// often has the lower error, so the estimator must either be right or say
// that it is ambiguous, never silently wrong.
struct SmallTagTrial {
  Rigid3 truth;
  std::vector<TagDetection> dets;
  std::vector<MarkerInfo> markers;
};
SmallTagTrial small_tag_trial(const CameraModel& cam, std::mt19937& rng, double tilt) {
  std::uniform_real_distribution<double> u(-1, 1);
  SmallTagTrial t;
  const double size = 0.1, dist = cam.fx * size / 20.0;  // 20 px
  t.markers = {marker(7, size, tag_pose(Vec3(0.3, -0.2, 5.0), Eigen::AngleAxisd(tilt, Vec3(u(rng), u(rng), 0).normalized()) * Vec3::UnitZ(),
                                        Vec3::UnitX(), u(rng)))};
  const Vec3 target = t.markers[0].T_world_tag->translation();
  const Vec3 c = target - dist * Vec3(0.3 * u(rng), 0.3 * u(rng), 1).normalized();
  t.truth = look_at_cv(c, target + Vec3(0.3 * u(rng), 0.3 * u(rng), 0));
  t.dets = observe(cam, t.truth, t.markers, 0.3, rng);
  return t;
}

TEST(EstimateViewPose, SmallTagIsRightOrFlaggedAmbiguous) {
  const CameraModel cam = test_camera();
  std::mt19937 rng(3);
  int ambiguous = 0, decisive = 0, wrong_silent = 0, lower_error_wrong = 0, truth_absent = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const SmallTagTrial t = small_tag_trial(cam, rng, (2 + 28 * (trial % 8) / 7.0) * kDeg);
    ASSERT_EQ(t.dets.size(), 1u);
    const ViewPose vp = estimate_view_pose(cam, t.dets, t.markers);
    ASSERT_TRUE(all_finite(vp));
    ASSERT_FALSE(vp.candidates.empty());
    ASSERT_LE(vp.candidates.size(), 2u);
    if (vp.candidates.size() == 2) {
      EXPECT_LE(vp.candidates[0].rms_px, vp.candidates[1].rms_px);
    }
    const int right = nearest_candidate(vp, t.truth);
    if (right != 0) ++lower_error_wrong;
    if (vp.ambiguous) {
      ++ambiguous;
      EXPECT_EQ(vp.status, Status::kIllConditioned);
      EXPECT_EQ(vp.candidates.size(), 2u);
      // The truth is one of the candidates (within the noise of a 20 px tag).
      if (rot_err(vp.candidates[right].T_world_cam, t.truth) > 25 * kDeg) ++truth_absent;
    } else {
      ++decisive;
      EXPECT_EQ(vp.status, Status::kOk);
      if (right != 0) ++wrong_silent;
    }
  }
  std::printf("20 px tag, 0.3 px noise, 200 trials: %d ambiguous, %d decisive, %d silently wrong; "
              "lower-error solution wrong in %d; better candidate > 25 deg off in %d\n",
              ambiguous, decisive, wrong_silent, lower_error_wrong, truth_absent);
  EXPECT_EQ(wrong_silent, 0);
  EXPECT_GT(lower_error_wrong, 0);  // the trap is real
}

TEST(EstimateViewPose, LargeObliqueTagIsDecisive) {
  const CameraModel cam = test_camera();
  std::mt19937 rng(4);
  int decisive = 0;
  for (int trial = 0; trial < 50; ++trial) {
    // 0.16 m tag at 1 m (~130 px), 50 deg from the view ray.
    const std::vector<MarkerInfo> markers = {
        marker(1, 0.16, tag_pose(Vec3(0, 0, 1), Eigen::AngleAxisd(50 * kDeg, Vec3::UnitY()) * Vec3::UnitZ(), Vec3::UnitX(), 0.1 * trial))};
    const Rigid3 truth = look_at_cv(Vec3(0.01 * (trial % 5), 0, 0), Vec3(0, 0, 1));
    const auto dets = observe(cam, truth, markers, 0.1, rng);
    ASSERT_EQ(dets.size(), 1u);
    const ViewPose vp = estimate_view_pose(cam, dets, markers);
    ASSERT_TRUE(all_finite(vp));
    if (!vp.ambiguous) {
      ++decisive;
      EXPECT_EQ(nearest_candidate(vp, truth), 0);
      EXPECT_LT(rot_err(vp.T_world_cam, truth), 1 * kDeg);
    }
  }
  std::printf("130 px tag at 50 deg, 0.1 px noise: decisive in %d of 50\n", decisive);
  EXPECT_GE(decisive, 45);
}

// ---------------------------------------------------------------------------
// A small tag seen alone in view 1; views 0 and 2 also see a board of four
// tags beside it (a hand-held sequence: 4 cm and ~2 deg per step). Returns the
// number of ambiguous middle views, resolved ones and wrong resolutions.
void resolve_trials(double tilt_min_deg, double tilt_max_deg, std::uint32_t seed, int* ambiguous, int* resolved, int* wrong) {
  *ambiguous = *resolved = *wrong = 0;
  const CameraModel cam = test_camera();
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 200; ++trial) {
    const SmallTagTrial t = small_tag_trial(cam, rng, (tilt_min_deg + (tilt_max_deg - tilt_min_deg) * (trial % 5) / 4.0) * kDeg);
    std::vector<MarkerInfo> markers = t.markers;
    const Vec3 board_c = t.truth * Vec3(0.0, 0.0, 1.5);
    for (int k = 0; k < 4; ++k)
      markers.push_back(marker(20 + k, 0.12,
                               tag_pose(board_c + t.truth.linear() * Vec3(-0.15 + 0.3 * (k % 2), -0.15 + 0.3 * (k / 2), 0.05 * k),
                                        t.truth.linear().col(2), t.truth.linear().col(0), 0.2 * k)));
    std::vector<ViewPose> seq;
    std::vector<Rigid3> truths;
    for (int step = -1; step <= 1; ++step) {
      Rigid3 T = t.truth;
      T.translation() += 0.04 * step * t.truth.linear().col(0);
      T.linear() = Eigen::AngleAxisd(2 * kDeg * step, Vec3(u(rng), u(rng), u(rng)).normalized()).toRotationMatrix() * T.linear();
      truths.push_back(T);
      std::vector<TagDetection> dets = step == 0 ? t.dets : observe(cam, T, markers, 0.3, rng);
      if (step != 0)
        dets.erase(std::remove_if(dets.begin(), dets.end(), [](const TagDetection& d) { return d.id == 7; }), dets.end());
      seq.push_back(estimate_view_pose(cam, dets, markers));
    }
    ASSERT_EQ(seq[0].status, Status::kOk);
    ASSERT_EQ(seq[2].status, Status::kOk);
    if (!seq[1].ambiguous) continue;
    ++*ambiguous;
    const ViewPose before = seq[1];
    const int right = nearest_candidate(before, truths[1]);
    resolve_ambiguities(seq);
    ASSERT_TRUE(all_finite(seq[1]));
    if (seq[1].status == Status::kOk) {
      EXPECT_FALSE(seq[1].ambiguous);
      EXPECT_NE(seq[1].note.find("resolved"), std::string::npos);
      ++*resolved;
      if (rot_err(seq[1].T_world_cam, before.candidates[right].T_world_cam) > 1e-12) ++*wrong;
    } else {
      EXPECT_EQ(seq[1].status, Status::kIllConditioned);
      EXPECT_NE(seq[1].note.find("single tag, IPPE ambiguity unresolved"), std::string::npos);
      EXPECT_LT(rot_err(seq[1].T_world_cam, before.candidates[0].T_world_cam), 1e-12);
    }
  }
}

TEST(ResolveAmbiguities, NeighbourViewsPickTheRightCandidate) {
  int ambiguous, resolved, wrong;
  resolve_trials(20, 35, 5, &ambiguous, &resolved, &wrong);
  std::printf("resolve_ambiguities, 20 px tag tilted 20-35 deg: %d of %d ambiguous views resolved, %d wrongly\n", resolved,
              ambiguous, wrong);
  EXPECT_GT(ambiguous, 150);
  EXPECT_GE(resolved, 0.9 * ambiguous);
  EXPECT_EQ(wrong, 0);
}

TEST(ResolveAmbiguities, NearlyFrontoParallelIsRightOrUnresolved) {
  int ambiguous, resolved, wrong;
  resolve_trials(2, 12, 15, &ambiguous, &resolved, &wrong);
  std::printf("resolve_ambiguities, 20 px tag tilted 2-12 deg: %d of %d ambiguous views resolved, %d wrongly\n", resolved,
              ambiguous, wrong);
  EXPECT_GT(ambiguous, 150);
  EXPECT_EQ(wrong, 0);
}

TEST(ResolveAmbiguities, LoneAmbiguousViewIsIllConditioned) {
  const CameraModel cam = test_camera();
  std::mt19937 rng(6);
  for (int trial = 0; trial < 20; ++trial) {
    const SmallTagTrial t = small_tag_trial(cam, rng, 5 * kDeg);
    std::vector<ViewPose> seq = {estimate_view_pose(cam, t.dets, t.markers)};
    if (!seq[0].ambiguous) continue;
    const Rigid3 best = seq[0].candidates[0].T_world_cam;
    resolve_ambiguities(seq);
    EXPECT_EQ(seq[0].status, Status::kIllConditioned);
    EXPECT_NE(seq[0].note.find("single tag, IPPE ambiguity unresolved"), std::string::npos) << seq[0].note;
    EXPECT_LT(rot_err(seq[0].T_world_cam, best), 1e-12);
    EXPECT_TRUE(all_finite(seq[0]));
    return;
  }
  FAIL() << "no ambiguous trial";
}

// ---------------------------------------------------------------------------
TEST(EstimateViewPose, TagsAt75DegreesToTheViewRay) {
  const CameraModel cam = test_camera();
  std::mt19937 rng(7);
  // Four 0.16 m tags in the plane z = 3, seen at 75 deg from 1.5 m.
  std::vector<MarkerInfo> markers;
  for (int k = 0; k < 4; ++k)
    markers.push_back(marker(k, 0.16, tag_pose(Vec3(-0.25 + 0.5 * (k % 2), -0.25 + 0.5 * (k / 2), 3.0), Vec3::UnitZ(), Vec3::UnitX(), 0.3 * k)));
  double worst_rot = 0, worst_pos = 0;
  for (int trial = 0; trial < 20; ++trial) {
    const double a = 75 * kDeg;
    const Vec3 target(0.02 * trial - 0.2, 0, 3.0);
    const Rigid3 truth = look_at_cv(target + 1.5 * Vec3(-std::sin(a), 0.05, -std::cos(a)), target);
    const auto dets = observe(cam, truth, markers, 0.1, rng, 85 * kDeg);
    ASSERT_GE(dets.size(), 2u) << trial;
    const ViewPose vp = estimate_view_pose(cam, dets, markers);
    ASSERT_EQ(vp.status, Status::kOk) << vp.note;
    ASSERT_TRUE(all_finite(vp));
    worst_rot = std::max(worst_rot, rot_err(vp.T_world_cam, truth));
    worst_pos = std::max(worst_pos, pos_err(vp.T_world_cam, truth));
  }
  std::printf("tags at 75 deg, 0.1 px: worst rotation %.3g deg, centre %.3g mm\n", worst_rot / kDeg, 1e3 * worst_pos);
  EXPECT_LT(worst_rot, 0.2 * kDeg);
  EXPECT_LT(worst_pos, 5e-3);
}

TEST(EstimateViewPose, WorldOriginOneKilometreAway) {
  const CameraModel cam = test_camera();
  const auto near = room();
  Rigid3 T_far_near = Rigid3::Identity();
  T_far_near.linear() = Eigen::AngleAxisd(0.7, Vec3(1, 2, 3).normalized()).toRotationMatrix();
  T_far_near.translation() = Vec3(1000.0, -400.0, 700.0);
  std::vector<MarkerInfo> far = near;
  for (MarkerInfo& m : far) m.T_world_tag = T_far_near * *m.T_world_tag;
  double worst_free = 0, worst_diff = 0;
  for (const Rigid3& truth : grid_views()) {
    std::mt19937 rng_a(8), rng_b(8);
    const auto dets_free = observe(cam, truth, near, 0.0, rng_a);
    const ViewPose free_far = estimate_view_pose(cam, dets_free, far);
    ASSERT_EQ(free_far.status, Status::kOk);
    worst_free = std::max(worst_free, pos_err(free_far.T_world_cam, T_far_near * truth));
    // With noise: the same answer as near the origin.
    const auto dets = observe(cam, truth, near, 0.2, rng_b);
    const ViewPose a = estimate_view_pose(cam, dets, near);
    const ViewPose b = estimate_view_pose(cam, dets, far);
    ASSERT_EQ(b.status, Status::kOk);
    worst_diff = std::max(worst_diff, pos_err(T_far_near * a.T_world_cam, b.T_world_cam));
    EXPECT_LT(rot_err(T_far_near * a.T_world_cam, b.T_world_cam), 1e-8);
  }
  std::printf("world origin 1 km away: noise-free centre error %.2e m, noisy far vs near %.2e m\n", worst_free, worst_diff);
  EXPECT_LT(worst_free, 1e-6);
  EXPECT_LT(worst_diff, 1e-6);
}

TEST(EstimateViewPose, DegenerateInputsAreInsufficient) {
  const CameraModel cam = test_camera();
  auto markers = room();
  std::mt19937 rng(9);
  const Rigid3 truth = grid_views()[12];
  const auto good = observe(cam, truth, markers, 0.0, rng);
  ASSERT_GE(good.size(), 2u);
  auto expect_insufficient = [&](const std::vector<TagDetection>& dets, const std::vector<MarkerInfo>& ms, const char* what) {
    const ViewPose vp = estimate_view_pose(cam, dets, ms);
    EXPECT_EQ(vp.status, Status::kInsufficient) << what;
    EXPECT_TRUE(all_finite(vp)) << what;
    EXPECT_FALSE(vp.note.empty()) << what;
  };
  expect_insufficient({}, markers, "no detections");
  TagDetection collapsed = good[0];
  for (Vec2& c : collapsed.corners) c = Vec2(400, 300);
  expect_insufficient({collapsed}, markers, "corners at one pixel");
  TagDetection line = good[0];
  for (int k = 0; k < 4; ++k) line.corners[k] = Vec2(400 + 10 * k, 300 + 5 * k);
  expect_insufficient({line}, markers, "collinear corners");
  TagDetection nan = good[0];
  nan.corners[2].x() = std::nan("");
  expect_insufficient({nan}, markers, "NaN corner");
  TagDetection mirrored = good[0];
  mirrored.mirrored = true;
  expect_insufficient({mirrored}, markers, "mirrored only");
  TagDetection unknown = good[0];
  unknown.id = 999;
  expect_insufficient({unknown}, markers, "unknown id");
  TagDetection wrong_family = good[0];
  wrong_family.family = "tag25h9";
  expect_insufficient({wrong_family}, markers, "other family");
  auto no_poses = markers;
  for (MarkerInfo& m : no_poses) m.T_world_tag.reset();
  expect_insufficient(good, no_poses, "map without poses");
  auto zero_size = markers;
  for (MarkerInfo& m : zero_size) m.size = 0;
  expect_insufficient(good, zero_size, "zero tag size");
  // Two tags at the same place: still one tag's worth of points, never NaN.
  auto same_place = markers;
  for (MarkerInfo& m : same_place) m.T_world_tag = markers[0].T_world_tag, m.size = markers[0].size;
  const ViewPose vp = estimate_view_pose(cam, good, same_place);
  EXPECT_TRUE(all_finite(vp));
  // Empty inputs of the other estimators.
  std::vector<ViewPose> none;
  resolve_ambiguities(none);
  const LayoutInit layout = initialise_layout(cam, {}, no_poses);
  EXPECT_EQ(layout.status, Status::kInsufficient);
  EXPECT_EQ(layout.T_world_tag.size(), no_poses.size());
  const IntrinsicsInit intr = initialise_intrinsics(1280, 960, {}, markers);
  EXPECT_EQ(intr.status, Status::kInsufficient);
  EXPECT_TRUE(std::isfinite(intr.camera.fx));
}

// ---------------------------------------------------------------------------
std::vector<ViewDetections> room_views(const CameraModel& cam, const std::vector<MarkerInfo>& markers,
                                       const std::vector<Rigid3>& poses, double sigma, std::mt19937& rng) {
  std::vector<ViewDetections> views;
  for (size_t i = 0; i < poses.size(); ++i) {
    ViewDetections v;
    v.view = "view" + std::to_string(i);
    v.tags = observe(cam, poses[i], markers, sigma, rng);
    views.push_back(v);
  }
  return views;
}

// Errors of the recovered layout relative to the gauge tag.
// Tags seen in fewer than `min_views` views are only checked for finiteness.
void layout_errors(const LayoutInit& layout, const std::vector<MarkerInfo>& truth, int gauge_index, double* rot,
                   double* pos, int* placed, const std::vector<ViewDetections>& views = {}, int min_views = 0) {
  *rot = *pos = 0;
  *placed = 0;
  const Rigid3 T_gauge_world_true = truth[gauge_index].T_world_tag->inverse();
  const Rigid3 T_gauge_world = layout.T_world_tag[gauge_index]->inverse();
  for (size_t i = 0; i < truth.size(); ++i) {
    if (!layout.T_world_tag[i]) continue;
    ASSERT_TRUE(layout.T_world_tag[i]->matrix().allFinite());
    ++*placed;
    int seen = 0;
    for (const ViewDetections& v : views)
      for (const TagDetection& d : v.tags) seen += d.id == truth[i].id;
    if (seen < min_views) continue;
    const Rigid3 est = T_gauge_world * *layout.T_world_tag[i];
    const Rigid3 tru = T_gauge_world_true * *truth[i].T_world_tag;
    *rot = std::max(*rot, rot_err(est, tru));
    *pos = std::max(*pos, pos_err(est, tru));
  }
}

TEST(InitialiseLayout, RecoversTagPosesRelativeToTheGauge) {
  const CameraModel cam = test_camera();
  const auto truth = room();
  std::mt19937 rng(10);
  auto poses = grid_views();
  const auto orbit = orbit_views();
  poses.insert(poses.end(), orbit.begin(), orbit.end());
  const auto views = room_views(cam, truth, poses, 0.1, rng);
  auto unknown = truth;
  for (MarkerInfo& m : unknown) m.T_world_tag.reset();
  unknown.push_back(marker(99, 0.1, Rigid3::Identity()));  // never seen
  unknown.back().T_world_tag.reset();
  const LayoutInit layout = initialise_layout(cam, views, unknown);
  // Tag 8 is seen in one view only: placed, but the result says so.
  EXPECT_EQ(layout.status, Status::kIllConditioned) << layout.note;
  EXPECT_NE(layout.note.find("tag 8 seen in one view only"), std::string::npos) << layout.note;
  EXPECT_EQ(layout.gauge_tag_id, 3);
  ASSERT_EQ(layout.T_world_tag.size(), unknown.size());
  EXPECT_FALSE(layout.T_world_tag.back().has_value());
  ASSERT_TRUE(layout.T_world_tag[0].has_value());
  EXPECT_LT((layout.T_world_tag[0]->matrix() - Mat4::Identity()).norm(), 1e-12);
  double rot, pos;
  int placed;
  layout_errors(layout, truth, 0, &rot, &pos, &placed, views, 3);
  std::printf("layout, %zu views, 0.1 px: %d of %zu tags placed, tags seen in >= 3 views: worst %.3g deg, %.3g mm (%s)\n",
              views.size(), placed, truth.size(), rot / kDeg, 1e3 * pos, layout.note.c_str());
  EXPECT_EQ(placed, int(truth.size()));
  EXPECT_LT(rot, 1.0 * kDeg);
  EXPECT_LT(pos, 15e-3);

  // Some poses known: they are kept, the rest lands in their frame.
  auto partial = unknown;
  partial[4].T_world_tag = truth[4].T_world_tag;
  partial[9].T_world_tag = truth[9].T_world_tag;
  const LayoutInit anchored = initialise_layout(cam, views, partial);
  EXPECT_NE(anchored.status, Status::kInsufficient) << anchored.note;
  EXPECT_EQ(anchored.gauge_tag_id, truth[4].id);
  EXPECT_LT((anchored.T_world_tag[4]->matrix() - truth[4].T_world_tag->matrix()).norm(), 1e-12);
  EXPECT_LT((anchored.T_world_tag[9]->matrix() - truth[9].T_world_tag->matrix()).norm(), 1e-12);
  double worst_world = 0;
  for (size_t i = 0; i < truth.size(); ++i) {
    ASSERT_TRUE(anchored.T_world_tag[i].has_value()) << i;
    worst_world = std::max(worst_world, pos_err(*anchored.T_world_tag[i], *truth[i].T_world_tag));
  }
  std::printf("layout anchored on two known tags: worst world position error %.3g mm\n", 1e3 * worst_world);
  EXPECT_LT(worst_world, 25e-3);
}

TEST(InitialiseLayout, OnlyThreeViews) {
  const CameraModel cam = test_camera();
  const auto truth = room();
  std::mt19937 rng(11);
  const auto orbit = orbit_views();
  const auto views = room_views(cam, truth, {orbit[3], orbit[6], orbit[9]}, 0.1, rng);
  auto unknown = truth;
  for (MarkerInfo& m : unknown) m.T_world_tag.reset();
  const LayoutInit layout = initialise_layout(cam, views, unknown);
  EXPECT_NE(layout.status, Status::kInsufficient) << layout.note;
  double rot, pos;
  int placed;
  const int gauge = int(std::find_if(unknown.begin(), unknown.end(), [&](const MarkerInfo& m) { return m.id == layout.gauge_tag_id; }) -
                        unknown.begin());
  ASSERT_LT(gauge, int(unknown.size()));
  layout_errors(layout, truth, gauge, &rot, &pos, &placed, views, 2);
  std::printf("layout from three views: %d tags placed, status %s, worst %.3g deg, %.3g mm (%s)\n", placed,
              status_name(layout.status), rot / kDeg, 1e3 * pos, layout.note.c_str());
  EXPECT_GE(placed, 8);
  // Few views, gauge tag seen small: rough, for the bundle adjustment to refine.
  EXPECT_LT(rot, 3.0 * kDeg);
  EXPECT_LT(pos, 0.12);
}

// ---------------------------------------------------------------------------
TEST(InitialiseIntrinsics, WithinOnePercentFromNoisyCorners) {
  const CameraModel cam = test_camera();
  const auto markers = room();
  std::mt19937 rng(12);
  auto poses = grid_views();
  const auto orbit = orbit_views();
  poses.insert(poses.end(), orbit.begin(), orbit.end());
  const auto views = room_views(cam, markers, poses, 0.2, rng);
  const IntrinsicsInit known = initialise_intrinsics(1280, 960, views, markers);
  ASSERT_EQ(known.status, Status::kOk) << known.note;
  std::printf("intrinsics, known map: fx %.2f fy %.2f cx %.2f cy %.2f k1 %.4f k2 %.4f rms %.3f px (%s)\n", known.camera.fx,
              known.camera.fy, known.camera.cx, known.camera.cy, known.camera.dist[0], known.camera.dist[1], known.rms_px,
              known.note.c_str());
  EXPECT_LT(std::abs(known.camera.fx / cam.fx - 1), 0.01);
  EXPECT_LT(std::abs(known.camera.fy / cam.fy - 1), 0.01);
  EXPECT_LT(known.rms_px, 0.5);

  auto unknown = markers;
  for (MarkerInfo& m : unknown) m.T_world_tag.reset();
  const IntrinsicsInit single = initialise_intrinsics(1280, 960, views, unknown);
  ASSERT_NE(single.status, Status::kInsufficient) << single.note;
  std::printf("intrinsics, tags alone: fx %.2f fy %.2f cx %.2f cy %.2f k1 %.4f k2 %.4f rms %.3f px (%s)\n", single.camera.fx,
              single.camera.fy, single.camera.cx, single.camera.cy, single.camera.dist[0], single.camera.dist[1], single.rms_px,
              single.note.c_str());
  // Single tags constrain the focal length weakly (pnp.cpp): a rough start only.
  EXPECT_LT(std::abs(single.camera.fx / cam.fx - 1), 0.10);
}

TEST(InitialiseIntrinsics, OneOrientationIsInsufficient) {
  const CameraModel cam = test_camera();
  const auto markers = room();
  std::mt19937 rng(13);
  // The same view repeated: every group has one of a few orientations only... one view of the back wall.
  std::vector<MarkerInfo> back(markers.begin(), markers.begin() + 5);
  const auto views = room_views(cam, back, {grid_views()[12]}, 0.1, rng);
  const IntrinsicsInit r = initialise_intrinsics(1280, 960, views, back);
  EXPECT_EQ(r.status, Status::kInsufficient) << r.note;
  EXPECT_TRUE(std::isfinite(r.camera.fx));
}

}  // namespace
}  // namespace lfsim::calib
