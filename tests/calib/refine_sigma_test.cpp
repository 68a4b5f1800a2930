// RefinedQuad::corner_cov_unit as an absolute statement: times the image
// noise relative to the contrast (known here from the synthesiser's
// parameters, not from the refinement), it must cover the corners' actual
// error against the exact projection at high noise on small tags, where the
// plateau levels come from one row of pixels and their noise moves whole
// sides. Before the covariance counted the levels (independent edge points,
// scaled by the sides' own edge-point scatter) it stated half the error on
// these tags: mean d2 26-41 for 8 coordinates, 7-21 % of the errors inside
// the 95 % ellipsoid.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <vector>

#include <Eigen/Dense>

#include "lfsim/calib/refine.h"
#include "synth.h"

namespace lfsim::calib {
namespace {

using test::PixelFilter;
using test::SynthOptions;
using test::SynthTag;
using Mat8 = Eigen::Matrix<double, 8, 8>;
using Vec8 = Eigen::Matrix<double, 8, 1>;

struct Coverage {
  int refined = 0, inside95 = 0;
  double d2_sum = 0, err2_sum = 0, stated2_sum = 0, noise_ratio_sum = 0;
};

// One tag of side_px rolled by `roll`, `seeds` noise seeds (and sub-pixel
// positions), exact-area pixels (no filter bias: the error is the noise's).
Coverage measure(double side_px, double roll, double noise, int seeds) {
  const CameraModel cam = CameraModel::pinhole(120, 120, 600, 600);
  Coverage c;
  for (int i = 0; i < seeds; ++i) {
    SynthTag t;
    t.id = 3 + i % 4;
    t.size = side_px / 600.0;
    const double dx = (i % 4) / 4.0 + 0.13, dy = ((i / 4) % 4) / 4.0 + 0.07;
    t.T_world_tag = test::tag_pose_cam(Vec3(dx / 600.0, dy / 600.0, 1.0), 0.0, 0.0, roll);
    SynthOptions o;
    o.background = 0.6;
    o.noise_sigma = noise;
    o.seed = 101 + static_cast<std::uint64_t>(i);
    const test::SynthResult s = test::synthesize(cam, Rigid3::Identity(), {t}, o);
    const test::SynthTruth& tr = s.truth.at(0);
    std::array<Vec2, 4> start = tr.corners_px;
    for (int k = 0; k < 4; ++k) start[k] += Vec2(k & 1 ? 0.3 : -0.2, k & 2 ? 0.25 : -0.3);  // library-like start
    const std::optional<RefinedQuad> q = refine_quad(s.image, start, RefineOptions{});
    if (!q) continue;
    Vec8 e;
    for (int k = 0; k < 4; ++k) e.segment<2>(2 * k) = q->corners[k] - tr.corners_px[k];
    const double rel = noise / (t.white - t.black);  // the truth's noise relative to the contrast
    const Mat8 C = q->corner_cov_unit * rel * rel;
    const double d2 = e.dot(C.ldlt().solve(e));
    ++c.refined;
    c.inside95 += d2 <= 15.507;  // chi-square(8) 95 % point
    c.d2_sum += d2;
    c.err2_sum += e.squaredNorm();
    c.stated2_sum += C.trace();
    c.noise_ratio_sum += q->relative_noise / rel;
  }
  return c;
}

TEST(RefineSigma, StatedCornerSigmaCoversTheErrorOnSmallTagsAtHighNoise) {
  constexpr int kSeeds = 120;
  for (double side : {24.0, 30.0, 45.0}) {
    for (double roll : {0.0, 0.3}) {
      const Coverage c = measure(side, roll, 0.08, kSeeds);  // a tenth of the contrast (0.76)
      ASSERT_GT(c.refined, kSeeds * 9 / 10) << side;
      const double n = c.refined, inside = c.inside95 / n, mean_d2 = c.d2_sum / n;
      std::printf("[refine sigma %.0f px roll %.1f] %d refined: corner rms %.4f px, stated %.4f px, mean d2 %.2f "
                  "(8), inside the 95 %% ellipsoid %.3f, stated noise / truth %.3f\n",
                  side, roll, c.refined, std::sqrt(c.err2_sum / (8 * n)), std::sqrt(c.stated2_sum / (8 * n)), mean_d2,
                  inside, c.noise_ratio_sum / n);
      // Measured: mean d2 7.6-9.1, inside 0.93-0.97, stated noise 0.94-1.0 of the truth's.
      // Binomial sd of the fraction over 120 seeds: 0.02.
      EXPECT_GT(inside, 0.89) << side << " px, roll " << roll;
      EXPECT_LT(inside, 0.995) << side << " px, roll " << roll;  // not grossly pessimistic either
      EXPECT_GT(mean_d2, 6.0) << side << " px, roll " << roll;
      EXPECT_LT(mean_d2, 10.5) << side << " px, roll " << roll;
      EXPECT_NEAR(c.noise_ratio_sum / n, 1.0, 0.1) << side << " px, roll " << roll;
    }
  }
}

}  // namespace
}  // namespace lfsim::calib
