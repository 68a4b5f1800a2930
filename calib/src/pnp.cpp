// Initial estimates with OpenCV (pnp.h): view poses and intrinsics; the
// layout initialisation is in layout.cpp. Frames, pixels and corner order:
// docs/conventions.md.
//
// Numerics: object points are centred before every OpenCV call (a reference
// point is subtracted and added back into the pose), so a world origin far
// from the markers costs no precision. rms_px is the root mean square of the
// per-corner pixel distance, as cv::calibrateCamera reports it.
#include "lfsim/calib/pnp.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <map>
#include <numeric>
#include <set>

#include <Eigen/Eigenvalues>
#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>

#include "lfsim/core/apriltag.h"
#include "lfsim/core/error.h"
#include "pnp_internal.h"

namespace lfsim::calib {
namespace pnp_internal {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

std::string fmt(const char* format, double a, double b = 0, double c = 0) {
  char buf[256];
  std::snprintf(buf, sizeof(buf), format, a, b, c);
  return buf;
}

// ---------------------------------------------------------------------------
// OpenCV glue
// ---------------------------------------------------------------------------
cv::Mat camera_matrix(const CameraModel& camera) {
  cv::Mat k = (cv::Mat_<double>(3, 3) << camera.fx, 0, camera.cx, 0, camera.fy, camera.cy, 0, 0, 1);
  return k;
}
cv::Mat dist_coeffs(const CameraModel& camera) {
  cv::Mat d(1, 5, CV_64F);
  for (int i = 0; i < 5; ++i) d.at<double>(0, i) = camera.dist[i];
  return d;
}

Rigid3 from_rvec_tvec(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat r;
  cv::Rodrigues(rvec, r);
  Rigid3 T = Rigid3::Identity();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) T.linear()(i, j) = r.at<double>(i, j);
    T.translation()(i) = tvec.at<double>(i);
  }
  return T;
}
void to_rvec_tvec(const Rigid3& T, cv::Mat* rvec, cv::Mat* tvec) {
  cv::Mat r(3, 3, CV_64F);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r.at<double>(i, j) = T.linear()(i, j);
  cv::Rodrigues(r, *rvec);
  *tvec = (cv::Mat_<double>(3, 1) << T.translation().x(), T.translation().y(), T.translation().z());
}

bool finite_pose(const Rigid3& T) { return T.matrix().allFinite(); }

// Nearest rotation (polar decomposition): keeps poses rigid after averaging
// and after conversions through single-precision inputs.
Mat3 orthonormalise(const Mat3& m) {
  Eigen::JacobiSVD<Mat3> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 d = Mat3::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

// ---------------------------------------------------------------------------
// Correspondences and their checks
// ---------------------------------------------------------------------------
struct Points {
  std::vector<Vec3> object;  // in the frame whose pose is solved for
  std::vector<Vec2> image;

  // The first n correspondences (all by default) as OpenCV's PnP takes them.
  void to_cv(std::vector<cv::Point3d>* obj, std::vector<cv::Point2d>* img, std::size_t n = SIZE_MAX) const {
    n = std::min(n, object.size());
    for (std::size_t i = 0; i < n; ++i) {
      obj->emplace_back(object[i].x(), object[i].y(), object[i].z());
      img->emplace_back(image[i].x(), image[i].y());
    }
  }
};

double rms_reprojection(const CameraModel& camera, const Rigid3& T_cam_obj, const Points& pts) {
  if (pts.object.empty() || !finite_pose(T_cam_obj)) return kInf;
  double sum = 0;
  for (size_t i = 0; i < pts.object.size(); ++i) {
    const Vec3 p = T_cam_obj * pts.object[i];
    if (!(p.z() > 0)) return kInf;
    const Vec2 q = camera.project_unchecked(p);
    sum += (q - pts.image[i]).squaredNorm();
  }
  const double rms = std::sqrt(sum / double(pts.object.size()));
  return std::isfinite(rms) ? rms : kInf;
}

// Spread of a point set along its two main axes (sqrt of the covariance's two
// largest eigenvalues).
template <int N>
Vec2 spread(const std::vector<Eigen::Matrix<double, N, 1>>& pts) {
  Eigen::Matrix<double, N, 1> mean = Eigen::Matrix<double, N, 1>::Zero();
  for (const auto& p : pts) mean += p;
  mean /= double(pts.size());
  Eigen::Matrix<double, N, N> cov = Eigen::Matrix<double, N, N>::Zero();
  for (const auto& p : pts) cov += (p - mean) * (p - mean).transpose();
  cov /= double(pts.size());
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, N, N>> es(cov);
  const auto ev = es.eigenvalues();  // ascending
  return Vec2(std::sqrt(std::max(0.0, ev(N - 1))), std::sqrt(std::max(0.0, ev(N - 2))));
}

// At least 4 points, not all at one place and not on one line, in the object
// and in the image (PnP has no unique solution otherwise).
bool well_posed(const Points& pts) {
  if (pts.object.size() < 4 || pts.object.size() != pts.image.size()) return false;
  for (size_t i = 0; i < pts.object.size(); ++i)
    if (!pts.object[i].allFinite() || !pts.image[i].allFinite()) return false;
  const Vec2 so = spread<3>(pts.object), si = spread<2>(pts.image);
  if (!(so(0) > 1e-9) || !(so(1) > 1e-6 * so(0))) return false;
  if (!(si(0) > 1e-6) || !(si(1) > 1e-6 * si(0))) return false;
  return true;
}

double quad_area_px(const std::array<Vec2, 4>& c) {
  double a = 0;
  for (int k = 0; k < 4; ++k) {
    const Vec2& p = c[k];
    const Vec2& q = c[(k + 1) % 4];
    a += p.x() * q.y() - q.x() * p.y();
  }
  return 0.5 * std::abs(a);
}

// A direct detection of a marker of the map with a usable size and a quad
// that is not collapsed.
const MarkerInfo* usable_marker(const TagDetection& det, const std::vector<MarkerInfo>& markers) {
  if (det.mirrored) return nullptr;
  const MarkerInfo* m = find_marker(markers, det.id, det.family);
  if (!m || !(m->size > 0) || !std::isfinite(m->size)) return nullptr;
  for (const Vec2& c : det.corners)
    if (!c.allFinite()) return nullptr;
  if (!(quad_area_px(det.corners) > 1e-6)) return nullptr;
  return m;
}

Points tag_points(const TagDetection& det, double size, const Rigid3& T_frame_tag) {
  Points pts;
  const std::array<Vec3, 4> corners = tag_corners(size);
  for (int k = 0; k < 4; ++k) {
    pts.object.push_back(T_frame_tag * corners[k]);
    pts.image.push_back(det.corners[k]);
  }
  return pts;
}

// ---------------------------------------------------------------------------
// Solvers
// ---------------------------------------------------------------------------

// Levenberg-Marquardt from `T_cam_obj` on object points already centred.
// Keeps the start when the refinement does not lower the error.
Solution refine(const CameraModel& camera, const Points& pts, const Solution& start) {
  Solution best = start;
  if (!finite_pose(start.T_cam_obj)) return best;
  try {
    std::vector<cv::Point3d> obj;
    std::vector<cv::Point2d> img;
    pts.to_cv(&obj, &img);
    cv::Mat rvec, tvec;
    to_rvec_tvec(start.T_cam_obj, &rvec, &tvec);
    cv::solvePnPRefineLM(obj, img, camera_matrix(camera), dist_coeffs(camera), rvec, tvec,
                         cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-14));
    Solution s;
    s.T_cam_obj = from_rvec_tvec(rvec, tvec);
    s.T_cam_obj.linear() = orthonormalise(s.T_cam_obj.linear());
    s.rms = rms_reprojection(camera, s.T_cam_obj, pts);
    if (s.rms <= best.rms) best = s;
  } catch (const cv::Exception&) {
  }
  return best;
}

Points centred(const Points& pts, Vec3* reference) {
  Vec3 ref = Vec3::Zero();
  for (const Vec3& p : pts.object) ref += p;
  ref /= double(std::max<size_t>(1, pts.object.size()));
  Points out = pts;
  for (Vec3& p : out.object) p -= ref;
  *reference = ref;
  return out;
}

// Both IPPE_SQUARE solutions T_cam_tag of one tag, each refined, best first.
// Solutions that converge to the same pose are merged.
std::vector<Solution> ippe_square(const CameraModel& camera, const TagDetection& det, double size) {
  std::vector<Solution> out;
  const Points pts = tag_points(det, size, Rigid3::Identity());
  if (!well_posed(pts)) return out;
  try {
    std::vector<cv::Point3d> obj;
    std::vector<cv::Point2d> img;
    pts.to_cv(&obj, &img, 4);
    std::vector<cv::Mat> rvecs, tvecs;
    cv::solvePnPGeneric(obj, img, camera_matrix(camera), dist_coeffs(camera), rvecs, tvecs, false,
                        cv::SOLVEPNP_IPPE_SQUARE);
    for (size_t i = 0; i < rvecs.size(); ++i) {
      Solution s;
      s.T_cam_obj = from_rvec_tvec(rvecs[i], tvecs[i]);
      s.rms = rms_reprojection(camera, s.T_cam_obj, pts);
      if (!std::isfinite(s.rms)) continue;
      s = refine(camera, pts, s);
      // The same minimum reached from both starts: refine() stops at a cost
      // change of 1e-12 of the cost, which leaves the pose to about 1e-6
      // (measured: 5e-7 rad apart on a face-on tag), far inside any noise.
      bool duplicate = false;
      for (const Solution& o : out)
        duplicate |= rotation_angle_between(o.T_cam_obj.linear(), s.T_cam_obj.linear()) < 1e-5 &&
                     (o.T_cam_obj.translation() - s.T_cam_obj.translation()).norm() < 1e-5 * size;
      if (!duplicate) out.push_back(s);
    }
  } catch (const cv::Exception&) {
    out.clear();
  }
  std::sort(out.begin(), out.end(), [](const Solution& a, const Solution& b) { return a.rms < b.rms; });
  return out;
}

bool decisive(const std::vector<Solution>& sols, const PnpOptions& o) {
  if (sols.size() < 2) return sols.size() == 1;
  return sols[1].rms > std::max(o.decisive_ratio * sols[0].rms, o.decisive_floor_px);
}


// Core of estimate_view_pose, shared with initialise_layout.
ViewPose solve_view(const CameraModel& camera, const std::vector<KnownTag>& tags, const PnpOptions& o) {
  ViewPose vp;
  Points world;
  std::vector<std::vector<Solution>> per_tag;
  for (const KnownTag& t : tags) {
    const Points p = tag_points(*t.det, t.size, t.T_world_tag);
    world.object.insert(world.object.end(), p.object.begin(), p.object.end());
    world.image.insert(world.image.end(), p.image.begin(), p.image.end());
    per_tag.push_back(ippe_square(camera, *t.det, t.size));
  }
  if (!well_posed(world)) {
    vp.note = tags.empty() ? "no direct detection of a tag with a known pose"
                           : "degenerate correspondences (fewer than 4 distinct, non-collinear points)";
    return vp;
  }
  Vec3 ref;
  const Points pts = centred(world, &ref);
  // T_cam_ref = T_cam_world * T_world_ref, T_world_ref a pure translation by ref.
  const Eigen::Translation3d T_world_ref(ref);

  if (tags.size() == 1) {
    std::vector<Solution>& sols = per_tag[0];
    if (sols.empty()) {
      vp.note = "IPPE found no solution";
      return vp;
    }
    for (const Solution& s : sols) {
      PoseCandidate c;
      c.T_world_cam = (s.T_cam_obj * tags[0].T_world_tag.inverse()).inverse();
      c.T_world_cam.linear() = orthonormalise(c.T_world_cam.linear());
      c.rms_px = s.rms;
      vp.candidates.push_back(c);
    }
    vp.T_world_cam = vp.candidates[0].T_world_cam;
    vp.rms_px = vp.candidates[0].rms_px;
    vp.tags = 1;
    vp.points = 4;
    vp.ambiguous = !decisive(sols, o);
    if (vp.ambiguous) {
      vp.status = Status::kIllConditioned;
      vp.note = fmt("single tag, IPPE ambiguity: rms %.3g px vs %.3g px", sols[0].rms, sols[1].rms);
    } else {
      vp.status = Status::kOk;
      if (sols.size() > 1)
        vp.note = fmt("single tag, IPPE solution decisive: rms %.3g px vs %.3g px", sols[0].rms, sols[1].rms);
    }
    return vp;
  }

  // Seeds: every tag's IPPE solutions carried to the world, and SQPnP.
  std::vector<Solution> seeds;
  for (size_t i = 0; i < tags.size(); ++i)
    for (const Solution& s : per_tag[i]) {
      Solution seed;
      seed.T_cam_obj = s.T_cam_obj * tags[i].T_world_tag.inverse() * T_world_ref;
      seed.rms = rms_reprojection(camera, seed.T_cam_obj, pts);
      seeds.push_back(seed);
    }
  try {
    std::vector<cv::Point3d> obj;
    std::vector<cv::Point2d> img;
    pts.to_cv(&obj, &img);
    cv::Mat rvec, tvec;
    if (cv::solvePnP(obj, img, camera_matrix(camera), dist_coeffs(camera), rvec, tvec, false,
                     cv::SOLVEPNP_SQPNP)) {
      Solution seed;
      seed.T_cam_obj = from_rvec_tvec(rvec, tvec);
      seed.rms = rms_reprojection(camera, seed.T_cam_obj, pts);
      seeds.push_back(seed);
    }
  } catch (const cv::Exception&) {
  }
  std::sort(seeds.begin(), seeds.end(), [](const Solution& a, const Solution& b) { return a.rms < b.rms; });
  if (seeds.empty() || !std::isfinite(seeds[0].rms)) {
    vp.note = "no PnP solution with all points in front of the camera";
    return vp;
  }
  // Refine the two best seeds: a start in the wrong basin cannot win.
  Solution best;
  for (size_t i = 0; i < std::min<size_t>(2, seeds.size()); ++i) {
    const Solution s = refine(camera, pts, seeds[i]);
    if (s.rms < best.rms) best = s;
  }
  const Rigid3 T_cam_world = best.T_cam_obj * T_world_ref.inverse();
  vp.T_world_cam = T_cam_world.inverse();
  vp.T_world_cam.linear() = orthonormalise(vp.T_world_cam.linear());
  if (!finite_pose(vp.T_world_cam) || !std::isfinite(best.rms)) {
    vp.T_world_cam = Rigid3::Identity();
    vp.note = "PnP diverged";
    return vp;
  }
  vp.rms_px = best.rms;
  vp.tags = int(tags.size());
  vp.points = int(pts.object.size());
  vp.status = Status::kOk;
  return vp;
}

// Distances between a candidate and reference views.
double rotation_distance(const Rigid3& a, const std::vector<const ViewPose*>& refs) {
  double d = 0;
  for (const ViewPose* r : refs) d += rotation_angle_between(a.linear(), r->T_world_cam.linear());
  return d;
}
double centre_distance(const Rigid3& a, const std::vector<const ViewPose*>& refs) {
  double d = 0;
  for (const ViewPose* r : refs) d += (a.translation() - r->T_world_cam.translation()).norm();
  return d;
}

// Weighted mean of poses: quaternions aligned to the first, normalised sum.
Rigid3 mean_pose(const std::vector<Rigid3>& poses, const std::vector<double>& weights) {
  Eigen::Vector4d q_sum = Eigen::Vector4d::Zero();
  Vec3 t_sum = Vec3::Zero();
  double w_sum = 0;
  const Eigen::Quaterniond q0(poses[0].linear());
  for (size_t i = 0; i < poses.size(); ++i) {
    Eigen::Quaterniond q(poses[i].linear());
    if (q.coeffs().dot(q0.coeffs()) < 0) q.coeffs() = -q.coeffs();
    q_sum += weights[i] * q.coeffs();
    t_sum += weights[i] * poses[i].translation();
    w_sum += weights[i];
  }
  Rigid3 T = Rigid3::Identity();
  Eigen::Quaterniond q;
  q.coeffs() = q_sum.normalized();
  T.linear() = q.toRotationMatrix();
  T.translation() = t_sum / w_sum;
  return T;
}

// Pose of one tag from its corners in several posed views: Levenberg-Marquardt
// on the pixel residuals r = project(T_cam_world * T_world_tag * X_k) - q_k.
// Perturbation about the tag centre c (well conditioned far from the world
// origin): p' = c + dt + exp(dw) (p - c), so dp/d(dt, dw) = [I, -[p - c]x] and
// dr/d(dt, dw) = dq_dp * R_cam_world * [I, -[p - c]x].
Rigid3 refine_tag(const CameraModel& camera, const std::vector<PosedCorners>& seen, double size, const Rigid3& start) {
  const std::array<Vec3, 4> corners = tag_corners(size);
  auto cost_of = [&](const Rigid3& T, Eigen::Matrix<double, 6, 6>* H, Eigen::Matrix<double, 6, 1>* g) {
    double cost = 0;
    if (H) H->setZero(), g->setZero();
    for (const PosedCorners& s : seen)
      for (int k = 0; k < 4; ++k) {
        const Vec3 p = T * corners[k];
        Eigen::Matrix<double, 2, 3> dq_dp;
        const auto q = camera.project(s.T_cam_world * p, H ? &dq_dp : nullptr);
        if (!q) return kInf;
        const Vec2 r = *q - s.det->corners[k];
        cost += r.squaredNorm();
        if (!H) continue;
        Eigen::Matrix<double, 3, 6> dp_dd;
        const Vec3 a = p - T.translation();
        dp_dd.leftCols<3>() = Mat3::Identity();
        dp_dd.rightCols<3>() << 0, a.z(), -a.y(), -a.z(), 0, a.x(), a.y(), -a.x(), 0;
        const Eigen::Matrix<double, 2, 6> J = dq_dp * s.T_cam_world.linear() * dp_dd;
        *H += J.transpose() * J;
        *g += J.transpose() * r;
      }
    return cost;
  };
  Rigid3 T = start;
  double lambda = 1e-3;
  Eigen::Matrix<double, 6, 6> H;
  Eigen::Matrix<double, 6, 1> g;
  double cost = cost_of(T, &H, &g);
  if (!std::isfinite(cost)) return start;
  for (int it = 0; it < 30; ++it) {
    Eigen::Matrix<double, 6, 6> A = H;
    A.diagonal() += lambda * H.diagonal().cwiseMax(1e-12);
    const Eigen::Matrix<double, 6, 1> d = A.ldlt().solve(-g);
    if (!d.allFinite()) break;
    Rigid3 Tn = T;
    Tn.translation() += d.head<3>();
    Tn.linear() = so3_exp(d.tail<3>()) * T.linear();
    const double cn = cost_of(Tn, nullptr, nullptr);
    if (cn < cost) {
      const bool converged = cost - cn < 1e-12 * cost + 1e-20;
      T = Tn;
      cost = cost_of(T, &H, &g);
      lambda = std::max(lambda * 0.1, 1e-9);
      if (converged) break;
    } else {
      lambda *= 10;
      if (lambda > 1e8) break;
    }
  }
  return T;
}

}  // namespace pnp_internal

using namespace pnp_internal;

void PnpOptions::Check() const {
  auto positive = [](const char* name, double v) {
    if (!(v > 0) || !std::isfinite(v)) throw InputError(std::string("PnpOptions: ") + name + " must be > 0");
  };
  positive("decisive_ratio", decisive_ratio);
  if (!(decisive_ratio >= 1)) throw InputError("PnpOptions: decisive_ratio must be >= 1");
  positive("decisive_floor_px", decisive_floor_px);
  positive("neighbour_ratio", neighbour_ratio);
  if (!(neighbour_ratio < 1)) throw InputError("PnpOptions: neighbour_ratio must be < 1");
  positive("layout_agree_rad", layout_agree_rad);
  positive("layout_agree_sizes", layout_agree_sizes);
  positive("coplanar_mm", coplanar_mm);
  positive("coplanar_rad", coplanar_rad);
  positive("min_group_tag_px", min_group_tag_px);
  if (max_calibration_groups < 3) throw InputError("PnpOptions: max_calibration_groups must be >= 3");
  positive("distinct_plane_rad", distinct_plane_rad);
  positive("max_intrinsics_rms_px", max_intrinsics_rms_px);
}

// ---------------------------------------------------------------------------
// estimate_view_pose
// ---------------------------------------------------------------------------
ViewPose estimate_view_pose(const CameraModel& camera, const std::vector<TagDetection>& detections,
                            const std::vector<MarkerInfo>& markers) {
  return estimate_view_pose(camera, detections, markers, PnpOptions{});
}

ViewPose estimate_view_pose(const CameraModel& camera, const std::vector<TagDetection>& detections,
                            const std::vector<MarkerInfo>& markers, const PnpOptions& options) {
  options.Check();
  std::vector<KnownTag> tags;
  std::set<std::pair<int, std::string>> seen;
  for (const TagDetection& det : detections) {
    const MarkerInfo* m = usable_marker(det, markers);
    if (!m || !m->T_world_tag || !finite_pose(*m->T_world_tag)) continue;
    // A tag detected twice in one image is a detector fault: use the first.
    if (!seen.insert({det.id, det.family}).second) continue;
    tags.push_back({&det, m->size, *m->T_world_tag});
  }
  return solve_view(camera, tags, options);
}

// ---------------------------------------------------------------------------
// resolve_ambiguities
// ---------------------------------------------------------------------------
void resolve_ambiguities(std::vector<ViewPose>& poses) { resolve_ambiguities(poses, PnpOptions{}); }

void resolve_ambiguities(std::vector<ViewPose>& poses, const PnpOptions& options) {
  options.Check();
  // References are the views unambiguous on entry, so one decision never
  // feeds another.
  std::vector<bool> reference(poses.size());
  for (size_t i = 0; i < poses.size(); ++i)
    reference[i] = poses[i].status == Status::kOk && !poses[i].ambiguous;
  for (size_t i = 0; i < poses.size(); ++i) {
    ViewPose& vp = poses[i];
    if (!vp.ambiguous) continue;
    if (vp.candidates.size() < 2) {
      vp.ambiguous = false;
      continue;
    }
    std::vector<const ViewPose*> refs;
    std::vector<int> ref_ids;
    for (size_t j = i; j-- > 0;)
      if (reference[j]) {
        refs.push_back(&poses[j]);
        ref_ids.push_back(int(j));
        break;
      }
    for (size_t j = i + 1; j < poses.size(); ++j)
      if (reference[j]) {
        refs.push_back(&poses[j]);
        ref_ids.push_back(int(j));
        break;
      }
    auto unresolved = [&](const std::string& why) {
      vp.status = Status::kIllConditioned;
      vp.T_world_cam = vp.candidates[0].T_world_cam;
      vp.rms_px = vp.candidates[0].rms_px;
      vp.note = "single tag, IPPE ambiguity unresolved: " + why;
    };
    if (refs.empty()) {
      unresolved("no unambiguous neighbouring view");
      continue;
    }
    const double r0 = rotation_distance(vp.candidates[0].T_world_cam, refs);
    const double r1 = rotation_distance(vp.candidates[1].T_world_cam, refs);
    const double c0 = centre_distance(vp.candidates[0].T_world_cam, refs);
    const double c1 = centre_distance(vp.candidates[1].T_world_cam, refs);
    // Rotation decides; the centre may decide only when rotation does not
    // contradict it (IPPE's two solutions differ mostly in rotation).
    int pick = -1;
    const double q = options.neighbour_ratio;
    if (r0 < q * r1) pick = 0;
    else if (r1 < q * r0) pick = 1;
    else if (c0 < q * c1 && r0 <= r1) pick = 0;
    else if (c1 < q * c0 && r1 <= r0) pick = 1;
    std::string views;
    for (int id : ref_ids) views += (views.empty() ? "" : ", ") + std::to_string(id);
    const std::string numbers =
        fmt("rotation %.3g deg vs %.3g deg, centre %.3g", r0 * kRadToDeg, r1 * kRadToDeg, c0) + fmt(" vs %.3g", c1);
    if (pick < 0) {
      unresolved("neighbouring views (" + views + ") do not decide: " + numbers);
      continue;
    }
    const PoseCandidate chosen = vp.candidates[pick];
    if (pick == 1) std::swap(vp.candidates[0], vp.candidates[1]);
    vp.T_world_cam = chosen.T_world_cam;
    vp.rms_px = chosen.rms_px;
    vp.ambiguous = false;
    vp.status = Status::kOk;
    vp.note = std::string("single tag, IPPE ambiguity resolved by neighbouring views (") + views +
              "), candidate " + std::to_string(pick) + " of 2 by rms: " + numbers;
  }
}

// ---------------------------------------------------------------------------
// initialise_intrinsics
//
// The fit takes one planar target per "image": each view's direct
// detections are grouped into planes (tags with known, coplanar poses) or
// used alone (no poses, tags of at least min_group_tag_px). Start: fx = fy =
// 0.8 width, centred principal point; k3 fixed, tangential terms zero.
// ---------------------------------------------------------------------------
IntrinsicsInit initialise_intrinsics(int width, int height, const std::vector<ViewDetections>& views,
                                     const std::vector<MarkerInfo>& markers) {
  return initialise_intrinsics(width, height, views, markers, PnpOptions{});
}

namespace {

// One planar target of the intrinsics fit.
struct Group {
  Points pts;  // in the frame of the group's first tag (z ~ 0)
  Vec3 normal_cam = Vec3::UnitZ();
  std::optional<Rigid3> T_cam_group;  // IPPE under the guess
};

// Each view's direct detections grouped into planes (tags with known,
// coplanar poses) or used alone (no poses, tags of at least
// min_group_tag_px, largest first); groups that are not well posed dropped.
std::vector<Group> planar_groups(const std::vector<ViewDetections>& views, const std::vector<MarkerInfo>& markers,
                                 const PnpOptions& options) {
  std::vector<Group> groups;
  for (const ViewDetections& view : views) {
    struct Item {
      const TagDetection* det;
      const MarkerInfo* marker;
    };
    std::vector<Item> posed, loose;
    std::set<const MarkerInfo*> seen;
    for (const TagDetection& det : view.tags) {
      const MarkerInfo* m = usable_marker(det, markers);
      if (!m || !seen.insert(m).second) continue;
      if (m->T_world_tag && finite_pose(*m->T_world_tag)) posed.push_back({&det, m});
      else if (std::sqrt(quad_area_px(det.corners)) >= options.min_group_tag_px) loose.push_back({&det, m});
    }
    // Greedy coplanar clusters: normal within coplanar_rad, centre within coplanar_mm of the plane.
    std::vector<bool> used(posed.size(), false);
    for (size_t a = 0; a < posed.size(); ++a) {
      if (used[a]) continue;
      used[a] = true;
      const Rigid3& T_world_a = *posed[a].marker->T_world_tag;
      const Rigid3 T_a_world = T_world_a.inverse();
      Group g;
      auto add = [&](const Item& it) {
        const Points p = tag_points(*it.det, it.marker->size, T_a_world * *it.marker->T_world_tag);
        g.pts.object.insert(g.pts.object.end(), p.object.begin(), p.object.end());
        g.pts.image.insert(g.pts.image.end(), p.image.begin(), p.image.end());
      };
      add(posed[a]);
      const Vec3 n_a = T_world_a.linear().col(2);
      for (size_t b = a + 1; b < posed.size(); ++b) {
        if (used[b]) continue;
        const Rigid3& T_world_b = *posed[b].marker->T_world_tag;
        const double cos_n = n_a.dot(T_world_b.linear().col(2));
        const double off_plane = std::abs(n_a.dot(T_world_b.translation() - T_world_a.translation()));
        if (cos_n > std::cos(options.coplanar_rad) && off_plane < 1e-3 * options.coplanar_mm) {
          used[b] = true;
          add(posed[b]);
        }
      }
      groups.push_back(std::move(g));
    }
    std::sort(loose.begin(), loose.end(), [](const Item& a, const Item& b) {
      return quad_area_px(a.det->corners) > quad_area_px(b.det->corners);
    });
    for (const Item& it : loose) {
      Group g;
      g.pts = tag_points(*it.det, it.marker->size, Rigid3::Identity());
      groups.push_back(std::move(g));
    }
  }
  groups.erase(std::remove_if(groups.begin(), groups.end(), [](const Group& g) { return !well_posed(g.pts); }),
               groups.end());
  return groups;
}

// Orientation of each plane in the camera (IPPE under the guess, stored in
// Group::normal_cam) and the distinct ones among them: Zhang's method needs
// planes seen at different angles.
std::vector<Vec3> distinct_orientations(std::vector<Group>& groups, const CameraModel& guess,
                                        const PnpOptions& options) {
  std::vector<Vec3> orientations;
  for (Group& g : groups) {
    try {
      std::vector<cv::Point3d> obj;
      std::vector<cv::Point2d> img;
      for (size_t i = 0; i < g.pts.object.size(); ++i) {
        obj.emplace_back(g.pts.object[i].x(), g.pts.object[i].y(), 0.0);
        img.emplace_back(g.pts.image[i].x(), g.pts.image[i].y());
      }
      cv::Mat rvec, tvec;
      if (cv::solvePnP(obj, img, camera_matrix(guess), dist_coeffs(guess), rvec, tvec, false, cv::SOLVEPNP_IPPE)) {
        g.T_cam_group = from_rvec_tvec(rvec, tvec);
        g.normal_cam = g.T_cam_group->linear().col(2);
      }
    } catch (const cv::Exception&) {
    }
    bool distinct = true;
    for (const Vec3& n : orientations)
      distinct &= std::acos(std::clamp(n.dot(g.normal_cam), -1.0, 1.0)) > options.distinct_plane_rad;
    if (distinct) orientations.push_back(g.normal_cam);
  }
  return orientations;
}

// A point of a planar group seen under intrinsics (fx, fy, cx, cy), radial
// distortion (k1, k2) and the group's pose (angle-axis, translation):
// the CameraModel projection with p1 = p2 = k3 = 0.
struct GroupPointCost {
  Vec3 X;
  Vec2 px;
  template <typename T>
  bool operator()(const T* intr, const T* k, const T* rot, const T* t, T* r) const {
    const T Xg[3] = {T(X.x()), T(X.y()), T(X.z())};
    T p[3];
    ceres::AngleAxisRotatePoint(rot, Xg, p);
    for (int i = 0; i < 3; ++i) p[i] += t[i];
    if (!(p[2] > T(0))) return false;
    const T x = p[0] / p[2], y = p[1] / p[2];
    const T s = x * x + y * y;
    const T f = T(1) + k[0] * s + k[1] * s * s;
    r[0] = intr[0] * x * f + intr[2] - px.x();
    r[1] = intr[1] * y * f + intr[3] - px.y();
    return true;
  }
};

// Intrinsics and (k1, k2) from the guess over an evenly spaced subset of the
// groups (which keeps the variety of views), each group's pose starting at
// its IPPE pose: Levenberg-Marquardt in Ceres on one parameter buffer.
// cv::calibrateCamera did this before, but it solves its normal equations
// through LAPACK (ATLAS here), whose kernels round differently with the
// alignment of the work arrays OpenCV allocates on the heap: the result
// changed in its 8th digit from run to run.
IntrinsicsInit calibrate_from_groups(const std::vector<Group>& groups, std::size_t orientations,
                                     const CameraModel& guess, const PnpOptions& options) {
  IntrinsicsInit out;
  out.camera = guess;
  std::vector<const Group*> chosen;
  const size_t n = groups.size(), cap = size_t(options.max_calibration_groups);
  for (size_t i = 0; i < std::min(n, cap); ++i)
    if (groups[n <= cap ? i : i * n / cap].T_cam_group) chosen.push_back(&groups[n <= cap ? i : i * n / cap]);
  // One buffer: intr (4), k (2), then per group angle-axis (3) and translation (3).
  std::vector<double> x(6 + 6 * chosen.size());
  double* intr = x.data();
  double* k = intr + 4;
  intr[0] = guess.fx, intr[1] = guess.fy, intr[2] = guess.cx, intr[3] = guess.cy;
  k[0] = guess.dist[0], k[1] = guess.dist[1];
  ceres::Problem problem;
  int points = 0;
  for (size_t g = 0; g < chosen.size(); ++g) {
    double* rot = x.data() + 6 + 6 * g;
    const Rigid3& T = *chosen[g]->T_cam_group;
    const Eigen::AngleAxisd aa(T.linear());
    for (int i = 0; i < 3; ++i) rot[i] = aa.angle() * aa.axis()[i], rot[3 + i] = T.translation()[i];
    for (size_t i = 0; i < chosen[g]->pts.object.size(); ++i, ++points)
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<GroupPointCost, 2, 4, 2, 3, 3>(
                                   new GroupPointCost{chosen[g]->pts.object[i], chosen[g]->pts.image[i]}),
                               nullptr, intr, k, rot, rot + 3);
  }
  if (points == 0) {
    out.note = "no planar group has a pose under the initial guess";
    return out;
  }
  ceres::Solver::Options sopt;
  sopt.linear_solver_type = ceres::DENSE_SCHUR;  // Eigen, no LAPACK
  sopt.max_num_iterations = 100;
  sopt.function_tolerance = 1e-14;
  sopt.gradient_tolerance = 1e-14;
  sopt.parameter_tolerance = 1e-12;
  sopt.num_threads = 1;
  sopt.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(sopt, &problem, &summary);
  const double rms = std::sqrt(2.0 * summary.final_cost / points);
  CameraModel cam = guess;
  cam.fx = intr[0], cam.fy = intr[1], cam.cx = intr[2], cam.cy = intr[3];
  cam.dist = {k[0], k[1], 0.0, 0.0, 0.0};
  bool finite = summary.IsSolutionUsable() && std::isfinite(rms) && std::isfinite(cam.fx) && std::isfinite(cam.fy) &&
                std::isfinite(cam.cx) && std::isfinite(cam.cy) && std::isfinite(cam.dist[0]) &&
                std::isfinite(cam.dist[1]) && cam.fx > 0 && cam.fy > 0;
  if (!finite) {
    out.status = Status::kIllConditioned;
    out.note = "the intrinsics fit returned non-finite or non-positive intrinsics; keeping the initial guess";
    return out;
  }
  out.camera = cam;
  out.rms_px = rms;
  out.status = rms <= options.max_intrinsics_rms_px ? Status::kOk : Status::kIllConditioned;
  out.note = std::to_string(chosen.size()) + " planar groups of " + std::to_string(groups.size()) + ", " +
             std::to_string(orientations) + " orientations" +
             (out.status == Status::kOk ? std::string() : fmt(", rms %.3g px above the limit", rms));
  return out;
}

IntrinsicsInit intrinsics_from_groups(int width, int height, const std::vector<ViewDetections>& views,
                                      const std::vector<MarkerInfo>& markers, const PnpOptions& options) {
  IntrinsicsInit out;
  if (width <= 0 || height <= 0) {
    out.note = "image size must be positive";
    return out;
  }
  const CameraModel guess = CameraModel::pinhole(width, height, 0.8 * width, 0.8 * width);
  out.camera = guess;
  std::vector<Group> groups = planar_groups(views, markers, options);
  const std::vector<Vec3> orientations = distinct_orientations(groups, guess, options);
  if (orientations.size() < 3) {
    out.note = "fewer than 3 differently oriented planar groups (" + std::to_string(groups.size()) +
               " groups, " + std::to_string(orientations.size()) + " orientations)";
    return out;
  }
  return calibrate_from_groups(groups, orientations.size(), guess, options);
}

}  // namespace

// Without map poses the groups are single tags (4 points each), which
// constrain the focal length weakly (about 8 % off in tests/calib/pnp_test.cpp).
// Iterating with planar groups from a layout estimated under these intrinsics
// was tried and made it worse (14 %): the layout absorbs the focal error.
IntrinsicsInit initialise_intrinsics(int width, int height, const std::vector<ViewDetections>& views,
                                     const std::vector<MarkerInfo>& markers, const PnpOptions& options) {
  options.Check();
  return intrinsics_from_groups(width, height, views, markers, options);
}

}  // namespace lfsim::calib
