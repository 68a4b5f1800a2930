// Mirror-array geometry (facets.h). Conventions: docs/conventions.md.
//
// ## Virtual camera of a facet
// A facet plane n . x = d reflects with M = [A, 2 d n; 0 1], A = I - 2 n n^T
// (det A = -1, A = A^T = A^-1). The real camera sees a world point X through
// the facet at q = project(K, T_cam_world * M * X) in the unflipped image.
// Flip the image in x, x' = W - 1 - x. In normalised coordinates that is
// x_n -> -x_n, i.e. the camera-frame point P -> F P with F = diag(-1, 1, 1).
// The Brown-Conrady model with (x, y) -> (-x, y):
//   x_d = x R + 2 p1 x y + p2 (r^2 + 2 x^2),  y_d = y R + p1 (r^2 + 2 y^2) + 2 p2 x y
// keeps x_d -> -x_d, y_d -> y_d exactly when p2 -> -p2 (R, p1 terms are even
// or odd as needed), and x' = W - 1 - (fx x_d + cx) = fx (-x_d) + (W - 1 - cx).
// So the flipped image is the image of the camera K' = flipped_intrinsics(K)
// (cx' = W - 1 - cx, p2' = -p2) at pose
//   T_virtual_world = F * T_cam_world * M,
// a proper rigid motion (det F = det A = -1). Inverting, with F = F^-1 and
// M = M^-1:  T_world_virtual = M * T_world_cam * F,  T_world_cam = M * T_world_virtual * F.
// The virtual camera sees the real tag directly (not mirrored), so the
// physical corner order is kept and the ordinary PnP machinery (IPPE_SQUARE
// corner order included) applies to the flipped corners.
//
// Takahashi et al. (CVPR 2012) call the mirror image of the camera itself,
// A * R_cam (left-handed), the virtual camera; ours is that composed with F,
// R_virtual = A R_cam F, so relative rotations between our virtual cameras are
// R_vi R_vj^T = A_i A_j, the same as theirs.
#include "lfsim/calib/facets.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>

#include <Eigen/Dense>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "lfsim/core/apriltag.h"
#include "lfsim/core/error.h"

namespace lfsim::calib {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kPi = 3.14159265358979323846;

// ---------------------------------------------------------------------------
// Thresholds (pixels unless stated). Documented here because they are the
// trade-offs of the heuristics below.
// ---------------------------------------------------------------------------
// Single-tag IPPE: the two solutions count as distinguishable only when the
// worse one's rms exceeds both 2x the better one and the better one + 0.5 px;
// below that, noise of a few tenths of a pixel can swap them.
constexpr double kIppeRatio = 2.0;
constexpr double kIppeMarginPx = 0.5;
// assign_facets, clustering: a detection joins a cluster when its corners
// reproject under the cluster's virtual camera within kJoinPx (adjacent facets
// of an aimed array differ by degrees, i.e. tens of pixels, so this is loose
// on purpose: a single-tag seed extrapolated to a distant tag is not exact),
// and a union of detections is one facet only when the multi-tag PnP of the
// union keeps the rms below kUnionPx.
constexpr double kJoinPx = 3.0;
constexpr double kUnionPx = 1.0;
// assign_facets with a nominal layout: the best plane must explain the tag
// within kLayoutMaxPx (a nominal layout can be off by a fraction of a degree:
// 2 * 0.5 deg * f ~ 15 px at f = 820) and be decisively better than the
// second best (second > kLayoutRatio * best + kLayoutMarginPx).
constexpr double kLayoutMaxPx = 30.0;
constexpr double kLayoutRatio = 2.0;
constexpr double kLayoutMarginPx = 1.0;
// Row grouping: consecutive cluster centroids (sorted by y) start a new row
// when their y gap exceeds this fraction of the typical facet pitch in the
// image (median nearest-neighbour centroid distance).
constexpr double kRowGapFraction = 0.5;
// camera_from_virtual_cameras: each normal is constrained by the axes of its
// relative rotations, weighted by the rotation angles. The second-smallest
// eigenvalue's square root (radians) measures how far those scaled axes span
// two directions; below this the normal is not determined (nearly parallel
// facets, or all normals in one plane).
constexpr double kMinAxisSpreadRad = 2.0 * kPi / 180.0;

const Mat3 kF = Vec3(-1, 1, 1).asDiagonal();

std::string fmt(double v, int precision = 3) {
  std::ostringstream s;
  s.precision(precision);
  s << v;
  return s.str();
}

// ---------------------------------------------------------------------------
// Pose solving on (world point, pixel) correspondences.
// ---------------------------------------------------------------------------
struct Correspondences {
  std::vector<Vec3> world;
  std::vector<Vec2> px;
};

bool known_pose(const std::vector<MarkerInfo>& markers, const TagDetection& det, const MarkerInfo** out) {
  const MarkerInfo* m = find_marker(markers, det.id, det.family);
  if (!m || !m->T_world_tag || !(m->size > 0)) return false;
  *out = m;
  return true;
}

Vec2 flip_px(const CameraModel& camera, const Vec2& q) { return Vec2(camera.width - 1 - q.x(), q.y()); }

// The tag's corners (world) and the detection's corners in the flipped image.
void add_mirrored(const CameraModel& camera, const MarkerInfo& m, const TagDetection& det, Correspondences* c) {
  const std::array<Vec3, 4> corners = tag_corners(m.size);
  for (int k = 0; k < 4; ++k) {
    c->world.push_back(*m.T_world_tag * corners[k]);
    c->px.push_back(flip_px(camera, det.corners[k]));
  }
}

double rms_px(const CameraModel& camera, const Rigid3& T_cam_world, const Correspondences& c) {
  if (c.world.empty()) return kInf;
  double sum = 0;
  for (size_t i = 0; i < c.world.size(); ++i) {
    const Vec3 p = T_cam_world * c.world[i];
    if (!(p.z() > 0)) return kInf;
    const Vec2 r = camera.project_unchecked(p) - c.px[i];
    sum += r.squaredNorm();
  }
  const double v = std::sqrt(sum / static_cast<double>(c.world.size()));
  return std::isfinite(v) ? v : kInf;
}

// Levenberg-Marquardt on the pose, update T <- exp(dw, dt) T:
//   p = R X + t,  dp/dw = -[p]x,  dp/dt = I,  dq/d(w,t) = dq_dp [-[p]x, I].
// OpenCV's SOLVEPNP_ITERATIVE stops at FLT_EPSILON; this converges to rounding.
void refine_pose(const CameraModel& camera, const Correspondences& c, Rigid3* T_cam_world) {
  if (c.world.size() < 3) return;
  double cost = rms_px(camera, *T_cam_world, c);
  if (!std::isfinite(cost)) return;
  cost *= cost;
  double lambda = 1e-6;
  for (int iter = 0; iter < 50; ++iter) {
    Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
    Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
    for (size_t i = 0; i < c.world.size(); ++i) {
      const Vec3 p = *T_cam_world * c.world[i];
      if (!(p.z() > 0)) return;
      const Vec2 r = camera.project_unchecked(p) - c.px[i];
      // dq_dp of the unchecked model (same formula as project's Jacobian).
      const double iz = 1.0 / p.z(), x = p.x() * iz, y = p.y() * iz;
      Mat2 dd_dxy;
      camera.distort(Vec2(x, y), &dd_dxy);
      Eigen::Matrix<double, 2, 3> dxy_dp;
      dxy_dp << iz, 0, -x * iz, 0, iz, -y * iz;
      Eigen::Matrix<double, 2, 3> dq_dp = dd_dxy * dxy_dp;
      dq_dp.row(0) *= camera.fx;
      dq_dp.row(1) *= camera.fy;
      Eigen::Matrix<double, 3, 6> dp_dx;
      dp_dx.leftCols<3>() << 0, p.z(), -p.y(), -p.z(), 0, p.x(), p.y(), -p.x(), 0;
      dp_dx.rightCols<3>() = Mat3::Identity();
      const Eigen::Matrix<double, 2, 6> J = dq_dp * dp_dx;
      H += J.transpose() * J;
      g += J.transpose() * r;
    }
    bool improved = false;
    for (int tries = 0; tries < 10 && !improved; ++tries) {
      Eigen::Matrix<double, 6, 6> Hd = H;
      Hd.diagonal() *= (1.0 + lambda);
      const Eigen::Matrix<double, 6, 1> step = -Hd.ldlt().solve(g);
      if (!step.allFinite()) return;
      Rigid3 T = Rigid3::Identity();
      T.linear() = so3_exp(step.head<3>());
      T.translation() = step.tail<3>();
      const Rigid3 candidate = T * *T_cam_world;
      double c2 = rms_px(camera, candidate, c);
      c2 *= c2;
      if (c2 <= cost) {
        const double gain = cost - c2;
        *T_cam_world = candidate;
        cost = c2;
        lambda = std::max(lambda * 0.1, 1e-12);
        improved = true;
        if (step.norm() < 1e-14 || gain <= 1e-30) return;
      } else {
        lambda *= 10;
      }
    }
    if (!improved) return;
  }
}

cv::Mat cv_K(const CameraModel& c) { return (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1); }
cv::Mat cv_dist(const CameraModel& c) {
  return (cv::Mat_<double>(1, 5) << c.dist[0], c.dist[1], c.dist[2], c.dist[3], c.dist[4]);
}
Rigid3 from_cv(const cv::Mat& rvec, const cv::Mat& tvec) {
  Rigid3 T = Rigid3::Identity();
  T.linear() = so3_exp(Vec3(rvec.at<double>(0), rvec.at<double>(1), rvec.at<double>(2)));
  T.translation() = Vec3(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
  return T;
}

struct Candidate {
  Rigid3 T_cam_world;  // here "cam" is the virtual camera
  double rms = kInf;
};

// Both IPPE_SQUARE solutions of one mirrored tag in the flipped camera,
// refined, best first.
std::vector<Candidate> single_tag_candidates(const CameraModel& flipped, const CameraModel& camera,
                                             const MarkerInfo& m, const TagDetection& det) {
  std::vector<Candidate> out;
  const std::array<Vec3, 4> corners = tag_corners(m.size);
  std::vector<cv::Point3d> obj;
  std::vector<cv::Point2d> img;
  for (int k = 0; k < 4; ++k) {
    obj.emplace_back(corners[k].x(), corners[k].y(), corners[k].z());
    const Vec2 q = flip_px(camera, det.corners[k]);
    if (!q.allFinite()) return out;
    img.emplace_back(q.x(), q.y());
  }
  std::vector<cv::Mat> rvecs, tvecs;
  try {
    cv::solvePnPGeneric(obj, img, cv_K(flipped), cv_dist(flipped), rvecs, tvecs, false, cv::SOLVEPNP_IPPE_SQUARE);
  } catch (const cv::Exception&) {
    return out;
  }
  Correspondences c;
  add_mirrored(camera, m, det, &c);
  const Rigid3 T_tag_world = m.T_world_tag->inverse();
  for (size_t s = 0; s < rvecs.size(); ++s) {
    Candidate cand;
    cand.T_cam_world = from_cv(rvecs[s], tvecs[s]) * T_tag_world;
    if (!cand.T_cam_world.matrix().allFinite()) continue;
    refine_pose(flipped, c, &cand.T_cam_world);
    cand.rms = rms_px(flipped, cand.T_cam_world, c);
    if (std::isfinite(cand.rms)) out.push_back(cand);
  }
  std::sort(out.begin(), out.end(), [](const Candidate& a, const Candidate& b) { return a.rms < b.rms; });
  // Refinement can carry the worse IPPE solution into the better one's basin:
  // then there is no second local minimum and no ambiguity.
  if (out.size() == 2 &&
      rotation_angle_between(out[0].T_cam_world.linear(), out[1].T_cam_world.linear()) < 1e-6 &&
      (out[0].T_cam_world.translation() - out[1].T_cam_world.translation()).norm() <
          1e-6 * (1 + out[0].T_cam_world.translation().norm()))
    out.pop_back();
  return out;
}

bool ippe_ambiguous(const std::vector<Candidate>& c) {
  return c.size() >= 2 && !(c[1].rms > kIppeRatio * c[0].rms && c[1].rms > c[0].rms + kIppeMarginPx);
}

// Multi-tag pose: best of SQPnP and the given starts, then refined.
Candidate multi_tag_pose(const CameraModel& flipped, const Correspondences& c, const std::vector<Rigid3>& starts) {
  std::vector<Rigid3> all = starts;
  if (c.world.size() >= 6) {
    std::vector<cv::Point3d> obj;
    std::vector<cv::Point2d> img;
    for (size_t i = 0; i < c.world.size(); ++i) {
      obj.emplace_back(c.world[i].x(), c.world[i].y(), c.world[i].z());
      img.emplace_back(c.px[i].x(), c.px[i].y());
    }
    try {
      cv::Mat rvec, tvec;
      if (cv::solvePnP(obj, img, cv_K(flipped), cv_dist(flipped), rvec, tvec, false, cv::SOLVEPNP_SQPNP)) {
        rvec.convertTo(rvec, CV_64F);
        tvec.convertTo(tvec, CV_64F);
        cv::solvePnP(obj, img, cv_K(flipped), cv_dist(flipped), rvec, tvec, true, cv::SOLVEPNP_ITERATIVE);
        const Rigid3 T = from_cv(rvec, tvec);
        if (T.matrix().allFinite()) all.push_back(T);
      }
    } catch (const cv::Exception&) {
    }
  }
  Candidate best;
  for (const Rigid3& T : all) {
    const double r = rms_px(flipped, T, c);
    if (r < best.rms) best = {T, r};
  }
  if (!std::isfinite(best.rms)) return best;
  refine_pose(flipped, c, &best.T_cam_world);
  best.rms = rms_px(flipped, best.T_cam_world, c);
  return best;
}

Vec2 tag_centre(const TagDetection& det) {
  return 0.25 * (det.corners[0] + det.corners[1] + det.corners[2] + det.corners[3]);
}
double tag_perimeter(const TagDetection& det) {
  double p = 0;
  for (int k = 0; k < 4; ++k) p += (det.corners[(k + 1) % 4] - det.corners[k]).norm();
  return std::isfinite(p) ? p : 0;
}

// Tags whose pose is unknown: the facet of the nearest assigned detection
// (tag centres in the image). Facet regions are contiguous in the image, so
// this errs only for a tag right at a facet border.
void assign_unknown_by_proximity(const std::vector<int>& unknown, std::vector<TagDetection>& detections) {
  for (int u : unknown) {
    double best = kInf;
    int facet = -1;
    const Vec2 cu = tag_centre(detections[u]);
    for (const TagDetection& d : detections) {
      if (!d.mirrored || d.facet < 0) continue;
      const double dist = (tag_centre(d) - cu).norm();
      if (dist < best) {
        best = dist;
        facet = d.facet;
      }
    }
    detections[u].facet = facet;
  }
}

// Symmetric 3x3 -> eigenvector of the largest eigenvalue.
Vec3 top_eigenvector(const Mat3& S) {
  Eigen::SelfAdjointEigenSolver<Mat3> es(0.5 * (S + S.transpose()));
  return es.eigenvectors().col(2);
}

// Nearest rotation (Frobenius) to a 3x3 matrix.
Mat3 project_to_so3(const Mat3& m) {
  Eigen::JacobiSVD<Mat3> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Mat3 D = Mat3::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1;
  return svd.matrixU() * D * svd.matrixV().transpose();
}

// Layout mode: each detection goes to the plane whose reflection explains it.
std::string assign_by_layout(const CameraModel& camera, const std::vector<MarkerInfo>& markers, int facet_count,
                             const std::vector<Plane>& layout, const Rigid3& T_world_cam,
                             std::vector<TagDetection>& detections) {
  std::vector<std::string> problems;
  if (static_cast<int>(layout.size()) != facet_count)
    return "nominal layout has " + std::to_string(layout.size()) + " planes for " + std::to_string(facet_count) +
           " facets; facets left unassigned";
  const Rigid3 T_cam_world = T_world_cam.inverse();
  std::vector<Mat4> M;
  for (const Plane& p : layout) M.push_back(T_cam_world.matrix() * reflection(p));
  std::vector<int> unknown;
  int unexplained = 0, ambiguous = 0;
  for (size_t i = 0; i < detections.size(); ++i) {
    TagDetection& det = detections[i];
    if (!det.mirrored) continue;
    const MarkerInfo* m = nullptr;
    if (!known_pose(markers, det, &m)) {
      unknown.push_back(static_cast<int>(i));
      continue;
    }
    const std::array<Vec3, 4> corners = tag_corners(m->size);
    double best = kInf, second = kInf;
    int best_f = -1;
    for (int f = 0; f < facet_count; ++f) {
      double sum = 0;
      for (int k = 0; k < 4 && std::isfinite(sum); ++k) {
        const Vec4 p = M[f] * (*m->T_world_tag * corners[k]).homogeneous();
        const std::optional<Vec2> q = camera.project(p.head<3>());
        sum = q ? sum + (*q - det.corners[k]).squaredNorm() : kInf;
      }
      const double rms = std::sqrt(sum / 4);
      if (!std::isfinite(rms)) continue;
      if (rms < best) {
        second = best;
        best = rms;
        best_f = f;
      } else if (rms < second) {
        second = rms;
      }
    }
    if (!(best < kLayoutMaxPx)) {
      ++unexplained;
    } else if (!(second > kLayoutRatio * best + kLayoutMarginPx)) {
      ++ambiguous;
    } else {
      det.facet = best_f;
    }
  }
  assign_unknown_by_proximity(unknown, detections);
  std::string note;
  if (unexplained)
    note += std::to_string(unexplained) + " mirrored detection(s) explained by no layout plane within " +
            fmt(kLayoutMaxPx) + " px; ";
  if (ambiguous)
    note += std::to_string(ambiguous) +
            " mirrored detection(s) explained about equally by two layout planes (coplanar facets?); ";
  if (!note.empty()) note += "those stay unassigned";
  return note;
}

}  // namespace

// ---------------------------------------------------------------------------
CameraModel flipped_intrinsics(const CameraModel& camera) {
  CameraModel f = camera;
  f.cx = camera.width - 1 - camera.cx;
  f.dist[3] = -camera.dist[3];
  return f;
}

// ---------------------------------------------------------------------------
namespace {

// Distance along the ray (origin o, unit direction u) to the planar convex
// quad c, or infinity when the ray misses it.
double ray_quad_distance(const Vec3& o, const Vec3& u, const std::array<Vec3, 4>& c) {
  const Vec3 n = (c[2] - c[0]).cross(c[3] - c[1]);
  const double denom = n.dot(u);
  if (!(std::abs(denom) > 1e-12 * n.norm())) return kInf;
  const double t = n.dot(c[0] - o) / denom;
  if (!(t > 0)) return kInf;
  const Vec3 x = o + t * u;
  // Inside: x on the same side of every edge (all cross products along n).
  for (int k = 0; k < 4; ++k)
    if ((c[(k + 1) % 4] - c[k]).cross(x - c[k]).dot(n) < 0) return kInf;
  return t;
}

}  // namespace

int facet_seen_at(const CameraModel& camera, const Rigid3& T_world_cam,
                  const std::vector<std::array<Vec3, 4>>& facet_corners_world, const Vec2& px) {
  const std::optional<Vec3> ray = camera.unproject(px);
  if (!ray || !ray->allFinite()) return -1;
  const Vec3 o = T_world_cam.translation();
  const Vec3 u = (T_world_cam.linear() * *ray).normalized();
  int best = -1;
  double nearest = kInf;
  for (std::size_t f = 0; f < facet_corners_world.size(); ++f) {
    const double t = ray_quad_distance(o, u, facet_corners_world[f]);
    if (t < nearest) nearest = t, best = static_cast<int>(f);
  }
  if (best < 0) return -1;
  // The reflected ray must leave the array without meeting another facet
  // (a neighbour tilted towards the scene hides part of what this one shows).
  const std::array<Vec3, 4>& c = facet_corners_world[best];
  const Vec3 n = (c[2] - c[0]).cross(c[3] - c[1]).normalized();
  const Vec3 r = u - 2 * u.dot(n) * n;
  const Vec3 p = o + nearest * u;
  for (std::size_t f = 0; f < facet_corners_world.size(); ++f)
    if (static_cast<int>(f) != best && std::isfinite(ray_quad_distance(p, r, facet_corners_world[f]))) return -1;
  return best;
}

FacetBorder facet_border_check(const CameraModel& camera, const Rigid3& T_world_cam,
                               const std::vector<std::array<Vec3, 4>>& facet_corners_world, const TagDetection& det,
                               int width_at_border, double margin_cells, double margin_px) {
  LFSIM_CHECK(width_at_border > 0 && margin_cells >= 0 && margin_px >= 0);
  // Tag-plane square (-1..1) -> image through the quad's homography (corner
  // order of tag_corners: (-,+), (+,+), (+,-), (-,-) in tag x, y).
  const std::array<cv::Point2f, 4> unit = {cv::Point2f(-1, 1), cv::Point2f(1, 1), cv::Point2f(1, -1),
                                           cv::Point2f(-1, -1)};
  std::array<cv::Point2f, 4> quad;
  for (int k = 0; k < 4; ++k) {
    if (!det.corners[k].allFinite()) return FacetBorder::kOutside;
    quad[k] = cv::Point2f(static_cast<float>(det.corners[k].x()), static_cast<float>(det.corners[k].y()));
  }
  const cv::Mat H = cv::getPerspectiveTransform(unit.data(), quad.data());
  if (H.empty() || !cv::checkRange(H)) return FacetBorder::kOutside;
  // The margin in cells, margin_px by the shortest side's cell; the square
  // (-1..1) covers width_at_border cells, so the grown one has half-width g.
  // The facets' image regions are convex but for the part a neighbour hides,
  // whose edge crosses the grown quad's outline: sampling the outline finds it.
  double side = kInf;
  for (int k = 0; k < 4; ++k) side = std::min(side, (det.corners[(k + 1) % 4] - det.corners[k]).norm());
  if (!(side > 0)) return FacetBorder::kOutside;
  const double cell_px = side / width_at_border;
  const double g = 1.0 + 2.0 * (margin_cells + margin_px / cell_px) / width_at_border;
  constexpr int kSamples = 16;  // per side of the grown quad
  std::vector<cv::Point2d> grown, mapped;
  for (int k = 0; k < 4; ++k)
    for (int s = 0; s < kSamples; ++s) {
      const double t = static_cast<double>(s) / kSamples;
      const cv::Point2d a(unit[k].x * g, unit[k].y * g), b(unit[(k + 1) % 4].x * g, unit[(k + 1) % 4].y * g);
      grown.push_back((1 - t) * a + t * b);
    }
  grown.emplace_back(0.0, 0.0);  // the centre, last
  cv::perspectiveTransform(grown, mapped, H);
  const auto seen = [&](const cv::Point2d& p) {
    return std::isfinite(p.x) && std::isfinite(p.y) &&
           facet_seen_at(camera, T_world_cam, facet_corners_world, Vec2(p.x, p.y)) == det.facet;
  };
  if (!seen(mapped.back())) return FacetBorder::kOutside;
  for (std::size_t i = 0; i + 1 < mapped.size(); ++i)
    if (!seen(mapped[i])) return FacetBorder::kCut;
  return FacetBorder::kInside;
}

Mat3 facet_plane_information(const CameraModel& camera, const Rigid3& T_world_cam,
                             const std::vector<MarkerInfo>& markers, const Plane& plane, const Vec3& centre,
                             const TagDetection& det, double sigma_px) {
  LFSIM_CHECK(sigma_px > 0);
  const MarkerInfo* m = nullptr;
  if (!known_pose(markers, det, &m)) return Mat3::Zero();
  const Vec3 n = plane.n.normalized();
  const Vec3 a = n.unitOrthogonal(), b = n.cross(a);
  const Vec3 c = centre - (n.dot(centre) - plane.d) * n;  // the centre on the plane
  const Rigid3 T_cam_world = T_world_cam.inverse();
  const std::array<Vec3, 4> corners = tag_corners(m->size);
  // The corners seen through the plane tilted by (ta, tb) about c and shifted by s.
  const auto project = [&](double ta, double tb, double s, std::array<Vec2, 4>* out) {
    const Vec3 nn = (n + ta * a + tb * b).normalized();
    const double d = nn.dot(c) + s;
    for (int k = 0; k < 4; ++k) {
      const Vec3 x = *m->T_world_tag * corners[k];
      const std::optional<Vec2> q = camera.project(T_cam_world * (x - 2 * (nn.dot(x) - d) * nn));
      if (!q || !q->allFinite()) return false;
      (*out)[k] = *q;
    }
    return true;
  };
  // Central differences; the steps move the corners by ~1e-3 px at 1 m.
  constexpr double kStep = 1e-6;
  Eigen::Matrix<double, 8, 3> J;
  for (int j = 0; j < 3; ++j) {
    const Vec3 e = kStep * Vec3::Unit(j);
    std::array<Vec2, 4> plus, minus;
    if (!project(e[0], e[1], e[2], &plus) || !project(-e[0], -e[1], -e[2], &minus)) return Mat3::Zero();
    for (int k = 0; k < 4; ++k) J.block<2, 1>(2 * k, j) = (plus[k] - minus[k]) / (2 * kStep);
  }
  return J.transpose() * J / (sigma_px * sigma_px);
}

namespace {

// The largest ratio over the three parameters of the sigma from `kept` to
// that from `all`; infinity when either does not determine the plane.
double sigma_growth(const Mat3& all, const Mat3& kept) {
  const Eigen::SelfAdjointEigenSolver<Mat3> ea(all), ek(kept);
  const double scale = ea.eigenvalues().maxCoeff();
  if (!(scale > 0) || !(ea.eigenvalues().minCoeff() > 1e-12 * scale) || !(ek.eigenvalues().minCoeff() > 1e-12 * scale))
    return kInf;
  const Vec3 va = all.inverse().diagonal(), vk = kept.inverse().diagonal();
  double g = 0;
  for (int j = 0; j < 3; ++j) g = std::max(g, std::sqrt(vk[j] / va[j]));
  return g;
}

}  // namespace

BorderExclusions choose_border_exclusions(const Mat3& all, const std::vector<Mat3>& cut, double max_growth) {
  LFSIM_CHECK(max_growth >= 1);
  BorderExclusions out;
  out.excluded.assign(cut.size(), false);
  Mat3 kept = all;
  for (std::size_t i = 0; i < cut.size(); ++i) {
    const double g = sigma_growth(all, kept - cut[i]);
    if (std::isfinite(g) && g <= max_growth) {
      kept -= cut[i];
      out.excluded[i] = true;
      out.growth = std::max(out.growth, g);
    } else {
      out.refused_growth = std::max(out.refused_growth, g);
    }
  }
  return out;
}

VirtualCamera estimate_virtual_camera(const CameraModel& camera, const std::vector<MarkerInfo>& markers,
                                      const std::vector<TagDetection>& detections, int facet) {
  VirtualCamera out;
  out.facet = facet;
  const CameraModel flipped = flipped_intrinsics(camera);
  Correspondences c;
  std::vector<const TagDetection*> used;
  std::vector<const MarkerInfo*> used_markers;
  for (const TagDetection& det : detections) {
    const MarkerInfo* m = nullptr;
    if (!det.mirrored || det.facet != facet || !known_pose(markers, det, &m)) continue;
    bool finite = true;
    for (const Vec2& q : det.corners) finite = finite && q.allFinite();
    if (!finite) continue;
    add_mirrored(camera, *m, det, &c);
    used.push_back(&det);
    used_markers.push_back(m);
  }
  out.tags = static_cast<int>(used.size());
  if (used.empty()) {
    out.note = "no mirrored detection of a tag with a known pose assigned to facet " + std::to_string(facet);
    return out;
  }
  if (used.size() == 1) {
    const std::vector<Candidate> cands = single_tag_candidates(flipped, camera, *used_markers[0], *used[0]);
    if (cands.empty()) {
      out.note = "single-tag IPPE failed";
      return out;
    }
    out.T_world_virtual = cands[0].T_cam_world.inverse();
    out.rms_px = cands[0].rms;
    out.status = Status::kOk;
    if (ippe_ambiguous(cands)) {
      out.status = Status::kIllConditioned;
      out.note = "single tag: the two IPPE solutions fit about equally (" + fmt(cands[0].rms) + " px vs " +
                 fmt(cands[1].rms) + " px); kept the lower, the caller may resolve";
    }
    return out;
  }
  // Multi-tag: start from SQPnP and from each tag's best IPPE solution.
  std::vector<Rigid3> starts;
  for (size_t t = 0; t < used.size() && t < 8; ++t) {
    const std::vector<Candidate> cands = single_tag_candidates(flipped, camera, *used_markers[t], *used[t]);
    for (const Candidate& cand : cands) starts.push_back(cand.T_cam_world);
  }
  const Candidate best = multi_tag_pose(flipped, c, starts);
  if (!std::isfinite(best.rms)) {
    out.note = "multi-tag PnP failed";
    return out;
  }
  out.T_world_virtual = best.T_cam_world.inverse();
  out.rms_px = best.rms;
  out.status = Status::kOk;
  return out;
}

// ---------------------------------------------------------------------------
// Plane from the real and the virtual camera.
//
// M = T_world_cam * F * T_world_virtual^-1, so the 3x3 part
// A = R_cam F R_virtual^T should be I - 2 n n^T and the centres satisfy
// c_virtual = M c_cam = c_cam - 2 (n . c_cam - d) n.
//  - Normal from the rotation: min_n |A - (I - 2 n n^T)|_F over unit n is the
//    top eigenvector of (I - sym(A)) / 2 (~ n n^T). Its error is half the
//    rotation error of the virtual camera.
//  - The centre difference c_cam - c_virtual would give n too, but with error
//    (lateral centre error) / |c_cam - c_virtual|; a PnP pose's lateral centre
//    error is about (distance to the tags) x (its rotation error), and the tags
//    are usually farther than the baseline 2 (n . c_cam - d), so the centre
//    direction is several times worse (tests print both) and useless when the
//    camera is close to the mirror. The centres are used only for the sign
//    (n towards the real camera: n . (c_cam - c_virtual) > 0) and for
//    d = n . (c_cam + c_virtual) / 2: the plane passes through the midpoint,
//    which is also the least-squares d of the translation 2 d n given n.
Plane plane_from_cameras(const Rigid3& T_world_cam, const Rigid3& T_world_virtual) {
  const Mat3 A = T_world_cam.linear() * kF * T_world_virtual.linear().transpose();
  Plane p;
  p.n = top_eigenvector(0.5 * (Mat3::Identity() - 0.5 * (A + A.transpose()))).normalized();
  const Vec3 c_cam = T_world_cam.translation(), c_virtual = T_world_virtual.translation();
  if (p.n.dot(c_cam - c_virtual) < 0) p.n = -p.n;
  p.d = p.n.dot(0.5 * (c_cam + c_virtual));
  return p;
}

// ---------------------------------------------------------------------------
// Real camera from virtual cameras alone (Takahashi, Nobuhara, Matsuyama 2012).
//
// R_vi = A_i R_cam F, so R_vi R_vj^T = A_i A_j: a product of two reflections,
// the rotation by 2 theta_ij about m_ij ~ n_i x n_j. Hence m_ij is orthogonal to
// n_i and n_j and n_i ~ m_ij x m_ik (their orthogonality constraint).
//  1. Normals: with w_ij = so3_log(R_vi R_vj^T) = 2 theta_ij m_ij, n_i is the
//     eigenvector of the smallest eigenvalue of S_i = sum_j w_ij w_ij^T (least
//     squares over all pairs instead of one triplet; weighting by the angle
//     squared is the inverse variance of the axis direction, whose error is
//     ~ sigma / angle). sqrt of the second-smallest eigenvalue says whether
//     the axes span two directions: if not (nearly parallel facets, or all
//     normals coplanar), n_i is undetermined -> kIllConditioned.
//  2. R_cam = proj_SO3(sum_i A_i R_vi F) (chordal mean), then alternate
//     n_i <- argmin |A_i - R_cam F R_vi^T|_F (as plane_from_cameras) and
//     R_cam <- chordal mean: block coordinate descent on
//     sum_i |R_vi - A_i R_cam F|_F^2, each step exact, so it cannot diverge.
//  3. Centres: c_vi = (I - 2 n_i n_i^T) c + 2 d_i n_i, 3N linear equations in
//     (c, d_1..d_N); each says c lies on the line through c_vi along n_i.
//     Least squares (rank-revealing, so a degenerate set gives no NaN).
//  4. Sign of each (n_i, d_i): n_i . c - d_i > 0 (towards the real camera).
MirrorOnlyEstimate camera_from_virtual_cameras(const std::vector<Rigid3>& T_world_virtual) {
  MirrorOnlyEstimate out;
  const int N = static_cast<int>(T_world_virtual.size());
  if (N < 3) {
    out.note = "mirror-only calibration needs >= 3 virtual cameras, got " + std::to_string(N);
    return out;
  }
  for (const Rigid3& T : T_world_virtual)
    if (!T.matrix().allFinite()) {
      out.note = "non-finite virtual camera pose";
      return out;
    }
  std::vector<Mat3> Rv(N);
  std::vector<Vec3> cv(N);
  for (int i = 0; i < N; ++i) {
    Rv[i] = T_world_virtual[i].linear();
    cv[i] = T_world_virtual[i].translation();
  }
  // 1. Normals from the relative rotation axes.
  std::vector<Vec3> n(N);
  double min_spread = kInf;
  int worst = 0;
  for (int i = 0; i < N; ++i) {
    Mat3 S = Mat3::Zero();
    for (int j = 0; j < N; ++j) {
      if (j == i) continue;
      const Vec3 w = so3_log(Rv[i] * Rv[j].transpose());
      S += w * w.transpose();
    }
    Eigen::SelfAdjointEigenSolver<Mat3> es(S);
    n[i] = es.eigenvectors().col(0);
    const double spread = std::sqrt(std::max(es.eigenvalues()(1), 0.0));
    if (spread < min_spread) {
      min_spread = spread;
      worst = i;
    }
  }
  // 2. Camera rotation, alternating with the normals.
  auto mean_rotation = [&] {
    Mat3 sum = Mat3::Zero();
    for (int i = 0; i < N; ++i) sum += (Mat3::Identity() - 2 * n[i] * n[i].transpose()) * Rv[i] * kF;
    return project_to_so3(sum);
  };
  Mat3 R_cam = mean_rotation();
  for (int iter = 0; iter < 100; ++iter) {
    double change = 0;
    for (int i = 0; i < N; ++i) {
      const Mat3 A = R_cam * kF * Rv[i].transpose();
      Vec3 ni = top_eigenvector(0.5 * (Mat3::Identity() - 0.5 * (A + A.transpose()))).normalized();
      if (ni.dot(n[i]) < 0) ni = -ni;
      change = std::max(change, (ni - n[i]).norm());
      n[i] = ni;
    }
    R_cam = mean_rotation();
    if (change < 1e-13) break;
  }
  // 3. Centre and offsets.
  Eigen::MatrixXd L = Eigen::MatrixXd::Zero(3 * N, 3 + N);
  Eigen::VectorXd b(3 * N);
  for (int i = 0; i < N; ++i) {
    L.block<3, 3>(3 * i, 0) = Mat3::Identity() - 2 * n[i] * n[i].transpose();
    L.block<3, 1>(3 * i, 3 + i) = 2 * n[i];
    b.segment<3>(3 * i) = cv[i];
  }
  const Eigen::VectorXd x = L.completeOrthogonalDecomposition().solve(b);
  const Vec3 c_cam = x.head<3>();
  out.T_world_cam = Rigid3::Identity();
  out.T_world_cam.linear() = R_cam;
  out.T_world_cam.translation() = c_cam;
  for (int i = 0; i < N; ++i) {
    Plane p;
    p.n = n[i];
    p.d = x(3 + i);
    if (p.n.dot(c_cam) - p.d < 0) {
      p.n = -p.n;
      p.d = -p.d;
    }
    out.planes.push_back(p);
  }
  if (!out.T_world_cam.matrix().allFinite() || !x.allFinite()) {
    out.T_world_cam = Rigid3::Identity();
    out.planes.assign(N, Plane{});
    out.status = Status::kIllConditioned;
    out.note = "degenerate mirror configuration (non-finite solution)";
    return out;
  }
  out.status = Status::kOk;
  if (min_spread < kMinAxisSpreadRad) {
    out.status = Status::kIllConditioned;
    out.note = "normal of virtual camera " + std::to_string(worst) +
               " is poorly determined: the relative rotation axes span only " +
               fmt(min_spread * 180 / kPi) + " deg in a second direction (need >= " +
               fmt(kMinAxisSpreadRad * 180 / kPi) +
               "); facets nearly parallel or all normals in one plane";
  }
  return out;
}

namespace {

// A mirrored detection of a tag with a known pose, with its single-tag
// virtual camera candidates and its correspondences.
struct MirroredItem {
  int det;  // index into the detections
  std::vector<Candidate> cands;
  Correspondences corr;
};

// Detections through one facet: one virtual camera.
struct Cluster {
  std::vector<int> items;     // indices into the items
  std::vector<Rigid3> poses;  // T_virtual_world: one, or a single tag's IPPE pair
  Correspondences corr;
};

Correspondences merged(const Correspondences& a, const Correspondences& b) {
  Correspondences u = a;
  u.world.insert(u.world.end(), b.world.begin(), b.world.end());
  u.px.insert(u.px.end(), b.px.begin(), b.px.end());
  return u;
}

// Greedily, biggest tags first (`items` in that order), a detection joins
// the cluster whose virtual camera reprojects it within kJoinPx (the union
// re-solved, below kUnionPx), or seeds a new one.
std::vector<Cluster> greedy_clusters(const CameraModel& flipped, const std::vector<MirroredItem>& items) {
  std::vector<Cluster> clusters;
  for (int t = 0; t < static_cast<int>(items.size()); ++t) {
    const MirroredItem& it = items[t];
    int best_c = -1;
    double best = kInf;
    Rigid3 best_pose;
    for (int k = 0; k < static_cast<int>(clusters.size()); ++k)
      for (const Rigid3& T : clusters[k].poses) {
        const double r = rms_px(flipped, T, it.corr);
        if (r < best) {
          best = r;
          best_c = k;
          best_pose = T;
        }
      }
    if (best_c >= 0 && best < kJoinPx) {
      Cluster& cl = clusters[best_c];
      Correspondences u = merged(cl.corr, it.corr);
      Candidate fit{best_pose, kInf};
      refine_pose(flipped, u, &fit.T_cam_world);
      fit.rms = rms_px(flipped, fit.T_cam_world, u);
      if (fit.rms < kUnionPx) {
        cl.items.push_back(t);
        cl.poses = {fit.T_cam_world};
        cl.corr = std::move(u);
        continue;
      }
    }
    Cluster cl;
    cl.items = {t};
    for (const Candidate& c : it.cands)
      if (c.rms < kUnionPx || cl.poses.empty()) cl.poses.push_back(c.T_cam_world);
    cl.corr = it.corr;
    clusters.push_back(std::move(cl));
  }
  return clusters;
}

// Clusters merged while the multi-tag PnP of a union keeps the rms below
// kUnionPx (this repairs a poor single-tag seed).
void merge_clusters(const CameraModel& flipped, std::vector<Cluster>& clusters) {
  for (bool again = true; again;) {
    again = false;
    for (size_t a = 0; a < clusters.size() && !again; ++a)
      for (size_t b = a + 1; b < clusters.size() && !again; ++b) {
        const Correspondences u = merged(clusters[a].corr, clusters[b].corr);
        std::vector<Rigid3> starts = clusters[a].poses;
        starts.insert(starts.end(), clusters[b].poses.begin(), clusters[b].poses.end());
        Candidate best{Rigid3::Identity(), kInf};
        for (Rigid3 T : starts) {
          refine_pose(flipped, u, &T);
          const double r = rms_px(flipped, T, u);
          if (r < best.rms) best = {T, r};
        }
        if (best.rms < kUnionPx) {
          clusters[a].items.insert(clusters[a].items.end(), clusters[b].items.begin(), clusters[b].items.end());
          clusters[a].poses = {best.T_cam_world};
          clusters[a].corr = u;
          clusters.erase(clusters.begin() + static_cast<long>(b));
          again = true;
        }
      }
  }
}

// Row-major numbering of the clusters by their centroids: order[f] is the
// cluster of facet f.
std::vector<int> row_major_order(const std::vector<Cluster>& clusters, const std::vector<MirroredItem>& items,
                                 const std::vector<TagDetection>& detections) {
  const int C = static_cast<int>(clusters.size());
  std::vector<Vec2> centroid(C, Vec2::Zero());
  for (int k = 0; k < C; ++k) {
    for (int t : clusters[k].items) centroid[k] += tag_centre(detections[items[t].det]);
    centroid[k] /= static_cast<double>(clusters[k].items.size());
  }
  std::vector<int> order(C);
  std::iota(order.begin(), order.end(), 0);
  if (C <= 1) return order;
  std::vector<double> nn;
  for (int a = 0; a < C; ++a) {
    double m = kInf;
    for (int b = 0; b < C; ++b)
      if (a != b) m = std::min(m, (centroid[a] - centroid[b]).norm());
    nn.push_back(m);
  }
  std::nth_element(nn.begin(), nn.begin() + C / 2, nn.end());
  const double gap = kRowGapFraction * nn[C / 2];
  std::sort(order.begin(), order.end(), [&](int a, int b) { return centroid[a].y() < centroid[b].y(); });
  std::vector<std::vector<int>> rows{{order[0]}};
  for (int k = 1; k < C; ++k) {
    if (centroid[order[k]].y() - centroid[order[k - 1]].y() > gap) rows.emplace_back();
    rows.back().push_back(order[k]);
  }
  order.clear();
  for (std::vector<int>& row : rows) {
    std::sort(row.begin(), row.end(), [&](int a, int b) { return centroid[a].x() < centroid[b].x(); });
    order.insert(order.end(), row.begin(), row.end());
  }
  return order;
}

}  // namespace

// ---------------------------------------------------------------------------
// Facet assignment.
//
// Without a layout: every mirrored detection of a tag with a known pose gets
// its single-tag virtual camera(s) (both IPPE solutions). Greedily, biggest
// tags first, a detection joins the cluster whose virtual camera reprojects
// its corners within kJoinPx (the cluster's pose is then re-solved as a
// multi-tag PnP of all members and must stay below kUnionPx), otherwise it
// seeds a new cluster. Then clusters are merged while the multi-tag PnP of a
// union keeps the rms below kUnionPx (this repairs a poor single-tag seed).
// Detections through the same facet share one virtual camera; through
// different, non-coplanar facets they cannot. Coplanar facets (a flat array)
// share one virtual camera and are indistinguishable by geometry: they merge.
//
// With a nominal layout but no camera pose and a facet without tags, the
// camera pose is estimated from the groups' virtual cameras
// (camera_from_virtual_cameras, needs >= 3 groups) and the layout matching
// below is used.
//
// Numbering: cluster centroids (mean tag centre, unflipped image: the camera's
// view) sorted by y; a y gap above kRowGapFraction x the typical centroid
// pitch starts a new row; rows sorted by x. This is the row-major, top-left
// first order of docs/dataset.md, provided the array's rows run roughly
// horizontally in the image. It is only meaningful when there is one cluster
// per facet: with fewer (a facet shows no tag) the empty facet cannot be
// identified, with more the grouping failed. Both cases return a note and
// leave every mirrored detection of the image at -1 rather than guessing a
// shifted numbering; a nominal layout with the camera pose resolves them.
std::string assign_facets(const CameraModel& camera, const std::vector<MarkerInfo>& markers, int facet_count,
                          const std::vector<Plane>& nominal_layout, const std::optional<Rigid3>& T_world_cam,
                          std::vector<TagDetection>& detections) {
  for (TagDetection& d : detections)
    if (d.mirrored) d.facet = -1;
  if (facet_count <= 0) return "no facets";
  if (!nominal_layout.empty() && T_world_cam)
    return assign_by_layout(camera, markers, facet_count, nominal_layout, *T_world_cam, detections);

  const CameraModel flipped = flipped_intrinsics(camera);
  std::vector<MirroredItem> items;
  std::vector<int> unknown;
  int failed = 0;
  for (size_t i = 0; i < detections.size(); ++i) {
    const TagDetection& det = detections[i];
    if (!det.mirrored) continue;
    const MarkerInfo* m = nullptr;
    if (!known_pose(markers, det, &m)) {
      unknown.push_back(static_cast<int>(i));
      continue;
    }
    MirroredItem it{static_cast<int>(i), single_tag_candidates(flipped, camera, *m, det), {}};
    if (it.cands.empty()) {
      ++failed;
      continue;
    }
    add_mirrored(camera, *m, det, &it.corr);
    items.push_back(std::move(it));
  }
  if (items.empty()) return unknown.empty() ? "" : "no mirrored detection of a tag with a known pose";
  std::sort(items.begin(), items.end(), [&](const MirroredItem& a, const MirroredItem& b) {
    return tag_perimeter(detections[a.det]) > tag_perimeter(detections[b.det]);
  });
  std::vector<Cluster> clusters = greedy_clusters(flipped, items);
  merge_clusters(flipped, clusters);

  const int C = static_cast<int>(clusters.size());
  std::string prefix = failed ? std::to_string(failed) + " mirrored detection(s) had no IPPE solution; " : "";
  if (C != facet_count && !nominal_layout.empty() && C >= 3) {
    // A layout without the camera pose: the pose from the groups' virtual
    // cameras alone (Takahashi), then the layout decides which facet is empty.
    std::vector<Rigid3> T_world_virtual;
    for (const Cluster& cl : clusters) T_world_virtual.push_back(cl.poses.front().inverse());
    const MirrorOnlyEstimate est = camera_from_virtual_cameras(T_world_virtual);
    if (est.status == Status::kOk) {
      const std::string note =
          assign_by_layout(camera, markers, facet_count, nominal_layout, est.T_world_cam, detections);
      if (note.empty()) return prefix.empty() ? prefix : prefix.substr(0, prefix.size() - 2);
      for (TagDetection& d : detections)
        if (d.mirrored) d.facet = -1;
      prefix += "layout matching with the mirror-only camera pose failed: " + note + "; ";
    }
  }
  if (C != facet_count) {
    std::string note = prefix + "cannot number facets: " + std::to_string(C) + " group(s) of mirrored tags for " +
                       std::to_string(facet_count) + " facets";
    note += C < facet_count ? " (a facet shows no tag with a known pose, or coplanar facets merged)"
                            : " (the grouping by virtual camera failed)";
    note += "; give a nominal layout and the camera pose; facets left unassigned";
    return note;
  }
  const std::vector<int> order = row_major_order(clusters, items, detections);
  for (int f = 0; f < C; ++f)
    for (int t : clusters[order[f]].items) detections[items[t].det].facet = f;
  assign_unknown_by_proximity(unknown, detections);
  if (!prefix.empty()) prefix.resize(prefix.size() - 2);
  return prefix;
}

}  // namespace lfsim::calib
