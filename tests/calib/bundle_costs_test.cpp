// The bundle adjustment's cost functions (lfsim/calib/internal/bundle_costs.h)
// on their own, as COLMAP tests its costs:
//  - the automatic-differentiation copy of the distortion (project_t) held to
//    core's CameraModel, the one implementation (values and Jacobians), and to
//    central differences, over random points out to wide angles and random
//    distortions from none to strong, inside and beyond the valid radius;
//  - the analytic corner costs against the automatic ones and
//    ceres::GradientChecker, with the same distortions;
//  - the rotation manifold's Plus and Minus against so3_exp.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "random_poses.h"

#include <Eigen/Dense>
#include <ceres/gradient_checker.h>
#include <ceres/jet.h>
#include <ceres/sphere_manifold.h>

#include "lfsim/calib/internal/bundle_costs.h"
#include "lfsim/calib/types.h"
#include "lfsim/core/apriltag.h"
#include "lfsim/core/camera.h"
#include "lfsim/core/transform.h"

namespace lfsim::calib {
namespace {

using namespace bundle_detail;

using test::gauss3;

// Distortion of the given strength: 0 none, 1 a typical lens (|k1| <= 0.15),
// 3 strong (|k1| <= 0.45, |k2| <= 0.3, |k3| <= 0.15, |p| <= 0.03), whose
// valid radius can lie inside the points drawn below.
std::array<double, 5> random_distortion(std::mt19937_64& rng, double strength) {
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const double k1 = 0.15 * strength * u(rng), k2 = 0.1 * strength * u(rng), p1 = 0.01 * strength * u(rng),
               p2 = 0.01 * strength * u(rng), k3 = 0.05 * strength * u(rng);
  return {k1, k2, p1, p2, k3};
}

CameraModel camera_with(const std::array<double, 4>& intr, const std::array<double, 5>& dist) {
  CameraModel cam = CameraModel::pinhole(1280, 960, intr[0], intr[1]);
  cam.cx = intr[2];
  cam.cy = intr[3];
  cam.dist = dist;
  return cam;
}

// ---------------------------------------------------------------------------
// project_t against CameraModel
// ---------------------------------------------------------------------------

// Automatic derivatives of project_t with respect to (p, fx fy cx cy, k1 k2 p1 p2 k3).
using Jet12 = ceres::Jet<double, 12>;
Eigen::Matrix<double, 2, 12> project_t_jacobian(const std::array<double, 4>& intr, const std::array<double, 5>& dist,
                                                const Vec3& p, Vec2* q) {
  Eigen::Matrix<Jet12, 3, 1> pj;
  std::array<Jet12, 4> ij;
  std::array<Jet12, 5> dj;
  for (int i = 0; i < 3; ++i) pj[i] = Jet12(p[i], i);
  for (int i = 0; i < 4; ++i) ij[i] = Jet12(intr[i], 3 + i);
  for (int i = 0; i < 5; ++i) dj[i] = Jet12(dist[i], 7 + i);
  Jet12 out[2];
  project_t<Jet12>(ij.data(), dj.data(), pj, out);
  *q = Vec2(out[0].a, out[1].a);
  Eigen::Matrix<double, 2, 12> J;
  J.row(0) = out[0].v.transpose();
  J.row(1) = out[1].v.transpose();
  return J;
}

// Central differences of CameraModel::project_unchecked over the same 12
// parameters; the step is 1e-6 of the parameter's scale (truncation error
// ~1e-12 of the curvature, rounding ~1e-16 |q| / step ~1e-7 px).
Eigen::Matrix<double, 2, 12> central_differences(const std::array<double, 4>& intr, const std::array<double, 5>& dist,
                                                 const Vec3& p) {
  std::array<double, 12> x;
  for (int i = 0; i < 3; ++i) x[i] = p[i];
  for (int i = 0; i < 4; ++i) x[3 + i] = intr[i];
  for (int i = 0; i < 5; ++i) x[7 + i] = dist[i];
  auto eval = [](const std::array<double, 12>& v) {
    const CameraModel cam = camera_with({v[3], v[4], v[5], v[6]}, {v[7], v[8], v[9], v[10], v[11]});
    return cam.project_unchecked(Vec3(v[0], v[1], v[2]));
  };
  Eigen::Matrix<double, 2, 12> J;
  for (int i = 0; i < 12; ++i) {
    const double h = 1e-6 * std::max(1.0, std::abs(x[i]));
    std::array<double, 12> a = x, b = x;
    a[i] += h;
    b[i] -= h;
    J.col(i) = (eval(a) - eval(b)) / (2.0 * h);
  }
  return J;
}

// The autodiff copy computes what core computes, value and derivatives, for
// points out to 60 deg off axis (normalised radius 1.7) and distortions from
// none to strong. Where core's project() rejects a point (beyond the valid
// radius) the costs use project_unchecked and the same formulas through
// distort() (project_jacobians), which the copy must match there too.
TEST(BundleCosts, AutodiffDistortionMatchesCoreCamera) {
  std::mt19937_64 rng(61);
  std::uniform_real_distribution<double> u(-1.0, 1.0), depth(0.3, 5.0);
  int inside = 0, beyond = 0;
  for (double strength : {0.0, 1.0, 3.0})
    for (int trial = 0; trial < 300; ++trial) {
      const std::array<double, 4> intr{800 + 100 * u(rng), 800 + 100 * u(rng), 640 + 20 * u(rng), 480 + 20 * u(rng)};
      const std::array<double, 5> dist = random_distortion(rng, strength);
      const double z = depth(rng);
      const Vec3 p(1.2 * u(rng) * z, 1.2 * u(rng) * z, z);
      const CameraModel cam = camera_with(intr, dist);
      Vec2 q_ad;
      const Eigen::Matrix<double, 2, 12> J_ad = project_t_jacobian(intr, dist, p, &q_ad);

      const Vec2 q_core = cam.project_unchecked(p);
      Eigen::Matrix<double, 2, 3> dq_dp;
      Eigen::Matrix<double, 2, 9> dq_di;
      const std::optional<Vec2> accepted = cam.project(p, &dq_dp, &dq_di);
      if (accepted) {
        ++inside;
        EXPECT_NEAR((*accepted - q_core).norm(), 0.0, 1e-9);
      } else {
        ++beyond;
        project_jacobians(cam, p, &dq_dp, &dq_di);
      }
      Eigen::Matrix<double, 2, 12> J_core;
      J_core << dq_dp, dq_di;
      const Eigen::Matrix<double, 2, 12> J_fd = central_differences(intr, dist, p);

      const std::string where = ::testing::PrintToString(std::vector<double>(dist.begin(), dist.end())) +
                                " p " + ::testing::PrintToString(std::vector<double>{p.x(), p.y(), p.z()}) +
                                (accepted ? " (inside the valid radius)" : " (beyond the valid radius)");
      const double qscale = 1.0 + q_core.norm();
      EXPECT_LE((q_ad - q_core).norm(), 1e-12 * qscale) << where;
      for (int r = 0; r < 2; ++r)
        for (int c = 0; c < 12; ++c) {
          const double scale = 1.0 + std::abs(J_core(r, c));
          EXPECT_NEAR(J_ad(r, c), J_core(r, c), 1e-10 * scale) << where << " entry " << r << ", " << c;
          EXPECT_NEAR(J_fd(r, c), J_core(r, c), 1e-5 * scale) << where << " entry " << r << ", " << c;
        }
    }
  // Both branches of the costs' projection were exercised (measured: 823 and 77).
  EXPECT_GT(inside, 600);
  EXPECT_GT(beyond, 20);
  std::printf("project_t vs CameraModel: %d points inside the valid radius, %d beyond\n", inside, beyond);
}

// ---------------------------------------------------------------------------
// Corner costs
// ---------------------------------------------------------------------------

// Random parameter values around a valid configuration for the cost functions.
struct CostPoint {
  std::array<double, 4> q_cam, q_tag;
  std::array<double, 3> c, o, n;
  std::array<double, 4> intr{820, 822, 639.5, 479.5};
  std::array<double, 5> dist{-0.12, 0.05, 8e-4, -5e-4, 0.01};  // replaced per trial by the tests
  double d = 0;
  Vec3 X_tag;
  Vec2 px;
  std::vector<const double*> blocks(bool facet) const {
    std::vector<const double*> b = {q_cam.data(), c.data(), q_tag.data(), o.data(), intr.data(), dist.data()};
    if (facet) {
      b.push_back(n.data());
      b.push_back(&d);
    }
    return b;
  }
};

std::array<double, 4> quat(const Mat3& R) {
  const Eigen::Quaterniond q(R);
  return {q.x(), q.y(), q.z(), q.w()};
}

// Camera at c looking at +z; tag at `depth` in front (direct) or at the
// reflection of that point through the plane (facet).
CostPoint cost_point(std::mt19937_64& rng, bool facet, double depth) {
  CostPoint p;
  const Mat3 Rc = so3_exp(gauss3(rng, 0.3));
  const Vec3 c = gauss3(rng, 0.5);
  p.q_cam = quat(Rc);
  p.c = {c.x(), c.y(), c.z()};
  const Vec3 V = c + Rc * Vec3(0.3 * std::normal_distribution<double>()(rng), 0.2, depth);
  const Vec3 n = (Rc * Vec3(0.1, -0.05, -1)).normalized();
  const Vec3 on = c + Rc * Vec3(0, 0, 0.5 * std::abs(depth) + 0.3);
  p.n = {n.x(), n.y(), n.z()};
  p.d = n.dot(on);
  Plane pl{n, p.d};
  const Vec3 o = facet ? Vec3((reflection(pl) * V.homogeneous()).head<3>()) : V;
  p.o = {o.x(), o.y(), o.z()};
  p.q_tag = quat(so3_exp(gauss3(rng, 1.0)));
  p.X_tag = tag_corners(0.12)[2];
  p.px = Vec2(600, 400);
  return p;
}

// Central differences of a cost's residuals in the tangent space of block
// `b` (through `manifold`'s Plus when it has one), step 1e-6 (times the
// parameter's scale in a Euclidean block): the derivative the solver uses.
Eigen::MatrixXd tangent_differences(const ceres::CostFunction& cost, std::vector<const double*> blocks, int b,
                                    int size, const ceres::Manifold* manifold) {
  const int tangent = manifold ? manifold->TangentSize() : size;
  Eigen::MatrixXd J(2, tangent);
  std::vector<double> plus(size), minus(size), delta(tangent, 0.0);
  for (int j = 0; j < tangent; ++j) {
    const double h = manifold ? 1e-6 : 1e-6 * std::max(1.0, std::abs(blocks[b][j]));
    delta[j] = h;
    std::vector<double> neg(tangent, 0.0);
    neg[j] = -h;
    if (manifold) {
      manifold->Plus(blocks[b], delta.data(), plus.data());
      manifold->Plus(blocks[b], neg.data(), minus.data());
    } else {
      for (int i = 0; i < size; ++i) plus[i] = minus[i] = blocks[b][i];
      plus[j] += h;
      minus[j] -= h;
    }
    delta[j] = 0;
    double rp[2], rm[2];
    const double* saved = blocks[b];
    blocks[b] = plus.data();
    cost.Evaluate(blocks.data(), rp, nullptr);
    blocks[b] = minus.data();
    cost.Evaluate(blocks.data(), rm, nullptr);
    blocks[b] = saved;
    J(0, j) = (rp[0] - rm[0]) / (2 * h);
    J(1, j) = (rp[1] - rm[1]) / (2 * h);
  }
  return J;
}

// The analytic corner costs (CameraModel::project's Jacobians chained by
// hand) against the automatic ones, entry by entry, and against central
// differences in the tangent spaces the solver uses (the rotation manifold,
// the sphere for a facet normal). Depths 2 and 0.5 m put the tag at up to
// ~35 and ~60 deg off axis, with distortions from none to strong; -1 and 0
// put it behind and on the camera plane, where the depth clamp (kMinDepth)
// makes the residual finite but so large (x / 1e-6) that differences mean
// nothing, so only the two derivatives are compared there.
// ceres::GradientChecker agrees to 1e-6 at 2 m without distortion and is
// probed there too. At 0.5 m or with a distortion it reported entries off by
// up to 190 % where both derivatives and central differences at steps 1e-4
// to 1e-8 agreed to 8 digits (measured on one such point: d r_x / d c_y
// 1608.37 analytic and differenced, 1458.09 from the checker).
TEST(BundleCosts, AnalyticMatchesAutodiffAndNumericDerivatives) {
  std::mt19937_64 rng(31);
  LeftRotationManifold rot;
  ceres::SphereManifold<3> sphere;
  int differenced = 0, probed = 0;
  for (bool facet : {false, true})
    for (double strength : {0.0, 1.0, 3.0})
      for (double depth : {2.0, 0.5, -1.0, 0.0})
        for (int trial = 0; trial < 10; ++trial) {
          CostPoint pt = cost_point(rng, facet, depth);
          pt.dist = random_distortion(rng, strength);
          std::unique_ptr<ceres::CostFunction> analytic, autodiff;
          if (facet) {
            analytic = std::make_unique<AnalyticCornerCost<true>>(pt.X_tag, pt.px);
            autodiff.reset(FacetCornerResidual::Create(pt.X_tag, pt.px));
          } else {
            analytic = std::make_unique<AnalyticCornerCost<false>>(pt.X_tag, pt.px);
            autodiff.reset(CornerResidual::Create(pt.X_tag, pt.px));
          }
          const auto blocks = pt.blocks(facet);
          const std::vector<int> sizes = facet ? std::vector<int>{4, 3, 4, 3, 4, 5, 3, 1}
                                               : std::vector<int>{4, 3, 4, 3, 4, 5};
          std::vector<const ceres::Manifold*> manifolds = {&rot, nullptr, &rot, nullptr, nullptr, nullptr};
          if (facet) {
            manifolds.push_back(&sphere);
            manifolds.push_back(nullptr);
          }
          std::vector<std::vector<double>> ja(sizes.size()), jb(sizes.size());
          std::vector<double*> pa, pbv;
          for (size_t i = 0; i < sizes.size(); ++i) {
            ja[i].resize(2 * sizes[i]);
            jb[i].resize(2 * sizes[i]);
            pa.push_back(ja[i].data());
            pbv.push_back(jb[i].data());
          }
          const std::string where = "facet " + std::to_string(facet) + " strength " + std::to_string(strength) +
                                    " depth " + std::to_string(depth) + " trial " + std::to_string(trial);
          double ra[2], rb[2];
          ASSERT_TRUE(analytic->Evaluate(blocks.data(), ra, pa.data()));
          ASSERT_TRUE(autodiff->Evaluate(blocks.data(), rb, pbv.data()));
          ASSERT_TRUE(std::isfinite(ra[0]) && std::isfinite(ra[1])) << where;
          const double rscale = 1.0 + std::abs(ra[0]) + std::abs(ra[1]);
          EXPECT_NEAR(ra[0], rb[0], 1e-12 * rscale) << where;
          EXPECT_NEAR(ra[1], rb[1], 1e-12 * rscale) << where;
          for (size_t i = 0; i < sizes.size(); ++i)
            for (int k = 0; k < 2 * sizes[i]; ++k) {
              ASSERT_TRUE(std::isfinite(ja[i][k])) << where;
              EXPECT_NEAR(ja[i][k], jb[i][k], 1e-9 * (1.0 + std::abs(jb[i][k])))
                  << where << " block " << i << " entry " << k;
            }
          if (depth <= 0) continue;

          for (size_t i = 0; i < sizes.size(); ++i) {
            const Eigen::Map<const Eigen::Matrix<double, 2, Eigen::Dynamic, Eigen::RowMajor>> J_amb(ja[i].data(), 2,
                                                                                                    sizes[i]);
            Eigen::MatrixXd J = J_amb;
            if (manifolds[i]) {
              Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> P(sizes[i],
                                                                                      manifolds[i]->TangentSize());
              manifolds[i]->PlusJacobian(blocks[i], P.data());
              J = J_amb * P;
            }
            const Eigen::MatrixXd N =
                tangent_differences(*analytic, blocks, static_cast<int>(i), sizes[i], manifolds[i]);
            const double scale = 1.0 + J.cwiseAbs().maxCoeff();
            EXPECT_LT((J - N).cwiseAbs().maxCoeff(), 1e-6 * scale)
                << where << " block " << i << "\nanalytic\n" << J << "\ndifferences\n" << N;
          }
          ++differenced;
          if (depth != 2.0 || strength != 0.0) continue;
          ceres::NumericDiffOptions nd;
          ceres::GradientChecker checker(analytic.get(), &manifolds, nd);
          ceres::GradientChecker::ProbeResults results;
          EXPECT_TRUE(checker.Probe(blocks.data(), 1e-6, &results)) << where << "\n" << results.error_log;
          ++probed;
        }
  EXPECT_EQ(differenced, 2 * 3 * 2 * 10);
  EXPECT_EQ(probed, 2 * 10);
}

TEST(BundleCosts, RotationManifoldIsLeftMultiplicative) {
  bundle_detail::LeftRotationManifold m;
  std::mt19937_64 rng(41);
  for (int i = 0; i < 20; ++i) {
    const Mat3 R = so3_exp(gauss3(rng, 1.0));
    const Vec3 omega = gauss3(rng, 0.3);
    const auto q = quat(R);
    double out[4], back[3];
    m.Plus(q.data(), omega.data(), out);
    const Mat3 Rp = Eigen::Quaterniond(out[3], out[0], out[1], out[2]).toRotationMatrix();
    EXPECT_LT((Rp - so3_exp(omega) * R).norm(), 1e-14);
    m.Minus(out, q.data(), back);
    EXPECT_LT((Vec3(back[0], back[1], back[2]) - omega).norm(), 1e-13);
  }
}

}  // namespace
}  // namespace lfsim::calib
