// The gate without truth (docs/lightfield.md "The gate"): each view's pose
// covariance turned into the pixel error it causes for points of the focal
// plane, at the image centre and corners (or a mirror view's facet corners).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

#include <Eigen/Eigenvalues>

#include "capture_internal.h"
#include "lfsim/core/error.h"
#include "lfsim/formats/calibration.h"
#include "lfsim/lightfield/capture.h"

namespace lfsim::lightfield {

namespace fs = std::filesystem;

namespace {

Mat3 skew(const Vec3& a) {
  Mat3 m;
  m << 0, -a.z(), a.y(), a.z(), 0, -a.x(), -a.y(), a.x(), 0;
  return m;
}

// The pixels whose focal-plane points are checked, in the stored image: the
// centre and the four corner pixels, or a mirror view's facet polygon
// (its vertices and their mean).
std::vector<Vec2> probe_pixels(const PosedView& v) {
  std::vector<Vec2> px;
  if (!v.mask.empty()) {
    Vec2 mean = Vec2::Zero();
    for (const Vec2& q : v.mask) {
      px.push_back(q);
      mean += q;
    }
    px.push_back(mean / double(v.mask.size()));
    return px;
  }
  const double W = v.camera.width - 1, H = v.camera.height - 1;
  return {{W / 2, H / 2}, {0, 0}, {W, 0}, {W, H}, {0, H}};
}

struct FocalDepth {
  double metres = 2;
  std::string source = "default (nothing known of the scene)";
};

// --focal-depth, else the mean depth along the optical axes of the scene
// points in front of the views, else the middle of the depth range, else 2 m.
FocalDepth gate_focal_depth(const Capture& cap, std::optional<double> option) {
  if (option) return {*option, "option"};
  double sum = 0;
  std::size_t n = 0;
  for (const PosedView& v : cap.views) {
    const Rigid3 T_cam_world = v.T_world_cam.inverse();
    for (const Vec3& x : cap.scene_points) {
      const double z = (T_cam_world * x).z();
      if (z > 0) {
        sum += z;
        ++n;
      }
    }
  }
  if (n > 0) return {sum / double(n), "mean depth of the scene points"};
  if (cap.depth_range) return {0.5 * ((*cap.depth_range)[0] + (*cap.depth_range)[1]), "middle of the depth range"};
  return {};
}

// The photo's pose uncertainty and, for a mirror view, its facet plane's.
struct Uncertain {
  CameraModel photo_camera;  // the camera of the unflipped photo
  Rigid3 T_world_photo = Rigid3::Identity();
  formats::Mat6 pose_covariance = formats::Mat6::Zero();
  std::optional<formats::Plane> plane;
  Eigen::Matrix4d plane_covariance = Eigen::Matrix4d::Zero();
};

}  // namespace

namespace detail {

std::optional<double> ray_error_px(const CameraModel& camera, const Rigid3& T_world_cam, const formats::Mat6& covariance,
                                   const std::vector<Vec3>& points, const formats::Plane* plane,
                                   const Eigen::Matrix4d* plane_covariance) {
  const Mat3 Rt = T_world_cam.linear().transpose();
  const Vec3 c = T_world_cam.translation();
  double worst = 0;
  for (const Vec3& P : points) {
    // The photo sees P directly, or through the mirror at its image M P.
    Vec3 X = P;
    double s = 0;
    if (plane) {
      s = plane->n.dot(P) - plane->d;
      X = P - 2 * s * plane->n;
    }
    Eigen::Matrix<double, 2, 3> dq_dp;
    if (!camera.project(Rt * (X - c), &dq_dp)) return std::nullopt;
    // p = R^T Exp(-omega) (X - c - v): dp/domega = R^T [X - c]x, dp/dv = -R^T.
    Eigen::Matrix<double, 2, 6> J;
    J.leftCols<3>() = dq_dp * Rt * skew(X - c);
    J.rightCols<3>() = -dq_dp * Rt;
    Mat2 S = J * covariance * J.transpose();
    if (plane) {
      // X = P - 2 (n.P - d) n: dX/dn = -2 (n P^T + s I), dX/dd = 2 n.
      Eigen::Matrix<double, 3, 4> dX;
      dX.leftCols<3>() = -2 * (plane->n * P.transpose() + s * Mat3::Identity());
      dX.col(3) = 2 * plane->n;
      const Eigen::Matrix<double, 2, 4> Jp = dq_dp * Rt * dX;
      S += Jp * *plane_covariance * Jp.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Mat2> es(0.5 * (S + S.transpose()), Eigen::EigenvaluesOnly);
    const double lmax = es.eigenvalues()(1);
    if (!std::isfinite(lmax)) return std::nullopt;
    worst = std::max(worst, std::sqrt(std::max(0.0, lmax)));
  }
  return worst;
}

}  // namespace detail

namespace {

std::string px_text(double v) {
  char b[64];
  std::snprintf(b, sizeof b, v < 0.01 ? "%.2g" : "%.3f", v);
  return b;
}

// The uncertainty of view v, or a reason why it has none.
std::optional<Uncertain> uncertainty_of(const PosedView& v, const formats::Calibration& cal,
                                        const std::map<std::string, const formats::ViewEstimate*>& views,
                                        std::string* why) {
  const auto it = views.find(v.facet >= 0 ? v.photo : v.name);
  if (it == views.end() || !it->second->T_world_cam) {
    *why = "no calibrated pose";
    return std::nullopt;
  }
  if (!it->second->covariance) {
    *why = "no pose covariance (null: undetermined)";
    return std::nullopt;
  }
  Uncertain u;
  u.photo_camera = cal.camera.model;
  u.T_world_photo = *it->second->T_world_cam;
  u.pose_covariance = *it->second->covariance;
  if (v.facet >= 0) {
    const formats::FacetEstimate* f = nullptr;
    for (const formats::FacetEstimate& e : cal.facets)
      if (e.id == v.facet) f = &e;
    if (!f || !f->plane) {
      *why = "facet " + std::to_string(v.facet) + " has no calibrated plane";
      return std::nullopt;
    }
    if (!f->covariance) {
      *why = "facet " + std::to_string(v.facet) + " has no plane covariance (null: undetermined)";
      return std::nullopt;
    }
    u.plane = *f->plane;
    u.plane_covariance = *f->covariance;
  }
  return u;
}

}  // namespace

CovarianceGate covariance_gate(const fs::path& dataset, const fs::path& calibration, double max_ray_error_px,
                               std::optional<double> focal_depth, Capture& capture) {
  LFSIM_CHECK(max_ray_error_px > 0);
  const fs::path file = calibration.empty() ? dataset / "calibration.json" : calibration;
  const formats::Calibration cal = formats::read_calibration(file);
  std::map<std::string, const formats::ViewEstimate*> by_name;
  for (const formats::ViewEstimate& v : cal.views) by_name[v.name] = &v;

  const FocalDepth fd = gate_focal_depth(capture, focal_depth);
  CovarianceGate g;
  Json views = Json::array();
  for (const PosedView& v : capture.views) {
    std::string why;
    std::optional<double> err;
    if (const std::optional<Uncertain> u = uncertainty_of(v, cal, by_name, &why)) {
      // The focal-plane points seen at the probe pixels (z = depth in this view's frame).
      std::vector<Vec3> points;
      for (const Vec2& q : probe_pixels(v)) {
        const std::optional<Vec2> xy = v.camera.unproject_normalized(q);
        if (!xy) continue;  // beyond the valid radius: no ray there
        points.push_back(v.T_world_cam * Vec3(xy->x() * fd.metres, xy->y() * fd.metres, fd.metres));
      }
      err = points.empty() ? std::nullopt
                           : detail::ray_error_px(u->photo_camera, u->T_world_photo, u->pose_covariance, points,
                                                  u->plane ? &*u->plane : nullptr, &u->plane_covariance);
      if (!err) why = "the covariance gives no finite ray error (a focal-plane point does not project)";
    }
    const bool passed = err && *err <= max_ray_error_px;
    Json jv{{"name", v.name}, {"ray_error_px", err ? Json(*err) : Json(nullptr)}, {"passed", passed}};
    if (!why.empty()) jv["note"] = why;
    views.push_back(jv);
    if (err) g.worst_px = std::max(g.worst_px, *err);
    if (!passed) {
      g.passed = false;
      g.refused.push_back(v.name + ": " +
                          (err ? "ray error " + px_text(*err) + " px > " + px_text(max_ray_error_px) + " px" : why));
    }
  }
  capture.gate = Json{{"type", "covariance"},
                      {"calibration", file.string()},
                      {"max_ray_error_px", max_ray_error_px},
                      {"focal_depth_m", fd.metres},
                      {"focal_depth_source", fd.source},
                      {"views", views},
                      {"passed", g.passed}};
  char b[256];
  std::snprintf(b, sizeof b, "at the focal depth %.3f m (%s), ", fd.metres, fd.source.c_str());
  g.summary = "gate: pose covariances of " + file.filename().string() + " " + b +
              (g.passed ? "every view's ray error is at most " + px_text(g.worst_px) + " px (limit " +
                              px_text(max_ray_error_px) + " px)"
                        : std::to_string(g.refused.size()) + " of " + std::to_string(capture.views.size()) +
                              " views over the limit " + px_text(max_ray_error_px) + " px or undetermined");
  return g;
}

}  // namespace lfsim::lightfield
