// The stability sweep's hard cases that need the valid-radius mask or the
// facet solver (strong distortion with and without masking, facets 0.5 deg
// apart, a facet with no tag): each case's row (stability_case_row, as the
// sweep runs it) against truths derived here on their own: the valid radius
// of k1 alone in closed form, the monotonicity of k1, k2 from the
// discriminant, the projection by hand (pinhole and k1 written out, the
// reflection as a Householder map), and the mirror normals from the
// eigenvector of the virtual camera's rotation rather than from the library's
// plane fit.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include <Eigen/Eigenvalues>

#include "lfsim/calib/detect.h"
#include "lfsim/calib/facets.h"
#include "lfsim/core/apriltag.h"
#include "lfsim/report/stability.h"

namespace lfsim::report {
namespace {

constexpr double kDeg = M_PI / 180.0;

bool has(const Json& row, const std::string& what) {
  return row["note"].get<std::string>().find(what) != std::string::npos;
}

// The camera model written out (k1, k2 only, as these cases use): camera
// frame point -> pixel.
Vec2 project_by_hand(const CameraModel& c, const Vec3& p) {
  const double x = p.x() / p.z(), y = p.y() / p.z(), r2 = x * x + y * y;
  const double f = 1 + c.dist[0] * r2 + c.dist[1] * r2 * r2;
  return Vec2(c.fx * x * f + c.cx, c.fy * y * f + c.cy);
}

// Worst corner error of each detection against its truth entry (same id, same
// mirroring, nearest sighting); -1 when a detection matches none.
double worst_corner_error(const std::vector<calib::TagDetection>& dets, const StabilityCaseImage& c) {
  double worst = 0;
  for (const calib::TagDetection& d : dets) {
    double best = INFINITY;
    for (const StabilityTruth& t : c.truth) {
      if (t.id != d.id || t.mirrored != d.mirrored || !t.projected) continue;
      double e = 0;
      for (int k = 0; k < 4; ++k) e = std::max(e, (d.corners[k] - t.corners_px[k]).norm());
      best = std::min(best, e);
    }
    if (!std::isfinite(best)) return -1;
    worst = std::max(worst, best);
  }
  return worst;
}

TEST(StabilityHardCases, StrongDistortionWithMaskingRefusesTheTagAcrossTheValidRadius) {
  const std::string name = "strong distortion with masking";
  const StabilityCaseImage c = stability_case_image(name, 0, 1);
  const CameraModel& cam = c.camera;
  ASSERT_LT(cam.dist[0], 0);
  ASSERT_EQ(cam.dist[1], 0);
  // r (1 + k1 r^2) stops growing at r^2 = -1 / (3 k1), where r_d = 2/3 r.
  const double r_max = std::sqrt(-1.0 / (3 * cam.dist[0]));
  const double rd_max_px = cam.fx * 2.0 / 3.0 * r_max;
  EXPECT_NEAR(rd_max_px, 351.4, 0.1);
  // Beyond it (with the sub-samples' half-diagonal to spare) the image is
  // black but for the noise; just inside, along the empty bottom-left
  // diagonal, it is the background.
  double beyond_sum = 0;
  int beyond = 0;
  for (int y = 0; y < cam.height; ++y)
    for (int x = 0; x < cam.width; ++x)
      if (std::hypot(x - cam.cx, y - cam.cy) > rd_max_px + 0.75) {
        beyond_sum += c.image.encoded[y * cam.width + x];
        ++beyond;
      }
  ASSERT_GT(beyond, 5000);
  EXPECT_LT(beyond_sum / beyond, 10.0);
  const Vec2 inside = Vec2(cam.cx, cam.cy) + (rd_max_px - 10) * Vec2(-0.8, 0.6);
  EXPECT_GT(c.image.encoded[std::lround(inside.y()) * cam.width + std::lround(inside.x())], 150);
  // Which tags reach beyond the valid radius, from the true poses alone
  // (camera at the origin): exactly one, id 2.
  std::vector<int> within;
  int across = -1;
  for (const calib::MarkerInfo& m : c.markers) {
    bool out = false;
    for (const Vec3& corner : tag_corners(m.size)) {
      const Vec3 p = c.T_world_cam.inverse() * (*m.T_world_tag * corner);
      out = out || std::hypot(p.x() / p.z(), p.y() / p.z()) > r_max;
    }
    if (out) across = m.id;
    else within.push_back(m.id);
  }
  EXPECT_EQ(across, 2);
  ASSERT_EQ(within.size(), 3u);
  // The truth corners against the projection by hand.
  for (const StabilityTruth& t : c.truth) {
    if (!t.projected) continue;
    const calib::MarkerInfo& m = c.markers[t.id];
    for (int k = 0; k < 4; ++k)
      EXPECT_LT((t.corners_px[k] - project_by_hand(cam, *m.T_world_tag * tag_corners(m.size)[k])).norm(), 1e-9);
  }
  // The row: the three tags inside found within a pixel, the one across
  // refused, no wrong detection.
  const Json row = stability_case_row(name, 1);
  EXPECT_EQ(row["status"], "ok") << row.dump();
  EXPECT_EQ(row["detected"], "3/4") << row.dump();
  EXPECT_TRUE(has(row, "1 tag(s) reach beyond it")) << row.dump();
  calib::DetectorOptions o;
  o.threads = 1;
  calib::TagDetector detector(o);
  const std::vector<calib::TagDetection> dets = detector.detect(c.image);
  std::vector<int> ids;
  for (const calib::TagDetection& d : dets) ids.push_back(d.id);
  std::sort(ids.begin(), ids.end());
  EXPECT_EQ(ids, within);
  const double worst = worst_corner_error(dets, c);
  EXPECT_GE(worst, 0);
  EXPECT_LT(worst, 1.0);
  EXPECT_NEAR(row["corner_max_px"].get<double>(), worst, 1e-9);
  EXPECT_TRUE(row["facet_normal_max_deg"].is_null());
}

TEST(StabilityHardCases, StrongDistortionWithoutMaskingHasAPreimageEverywhere) {
  const std::string name = "strong distortion without masking";
  const StabilityCaseImage c = stability_case_image(name, 0, 1);
  const CameraModel& cam = c.camera;
  // d/dr [r (1 + k1 r^2 + k2 r^4)] = 1 + 3 k1 s + 5 k2 s^2 (s = r^2) has no
  // real root: the radial map is monotonic, so nothing is masked.
  const double k1 = cam.dist[0], k2 = cam.dist[1];
  ASSERT_LT(k1, -0.3);
  EXPECT_LT(9 * k1 * k1 - 20 * k2, 0);
  // The image corners (far from the board, bottom right) are background.
  for (const Vec2& q : {Vec2(0, 0), Vec2(cam.width - 1, 0), Vec2(0, cam.height - 1)})
    EXPECT_GT(c.image.encoded[static_cast<int>(q.y()) * cam.width + static_cast<int>(q.x())], 150);
  const Json row = stability_case_row(name, 1);
  EXPECT_EQ(row["status"], "ok") << row.dump();
  EXPECT_EQ(row["detected"], "4/4") << row.dump();
  EXPECT_TRUE(has(row, "every pixel has a preimage")) << row.dump();
  for (const StabilityTruth& t : c.truth) {
    const calib::MarkerInfo& m = c.markers[t.id];
    for (int k = 0; k < 4; ++k)
      EXPECT_LT((t.corners_px[k] - project_by_hand(cam, c.T_world_cam.inverse() * (*m.T_world_tag * tag_corners(m.size)[k])))
                    .norm(),
                1e-9);
  }
  calib::DetectorOptions o;
  o.threads = 1;
  const std::vector<calib::TagDetection> dets = calib::TagDetector(o).detect(c.image);
  ASSERT_EQ(dets.size(), 4u);
  EXPECT_NEAR(row["corner_max_px"].get<double>(), worst_corner_error(dets, c), 1e-9);
  EXPECT_LT(row["corner_max_px"].get<double>(), 1.0);
}

// The mirror-array cases: the image, its detections (direct and mirrored),
// each mirrored detection's true facet from the truth's sightings.
struct ArrayRun {
  StabilityCaseImage c;
  std::vector<calib::TagDetection> dets;  // facet = the true one for mirrored detections
};

ArrayRun detect_array(const std::string& name) {
  ArrayRun r{stability_case_image(name, 0, 1), {}};
  calib::DetectorOptions o;
  o.threads = 1;
  o.mirrored = true;
  o.max_hamming = 1;
  r.dets = calib::TagDetector(o).detect(r.c.image);
  for (calib::TagDetection& d : r.dets) {
    double best = INFINITY;
    for (const StabilityTruth& t : r.c.truth) {
      if (t.id != d.id || t.mirrored != d.mirrored) continue;
      double e = 0;
      for (int k = 0; k < 4; ++k) e = std::max(e, (d.corners[k] - t.corners_px[k]).norm());
      if (e < best) best = e, d.facet = t.facet;
    }
  }
  return r;
}

// The truth's mirrored corners against a Householder reflection of the true
// corners and a pinhole projection by hand.
void expect_sightings_as_reflected(const StabilityCaseImage& c) {
  int mirrored = 0;
  for (const StabilityTruth& t : c.truth) {
    const calib::MarkerInfo* m = nullptr;
    for (const calib::MarkerInfo& x : c.markers)
      if (x.id == t.id) m = &x;
    ASSERT_TRUE(m);
    for (int k = 0; k < 4; ++k) {
      Vec3 X = *m->T_world_tag * tag_corners(m->size)[k];
      if (t.facet >= 0) {
        const calib::Plane& p = c.facets[t.facet];
        X -= 2 * (p.n.dot(X) - p.d) * p.n;
      }
      EXPECT_LT((t.corners_px[k] - project_by_hand(c.camera, c.T_world_cam.inverse() * X)).norm(), 1e-9);
    }
    mirrored += t.facet >= 0;
  }
  EXPECT_GE(mirrored, 12);
}

// A facet's normal from its virtual camera and the true camera alone:
// R_virtual = H R_cam F with H = I - 2 n n^T and F = diag(-1, 1, 1), so n is
// the eigenvector of R_virtual F R_cam^T for the eigenvalue -1 (sign: towards
// the camera, from the mirror's side of the virtual camera).
Vec3 normal_from_virtual(const Rigid3& T_world_cam, const Rigid3& T_world_virtual) {
  const Mat3 H = T_world_virtual.linear() * Vec3(-1, 1, 1).asDiagonal() * T_world_cam.linear().transpose();
  Eigen::SelfAdjointEigenSolver<Mat3> es(0.5 * (H + H.transpose()));
  Vec3 n = es.eigenvectors().col(0);  // eigenvalues ascending: -1 first
  if (n.dot(T_world_cam.translation() - T_world_virtual.translation()) < 0) n = -n;
  return n;
}

double angle_deg(const Vec3& a, const Vec3& b) { return std::acos(std::clamp(a.dot(b), -1.0, 1.0)) / kDeg; }

// How far the row's worst facet normal error may lie from the one computed
// here. Both come from the same virtual cameras (the same detections and
// solver); they differ in the real camera: here the true one, in the row the
// one estimated from the direct tags (plane_from_cameras), whose rotation is
// off by e = the row's rotation_max_deg, R_est = R_d R_cam. With M = R_virtual
// F R_cam^T (normal_from_virtual's matrix, nearly the reflection I - 2 n n^T)
// the row's matrix is R_est F R_virtual^T = R_d M^T; to first order, for
// R_d = I + [w]x, the eigenvector of the eigenvalue -1 of its symmetric part
// moves by (w x n) / 2 (the perturbation's n-column is -w x n, the eigen gap
// 2), so each facet's two normals are at most e / 2 apart, and so are the
// two maxima. Not 1e-9: the rows measure 4.0e-4 and 6.3e-4 deg, 0.21 and
// 0.34 of e = 1.87e-3 deg; second-order terms are ~e^2 rad, below 1e-9 deg.
double row_normal_tolerance_deg(const Json& row) { return 0.5 * row["rotation_max_deg"].get<double>() + 1e-9; }

TEST(StabilityHardCases, FacetsHalfADegreeApartAreToldApartAndTheMirrorOnlyCameraIsRefused) {
  const std::string name = "facets 0.5 deg apart";
  const ArrayRun a = detect_array(name);
  const StabilityCaseImage& c = a.c;
  ASSERT_EQ(c.facets.size(), 3u);
  EXPECT_NEAR(angle_deg(c.facets[0].n, c.facets[1].n), 0.5, 1e-9);
  expect_sightings_as_reflected(c);
  const Json row = stability_case_row(name, 1);
  EXPECT_EQ(row["status"], "ok") << row.dump();
  EXPECT_EQ(row["detected"], std::to_string(c.truth.size()) + "/" + std::to_string(c.truth.size())) << row.dump();
  EXPECT_TRUE(has(row, "mirror-only camera from 3 facets: ill_conditioned")) << row.dump();
  EXPECT_NEAR(row["corner_max_px"].get<double>(), worst_corner_error(a.dets, c), 1e-9);
  // Each facet's normal from its virtual camera (the truth's assignment) and
  // the true camera: within 0.05 deg of the truth and of the row's figure,
  // which uses the camera from the direct tags and the plane fit.
  std::vector<calib::MarkerInfo> markers = c.markers;
  double worst = 0;
  std::vector<Vec3> n;
  for (int f = 0; f < 3; ++f) {
    const calib::VirtualCamera v = calib::estimate_virtual_camera(c.camera, markers, a.dets, f);
    ASSERT_EQ(v.status, calib::Status::kOk) << v.note;
    n.push_back(normal_from_virtual(c.T_world_cam, v.T_world_virtual));
    worst = std::max(worst, angle_deg(n.back(), c.facets[f].n));
  }
  EXPECT_LT(worst, 0.05);
  EXPECT_LT(row["facet_normal_max_deg"].get<double>(), 0.05);
  EXPECT_NEAR(row["facet_normal_max_deg"].get<double>(), worst, row_normal_tolerance_deg(row));
  EXPECT_NEAR(angle_deg(n[0], n[1]), 0.5, 0.05);
  EXPECT_LT(row["facet_offset_max_mm"].get<double>(), 2.0);
  EXPECT_LT(row["translation_max_mm"].get<double>(), 2.0);
}

TEST(StabilityHardCases, AFacetWithNoTagIsLeftWithoutAPlane) {
  const std::string name = "facet with no tag";
  const ArrayRun a = detect_array(name);
  const StabilityCaseImage& c = a.c;
  ASSERT_EQ(c.facets.size(), 4u);
  expect_sightings_as_reflected(c);
  // No sighting through facet 3; several through each other facet.
  std::vector<int> per_facet(4, 0);
  for (const StabilityTruth& t : c.truth)
    if (t.facet >= 0) ++per_facet[t.facet];
  EXPECT_EQ(per_facet[3], 0);
  for (int f = 0; f < 3; ++f) EXPECT_GE(per_facet[f], 4) << f;
  const Json row = stability_case_row(name, 1);
  EXPECT_EQ(row["status"], "undetermined") << row.dump();
  EXPECT_TRUE(has(row, "cannot number facets: 3 group(s)")) << row.dump();
  EXPECT_TRUE(has(row, "facet 3 (no tag): insufficient, no plane")) << row.dump();
  EXPECT_NEAR(row["corner_max_px"].get<double>(), worst_corner_error(a.dets, c), 1e-9);
  // The tagged facets' normals, derived as above, against the row's worst.
  double worst = 0;
  for (int f = 0; f < 3; ++f) {
    const calib::VirtualCamera v = calib::estimate_virtual_camera(c.camera, c.markers, a.dets, f);
    ASSERT_EQ(v.status, calib::Status::kOk) << v.note;
    worst = std::max(worst, angle_deg(normal_from_virtual(c.T_world_cam, v.T_world_virtual), c.facets[f].n));
  }
  EXPECT_LT(worst, 0.05);
  EXPECT_NEAR(row["facet_normal_max_deg"].get<double>(), worst, row_normal_tolerance_deg(row));
  // The empty facet given to the solver directly: insufficient, no number.
  const calib::VirtualCamera none = calib::estimate_virtual_camera(c.camera, c.markers, a.dets, 3);
  EXPECT_EQ(none.status, calib::Status::kInsufficient);
  EXPECT_EQ(none.tags, 0);
}

}  // namespace
}  // namespace lfsim::report
