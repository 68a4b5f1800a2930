#include "lfsim/core/camera.h"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <string>

#include "lfsim/core/error.h"

namespace lfsim {

namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kEps = std::numeric_limits<double>::epsilon();

// Shortest round-trip decimal form, so that a message shows exactly the value read.
std::string number_str(double v) {
  char buf[64];
  const auto res = std::to_chars(buf, buf + sizeof(buf), v);
  return std::string(buf, res.ptr);
}

// ---------------------------------------------------------------------------
// Radial monotonicity
//
// With s = r^2 the radial map is r_d(r) = r (1 + k1 s + k2 s^2 + k3 s^3), so
//   d r_d / d r = 1 + 3 k1 s + 5 k2 s^2 + 7 k3 s^3 =: g(s),   g(0) = 1.
// The valid region is [0, s_max] with s_max the smallest positive root of g.
// Tangential terms (p1, p2) are deliberately left out of this definition: the
// radial factor is what turns over for strong barrel distortion, while the
// tangential terms shift points by O(p r^2). (Strong tangential terms can fold
// the 2D map inside this radius too; undistort() copes, see there.)
// ---------------------------------------------------------------------------
struct RadialSlope {
  double c1, c2, c3;  // g(s) = 1 + c1 s + c2 s^2 + c3 s^3
  // Positive roots of g'(s) = c1 + 2 c2 s + 3 c3 s^2, ascending, and g there.
  // Between them g is monotonic, so g > 0 on [0, s] iff g > 0 at s and at the
  // critical points below s.
  double crit[2];
  double g_crit[2];
  int n_crit = 0;

  explicit RadialSlope(const std::array<double, 5>& dist)
      : c1(3.0 * dist[0]), c2(5.0 * dist[1]), c3(7.0 * dist[4]) {
    const double a = 3.0 * c3, b = 2.0 * c2, c = c1;
    double roots[2];
    int n = 0;
    if (a == 0.0) {
      if (b != 0.0) roots[n++] = -c / b;
    } else {
      const double disc = b * b - 4.0 * a * c;
      if (disc >= 0.0) {
        // Citardauq form: no cancellation between b and sqrt(disc).
        const double q = -0.5 * (b + std::copysign(std::sqrt(disc), b));
        if (q != 0.0) {
          roots[n++] = q / a;
          roots[n++] = c / q;
        }
        // q = 0 means b = c = 0: a double root at the origin, not positive.
      }
    }
    for (int i = 0; i < n; ++i)
      if (roots[i] > 0.0 && std::isfinite(roots[i])) crit[n_crit++] = roots[i];
    if (n_crit == 2 && crit[0] > crit[1]) std::swap(crit[0], crit[1]);
    for (int i = 0; i < n_crit; ++i) g_crit[i] = (*this)(crit[i]);
  }

  double operator()(double s) const { return 1.0 + s * (c1 + s * (c2 + s * c3)); }

  // s <= s_max, in O(1) without locating s_max itself.
  bool monotonic_up_to(double s) const {
    if (!(s >= 0.0) || !std::isfinite(s)) return false;
    if (!((*this)(s) > 0.0)) return false;
    for (int i = 0; i < n_crit; ++i)
      if (crit[i] < s && !(g_crit[i] > 0.0)) return false;
    return true;
  }

  // Largest double s with g > 0 on [0, s]; +infinity when g never reaches 0.
  double s_max() const {
    // Segment ends where g is monotonic in between: the critical points, then a
    // point far enough out on the last (monotonic, unbounded) segment.
    double ends[3];
    int n = 0;
    for (int i = 0; i < n_crit; ++i) ends[n++] = crit[i];
    const double lead = c3 != 0.0 ? c3 : (c2 != 0.0 ? c2 : c1);
    if (lead < 0.0) {
      // g -> -infinity: double outward until g <= 0 (g is monotonic beyond the
      // last critical point, so the first sign change lies before this end).
      double hi = std::max(1.0, n_crit > 0 ? crit[n_crit - 1] : 0.0);
      for (int i = 0; i < 2100 && (*this)(hi) > 0.0; ++i) hi *= 2.0;
      ends[n++] = hi;
    }
    double lo = 0.0;
    for (int i = 0; i < n; ++i) {
      if ((*this)(ends[i]) > 0.0) {
        lo = ends[i];
        continue;
      }
      return root_in(lo, ends[i]);
    }
    return kInf;
  }

  double derivative(double s) const { return c1 + s * (2.0 * c2 + s * 3.0 * c3); }

  // Largest double s in [lo, hi) with g(s) > 0, given g(lo) > 0 >= g(hi) and g
  // monotonic in between. Newton safeguarded by bisection (on a log scale while
  // the bracket spans more than a factor 4, as a nearly vanishing k2 or k3 puts
  // the far end at 1e10) gets within a few ulps; the bracket is then tightened
  // around that estimate and bisected to adjacent doubles, so the result does
  // not depend on which side Newton came from.
  double root_in(double lo, double hi) const {
    const auto split = [&] {
      if (hi > 4.0 * std::max(lo, 0.25)) return lo > 0.25 ? std::sqrt(lo) * std::sqrt(hi) : 1.0;
      return lo + 0.5 * (hi - lo);
    };
    double s = lo - (*this)(lo) / derivative(lo);
    if (!(s > lo && s < hi)) s = split();
    for (int it = 0; it < 200; ++it) {
      const double gs = (*this)(s);
      if (gs > 0.0)
        lo = s;
      else
        hi = s;
      const double step = gs / derivative(s);
      if (std::abs(step) <= 4.0 * kEps * s) break;
      double next = s - step;
      if (!(next > lo && next < hi)) next = split();
      if (next <= lo || next >= hi) break;
      s = next;
    }
    const double below = s * (1.0 - 16.0 * kEps), above = s * (1.0 + 16.0 * kEps);
    if (below > lo && below < hi && (*this)(below) > 0.0) lo = below;
    if (above > lo && above < hi && !((*this)(above) > 0.0)) hi = above;
    for (int it = 0; it < 4096; ++it) {
      const double mid = lo + 0.5 * (hi - lo);
      if (mid <= lo || mid >= hi) break;
      if ((*this)(mid) > 0.0)
        lo = mid;
      else
        hi = mid;
    }
    return lo;
  }
};

}  // namespace

// ---------------------------------------------------------------------------
// Validation and helpers
// ---------------------------------------------------------------------------
void CameraModel::Check() const {
  if (width <= 0)
    throw InputError("camera: width must be a positive integer, got " + std::to_string(width));
  if (height <= 0)
    throw InputError("camera: height must be a positive integer, got " +
                     std::to_string(height));
  const auto positive = [](const char* name, double v) {
    if (!(std::isfinite(v) && v > 0.0))
      throw InputError(std::string("camera: ") + name +
                       " must be a positive finite number, got " + number_str(v));
  };
  const auto finite = [](const std::string& name, double v) {
    if (!std::isfinite(v))
      throw InputError("camera: " + name + " must be a finite number, got " + number_str(v));
  };
  positive("fx", fx);
  positive("fy", fy);
  finite("cx", cx);
  finite("cy", cy);
  static const char* const kDistNames[5] = {"k1", "k2", "p1", "p2", "k3"};
  for (int i = 0; i < 5; ++i) finite(std::string("dist ") + kDistNames[i], dist[i]);
}

bool CameraModel::has_distortion() const {
  return std::any_of(dist.begin(), dist.end(), [](double d) { return d != 0.0; });
}

double CameraModel::valid_radius() const {
  const double s = RadialSlope(dist).s_max();
  return std::isinf(s) ? kInf : std::sqrt(s);
}

CameraModel CameraModel::pinhole(int width, int height, double fx, double fy) {
  CameraModel c;
  c.width = width;
  c.height = height;
  c.fx = fx;
  c.fy = fy;
  // Pixel centres at integers, so the image centre lies half a pixel before W/2.
  c.cx = 0.5 * width - 0.5;
  c.cy = 0.5 * height - 0.5;
  return c;
}

// ---------------------------------------------------------------------------
// Distortion (cv::projectPoints with k4..k6, s1..s4, tau = 0)
//
//   s = x^2 + y^2,  R = 1 + k1 s + k2 s^2 + k3 s^3,  R' = dR/ds = k1 + 2 k2 s + 3 k3 s^2
//   xd = x R + 2 p1 x y + p2 (s + 2 x^2)
//   yd = y R + p1 (s + 2 y^2) + 2 p2 x y
// Differentiating with ds/dx = 2x, ds/dy = 2y:
//   dxd/dx = R + 2 x^2 R' + 2 p1 y + 6 p2 x     dxd/dy = 2 x y R' + 2 p1 x + 2 p2 y
//   dyd/dx = 2 x y R' + 2 p1 x + 2 p2 y         dyd/dy = R + 2 y^2 R' + 6 p1 y + 2 p2 x
// ---------------------------------------------------------------------------
Vec2 CameraModel::distort(const Vec2& xy, Mat2* dd_dxy) const {
  const double k1 = dist[0], k2 = dist[1], p1 = dist[2], p2 = dist[3], k3 = dist[4];
  const double x = xy.x(), y = xy.y();
  const double x2 = x * x, y2 = y * y, xy2 = 2.0 * x * y;
  const double s = x2 + y2;
  const double radial = 1.0 + s * (k1 + s * (k2 + s * k3));
  const Vec2 d(x * radial + p1 * xy2 + p2 * (s + 2.0 * x2),
               y * radial + p1 * (s + 2.0 * y2) + p2 * xy2);
  if (dd_dxy) {
    const double dradial_ds = k1 + s * (2.0 * k2 + s * 3.0 * k3);
    const double off = xy2 * dradial_ds + 2.0 * p1 * x + 2.0 * p2 * y;
    (*dd_dxy) << radial + 2.0 * x2 * dradial_ds + 2.0 * p1 * y + 6.0 * p2 * x, off,  //
        off, radial + 2.0 * y2 * dradial_ds + 6.0 * p1 * y + 2.0 * p2 * x;
  }
  return d;
}

// ---------------------------------------------------------------------------
// Undistortion
//
// Solve F(xy) = distort(xy) - xd = 0 for xy with |xy|^2 <= s_max, measuring
// the residual in pixels, |diag(fx, fy) F|.
//  1. Seed from the radial-only problem r R(r^2) = |xd| on [0, r_max], where
//     r_d(r) is increasing, so a bracketed Newton iteration always converges.
//     Without tangential terms this is already the answer up to rounding, and
//     |xd| > r_d(r_max) proves there is no preimage.
//  2. Newton on the 2x2 system from that seed, J = d distort / d xy analytic,
//     with backtracking: a step is accepted only if it stays inside the valid
//     region and lowers the pixel-unit cost. When the Newton direction fails,
//     the steepest-descent direction is tried.
//  3. With strong tangential terms the 2D map can fold even where the radial
//     part is monotonic, and Newton from the radial seed may stall on the fold.
//     Then follow the path distort(xy(t)) = t xd from xy(0) = 0 to t = 1: this
//     tracks a preimage connected to the principal point.
// Iterate to 1e-12 px, or until no step improves; accept at 1e-9 px.
// ---------------------------------------------------------------------------
namespace {

constexpr double kAimPx = 1e-12;
constexpr double kAcceptPx = 1e-9;

struct Undistorter {
  const CameraModel& cam;
  const RadialSlope& slope;

  struct Eval {
    Vec2 f;       // distort(xy) - target, normalised units
    Mat2 jac;     // d distort / d xy
    double cost;  // |diag(fx, fy) f|^2, px^2
  };

  Eval eval(const Vec2& xy, const Vec2& target) const {
    Eval e;
    e.f = cam.distort(xy, &e.jac) - target;
    const double ex = cam.fx * e.f.x(), ey = cam.fy * e.f.y();
    e.cost = ex * ex + ey * ey;
    return e;
  }

  // Damped Newton from *xy (updated in place, kept inside the valid region);
  // returns the pixel-unit residual reached. Gives up after three iterations
  // in a row that shrink the residual by less than 0.05 %: that is creeping
  // toward a nonzero minimum of |F| (a pixel without preimage), while even the
  // linear convergence at a singular root halves the residual per step.
  double newton(const Vec2& target, Vec2* xy, int max_iter) const {
    const double wx = cam.fx * cam.fx, wy = cam.fy * cam.fy;
    Eval cur = eval(*xy, target);
    int stagnant = 0;
    for (int it = 0; it < max_iter && std::sqrt(cur.cost) > kAimPx && stagnant < 3; ++it) {
      Vec2 directions[2];
      int n_dir = 0;
      const double det = cur.jac.determinant();
      if (std::isfinite(det) && det != 0.0)
        directions[n_dir++] = -cur.jac.partialPivLu().solve(cur.f);
      // Cost gradient (up to a factor 2) g = J^T W F, W = diag(fx^2, fy^2); the
      // step length t = |g|^2 / |W^1/2 J g|^2 minimises the linearised cost along -g.
      const Vec2 grad = cur.jac.transpose() * Vec2(wx * cur.f.x(), wy * cur.f.y());
      const Vec2 jg = cur.jac * grad;
      const double denom = wx * jg.x() * jg.x() + wy * jg.y() * jg.y();
      if (denom > 0.0) directions[n_dir++] = -grad * (grad.squaredNorm() / denom);

      bool improved = false;
      for (int d = 0; d < n_dir && !improved; ++d) {
        if (!directions[d].allFinite()) continue;
        double t = 1.0;
        for (int bt = 0; bt < 40; ++bt, t *= 0.5) {
          const Vec2 trial = *xy + t * directions[d];
          if (trial == *xy) break;
          if (!slope.monotonic_up_to(trial.squaredNorm())) continue;
          const Eval next = eval(trial, target);
          if (next.cost < cur.cost) {
            stagnant = next.cost > 0.999 * cur.cost ? stagnant + 1 : 0;
            *xy = trial;
            cur = next;
            improved = true;
            break;
          }
        }
      }
      if (!improved) break;
    }
    return std::sqrt(cur.cost);
  }

  // Path following in t with a tangent predictor dxy/dt = J^-1 target and plain
  // Newton as corrector. From a good prediction Newton converges quadratically,
  // so a corrector that has not converged in 5 iterations means the step in t
  // was too long: halve it (double it after a success). The path ends where it
  // meets a fold (det J = 0) or the valid radius; there the step shrinks below
  // 1e-4 and the pixel has no preimage on this sheet.
  std::optional<Vec2> continuation(const Vec2& target) const {
    Vec2 xy = Vec2::Zero();
    Mat2 jac = Mat2::Identity();  // d distort / d xy at the origin
    double t = 0.0, dt = 0.125;
    for (int step = 0; step < 400 && t < 1.0; ++step) {
      const double t_next = std::min(1.0, t + dt);
      const Vec2 t_target = t_next * target;
      Vec2 p = xy + jac.partialPivLu().solve((t_next - t) * target);
      std::optional<Eval> done;
      for (int it = 0; it < 5 && p.allFinite() && slope.monotonic_up_to(p.squaredNorm()); ++it) {
        const Eval e = eval(p, t_target);
        if (std::sqrt(e.cost) <= kAcceptPx) {
          done = e;
          break;
        }
        p -= e.jac.partialPivLu().solve(e.f);
      }
      if (done) {
        xy = p;
        jac = done->jac;
        t = t_next;
        dt = std::min(2.0 * dt, 0.5);
      } else {
        dt *= 0.5;
        if (dt < 1e-4) return std::nullopt;
      }
    }
    if (t < 1.0 || newton(target, &xy, 100) > kAcceptPx) return std::nullopt;
    return xy;
  }
};

}  // namespace

std::optional<Vec2> CameraModel::undistort(const Vec2& distorted) const {
  if (!distorted.allFinite()) return std::nullopt;
  if (!has_distortion()) return distorted;

  const double k1 = dist[0], k2 = dist[1], k3 = dist[4];
  const bool tangential = dist[2] != 0.0 || dist[3] != 0.0;
  const RadialSlope slope(dist);
  const double s_lim = slope.s_max();
  const double r_lim = std::isinf(s_lim) ? kInf : std::sqrt(s_lim);
  const auto radial_map = [&](double r) {
    const double s = r * r;
    return r * (1.0 + s * (k1 + s * (k2 + s * k3)));
  };

  // 1. Radial seed.
  const double rho = distorted.norm();
  Vec2 xy = Vec2::Zero();
  if (rho > 0.0) {
    double lo = 0.0, hi;
    if (std::isfinite(r_lim)) {
      hi = r_lim;
      // Inside the valid radius the radial part of distort() has length at most
      // r_d(r_max), and the tangential part, (2 p1 xy + p2 (s + 2x^2),
      // p1 (s + 2y^2) + 2 p2 xy), at most 3 sqrt(2) (|p1| + |p2|) s_max: beyond
      // their sum (with a margin for rounding) there is no preimage.
      const double tangential_bound =
          3.0 * std::sqrt(2.0) * (std::abs(dist[2]) + std::abs(dist[3])) * s_lim;
      if (rho > (radial_map(hi) + tangential_bound) * (1.0 + 1e-12)) return std::nullopt;
      if (radial_map(hi) < rho && !tangential) return std::nullopt;
    } else {
      // g > 0 everywhere implies an odd-degree map with positive leading
      // coefficient, hence unbounded: doubling terminates.
      hi = std::max(1.0, rho);
      for (int i = 0; i < 2100 && radial_map(hi) < rho; ++i) hi *= 2.0;
    }
    double r;
    if (radial_map(hi) <= rho) {
      r = hi;  // only reached with tangential terms: the 2D solve decides
    } else {
      r = std::clamp(rho, lo, hi);
      for (int it = 0; it < 200; ++it) {
        const double f = radial_map(r) - rho;
        if (f == 0.0) break;
        if (f < 0.0)
          lo = r;
        else
          hi = r;
        // Within a few ulps the 2D Newton below finishes the job.
        const double step = f / slope(r * r);
        if (std::abs(step) <= 4.0 * kEps * r) break;
        double next = r - step;
        if (!(next > lo && next < hi)) next = lo + 0.5 * (hi - lo);
        if (next <= lo || next >= hi) break;
        r = next;
      }
    }
    xy = distorted * (r / rho);
    // Rounding in the rescale may step just past s_max; pull back inside.
    for (int i = 0; i <= 52 && !slope.monotonic_up_to(xy.squaredNorm()); ++i)
      xy *= 1.0 - std::ldexp(1.0, i - 52);
  }

  // 2. Damped Newton on the full model.
  const Undistorter solver{*this, slope};
  if (solver.newton(distorted, &xy, 100) <= kAcceptPx) return xy;
  // The radial seed is exact without tangential terms: failure means no preimage.
  if (!tangential) return std::nullopt;

  // 3. Path following from the principal point.
  return solver.continuation(distorted);
}

// ---------------------------------------------------------------------------
// Projection
//
// q = (fx xd + cx, fy yd + cy), (xd, yd) = distort(X/Z, Y/Z).
//   dq/dp = diag(fx, fy) * D * [1/Z 0 -X/Z^2; 0 1/Z -Y/Z^2], D = d distort / d xy
//   dq/d(fx, fy, cx, cy) = [xd 0 1 0; 0 yd 0 1]
//   dq/dk_i = diag(fx, fy) (x, y) s^i for k1, k2, k3 (i = 1, 2, 3)
//   dq/dp1 = (fx 2xy, fy (s + 2y^2)),  dq/dp2 = (fx (s + 2x^2), fy 2xy)
// ---------------------------------------------------------------------------
Vec2 CameraModel::project_unchecked(const Vec3& p_cam) const {
  const double inv_z = 1.0 / p_cam.z();
  const Vec2 d = distort(Vec2(p_cam.x() * inv_z, p_cam.y() * inv_z));
  return Vec2(fx * d.x() + cx, fy * d.y() + cy);
}

std::optional<Vec2> CameraModel::project(const Vec3& p_cam, Eigen::Matrix<double, 2, 3>* dq_dp,
                                         Eigen::Matrix<double, 2, 9>* dq_dintrinsics) const {
  if (!(p_cam.z() > 0.0)) return std::nullopt;
  const double inv_z = 1.0 / p_cam.z();
  const double x = p_cam.x() * inv_z, y = p_cam.y() * inv_z;
  const double s = x * x + y * y;
  // Same predicate as s <= valid_radius()^2, without locating the root per call.
  if (!RadialSlope(dist).monotonic_up_to(s)) return std::nullopt;

  Mat2 dd_dxy;
  const Vec2 d = distort(Vec2(x, y), dq_dp ? &dd_dxy : nullptr);
  if (dq_dp) {
    Eigen::Matrix<double, 2, 3> dxy_dp;
    dxy_dp << inv_z, 0.0, -x * inv_z,  //
        0.0, inv_z, -y * inv_z;
    const Eigen::Matrix<double, 2, 3> dd_dp = dd_dxy * dxy_dp;
    dq_dp->row(0) = fx * dd_dp.row(0);
    dq_dp->row(1) = fy * dd_dp.row(1);
  }
  if (dq_dintrinsics) {
    const double s2 = s * s, s3 = s2 * s, xy2 = 2.0 * x * y;
    dq_dintrinsics->setZero();
    auto& J = *dq_dintrinsics;
    J(0, 0) = d.x();
    J(1, 1) = d.y();
    J(0, 2) = 1.0;
    J(1, 3) = 1.0;
    J(0, 4) = fx * x * s;
    J(1, 4) = fy * y * s;
    J(0, 5) = fx * x * s2;
    J(1, 5) = fy * y * s2;
    J(0, 6) = fx * xy2;
    J(1, 6) = fy * (s + 2.0 * y * y);
    J(0, 7) = fx * (s + 2.0 * x * x);
    J(1, 7) = fy * xy2;
    J(0, 8) = fx * x * s3;
    J(1, 8) = fy * y * s3;
  }
  return Vec2(fx * d.x() + cx, fy * d.y() + cy);
}

// ---------------------------------------------------------------------------
// Unprojection
// ---------------------------------------------------------------------------
std::optional<Vec2> CameraModel::unproject_normalized(const Vec2& pixel) const {
  return undistort(Vec2((pixel.x() - cx) / fx, (pixel.y() - cy) / fy));
}

std::optional<Vec3> CameraModel::unproject(const Vec2& pixel) const {
  const std::optional<Vec2> xy = unproject_normalized(pixel);
  if (!xy) return std::nullopt;
  return Vec3(xy->x(), xy->y(), 1.0).normalized();
}

}  // namespace lfsim
