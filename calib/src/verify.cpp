// `lfsim verify` (verify.h). Error conventions follow docs/design.md: a pose error
// is delta = (omega, v) in the world frame with R_true = Exp(omega) R_est and
// c_true = c_est + v, the same quantity whose covariance calibrate states.
#include "lfsim/calib/verify.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "lfsim/calib/dataset.h"
#include "lfsim/core/apriltag.h"
#include "lfsim/core/error.h"

namespace lfsim::calib {

namespace fs = std::filesystem;

namespace {

constexpr double kRadToDeg = 180.0 / M_PI;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// chi-square(6) CDF in closed form: 1 - e^{-x/2} (1 + x/2 + (x/2)^2 / 2).
double chi2_6_cdf(double x) {
  if (!(x > 0)) return 0;
  const double h = x / 2;
  return 1 - std::exp(-h) * (1 + h + h * h / 2);
}
double chi2_6_quantile(double p) {
  double lo = 0, hi = 200;
  for (int i = 0; i < 200; ++i) {
    const double mid = (lo + hi) / 2;
    (chi2_6_cdf(mid) < p ? lo : hi) = mid;
  }
  return (lo + hi) / 2;
}

double median(std::vector<double> v) {
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}
double percentile(std::vector<double> v, double p) {
  if (v.empty()) return kNaN;
  std::sort(v.begin(), v.end());
  const double pos = p * (v.size() - 1);
  const std::size_t i = static_cast<std::size_t>(pos);
  return i + 1 < v.size() ? v[i] + (pos - i) * (v[i + 1] - v[i]) : v.back();
}
double max_of(const std::vector<double>& v) { return v.empty() ? kNaN : *std::max_element(v.begin(), v.end()); }
Json num(double x) { return std::isfinite(x) ? Json(x) : Json(nullptr); }

Eigen::MatrixXd matrix_from_json(const Json& j, int n, const std::string& what) {
  if (!j.is_array() || static_cast<int>(j.size()) != n) throw InputError(what + ": expected a " + std::to_string(n) + "x" + std::to_string(n) + " matrix");
  Eigen::MatrixXd m(n, n);
  for (int i = 0; i < n; ++i) {
    if (!j[i].is_array() || static_cast<int>(j[i].size()) != n) throw InputError(what + ": expected a square matrix");
    for (int k = 0; k < n; ++k) m(i, k) = j[i][k].get<double>();
  }
  return m;
}

// Mahalanobis distance squared through the pseudo-inverse (pose covariances
// may be rank-deficient when a block is held fixed).
double mahalanobis2(const Eigen::VectorXd& e, const Eigen::MatrixXd& c) {
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(c);
  const double tol = std::max(1e-300, es.eigenvalues().maxCoeff() * 1e-12);
  double d2 = 0;
  for (int i = 0; i < c.rows(); ++i) {
    const double l = es.eigenvalues()(i);
    if (l > tol) d2 += std::pow(es.eigenvectors().col(i).dot(e), 2) / l;
  }
  return d2;
}

// Pooled normalised errors of one group of components.
struct SigmaStats {
  std::vector<double> z;   // error / predicted sigma
  std::vector<double> d2;  // Mahalanobis distances squared (poses)
  Json json() const {
    auto frac = [&](double k) {
      if (z.empty()) return Json(nullptr);
      return Json(static_cast<double>(std::count_if(z.begin(), z.end(), [&](double x) { return std::abs(x) <= k; })) /
                  z.size());
    };
    Json j{{"components", z.size()}, {"within_1_sigma", frac(1)}, {"within_2_sigma", frac(2)},
           {"within_3_sigma", frac(3)}, {"expected", {0.6827, 0.9545, 0.9973}}};
    if (!d2.empty()) {
      auto fd = [&](double p) {
        const double q = chi2_6_quantile(p);
        return static_cast<double>(std::count_if(d2.begin(), d2.end(), [&](double x) { return x <= q; })) / d2.size();
      };
      double mean = 0;
      for (double x : d2) mean += x;
      j["mahalanobis"] = {{"poses", d2.size()}, {"mean_d2", mean / d2.size()}, {"expected_mean_d2", 6},
                          {"within_chi2_6_68", fd(0.6827)}, {"within_chi2_6_95", fd(0.9545)},
                          {"within_chi2_6_99.7", fd(0.9973)}};
    }
    return j;
  }
};

// Simple bar/histogram plots (OpenCV drawing), written atomically.
void write_png_atomic(const fs::path& path, const cv::Mat& img) {
  std::vector<unsigned char> png;
  cv::imencode(".png", img, png);
  write_file_atomic(path, std::string(png.begin(), png.end()));
}

void plot_bars(const fs::path& path, const std::string& title, const std::vector<double>& values,
               const std::vector<double>& sigmas, double threshold) {
  const int W = 900, H = 320, L = 70, B = 40, T = 30;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  double vmax = threshold;
  for (std::size_t i = 0; i < values.size(); ++i)
    if (std::isfinite(values[i])) vmax = std::max(vmax, values[i] + (i < sigmas.size() ? 3 * sigmas[i] : 0));
  if (!(vmax > 0)) vmax = 1;
  const int n = std::max<int>(1, static_cast<int>(values.size()));
  const double bw = static_cast<double>(W - L - 10) / n;
  auto Y = [&](double v) { return static_cast<int>(H - B - (H - B - T) * std::min(v / vmax, 1.0)); };
  for (int i = 0; i < n && i < static_cast<int>(values.size()); ++i) {
    if (!std::isfinite(values[i])) continue;
    const int x0 = static_cast<int>(L + i * bw + 1), x1 = static_cast<int>(L + (i + 1) * bw - 1);
    cv::rectangle(img, cv::Point(x0, Y(values[i])), cv::Point(std::max(x0, x1), H - B), cv::Scalar(180, 120, 40), cv::FILLED);
    if (i < static_cast<int>(sigmas.size()) && std::isfinite(sigmas[i])) {
      const int xc = (x0 + x1) / 2;
      cv::line(img, cv::Point(xc, Y(3 * sigmas[i])), cv::Point(xc, H - B), cv::Scalar(0, 140, 255), 1);
      cv::circle(img, cv::Point(xc, Y(sigmas[i])), 2, cv::Scalar(0, 0, 200), cv::FILLED);
    }
  }
  if (std::isfinite(threshold)) cv::line(img, cv::Point(L, Y(threshold)), cv::Point(W - 10, Y(threshold)), cv::Scalar(0, 0, 255), 1);
  cv::line(img, cv::Point(L, H - B), cv::Point(W - 10, H - B), cv::Scalar(0, 0, 0), 1);
  cv::line(img, cv::Point(L, T), cv::Point(L, H - B), cv::Scalar(0, 0, 0), 1);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.3g", vmax);
  cv::putText(img, buf, cv::Point(4, T + 5), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(img, "0", cv::Point(50, H - B), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(img, title + "  (bars: error per view; dot: 1 sigma, orange: 3 sigma; red line: threshold)",
              cv::Point(L, 20), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  write_png_atomic(path, img);
}

void plot_histogram(const fs::path& path, const std::vector<double>& z) {
  const int W = 600, H = 320, L = 40, B = 40, T = 30, bins = 24;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  std::vector<int> counts(bins, 0);
  for (double x : z) {
    const int b = static_cast<int>(std::floor((x + 4) / 8 * bins));
    if (b >= 0 && b < bins) ++counts[b];
  }
  const double bw = 8.0 / bins, n = std::max<std::size_t>(1, z.size());
  double peak = 0.4;
  for (int c : counts) peak = std::max(peak, c / (n * bw));
  auto X = [&](double v) { return static_cast<int>(L + (v + 4) / 8 * (W - L - 10)); };
  auto Y = [&](double d) { return static_cast<int>(H - B - (H - B - T) * d / peak); };
  for (int b = 0; b < bins; ++b)
    cv::rectangle(img, cv::Point(X(-4 + b * bw) + 1, Y(counts[b] / (n * bw))), cv::Point(X(-4 + (b + 1) * bw) - 1, H - B),
                  cv::Scalar(180, 120, 40), cv::FILLED);
  cv::Point prev;
  for (int i = 0; i <= 200; ++i) {
    const double v = -4 + 8.0 * i / 200;
    const cv::Point p(X(v), Y(std::exp(-v * v / 2) / std::sqrt(2 * M_PI)));
    if (i) cv::line(img, prev, p, cv::Scalar(0, 0, 220), 2, cv::LINE_AA);
    prev = p;
  }
  for (int k = -3; k <= 3; ++k)
    cv::putText(img, std::to_string(k), cv::Point(X(k) - 4, H - B + 16), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(img, "pose errors / predicted sigma (" + std::to_string(z.size()) + " components); red: N(0,1)",
              cv::Point(L, 20), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  write_png_atomic(path, img);
}

std::string fmt(const char* f, double v) {
  if (!std::isfinite(v)) return "-";
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

}  // namespace

// ---------------------------------------------------------------------------
// Thresholds

std::vector<std::string> Thresholds::keys() {
  return {"rotation_deg_median", "rotation_deg_max",       "translation_mm_median",  "translation_mm_max",
          "focal_percent_max",   "facet_normal_deg_max",   "facet_offset_mm_max",    "reprojection_rms_px_max",
          "recall_min",          "false_detections_max"};
}

void Thresholds::set(const std::string& key, double value, const std::string& where) {
  double* slots[] = {&rotation_deg_median, &rotation_deg_max,     &translation_mm_median, &translation_mm_max,
                     &focal_percent_max,   &facet_normal_deg_max, &facet_offset_mm_max,   &reprojection_rms_px_max,
                     &recall_min,          &false_detections_max};
  const auto k = keys();
  for (std::size_t i = 0; i < k.size(); ++i)
    if (k[i] == key) {
      if (std::isnan(value) || value < 0) throw InputError(where + ": threshold " + key + " must be a number >= 0");
      *slots[i] = value;
      return;
    }
  std::string list;
  for (const auto& s : k) list += (list.empty() ? "" : ", ") + s;
  throw InputError(where + ": unknown threshold '" + key + "' (known: " + list + ")");
}

void Thresholds::load(const fs::path& file) {
  const Json j = read_json_file(file);
  if (!j.is_object()) throw InputError(file.string() + ": expected an object of threshold: value");
  for (const auto& [k, v] : j.items()) {
    if (!v.is_number()) throw InputError(file.string() + ": " + k + ": expected a number");
    set(k, v.get<double>(), file.string());
  }
}

// ---------------------------------------------------------------------------

VerifyResult verify(const fs::path& folder, const VerifyOptions& options) {
  const Dataset ds = load_dataset(folder);
  const std::optional<Truth> truth = load_truth(folder);
  if (!truth)
    throw InputError(folder.string() + ": no truth.json: a dataset without ground truth can be calibrated, not verified");
  std::vector<fs::path> cal_files = options.calibrations;
  if (cal_files.empty()) cal_files.push_back(ds.root / "calibration.json");
  const Thresholds& th = options.thresholds;

  std::map<std::string, int> truth_view;
  for (std::size_t i = 0; i < truth->view_names.size(); ++i) truth_view[truth->view_names[i]] = static_cast<int>(i);
  std::map<int, const Truth::Tag*> truth_tag;
  for (const Truth::Tag& t : truth->tags) truth_tag[t.id] = &t;

  std::vector<double> rot_deg, pos_mm, view_rms, facet_normal_deg, facet_offset_mm;
  std::vector<double> rot_sigma_deg, pos_sigma_mm;
  std::vector<double> corner_refined, corner_library;
  SigmaStats pose_sigma, intrinsic_sigma, facet_sigma;
  int eligible = 0, recalled = 0, false_det = 0, facet_wrong = 0, views_missing = 0, views_total = 0;
  double focal_err = kNaN, cx_err = kNaN, cy_err = kNaN, reproj_rms = 0;
  Json views_out = Json::array(), facets_out = Json::array(), status_counts = Json::object();
  bool intrinsics_estimated = false;

  for (std::size_t ci = 0; ci < cal_files.size(); ++ci) {
    const fs::path& cf = cal_files[ci];
    if (!fs::is_regular_file(cf)) throw InputError(cf.string() + ": no calibration (run lfsim calibrate first)");
    const Json cal = read_json_file(cf);
    if (!cal.is_object() || cal.value("format", "") != "lfsim-calibration")
      throw InputError(cf.string() + ": format: expected \"lfsim-calibration\"");
    const std::string where = cf.string();
    const bool first = ci == 0;

    // Gauge: with an estimated layout the frame is the gauge tag's. The
    // stated covariances live in that frame, so the uncertainty check maps
    // through the gauge tag's true pose (T_gauge). Errors are reported after
    // a rigid fit of every estimated tag corner onto the truth (T_true_est):
    // the gauge tag's own error would otherwise shift every pose alike.
    Rigid3 T_true_est = Rigid3::Identity(), T_gauge = Rigid3::Identity();
    const Json& gauge = cal.at("gauge");
    if (gauge.value("type", "") == "tag") {
      const int g = gauge.at("tag").get<int>();
      if (!truth_tag.count(g)) throw InputError(where + ": gauge tag " + std::to_string(g) + " is not in truth.json");
      T_gauge = truth_tag[g]->T_world_tag;
      T_true_est = T_gauge;
      std::vector<Vec3> src, dst;
      for (const Json& t : cal.value("tags", Json::array())) {
        if (t.at("T_world_tag").is_null() || !truth_tag.count(t.at("id").get<int>())) continue;
        Rigid3 est;
        if (!to_rigid(mat4_from_json(t["T_world_tag"], where + ": tags"), &est, 1e-6)) continue;
        const Truth::Tag& tt = *truth_tag[t["id"].get<int>()];
        for (const Vec3& c : tag_corners(tt.size)) src.push_back(est * c), dst.push_back(tt.T_world_tag * c);
      }
      if (src.size() >= 8) {
        Eigen::Matrix3Xd a(3, src.size()), b(3, dst.size());
        for (std::size_t i = 0; i < src.size(); ++i) a.col(i) = src[i], b.col(i) = dst[i];
        T_true_est.matrix() = Eigen::umeyama(a, b, false);
      }
    }
    const Mat3 Rg = T_gauge.linear();

    // Intrinsics.
    const CameraModel cam = camera_from_json(cal.at("camera"), where + ": camera");
    intrinsics_estimated = cal["camera"].value("estimated", false);
    if (intrinsics_estimated) {
      const CameraModel& tc = truth->camera;
      const double fe = std::max(std::abs(cam.fx - tc.fx) / tc.fx, std::abs(cam.fy - tc.fy) / tc.fy) * 100;
      focal_err = std::isfinite(focal_err) ? std::max(focal_err, fe) : fe;
      cx_err = std::abs(cam.cx - tc.cx);
      cy_err = std::abs(cam.cy - tc.cy);
      if (cal["camera"].contains("covariance")) {
        const Eigen::MatrixXd c = matrix_from_json(cal["camera"]["covariance"], 9, where + ": camera.covariance");
        const double e[9] = {tc.fx - cam.fx, tc.fy - cam.fy, tc.cx - cam.cx, tc.cy - cam.cy, tc.dist[0] - cam.dist[0],
                             tc.dist[1] - cam.dist[1], tc.dist[2] - cam.dist[2], tc.dist[3] - cam.dist[3],
                             tc.dist[4] - cam.dist[4]};
        for (int i = 0; i < 9; ++i)
          if (c(i, i) > 0) intrinsic_sigma.z.push_back(e[i] / std::sqrt(c(i, i)));
      }
    }
    reproj_rms = std::max(reproj_rms, cal.at("solver").value("rms_px", 0.0));

    // Poses.
    for (const Json& v : cal.at("views")) {
      const std::string name = v.at("name").get<std::string>();
      ++views_total;
      const std::string status = v.value("status", "insufficient");
      status_counts[status] = status_counts.value(status, 0) + 1;
      Json row{{"name", name}, {"status", status}};
      if (!truth_view.count(name)) throw InputError(where + ": view " + name + " is not in truth.json");
      if (v.at("T_world_cam").is_null()) {
        ++views_missing;
        if (first) views_out.push_back(row);
        continue;
      }
      Rigid3 est;
      if (!to_rigid(mat4_from_json(v["T_world_cam"], where + ": " + name), &est, 1e-6))
        throw InputError(where + ": " + name + ": T_world_cam is not rigid");
      const Rigid3& tru = truth->T_world_cam[truth_view[name]];
      const Rigid3 est_gauge = T_gauge * est;
      est = T_true_est * est;
      const Vec3 omega = so3_log(tru.linear() * est.linear().transpose());
      const Vec3 dv = tru.translation() - est.translation();
      const Vec3 omega_g = so3_log(tru.linear() * est_gauge.linear().transpose());
      const Vec3 dv_g = tru.translation() - est_gauge.translation();
      rot_deg.push_back(omega.norm() * kRadToDeg);
      pos_mm.push_back(dv.norm() * 1e3);
      row["rotation_error_deg"] = omega.norm() * kRadToDeg;
      row["translation_error_mm"] = dv.norm() * 1e3;
      if (v.contains("rms_px")) view_rms.push_back(v["rms_px"].get<double>()), row["rms_px"] = v["rms_px"];
      if (v.contains("covariance") && !v["covariance"].is_null()) {
        Eigen::MatrixXd c = matrix_from_json(v["covariance"], 6, where + ": " + name + ".covariance");
        Eigen::MatrixXd G = Eigen::MatrixXd::Zero(6, 6);
        G.topLeftCorner(3, 3) = Rg;
        G.bottomRightCorner(3, 3) = Rg;
        c = G * c * G.transpose();
        Eigen::VectorXd e(6);
        e << omega_g, dv_g;
        for (int i = 0; i < 6; ++i)
          if (c(i, i) > 0) pose_sigma.z.push_back(e(i) / std::sqrt(c(i, i)));
        if (c.diagonal().minCoeff() > 0) {
          const double d2 = mahalanobis2(e, c);
          pose_sigma.d2.push_back(d2);
          row["mahalanobis_d2"] = d2;
        }
        rot_sigma_deg.push_back(v.value("sigma_rotation_deg", kNaN));
        pos_sigma_mm.push_back(v.value("sigma_position_mm", kNaN));
      } else {
        rot_sigma_deg.push_back(kNaN);
        pos_sigma_mm.push_back(kNaN);
      }
      if (first) views_out.push_back(row);
    }

    // Facets (matched by id).
    if (cal.contains("facets"))
      for (const Json& f : cal["facets"]) {
        const int id = f.at("id").get<int>();
        Json row{{"id", id}, {"status", f.value("status", "insufficient")}};
        const FacetNominal* tf = nullptr;
        for (const FacetNominal& x : truth->facets)
          if (x.id == id) tf = &x;
        // An insufficient facet was not estimated (its nominal plane may be listed): no error to report.
        if (!tf || f.at("n").is_null() || f.value("status", "") == "insufficient") {
          if (first) facets_out.push_back(row);
          continue;
        }
        // Plane in the true frame: n' = R n, d' = d + n' . t.
        const Vec3 n = T_true_est.linear() * Vec3(f["n"][0].get<double>(), f["n"][1].get<double>(), f["n"][2].get<double>());
        const double d = f["d"].get<double>() + n.dot(T_true_est.translation());
        const double ang = std::acos(std::clamp(n.dot(tf->plane.n), -1.0, 1.0)) * kRadToDeg;
        const double off = std::abs(d - tf->plane.d) * 1e3;
        facet_normal_deg.push_back(ang);
        facet_offset_mm.push_back(off);
        row["normal_error_deg"] = ang;
        row["offset_error_mm"] = off;
        if (f.contains("covariance")) {
          Eigen::MatrixXd c = matrix_from_json(f["covariance"], 4, where + ": facet covariance");
          Eigen::MatrixXd G = Eigen::MatrixXd::Identity(4, 4);
          G.topLeftCorner(3, 3) = Rg;
          c = G * c * G.transpose();
          Eigen::Vector4d e;
          e << tf->plane.n - n, tf->plane.d - d;
          for (int i = 0; i < 4; ++i)
            if (c(i, i) > 0) facet_sigma.z.push_back(e(i) / std::sqrt(c(i, i)));
        }
        if (first) facets_out.push_back(row);
      }

    // Detections against the truth observations (first calibration only).
    if (first) {
      std::vector<bool> obs_found(truth->observations.size(), false);
      for (const Json& d : cal.at("detections")) {
        const std::string view = d.at("view").get<std::string>();
        const int id = d.at("tag").get<int>();
        const bool mirrored = d.value("mirrored", false);
        const int facet = d.at("facet").is_null() ? -1 : d["facet"].get<int>();
        std::array<Vec2, 4> c, cl;
        for (int k = 0; k < 4; ++k) {
          c[k] = Vec2(d["corners_px"][k][0].get<double>(), d["corners_px"][k][1].get<double>());
          cl[k] = Vec2(d["library_corners_px"][k][0].get<double>(), d["library_corners_px"][k][1].get<double>());
        }
        int best = -1;
        double best_dist = 5.0;  // px, mean corner distance for a match
        for (std::size_t i = 0; i < truth->observations.size(); ++i) {
          const TruthObservation& o = truth->observations[i];
          if (o.view != view || o.tag != id || (o.facet >= 0) != mirrored) continue;
          double s = 0;
          int n = 0;
          for (int k = 0; k < 4; ++k)
            if (o.corners_px[k]) s += (c[k] - *o.corners_px[k]).norm(), ++n;
          if (n && s / n < best_dist) best_dist = s / n, best = static_cast<int>(i);
        }
        if (best < 0) {
          ++false_det;
          continue;
        }
        obs_found[best] = true;
        const TruthObservation& o = truth->observations[best];
        if (mirrored && facet != o.facet) ++facet_wrong;
        for (int k = 0; k < 4; ++k)
          if (o.corners_px[k] && o.visible[k]) {
            corner_refined.push_back((c[k] - *o.corners_px[k]).norm());
            corner_library.push_back((cl[k] - *o.corners_px[k]).norm());
          }
      }
      for (std::size_t i = 0; i < truth->observations.size(); ++i) {
        const TruthObservation& o = truth->observations[i];
        const bool all_visible = o.visible[0] && o.visible[1] && o.visible[2] && o.visible[3];
        if (all_visible && o.shortest_side_px >= 20) {
          ++eligible;
          recalled += obs_found[i];
        }
      }
    }
  }

  // Checks.
  VerifyResult out;
  auto check = [&](const std::string& key, double value, double limit, bool is_min = false) {
    if (!std::isfinite(limit) || !std::isfinite(value)) return;
    if (is_min ? value < limit : value > limit) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "%s: %.6g %s %.6g", key.c_str(), value, is_min ? "<" : ">", limit);
      out.failures.push_back(buf);
    }
  };
  const double recall = eligible ? static_cast<double>(recalled) / eligible : kNaN;
  check("rotation_deg_median", median(rot_deg), th.rotation_deg_median);
  check("rotation_deg_max", max_of(rot_deg), th.rotation_deg_max);
  check("translation_mm_median", median(pos_mm), th.translation_mm_median);
  check("translation_mm_max", max_of(pos_mm), th.translation_mm_max);
  if (intrinsics_estimated) check("focal_percent_max", focal_err, th.focal_percent_max);
  check("facet_normal_deg_max", max_of(facet_normal_deg), th.facet_normal_deg_max);
  check("facet_offset_mm_max", max_of(facet_offset_mm), th.facet_offset_mm_max);
  check("reprojection_rms_px_max", reproj_rms, th.reprojection_rms_px_max);
  check("recall_min", recall, th.recall_min, true);
  check("false_detections_max", false_det, th.false_detections_max);
  if (views_missing > 0) out.failures.push_back(std::to_string(views_missing) + " view(s) without a pose");
  if (rot_deg.empty()) out.failures.push_back("no view has a pose");
  out.passed = out.failures.empty();

  Json th_json;
  {
    const auto k = Thresholds::keys();
    const double vals[] = {th.rotation_deg_median, th.rotation_deg_max,     th.translation_mm_median,
                           th.translation_mm_max,  th.focal_percent_max,    th.facet_normal_deg_max,
                           th.facet_offset_mm_max, th.reprojection_rms_px_max, th.recall_min,
                           th.false_detections_max};
    for (std::size_t i = 0; i < k.size(); ++i) th_json[k[i]] = num(vals[i]);
  }
  Json calibs = Json::array();
  for (const fs::path& p : cal_files) calibs.push_back(p.string());
  Json& v = out.verification;
  v["format"] = "lfsim-verification";
  v["version"] = 1;
  v["passed"] = out.passed;
  v["failures"] = out.failures;
  v["calibrations"] = calibs;
  v["thresholds"] = th_json;
  v["poses"] = {{"views", views_total},
                {"without_pose", views_missing},
                {"status", status_counts},
                {"rotation_deg", {{"median", num(median(rot_deg))}, {"p95", num(percentile(rot_deg, 0.95))}, {"max", num(max_of(rot_deg))}}},
                {"translation_mm", {{"median", num(median(pos_mm))}, {"p95", num(percentile(pos_mm, 0.95))}, {"max", num(max_of(pos_mm))}}},
                {"per_view", views_out}};
  if (intrinsics_estimated)
    v["intrinsics"] = {{"focal_error_percent", num(focal_err)}, {"cx_error_px", num(cx_err)}, {"cy_error_px", num(cy_err)}};
  if (!facets_out.empty())
    v["facets"] = {{"normal_error_deg", {{"median", num(median(facet_normal_deg))}, {"max", num(max_of(facet_normal_deg))}}},
                   {"offset_error_mm", {{"median", num(median(facet_offset_mm))}, {"max", num(max_of(facet_offset_mm))}}},
                   {"wrong_facet_assignments", facet_wrong},
                   {"per_facet", facets_out}};
  v["reprojection_rms_px"] = reproj_rms;
  v["detection"] = {{"eligible", eligible}, {"recalled", recalled}, {"recall", num(recall)},
                    {"false_detections", false_det},
                    {"corner_error_px", {{"refined_median", num(median(corner_refined))},
                                         {"refined_p95", num(percentile(corner_refined, 0.95))},
                                         {"library_median", num(median(corner_library))},
                                         {"library_p95", num(percentile(corner_library, 0.95))},
                                         {"corners", corner_refined.size()}}}};
  v["uncertainty"] = {{"poses", pose_sigma.json()}, {"intrinsics", intrinsic_sigma.json()},
                      {"facets", facet_sigma.json()},
                      {"note", "normalised errors pooled over every view" +
                                   std::string(cal_files.size() > 1 ? " of every calibration" : "") +
                                   "; an honest Gaussian covariance gives 68.3 / 95.4 / 99.7 % and mean d2 = 6"}};

  // Terminal table.
  std::ostringstream t;
  auto line = [&](const std::string& what, const std::string& value, const std::string& limit) {
    char buf[256];
    std::snprintf(buf, sizeof buf, "  %-34s %-28s %s\n", what.c_str(), value.c_str(), limit.c_str());
    t << buf;
  };
  t << "verification of " << ds.root.string() << (cal_files.size() > 1 ? " (" + std::to_string(cal_files.size()) + " calibrations pooled)" : "") << "\n";
  line("views with a pose", std::to_string(views_total - views_missing) + " / " + std::to_string(views_total), "");
  line("rotation error (deg) median / max", fmt("%.5f", median(rot_deg)) + " / " + fmt("%.5f", max_of(rot_deg)),
       "<= " + fmt("%g", th.rotation_deg_median) + " / " + fmt("%g", th.rotation_deg_max));
  line("translation error (mm) median / max", fmt("%.4f", median(pos_mm)) + " / " + fmt("%.4f", max_of(pos_mm)),
       "<= " + fmt("%g", th.translation_mm_median) + " / " + fmt("%g", th.translation_mm_max));
  if (intrinsics_estimated) line("focal length error (%)", fmt("%.5f", focal_err), "<= " + fmt("%g", th.focal_percent_max));
  if (!facet_normal_deg.empty()) {
    line("facet normal error (deg) max", fmt("%.5f", max_of(facet_normal_deg)), "<= " + fmt("%g", th.facet_normal_deg_max));
    line("facet offset error (mm) max", fmt("%.4f", max_of(facet_offset_mm)), "<= " + fmt("%g", th.facet_offset_mm_max));
    line("wrong facet assignments", std::to_string(facet_wrong), "");
  }
  line("reprojection RMS (px)", fmt("%.4f", reproj_rms), "<= " + fmt("%g", th.reprojection_rms_px_max));
  line("detection recall", std::to_string(recalled) + " / " + std::to_string(eligible), ">= " + fmt("%g", th.recall_min));
  line("false detections", std::to_string(false_det), "<= " + fmt("%g", th.false_detections_max));
  line("corner error (px) median: refined / library", fmt("%.4f", median(corner_refined)) + " / " + fmt("%.4f", median(corner_library)), "");
  const Json ps = pose_sigma.json();
  if (!pose_sigma.z.empty())
    line("pose errors within 1/2/3 sigma (%)",
         fmt("%.1f", 100 * ps["within_1_sigma"].get<double>()) + " / " + fmt("%.1f", 100 * ps["within_2_sigma"].get<double>()) +
             " / " + fmt("%.1f", 100 * ps["within_3_sigma"].get<double>()),
         "honest: 68.3 / 95.4 / 99.7");
  if (!pose_sigma.d2.empty())
    line("pose Mahalanobis mean d2", fmt("%.3f", ps["mahalanobis"]["mean_d2"].get<double>()), "honest: 6 (chi2, 6 dof)");
  t << (out.passed ? "PASSED\n" : "FAILED:\n");
  for (const std::string& f : out.failures) t << "  " << f << "\n";
  out.table = t.str();

  // Files: verification.json, verification.md and the plots.
  const fs::path dir = options.output_dir.empty() ? ds.root : options.output_dir;
  fs::create_directories(dir / "verification");
  plot_bars(dir / "verification" / "rotation_error.png", "rotation error (deg)", rot_deg,
            [&] { std::vector<double> s; for (double x : rot_sigma_deg) s.push_back(x); return s; }(), th.rotation_deg_max);
  plot_bars(dir / "verification" / "translation_error.png", "translation error (mm)", pos_mm, pos_sigma_mm,
            th.translation_mm_max);
  plot_histogram(dir / "verification" / "normalised_errors.png", pose_sigma.z);
  std::ostringstream md;
  md << "# Verification: " << ds.root.filename().string() << "\n\n**" << (out.passed ? "PASSED" : "FAILED") << "**\n\n";
  for (const std::string& f : out.failures) md << "- " << f << "\n";
  md << "\n```\n" << out.table << "```\n\n"
     << "![rotation error](verification/rotation_error.png)\n\n"
     << "![translation error](verification/translation_error.png)\n\n"
     << "![normalised errors](verification/normalised_errors.png)\n\n"
     << "| view | status | rotation (deg) | translation (mm) | RMS (px) | d2 |\n|---|---|---|---|---|---|\n";
  for (const Json& r : views_out)
    md << "| " << r["name"].get<std::string>() << " | " << r["status"].get<std::string>() << " | "
       << fmt("%.5f", r.value("rotation_error_deg", kNaN)) << " | " << fmt("%.4f", r.value("translation_error_mm", kNaN))
       << " | " << fmt("%.4f", r.value("rms_px", kNaN)) << " | " << fmt("%.2f", r.value("mahalanobis_d2", kNaN)) << " |\n";
  if (!facets_out.empty()) {
    md << "\n| facet | status | normal (deg) | offset (mm) |\n|---|---|---|---|\n";
    for (const Json& r : facets_out)
      md << "| " << r["id"].get<int>() << " | " << r["status"].get<std::string>() << " | "
         << fmt("%.5f", r.value("normal_error_deg", kNaN)) << " | " << fmt("%.4f", r.value("offset_error_mm", kNaN)) << " |\n";
  }
  write_file_atomic(dir / "verification.md", md.str());
  write_json_file_atomic(dir / "verification.json", v);
  return out;
}

}  // namespace lfsim::calib
