// How much a mirrored detection tells about its facet's plane
// (facets.h facet_plane_information) and which border-cut detections a facet
// can do without (choose_border_exclusions).
//
// Truths derived here: a facet facing a pinhole camera, z = D with the
// camera at the origin looking along +z, reflects a tag corner (x, y, z) to
// (x, y, 2D - z); moving the plane by s towards the camera moves that image
// to depth 2(D - s) - z, so its pixel moves by 2 f (x, y) / z'^2 per metre.
// A single small tag cannot tell the facet's offset from its tilt (both move
// its image sideways), two tags far apart can.
#include <array>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "lfsim/calib/facets.h"
#include "lfsim/core/apriltag.h"

namespace lfsim::calib {
namespace {

constexpr double kF = 800;
constexpr double kD = 1.0;  // the facet's depth

CameraModel pinhole() { return CameraModel::pinhole(1280, 960, kF, kF); }

// The facet z = kD facing the camera: n towards the camera.
Plane facing_facet() {
  Plane p;
  p.n = Vec3(0, 0, -1);
  p.d = -kD;
  return p;
}

// A tag of side `size` at (x, y, z), facing +z (behind the camera, seen in
// the facet), and its mirrored detection on facet 0.
MarkerInfo tag_at(int id, double x, double y, double z, double size) {
  MarkerInfo m;
  m.id = id;
  m.family = "tag36h11";
  m.size = size;
  Rigid3 T = Rigid3::Identity();
  T.translation() = Vec3(x, y, z);
  m.T_world_tag = T;
  return m;
}

TagDetection mirrored_of(const MarkerInfo& m) {
  TagDetection d;
  d.id = m.id;
  d.family = m.family;
  d.mirrored = true;
  d.facet = 0;
  return d;
}

Mat3 info(const std::vector<MarkerInfo>& markers, const MarkerInfo& m, double sigma_px = 1.0) {
  return facet_plane_information(pinhole(), Rigid3::Identity(), markers, facing_facet(), Vec3(0, 0, kD),
                                 mirrored_of(m), sigma_px);
}

TEST(FacetPlaneInformation, OffsetEntryIsTheAnalyticImageShift) {
  const MarkerInfo m = tag_at(3, 0.25, -0.1, -1.5, 0.12);
  const std::vector<MarkerInfo> markers = {m};
  double expected = 0;
  for (const Vec3& c : tag_corners(m.size)) {
    const Vec3 x = *m.T_world_tag * c;
    const double z = 2 * kD - x.z();
    expected += std::pow(2 * kF / (z * z), 2) * (x.x() * x.x() + x.y() * x.y());
  }
  const Mat3 I = info(markers, m);
  EXPECT_NEAR(I(2, 2), expected, 1e-5 * expected);
  EXPECT_NEAR((I - I.transpose()).norm(), 0, 1e-9 * I.norm());
  // Corners twice as noisy tell a quarter as much.
  EXPECT_NEAR(info(markers, m, 2.0)(2, 2), expected / 4, 1e-5 * expected);
  // A tag without a known pose tells nothing.
  MarkerInfo unknown = m;
  unknown.T_world_tag.reset();
  EXPECT_EQ(info({unknown}, unknown), Mat3::Zero());
}

TEST(FacetPlaneInformation, OneSmallTagLeavesTheOffsetPoorlyDetermined) {
  // Alone, a small tag on the axis: its offset and tilt both move it, so the
  // offset's sigma is far larger than with two tags 0.8 m apart added.
  const MarkerInfo a = tag_at(1, 0.0, 0.0, -1.5, 0.1), b = tag_at(2, -0.4, 0.1, -1.5, 0.1),
                   c = tag_at(3, 0.4, -0.1, -1.5, 0.1);
  const std::vector<MarkerInfo> markers = {a, b, c};
  const Mat3 one = info(markers, a), three = one + info(markers, b) + info(markers, c);
  const double s1 = std::sqrt(one.inverse()(2, 2)), s3 = std::sqrt(three.inverse()(2, 2));
  EXPECT_GT(s1, 5 * s3);
}

TEST(BorderExclusions, ACutTagGoesOnlyWhileTheFacetStaysDetermined) {
  const MarkerInfo a = tag_at(1, -0.4, 0.1, -1.5, 0.1), b = tag_at(2, 0.4, -0.1, -1.5, 0.1),
                   c = tag_at(3, 0.05, 0.3, -1.5, 0.1);
  const std::vector<MarkerInfo> markers = {a, b, c};
  const Mat3 Ia = info(markers, a), Ib = info(markers, b), Ic = info(markers, c);
  // Three spread tags, one cut: the two left determine the plane.
  BorderExclusions e = choose_border_exclusions(Ia + Ib + Ic, {Ic}, 2.0);
  ASSERT_EQ(e.excluded.size(), 1u);
  EXPECT_TRUE(e.excluded[0]);
  EXPECT_GT(e.growth, 1.0);
  EXPECT_LE(e.growth, 2.0);
  EXPECT_EQ(e.refused_growth, 0.0);
  // Two tags, one cut: one small tag left would not determine it.
  e = choose_border_exclusions(Ia + Ic, {Ic}, 2.0);
  EXPECT_FALSE(e.excluded[0]);
  EXPECT_GT(e.refused_growth, 2.0);
  EXPECT_EQ(e.growth, 1.0);
  // Three tags, two cut: the first goes, the second stays (it would be the
  // second of three out).
  e = choose_border_exclusions(Ia + Ib + Ic, {Ic, Ib}, 2.0);
  EXPECT_TRUE(e.excluded[0]);
  EXPECT_FALSE(e.excluded[1]);
  // Every detection cut: none can go.
  e = choose_border_exclusions(Ia, {Ia}, 2.0);
  EXPECT_FALSE(e.excluded[0]);
  EXPECT_EQ(e.refused_growth, std::numeric_limits<double>::infinity());
  // A bound of infinity excludes whatever leaves the plane determined at all.
  e = choose_border_exclusions(Ia + Ib + Ic, {Ic, Ib}, std::numeric_limits<double>::infinity());
  EXPECT_TRUE(e.excluded[0]);
  EXPECT_TRUE(e.excluded[1]);
}

}  // namespace
}  // namespace lfsim::calib
