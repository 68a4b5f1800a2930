// Mirror facets: flipped intrinsics, virtual cameras, planes, mirror-only
// calibration (Takahashi et al. 2012) and facet assignment, on synthetic
// projections (no images).
//
// Scene: a camera at (0, 1.3, 0.1) looking +z (OpenCV axes, y down) at a 3x3
// array of 0.3 m facets (pitch 0.32 m) 1 m away; each facet's normal bisects
// the directions to the camera and to a target on a wall of tags 2.5 m behind
// the camera, so every facet's virtual camera looks at the wall. A tag is
// observed through a facet when all four reflected rays hit the facet
// rectangle, its printed face is towards the virtual camera and it lies in
// the image. Facets are numbered row-major, top-left first as the camera sees
// them (docs/dataset.md).
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>

#include <opencv2/calib3d.hpp>

#include "lfsim/calib/facets.h"
#include "lfsim/core/apriltag.h"

namespace lfsim::calib {
namespace {

constexpr double kPi = 3.14159265358979323846;
const Mat4 kFlip4 = Vec4(-1, 1, 1, 1).asDiagonal();

CameraModel test_camera() {
  CameraModel c = CameraModel::pinhole(1280, 960, 820, 820);
  c.dist = {-0.08, 0.015, 4e-4, -6e-4, 0.002};
  return c;
}

struct Facet {
  Plane plane;
  Vec3 centre, u, v;  // u, v: in-plane axes of the rectangle
  double half = 0.15;
};

struct Scene {
  CameraModel camera = test_camera();
  Rigid3 T_world_cam = Rigid3::Identity();
  std::vector<Facet> facets;
  std::vector<MarkerInfo> markers;
  std::vector<TagDetection> detections;  // facet = truth id
};

Facet make_facet(const Vec3& centre, const Vec3& n) {
  Facet f;
  f.centre = centre;
  f.plane.n = n.normalized();
  f.plane.d = f.plane.n.dot(centre);
  f.u = Vec3::UnitY().cross(f.plane.n).normalized();
  f.v = f.plane.n.cross(f.u);
  return f;
}

Rigid3 truth_virtual(const Scene& s, int f) {
  Rigid3 T;
  T.matrix() = reflection(s.facets[f].plane) * s.T_world_cam.matrix() * kFlip4;
  return T;
}

// Projects every tag corner through every facet (see the header comment).
void observe(Scene& s, double noise_px, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_px);
  const Vec3 c_cam = s.T_world_cam.translation();
  const Rigid3 T_cam_world = s.T_world_cam.inverse();
  s.detections.clear();
  for (int f = 0; f < static_cast<int>(s.facets.size()); ++f) {
    const Facet& fa = s.facets[f];
    const Mat4 M = reflection(fa.plane);
    const Vec3 c_virtual = (M * c_cam.homogeneous()).head<3>();
    for (const MarkerInfo& m : s.markers) {
      const Rigid3& T_world_tag = *m.T_world_tag;
      // Printed face (-z of the tag) towards the virtual camera.
      if ((c_virtual - T_world_tag.translation()).dot(-T_world_tag.linear().col(2)) <= 0) continue;
      TagDetection det;
      det.id = m.id;
      det.family = m.family;
      det.mirrored = true;
      det.facet = f;
      bool ok = true;
      const std::array<Vec3, 4> corners = tag_corners(m.size);
      for (int k = 0; k < 4 && ok; ++k) {
        const Vec3 X = T_world_tag * corners[k];
        const Vec3 Xr = (M * X.homogeneous()).head<3>();
        const double denom = fa.plane.n.dot(Xr - c_cam);
        const double t = (fa.plane.d - fa.plane.n.dot(c_cam)) / denom;
        const Vec3 hit = c_cam + t * (Xr - c_cam);
        ok = t > 0 && t < 1 && std::abs(fa.u.dot(hit - fa.centre)) <= fa.half &&
             std::abs(fa.v.dot(hit - fa.centre)) <= fa.half;
        const std::optional<Vec2> q = s.camera.project(T_cam_world * Xr);
        ok = ok && q && q->x() >= -0.5 && q->x() <= s.camera.width - 0.5 && q->y() >= -0.5 &&
             q->y() <= s.camera.height - 0.5;
        if (ok) det.corners[k] = *q;
      }
      if (!ok) continue;
      if (noise_px > 0)
        for (Vec2& q : det.corners) q += Vec2(noise(rng), noise(rng));
      det.corners_library = det.corners;
      s.detections.push_back(det);
    }
  }
}

Scene make_scene(double noise_px, unsigned seed = 1) {
  Scene s;
  // OpenCV camera looking +z with y down: x right = world -x.
  s.T_world_cam.linear() << -1, 0, 0, 0, -1, 0, 0, 0, 1;
  s.T_world_cam.translation() = Vec3(0, 1.3, 0.1);
  const Vec3 c_cam = s.T_world_cam.translation();
  const Vec3 target(0.3, 1.5, -2.4);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) {
      // Row 0 at the top (high y), column 0 on the left (world +x).
      const Vec3 centre((1 - c) * 0.32, 1.3 + (1 - r) * 0.32, 1.1);
      const Vec3 n = (c_cam - centre).normalized() + (target - centre).normalized();
      s.facets.push_back(make_facet(centre, n));
    }
  // Wall at z = -2.4, printed faces along +z: tag axes x = +x, y = -y, z = -z.
  int id = 0;
  for (int i = 0; i < 16; ++i)
    for (int j = 0; j < 16; ++j) {
      MarkerInfo m;
      m.id = id++;
      m.family = "tag36h11";
      m.size = 0.14;
      Rigid3 T = Rigid3::Identity();
      T.linear() = Vec3(1, -1, -1).asDiagonal();
      T.translation() = Vec3(-1.2 + 0.2 * j, 0.0 + 0.2 * i, -2.4);
      m.T_world_tag = T;
      s.markers.push_back(m);
    }
  observe(s, noise_px, seed);
  return s;
}

double rot_err(const Rigid3& a, const Rigid3& b) { return rotation_angle_between(a.linear(), b.linear()); }
double pos_err(const Rigid3& a, const Rigid3& b) { return (a.translation() - b.translation()).norm(); }
double normal_err(const Plane& a, const Plane& b) { return std::acos(std::min(1.0, a.n.dot(b.n))); }

std::vector<TagDetection> only_facet(const std::vector<TagDetection>& dets, int f) {
  std::vector<TagDetection> out;
  for (const TagDetection& d : dets)
    if (d.facet == f) out.push_back(d);
  return out;
}

bool all_finite(const MirrorOnlyEstimate& e) {
  bool ok = e.T_world_cam.matrix().allFinite();
  for (const Plane& p : e.planes) ok = ok && p.n.allFinite() && std::isfinite(p.d);
  return ok;
}

// ---------------------------------------------------------------------------
TEST(FlippedIntrinsics, MatchesExplicitFlipOfTheImage) {
  const CameraModel cam = test_camera();
  const CameraModel flipped = flipped_intrinsics(cam);
  EXPECT_DOUBLE_EQ(flipped.cx, cam.width - 1 - cam.cx);
  // The wrong sign on p1 instead of p2 must be visible: this is the check of
  // each term's sign.
  CameraModel wrong = cam;
  wrong.cx = flipped.cx;
  wrong.dist[2] = -cam.dist[2];
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-0.6, 0.6);
  double worst = 0, worst_wrong = 0;
  for (int i = 0; i < 2000; ++i) {
    const Vec3 p(u(rng), 0.8 * u(rng), 1.0);
    const std::optional<Vec2> q = cam.project(p);
    const std::optional<Vec2> qf = flipped.project(Vec3(-p.x(), p.y(), p.z()));
    const std::optional<Vec2> qw = wrong.project(Vec3(-p.x(), p.y(), p.z()));
    ASSERT_TRUE(q && qf && qw);
    worst = std::max(worst, (*qf - Vec2(cam.width - 1 - q->x(), q->y())).norm());
    worst_wrong = std::max(worst_wrong, (*qw - Vec2(cam.width - 1 - q->x(), q->y())).norm());
  }
  EXPECT_LT(worst, 1e-9);
  EXPECT_GT(worst_wrong, 0.1);
  // The same against OpenCV itself: cv::projectPoints with the flipped
  // intrinsics on x-negated points is the mirror image of CameraModel::project.
  std::vector<cv::Point3d> obj;
  std::vector<Vec2> expect;
  for (int i = 0; i < 200; ++i) {
    const Vec3 p(u(rng), 0.8 * u(rng), 1.0 + 0.5 * std::abs(u(rng)));
    obj.emplace_back(-p.x(), p.y(), p.z());
    const Vec2 q = *cam.project(p);
    expect.emplace_back(cam.width - 1 - q.x(), q.y());
  }
  const cv::Mat K = (cv::Mat_<double>(3, 3) << flipped.fx, 0, flipped.cx, 0, flipped.fy, flipped.cy, 0, 0, 1);
  const cv::Mat dist = (cv::Mat_<double>(1, 5) << flipped.dist[0], flipped.dist[1], flipped.dist[2],
                        flipped.dist[3], flipped.dist[4]);
  std::vector<cv::Point2d> img;
  cv::projectPoints(obj, cv::Mat::zeros(3, 1, CV_64F), cv::Mat::zeros(3, 1, CV_64F), K, dist, img);
  double worst_cv = 0;
  for (size_t i = 0; i < img.size(); ++i)
    worst_cv = std::max(worst_cv, (Vec2(img[i].x, img[i].y) - expect[i]).norm());
  EXPECT_LT(worst_cv, 1e-9);
}

TEST(Facets, SceneIsAsDescribed) {
  const Scene s = make_scene(0);
  std::vector<int> per_facet(9, 0);
  for (const TagDetection& d : s.detections) ++per_facet[d.facet];
  for (int f = 0; f < 9; ++f) EXPECT_GE(per_facet[f], 8) << "facet " << f;
  // Facet 0 is top-left in the image.
  const Vec2 q0 = *s.camera.project(s.T_world_cam.inverse() * s.facets[0].centre);
  const Vec2 q8 = *s.camera.project(s.T_world_cam.inverse() * s.facets[8].centre);
  EXPECT_LT(q0.x(), q8.x());
  EXPECT_LT(q0.y(), q8.y());
}

TEST(VirtualCamera, NoiseFreeRecoveryIsExact) {
  const Scene s = make_scene(0);
  for (int f = 0; f < 9; ++f) {
    const VirtualCamera v = estimate_virtual_camera(s.camera, s.markers, s.detections, f);
    ASSERT_EQ(v.status, Status::kOk) << v.note;
    EXPECT_EQ(v.facet, f);
    EXPECT_GE(v.tags, 8);
    EXPECT_LT(v.rms_px, 1e-7);
    EXPECT_LT(rot_err(v.T_world_virtual, truth_virtual(s, f)), 1e-9) << "facet " << f;
    EXPECT_LT(pos_err(v.T_world_virtual, truth_virtual(s, f)), 1e-9) << "facet " << f;
  }
}

TEST(VirtualCamera, SingleTagAndMissingFacet) {
  const Scene s = make_scene(0);
  std::vector<TagDetection> one = only_facet(s.detections, 4);
  one.resize(1);
  const VirtualCamera v = estimate_virtual_camera(s.camera, s.markers, one, 4);
  EXPECT_NE(v.status, Status::kInsufficient);
  EXPECT_EQ(v.tags, 1);
  EXPECT_LT(rot_err(v.T_world_virtual, truth_virtual(s, 4)), 1e-8) << v.note;
  EXPECT_LT(pos_err(v.T_world_virtual, truth_virtual(s, 4)), 1e-8) << v.note;
  std::printf("single tag through facet 4: status %s, rms %.2e px %s\n", status_name(v.status), v.rms_px,
              v.note.c_str());
  // Noisy single tags: never NaN, never insufficient; the status says
  // whether IPPE could tell its two solutions apart. These tags are ~25 px
  // wide at 4.5 m (virtual distance), so most are genuinely ambiguous (the two
  // solutions differ by < 0.5 px), and the out-of-plane rotation of the ones
  // that are not is only known to degrees: ~ (noise / side px) x (distance / side).
  const Scene noisy = make_scene(0.05, 13);
  int ill = 0, total = 0;
  double worst_ok = 0;
  for (const TagDetection& d : noisy.detections) {
    const VirtualCamera vs = estimate_virtual_camera(noisy.camera, noisy.markers, {d}, d.facet);
    ASSERT_NE(vs.status, Status::kInsufficient);
    ASSERT_TRUE(vs.T_world_virtual.matrix().allFinite());
    ++total;
    if (vs.status == Status::kIllConditioned) {
      ++ill;
      EXPECT_FALSE(vs.note.empty());
    } else {
      worst_ok = std::max(worst_ok, rot_err(vs.T_world_virtual, truth_virtual(noisy, d.facet)));
    }
  }
  EXPECT_LT(worst_ok, 15 * kPi / 180);
  std::printf("single tags at 0.05 px: %d of %d ill-conditioned; worst rotation error of the others %.2f deg\n", ill,
              total, worst_ok * 180 / kPi);
  // A facet showing no tag.
  const VirtualCamera none = estimate_virtual_camera(s.camera, s.markers, only_facet(s.detections, 3), 4);
  EXPECT_EQ(none.status, Status::kInsufficient);
  EXPECT_EQ(none.tags, 0);
  EXPECT_FALSE(none.note.empty());
}

TEST(PlaneFromCameras, ExactAndWithNoise) {
  const Scene s = make_scene(0);
  for (int f = 0; f < 9; ++f) {
    const Plane p = plane_from_cameras(s.T_world_cam, truth_virtual(s, f));
    EXPECT_LT(normal_err(p, s.facets[f].plane), 1e-7);  // acos near 1: 1e-7 rad is 5e-15 in the cosine
    EXPECT_LT((p.n - s.facets[f].plane.n).norm(), 1e-12);
    EXPECT_NEAR(p.d, s.facets[f].plane.d, 1e-12);
    EXPECT_GT(p.n.dot(s.T_world_cam.translation()), p.d);
  }
  const Scene noisy = make_scene(0.05, 11);
  double worst_n = 0, worst_d = 0, worst_centre_n = 0;
  for (int f = 0; f < 9; ++f) {
    const VirtualCamera v = estimate_virtual_camera(noisy.camera, noisy.markers, noisy.detections, f);
    ASSERT_EQ(v.status, Status::kOk);
    const Plane p = plane_from_cameras(noisy.T_world_cam, v.T_world_virtual);
    const Plane& truth = noisy.facets[f].plane;
    // The alternative the implementation rejects: the normal from the centres.
    const Vec3 n_centres = (noisy.T_world_cam.translation() - v.T_world_virtual.translation()).normalized();
    const double en = normal_err(p, truth), ed = std::abs(p.d - truth.d);
    const double ec = std::acos(std::min(1.0, n_centres.dot(truth.n)));
    std::printf("facet %d (%d tags, rms %.3f px): normal error %.4f deg (from centres: %.4f deg), d error %.3f mm\n",
                f, v.tags, v.rms_px, en * 180 / kPi, ec * 180 / kPi, ed * 1e3);
    worst_n = std::max(worst_n, en);
    worst_d = std::max(worst_d, ed);
    worst_centre_n = std::max(worst_centre_n, ec);
  }
  std::printf("0.05 px: worst normal error %.4f deg (centres %.4f deg), worst d error %.3f mm\n",
              worst_n * 180 / kPi, worst_centre_n * 180 / kPi, worst_d * 1e3);
  EXPECT_LT(worst_n, 0.05 * kPi / 180);
  EXPECT_LT(worst_d, 2e-3);
}

// ---------------------------------------------------------------------------
TEST(MirrorOnly, NoiseFreeFromTruthAndFromEstimates) {
  const Scene s = make_scene(0);
  std::vector<Rigid3> truth, est;
  for (int f = 0; f < 9; ++f) {
    truth.push_back(truth_virtual(s, f));
    est.push_back(estimate_virtual_camera(s.camera, s.markers, s.detections, f).T_world_virtual);
  }
  for (const std::vector<Rigid3>* input : {&truth, &est}) {
    const MirrorOnlyEstimate e = camera_from_virtual_cameras(*input);
    ASSERT_EQ(e.status, Status::kOk) << e.note;
    ASSERT_EQ(e.planes.size(), 9u);
    EXPECT_LT(rot_err(e.T_world_cam, s.T_world_cam), 1e-6);
    EXPECT_LT(pos_err(e.T_world_cam, s.T_world_cam), 1e-6);
    for (int f = 0; f < 9; ++f) {
      EXPECT_LT((e.planes[f].n - s.facets[f].plane.n).norm(), 1e-6) << f;
      EXPECT_NEAR(e.planes[f].d, s.facets[f].plane.d, 1e-6) << f;
    }
  }
  // Three facets (corners of the array) suffice.
  const MirrorOnlyEstimate e3 = camera_from_virtual_cameras({truth[0], truth[2], truth[6]});
  ASSERT_EQ(e3.status, Status::kOk) << e3.note;
  EXPECT_LT(rot_err(e3.T_world_cam, s.T_world_cam), 1e-9);
  EXPECT_LT(pos_err(e3.T_world_cam, s.T_world_cam), 1e-9);
  EXPECT_LT((e3.planes[2].n - s.facets[6].plane.n).norm(), 1e-9);
}

TEST(MirrorOnly, WithNoise) {
  const Scene s = make_scene(0.05, 23);
  std::vector<Rigid3> est;
  for (int f = 0; f < 9; ++f) est.push_back(estimate_virtual_camera(s.camera, s.markers, s.detections, f).T_world_virtual);
  const MirrorOnlyEstimate e = camera_from_virtual_cameras(est);
  ASSERT_EQ(e.status, Status::kOk) << e.note;
  double worst_n = 0, worst_d = 0;
  for (int f = 0; f < 9; ++f) {
    worst_n = std::max(worst_n, normal_err(e.planes[f], s.facets[f].plane));
    worst_d = std::max(worst_d, std::abs(e.planes[f].d - s.facets[f].plane.d));
  }
  const double er = rot_err(e.T_world_cam, s.T_world_cam), ep = pos_err(e.T_world_cam, s.T_world_cam);
  std::printf("mirror-only, 9 facets, 0.05 px: camera rotation %.4f deg, centre %.2f mm; planes: normal %.4f deg, "
              "d %.2f mm\n",
              er * 180 / kPi, ep * 1e3, worst_n * 180 / kPi, worst_d * 1e3);
  EXPECT_LT(er, 0.2 * kPi / 180);
  EXPECT_LT(ep, 0.02);
  EXPECT_LT(worst_n, 0.2 * kPi / 180);
  EXPECT_LT(worst_d, 0.02);
  const MirrorOnlyEstimate e3 = camera_from_virtual_cameras({est[0], est[2], est[6]});
  ASSERT_EQ(e3.status, Status::kOk) << e3.note;
  std::printf("mirror-only, facets 0, 2, 6, 0.05 px: camera rotation %.4f deg, centre %.2f mm\n",
              rot_err(e3.T_world_cam, s.T_world_cam) * 180 / kPi, pos_err(e3.T_world_cam, s.T_world_cam) * 1e3);
  EXPECT_LT(pos_err(e3.T_world_cam, s.T_world_cam), 0.05);
}

TEST(MirrorOnly, InsufficientAndIllConditioned) {
  const Scene s = make_scene(0);
  for (int count : {0, 1, 2}) {
    std::vector<Rigid3> v;
    for (int f = 0; f < count; ++f) v.push_back(truth_virtual(s, f));
    const MirrorOnlyEstimate e = camera_from_virtual_cameras(v);
    EXPECT_EQ(e.status, Status::kInsufficient) << count;
    EXPECT_FALSE(e.note.empty());
    EXPECT_TRUE(all_finite(e));
  }
  // Two of three facets 0.5 deg apart: effectively two mirrors.
  auto virtual_of = [&](const Plane& p) {
    Rigid3 T;
    T.matrix() = reflection(p) * s.T_world_cam.matrix() * kFlip4;
    return T;
  };
  Plane a = s.facets[0].plane, c = s.facets[8].plane;
  Plane b = a;
  b.n = (so3_exp(Vec3(0.5 * kPi / 180, 0, 0)) * a.n).normalized();
  const MirrorOnlyEstimate e = camera_from_virtual_cameras({virtual_of(a), virtual_of(b), virtual_of(c)});
  EXPECT_EQ(e.status, Status::kIllConditioned);
  EXPECT_FALSE(e.note.empty());
  EXPECT_TRUE(all_finite(e));
  std::printf("0.5 deg: %s\n", e.note.c_str());
  // Identical facets: no rotation between virtual cameras at all.
  const MirrorOnlyEstimate same = camera_from_virtual_cameras({virtual_of(a), virtual_of(a), virtual_of(a)});
  EXPECT_EQ(same.status, Status::kIllConditioned);
  EXPECT_TRUE(all_finite(same));
  // Normals in one plane (a row aimed at a target at camera height): the
  // relative rotation axes are all parallel.
  std::vector<Rigid3> row;
  const Vec3 c_cam = s.T_world_cam.translation();
  for (int col = 0; col < 3; ++col) {
    const Vec3 centre((1 - col) * 0.32, 1.3, 1.1);
    const Vec3 n = (c_cam - centre).normalized() + (Vec3(0.3, 1.3, -2.4) - centre).normalized();
    row.push_back(virtual_of(make_facet(centre, n).plane));
  }
  const MirrorOnlyEstimate coplanar = camera_from_virtual_cameras(row);
  EXPECT_EQ(coplanar.status, Status::kIllConditioned);
  EXPECT_TRUE(all_finite(coplanar));
}

// ---------------------------------------------------------------------------
int count_mismatches(const std::vector<TagDetection>& assigned, const std::vector<TagDetection>& truth) {
  int bad = 0;
  for (size_t i = 0; i < truth.size(); ++i) bad += assigned[i].facet != truth[i].facet;
  return bad;
}

std::vector<TagDetection> cleared(std::vector<TagDetection> d) {
  for (TagDetection& t : d) t.facet = -1;
  return d;
}

TEST(AssignFacets, RowMajorNumberingMatchesTruth) {
  // (Checked once over 15 seeds per noise level, all exact; one seed kept.)
  for (double noise : {0.0, 0.05, 0.3, 0.6}) {
    const Scene s = make_scene(noise, 5);
    std::vector<TagDetection> d = cleared(s.detections);
    // A direct detection stays -1.
    TagDetection direct = s.detections[0];
    direct.mirrored = false;
    direct.facet = -1;
    d.push_back(direct);
    const auto t0 = std::chrono::steady_clock::now();
    const std::string note = assign_facets(s.camera, s.markers, 9, {}, std::nullopt, d);
    const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_TRUE(note.empty()) << note;
    EXPECT_EQ(d.back().facet, -1);
    d.pop_back();
    EXPECT_EQ(count_mismatches(d, s.detections), 0) << "noise " << noise;
    std::printf("assign_facets, %zu detections, noise %.2f px: %.1f ms\n", d.size(), noise, ms);
  }
}

TEST(AssignFacets, UnknownTagPosesByProximity) {
  Scene s = make_scene(0.05, 9);
  for (MarkerInfo& m : s.markers)
    if (m.id % 5 == 0) m.T_world_tag.reset();
  std::vector<TagDetection> d = cleared(s.detections);
  const std::string note = assign_facets(s.camera, s.markers, 9, {}, std::nullopt, d);
  EXPECT_TRUE(note.empty()) << note;
  EXPECT_EQ(count_mismatches(d, s.detections), 0);
}

TEST(AssignFacets, FacetShowingNoTag) {
  const Scene s = make_scene(0.05, 3);
  std::vector<TagDetection> truth;
  for (const TagDetection& t : s.detections)
    if (t.facet != 4) truth.push_back(t);
  std::vector<TagDetection> d = cleared(truth);
  const std::string note = assign_facets(s.camera, s.markers, 9, {}, std::nullopt, d);
  std::printf("no tag through facet 4, no layout: %s\n", note.c_str());
  EXPECT_NE(note.find("cannot number facets: 8 group(s)"), std::string::npos) << note;
  for (const TagDetection& t : d) EXPECT_EQ(t.facet, -1);
  // With a nominal layout (0.3 deg and 5 mm off) and the camera pose.
  std::vector<Plane> layout;
  std::mt19937 rng(4);
  std::normal_distribution<double> g(0, 1);
  for (const Facet& f : s.facets) {
    Plane p = f.plane;
    p.n = (so3_exp(Vec3(g(rng), g(rng), g(rng)).normalized() * 0.3 * kPi / 180) * p.n).normalized();
    p.d += 0.005;
    layout.push_back(p);
  }
  d = cleared(truth);
  const std::string note2 = assign_facets(s.camera, s.markers, 9, layout, s.T_world_cam, d);
  EXPECT_TRUE(note2.empty()) << note2;
  EXPECT_EQ(count_mismatches(d, truth), 0);
  // A layout without the camera pose: the pose comes from the mirror views.
  d = cleared(truth);
  const std::string note3 = assign_facets(s.camera, s.markers, 9, layout, std::nullopt, d);
  EXPECT_TRUE(note3.empty()) << note3;
  EXPECT_EQ(count_mismatches(d, truth), 0);
  // And on the full set.
  d = cleared(s.detections);
  EXPECT_TRUE(assign_facets(s.camera, s.markers, 9, layout, s.T_world_cam, d).empty());
  EXPECT_EQ(count_mismatches(d, s.detections), 0);
  // A layout of the wrong size is reported, not guessed.
  d = cleared(s.detections);
  layout.pop_back();
  EXPECT_FALSE(assign_facets(s.camera, s.markers, 9, layout, s.T_world_cam, d).empty());
  for (const TagDetection& t : d) EXPECT_EQ(t.facet, -1);
}

TEST(AssignFacets, EndToEndMirrorOnlyCalibration) {
  // assign -> virtual cameras -> camera and planes, no direct view, no layout.
  const Scene s = make_scene(0.05, 17);
  std::vector<TagDetection> d = cleared(s.detections);
  ASSERT_TRUE(assign_facets(s.camera, s.markers, 9, {}, std::nullopt, d).empty());
  std::vector<Rigid3> v;
  for (int f = 0; f < 9; ++f) {
    const VirtualCamera vc = estimate_virtual_camera(s.camera, s.markers, d, f);
    ASSERT_EQ(vc.status, Status::kOk);
    v.push_back(vc.T_world_virtual);
  }
  const MirrorOnlyEstimate e = camera_from_virtual_cameras(v);
  ASSERT_EQ(e.status, Status::kOk);
  EXPECT_LT(pos_err(e.T_world_cam, s.T_world_cam), 0.02);
  EXPECT_LT(rot_err(e.T_world_cam, s.T_world_cam), 0.2 * kPi / 180);
}

}  // namespace
}  // namespace lfsim::calib
