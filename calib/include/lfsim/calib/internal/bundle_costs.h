// Cost functors and manifolds of bundle_adjust (lfsim/calib/bundle.h).
//
// Internal interface of lfsim_calib: for calib/src/bundle.cpp and the tests
// that hold these costs to core's camera model and to numeric derivatives
// (tests/calib/bundle_costs_test.cpp). Not part of the library's public API:
// it may change with the solver, and it needs the Ceres headers, which
// lfsim_calib links privately (a target that includes it links Ceres itself).
//
// Parameter blocks of one corner observation, in this order:
//   q_world_cam (4, Eigen order x y z w)   c (3, camera centre in the world)
//   q_world_tag (4)                        o (3, tag origin in the world)
//   intrinsics (4: fx fy cx cy)            distortion (5: k1 k2 p1 p2 k3)
//   [facet only] n (3, unit)               d (1)
//
// Residual (pixels, unweighted: every corner has the same noise):
//   X  = R_world_tag * X_tag + o                      X_tag = tag_corners(size)[corner]
//   X' = M_f X = X - 2 (n.X - d) n                    (facet observations only)
//   p  = R_world_cam^T (X' - c)
//   r  = project(K, dist, p) - px                     cv::projectPoints, no validity checks
// Points behind the camera: p.z is clamped to kMinDepth, so the residual is
// large but finite and its derivative with respect to depth is zero there
// (the same in both the analytic and the automatic version).
//
// Rotation blocks use LeftRotationManifold: Plus(q, omega) = Exp(omega) q, so
// the tangent is the world-frame rotation vector omega of docs/design.md
// (R_true = Exp(omega) R_est) and the covariance needs no conversion.
#pragma once

#include <memory>

#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <ceres/autodiff_cost_function.h>
#include <ceres/manifold.h>
#include <ceres/sized_cost_function.h>

#include "lfsim/core/camera.h"

namespace lfsim::calib::bundle_detail {

// Depth clamp (metres, camera frame) for points at or behind the camera.
constexpr double kMinDepth = 1e-6;

inline Mat3 skew(const Vec3& v) {
  Mat3 m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

// d(Exp(omega) q)/d omega at omega = 0, 4x3, rows in storage order (x y z w):
// Exp(omega) ~ (omega / 2, 1), and (omega/2, 0) * (qv, qw) =
// (qw omega/2 + omega/2 x qv, -omega . qv / 2).
inline Eigen::Matrix<double, 4, 3> rotation_plus_jacobian(const double* q) {
  const Vec3 qv(q[0], q[1], q[2]);
  Eigen::Matrix<double, 4, 3> j;
  j.topRows<3>() = 0.5 * (q[3] * Mat3::Identity() - skew(qv));
  j.row(3) = -0.5 * qv.transpose();
  return j;
}

class LeftRotationManifold final : public ceres::Manifold {
 public:
  int AmbientSize() const override { return 4; }
  int TangentSize() const override { return 3; }

  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override {
    const Eigen::Map<const Eigen::Quaterniond> q(x);
    const Vec3 omega(delta[0], delta[1], delta[2]);
    const double angle = omega.norm();
    // sin(angle/2)/angle, with its series below the point where it loses digits.
    const double sinc_half = angle < 1e-4 ? 0.5 - angle * angle / 48.0 : std::sin(0.5 * angle) / angle;
    const Eigen::Quaterniond dq(std::cos(0.5 * angle), sinc_half * omega.x(), sinc_half * omega.y(),
                                sinc_half * omega.z());
    Eigen::Map<Eigen::Quaterniond> out(x_plus_delta);
    out = (dq * q).normalized();
    return true;
  }
  bool PlusJacobian(const double* x, double* jacobian) const override {
    Eigen::Map<Eigen::Matrix<double, 4, 3, Eigen::RowMajor>> out(jacobian);
    out = rotation_plus_jacobian(x);
    return true;
  }
  bool Minus(const double* y, const double* x, double* y_minus_x) const override {
    const Eigen::Map<const Eigen::Quaterniond> qy(y), qx(x);
    Eigen::Quaterniond r = qy * qx.conjugate();
    if (r.w() < 0) r.coeffs() = -r.coeffs();
    const Vec3 v = r.vec();
    const double s = v.norm();
    // omega = 2 atan2(|v|, w) v / |v|; near zero 2 v / w.
    const Vec3 omega = s < 1e-12 ? Vec3(2.0 * v / r.w()) : Vec3(2.0 * std::atan2(s, r.w()) / s * v);
    Eigen::Map<Vec3> out(y_minus_x);
    out = omega;
    return true;
  }
  // The pseudo-inverse of PlusJacobian: its columns are orthogonal, each of
  // length 1/2, so J^+ = 4 J^T.
  bool MinusJacobian(const double* x, double* jacobian) const override {
    Eigen::Map<Eigen::Matrix<double, 3, 4, Eigen::RowMajor>> out(jacobian);
    out = 4.0 * rotation_plus_jacobian(x).transpose();
    return true;
  }
};

// ---------------------------------------------------------------------------
// Templated prediction (automatic differentiation, and residuals in double)
// ---------------------------------------------------------------------------
template <typename T>
void project_t(const T* intr, const T* dist, const Eigen::Matrix<T, 3, 1>& p, T* q) {
  T z = p.z();
  if (z < T(kMinDepth)) z = T(kMinDepth);
  const T x = p.x() / z, y = p.y() / z;
  const T x2 = x * x, y2 = y * y, xy2 = T(2) * x * y;
  const T s = x2 + y2;
  const T radial = T(1) + s * (dist[0] + s * (dist[1] + s * dist[4]));
  const T xd = x * radial + dist[2] * xy2 + dist[3] * (s + T(2) * x2);
  const T yd = y * radial + dist[2] * (s + T(2) * y2) + dist[3] * xy2;
  q[0] = intr[0] * xd + intr[2];
  q[1] = intr[1] * yd + intr[3];
}

// Predicted pixel of tag corner X_tag; n, d null for a direct view.
template <typename T>
void predict_t(const T* q_cam, const T* c, const T* q_tag, const T* o, const T* intr, const T* dist,
               const T* n, const T* d, const Vec3& X_tag, T* q) {
  using V3 = Eigen::Matrix<T, 3, 1>;
  const Eigen::Quaternion<T> qc = Eigen::Map<const Eigen::Quaternion<T>>(q_cam).normalized();
  const Eigen::Quaternion<T> qt = Eigen::Map<const Eigen::Quaternion<T>>(q_tag).normalized();
  V3 X = qt * X_tag.cast<T>() + Eigen::Map<const V3>(o);
  if (n) {
    const Eigen::Map<const V3> nv(n);
    X -= T(2) * (nv.dot(X) - d[0]) * nv;
  }
  const V3 p = qc.conjugate() * (X - Eigen::Map<const V3>(c));
  project_t(intr, dist, p, q);
}

// A cost whose residuals (and Jacobians) are those of `inner` times `weight`:
// the observation's square-root information for a per-corner sigma.
class WeightedCost final : public ceres::CostFunction {
 public:
  WeightedCost(ceres::CostFunction* inner, double weight) : inner_(inner), weight_(weight) {
    set_num_residuals(inner->num_residuals());
    *mutable_parameter_block_sizes() = inner->parameter_block_sizes();
  }
  bool Evaluate(double const* const* par, double* residuals, double** jac) const override {
    if (!inner_->Evaluate(par, residuals, jac)) return false;
    const int m = num_residuals();
    for (int i = 0; i < m; ++i) residuals[i] *= weight_;
    if (jac)
      for (std::size_t b = 0; b < parameter_block_sizes().size(); ++b)
        if (jac[b])
          for (int k = 0; k < m * parameter_block_sizes()[b]; ++k) jac[b][k] *= weight_;
    return true;
  }

 private:
  std::unique_ptr<ceres::CostFunction> inner_;
  double weight_;
};

// The four corner costs of one detection (same parameter blocks) as one
// cost of 8 residuals, whitened by the detection's square-root information S
// (residuals S r, Jacobians S J): correlated corner errors.
class WhitenedGroupCost final : public ceres::CostFunction {
 public:
  WhitenedGroupCost(std::array<ceres::CostFunction*, 4> inner, const Eigen::Matrix<double, 8, 8>& S) : S_(S) {
    for (int k = 0; k < 4; ++k) inner_[k].reset(inner[k]);
    set_num_residuals(8);
    *mutable_parameter_block_sizes() = inner[0]->parameter_block_sizes();
  }
  bool Evaluate(double const* const* par, double* residuals, double** jac) const override {
    // Corner costs have at most 8 blocks of at most 5 parameters: fixed
    // buffers, no allocation per evaluation.
    constexpr std::size_t kMaxBlocks = 8, kMaxSize = 5;
    const std::vector<int32_t>& sizes = parameter_block_sizes();
    const std::size_t nb = sizes.size();
    if (nb > kMaxBlocks) return false;
    Eigen::Matrix<double, 8, 1> r;
    std::array<std::array<double, 8 * kMaxSize>, kMaxBlocks> J;  // 8 x size, row-major, per block
    std::array<double*, kMaxBlocks> part_ptr{};
    for (int k = 0; k < 4; ++k) {
      if (jac)
        for (std::size_t b = 0; b < nb; ++b)
          part_ptr[b] = jac[b] ? J[b].data() + 2 * k * static_cast<std::size_t>(sizes[b]) : nullptr;
      if (!inner_[k]->Evaluate(par, r.data() + 2 * k, jac ? part_ptr.data() : nullptr)) return false;
    }
    Eigen::Map<Eigen::Matrix<double, 8, 1>> out(residuals);
    out = S_ * r;
    if (jac)
      for (std::size_t b = 0; b < nb; ++b)
        if (jac[b]) {
          using RowMajor = Eigen::Matrix<double, 8, Eigen::Dynamic, Eigen::RowMajor, 8, kMaxSize>;
          const Eigen::Map<const RowMajor> in(J[b].data(), 8, sizes[b]);
          Eigen::Map<RowMajor>(jac[b], 8, sizes[b]) = S_ * in;
        }
    return true;
  }

 private:
  std::array<std::unique_ptr<ceres::CostFunction>, 4> inner_;
  Eigen::Matrix<double, 8, 8> S_;
};

struct CornerResidual {
  CornerResidual(const Vec3& X_tag, const Vec2& px) : X_tag_(X_tag), px_(px) {}
  template <typename T>
  bool operator()(const T* q_cam, const T* c, const T* q_tag, const T* o, const T* intr, const T* dist,
                  T* r) const {
    predict_t<T>(q_cam, c, q_tag, o, intr, dist, nullptr, nullptr, X_tag_, r);
    r[0] -= T(px_.x());
    r[1] -= T(px_.y());
    return true;
  }
  static ceres::CostFunction* Create(const Vec3& X_tag, const Vec2& px) {
    return new ceres::AutoDiffCostFunction<CornerResidual, 2, 4, 3, 4, 3, 4, 5>(
        new CornerResidual(X_tag, px));
  }
  const Vec3 X_tag_;
  const Vec2 px_;
};

struct FacetCornerResidual {
  FacetCornerResidual(const Vec3& X_tag, const Vec2& px) : X_tag_(X_tag), px_(px) {}
  template <typename T>
  bool operator()(const T* q_cam, const T* c, const T* q_tag, const T* o, const T* intr, const T* dist,
                  const T* n, const T* d, T* r) const {
    predict_t<T>(q_cam, c, q_tag, o, intr, dist, n, d, X_tag_, r);
    r[0] -= T(px_.x());
    r[1] -= T(px_.y());
    return true;
  }
  static ceres::CostFunction* Create(const Vec3& X_tag, const Vec2& px) {
    return new ceres::AutoDiffCostFunction<FacetCornerResidual, 2, 4, 3, 4, 3, 4, 5, 3, 1>(
        new FacetCornerResidual(X_tag, px));
  }
  const Vec3 X_tag_;
  const Vec2 px_;
};

// ---------------------------------------------------------------------------
// Analytic version: CameraModel::project Jacobians chained by hand.
//   dp/domega_cam = R_wc^T [X' - c]x   (p = R^T Exp(-omega) (X' - c))
//   dp/dc = -R_wc^T,  dp/dX' = R_wc^T
//   dX'/dX = I - 2 n n^T,  dX'/dn = -2 ((n.X - d) I + n X^T),  dX'/dd = 2 n
//   dX/domega_tag = -[R_wt X_tag]x,  dX/do = I
// A quaternion block's ambient Jacobian is J_tangent * 4 P^T with P the
// manifold's PlusJacobian (P^T P = I/4, P^T q = 0): exact for the
// normalised-quaternion function, whose derivative along q vanishes.
// ---------------------------------------------------------------------------

// Projection with Jacobians that never rejects: CameraModel::project when it
// accepts the point, otherwise the same formulas through distort() (beyond the
// valid radius, where cv::projectPoints folds back).
inline Vec2 project_jacobians(const CameraModel& cam, const Vec3& p, Eigen::Matrix<double, 2, 3>* dq_dp,
                              Eigen::Matrix<double, 2, 9>* dq_di) {
  if (const auto q = cam.project(p, dq_dp, dq_di)) return *q;
  const double inv_z = 1.0 / p.z();
  const double x = p.x() * inv_z, y = p.y() * inv_z;
  Mat2 dd_dxy;
  const Vec2 dn = cam.distort(Vec2(x, y), &dd_dxy);
  Eigen::Matrix<double, 2, 3> dxy_dp;
  dxy_dp << inv_z, 0.0, -x * inv_z, 0.0, inv_z, -y * inv_z;
  *dq_dp = Eigen::Vector2d(cam.fx, cam.fy).asDiagonal() * (dd_dxy * dxy_dp);
  const double s = x * x + y * y, s2 = s * s, s3 = s2 * s, xy2 = 2.0 * x * y;
  auto& J = *dq_di;
  J.setZero();
  J(0, 0) = dn.x();
  J(1, 1) = dn.y();
  J(0, 2) = 1.0;
  J(1, 3) = 1.0;
  J(0, 4) = cam.fx * x * s;
  J(1, 4) = cam.fy * y * s;
  J(0, 5) = cam.fx * x * s2;
  J(1, 5) = cam.fy * y * s2;
  J(0, 6) = cam.fx * xy2;
  J(1, 6) = cam.fy * (s + 2.0 * y * y);
  J(0, 7) = cam.fx * (s + 2.0 * x * x);
  J(1, 7) = cam.fy * xy2;
  J(0, 8) = cam.fx * x * s3;
  J(1, 8) = cam.fy * y * s3;
  return Vec2(cam.fx * dn.x() + cam.cx, cam.fy * dn.y() + cam.cy);
}

// Writes a 2xN Jacobian into Ceres's row-major block.
template <int N>
void put(double* dst, const Eigen::Matrix<double, 2, N>& m) {
  Eigen::Map<Eigen::Matrix<double, 2, N, N == 1 ? Eigen::ColMajor : Eigen::RowMajor>> out(dst);
  out = m;
}

template <bool kFacet>
using CornerCostBase = std::conditional_t<kFacet, ceres::SizedCostFunction<2, 4, 3, 4, 3, 4, 5, 3, 1>,
                                          ceres::SizedCostFunction<2, 4, 3, 4, 3, 4, 5>>;

template <bool kFacet>
class AnalyticCornerCost final : public CornerCostBase<kFacet> {
 public:
  AnalyticCornerCost(const Vec3& X_tag, const Vec2& px) : X_tag_(X_tag), px_(px) {}

  bool Evaluate(double const* const* par, double* residuals, double** jac) const override {
    const Eigen::Quaterniond qc = Eigen::Map<const Eigen::Quaterniond>(par[0]).normalized();
    const Eigen::Quaterniond qt = Eigen::Map<const Eigen::Quaterniond>(par[2]).normalized();
    const Mat3 Rc = qc.toRotationMatrix();
    const Vec3 c = Eigen::Map<const Vec3>(par[1]), o = Eigen::Map<const Vec3>(par[3]);
    CameraModel cam;
    cam.fx = par[4][0];
    cam.fy = par[4][1];
    cam.cx = par[4][2];
    cam.cy = par[4][3];
    for (int i = 0; i < 5; ++i) cam.dist[i] = par[5][i];

    const Vec3 a = qt * X_tag_;
    const Vec3 X = a + o;
    Vec3 Xp = X;
    Vec3 n = Vec3::Zero();
    double dist_plane = 0;
    if constexpr (kFacet) {
      n = Eigen::Map<const Vec3>(par[6]);
      dist_plane = n.dot(X) - par[7][0];
      Xp = X - 2.0 * dist_plane * n;
    }
    const Vec3 e = Xp - c;
    Vec3 p = Rc.transpose() * e;
    const bool clamped = p.z() < kMinDepth;
    if (clamped) p.z() = kMinDepth;
    Eigen::Matrix<double, 2, 3> dq_dp;
    Eigen::Matrix<double, 2, 9> dq_di;
    const Vec2 q = project_jacobians(cam, p, &dq_dp, &dq_di);
    residuals[0] = q.x() - px_.x();
    residuals[1] = q.y() - px_.y();
    if (!jac) return true;

    if (clamped) dq_dp.col(2).setZero();
    const Eigen::Matrix<double, 2, 3> dq_dXp = dq_dp * Rc.transpose();
    Eigen::Matrix<double, 2, 3> dq_dX = dq_dXp;
    if constexpr (kFacet) dq_dX = dq_dXp * (Mat3::Identity() - 2.0 * n * n.transpose());
    if (jac[0]) put<4>(jac[0], (dq_dXp * skew(e)) * (4.0 * rotation_plus_jacobian(par[0]).transpose()));
    if (jac[1]) put<3>(jac[1], -dq_dXp);
    if (jac[2]) put<4>(jac[2], (-dq_dX * skew(a)) * (4.0 * rotation_plus_jacobian(par[2]).transpose()));
    if (jac[3]) put<3>(jac[3], dq_dX);
    if (jac[4]) put<4>(jac[4], dq_di.leftCols<4>());
    if (jac[5]) put<5>(jac[5], dq_di.rightCols<5>());
    if constexpr (kFacet) {
      if (jac[6]) put<3>(jac[6], dq_dXp * (-2.0 * (dist_plane * Mat3::Identity() + n * X.transpose())));
      if (jac[7]) put<1>(jac[7], dq_dXp * (2.0 * n));
    }
    return true;
  }

 private:
  const Vec3 X_tag_;
  const Vec2 px_;
};

}  // namespace lfsim::calib::bundle_detail
