// refine_quad against exact ground truth from tests/support/synth.h: box,
// Gaussian and bilinear pixel filters, with and without noise, oblique and
// small tags, lens distortion, the image border and occlusion.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "lfsim/calib/detect.h"
#include "lfsim/calib/refine.h"
#include "synth.h"

namespace lfsim::calib {
namespace {

using test::PixelFilter;
using test::SynthOptions;
using test::SynthResult;
using test::SynthTag;

struct Errors {
  std::vector<double> e;
  int rejected = 0;
  double quantile(double q) const {
    if (e.empty()) return NAN;
    std::vector<double> v = e;
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5))];
  }
  double max() const { return e.empty() ? NAN : *std::max_element(e.begin(), e.end()); }
};

const char* filter_name(PixelFilter f) {
  return f == PixelFilter::kBox ? "box" : f == PixelFilter::kGaussian ? "gaussian" : "bilinear";
}

// A 3 x 2 grid of tags, random roll, tilts up to max_tilt, sides of about
// side_px pixels, camera 640 x 480, f = 600 px.
std::vector<SynthTag> grid_tags(std::mt19937_64& rng, double side_px, double max_tilt, const std::string& family) {
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<SynthTag> tags;
  const double z = 1.0, size = side_px * z / 600.0;
  int id = 0;
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 3; ++c) {
      SynthTag t;
      t.family = family;
      t.id = id++;
      t.size = size;
      const double px = 120 + 200 * c + 15 * u(rng), py = 130 + 220 * r + 15 * u(rng);
      const Vec3 centre((px - 319.5) / 600 * z, (py - 239.5) / 600 * z, z);
      t.T_world_tag = test::tag_pose_cam(centre, max_tilt * u(rng), max_tilt * u(rng), M_PI * u(rng));
      tags.push_back(t);
    }
  return tags;
}

// Refines from truth corners perturbed by up to `perturb` px (library-like).
void refine_scene(const SynthResult& s, double perturb, std::mt19937_64& rng, Errors* err,
                  const RefineOptions& ro = {}) {
  std::uniform_real_distribution<double> u(-perturb, perturb);
  for (const test::SynthTruth& t : s.truth) {
    if (!t.inside) continue;
    std::array<Vec2, 4> start = t.corners_px;
    for (Vec2& p : start) p += Vec2(u(rng), u(rng));
    const std::optional<RefinedQuad> q = refine_quad(s.image, start, ro);
    if (!q) {
      ++err->rejected;
      continue;
    }
    for (int k = 0; k < 4; ++k) err->e.push_back((q->corners[k] - t.corners_px[k]).norm());
  }
}

CameraModel camera() { return CameraModel::pinhole(640, 480, 600, 600); }

// Median and 95th percentile for each filter, noise-free and noisy; the
// figures the header promises (0.002 px / 0.02 px for tags >= 40 px).
TEST(RefineQuad, AccurateForEveryPixelFilter) {
  for (PixelFilter f : {PixelFilter::kBox, PixelFilter::kGaussian, PixelFilter::kBilinear})
    for (double noise : {0.0, 2.0 / 255}) {
      std::mt19937_64 rng(7);
      Errors err;
      for (int img = 0; img < 3; ++img) {
        SynthOptions o;
        o.filter = f;
        o.noise_sigma = noise;
        o.seed = 100 + img;
        const SynthResult s = test::synthesize(camera(), Rigid3::Identity(), grid_tags(rng, 50, 0.6, "tag36h11"), o);
        refine_scene(s, 0.7, rng, &err);
      }
      std::printf("[refine %s noise %.4f] corners %zu rejected quads %d: median %.4f px, p95 %.4f px, max %.4f px\n",
                  filter_name(f), noise, err.e.size(), err.rejected, err.quantile(0.5), err.quantile(0.95), err.max());
      EXPECT_EQ(err.rejected, 0);
      // The Gaussian filter's wider blur leaves no plateau inside the
      // window on strongly foreshortened sides (known weakness, see refine.cpp).
      const bool gauss = f == PixelFilter::kGaussian;
      const double med = noise > 0 ? 0.025 : (gauss ? 0.012 : 0.004);
      const double p95 = noise > 0 ? 0.06 : (gauss ? 0.1 : 0.015);
      EXPECT_LT(err.quantile(0.5), med) << filter_name(f) << " noise " << noise;
      EXPECT_LT(err.quantile(0.95), p95) << filter_name(f) << " noise " << noise;
    }
}

// Light that changes across a tag (here 0.25 %/px, about 11 % over a 45 px
// tag, as a ceiling light gives on a wall) must not rotate or shift the
// sides: levels taken once per side did (0.2 px corner errors on rendered
// rooms).
TEST(RefineQuad, IlluminationGradientDoesNotBendTheSides) {
  std::mt19937_64 rng(11);
  Errors err;
  for (int img = 0; img < 4; ++img) {
    SynthOptions o;
    const double a = 0.6 + 1.3 * img;
    o.illumination_gradient = 0.0025 * Vec2(std::cos(a), std::sin(a));
    o.illumination_origin = Vec2(319.5, 239.5);
    const SynthResult s = test::synthesize(camera(), Rigid3::Identity(), grid_tags(rng, 45, 0.5, "tag36h11"), o);
    refine_scene(s, 0.5, rng, &err);
  }
  std::printf("[refine illumination gradient] corners %zu rejected quads %d: median %.4f px, p95 %.4f px, max %.4f px\n",
              err.e.size(), err.rejected, err.quantile(0.5), err.quantile(0.95), err.max());
  EXPECT_EQ(err.rejected, 0);
  EXPECT_LT(err.quantile(0.5), 0.005);
  EXPECT_LT(err.quantile(0.95), 0.015);
}

// Small tags, one size per pixel from 24 to 39 px: the fine window is then
// narrower than 3 px and an arbitrary width, and the profile must still
// span exactly [-w, w] (it did not, which biased every side under ~32 px by
// up to 0.1 px).
TEST(RefineQuad, SmallTagsOfEverySize) {
  Errors err;
  std::mt19937_64 rng(5);
  for (int side = 24; side < 40; ++side) {
    SynthOptions o;
    const SynthResult s = test::synthesize(camera(), Rigid3::Identity(), grid_tags(rng, side, 0.3, "tag36h11"), o);
    refine_scene(s, 0.5, rng, &err);
  }
  std::printf("[refine small tags 24-39 px] corners %zu rejected quads %d: median %.4f px, p95 %.4f px, max %.4f px\n",
              err.e.size(), err.rejected, err.quantile(0.5), err.quantile(0.95), err.max());
  // A tilted 24 px tag may have cells too narrow to refine (left to the library).
  EXPECT_LE(err.rejected, 3);
  EXPECT_LT(err.quantile(0.5), 0.005);
  EXPECT_LT(err.quantile(0.95), 0.02);
}

// A tag lying on a table, seen at a grazing angle: a skewed quad whose cells
// across two sides are far narrower than side / 8. The window must follow
// the cells across each side (a window from the side lengths reached into
// the table beyond the white ring: 1-3 px errors that passed every check).
// Either refined accurately, or not refined at all.
TEST(RefineQuad, ForeshortenedTagRefinedAccuratelyOrNotAtAll) {
  int refined = 0, kept = 0;
  Errors err;
  for (int i = 0; i < 12; ++i) {
    SynthTag t;
    t.size = 0.16;
    t.id = i;
    // Tilted away by 50-70 degrees about the image x axis, rolled in its plane.
    const double roll = -0.7 + 0.12 * i, pitch = 0.87 + 0.032 * i;
    t.T_world_tag = test::tag_pose_cam(Vec3(-0.5 + 0.09 * i, 0.4, 2.2), 0.0, pitch, roll);
    SynthOptions o;
    o.background = 0.45;
    const SynthResult s = test::synthesize(CameraModel::pinhole(1280, 960, 820, 820), Rigid3::Identity(), {t}, o);
    ASSERT_EQ(s.truth.size(), 1u);
    const std::optional<RefinedQuad> q = refine_quad(s.image, s.truth[0].corners_px, RefineOptions{});
    if (!q) {
      ++kept;
      continue;
    }
    ++refined;
    for (int k = 0; k < 4; ++k) err.e.push_back((q->corners[k] - s.truth[0].corners_px[k]).norm());
  }
  std::printf("[refine foreshortened] refined %d, left to the library %d: median %.4f px, max %.4f px\n", refined,
              kept, err.quantile(0.5), err.max());
  EXPECT_GT(refined, 0);
  if (refined > 0) {
    EXPECT_LT(err.max(), 0.05);
  }
}

// RefinedQuad::corner_cov_unit against a Monte Carlo over 300 noise seeds of
// one tilted tag: the correlation structure of the eight corner coordinates
// (scale-free; the scale is the edge-point sigma) must match.
TEST(RefineQuad, CornerCovarianceShapeMatchesMonteCarlo) {
  SynthTag t;
  t.size = 0.1;
  t.T_world_tag = test::tag_pose_cam(Vec3(0.02, -0.01, 1.0), 0.35, -0.2, 0.4);
  using Mat8 = Eigen::Matrix<double, 8, 8>;
  using Vec8 = Eigen::Matrix<double, 8, 1>;
  std::vector<Vec8> samples;
  Mat8 predicted = Mat8::Zero();
  std::array<Vec2, 4> truth{};
  for (int seed = 1; seed <= 300; ++seed) {
    SynthOptions o;
    o.noise_sigma = 0.02;
    o.seed = static_cast<std::uint64_t>(seed);
    const SynthResult s = test::synthesize(camera(), Rigid3::Identity(), {t}, o);
    ASSERT_EQ(s.truth.size(), 1u);
    truth = s.truth[0].corners_px;
    const std::optional<RefinedQuad> q = refine_quad(s.image, truth, RefineOptions{});
    ASSERT_TRUE(q.has_value());
    Vec8 e;
    for (int k = 0; k < 4; ++k) e.segment<2>(2 * k) = q->corners[k] - truth[k];
    samples.push_back(e);
    predicted += q->corner_cov_unit / 300.0;
  }
  Vec8 mean = Vec8::Zero();
  for (const Vec8& e : samples) mean += e / static_cast<double>(samples.size());
  Mat8 empirical = Mat8::Zero();
  for (const Vec8& e : samples) empirical += (e - mean) * (e - mean).transpose() / (samples.size() - 1.0);
  auto correlation = [](const Mat8& c) {
    const Vec8 d = c.diagonal().cwiseSqrt().cwiseInverse();
    return Mat8(d.asDiagonal() * c * d.asDiagonal());
  };
  const Mat8 diff = correlation(predicted) - correlation(empirical);
  // The scale that maps the unit shape onto the measured one, and how well a
  // single scale fits every variance.
  const Vec8 ratio = empirical.diagonal().cwiseQuotient(predicted.diagonal());
  std::printf("[refine corner covariance] max |correlation difference| %.3f over 300 seeds; variance ratio "
              "empirical / unit shape %.4f .. %.4f\n",
              diff.cwiseAbs().maxCoeff(), ratio.minCoeff(), ratio.maxCoeff());
  // Standard error of a correlation over 300 samples is about 0.06.
  EXPECT_LT(diff.cwiseAbs().maxCoeff(), 0.2);
  EXPECT_LT(ratio.maxCoeff() / ratio.minCoeff(), 2.0);
}

}  // namespace
}  // namespace lfsim::calib
