// calibration.json writer and overlay images.
#include "output.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>

#include <Eigen/Eigenvalues>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "lfsim/core/apriltag.h"
#include "lfsim/core/error.h"
#include "lfsim/core/json.h"

namespace lfsim::calib {

namespace fs = std::filesystem;

namespace {

constexpr double kRadToDeg = 180.0 / M_PI;

// Covariances and sigmas are written to 10 significant digits. Their last
// bits are not reproducible: with identical inputs and a single-threaded
// solve they still differed between a 1- and a 2-thread run under load
// (tests/calib/pipeline_test.cpp, ThreadCountDoesNotChangeTheCalibration),
// while every pose agreed to the bit. Ten digits is far beyond what an
// uncertainty means and keeps calibration.json bit-identical.
double stated(double x) {
  if (!std::isfinite(x) || x == 0) return 0.0;
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", x);
  return std::strtod(buf, nullptr);
}

template <int N>
Json matrix_json(const Eigen::Matrix<double, N, N>& m) {
  Json rows = Json::array();
  for (int i = 0; i < N; ++i) {
    Json r = Json::array();
    for (int k = 0; k < N; ++k) r.push_back(stated(m(i, k)));
    rows.push_back(r);
  }
  return rows;
}

// Largest standard deviation of a symmetric block (worst direction, mrcal style).
double worst_sigma(const Eigen::MatrixXd& block) {
  if (!block.allFinite()) return 0;
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(block);
  return std::sqrt(std::max(0.0, es.eigenvalues().maxCoeff()));
}

Json vec_json(const Vec2& v) { return Json::array({v.x(), v.y()}); }
Json vec_json(const Vec3& v) { return Json::array({v.x(), v.y(), v.z()}); }

// Pixel where the estimate puts corner k of a detection (nullopt: no projection).
std::optional<Vec2> reprojection(const CalibrationState& st, std::size_t view, const TagDetection& d, int k) {
  const BundleResult& ba = *st.bundle;
  const int vs = st.view_slot[view];
  if (vs < 0 || ba.status == Status::kInsufficient) return std::nullopt;
  int m = -1;
  for (std::size_t i = 0; i < st.markers.size(); ++i)
    if (st.markers[i].id == d.id && st.markers[i].family == d.family) m = static_cast<int>(i);
  if (m < 0 || st.tag_slot[m] < 0) return std::nullopt;
  Vec3 X = ba.T_world_tag[st.tag_slot[m]] * tag_corners(st.markers[m].size)[k];
  if (d.mirrored) {
    if (d.facet < 0 || st.facet_slot[d.facet] < 0) return std::nullopt;
    const Plane& p = ba.facets[st.facet_slot[d.facet]];
    X = X - 2.0 * (p.n.dot(X) - p.d) * p.n;
  }
  return ba.camera.project(ba.T_world_cam[vs].inverse() * X);
}

}  // namespace

void write_calibration_json(const CalibrationState& st, const fs::path& path, const StageTimes& times) {
  const Dataset& ds = *st.dataset;
  const BundleResult& ba = *st.bundle;
  const bool solved = ba.status != Status::kInsufficient;
  Json j;
  j["format"] = "lfsim-calibration";
  j["version"] = 1;

  Json cam = to_json(st.camera);
  cam["estimated"] = st.intrinsics_estimated;
  if (st.intrinsics_estimated) cam["status"] = status_name(solved ? st.intrinsics_status : Status::kInsufficient);
  if (st.intrinsics_estimated && solved) {
    cam["covariance"] = matrix_json<9>(ba.camera_covariance);
    const char* names[9] = {"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"};
    Json sig;
    for (int i = 0; i < 9; ++i) sig[names[i]] = stated(std::sqrt(std::max(0.0, ba.camera_covariance(i, i))));
    cam["sigma"] = sig;
    cam["covariance_order"] = Json::array({"fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3"});
  }
  if (!st.intrinsics_note.empty()) cam["note"] = st.intrinsics_note;
  j["camera"] = cam;

  if (st.layout_estimated) {
    j["gauge"] = {{"type", "tag"}, {"tag", st.gauge_tag_id},
                  {"note", "marker map without poses: tag " + std::to_string(st.gauge_tag_id) +
                               " defines the world frame (T_world_tag = identity); " + st.layout_note}};
  } else {
    j["gauge"] = {{"type", "marker_map"}, {"note", "world frame of the marker map in dataset.json"}};
  }

  Json views = Json::array();
  for (std::size_t v = 0; v < ds.views.size(); ++v) {
    const int vs = st.view_slot[v];
    Json jv{{"name", ds.views[v].name}};
    Status status = st.poses[v].status;
    std::string note = st.poses[v].note;
    if (!st.view_notes[v].empty()) note += (note.empty() ? "" : "; ") + st.view_notes[v];
    if (vs >= 0 && solved) {
      status = ba.view_status[vs] == Status::kOk ? status : ba.view_status[vs];
      const Mat6& c = ba.view_covariance[vs];
      jv["T_world_cam"] = to_json(Mat4(ba.T_world_cam[vs].matrix()));
      jv["covariance"] = matrix_json<6>(c);
      jv["covariance_convention"] = "delta = (omega rad, v m), world frame: R_true = Exp(omega) R_est, c_true = c_est + v";
      jv["sigma_rotation_deg"] = stated(worst_sigma(c.topLeftCorner<3, 3>()) * kRadToDeg);
      jv["sigma_position_mm"] = stated(worst_sigma(c.bottomRightCorner<3, 3>()) * 1e3);
      jv["rms_px"] = ba.view_rms_px[vs];
    } else {
      if (status == Status::kOk) status = Status::kInsufficient;
      jv["T_world_cam"] = nullptr;
      jv["covariance"] = nullptr;
      if (note.empty()) note = "no pose: not enough observations";
    }
    jv["status"] = status_name(status);
    jv["tags_used"] = st.poses[v].tags;
    if (st.poses[v].ambiguous) jv["ippe_ambiguous"] = true;
    if (!note.empty()) jv["note"] = note;
    views.push_back(jv);
  }
  j["views"] = views;

  if (st.layout_estimated) {
    Json tags = Json::array();
    for (std::size_t i = 0; i < st.markers.size(); ++i) {
      Json jt{{"id", st.markers[i].id}, {"family", st.markers[i].family}, {"size", st.markers[i].size}};
      const int ts = st.tag_slot[i];
      if (ts >= 0 && solved) {
        jt["T_world_tag"] = to_json(Mat4(ba.T_world_tag[ts].matrix()));
        jt["covariance"] = matrix_json<6>(ba.tag_covariance[ts]);
        jt["status"] = st.markers[i].id == st.gauge_tag_id ? "gauge" : "ok";
      } else {
        jt["T_world_tag"] = nullptr;
        jt["status"] = status_name(Status::kInsufficient);
        jt["note"] = "never detected";
      }
      tags.push_back(jt);
    }
    j["tags"] = tags;
  }

  Json facets = Json::array();
  for (int f = 0; f < ds.facet_count; ++f) {
    Json jf{{"id", f}};
    const int fs_ = st.facet_slot[f];
    if (fs_ >= 0 && solved) {
      const Plane& p = ba.facets[fs_];
      jf["n"] = vec_json(p.n);
      jf["d"] = p.d;
      jf["covariance"] = matrix_json<4>(ba.facet_covariance[fs_]);
      jf["covariance_order"] = Json::array({"nx", "ny", "nz", "d"});
      const Eigen::Matrix3d cn = ba.facet_covariance[fs_].topLeftCorner<3, 3>();
      jf["sigma_normal_deg"] = stated(worst_sigma(cn) * kRadToDeg);
      jf["sigma_offset_mm"] = stated(std::sqrt(std::max(0.0, ba.facet_covariance[fs_](3, 3))) * 1e3);
      jf["status"] = status_name(ba.facet_status[fs_]);
      if (ba.facet_status[fs_] == Status::kInsufficient) {
        jf.erase("covariance");
        jf.erase("sigma_normal_deg");
        jf.erase("sigma_offset_mm");
      }
    } else {
      jf["n"] = nullptr;
      jf["d"] = nullptr;
      jf["status"] = status_name(Status::kInsufficient);
    }
    if (!st.facet_notes[f].empty()) jf["note"] = st.facet_notes[f];
    facets.push_back(jf);
  }
  if (ds.facet_count > 0) j["facets"] = facets;

  Json dets = Json::array();
  for (std::size_t v = 0; v < st.detections->size(); ++v)
    for (const TagDetection& d : (*st.detections)[v].tags) {
      Json c = Json::array(), cl = Json::array(), rp = Json::array();
      for (int k = 0; k < 4; ++k) {
        c.push_back(vec_json(d.corners[k]));
        cl.push_back(vec_json(d.corners_library[k]));
        const auto q = reprojection(st, v, d, k);
        rp.push_back(q ? vec_json(*q) : Json(nullptr));
      }
      dets.push_back({{"view", ds.views[v].name}, {"tag", d.id}, {"family", d.family}, {"mirrored", d.mirrored},
                      {"facet", d.facet >= 0 ? Json(d.facet) : Json(nullptr)}, {"corners_px", c},
                      {"library_corners_px", cl}, {"reprojected_px", rp}, {"refined", d.refined},
                      {"hamming", d.hamming}, {"decision_margin", d.decision_margin},
                      {"used", !d.rejected && static_cast<bool>(reprojection(st, v, d, 0))},
                      {"rejected_as_outlier", d.rejected}});
    }
  j["detections"] = dets;

  j["solver"] = {{"status", status_name(ba.status)}, {"message", ba.message},      {"rms_px", ba.rms_px},
                 {"sigma_px", ba.sigma_px},           {"iterations", ba.iterations}, {"residuals", ba.residuals},
                 {"parameters", ba.parameters},       {"loss", st.bundle_options.loss},
                 {"loss_scale_px", st.bundle_options.loss_scale_px},
                 {"derivatives", st.bundle_options.analytic_derivatives ? "analytic" : "automatic"},
                 {"noise_model", st.noise_model},
                 {"estimated", {{"intrinsics", st.bundle_options.estimate_intrinsics},
                                {"tags", st.bundle_options.estimate_tags},
                                {"facets", st.bundle_options.estimate_facets}}}};
  j["detector"] = {{"family", st.detector.family}, {"decimate", st.detector.decimate}, {"sigma", st.detector.sigma},
                   {"max_hamming", st.detector.max_hamming}, {"mirrored", st.detector.mirrored},
                   {"refine", st.detector.refine}};
  j["times_s"] = {{"load", times.load},     {"detection", times.detection}, {"pnp", times.pnp},
                  {"intrinsics", times.intrinsics}, {"bundle_adjustment", times.bundle}, {"facets", times.facets},
                  {"write", times.write}};
  fs::create_directories(path.parent_path().empty() ? fs::path(".") : path.parent_path());
  write_json_file_atomic(path, j);
}

void write_overlays(const CalibrationState& st, const fs::path& folder, double gain) {
  fs::create_directories(folder);
  const Dataset& ds = *st.dataset;
  for (std::size_t v = 0; v < ds.views.size(); ++v) {
    cv::Mat img = cv::imread(ds.views[v].image.string(), cv::IMREAD_COLOR);
    if (img.empty()) continue;
    if (img.depth() != CV_8U) img.convertTo(img, CV_8U, 1.0 / 257);
    // Dim the photo so the marks stand out.
    img = img * 0.6;
    const int shift = 4, one = 1 << shift;
    auto P = [&](const Vec2& q) { return cv::Point(static_cast<int>(std::lround((q.x()) * one)),
                                                   static_cast<int>(std::lround((q.y()) * one))); };
    for (const TagDetection& d : (*st.detections)[v].tags) {
      const cv::Scalar det_colour = d.mirrored ? cv::Scalar(255, 0, 255) : cv::Scalar(0, 255, 0);
      for (int k = 0; k < 4; ++k)
        cv::line(img, P(d.corners[k]), P(d.corners[(k + 1) % 4]), det_colour, 1, cv::LINE_AA, shift);
      for (int k = 0; k < 4; ++k) {
        cv::circle(img, P(d.corners[k]), 3 * one, det_colour, 1, cv::LINE_AA, shift);
        if (const auto q = reprojection(st, v, d, k)) {
          const Vec2 tip = d.corners[k] + gain * (*q - d.corners[k]);
          cv::line(img, P(d.corners[k]), P(tip), cv::Scalar(0, 220, 255), 1, cv::LINE_AA, shift);
          cv::drawMarker(img, cv::Point(static_cast<int>(std::lround(q->x())), static_cast<int>(std::lround(q->y()))),
                         cv::Scalar(0, 0, 255), cv::MARKER_CROSS, 6, 1);
        }
      }
      const Vec2 c = (d.corners[0] + d.corners[2]) * 0.5;
      const std::string label = std::to_string(d.id) + (d.mirrored ? " f" + std::to_string(d.facet) : "");
      cv::putText(img, label, cv::Point(static_cast<int>(c.x()) - 8, static_cast<int>(c.y()) + 4),
                  cv::FONT_HERSHEY_SIMPLEX, 0.4, det_colour, 1, cv::LINE_AA);
    }
    char legend[200];
    std::snprintf(legend, sizeof legend, "%s: green/magenta detected (direct/mirror), red reprojected, yellow residual x%g",
                  ds.views[v].name.c_str(), gain);
    cv::putText(img, legend, cv::Point(8, 18), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(255, 255, 255), 1, cv::LINE_AA);
    std::vector<unsigned char> png;
    cv::imencode(".png", img, png);
    write_file_atomic(folder / (ds.views[v].name + ".png"), std::string(png.begin(), png.end()));
  }
}

}  // namespace lfsim::calib
