// Mirrored detections against the facet borders (facets.h facet_border_check,
// facet_seen_at) and the outlier rule on the detections of a facet
// (noise_model.h select_outliers, the first solve's weights).
//
// Truths derived here: the facets are squares facing a pinhole camera, so
// their image borders are analytic (x = cx + f X / Z); the margin is half a
// cell and a pixel of the tag; the outlier case is a bundle problem whose
// corners carry Gaussian noise of known sigma per kind (refined, library),
// where no detection is an outlier.
#include <array>
#include <cstdint>
#include <string>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "bundle_problems.h"
#include "lfsim/calib/bundle.h"
#include "lfsim/calib/facets.h"
#include "lfsim/calib/internal/noise_model.h"
#include "lfsim/core/apriltag.h"

namespace lfsim::calib {
namespace {

constexpr double kF = 800;

CameraModel pinhole() { return CameraModel::pinhole(1280, 960, kF, kF); }  // cx 639.5, cy 479.5

// A facet facing the camera (world = camera frame, looking along +z): the
// rectangle [x0, x1] x [y0, y1] at depth z, corners in tag_corners order.
std::array<Vec3, 4> facet_at(double x0, double x1, double y0, double y1, double z) {
  return {Vec3(x0, y1, z), Vec3(x1, y1, z), Vec3(x1, y0, z), Vec3(x0, y0, z)};
}

// An axis-aligned square detection [xl, xl + side] x [yt, yt + side] (px),
// corners in tag_corners order (tag x along image x, tag y along image y).
TagDetection square_det(double xl, double yt, double side, int facet) {
  TagDetection d;
  d.mirrored = true;
  d.facet = facet;
  d.corners = {Vec2(xl, yt + side), Vec2(xl + side, yt + side), Vec2(xl + side, yt), Vec2(xl, yt)};
  d.corners_library = d.corners;
  return d;
}

// Two facets side by side at 1 m, 1 cm apart: facet 0 spans x in [-0.3, 0],
// i.e. image x in [399.5, 639.5], facet 1 x in [0.01, 0.31] (647.5 .. 887.5);
// both y in [-0.15, 0.15] (359.5 .. 599.5).
std::vector<std::array<Vec3, 4>> two_facets() {
  return {facet_at(-0.3, 0.0, -0.15, 0.15, 1.0), facet_at(0.01, 0.31, -0.15, 0.15, 1.0)};
}

FacetBorder check(const std::vector<std::array<Vec3, 4>>& facets, const TagDetection& d) {
  return facet_border_check(pinhole(), Rigid3::Identity(), facets, d, tag_family("tag36h11").width_at_border);
}

TEST(FacetBorder, SeenFacetFollowsTheProjectedOutlineAndTheNearestFacet) {
  const auto facets = two_facets();
  const CameraModel cam = pinhole();
  EXPECT_EQ(facet_seen_at(cam, Rigid3::Identity(), facets, Vec2(500, 480)), 0);
  EXPECT_EQ(facet_seen_at(cam, Rigid3::Identity(), facets, Vec2(639.0, 480)), 0);
  EXPECT_EQ(facet_seen_at(cam, Rigid3::Identity(), facets, Vec2(643.5, 480)), -1);  // the gap
  EXPECT_EQ(facet_seen_at(cam, Rigid3::Identity(), facets, Vec2(648.0, 480)), 1);
  EXPECT_EQ(facet_seen_at(cam, Rigid3::Identity(), facets, Vec2(500, 600.0)), -1);  // below the array
  // A third facet nearer the camera hides part of facet 0.
  auto with_front = facets;
  with_front.push_back(facet_at(-0.05, -0.02, -0.05, 0.05, 0.5));  // image x 559.5 .. 607.5, y 399.5 .. 559.5
  EXPECT_EQ(facet_seen_at(cam, Rigid3::Identity(), with_front, Vec2(580, 480)), 2);
  EXPECT_EQ(facet_seen_at(cam, Rigid3::Identity(), with_front, Vec2(550, 480)), 0);
}

TEST(FacetBorder, TagStraddlingAFacetBorderIsCut) {
  const auto facets = two_facets();
  // 40 px tag36h11: cells of 5 px, margin 2.5 + 1 = 3.5 px beyond the quad.
  EXPECT_EQ(check(facets, square_det(560, 460, 40, 0)), FacetBorder::kInside);        // right edge 600
  EXPECT_EQ(check(facets, square_det(639.5 - 44, 460, 40, 0)), FacetBorder::kInside);  // 4 px from the border
  EXPECT_EQ(check(facets, square_det(639.5 - 43, 460, 40, 0)), FacetBorder::kCut);     // 3 px: margin crosses
  EXPECT_EQ(check(facets, square_det(610, 460, 40, 0)), FacetBorder::kCut);  // across the gap into facet 1
  EXPECT_EQ(check(facets, square_det(630, 460, 40, 1)), FacetBorder::kCut);  // facet 1's, reaching into facet 0
  EXPECT_EQ(check(facets, square_det(460, 460, 40, 0)), FacetBorder::kInside);
  EXPECT_EQ(check(facets, square_det(460, 557.5, 40, 0)), FacetBorder::kCut);  // margin 1.5 px below (599.5)
  // Assigned to facet 0 but wholly in facet 1: the layout disagrees, not a cut.
  EXPECT_EQ(check(facets, square_det(700, 460, 40, 0)), FacetBorder::kOutside);
  // Hidden in part by a facet nearer the camera.
  auto with_front = facets;
  with_front.push_back(facet_at(-0.05, -0.02, -0.05, 0.05, 0.5));
  EXPECT_EQ(check(facets, square_det(519, 460, 40, 0)), FacetBorder::kInside);
  EXPECT_EQ(check(with_front, square_det(519, 460, 40, 0)), FacetBorder::kCut);  // margin reaches 562.5 > 559.5
}

TEST(FacetBorder, ReflectionBlockedByANeighbourIsCut) {
  // Facet 0 turned 30 deg about y (normal (-0.5, 0, -0.866)): a camera ray
  // along +z reflects towards (-0.866, 0, -0.5), across facet 1, which stands
  // beside it nearer the camera. Where the reflection meets facet 1's back,
  // facet 0 shows no scene.
  const Mat3 R = Eigen::AngleAxisd(30 * M_PI / 180, Vec3::UnitY()).toRotationMatrix();
  const Vec3 c0(-0.16, 0, 1.0), n = R * Vec3(0, 0, -1);
  std::array<Vec3, 4> tilted = facet_at(-0.15, 0.15, -0.15, 0.15, 0.0);
  for (Vec3& c : tilted) c = R * c + c0;
  const std::vector<std::array<Vec3, 4>> facets = {tilted, facet_at(-0.7, -0.3, -0.15, 0.15, 0.9)};
  const CameraModel cam = pinhole();
  int blocked = 0, free = 0;
  for (double x = 300; x < 640; x += 4) {
    const std::optional<Vec3> ray = cam.unproject(Vec2(x, 480));
    ASSERT_TRUE(ray);
    const Vec3 u = ray->normalized();
    // Independently: where the ray meets facet 0's plane, within its square?
    const Vec3 P = (n.dot(c0) / n.dot(u)) * u;
    const Vec3 local = R.transpose() * (P - c0);
    if (std::abs(local.x()) > 0.15 || std::abs(local.y()) > 0.15) continue;
    const Vec3 D = (0.9 / u.z()) * u;  // facet 1's plane, nearer: is it in the way?
    if (D.x() >= -0.7 && D.x() <= -0.3 && std::abs(D.y()) <= 0.15 && D.norm() < P.norm()) continue;
    const Vec3 r = u - 2 * u.dot(n) * n;
    const double s = (0.9 - P.z()) / r.z();
    const Vec3 Q = P + s * r;
    const bool hits = s > 0 && Q.x() >= -0.7 && Q.x() <= -0.3 && std::abs(Q.y()) <= 0.15;
    EXPECT_EQ(facet_seen_at(cam, Rigid3::Identity(), facets, Vec2(x, 480)), hits ? -1 : 0) << "x " << x;
    (hits ? blocked : free) += 1;
  }
  EXPECT_GT(blocked, 0);
  EXPECT_GT(free, 0);
}

// ---------------------------------------------------------------------------
// Outliers among a facet's detections.
// ---------------------------------------------------------------------------

TEST(FacetOutliers, AtMostOnePerFacetAndNeverAFacetsLast) {
  // 40 direct detections at 0.1, facet 0 with two detections far off, facet 1
  // with one: only the worse of facet 0 may go (the other's residual is
  // evidence only after a solve without it), facet 1's last never.
  std::vector<TagDetection> dets(43, square_det(100, 100, 80, -1));
  for (int i = 0; i < 40; ++i) dets[i].mirrored = false;
  dets[40].facet = 0, dets[41].facet = 0, dets[42].facet = 1;
  std::vector<DetectionResidual> res;
  for (std::size_t i = 0; i < dets.size(); ++i) {
    Vec8 r = Vec8::Zero();
    for (int k = 0; k < 4; ++k) r(2 * k) = 0.1;
    res.push_back({&dets[i], static_cast<int>(i) % 4, r});
  }
  res[40].r(0) = 30, res[41].r(0) = 20, res[42].r(0) = 25;
  NoiseModel model(true);
  model.estimate(res);
  EXPECT_EQ(model.select_outliers(res), (std::vector<int>{40}));
}

// The adjustment's passes (calibrate.cpp Adjustment::Run) on a bundle problem
// with Gaussian corner noise: refined corners sigma 0.01 px, library corners
// 0.15 px (the noise model's 15x), some of each through a facet. The first
// solve takes its weights from a fresh noise model, then the model is
// estimated and outliers selected twice. With `cut_px` > 0 one library
// detection in the facet has two corners moved that far along x, as a tag
// cut by the facet's border. Returns the selected detections (dets indices;
// the cut one is 11).
std::vector<int> selected_outliers(std::uint64_t seed, double cut_px) {
  constexpr double kRefinedSigma = 0.01, kLibrarySigma = 0.15;
  std::mt19937_64 rng(seed);
  BundleProblem pb;
  pb.camera = CameraModel::pinhole(1280, 960, 820, 820);
  pb.T_world_cam = {Rigid3::Identity()};
  pb.facets = {{Vec3(0, 0, -1), -1.2}};  // z = 1.2, reflecting towards the camera
  // Direct tags on a wall at 2 m (refined), and tags behind the camera seen
  // through the facet (z = -0.8: their mirror images at 3.2 m), half of them
  // library detections.
  struct Tag {
    Vec3 p;
    int facet;
    bool refined;
  };
  std::vector<Tag> tags;
  for (int i = 0; i < 10; ++i) tags.push_back({Vec3(-0.8 + 0.18 * i, 0.3 * ((i % 3) - 1), 2.0), -1, true});
  for (int i = 0; i < 6; ++i) tags.push_back({Vec3(-0.5 + 0.2 * i, 0.25 * ((i % 2) * 2 - 1), -0.8), 0, i % 2 == 0});
  std::vector<TagDetection> dets;
  for (const Tag& t : tags) {
    Rigid3 T = Rigid3::Identity();
    // Printed face along -z of the tag frame: towards the camera for the wall,
    // towards the facet (+z) for the tags behind the camera.
    if (t.facet >= 0) T.linear() = Eigen::AngleAxisd(M_PI, Vec3::UnitY()).toRotationMatrix();
    T.translation() = t.p;
    pb.T_world_tag.push_back(T);
    pb.tag_size.push_back(0.12);
    const int tag = static_cast<int>(pb.T_world_tag.size()) - 1;
    EXPECT_TRUE(test::observe(pb, 0, tag, t.facet)) << tag;
    TagDetection d;
    d.mirrored = t.facet >= 0;
    d.facet = t.facet;
    d.refined = t.refined;
    std::normal_distribution<double> n(0.0, t.refined ? kRefinedSigma : kLibrarySigma);
    for (int k = 0; k < 4; ++k) {
      BundleObservation& o = pb.observations[pb.observations.size() - 4 + k];
      o.px += Vec2(n(rng), n(rng));
      if (dets.size() == 11 && (k == 0 || k == 3)) o.px.x() += cut_px;
      d.corners[k] = o.px;
    }
    d.corners_library = d.corners;
    dets.push_back(d);
  }
  NoiseModel model(false);  // independent corners, as drawn here
  model.assume_kind_ratio();  // as the adjustment's first solve
  BundleOptions bo;
  bo.estimate_facets = true;
  bo.covariance = false;
  std::vector<bool> rejected(dets.size(), false);
  const auto solve = [&] {
    BundleProblem p = pb;
    p.observations.clear();
    for (std::size_t i = 0; i < dets.size(); ++i)
      for (int k = 0; k < 4 && !rejected[i]; ++k) {
        BundleObservation o = pb.observations[4 * i + k];
        o.weight = model.weight(dets[i]);
        p.observations.push_back(o);
      }
    const BundleResult r = bundle_adjust(p, bo);
    EXPECT_EQ(r.status, Status::kOk) << r.message;
    return r;
  };
  std::vector<int> out;
  BundleResult r = solve();
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<DetectionResidual> res;
    std::vector<int> index;  // into dets, per residual
    for (std::size_t i = 0; i < dets.size(); ++i) {
      if (rejected[i]) continue;
      Vec8 e;
      for (int k = 0; k < 4; ++k) {
        Vec3 X = r.T_world_tag[i] * tag_corners(0.12)[k];
        if (dets[i].facet >= 0) X = (reflection(r.facets[0]) * X.homogeneous()).head<3>();
        e.segment<2>(2 * k) = r.camera.project_unchecked(r.T_world_cam[0].inverse() * X) - dets[i].corners[k];
      }
      res.push_back({&dets[i], 0, e});
      index.push_back(static_cast<int>(i));
    }
    model.estimate(res);
    for (int i : model.select_outliers(res)) {
      rejected[index[i]] = true;
      out.push_back(index[i]);
    }
    r = solve();
  }
  return out;
}

TEST(FacetOutliers, NoiseOnlyKeepsEveryGoodDetectionOfAFacet) {
  for (std::uint64_t seed = 1; seed <= 10; ++seed)
    EXPECT_EQ(selected_outliers(seed, 0.0), std::vector<int>{}) << "seed " << seed;
}

// One cut library tag 1.5 px off among the facet's good detections (as on
// tagroom-mirrors): at most it is selected, never a good one in its place.
TEST(FacetOutliers, CutTagDoesNotTakeTheFacetsGoodDetectionsWithIt) {
  for (std::uint64_t seed = 1; seed <= 10; ++seed)
    for (int i : selected_outliers(seed, 1.5)) EXPECT_EQ(i, 11) << "seed " << seed << ": a good detection selected";
}

}  // namespace
}  // namespace lfsim::calib
