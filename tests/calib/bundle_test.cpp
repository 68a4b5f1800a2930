// Bundle adjustment on synthetic projections (no images): round trips of
// seeded ground truth, covariance honesty by re-solving noisy problems
// (mrcal), analytic and automatic derivatives solving alike, precision far
// from the origin, thread determinism, and insufficient / rank-deficient
// inputs. The cost functions alone: bundle_costs_test.cpp.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>

#include <gtest/gtest.h>

#include "bundle_problems.h"

#include <Eigen/Dense>

#include "lfsim/calib/bundle.h"
#include "lfsim/core/apriltag.h"
#include "lfsim/core/error.h"

namespace lfsim::calib {
namespace {

using test::gauss3;
using test::look_rotation;
using test::make_pose;

using test::add_noise;
using test::kDeg;
using test::corner_pixel;
using test::make_room;
using test::observe;
using test::perturb;

double rot_err(const Rigid3& a, const Rigid3& b) { return rotation_angle_between(a.linear(), b.linear()); }
double pos_err(const Rigid3& a, const Rigid3& b) { return (a.translation() - b.translation()).norm(); }
double normal_err(const Plane& a, const Plane& b) { return std::acos(std::min(1.0, a.n.dot(b.n))); }

// (omega, v) of docs/design.md: R_true = Exp(omega) R_est, c_true = c_est + v.
Eigen::Matrix<double, 6, 1> pose_delta(const Rigid3& truth, const Rigid3& est) {
  Eigen::Matrix<double, 6, 1> d;
  d.head<3>() = so3_log(truth.linear() * est.linear().transpose());
  d.tail<3>() = truth.translation() - est.translation();
  return d;
}

bool all_finite(const BundleResult& r) {
  bool ok = std::isfinite(r.rms_px) && std::isfinite(r.sigma_px) && r.camera_covariance.allFinite();
  for (const auto& T : r.T_world_cam) ok = ok && T.matrix().allFinite();
  for (const auto& T : r.T_world_tag) ok = ok && T.matrix().allFinite();
  for (const auto& C : r.view_covariance) ok = ok && C.allFinite();
  for (const auto& C : r.tag_covariance) ok = ok && C.allFinite();
  for (const auto& f : r.facets) ok = ok && f.n.allFinite() && std::isfinite(f.d);
  for (const auto& C : r.facet_covariance) ok = ok && C.allFinite();
  for (double x : r.view_rms_px) ok = ok && std::isfinite(x);
  return ok;
}

BundleProblem with_perturbed_views(BundleProblem pb, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  for (Rigid3& T : pb.T_world_cam) T = perturb(T, rng, 1.5 * kDeg, 0.03);
  return pb;
}

TEST(BundleAdjust, RoomNoisyRecoversPosesConsistentWithNoise) {
  const BundleProblem truth = make_room(1, 10, 8);
  BundleProblem pb = with_perturbed_views(truth, 2);
  std::mt19937_64 rng(3);
  add_noise(pb, rng, 0.05);
  BundleOptions opt;
  const BundleResult r = bundle_adjust(pb, opt);
  ASSERT_EQ(r.status, Status::kOk) << r.message;
  EXPECT_NEAR(r.sigma_px, 0.05, 0.01);
  double worst_rot = 0, worst_pos = 0, worst_d2 = 0;
  for (size_t v = 0; v < truth.T_world_cam.size(); ++v) {
    ASSERT_EQ(r.view_status[v], Status::kOk);
    const auto d = pose_delta(truth.T_world_cam[v], r.T_world_cam[v]);
    const double d2 = d.dot(r.view_covariance[v].ldlt().solve(d));
    worst_rot = std::max(worst_rot, rot_err(truth.T_world_cam[v], r.T_world_cam[v]));
    worst_pos = std::max(worst_pos, pos_err(truth.T_world_cam[v], r.T_world_cam[v]));
    worst_d2 = std::max(worst_d2, d2);
  }
  std::printf("room: %zu obs, rms %.4f px, sigma %.4f px, worst rot %.2e rad, worst pos %.2e m, "
              "worst Mahalanobis^2 %.2f, %d iterations, %.3f s\n",
              pb.observations.size(), r.rms_px, r.sigma_px, worst_rot, worst_pos, worst_d2, r.iterations,
              r.seconds);
  EXPECT_LT(worst_rot, 2e-4);
  EXPECT_LT(worst_pos, 5e-4);
  EXPECT_LT(worst_d2, 30.0);  // chi-square(6) 99.999 % over 8 views
}

TEST(BundleAdjust, NoiseFreeRecoversTruth) {
  const BundleProblem truth = make_room(4, 10, 8);
  for (bool analytic : {true, false}) {
    BundleOptions opt;
    opt.analytic_derivatives = analytic;
    const BundleResult r = bundle_adjust(with_perturbed_views(truth, 5), opt);
    ASSERT_EQ(r.status, Status::kOk) << r.message;
    for (size_t v = 0; v < truth.T_world_cam.size(); ++v) {
      EXPECT_LT(rot_err(truth.T_world_cam[v], r.T_world_cam[v]), 1e-9);
      EXPECT_LT(pos_err(truth.T_world_cam[v], r.T_world_cam[v]), 1e-9);
    }
    EXPECT_LT(r.rms_px, 1e-8);
  }
}

TEST(BundleAdjust, IntrinsicsAndDistortionNoiseFree) {
  BundleProblem truth = make_room(6, 12, 10);
  truth.camera.dist = {-0.12, 0.05, 8e-4, -5e-4, 0};
  truth.observations.clear();
  for (int v = 0; v < 10; ++v)
    for (int t = 0; t < 12; ++t) observe(truth, v, t, -1);
  BundleProblem pb = with_perturbed_views(truth, 7);
  pb.camera.fx += 12;
  pb.camera.fy -= 8;
  pb.camera.cx += 6;
  pb.camera.cy -= 4;
  pb.camera.dist = {0, 0, 0, 0, 0};
  BundleOptions opt;
  opt.estimate_intrinsics = true;
  opt.estimate_distortion = {true, true, true, true, false};
  const BundleResult r = bundle_adjust(pb, opt);
  ASSERT_EQ(r.status, Status::kOk) << r.message;
  std::printf("intrinsics: fx %.9f (%.9f) cx %.9f k1 %.3e err k2 %.3e err p1 %.3e err, rms %.2e px\n",
              r.camera.fx, truth.camera.fx, r.camera.cx, r.camera.dist[0] - truth.camera.dist[0],
              r.camera.dist[1] - truth.camera.dist[1], r.camera.dist[2] - truth.camera.dist[2], r.rms_px);
  EXPECT_NEAR(r.camera.fx, truth.camera.fx, 1e-6);
  EXPECT_NEAR(r.camera.fy, truth.camera.fy, 1e-6);
  EXPECT_NEAR(r.camera.cx, truth.camera.cx, 1e-6);
  EXPECT_NEAR(r.camera.cy, truth.camera.cy, 1e-6);
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(r.camera.dist[i], truth.camera.dist[i], 1e-8) << i;
  EXPECT_EQ(r.camera.dist[4], 0.0);  // held by the subset manifold
  for (int i = 0; i < 9; ++i) EXPECT_EQ(r.camera_covariance(8, i), 0.0);
  for (size_t v = 0; v < truth.T_world_cam.size(); ++v)
    EXPECT_LT(pos_err(truth.T_world_cam[v], r.T_world_cam[v]), 1e-8);
}

TEST(BundleAdjust, UnknownMarkerMapWithGauge) {
  const BundleProblem truth = make_room(8, 10, 8);
  BundleProblem pb = with_perturbed_views(truth, 9);
  std::mt19937_64 rng(10);
  for (int t = 1; t < 10; ++t) pb.T_world_tag[t] = perturb(pb.T_world_tag[t], rng, 2 * kDeg, 0.03);
  BundleOptions opt;
  opt.estimate_tags = true;
  opt.gauge_tag = 0;
  const BundleResult r = bundle_adjust(pb, opt);
  ASSERT_EQ(r.status, Status::kOk) << r.message;
  for (int t = 0; t < 10; ++t) {
    EXPECT_LT(rot_err(truth.T_world_tag[t], r.T_world_tag[t]), 1e-9) << t;
    EXPECT_LT(pos_err(truth.T_world_tag[t], r.T_world_tag[t]), 1e-9) << t;
  }
  for (size_t v = 0; v < truth.T_world_cam.size(); ++v)
    EXPECT_LT(pos_err(truth.T_world_cam[v], r.T_world_cam[v]), 1e-9);
  EXPECT_TRUE(r.tag_covariance[0].isZero());

  BundleOptions no_gauge = opt;
  no_gauge.gauge_tag = -1;
  EXPECT_THROW(no_gauge.Check(), InputError);
  EXPECT_THROW(bundle_adjust(pb, no_gauge), InputError);
}

// One camera in front of a 3x3 array of mirror facets n.x = d at about 1 m;
// two tags seen through each facet (their virtual images at about 2.2 m), four
// seen directly. Facets 3 and 4 are 0.5 deg apart; facet 9 has no observation.

BundleProblem make_facets(std::uint64_t seed, const Vec3& origin = Vec3::Zero()) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  BundleProblem pb;
  pb.camera = CameraModel::pinhole(1280, 960, 820, 820);
  pb.T_world_cam.push_back(make_pose(Mat3::Identity(), origin));
  for (int i = 0; i < 9; ++i) {
    const Vec3 centre(0.18 * (i % 3 - 1), 0.18 * (i / 3 - 1), 1.0);
    Vec3 tilt = gauss3(rng, 1.5 * kDeg);
    tilt.z() = 0;
    const Vec3 n = so3_exp(tilt) * Vec3(0, 0, -1);
    pb.facets.push_back(Plane{n, n.dot(centre + origin)});
  }
  // Facet 4 = facet 3 turned by 0.5 deg about y.
  pb.facets[4].n = (so3_exp(Vec3(0, 0.5 * kDeg, 0)) * pb.facets[3].n).normalized();
  pb.facets[4].d = pb.facets[4].n.dot(Vec3(0, 0, 1.0) + origin);
  pb.facets.push_back(Plane{Vec3(0, 0, -1), -1.0 + Vec3(0, 0, -1).dot(origin)});  // facet 9: unseen
  for (int f = 0; f < 9; ++f) {
    const Vec3 centre(0.18 * (f % 3 - 1), 0.18 * (f / 3 - 1), 1.0);
    for (int j = 0; j < 2; ++j) {
      // Virtual image V beyond the mirror along the ray through the facet.
      const Vec3 V = 2.2 * centre.normalized() + Vec3(0.12 * (j ? 1 : -1), 0.05 * u(rng), 0.1 * u(rng));
      const Mat3 Rv = so3_exp(gauss3(rng, 10 * kDeg)) * look_rotation(Vec3::Zero(), V, Vec3::UnitY());
      // Real tag: reflect the virtual pose; F = diag(-1, 1, 1) keeps it proper.
      const Mat3 H = Mat3::Identity() - 2.0 * pb.facets[f].n * pb.facets[f].n.transpose();
      const Vec3 Vw = V + origin;
      const Vec3 o = (reflection(pb.facets[f]) * Vw.homogeneous()).head<3>();
      pb.T_world_tag.push_back(make_pose(H * Rv * Vec3(-1, 1, 1).asDiagonal(), o));
      pb.tag_size.push_back(0.12);
      const bool seen = observe(pb, 0, static_cast<int>(pb.T_world_tag.size()) - 1, f);
      EXPECT_TRUE(seen) << "facet " << f;
    }
  }
  for (int j = 0; j < 4; ++j) {
    const Vec3 P(0.45 * (j % 2 ? 1 : -1), 0.35 * (j / 2 ? 1 : -1), 1.3);
    pb.T_world_tag.push_back(make_pose(look_rotation(Vec3::Zero(), P, Vec3::UnitY()), P + origin));
    pb.tag_size.push_back(0.1);
    EXPECT_TRUE(observe(pb, 0, static_cast<int>(pb.T_world_tag.size()) - 1, -1));
  }
  return pb;
}

BundleProblem perturb_facets(BundleProblem pb, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  // Turn each plane about its point nearest the camera (not the world origin).
  const Vec3 c = pb.T_world_cam[0].translation();
  for (Plane& f : pb.facets) {
    const double d_local = f.d - f.n.dot(c);
    f.n = (so3_exp(gauss3(rng, 1.0 * kDeg)) * f.n).normalized();
    f.d = d_local + f.n.dot(c) + 0.01 * std::normal_distribution<double>(0, 1)(rng);
  }
  pb.T_world_cam[0] = perturb(pb.T_world_cam[0], rng, 1 * kDeg, 0.02);
  return pb;
}

TEST(BundleAdjust, MirrorFacetsRecovered) {
  const BundleProblem truth = make_facets(11);
  BundleOptions opt;
  opt.estimate_facets = true;
  for (double noise : {0.0, 0.05}) {
    BundleProblem pb = perturb_facets(truth, 12);
    std::mt19937_64 rng(13);
    add_noise(pb, rng, noise);
    const BundleResult r = bundle_adjust(pb, opt);
    ASSERT_TRUE(all_finite(r));
    ASSERT_EQ(r.status, Status::kOk) << r.message;
    double worst_n = 0, worst_d = 0, worst_d2 = 0;
    for (int f = 0; f < 9; ++f) {
      ASSERT_EQ(r.facet_status[f], Status::kOk) << f;
      worst_n = std::max(worst_n, normal_err(truth.facets[f], r.facets[f]));
      worst_d = std::max(worst_d, std::abs(truth.facets[f].d - r.facets[f].d));
      if (noise > 0) {
        // Rank 3 in ambient (n, d): Mahalanobis through the pseudo-inverse.
        Eigen::Vector4d e;
        e << truth.facets[f].n - r.facets[f].n, truth.facets[f].d - r.facets[f].d;
        const Eigen::Matrix4d Cp =
            r.facet_covariance[f].completeOrthogonalDecomposition().pseudoInverse();
        worst_d2 = std::max(worst_d2, e.dot(Cp * e));
      }
    }
    const double sep = normal_err(r.facets[3], r.facets[4]);
    std::printf("facets noise %.2f px: worst normal err %.3e deg, worst d err %.3e m, facet 3-4 "
                "separation %.6f deg, worst Mahalanobis^2 %.2f, cam pos err %.2e m\n",
                noise, worst_n / kDeg, worst_d, sep / kDeg, worst_d2,
                pos_err(truth.T_world_cam[0], r.T_world_cam[0]));
    EXPECT_EQ(r.facet_status[9], Status::kInsufficient);
    EXPECT_TRUE(r.facet_covariance[9].isZero());
    EXPECT_EQ(r.facets[9].d, pb.facets[9].d);
    if (noise == 0) {
      EXPECT_LT(worst_n, 1e-9);
      EXPECT_LT(worst_d, 1e-9);
    } else {
      EXPECT_LT(worst_n, 0.01 * kDeg);
      EXPECT_LT(worst_d, 2e-3);  // d trades off against the camera centre along the view axis
      EXPECT_LT(worst_d2, 25.0);
      EXPECT_NEAR(sep, 0.5 * kDeg, 0.01 * kDeg);
    }
  }
}

// mrcal-style honesty: the spread of errors over seeded re-solves against the
// predicted covariance.
TEST(BundleAdjust, CovarianceIsHonest) {
  const BundleProblem truth = make_room(20, 5, 3);
  const int trials = 200;
  int within[3] = {0, 0, 0}, count = 0;
  double d2_sum = 0;
  int d2_n = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int s = 0; s < trials; ++s) {
    BundleProblem pb = with_perturbed_views(truth, 1000 + s);
    std::mt19937_64 rng(5000 + s);
    add_noise(pb, rng, 0.3);
    BundleOptions opt;
    opt.loss = "none";
    const BundleResult r = bundle_adjust(pb, opt);
    ASSERT_EQ(r.status, Status::kOk) << r.message;
    for (size_t v = 0; v < truth.T_world_cam.size(); ++v) {
      const auto d = pose_delta(truth.T_world_cam[v], r.T_world_cam[v]);
      const Mat6& C = r.view_covariance[v];
      for (int i = 0; i < 6; ++i) {
        const double z = std::abs(d[i]) / std::sqrt(C(i, i));
        for (int k = 0; k < 3; ++k) within[k] += z <= k + 1;
        ++count;
      }
      d2_sum += d.dot(C.ldlt().solve(d));
      ++d2_n;
    }
  }
  const double f1 = 100.0 * within[0] / count, f2 = 100.0 * within[1] / count, f3 = 100.0 * within[2] / count;
  const double d2_mean = d2_sum / d2_n;
  std::printf("honesty (%d solves, %d pose samples): within 1/2/3 sigma %.1f / %.1f / %.1f %% "
              "(68.3 / 95.4 / 99.7), mean Mahalanobis^2 %.2f (6), %.2f s\n",
              trials, d2_n, f1, f2, f3, d2_mean,
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  // Measured: 70.25 / 95.6 / 99.8 %, mean d2 5.94. Bounds: the normal
  // fractions p = 68.27 / 95.45 / 99.73 % +- 4 binomial standard deviations
  // sqrt(p (1 - p) / n_eff), capped at 0 and 100 %. The 3600 z-scores (200
  // solves x 3 views x 6 components) are not independent (the components of a
  // pose correlate, the views share tags): over 40 other seed sets the
  // fractions spread 1.3x the binomial deviation of n = 3600 (sd 1.03 / 0.47 /
  // 0.11 %, means 67.8 / 95.2 / 99.68 %), so n_eff = 1800. That gives
  // 68.27 +- 4.4, 95.45 +- 2.0 and 99.73 - 0.49 (its upper bound, 100.2, lies
  // past 100 % and is left out). Predicted sigmas 15 % too small (f1 = 60.5 %)
  // or too large (f1 = 75.0 %) fail f1; 20 % off fails f2 too (89.0 / 98.4 %).
  const int n_eff = count / 2;
  const double normal[3] = {0.6827, 0.9545, 0.9973}, f[3] = {f1, f2, f3};
  for (int k = 0; k < 3; ++k) {
    const double p = normal[k], sd = 100.0 * std::sqrt(p * (1.0 - p) / n_eff);
    EXPECT_GE(f[k], std::max(0.0, 100.0 * p - 4.0 * sd)) << "within " << k + 1 << " sigma";
    EXPECT_LE(f[k], std::min(100.0, 100.0 * p + 4.0 * sd)) << "within " << k + 1 << " sigma";
  }
  // Mean of 600 chi-square(6) values: sd sqrt(2 * 6 / 600) = 0.14 (measured
  // over the 40 seed sets: 0.15, mean 6.10); +- 0.6 is 4 sd, and a sigma 10 %
  // off moves the mean to 4.96 or 7.41.
  EXPECT_NEAR(d2_mean, 6.0, 0.6);
}

TEST(BundleAdjust, AnalyticAndAutodiffSolvesAgree) {
  BundleProblem pb = with_perturbed_views(make_room(50, 8, 6), 51);
  std::mt19937_64 rng(52);
  add_noise(pb, rng, 0.2);
  BundleOptions opt;
  opt.estimate_intrinsics = true;
  opt.estimate_distortion = {true, true, false, false, false};
  opt.estimate_tags = true;
  opt.gauge_tag = 0;
  const BundleResult a = bundle_adjust(pb, opt);
  opt.analytic_derivatives = false;
  const BundleResult b = bundle_adjust(pb, opt);
  ASSERT_EQ(a.status, Status::kOk) << a.message;
  ASSERT_EQ(b.status, Status::kOk) << b.message;
  for (size_t v = 0; v < pb.T_world_cam.size(); ++v) {
    EXPECT_LT(pos_err(a.T_world_cam[v], b.T_world_cam[v]), 1e-9);
    EXPECT_LT((a.view_covariance[v] - b.view_covariance[v]).norm(), 1e-6 * a.view_covariance[v].norm());
  }
  EXPECT_NEAR(a.camera.fx, b.camera.fx, 1e-7);
}

void expect_same_far(const BundleResult& near, const BundleResult& far, const Vec3& origin) {
  ASSERT_EQ(near.status, Status::kOk) << near.message;
  ASSERT_EQ(far.status, Status::kOk) << far.message;
  ASSERT_TRUE(all_finite(far));
  for (size_t v = 0; v < near.T_world_cam.size(); ++v) {
    EXPECT_LT(rot_err(near.T_world_cam[v], far.T_world_cam[v]), 1e-9);
    EXPECT_LT((near.T_world_cam[v].translation() + origin - far.T_world_cam[v].translation()).norm(), 1e-9);
    EXPECT_LT((near.view_covariance[v] - far.view_covariance[v]).norm(), 1e-6 * near.view_covariance[v].norm());
  }
  for (size_t t = 0; t < near.T_world_tag.size(); ++t)
    EXPECT_LT((near.T_world_tag[t].translation() + origin - far.T_world_tag[t].translation()).norm(), 1e-9);
  for (size_t f = 0; f < near.facets.size(); ++f) {
    EXPECT_LT((near.facets[f].n - far.facets[f].n).norm(), 1e-9);
    // The offset at the scene (d - n.origin): d itself carries n's last bits times 1 km.
    EXPECT_LT(std::abs(near.facets[f].d - (far.facets[f].d - far.facets[f].n.dot(origin))), 1e-9);
  }
  EXPECT_NEAR(near.sigma_px, far.sigma_px, 1e-9 * near.sigma_px);
}

BundleProblem shifted(BundleProblem pb, const Vec3& origin) {
  for (Rigid3& T : pb.T_world_cam) T.translation() += origin;
  for (Rigid3& T : pb.T_world_tag) T.translation() += origin;
  for (Plane& f : pb.facets) f.d += f.n.dot(origin);
  return pb;
}

TEST(BundleAdjust, OneKilometreOriginMatchesNearOrigin) {
  const Vec3 origin(800, 300, -520);  // ~1 km
  {
    BundleOptions opt;
    opt.estimate_tags = true;
    opt.gauge_tag = 2;
    BundleProblem near = with_perturbed_views(make_room(60, 10, 8), 61);
    std::mt19937_64 r1(62);
    add_noise(near, r1, 0.1);
    const BundleProblem far = shifted(near, origin);
    expect_same_far(bundle_adjust(near, opt), bundle_adjust(far, opt), origin);
  }
  {
    BundleOptions opt;
    opt.estimate_facets = true;
    BundleProblem near = perturb_facets(make_facets(70), 71);
    std::mt19937_64 r1(72);
    add_noise(near, r1, 0.1);
    const BundleProblem far = shifted(near, origin);
    expect_same_far(bundle_adjust(near, opt), bundle_adjust(far, opt), origin);
  }
}

TEST(BundleAdjust, ThreadCountDoesNotChangeResult) {
  BundleProblem pb = with_perturbed_views(make_room(80, 10, 8), 81);
  std::mt19937_64 rng(82);
  add_noise(pb, rng, 0.1);
  BundleOptions opt;
  opt.estimate_intrinsics = true;
  opt.estimate_distortion = {true, true, false, false, false};
  opt.estimate_tags = true;
  opt.gauge_tag = 0;
  const BundleResult a = bundle_adjust(pb, opt);
  opt.threads = 2;
  const BundleResult b = bundle_adjust(pb, opt);
  ASSERT_EQ(a.status, Status::kOk) << a.message;
  for (size_t v = 0; v < pb.T_world_cam.size(); ++v) {
    EXPECT_EQ(std::memcmp(a.T_world_cam[v].data(), b.T_world_cam[v].data(), 16 * sizeof(double)), 0) << v;
    EXPECT_EQ(std::memcmp(a.view_covariance[v].data(), b.view_covariance[v].data(), 36 * sizeof(double)), 0);
  }
  EXPECT_EQ(std::memcmp(a.camera_covariance.data(), b.camera_covariance.data(), 81 * sizeof(double)), 0);
  EXPECT_EQ(a.camera.fx, b.camera.fx);
  EXPECT_EQ(a.iterations, b.iterations);
}

TEST(BundleAdjust, InsufficientAndIllConditionedBlocksAreReportedWithoutNaN) {
  BundleProblem pb = with_perturbed_views(make_room(90, 10, 4), 91);
  // View 4: only 2 corners. View 5: one tag's 4 corners (enough).
  pb.T_world_cam.push_back(pb.T_world_cam[0]);
  pb.T_world_cam.push_back(pb.T_world_cam[1]);
  const BundleProblem truth = make_room(90, 10, 4);
  int tag0 = pb.observations.front().tag;
  for (int k = 0; k < 2; ++k) pb.observations.push_back({4, tag0, -1, k, pb.observations[k].px});
  for (int k = 0; k < 4; ++k) pb.observations.push_back({5, tag0, -1, k, pb.observations[k].px});
  BundleOptions opt;
  const BundleResult r = bundle_adjust(pb, opt);
  ASSERT_TRUE(all_finite(r));
  EXPECT_EQ(r.status, Status::kOk) << r.message;
  EXPECT_EQ(r.view_status[4], Status::kInsufficient);
  EXPECT_TRUE(r.view_covariance[4].isZero());
  EXPECT_EQ(r.view_status[5], Status::kOk);
  EXPECT_TRUE(r.T_world_cam[4].isApprox(pb.T_world_cam[4], 0));

  // A tag seen only by its own view, both estimated: pose and tag trade off
  // along 6 directions, caught by the rank check.
  BundleProblem rd = with_perturbed_views(make_room(90, 10, 4), 92);
  rd.T_world_cam.push_back(rd.T_world_cam[0]);
  rd.T_world_tag.push_back(rd.T_world_tag[tag0]);
  rd.tag_size.push_back(rd.tag_size[tag0]);
  for (int k = 0; k < 4; ++k) rd.observations.push_back({4, 10, -1, k, rd.observations[k].px});
  BundleOptions o2;
  o2.estimate_tags = true;
  o2.gauge_tag = 0;
  const BundleResult r2 = bundle_adjust(rd, o2);
  ASSERT_TRUE(all_finite(r2));
  EXPECT_EQ(r2.view_status[4], Status::kIllConditioned);
  EXPECT_EQ(r2.tag_status[10], Status::kIllConditioned);
  EXPECT_TRUE(r2.view_covariance[4].isZero());
  for (int v = 0; v < 4; ++v) EXPECT_EQ(r2.view_status[v], Status::kOk) << v;
  (void)truth;
}

TEST(BundleAdjust, PointsBehindTheCameraStayFinite) {
  BundleProblem pb = make_room(100, 8, 4);
  // Start view 0 turned by 180 deg: every point behind it.
  pb.T_world_cam[0].linear() = pb.T_world_cam[0].linear() * so3_exp(Vec3(0, M_PI, 0));
  for (const char* loss : {"none", "huber", "cauchy"}) {
    BundleOptions opt;
    opt.loss = loss;
    const BundleResult r = bundle_adjust(pb, opt);
    EXPECT_TRUE(all_finite(r)) << loss;
  }
}

TEST(BundleAdjust, OptionsCheckRejectsUnknownValues) {
  BundleOptions opt;
  opt.loss = "tukey";
  EXPECT_THROW(opt.Check(), InputError);
  opt = BundleOptions();
  opt.loss_scale_px = 0;
  EXPECT_THROW(opt.Check(), InputError);
  opt = BundleOptions();
  opt.estimate_distortion[0] = true;
  EXPECT_THROW(opt.Check(), InputError);
  BundleProblem pb = make_room(110, 4, 2);
  pb.observations[0].view = 7;
  EXPECT_THROW(bundle_adjust(pb, BundleOptions()), InputError);
}

// A group whitened by S = w I is the same problem as its four corners with
// weight w: solutions, covariances and the posterior sigma agree. Then a
// correlated S (a rotation of the residual space, S = w Q) changes nothing
// either, since ||w Q r|| = w ||r||.
TEST(BundleAdjust, WhitenedGroupsMatchWeightedCorners) {
  BundleProblem pb = with_perturbed_views(make_room(130, 8, 5), 131);
  std::mt19937_64 rng(132);
  add_noise(pb, rng, 0.2);
  std::uniform_real_distribution<double> u(0.5, 2.0);
  BundleProblem grouped = pb;
  for (std::size_t k = 0; k + 3 < pb.observations.size(); k += 4) {
    ASSERT_EQ(pb.observations[k].corner, 0);
    const double w = u(rng);
    Eigen::Matrix<double, 8, 8> Q = Eigen::Matrix<double, 8, 8>::Random();
    Q = Eigen::HouseholderQR<Eigen::Matrix<double, 8, 8>>(Q).householderQ();
    const int g = static_cast<int>(grouped.group_sqrt_info.size());
    grouped.group_sqrt_info.push_back(w * (k % 8 == 0 ? Eigen::Matrix<double, 8, 8>::Identity() : Q));
    for (int c = 0; c < 4; ++c) {
      pb.observations[k + c].weight = w;
      grouped.observations[k + c].group = g;
    }
  }
  BundleOptions opt;
  opt.loss = "none";
  opt.estimate_tags = true;
  opt.gauge_tag = 0;
  const BundleResult a = bundle_adjust(pb, opt), b = bundle_adjust(grouped, opt);
  ASSERT_EQ(a.status, Status::kOk) << a.message;
  ASSERT_EQ(b.status, Status::kOk) << b.message;
  EXPECT_NEAR(a.sigma_px, b.sigma_px, 1e-9 * a.sigma_px);
  for (std::size_t v = 0; v < pb.T_world_cam.size(); ++v) {
    EXPECT_LT(pos_err(a.T_world_cam[v], b.T_world_cam[v]), 1e-9);
    EXPECT_LT((a.view_covariance[v] - b.view_covariance[v]).norm(), 1e-6 * a.view_covariance[v].norm());
  }
  // Malformed groups are refused with the observation named.
  BundleProblem bad = grouped;
  bad.observations[1].group = -1;
  EXPECT_THROW(bundle_adjust(bad, opt), InputError);
  bad = grouped;
  bad.observations[0].group = static_cast<int>(bad.group_sqrt_info.size());
  EXPECT_THROW(bundle_adjust(bad, opt), InputError);
  bad = grouped;
  bad.group_sqrt_info[0](3, 3) = NAN;
  EXPECT_THROW(bundle_adjust(bad, opt), InputError);
}

TEST(BundleAdjust, SolveTimeHundredViews) {
  BundleProblem pb = with_perturbed_views(make_room(120, 10, 100), 121);
  std::mt19937_64 rng(122);
  add_noise(pb, rng, 0.1);
  BundleOptions opt;
  opt.estimate_intrinsics = true;
  opt.estimate_distortion = {true, true, false, false, false};
  opt.estimate_tags = true;
  opt.gauge_tag = 0;
  const BundleResult r = bundle_adjust(pb, opt);
  std::printf("100 views x 10 tags: %zu obs, %d params, %d iterations, %.3f s (incl. covariance), %s\n",
              pb.observations.size(), r.parameters, r.iterations, r.seconds, status_name(r.status));
  EXPECT_EQ(r.status, Status::kOk) << r.message;
  opt.covariance = false;
  const BundleResult s = bundle_adjust(pb, opt);
  std::printf("  without covariance: %.3f s\n", s.seconds);
}

}  // namespace
}  // namespace lfsim::calib
