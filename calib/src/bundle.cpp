// Bundle adjustment (calib/include/lfsim/calib/bundle.h); cost functors and the
// rotation manifold in bundle_costs.h.
//
// Steps:
//  1. Validate; count corners per view and per facet. A view with fewer than 4
//     corners, or an estimated facet with fewer than 4, is kInsufficient: its
//     block is left at the initial value and its observations are not used.
//  2. Centre: subtract the mean initial camera centre m from camera centres and
//     tag origins and move plane offsets to d - n.m.
//  3. Problem set-up (residual blocks, free and constant blocks), then solve
//     (Levenberg-Marquardt, Schur complement on the view/tag structure).
//  4. Covariance of the free blocks (ceres::Covariance) scaled by the posterior
//     variance sigma^2 = sum r^2 / (m - p) of the unrobustified residuals.
//     Rank deficiency is found on the Jacobi-scaled J^T J of the free blocks:
//     a block that carries weight in a null vector is kIllConditioned.
//  5. Restore the offset (plane covariances transform with d = d' + n.m).
#include "lfsim/calib/bundle.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <memory>
#include <numeric>
#include <sstream>

#include <Eigen/Eigenvalues>
#include <ceres/ceres.h>
#include <ceres/covariance.h>
#include <ceres/sphere_manifold.h>

#include "lfsim/calib/internal/bundle_costs.h"
#include "lfsim/core/apriltag.h"
#include "lfsim/core/error.h"

namespace lfsim::calib {

namespace {

using bundle_detail::AnalyticCornerCost;
using bundle_detail::CornerResidual;
using bundle_detail::FacetCornerResidual;
using bundle_detail::WhitenedGroupCost;
using bundle_detail::LeftRotationManifold;
using bundle_detail::WeightedCost;

constexpr int kMinCorners = 4;
// Above this many free tangent parameters the dense rank check and
// DENSE_SVD covariance are too slow; SPARSE_QR is used (and fails as a whole
// on rank deficiency).
constexpr int kMaxDenseParameters = 1500;
constexpr int kSmallDenseParameters = 300;
// Relative eigenvalue of the Jacobi-scaled J^T J below which a direction is
// treated as unobservable, and the share of such a direction a block must
// carry to be flagged.
constexpr double kNullEigenvalue = 1e-12;
constexpr double kNullShare = 1e-4;

bool finite_rigid(const Rigid3& T) { return T.matrix().allFinite(); }

// All parameter values, centred, in ONE buffer in a fixed order: per view
// (q_cam, c_cam), per tag (q_tag, o_tag), intr, dist, per facet (n_facet,
// d_facet). Ceres orders parameter blocks by their addresses in places
// (ceres::Covariance sorts them by pointer to lay out the Jacobian's columns;
// OrderedGroups keeps a std::set<double*> per elimination group), so blocks in
// separate allocations made the covariances depend on where the allocator put
// them. In one buffer, address order is this order on every run.
struct Parameters {
  static constexpr int kPose = 7;   // quaternion (Eigen order x y z w) + position
  static constexpr int kFacet = 4;  // unit normal + offset
  int nv = 0, nt = 0, nf = 0;
  std::vector<double> x;  // never resized once the problem points into it

  Parameters(int views, int tags, int facets)
      : nv(views), nt(tags), nf(facets), x(std::size_t(kPose) * (nv + nt) + 9 + std::size_t(kFacet) * nf, 0.0) {}
  int views() const { return nv; }
  int tags() const { return nt; }
  int facets() const { return nf; }
  double* q_cam(int v) { return x.data() + kPose * v; }
  double* c_cam(int v) { return q_cam(v) + 4; }
  double* q_tag(int t) { return x.data() + kPose * (nv + t); }
  double* o_tag(int t) { return q_tag(t) + 4; }
  double* intr() { return x.data() + kPose * (nv + nt); }
  double* dist() { return intr() + 4; }
  double* n_facet(int f) { return intr() + 9 + kFacet * f; }
  double* d_facet(int f) { return n_facet(f) + 3; }
  const double* q_cam(int v) const { return const_cast<Parameters*>(this)->q_cam(v); }
  const double* c_cam(int v) const { return const_cast<Parameters*>(this)->c_cam(v); }
  const double* q_tag(int t) const { return const_cast<Parameters*>(this)->q_tag(t); }
  const double* o_tag(int t) const { return const_cast<Parameters*>(this)->o_tag(t); }
  const double* intr() const { return const_cast<Parameters*>(this)->intr(); }
  const double* dist() const { return const_cast<Parameters*>(this)->dist(); }
  const double* n_facet(int f) const { return const_cast<Parameters*>(this)->n_facet(f); }
  const double* d_facet(int f) const { return const_cast<Parameters*>(this)->d_facet(f); }

  static void set_quat(const Mat3& R, double* q) {
    const Eigen::Quaterniond e = Eigen::Quaterniond(R).normalized();
    q[0] = e.x(), q[1] = e.y(), q[2] = e.z(), q[3] = e.w();
  }
  static Mat3 rot(const double* q) {
    return Eigen::Quaterniond(q[3], q[0], q[1], q[2]).normalized().toRotationMatrix();
  }
  static void set_vec(const Vec3& v, double* a) { a[0] = v.x(), a[1] = v.y(), a[2] = v.z(); }
  static Vec3 vec(const double* a) { return Vec3(a[0], a[1], a[2]); }
};

Rigid3 make_rigid(const double* q, const Vec3& t) {
  Rigid3 T = Rigid3::Identity();
  T.linear() = Parameters::rot(q);
  T.translation() = t;
  return T;
}

// A tag's known points: its tag_points, or its 4 corners.
int point_count(const BundleProblem& pb, int t) {
  return t < static_cast<int>(pb.tag_points.size()) && !pb.tag_points[t].empty()
             ? static_cast<int>(pb.tag_points[t].size())
             : 4;
}

std::vector<std::vector<Vec3>> tag_point_sets(const BundleProblem& pb) {
  std::vector<std::vector<Vec3>> out(pb.T_world_tag.size());
  for (std::size_t t = 0; t < out.size(); ++t) {
    if (t < pb.tag_points.size() && !pb.tag_points[t].empty()) {
      out[t] = pb.tag_points[t];
    } else {
      const std::array<Vec3, 4> c = tag_corners(pb.tag_size[t]);
      out[t].assign(c.begin(), c.end());
    }
  }
  return out;
}

void validate(const BundleProblem& pb, const BundleOptions& opt) {
  pb.camera.Check();
  const int nv = static_cast<int>(pb.T_world_cam.size());
  const int nt = static_cast<int>(pb.T_world_tag.size());
  const int nf = static_cast<int>(pb.facets.size());
  if (pb.tag_size.size() != pb.T_world_tag.size())
    throw InputError("bundle: " + std::to_string(pb.tag_size.size()) + " tag sizes for " +
                     std::to_string(nt) + " tags");
  if (!pb.tag_points.empty() && pb.tag_points.size() != pb.T_world_tag.size())
    throw InputError("bundle: " + std::to_string(pb.tag_points.size()) + " tag point sets for " +
                     std::to_string(nt) + " tags");
  for (std::size_t t = 0; t < pb.tag_points.size(); ++t)
    for (const Vec3& X : pb.tag_points[t])
      if (!X.allFinite()) throw InputError("bundle: tag " + std::to_string(t) + " has a non-finite point");
  for (int i = 0; i < nv; ++i)
    if (!finite_rigid(pb.T_world_cam[i]))
      throw InputError("bundle: view " + std::to_string(i) + " has a non-finite initial pose");
  for (int i = 0; i < nt; ++i) {
    if (!finite_rigid(pb.T_world_tag[i]))
      throw InputError("bundle: tag " + std::to_string(i) + " has a non-finite pose");
    if (!(std::isfinite(pb.tag_size[i]) && pb.tag_size[i] > 0))
      throw InputError("bundle: tag " + std::to_string(i) + " size must be positive");
  }
  for (int i = 0; i < nf; ++i) {
    const Plane& f = pb.facets[i];
    if (!(f.n.allFinite() && std::isfinite(f.d) && std::abs(f.n.norm() - 1.0) < 1e-6))
      throw InputError("bundle: facet " + std::to_string(i) + " needs a finite unit normal and offset");
  }
  if (opt.estimate_tags && opt.gauge_tag >= nt)
    throw InputError("bundle: gauge_tag " + std::to_string(opt.gauge_tag) + " but only " +
                     std::to_string(nt) + " tags");
  for (int t : opt.held_tags)
    if (t < 0 || t >= nt)
      throw InputError("bundle: held tag " + std::to_string(t) + " but only " + std::to_string(nt) + " tags");
  for (size_t k = 0; k < pb.observations.size(); ++k) {
    const BundleObservation& o = pb.observations[k];
    const std::string where = "bundle: observation " + std::to_string(k) + ": ";
    if (o.view < 0 || o.view >= nv) throw InputError(where + "view index out of range");
    if (o.tag < 0 || o.tag >= nt) throw InputError(where + "tag index out of range");
    if (o.facet < -1 || o.facet >= nf) throw InputError(where + "facet index out of range");
    const int n_points = point_count(pb, o.tag);
    if (o.corner < 0 || o.corner >= n_points)
      throw InputError(where + "corner must be 0.." + std::to_string(n_points - 1));
    if (!o.px.allFinite()) throw InputError(where + "non-finite pixel");
    if (!(std::isfinite(o.weight) && o.weight > 0)) throw InputError(where + "weight must be positive and finite");
    if (o.group < -1 || o.group >= static_cast<int>(pb.group_sqrt_info.size()))
      throw InputError(where + "group index out of range");
    if (o.group >= 0 && o.corner == 0) {
      bool ok = k + 3 < pb.observations.size();
      for (int c = 1; c < 4 && ok; ++c) {
        const BundleObservation& q = pb.observations[k + static_cast<std::size_t>(c)];
        ok = q.group == o.group && q.corner == c && q.view == o.view && q.tag == o.tag && q.facet == o.facet;
      }
      if (!ok) throw InputError(where + "a group must be corners 0..3 of one view, tag and facet, consecutive");
    } else if (o.group >= 0) {
      const bool ok = k > 0 && pb.observations[k - 1].group == o.group && pb.observations[k - 1].corner == o.corner - 1;
      if (!ok) throw InputError(where + "a group must be corners 0..3 of one view, tag and facet, consecutive");
    }
  }
  for (std::size_t g = 0; g < pb.group_sqrt_info.size(); ++g)
    if (!pb.group_sqrt_info[g].allFinite())
      throw InputError("bundle: group " + std::to_string(g) + ": square-root information must be finite");
}

}  // namespace

void BundleOptions::Check() const {
  if (loss != "none" && loss != "huber" && loss != "cauchy")
    throw InputError("bundle: loss must be \"none\", \"huber\" or \"cauchy\", got \"" + loss + "\"");
  if (!(std::isfinite(loss_scale_px) && loss_scale_px > 0))
    throw InputError("bundle: loss_scale_px must be positive and finite");
  if (estimate_tags && gauge_tag < 0 && held_tags.empty())
    throw InputError("bundle: estimate_tags needs a gauge_tag or held_tags (tags whose poses are held fixed), "
                     "otherwise the world frame is not determined");
  if (!(std::isfinite(fixed_sigma_px) && fixed_sigma_px >= 0))
    throw InputError("bundle: fixed_sigma_px must be >= 0 and finite");
  if (!estimate_intrinsics)
    for (bool e : estimate_distortion)
      if (e) throw InputError("bundle: estimate_distortion needs estimate_intrinsics");
  if (max_iterations < 0) throw InputError("bundle: max_iterations must be >= 0");
  if (threads < 1) throw InputError("bundle: threads must be >= 1");
}

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The result before solving: initial values, zero covariances, status ok.
BundleResult initial_result(const BundleProblem& pb) {
  const std::size_t nv = pb.T_world_cam.size(), nt = pb.T_world_tag.size(), nf = pb.facets.size();
  BundleResult res;
  res.camera = pb.camera;
  res.T_world_cam = pb.T_world_cam;
  res.T_world_tag = pb.T_world_tag;
  res.facets = pb.facets;
  res.view_covariance.assign(nv, Mat6::Zero());
  res.view_status.assign(nv, Status::kOk);
  res.view_rms_px.assign(nv, 0.0);
  res.tag_covariance.assign(nt, Mat6::Zero());
  res.tag_status.assign(nt, Status::kOk);
  res.facet_covariance.assign(nf, Eigen::Matrix4d::Zero());
  res.facet_status.assign(nf, Status::kOk);
  return res;
}

// The gauge tag and the tags of a partial map keep their poses.
bool held_tag(const BundleOptions& opt, int t) {
  return t == opt.gauge_tag || std::find(opt.held_tags.begin(), opt.held_tags.end(), t) != opt.held_tags.end();
}

// Step 1: which views and facets have enough corners, and the observations
// that enter the problem (in problem order).
struct Usage {
  std::vector<int> view_corners, facet_corners, tag_corners;
  std::vector<bool> view_used, facet_used;
  std::vector<int> observations;  // indices into BundleProblem::observations
  bool uses(const BundleObservation& o) const { return view_used[o.view] && (o.facet < 0 || facet_used[o.facet]); }
};

// Sets kInsufficient on the views, facets and estimated tags with fewer than
// kMinCorners corners.
Usage select_observations(const BundleProblem& pb, const BundleOptions& opt, BundleResult& res) {
  const int nv = static_cast<int>(pb.T_world_cam.size());
  const int nt = static_cast<int>(pb.T_world_tag.size());
  const int nf = static_cast<int>(pb.facets.size());
  Usage u;
  std::vector<int>& view_corners = u.view_corners;
  std::vector<int>& facet_corners = u.facet_corners;
  std::vector<int>& tag_corners_seen = u.tag_corners;
  view_corners.assign(nv, 0);
  facet_corners.assign(nf, 0);
  tag_corners_seen.assign(nt, 0);
  for (const BundleObservation& o : pb.observations) {
    ++view_corners[o.view];
    if (o.facet >= 0) ++facet_corners[o.facet];
  }
  u.view_used.assign(nv, true);
  u.facet_used.assign(nf, true);
  for (int v = 0; v < nv; ++v)
    if (opt.estimate_views && view_corners[v] < kMinCorners) {
      u.view_used[v] = false;
      res.view_status[v] = Status::kInsufficient;
    }
  for (int f = 0; f < nf; ++f)
    if (opt.estimate_facets && facet_corners[f] < kMinCorners) {
      u.facet_used[f] = false;
      res.facet_status[f] = Status::kInsufficient;
    }
  for (int k = 0; k < static_cast<int>(pb.observations.size()); ++k) {
    const BundleObservation& o = pb.observations[k];
    if (u.uses(o)) {
      u.observations.push_back(k);
      ++tag_corners_seen[o.tag];
    }
  }
  if (opt.estimate_tags)
    for (int t = 0; t < nt; ++t)
      if (!held_tag(opt, t) && tag_corners_seen[t] < kMinCorners) res.tag_status[t] = Status::kInsufficient;
  return u;
}

// Step 2: the parameters, centred on the mean initial camera centre.
Parameters centred_parameters(const BundleProblem& pb, Vec3* mean_out) {
  const int nv = static_cast<int>(pb.T_world_cam.size());
  Vec3 mean = Vec3::Zero();
  for (const Rigid3& T : pb.T_world_cam) mean += T.translation();
  if (nv > 0) mean /= nv;
  Parameters P(nv, static_cast<int>(pb.T_world_tag.size()), static_cast<int>(pb.facets.size()));
  for (int v = 0; v < P.views(); ++v) {
    Parameters::set_quat(pb.T_world_cam[v].linear(), P.q_cam(v));
    Parameters::set_vec(pb.T_world_cam[v].translation() - mean, P.c_cam(v));
  }
  for (int t = 0; t < P.tags(); ++t) {
    Parameters::set_quat(pb.T_world_tag[t].linear(), P.q_tag(t));
    Parameters::set_vec(pb.T_world_tag[t].translation() - mean, P.o_tag(t));
  }
  for (int f = 0; f < P.facets(); ++f) {
    const Vec3 n = pb.facets[f].n.normalized();
    Parameters::set_vec(n, P.n_facet(f));
    *P.d_facet(f) = pb.facets[f].d - n.dot(mean);
  }
  const double intr[4] = {pb.camera.fx, pb.camera.fy, pb.camera.cx, pb.camera.cy};
  std::copy(intr, intr + 4, P.intr());
  for (int i = 0; i < 5; ++i) P.dist()[i] = pb.camera.dist[i];
  *mean_out = mean;
  return P;
}

// Step 3: the Ceres problem over the parameters P, which it points into.
// The manifolds and the loss are declared before the problem, which does not
// own them, so they outlive it.
struct CeresProblem {
  struct Block {
    double* ptr;
    int tangent;
  };
  std::unique_ptr<ceres::LossFunction> loss;
  LeftRotationManifold rotation_manifold;
  ceres::SphereManifold<3> sphere_manifold;
  std::unique_ptr<ceres::SubsetManifold> dist_manifold;
  ceres::Problem problem;
  // Free blocks in a fixed order (views, tags, intrinsics, facets) and their
  // tangent sizes; everything else constant.
  std::vector<Block> free_blocks;
  std::vector<bool> view_free, tag_free, facet_free;
  bool intr_free = false, dist_free = false;
  int n_params = 0;

  static ceres::Problem::Options problem_options() {
    ceres::Problem::Options popt;
    popt.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    popt.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    return popt;
  }
  CeresProblem() : problem(problem_options()) {}
};

// The residual blocks, in the order of the used observations: a group of
// correlated corners is one 8-residual block at its corner 0.
void add_residual_blocks(const BundleProblem& pb, const BundleOptions& opt, const Usage& usage,
                         const std::vector<std::vector<Vec3>>& corners, Parameters& P, CeresProblem& cp) {
  if (opt.loss == "huber") cp.loss = std::make_unique<ceres::HuberLoss>(opt.loss_scale_px);
  if (opt.loss == "cauchy") cp.loss = std::make_unique<ceres::CauchyLoss>(opt.loss_scale_px);
  auto corner_cost = [&](const BundleObservation& o) -> ceres::CostFunction* {
    const Vec3& X = corners[o.tag][o.corner];
    if (o.facet < 0)
      return opt.analytic_derivatives ? new AnalyticCornerCost<false>(X, o.px) : CornerResidual::Create(X, o.px);
    return opt.analytic_derivatives ? new AnalyticCornerCost<true>(X, o.px) : FacetCornerResidual::Create(X, o.px);
  };
  for (int k : usage.observations) {
    const BundleObservation& o = pb.observations[k];
    if (o.group >= 0 && o.corner != 0) continue;  // added with its group's corner 0
    std::vector<double*> blocks = {P.q_cam(o.view), P.c_cam(o.view), P.q_tag(o.tag),
                                   P.o_tag(o.tag),  P.intr(),        P.dist()};
    if (o.facet >= 0) {
      blocks.push_back(P.n_facet(o.facet));
      blocks.push_back(P.d_facet(o.facet));
    }
    ceres::CostFunction* cost;
    if (o.group >= 0) {
      std::array<ceres::CostFunction*, 4> inner;
      for (int c = 0; c < 4; ++c) inner[c] = corner_cost(pb.observations[k + c]);
      cost = new WhitenedGroupCost(inner, pb.group_sqrt_info[o.group]);
    } else {
      cost = corner_cost(o);
      if (o.weight != 1.0) cost = new WeightedCost(cost, o.weight);
    }
    cp.problem.AddResidualBlock(cost, cp.loss.get(), blocks);
  }
}

// Which parameter blocks are free (with their manifolds) and which constant.
void set_free_blocks(const BundleOptions& opt, const BundleResult& res, Parameters& P, CeresProblem& cp) {
  const int nv = P.views(), nt = P.tags(), nf = P.facets();
  const auto set_free = [&](double* ptr, bool free, ceres::Manifold* manifold, int tangent) {
    if (!cp.problem.HasParameterBlock(ptr)) return false;
    if (!free) {
      cp.problem.SetParameterBlockConstant(ptr);
      return false;
    }
    if (manifold) cp.problem.SetManifold(ptr, manifold);
    cp.free_blocks.push_back({ptr, tangent});
    return true;
  };
  cp.view_free.assign(nv, false);
  cp.tag_free.assign(nt, false);
  cp.facet_free.assign(nf, false);
  for (int v = 0; v < nv; ++v) {
    cp.view_free[v] = set_free(P.q_cam(v), opt.estimate_views, &cp.rotation_manifold, 3);
    set_free(P.c_cam(v), opt.estimate_views, nullptr, 3);
  }
  for (int t = 0; t < nt; ++t) {
    const bool free = opt.estimate_tags && !held_tag(opt, t) && res.tag_status[t] == Status::kOk;
    cp.tag_free[t] = set_free(P.q_tag(t), free, &cp.rotation_manifold, 3);
    set_free(P.o_tag(t), free, nullptr, 3);
  }
  cp.intr_free = set_free(P.intr(), opt.estimate_intrinsics, nullptr, 4);
  std::vector<int> dist_fixed;
  for (int i = 0; i < 5; ++i)
    if (!opt.estimate_distortion[i]) dist_fixed.push_back(i);
  const int dist_tangent = 5 - static_cast<int>(dist_fixed.size());
  if (!dist_fixed.empty() && dist_tangent > 0)
    cp.dist_manifold = std::make_unique<ceres::SubsetManifold>(5, dist_fixed);
  cp.dist_free = set_free(P.dist(), opt.estimate_intrinsics && dist_tangent > 0, cp.dist_manifold.get(),
                          dist_tangent);
  for (int f = 0; f < nf; ++f) {
    cp.facet_free[f] = set_free(P.n_facet(f), opt.estimate_facets, &cp.sphere_manifold, 2);
    set_free(P.d_facet(f), opt.estimate_facets, nullptr, 1);
  }
  for (const CeresProblem::Block& b : cp.free_blocks) cp.n_params += b.tangent;
}

// Step 3, solve: Levenberg-Marquardt, Schur complement on the view/tag structure.
ceres::Solver::Summary solve(const BundleOptions& opt, CeresProblem& cp) {
  ceres::Solver::Options sopt;
  sopt.minimizer_type = ceres::TRUST_REGION;
  sopt.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  sopt.linear_solver_type =
      ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE) ? ceres::SPARSE_SCHUR
                                                                            : ceres::DENSE_SCHUR;
  if (cp.n_params <= 200) sopt.linear_solver_type = ceres::DENSE_QR;
  sopt.max_num_iterations = opt.max_iterations;
  sopt.function_tolerance = 1e-16;
  sopt.gradient_tolerance = 1e-16;
  sopt.parameter_tolerance = 1e-14;
  // One thread for the minimiser: Ceres sums cost and gradient over threads
  // in scheduling order, which changes the last bits of every iterate (measured:
  // 1 and 2 threads differ in ~1e-16 relative). The covariance runs on one
  // thread too (covariances()).
  sopt.num_threads = 1;
  sopt.logging_type = ceres::SILENT;
  sopt.minimizer_progress_to_stdout = false;
  ceres::Solver::Summary summary;
  if (cp.n_params > 0) ceres::Solve(sopt, &cp.problem, &summary);
  return summary;
}

// Residuals without the robust loss (centred frame, the solver's numbers):
// per-view RMS over all observations, the RMS and the posterior sigma of a
// weight-1 residual over the used ones.
void fit_statistics(const BundleProblem& pb, const Usage& usage, const std::vector<std::vector<Vec3>>& corners,
                    const Parameters& P, int dof, BundleResult& res) {
  const int nv = static_cast<int>(pb.T_world_cam.size());
  std::vector<double> view_sq(nv, 0.0);
  std::vector<int> view_n(nv, 0);
  double sum_sq_used = 0, sum_wsq_used = 0;
  Eigen::Matrix<double, 8, 1> group_r;  // a group's raw residuals, whitened at its corner 3
  for (int k = 0; k < static_cast<int>(pb.observations.size()); ++k) {
    const BundleObservation& o = pb.observations[k];
    double q[2];
    const double* n = o.facet >= 0 ? P.n_facet(o.facet) : nullptr;
    const double* d = o.facet >= 0 ? P.d_facet(o.facet) : nullptr;
    bundle_detail::predict_t<double>(P.q_cam(o.view), P.c_cam(o.view), P.q_tag(o.tag), P.o_tag(o.tag), P.intr(),
                                     P.dist(), n, d, corners[o.tag][o.corner], q);
    const double sq = (q[0] - o.px.x()) * (q[0] - o.px.x()) + (q[1] - o.px.y()) * (q[1] - o.px.y());
    view_sq[o.view] += sq;
    ++view_n[o.view];
    const bool used = usage.uses(o);
    if (used) sum_sq_used += sq;
    if (used && o.group < 0) sum_wsq_used += o.weight * o.weight * sq;
    if (o.group >= 0) {
      group_r(2 * o.corner) = q[0] - o.px.x();
      group_r(2 * o.corner + 1) = q[1] - o.px.y();
      if (used && o.corner == 3) sum_wsq_used += (pb.group_sqrt_info[o.group] * group_r).squaredNorm();
    }
  }
  for (int v = 0; v < nv; ++v) res.view_rms_px[v] = view_n[v] ? std::sqrt(view_sq[v] / view_n[v]) : 0.0;
  res.rms_px = std::sqrt(sum_sq_used / usage.observations.size());
  res.sigma_px = dof > 0 ? std::sqrt(sum_wsq_used / dof) : 0.0;
}

// Step 4, rank check on the Jacobi-scaled normal matrix of the free blocks:
// per free block, whether it carries weight in a null vector (or has a
// parameter no residual depends on).
std::vector<bool> null_blocks(CeresProblem& cp) {
  const int n_params = cp.n_params;
  const std::vector<CeresProblem::Block>& free_blocks = cp.free_blocks;
  std::vector<bool> block_null(free_blocks.size(), false);
  ceres::Problem::EvaluateOptions eopt;
  for (const CeresProblem::Block& b : free_blocks) eopt.parameter_blocks.push_back(b.ptr);
  eopt.apply_loss_function = true;
  eopt.num_threads = 1;
  ceres::CRSMatrix J;
  double cost = 0;
  cp.problem.Evaluate(eopt, &cost, nullptr, nullptr, &J);
  Eigen::MatrixXd JtJ = Eigen::MatrixXd::Zero(n_params, n_params);
  for (int r = 0; r < J.num_rows; ++r)
    for (int a = J.rows[r]; a < J.rows[r + 1]; ++a)
      for (int b = J.rows[r]; b < J.rows[r + 1]; ++b) JtJ(J.cols[a], J.cols[b]) += J.values[a] * J.values[b];
  Eigen::VectorXd scale(n_params);
  for (int i = 0; i < n_params; ++i) scale[i] = JtJ(i, i) > 0 ? 1.0 / std::sqrt(JtJ(i, i)) : 0.0;
  const Eigen::MatrixXd A = scale.asDiagonal() * JtJ * scale.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(A);
  const double lmax = eig.eigenvalues().maxCoeff();
  std::vector<int> offset(free_blocks.size() + 1, 0);
  for (size_t b = 0; b < free_blocks.size(); ++b) offset[b + 1] = offset[b] + free_blocks[b].tangent;
  for (size_t b = 0; b < free_blocks.size(); ++b)
    for (int i = offset[b]; i < offset[b + 1]; ++i)
      if (scale[i] == 0) block_null[b] = true;  // a parameter no residual depends on
  for (int k = 0; k < n_params; ++k) {
    if (eig.eigenvalues()[k] > kNullEigenvalue * lmax) continue;
    for (size_t b = 0; b < free_blocks.size(); ++b)
      if (eig.eigenvectors().col(k).segment(offset[b], free_blocks[b].tangent).squaredNorm() > kNullShare)
        block_null[b] = true;
  }
  return block_null;
}

// The intrinsics' parameter blocks that are free: fx, fy, cx, cy and the distortion.
std::vector<const double*> intrinsics_blocks(const CeresProblem& cp, const Parameters& P) {
  std::vector<const double*> blocks;
  if (cp.intr_free) blocks.push_back(P.intr());
  if (cp.dist_free) blocks.push_back(P.dist());
  return blocks;
}

// Step 4, the covariances read out and scaled by the posterior variance
// (plane covariances transformed back to the uncentred d = d' + n.m).
// Returns false (with a message) when the intrinsics are not determined.
bool read_covariances(const ceres::Covariance& covariance, const CeresProblem& cp, const Parameters& P,
                      const std::vector<bool>& block_null, const Vec3& mean, double fixed_sigma_px,
                      BundleResult& res, std::string* message) {
  const int nv = P.views(), nt = P.tags(), nf = P.facets();
  const auto is_null = [&](const double* ptr) {
    for (size_t b = 0; b < cp.free_blocks.size(); ++b)
      if (cp.free_blocks[b].ptr == ptr) return static_cast<bool>(block_null[b]);
    return false;
  };
  const double sigma = fixed_sigma_px > 0 ? fixed_sigma_px : res.sigma_px;
  const double var = sigma * sigma;
  for (int v = 0; v < nv; ++v) {
    if (!cp.view_free[v]) continue;
    Mat6 C;
    covariance.GetCovarianceMatrixInTangentSpace({P.q_cam(v), P.c_cam(v)}, C.data());
    C *= var;
    if (is_null(P.q_cam(v)) || is_null(P.c_cam(v)) || !C.allFinite())
      res.view_status[v] = Status::kIllConditioned;
    else
      res.view_covariance[v] = C;
  }
  for (int t = 0; t < nt; ++t) {
    if (!cp.tag_free[t]) continue;
    Mat6 C;
    covariance.GetCovarianceMatrixInTangentSpace({P.q_tag(t), P.o_tag(t)}, C.data());
    C *= var;
    if (is_null(P.q_tag(t)) || is_null(P.o_tag(t)) || !C.allFinite())
      res.tag_status[t] = Status::kIllConditioned;
    else
      res.tag_covariance[t] = C;
  }
  for (int f = 0; f < nf; ++f) {
    if (!cp.facet_free[f]) continue;
    Eigen::Matrix4d C;
    covariance.GetCovarianceMatrix({P.n_facet(f), P.d_facet(f)}, C.data());
    // d = d' + n.m: [n; d] = A [n; d'] with A = [I 0; m^T 1].
    Eigen::Matrix4d A = Eigen::Matrix4d::Identity();
    A.block<1, 3>(3, 0) = mean.transpose();
    C = var * A * C * A.transpose();
    if (is_null(P.n_facet(f)) || is_null(P.d_facet(f)) || !C.allFinite())
      res.facet_status[f] = Status::kIllConditioned;
    else
      res.facet_covariance[f] = C;
  }
  const std::vector<const double*> intr_blocks = intrinsics_blocks(cp, P);
  if (intr_blocks.empty()) return true;
  // Ambient covariance: 4 + 5 with zeros for the subset-fixed coefficients.
  Eigen::MatrixXd C(9, 9);
  C.setZero();
  int size = 0;
  for (const double* b : intr_blocks) size += b == P.intr() ? 4 : 5;
  Eigen::MatrixXd Cs(size, size);
  covariance.GetCovarianceMatrix(intr_blocks, Cs.data());
  if (cp.intr_free && cp.dist_free)
    C = Cs;
  else if (cp.intr_free)
    C.topLeftCorner<4, 4>() = Cs;
  else
    C.bottomRightCorner<5, 5>() = Cs;
  C *= var;
  bool null = false;
  for (const double* b : intr_blocks) null = null || is_null(b);
  if (null || !C.allFinite()) {
    *message = "intrinsics are not determined by the observations";
    return false;
  }
  res.camera_covariance = C;
  return true;
}

// Step 4: covariances of the free blocks, scaled by the posterior variance
// (or by fixed_sigma_px^2).
// Returns the message of a failure (every estimated block is then
// kIllConditioned with a zero covariance), empty on success.
std::string covariances(CeresProblem& cp, const Parameters& P, const Vec3& mean, int dof, double fixed_sigma_px,
                        BundleResult& res) {
  bool cov_ok = true;
  std::string cov_message;
  // (Exact data give sigma = 0 and zero covariances, which is honest.) A
  // fixed sigma needs no residual degree of freedom.
  if (dof <= 0 && !(fixed_sigma_px > 0)) {
    cov_ok = false;
    cov_message = "fewer residuals than free parameters";
  }
  const bool dense = cp.n_params <= kMaxDenseParameters;
  const std::vector<bool> block_null =
      cov_ok && dense ? null_blocks(cp) : std::vector<bool>(cp.free_blocks.size(), false);
  bool any_null = false;
  for (bool b : block_null) any_null = any_null || b;
  // DENSE_SVD (a pseudo-inverse) when there is a null space to step around
  // or the problem is small; otherwise SPARSE_QR, which is much faster
  // (100 views: 0.2 s instead of 4 s) and exact for a full-rank Jacobian.
  ceres::Covariance::Options copt;
  copt.algorithm_type =
      dense && (any_null || cp.n_params <= kSmallDenseParameters) ? ceres::DENSE_SVD : ceres::SPARSE_QR;
  copt.null_space_rank = -1;
  copt.min_reciprocal_condition_number = 1e-14;
  copt.apply_loss_function = true;
  // One thread: with two, the covariance differed in its last bits from
  // run to run under load (pipeline test ThreadCountDoesNotChange...).
  copt.num_threads = 1;
  ceres::Covariance covariance(copt);
  std::vector<std::pair<const double*, const double*>> pairs;
  const auto add_pairs = [&](std::vector<const double*> blocks) {
    for (size_t i = 0; i < blocks.size(); ++i)
      for (size_t j = i; j < blocks.size(); ++j) pairs.emplace_back(blocks[i], blocks[j]);
  };
  for (int v = 0; v < P.views(); ++v)
    if (cp.view_free[v]) add_pairs({P.q_cam(v), P.c_cam(v)});
  for (int t = 0; t < P.tags(); ++t)
    if (cp.tag_free[t]) add_pairs({P.q_tag(t), P.o_tag(t)});
  add_pairs(intrinsics_blocks(cp, P));
  for (int f = 0; f < P.facets(); ++f)
    if (cp.facet_free[f]) add_pairs({P.n_facet(f), P.d_facet(f)});
  if (cov_ok && !covariance.Compute(pairs, &cp.problem)) {
    cov_ok = false;
    cov_message = "ceres::Covariance failed (rank-deficient Jacobian)";
  }
  if (cov_ok) cov_ok = read_covariances(covariance, cp, P, block_null, mean, fixed_sigma_px, res, &cov_message);
  if (!cov_ok) {
    for (int v = 0; v < P.views(); ++v)
      if (cp.view_free[v]) res.view_status[v] = Status::kIllConditioned, res.view_covariance[v].setZero();
    for (int t = 0; t < P.tags(); ++t)
      if (cp.tag_free[t]) res.tag_status[t] = Status::kIllConditioned, res.tag_covariance[t].setZero();
    for (int f = 0; f < P.facets(); ++f)
      if (cp.facet_free[f]) res.facet_status[f] = Status::kIllConditioned, res.facet_covariance[f].setZero();
    res.camera_covariance.setZero();
  }
  res.covariance_known = cov_ok;
  return cov_message;
}

// Step 5: the estimated values, uncentred.
void restore(const CeresProblem& cp, const Parameters& P, const Vec3& mean, BundleResult& res) {
  for (int v = 0; v < P.views(); ++v)
    if (cp.view_free[v]) res.T_world_cam[v] = make_rigid(P.q_cam(v), Parameters::vec(P.c_cam(v)) + mean);
  for (int t = 0; t < P.tags(); ++t)
    if (cp.tag_free[t]) res.T_world_tag[t] = make_rigid(P.q_tag(t), Parameters::vec(P.o_tag(t)) + mean);
  for (int f = 0; f < P.facets(); ++f)
    if (cp.facet_free[f]) {
      const Vec3 n = Parameters::vec(P.n_facet(f)).normalized();
      res.facets[f] = Plane{n, *P.d_facet(f) + n.dot(mean)};
    }
  res.camera.fx = P.intr()[0];
  res.camera.fy = P.intr()[1];
  res.camera.cx = P.intr()[2];
  res.camera.cy = P.intr()[3];
  for (int i = 0; i < 5; ++i) res.camera.dist[i] = P.dist()[i];
}

}  // namespace

BundleResult bundle_adjust(const BundleProblem& pb, const BundleOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  opt.Check();
  validate(pb, opt);

  BundleResult res = initial_result(pb);
  const Usage usage = select_observations(pb, opt, res);
  if (usage.observations.empty()) {
    res.status = Status::kInsufficient;
    res.message = "no usable observations";
    res.seconds = seconds_since(t0);
    return res;
  }
  Vec3 mean;
  Parameters P = centred_parameters(pb, &mean);

  const std::vector<std::vector<Vec3>> corners = tag_point_sets(pb);
  CeresProblem cp;
  add_residual_blocks(pb, opt, usage, corners, P, cp);
  set_free_blocks(opt, res, P, cp);
  const int n_residuals = 2 * static_cast<int>(usage.observations.size());
  res.residuals = n_residuals;
  res.parameters = cp.n_params;

  auto t_part = std::chrono::steady_clock::now();
  const ceres::Solver::Summary summary = solve(opt, cp);
  res.solve_seconds = seconds_since(t_part);
  res.iterations = cp.n_params > 0 ? static_cast<int>(summary.iterations.size()) - 1 : 0;
  const bool converged = cp.n_params == 0 || summary.termination_type == ceres::CONVERGENCE;
  const int dof = n_residuals - cp.n_params;
  fit_statistics(pb, usage, corners, P, dof, res);

  std::string cov_message;
  t_part = std::chrono::steady_clock::now();
  if (opt.covariance && cp.n_params > 0) cov_message = covariances(cp, P, mean, dof, opt.fixed_sigma_px, res);
  res.covariance_seconds = seconds_since(t_part);
  restore(cp, P, mean, res);

  const bool all_finite = std::isfinite(res.rms_px) && std::isfinite(res.sigma_px);
  std::ostringstream msg;
  msg << (cp.n_params > 0 ? summary.BriefReport() : std::string("no free parameters"));
  if (!cov_message.empty()) msg << "; covariance: " << cov_message;
  res.message = msg.str();
  res.status = converged && cov_message.empty() && all_finite ? Status::kOk : Status::kIllConditioned;
  res.seconds = seconds_since(t0);
  return res;
}

}  // namespace lfsim::calib
