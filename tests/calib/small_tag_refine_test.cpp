// refine_quad on small tags (20-40 px, border cells of 2.5-5 px) against the
// exact projection (tests/support/synth.h), axis-aligned and slightly rolled
// as tags on a wall seen face-on are. The sides of an axis-aligned tag all
// cross their pixels at one phase, so a phase-dependent error does not
// average out along a side: it moves the whole side, and the corners with it.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include "lfsim/calib/refine.h"
#include "synth.h"

namespace lfsim::calib {
namespace {

using test::PixelFilter;
using test::SynthOptions;
using test::SynthTag;

struct Stats {
  std::vector<double> err;      // |refined - truth| per corner, px
  double radial_sum = 0;        // signed, outward from the quad centre
  int rejected = 0;
  double median() const {
    if (err.empty()) return NAN;
    std::vector<double> v = err;
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    return v[v.size() / 2];
  }
  double max() const { return err.empty() ? NAN : *std::max_element(err.begin(), err.end()); }
  double mean_radial() const { return err.empty() ? NAN : radial_sum / static_cast<double>(err.size()); }
};

// One tag of `side_px` rolled by `roll` (radians), its centre shifted through
// 4 x (phases / 4) sub-pixel phases; 160 x 160 px image, f = 600 px, white margin of one
// cell, then a background darker than the margin (as a tag on a grey wall).
Stats measure(double side_px, double roll, PixelFilter filter, double noise, int phases = 16) {
  Stats st;
  const CameraModel cam = CameraModel::pinhole(160, 160, 600, 600);
  for (int i = 0; i < phases; ++i) {
    SynthTag t;
    t.id = 3 + i % 4;
    t.size = side_px / 600.0;
    const double dx = (i % 4) / 4.0 + 0.13, dy = (i / 4) / (phases / 4.0) + 0.07;
    t.T_world_tag = test::tag_pose_cam(Vec3(dx / 600.0, dy / 600.0, 1.0), 0.0, 0.0, roll);
    SynthOptions o;
    o.filter = filter;
    o.gaussian_sigma_px = 0.5;
    o.samples = 30;  // kGaussian: a regular grid 0.1 px apart
    o.background = 0.6;
    o.noise_sigma = noise;
    o.seed = 11 + static_cast<std::uint64_t>(i);
    const test::SynthResult s = test::synthesize(cam, Rigid3::Identity(), {t}, o);
    const test::SynthTruth& tr = s.truth.at(0);
    std::array<Vec2, 4> start = tr.corners_px;
    Vec2 centre = Vec2::Zero();
    for (int k = 0; k < 4; ++k) {
      centre += 0.25 * tr.corners_px[k];
      start[k] += Vec2(k & 1 ? 0.3 : -0.2, k & 2 ? 0.25 : -0.3);  // library-like start
    }
    std::string why;
    const std::optional<RefinedQuad> q = refine_quad(s.image, start, RefineOptions{}, &why);
    if (!q) {
      if (st.rejected == 0) std::printf("  %.1f px: not refined: %s\n", side_px, why.c_str());
      ++st.rejected;
      continue;
    }
    for (int k = 0; k < 4; ++k) {
      const Vec2 e = q->corners[k] - tr.corners_px[k];
      st.err.push_back(e.norm());
      st.radial_sum += e.dot((tr.corners_px[k] - centre).normalized());
    }
  }
  return st;
}

void print(const char* what, double side, double roll, const Stats& s) {
  std::printf("[small tag %s %4.1f px roll %.3f] rejected %d: median %.4f max %.4f mean outward %+.4f px\n", what, side,
              roll, s.rejected, s.median(), s.max(), s.mean_radial());
}

// Box pixel filter (exact area, as the renderer's box rfilter): an axis-aligned
// tag of 22-23 px had its corners 0.06-0.08 px off (median; 0.02 px at 25 px,
// up to 0.11 px): its levels, read by bilinear samples 1.25 px from the
// edge, mixed in the edge's own pixel. Now 0.0007-0.0023 px (median) at every size.
TEST(SmallTagRefine, BoxFilterAxisAlignedAtEverySize) {
  for (double side : {22.0, 23.3, 25.0, 27.7, 30.0, 40.0}) {
    for (double roll : {0.0, 0.012}) {
      const Stats s = measure(side, roll, PixelFilter::kBox, 0.0005);
      print("box", side, roll, s);
      EXPECT_EQ(s.rejected, 0) << side;
      EXPECT_LT(s.median(), 0.005) << side << " px, roll " << roll;
      EXPECT_LT(s.max(), 0.015) << side << " px, roll " << roll;
      EXPECT_LT(std::abs(s.mean_radial()), 0.002) << side << " px, roll " << roll;
    }
  }
  // Border cells under 2.5 px (a 20.5 px tag): not refined, the library's
  // corners are kept.
  EXPECT_EQ(measure(20.5, 0.0, PixelFilter::kBox, 0.0005).rejected, 16);
}

// A Gaussian filter (sigma 0.5 px) spreads each edge over +-1.5 px, as wide
// as half a 22 px tag's cell: no pixel of its border is quite on a plateau.
// The synthesiser samples the filter on a regular grid, which quantises the
// position of an exactly axis-aligned edge, so these tags are rolled a
// little (3 degrees) or more (17 degrees). Measured (median, roll 0.05 /
// 0.3, 16 phases): 22 px 0.020 / 0.010 px, 25 px 0.010 / 0.004, 30 px
// 0.004 / 0.002, 40 px 0.0025 / 0.0017 (levels from bilinear samples at the
// window ends: 0.010 / 0.007, 0.027 / 0.005, 0.006 / 0.002, 0.0027 /
// 0.0016). 22 px tags are the limit: their cells leave no clean plateau.
TEST(SmallTagRefine, GaussianFilterNearlyAlignedAtEverySize) {
  for (double side : {22.0, 25.0, 30.0, 40.0}) {
    for (double roll : {0.05, 0.3}) {
      const Stats s = measure(side, roll, PixelFilter::kGaussian, 0.0005, 8);
      print("gauss", side, roll, s);
      EXPECT_EQ(s.rejected, 0) << side;
      EXPECT_LT(s.median(), side < 24 ? 0.04 : side < 28 ? 0.015 : 0.006) << side << " px, roll " << roll;
      EXPECT_LT(std::abs(s.mean_radial()), side < 24 ? 0.006 : 0.003) << side << " px, roll " << roll;
    }
  }
}

}  // namespace
}  // namespace lfsim::calib

namespace lfsim::calib {
namespace {

// A side whose bright plateau is broken along it (on the mirror rig: a
// facet's border running along the side through the white margin, with
// another facet's view beyond) is left to the library rather than refined
// with a corner 0.15 px off. Here every other pixel row of the margin
// beyond the right side is 15 % darker; the same tag without it is refined.
// (The rendered facet borders were caught by the rougher-than-the-other-
// sides rule, 4.7-9.6x against a limit of 4.)
TEST(SmallTagRefine, SideWithABrokenMarginIsNotRefined) {
  const CameraModel cam = CameraModel::pinhole(160, 160, 600, 600);
  SynthTag t;
  t.id = 3;
  t.size = 24.0 / 600.0;
  t.T_world_tag = test::tag_pose_cam(Vec3(0.13 / 600.0, 0.2 / 600.0, 1.0), 0.0, 0.0, 0.02);
  SynthOptions o;
  o.background = 0.6;
  o.noise_sigma = 0.002;
  test::SynthResult s = test::synthesize(cam, Rigid3::Identity(), {t}, o);
  const test::SynthTruth& tr = s.truth.at(0);
  ASSERT_TRUE(refine_quad(s.image, tr.corners_px, RefineOptions{}));
  std::array<double, 4> xs;
  for (int k = 0; k < 4; ++k) xs[k] = tr.corners_px[k].x();
  std::sort(xs.begin(), xs.end());
  const double right = 0.5 * (xs[2] + xs[3]);  // the right side's mean x
  for (int y = 0; y < s.image.height; ++y)
    for (int x = static_cast<int>(std::ceil(right + 0.5)); x <= static_cast<int>(right + 3); ++x)
      s.image.linear[static_cast<std::size_t>(y) * s.image.width + x] *= (y % 2 == 0 ? 0.85f : 1.0f);
  std::string why;
  const std::optional<RefinedQuad> q = refine_quad(s.image, tr.corners_px, RefineOptions{}, &why);
  EXPECT_FALSE(q);
  // Given up for the broken side, not for anything else (size, border, contrast).
  EXPECT_NE(why.find("edge too rough: side"), std::string::npos) << why;
  std::printf("[small tag, broken margin] not refined: %s\n", why.c_str());
}

}  // namespace
}  // namespace lfsim::calib

namespace lfsim::calib {
namespace {

// One side far rougher than the tag's other three: its edge pixels (the
// column the right side runs through) alternately 0.06 brighter and darker
// along it, while the plateaus on both sides stay clean. Not refined, with
// the reason; the same tag without it is refined.
TEST(SmallTagRefine, OneSideFarRougherThanTheOthersIsNotRefined) {
  const CameraModel cam = CameraModel::pinhole(160, 160, 600, 600);
  SynthTag t;
  t.id = 3;
  t.size = 24.0 / 600.0;
  t.T_world_tag = test::tag_pose_cam(Vec3(0.13 / 600.0, 0.2 / 600.0, 1.0), 0.0, 0.0, 0.0);
  SynthOptions o;
  o.background = 0.6;
  o.noise_sigma = 0.002;
  test::SynthResult s = test::synthesize(cam, Rigid3::Identity(), {t}, o);
  const test::SynthTruth& tr = s.truth.at(0);
  ASSERT_TRUE(refine_quad(s.image, tr.corners_px, RefineOptions{}));
  std::array<double, 4> xs, ys;
  for (int k = 0; k < 4; ++k) xs[k] = tr.corners_px[k].x(), ys[k] = tr.corners_px[k].y();
  std::sort(xs.begin(), xs.end());
  std::sort(ys.begin(), ys.end());
  const int x = static_cast<int>(std::lround(0.5 * (xs[2] + xs[3])));
  for (int y = static_cast<int>(ys[0]) + 2; y < static_cast<int>(ys[3]) - 1; ++y)
    s.image.linear[static_cast<std::size_t>(y) * s.image.width + x] += (y % 2 == 0 ? 0.06f : -0.06f);
  std::string why;
  EXPECT_FALSE(refine_quad(s.image, tr.corners_px, RefineOptions{}, &why));
  EXPECT_NE(why.find("other sides"), std::string::npos) << why;
}

}  // namespace
}  // namespace lfsim::calib
