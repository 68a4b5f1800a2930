// Trajectory metrics (trajectory.h), following evo's definitions.
#include "lfsim/calib/trajectory.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include <Eigen/SVD>
#include <Eigen/Geometry>

#include "lfsim/core/error.h"

namespace lfsim::calib {

namespace {
constexpr double kRadToDeg = 180.0 / M_PI;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}  // namespace

const char* alignment_name(Alignment a) {
  switch (a) {
    case Alignment::kNone: return "none";
    case Alignment::kSe3: return "se3";
    case Alignment::kSim3: return "sim3";
  }
  return "?";
}

Alignment alignment_from_name(const std::string& name, const std::string& where) {
  for (Alignment a : {Alignment::kNone, Alignment::kSe3, Alignment::kSim3})
    if (name == alignment_name(a)) return a;
  throw InputError(where + ": unknown alignment '" + name + "'; expected se3, sim3 or none");
}

Rigid3 Similarity::apply(const Rigid3& T) const {
  Rigid3 out = Rigid3::Identity();
  out.linear() = R * T.linear();
  out.translation() = scale * (R * T.translation()) + t;
  return out;
}

Mat4 Similarity::matrix() const {
  Mat4 m = Mat4::Identity();
  m.topLeftCorner<3, 3>() = scale * R;
  m.topRightCorner<3, 1>() = t;
  return m;
}

Similarity align_trajectory(const std::vector<Rigid3>& truth, const std::vector<Rigid3>& estimate, Alignment a,
                            const std::string& what) {
  LFSIM_CHECK_EQ(truth.size(), estimate.size());
  Similarity s;
  if (a == Alignment::kNone) return s;
  const std::size_t n = truth.size();
  if (n < 3)
    throw InputError(what + ": " + std::to_string(n) + " pose(s) matched to views; an " + alignment_name(a) +
                     " alignment needs at least 3 (or use --align none)");
  Eigen::Matrix3Xd src(3, n), dst(3, n);
  for (std::size_t i = 0; i < n; ++i) src.col(i) = estimate[i].translation(), dst.col(i) = truth[i].translation();
  const Eigen::Matrix3Xd centred = src.colwise() - src.rowwise().mean();
  if (!(centred.norm() > 0))
    throw InputError(what + ": every matched estimated camera centre is the same point; the " +
                     std::string(alignment_name(a)) + " alignment is undetermined (use --align none)");
  // Centres on a line leave the rotation about that line free: Umeyama's
  // answer would be arbitrary, and so would every aligned rotation error. The
  // scatter's second singular value below 1e-6 of the first (the centres
  // within 1/1000 of the line's length of it) counts as a line: the
  // rotation about it would then rest on the tracker's noise.
  const Eigen::Vector3d sv = Eigen::JacobiSVD<Eigen::Matrix3d>(centred * centred.transpose()).singularValues();
  if (!(sv(1) > 1e-6 * sv(0)))
    throw InputError(what + ": the matched estimated camera centres lie on one line; the rotation about it is "
                     "undetermined, so the " + std::string(alignment_name(a)) + " alignment is too (use --align none)");
  const Mat4 m = Eigen::umeyama(src, dst, a == Alignment::kSim3);
  const Mat3 sR = m.topLeftCorner<3, 3>();
  s.scale = a == Alignment::kSim3 ? std::cbrt(sR.determinant()) : 1.0;
  if (!(std::isfinite(s.scale) && s.scale > 0))
    throw InputError(what + ": the sim3 alignment has no finite positive scale (" + std::to_string(s.scale) + ")");
  s.R = sR / s.scale;
  s.t = m.topRightCorner<3, 1>();
  return s;
}

ErrorStatistics error_statistics(const std::vector<double>& e) {
  ErrorStatistics s;
  s.count = e.size();
  if (e.empty()) {
    s.rmse = s.mean = s.median = s.std = s.min = s.max = kNaN;
    return s;
  }
  double sum = 0, sum2 = 0;
  for (double x : e) sum += x, sum2 += x * x;
  const double n = static_cast<double>(e.size());
  s.mean = sum / n;
  s.rmse = std::sqrt(sum2 / n);
  double var = 0;
  for (double x : e) var += (x - s.mean) * (x - s.mean);
  s.std = std::sqrt(var / n);  // numpy's np.std: the population standard deviation
  std::vector<double> v = e;
  std::sort(v.begin(), v.end());
  s.min = v.front();
  s.max = v.back();
  const std::size_t m = v.size();
  s.median = m % 2 ? v[m / 2] : 0.5 * (v[m / 2 - 1] + v[m / 2]);
  return s;
}

AbsoluteError absolute_trajectory_error(const std::vector<Rigid3>& truth, const std::vector<Rigid3>& estimate) {
  LFSIM_CHECK_EQ(truth.size(), estimate.size());
  AbsoluteError a;
  for (std::size_t i = 0; i < truth.size(); ++i) {
    a.translation_m.push_back((estimate[i].translation() - truth[i].translation()).norm());
    a.rotation_deg.push_back(rotation_angle_between(truth[i].linear(), estimate[i].linear()) * kRadToDeg);
  }
  a.translation = error_statistics(a.translation_m);
  a.rotation = error_statistics(a.rotation_deg);
  return a;
}

void RpeOptions::Check(const std::string& where) const {
  if (unit == Unit::kFrames && !(delta >= 1 && delta == std::floor(delta) && delta < 1e9))
    throw InputError(where + ": an RPE delta in frames must be an integer >= 1, found " + std::to_string(delta));
  if (unit == Unit::kMetres && !(delta > 0 && std::isfinite(delta)))
    throw InputError(where + ": an RPE delta in metres must be a number > 0, found " + std::to_string(delta));
}

namespace {

// evo's filter_pairs_by_index (consecutive pairs).
std::vector<int> ids_by_frames(std::size_t n, int delta) {
  std::vector<int> ids;
  for (std::size_t i = 0; i < n; i += delta) ids.push_back(static_cast<int>(i));
  return ids;
}

// evo's filter_pairs_by_path (consecutive pairs): a pose is chosen when the
// path travelled since the last chosen one reaches delta.
std::vector<int> ids_by_path(const std::vector<Rigid3>& poses, double delta) {
  std::vector<int> ids;
  double path = 0;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    if (i > 0) path += (poses[i].translation() - poses[i - 1].translation()).norm();
    if (path >= delta) {
      ids.push_back(static_cast<int>(i));
      path = 0;
    }
  }
  return ids;
}

}  // namespace

RelativeError relative_pose_error(const std::vector<Rigid3>& truth, const std::vector<Rigid3>& estimate,
                                  const RpeOptions& o) {
  LFSIM_CHECK_EQ(truth.size(), estimate.size());
  RelativeError r;
  const std::vector<int> ids = o.unit == RpeOptions::Unit::kFrames
                                   ? ids_by_frames(truth.size(), static_cast<int>(o.delta))
                                   : ids_by_path(truth, o.delta);
  for (std::size_t k = 0; k + 1 < ids.size(); ++k) {
    const int i = ids[k], j = ids[k + 1];
    const Rigid3 Q = truth[i].inverse() * truth[j];
    const Rigid3 P = estimate[i].inverse() * estimate[j];
    const Rigid3 E = Q.inverse() * P;
    r.pairs.emplace_back(i, j);
    r.translation_m.push_back(E.translation().norm());
    r.rotation_deg.push_back(rotation_angle_between(Mat3::Identity(), E.linear()) * kRadToDeg);
  }
  r.translation = error_statistics(r.translation_m);
  r.rotation = error_statistics(r.rotation_deg);
  return r;
}

std::vector<int> match_by_time(const std::vector<double>& view_times, const std::vector<double>& pose_times,
                               double tolerance_s, double offset_s) {
  std::vector<int> out(view_times.size(), -1);
  std::map<int, std::size_t> claimed;  // pose -> view
  auto gap = [&](std::size_t v, int p) { return std::abs(pose_times[p] + offset_s - view_times[v]); };
  for (std::size_t v = 0; v < view_times.size(); ++v) {
    const double t = view_times[v] - offset_s;
    const auto it = std::lower_bound(pose_times.begin(), pose_times.end(), t);
    int best = -1;
    for (auto c : {it, it == pose_times.begin() ? pose_times.end() : it - 1}) {
      if (c == pose_times.end()) continue;
      const int p = static_cast<int>(c - pose_times.begin());
      if (best < 0 || gap(v, p) < gap(v, best)) best = p;
    }
    if (best < 0 || !(gap(v, best) <= tolerance_s)) continue;
    const auto prior = claimed.find(best);
    if (prior != claimed.end()) {
      if (gap(prior->second, best) <= gap(v, best)) continue;
      out[prior->second] = -1;
    }
    claimed[best] = v;
    out[v] = best;
  }
  return out;
}

}  // namespace lfsim::calib
