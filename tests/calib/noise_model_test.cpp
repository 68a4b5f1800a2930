// The corner noise model (calib/src/noise_model.h) against truths derived
// here: classes from the shortest side, sigma per class recovered from
// residuals drawn with a known sigma, the 8 x 8 shape whitening, and the
// outlier rule (5 robust sigma, at least 0.05 px, at most a tenth, never a
// view's last detection).
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include <Eigen/Cholesky>

#include "lfsim/calib/internal/noise_model.h"

namespace lfsim::calib {
namespace {

// An axis-aligned square tag of side `side` px (corners 0..3 clockwise).
TagDetection square(double side, bool refined) {
  TagDetection d;
  d.corners = {Vec2(100, 100), Vec2(100 + side, 100), Vec2(100 + side, 100 + side), Vec2(100, 100 + side)};
  d.corners_library = d.corners;
  d.refined = refined;
  return d;
}

// A positive definite 8 x 8 shape with strong correlations.
Mat8 correlated_shape(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  Mat8 A;
  for (int i = 0; i < 8; ++i)
    for (int j = 0; j < 8; ++j) A(i, j) = n(rng);
  return A * A.transpose() + 0.5 * Mat8::Identity();
}

// Corner k's residual (e, 0): its score is e for an independent corner of sigma 1.
Vec8 corner_residual(int k, double e) {
  Vec8 r = Vec8::Zero();
  r(2 * k) = e;
  return r;
}

TEST(NoiseModel, ClassesAreSideBinsTimesRefinedOrLibrary) {
  // Shortest side < 30, 30-40, 40-60, >= 60 px; refined 0..3, library 4..7.
  EXPECT_EQ(NoiseModel::class_of(square(20, true)), 0);
  EXPECT_EQ(NoiseModel::class_of(square(29.9, true)), 0);
  EXPECT_EQ(NoiseModel::class_of(square(30, true)), 1);
  EXPECT_EQ(NoiseModel::class_of(square(45, true)), 2);
  EXPECT_EQ(NoiseModel::class_of(square(60, true)), 3);
  EXPECT_EQ(NoiseModel::class_of(square(500, true)), 3);
  EXPECT_EQ(NoiseModel::class_of(square(20, false)), 4);
  EXPECT_EQ(NoiseModel::class_of(square(35, false)), 5);
  EXPECT_EQ(NoiseModel::class_of(square(59, false)), 6);
  EXPECT_EQ(NoiseModel::class_of(square(61, false)), 7);
  // The shortest side decides: a 100 x 25 px quad is a small tag.
  TagDetection thin = square(100, true);
  thin.corners[2].y() = thin.corners[3].y() = 125;
  EXPECT_EQ(NoiseModel::class_of(thin), 0);
}

TEST(NoiseModel, SigmaPerClassFromResidualsWithKnownSigma) {
  // Independent corners: residual components drawn N(0, sigma_c^2). The
  // estimate is per class relative to the pooled value, so the truth is
  // sigma_c / sqrt(mean over detections of sigma^2).
  const std::array<double, 4> side = {20, 35, 50, 80};
  const std::array<double, NoiseModel::kClasses> sigma = {0.04, 0.02, 0.012, 0.009, 0.3, 0.2, 0.15, 0.13};
  const int per_class = 3000;
  std::mt19937 rng(7);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<TagDetection> dets;
  for (int c = 0; c < NoiseModel::kClasses; ++c)
    for (int i = 0; i < per_class; ++i) dets.push_back(square(side[c % 4], c < 4));
  std::vector<DetectionResidual> res;
  double mean_var = 0;
  for (std::size_t i = 0; i < dets.size(); ++i) {
    const int c = static_cast<int>(i) / per_class;
    Vec8 r;
    for (int j = 0; j < 8; ++j) r(j) = sigma[c] * n(rng);
    res.push_back({&dets[i], static_cast<int>(i % 10), r});
    mean_var += sigma[c] * sigma[c] / dets.size();
  }
  NoiseModel model(false /* correlated_corners */);
  model.estimate(res);
  for (int c = 0; c < NoiseModel::kClasses; ++c) {
    EXPECT_EQ(model.class_count(c), per_class);
    // 24000 squared components: the sigma estimate's relative sd is ~0.5 %.
    const double truth = sigma[c] / std::sqrt(mean_var);
    EXPECT_NEAR(model.class_sigma(c), truth, 0.03 * truth) << "class " << c;
  }
  // Weights are 1 / class sigma.
  EXPECT_DOUBLE_EQ(model.weight(dets[0]), 1.0 / model.class_sigma(0));
}

TEST(NoiseModel, SmallClassTakesThePooledSigmaAndEmptyClassHasNone) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<TagDetection> dets;
  for (int i = 0; i < 100; ++i) dets.push_back(square(80, false));  // class 7
  for (int i = 0; i < NoiseModel::kMinClassDetections - 1; ++i) dets.push_back(square(20, false));  // class 4
  std::vector<DetectionResidual> res;
  for (std::size_t i = 0; i < dets.size(); ++i) {
    Vec8 r;
    for (int j = 0; j < 8; ++j) r(j) = (i < 100 ? 0.1 : 5.0) * n(rng);
    res.push_back({&dets[i], 0, r});
  }
  NoiseModel model(true);
  model.estimate(res);
  EXPECT_EQ(model.class_count(4), NoiseModel::kMinClassDetections - 1);
  // Too few: the pooled sigma of its kind (here every detection is a library one), however noisy.
  EXPECT_NEAR(model.class_sigma(4), 1.0, 1e-12);
  EXPECT_NE(model.class_sigma(7), 1.0);
  const Json j = model.to_json(0.5);
  ASSERT_EQ(j.size(), 8u);
  EXPECT_TRUE(j[0]["sigma_px"].is_null());  // refined, < 30 px: empty
  EXPECT_EQ(j[0]["corners"], "refined");
  EXPECT_EQ(j[4]["corners"], "library");
  EXPECT_NEAR(j[4]["sigma_px"].get<double>(), 0.5, 1e-12);
  EXPECT_DOUBLE_EQ(j[7]["sigma_px"].get<double>(), 0.5 * model.class_sigma(7));
  EXPECT_EQ(j[7]["detections"], 100);
  EXPECT_EQ(j[5]["shortest_side_px_from"], 30.0);
  EXPECT_EQ(j[5]["shortest_side_px_to"], 40.0);
  EXPECT_TRUE(j[7]["shortest_side_px_to"].is_null());
}

// A few library detections (tags whose refinement failed) among many
// refined ones: their classes are too small for a sigma of their own, and
// the pooled sigma of all detections is the refined corners'. They take the
// library-to-refined ratio instead, so they are neither weighted as refined
// corners nor rejected as outliers for being library corners.
TEST(NoiseModel, FewLibraryDetectionsAmongRefinedTakeTheLibraryRatio) {
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0.0, 1.0);
  const double refined_sigma = 0.04, library_sigma = 0.4;  // 10x, as on the Blackman-Harris renders
  std::vector<TagDetection> dets;
  for (int i = 0; i < 200; ++i) dets.push_back(square(i % 2 ? 35 : 70, true));  // classes 1 and 3
  const int few = NoiseModel::kMinClassDetections - 1;
  for (int i = 0; i < few; ++i) dets.push_back(square(25, false));  // class 4
  std::vector<DetectionResidual> res;
  for (std::size_t i = 0; i < dets.size(); ++i) {
    Vec8 r;
    for (int j = 0; j < 8; ++j) r(j) = (dets[i].refined ? refined_sigma : library_sigma) * n(rng);
    res.push_back({&dets[i], static_cast<int>(i % 17), r});
  }
  NoiseModel model(false);
  model.estimate(res);
  ASSERT_EQ(model.class_count(4), few);
  const double refined = model.class_sigma(1) * model.class_sigma(3);  // both ~ the refined pooled value
  EXPECT_NEAR(model.class_sigma(1), model.class_sigma(3), 0.15 * model.class_sigma(1));
  // Before: 1.0, the pooled sigma, which is the refined corners' (about 1.07 here).
  const double ratio = model.class_sigma(4) / std::sqrt(refined);
  EXPECT_NEAR(ratio, NoiseModel::kLibraryToRefinedSigma, 0.1 * NoiseModel::kLibraryToRefinedSigma);
  EXPECT_GT(model.class_sigma(4), 5.0);
  // Their residuals, 10x the refined ones, are what library corners have: not outliers.
  for (int i : model.select_outliers(res)) EXPECT_TRUE(dets[res[i].detection - dets.data()].refined) << i;
  // Empty refined classes (none < 30 px or 40-60 px here) take the refined kind's pooled sigma.
  EXPECT_NEAR(model.class_sigma(0), std::sqrt(refined), 0.1 * std::sqrt(refined));
}

// The reverse: a few refined detections (frame tags large enough to refine)
// among many small library ones, as in mirror images. The refined kind is
// too small for a sigma of its own and keeps the pooled one: dividing the
// library sigma by the ratio would trust those few corners 15x more than
// the data show (measured: facet poses 3-5 cm off on a 3x3 mirror array).
TEST(NoiseModel, FewRefinedDetectionsAmongLibraryKeepThePooledSigma) {
  std::mt19937 rng(12);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<TagDetection> dets;
  for (int i = 0; i < 200; ++i) dets.push_back(square(25, false));  // class 4
  dets.push_back(square(70, true));                                 // class 3
  dets.push_back(square(70, true));
  std::vector<DetectionResidual> res;
  for (std::size_t i = 0; i < dets.size(); ++i) {
    Vec8 r;
    for (int j = 0; j < 8; ++j) r(j) = (dets[i].refined ? 0.1 : 0.4) * n(rng);
    res.push_back({&dets[i], static_cast<int>(i % 17), r});
  }
  NoiseModel model(false);
  model.estimate(res);
  EXPECT_DOUBLE_EQ(model.class_sigma(3), 1.0);  // the pooled sigma, the library corners' here
  EXPECT_NEAR(model.class_sigma(4), 1.0, 0.05);
  for (int i : model.select_outliers(res)) EXPECT_FALSE(dets[res[i].detection - dets.data()].refined) << i;
}

TEST(NoiseModel, NoResidualsKeepTheSigmas) {
  NoiseModel model(true);
  model.estimate({});
  for (int c = 0; c < NoiseModel::kClasses; ++c) EXPECT_EQ(model.class_sigma(c), 1.0);
}

TEST(NoiseModel, ShapeWhiteningMakesTheCovarianceIdentity) {
  std::mt19937 rng(11);
  std::vector<TagDetection> dets(3, square(50, true));
  // Mean corner variances (trace / 8) of 1, 2 and 5: the median is 2.
  for (int i = 0; i < 3; ++i) {
    const Mat8 C = correlated_shape(rng);
    dets[i].corner_cov_unit = C * (std::array<double, 3>{1, 2, 5}[i] * 8.0 / C.trace());
  }
  NoiseModel model(true);
  model.update_shape_scale({&dets[0], &dets[1], &dets[2]});
  EXPECT_NEAR(model.shape_scale(), 2.0, 1e-12);
  for (const TagDetection& d : dets) {
    const std::optional<Mat8> S = model.shape_whitening(d);
    ASSERT_TRUE(S);
    const Mat8 white = *S * (d.corner_cov_unit / 2.0) * S->transpose();
    EXPECT_LT((white - Mat8::Identity()).cwiseAbs().maxCoeff(), 1e-9);
  }
  // Library corners and independent corners are not whitened.
  EXPECT_FALSE(model.shape_whitening(square(50, false)));
  EXPECT_FALSE(NoiseModel(false).shape_whitening(dets[0]));
  // A shape that is not positive definite leaves the corners independent.
  TagDetection bad = dets[0];
  bad.corner_cov_unit(0, 0) = -1;
  EXPECT_FALSE(model.shape_whitening(bad));
  // No refined detection: the scale is kept.
  const TagDetection library = square(50, false);
  model.update_shape_scale({&library});
  EXPECT_NEAR(model.shape_scale(), 2.0, 1e-12);
}

TEST(NoiseModel, CorrelatedResidualsGiveTheirSigma) {
  // Residuals r = sigma L z with L L^T the scaled shape: whitened, a
  // refined class's sigma is sigma itself, relative to a library class of
  // independent corners with sigma_lib.
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0.0, 1.0);
  const double sigma_refined = 0.01, sigma_lib = 0.1;
  const int per_class = 3000;
  std::vector<TagDetection> dets;
  for (int i = 0; i < per_class; ++i) {
    dets.push_back(square(80, true));
    dets.back().corner_cov_unit = correlated_shape(rng);
  }
  for (int i = 0; i < per_class; ++i) dets.push_back(square(80, false));
  std::vector<const TagDetection*> used;
  for (const TagDetection& d : dets) used.push_back(&d);
  NoiseModel model(true);
  model.update_shape_scale(used);
  std::vector<DetectionResidual> res;
  for (const TagDetection& d : dets) {
    Vec8 z;
    for (int j = 0; j < 8; ++j) z(j) = n(rng);
    Vec8 r = sigma_lib * z;
    if (d.refined) {
      const Mat8 L = Eigen::LLT<Mat8>(d.corner_cov_unit / model.shape_scale()).matrixL();
      r = sigma_refined * (L * z);
    }
    res.push_back({&d, 0, r});
  }
  model.estimate(res);
  const double pooled = std::sqrt((sigma_refined * sigma_refined + sigma_lib * sigma_lib) / 2);
  EXPECT_NEAR(model.class_sigma(3), sigma_refined / pooled, 0.03 * sigma_refined / pooled);
  EXPECT_NEAR(model.class_sigma(7), sigma_lib / pooled, 0.03 * sigma_lib / pooled);
}

// n library detections (class sigma 1) spread over `views` views, every
// corner's residual (e, 0).
std::vector<TagDetection> plain_detections(int n) { return std::vector<TagDetection>(n, square(80, false)); }
std::vector<DetectionResidual> residuals_of(const std::vector<TagDetection>& dets, double e, int views) {
  std::vector<DetectionResidual> res;
  for (std::size_t i = 0; i < dets.size(); ++i) {
    Vec8 r = Vec8::Zero();
    for (int k = 0; k < 4; ++k) r(2 * k) = e;
    res.push_back({&dets[i], static_cast<int>(i) % views, r});
  }
  return res;
}

TEST(NoiseModel, OutliersBeyondFiveRobustSigma) {
  // Every corner at 0.1 (the median): the limit is max(5 * 0.1 / 1.1774, 0.05) = 0.4247.
  const std::vector<TagDetection> dets = plain_detections(40);
  std::vector<DetectionResidual> res = residuals_of(dets, 0.1, 4);
  const double limit = 5 * 0.1 / 1.1774;
  res[3].r(2 * 2) = 0.99 * limit;   // corner 2 just inside
  res[17].r(2 * 1) = 1.01 * limit;  // corner 1 just beyond
  res[25].r(2 * 0) = 3.0;           // corner 0 far beyond
  const NoiseModel model(true);
  EXPECT_EQ(model.select_outliers(res), (std::vector<int>{25, 17}));  // worst first
}

TEST(NoiseModel, OutlierLimitIsAtLeastFiveHundredthsOfAPixel) {
  // Corners at 0.001 px: five robust sigma would be 0.004 px, the floor is 0.05.
  const std::vector<TagDetection> dets = plain_detections(40);
  std::vector<DetectionResidual> res = residuals_of(dets, 0.001, 4);
  res[5].r = corner_residual(0, 0.045);
  res[6].r = corner_residual(0, 0.055);
  EXPECT_EQ(NoiseModel(true).select_outliers(res), (std::vector<int>{6}));
}

TEST(NoiseModel, AtMostATenthOfTheDetectionsAreRejected) {
  const std::vector<TagDetection> dets = plain_detections(40);
  std::vector<DetectionResidual> res = residuals_of(dets, 0.1, 4);
  // Eight outliers, growing with the index; only 40 / 10 = 4, the worst, go.
  for (int i = 0; i < 8; ++i) res[4 * i].r = corner_residual(0, 1.0 + i);
  EXPECT_EQ(NoiseModel(true).select_outliers(res), (std::vector<int>{28, 24, 20, 16}));
}

TEST(NoiseModel, NeverAViewsLastDetection) {
  const std::vector<TagDetection> dets = plain_detections(40);
  std::vector<DetectionResidual> res = residuals_of(dets, 0.1, 4);
  // View 9 has one detection, view 8 two; all three are outliers.
  res[0].view = 9;
  res[1].view = 8;
  res[2].view = 8;
  for (int i : {0, 1, 2}) res[i].r = corner_residual(0, 5.0 - i);
  EXPECT_EQ(NoiseModel(true).select_outliers(res), (std::vector<int>{1}));
}

TEST(NoiseModel, TooFewCornersRejectNothing) {
  const std::vector<TagDetection> dets = plain_detections(3);  // 12 corners < 16
  std::vector<DetectionResidual> res = residuals_of(dets, 0.1, 1);
  res[0].r = corner_residual(0, 100.0);
  EXPECT_TRUE(NoiseModel(true).select_outliers(res).empty());
}

TEST(NoiseModel, OutlierScoresAreInClassSigmaUnits) {
  // After estimate(), a noisy class's corners are scored against its own
  // sigma: the same pixel residual is an outlier in a quiet class only.
  std::vector<TagDetection> dets;
  for (int i = 0; i < 20; ++i) dets.push_back(square(80, false));  // class 7, quiet
  for (int i = 0; i < 20; ++i) dets.push_back(square(20, false));  // class 4, noisy
  std::vector<DetectionResidual> res;
  for (std::size_t i = 0; i < dets.size(); ++i) {
    Vec8 r = Vec8::Zero();
    for (int k = 0; k < 4; ++k) r(2 * k) = i < 20 ? 0.01 : 0.1;
    res.push_back({&dets[i], static_cast<int>(i) % 4, r});
  }
  NoiseModel model(true);
  model.estimate(res);
  EXPECT_NEAR(model.class_sigma(4) / model.class_sigma(7), 10.0, 1e-9);
  res[1].r = corner_residual(0, 0.3);   // 30 quiet sigma
  res[21].r = corner_residual(0, 0.3);  // 3 noisy sigma
  EXPECT_EQ(model.select_outliers(res), (std::vector<int>{1}));
}

}  // namespace
}  // namespace lfsim::calib
