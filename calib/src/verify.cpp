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

#include "lfsim/calib/dataset.h"
#include "lfsim/calib/internal/verify_external.h"
#include "lfsim/core/apriltag.h"
#include "lfsim/core/error.h"
#include "lfsim/formats/calibration.h"
#include "lfsim/formats/verification.h"
#include "lfsim/plot/plot.h"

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
  formats::SigmaCheck check() const;
};

formats::SigmaCheck SigmaStats::check() const {
  formats::SigmaCheck s;
  s.components = z.size();
  auto frac = [&](double k) -> std::optional<double> {
    if (z.empty()) return std::nullopt;
    return static_cast<double>(std::count_if(z.begin(), z.end(), [&](double x) { return std::abs(x) <= k; })) /
           z.size();
  };
  s.within_1_sigma = frac(1);
  s.within_2_sigma = frac(2);
  s.within_3_sigma = frac(3);
  if (!d2.empty()) {
    auto fd = [&](double p) {
      const double q = chi2_6_quantile(p);
      return static_cast<double>(std::count_if(d2.begin(), d2.end(), [&](double x) { return x <= q; })) / d2.size();
    };
    double mean = 0;
    for (double x : d2) mean += x;
    s.mahalanobis = formats::MahalanobisCheck{d2.size(), mean / d2.size(), fd(0.6827), fd(0.9545), fd(0.9973)};
  }
  return s;
}

// The verification plots, drawn by gnuplot (lfsim/plot) as every plot of the
// project is: error per view as bars with the predicted 1 and 3 sigma and
// the threshold, and the normalised pose errors against N(0, 1).
plot::Figure bars_figure(const std::string& title, const std::string& unit, const std::vector<double>& values,
                         const std::vector<double>& sigmas, double threshold) {
  plot::Figure f;
  f.title = title + " per view (line: threshold)";
  f.x_label = "view (index)";
  f.y_label = title + " (" + unit + ")";
  f.width = 900;
  f.height = 340;
  plot::Series bars{"error", {}, {}, {}, plot::Series::Style::Bars};
  plot::Series one{"predicted 1 sigma", {}, {}, {}, plot::Series::Style::Points};
  plot::Series three{"predicted 3 sigma", {}, {}, {}, plot::Series::Style::Points};
  for (std::size_t i = 0; i < values.size(); ++i) {
    bars.x.push_back(static_cast<double>(i));
    bars.y.push_back(values[i]);
    const double sg = i < sigmas.size() ? sigmas[i] : std::numeric_limits<double>::quiet_NaN();
    one.x.push_back(static_cast<double>(i));
    one.y.push_back(sg);
    three.x.push_back(static_cast<double>(i));
    three.y.push_back(3 * sg);
  }
  f.series = {bars, one, three};
  if (values.size() <= 30)
    for (std::size_t i = 0; i < values.size(); ++i) f.x_tick_labels.push_back(std::to_string(i));
  if (std::isfinite(threshold)) f.h_lines.push_back(threshold);
  return f;
}

plot::Figure histogram_figure(const std::vector<double>& z) {
  constexpr int kBins = 24;
  std::vector<int> counts(kBins, 0);
  for (double x : z) {
    const int b = static_cast<int>(std::floor((x + 4) / 8 * kBins));
    if (b >= 0 && b < kBins) ++counts[b];
  }
  const double bw = 8.0 / kBins, n = static_cast<double>(std::max<std::size_t>(1, z.size()));
  plot::Series hist{"observed (" + std::to_string(z.size()) + " components)", {}, {}, {}, plot::Series::Style::Steps};
  for (int b = 0; b <= kBins; ++b) {
    hist.x.push_back(-4 + b * bw);
    hist.y.push_back(counts[std::min(b, kBins - 1)] / (n * bw));
  }
  plot::Series normal{"N(0, 1)", {}, {}, {}, plot::Series::Style::Lines};
  for (int i = 0; i <= 200; ++i) {
    const double v = -4 + 8.0 * i / 200;
    normal.x.push_back(v);
    normal.y.push_back(std::exp(-v * v / 2) / std::sqrt(2 * M_PI));
  }
  plot::Figure f;
  f.title = "pose errors / predicted sigma";
  f.x_label = "normalised error";
  f.y_label = "density";
  f.width = 640;
  f.height = 340;
  f.series = {hist, normal};
  return f;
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

// ---------------------------------------------------------------------------
// Stage 1: accumulate the errors of every calibration against truth.

namespace {

using formats::TruthBoard;
using formats::TruthBoardObservation;

struct TruthIndex {
  const Truth* truth = nullptr;
  std::map<std::string, int> view;  // name -> index into truth->views
  std::map<int, const Truth::Tag*> tag;
};

TruthIndex index_truth(const Truth& truth) {
  TruthIndex ix;
  ix.truth = &truth;
  for (std::size_t i = 0; i < truth.views.size(); ++i) ix.view[truth.views[i].name] = static_cast<int>(i);
  for (const Truth::Tag& t : truth.tags) ix.tag[t.id] = &t;
  return ix;
}

// Everything the checks and the report need, pooled over the calibrations
// (per-view and per-facet rows and detections: the first calibration only).
struct Accumulated {
  std::vector<double> rot_deg, pos_mm, view_rms, facet_normal_deg, facet_offset_mm;
  std::vector<double> rot_sigma_deg, pos_sigma_mm;
  std::vector<double> corner_refined, corner_library;
  SigmaStats pose_sigma, intrinsic_sigma, facet_sigma;
  int eligible = 0, recalled = 0, false_det = 0, facet_wrong = 0, views_missing = 0, views_total = 0;
  double focal_err = kNaN, cx_err = kNaN, cy_err = kNaN, reproj_rms = 0;
  std::vector<formats::ViewError> views_out;
  std::vector<formats::FacetError> facets_out;
  std::map<std::string, int> status_counts;
  bool intrinsics_estimated = false;
  // Boards (calibration.json "boards" and "board_detections" against
  // truth.json's boards and board_observations; first calibration).
  std::vector<double> board_corner_px, board_rot_deg, board_pos_mm;
  int board_detections = 0, board_detections_used = 0, board_truth_observations = 0;
  bool boards_judged = false;  // the calibration lists board detections (lfsim's own with boards)
};

// The frames of one calibration against truth. With an estimated layout the
// frame is the gauge tag's. The stated covariances live in that frame, so the
// uncertainty check maps through the gauge tag's true pose (T_gauge). Errors
// are reported after a rigid fit of every estimated tag corner onto the truth
// (T_true_est): the gauge tag's own error would otherwise shift every pose alike.
struct Frames {
  Rigid3 T_true_est = Rigid3::Identity(), T_gauge = Rigid3::Identity();
};

// The truth board of a calibration.json board name, or null.
const TruthBoard* truth_board(const Truth& truth, const std::string& name, int* index = nullptr) {
  for (std::size_t b = 0; b < truth.boards.size(); ++b)
    if (truth.boards[b].name == name) {
      if (index) *index = static_cast<int>(b);
      return &truth.boards[b];
    }
  return nullptr;
}

// A board as the gauge (calibration.json gauge type "board"): the world
// frame is its frame.
Frames board_gauge_frames(const formats::Calibration& cal, const TruthIndex& ix, const std::string& where) {
  Frames fr;
  const TruthBoard* tb = truth_board(*ix.truth, cal.gauge.board);
  if (!tb) throw InputError(where + ": gauge board \"" + cal.gauge.board + "\" is not in truth.json");
  fr.T_gauge = fr.T_true_est = tb->T_world_board;
  return fr;
}

Frames gauge_frames(const formats::Calibration& cal, const TruthIndex& ix, const std::string& where) {
  if (cal.gauge.type == "board") return board_gauge_frames(cal, ix, where);
  Frames fr;
  if (cal.gauge.type != "tag") return fr;
  const int g = cal.gauge.tag;
  if (!ix.tag.count(g)) throw InputError(where + ": gauge tag " + std::to_string(g) + " is not in truth.json");
  fr.T_gauge = ix.tag.at(g)->T_world_tag;
  fr.T_true_est = fr.T_gauge;
  std::vector<Vec3> src, dst;
  for (const formats::TagEstimate& t : cal.tags) {
    if (!t.T_world_tag || !ix.tag.count(t.id)) continue;
    const Rigid3& est = *t.T_world_tag;
    const Truth::Tag& tt = *ix.tag.at(t.id);
    for (const Vec3& c : tag_corners(tt.size)) src.push_back(est * c), dst.push_back(tt.T_world_tag * c);
  }
  if (src.size() >= 8) {
    Eigen::Matrix3Xd a(3, src.size()), b(3, dst.size());
    for (std::size_t i = 0; i < src.size(); ++i) a.col(i) = src[i], b.col(i) = dst[i];
    fr.T_true_est.matrix() = Eigen::umeyama(a, b, false);
  }
  return fr;
}

void accumulate_intrinsics(const formats::Calibration& cal, const Truth& truth, Accumulated* acc) {
  const CameraModel& cam = cal.camera.model;
  acc->intrinsics_estimated = cal.camera.estimated;
  if (!acc->intrinsics_estimated) return;
  const CameraModel& tc = truth.camera;
  const double fe = std::max(std::abs(cam.fx - tc.fx) / tc.fx, std::abs(cam.fy - tc.fy) / tc.fy) * 100;
  acc->focal_err = std::isfinite(acc->focal_err) ? std::max(acc->focal_err, fe) : fe;
  acc->cx_err = std::abs(cam.cx - tc.cx);
  acc->cy_err = std::abs(cam.cy - tc.cy);
  if (cal.camera.covariance) {
    const Eigen::MatrixXd c = *cal.camera.covariance;
    const double e[9] = {tc.fx - cam.fx, tc.fy - cam.fy, tc.cx - cam.cx, tc.cy - cam.cy, tc.dist[0] - cam.dist[0],
                         tc.dist[1] - cam.dist[1], tc.dist[2] - cam.dist[2], tc.dist[3] - cam.dist[3],
                         tc.dist[4] - cam.dist[4]};
    for (int i = 0; i < 9; ++i)
      if (c(i, i) > 0) acc->intrinsic_sigma.z.push_back(e[i] / std::sqrt(c(i, i)));
  }
}

// One view with a pose: its errors and, with a covariance, its normalised errors.
void accumulate_pose(const formats::ViewEstimate& v, const Rigid3& tru, const Frames& fr, formats::ViewError* row,
                     Accumulated* acc) {
  Rigid3 est = *v.T_world_cam;
  const Rigid3 est_gauge = fr.T_gauge * est;
  est = fr.T_true_est * est;
  const Vec3 omega = so3_log(tru.linear() * est.linear().transpose());
  const Vec3 dv = tru.translation() - est.translation();
  const Vec3 omega_g = so3_log(tru.linear() * est_gauge.linear().transpose());
  const Vec3 dv_g = tru.translation() - est_gauge.translation();
  acc->rot_deg.push_back(omega.norm() * kRadToDeg);
  acc->pos_mm.push_back(dv.norm() * 1e3);
  row->rotation_error_deg = omega.norm() * kRadToDeg;
  row->translation_error_mm = dv.norm() * 1e3;
  if (v.rms_px) acc->view_rms.push_back(*v.rms_px), row->rms_px = *v.rms_px;
  if (!v.covariance) {
    acc->rot_sigma_deg.push_back(kNaN);
    acc->pos_sigma_mm.push_back(kNaN);
    return;
  }
  const Mat3 Rg = fr.T_gauge.linear();
  Eigen::MatrixXd c = *v.covariance;
  Eigen::MatrixXd G = Eigen::MatrixXd::Zero(6, 6);
  G.topLeftCorner(3, 3) = Rg;
  G.bottomRightCorner(3, 3) = Rg;
  c = G * c * G.transpose();
  Eigen::VectorXd e(6);
  e << omega_g, dv_g;
  for (int i = 0; i < 6; ++i)
    if (c(i, i) > 0) acc->pose_sigma.z.push_back(e(i) / std::sqrt(c(i, i)));
  if (c.diagonal().minCoeff() > 0) {
    const double d2 = mahalanobis2(e, c);
    acc->pose_sigma.d2.push_back(d2);
    row->mahalanobis_d2 = d2;
  }
  acc->rot_sigma_deg.push_back(v.sigma_rotation_deg.value_or(kNaN));
  acc->pos_sigma_mm.push_back(v.sigma_position_mm.value_or(kNaN));
}

void accumulate_poses(const formats::Calibration& cal, const TruthIndex& ix, const Frames& fr, bool first,
                      const std::string& where, Accumulated* acc) {
  for (const formats::ViewEstimate& v : cal.views) {
    ++acc->views_total;
    const std::string status = status_name(v.status);
    acc->status_counts[status] += 1;
    formats::ViewError row{v.name, status, {}, {}, {}, {}};
    if (!ix.view.count(v.name)) throw InputError(where + ": view " + v.name + " is not in truth.json");
    if (v.T_world_cam)
      accumulate_pose(v, ix.truth->views[ix.view.at(v.name)].T_world_cam, fr, &row, acc);
    else
      ++acc->views_missing;
    if (first) acc->views_out.push_back(row);
  }
}

// Facets matched by id; an insufficient facet was not estimated (its nominal
// plane may be listed): no error to report.
void accumulate_facets(const formats::Calibration& cal, const Truth& truth, const Frames& fr, bool first,
                       Accumulated* acc) {
  const Mat3 Rg = fr.T_gauge.linear();
  for (const formats::FacetEstimate& f : cal.facets) {
    formats::FacetError row{f.id, status_name(f.status), {}, {}};
    const formats::TruthFacet* tf = nullptr;
    for (const formats::TruthFacet& x : truth.facets)
      if (x.id == f.id) tf = &x;
    if (tf && f.plane && f.status != Status::kInsufficient) {
      // Plane in the true frame: n' = R n, d' = d + n' . t.
      const Vec3 n = fr.T_true_est.linear() * f.plane->n;
      const double d = f.plane->d + n.dot(fr.T_true_est.translation());
      const double ang = std::acos(std::clamp(n.dot(tf->plane.n), -1.0, 1.0)) * kRadToDeg;
      const double off = std::abs(d - tf->plane.d) * 1e3;
      acc->facet_normal_deg.push_back(ang);
      acc->facet_offset_mm.push_back(off);
      row.normal_error_deg = ang;
      row.offset_error_mm = off;
      if (f.covariance) {
        Eigen::MatrixXd c = *f.covariance;
        Eigen::MatrixXd G = Eigen::MatrixXd::Identity(4, 4);
        G.topLeftCorner(3, 3) = Rg;
        c = G * c * G.transpose();
        Eigen::Vector4d e;
        e << tf->plane.n - n, tf->plane.d - d;
        for (int i = 0; i < 4; ++i)
          if (c(i, i) > 0) acc->facet_sigma.z.push_back(e(i) / std::sqrt(c(i, i)));
      }
    }
    if (first) acc->facets_out.push_back(row);
  }
}

// Detections against the truth observations: recall of the eligible ones
// (all four corners visible, shortest side >= 20 px), false detections,
// corner errors.
void accumulate_detections(const formats::Calibration& cal, const Truth& truth, Accumulated* acc) {
  std::vector<bool> obs_found(truth.observations.size(), false);
  for (const formats::Detection& d : cal.detections) {
    int best = -1;
    double best_dist = 5.0;  // px, mean corner distance for a match
    for (std::size_t i = 0; i < truth.observations.size(); ++i) {
      const TruthObservation& o = truth.observations[i];
      if (o.view != d.view || o.tag != d.tag || (o.facet >= 0) != d.mirrored) continue;
      double s = 0;
      int n = 0;
      for (int k = 0; k < 4; ++k)
        if (o.corners_px[k]) s += (d.corners_px[k] - *o.corners_px[k]).norm(), ++n;
      if (n && s / n < best_dist) best_dist = s / n, best = static_cast<int>(i);
    }
    if (best < 0) {
      ++acc->false_det;
      continue;
    }
    obs_found[best] = true;
    const TruthObservation& o = truth.observations[best];
    if (d.mirrored && d.facet != o.facet) ++acc->facet_wrong;
    for (int k = 0; k < 4; ++k)
      if (o.corners_px[k] && o.visible[k]) {
        acc->corner_refined.push_back((d.corners_px[k] - *o.corners_px[k]).norm());
        acc->corner_library.push_back((d.library_corners_px[k] - *o.corners_px[k]).norm());
      }
  }
  // Tags of a family other than the detector's (a ChArUco board's ArUco
  // markers) were not looked for: not eligible.
  const auto detectable = [&](int id) {
    return std::any_of(truth.tags.begin(), truth.tags.end(), [&](const Truth::Tag& t) {
      return t.id == id && (cal.detector.family.empty() || t.family == cal.detector.family);
    });
  };
  for (std::size_t i = 0; i < truth.observations.size(); ++i) {
    const TruthObservation& o = truth.observations[i];
    const bool all_visible = o.visible[0] && o.visible[1] && o.visible[2] && o.visible[3];
    if (all_visible && o.shortest_side_px.value_or(0) >= 20 && detectable(o.tag)) {
      ++acc->eligible;
      acc->recalled += obs_found[i];
    }
  }
}

using detail::Judged;

// Board corners (calibration.json "board_detections") against truth.json's
// board_observations, matched by view and board name: per used corner, the
// distance to its true projection where visible. Estimated boards' poses
// (not held, not the gauge) against truth.json's boards, in the true frame.
void accumulate_boards(const formats::Calibration& cal, const Truth& truth, const Frames& fr, Accumulated* acc) {
  acc->boards_judged = !cal.boards.empty();
  if (!acc->boards_judged) return;
  acc->board_truth_observations = static_cast<int>(truth.board_observations.size());
  for (const formats::BoardDetection& d : cal.board_detections) {
    int b = -1;
    if (!truth_board(truth, d.board, &b)) continue;
    ++acc->board_detections;
    const TruthBoardObservation* o = nullptr;
    for (const TruthBoardObservation& t : truth.board_observations)
      if (t.view == d.view && t.board == b && t.facet < 0) o = &t;
    bool any_used = false;
    for (std::size_t i = 0; i < d.ids.size(); ++i) {
      if (!d.used[i]) continue;
      any_used = true;
      const int id = d.ids[i];
      if (!o || id >= static_cast<int>(o->corners_px.size()) || !o->corners_px[id] || !o->visible[id]) continue;
      acc->board_corner_px.push_back((d.corners_px[i] - *o->corners_px[id]).norm());
    }
    acc->board_detections_used += any_used;
  }
  for (const formats::BoardEstimate& e : cal.boards) {
    const TruthBoard* tb = truth_board(truth, e.name);
    if (!tb || !e.T_world_board || e.gauge || e.status == formats::Status::kInsufficient) continue;
    if (e.note.find("held") != std::string::npos) continue;
    const Rigid3 est = fr.T_true_est * *e.T_world_board;
    acc->board_rot_deg.push_back(rotation_angle_between(est.linear(), tb->T_world_board.linear()) * 180.0 / M_PI);
    acc->board_pos_mm.push_back((est.translation() - tb->T_world_board.translation()).norm() * 1e3);
  }
}

// One calibration to judge and the file that names it in messages.
struct Judging {
  formats::Calibration calibration;
  std::string where;
};

Accumulated accumulate(const Truth& truth, const std::vector<Judging>& cals, const Judged& judged) {
  const TruthIndex ix = index_truth(truth);
  Accumulated acc;
  for (std::size_t ci = 0; ci < cals.size(); ++ci) {
    const formats::Calibration& cal = cals[ci].calibration;
    const std::string& where = cals[ci].where;
    const bool first = ci == 0;
    const Frames fr = gauge_frames(cal, ix, where);
    accumulate_intrinsics(cal, truth, &acc);
    // The worst of the calibrations; one without a finite RMS makes it
    // undetermined (NaN), which check() reports as a failure, never as 0 px.
    acc.reproj_rms = std::isfinite(cal.solver.rms_px) ? std::max(acc.reproj_rms, cal.solver.rms_px) : kNaN;
    if (judged.poses) accumulate_poses(cal, ix, fr, first, where, &acc);
    accumulate_facets(cal, truth, fr, first, &acc);
    if (first && judged.detections) accumulate_detections(cal, truth, &acc);
    if (first) accumulate_boards(cal, truth, fr, &acc);
  }
  return acc;
}

// ---------------------------------------------------------------------------
// Stage 2: check the thresholds.

struct Checked {
  std::vector<std::string> failures;  // "rotation_deg_median: 0.07 > 0.05"
  double recall = kNaN;
  bool passed() const { return failures.empty(); }
};

Checked check(const Accumulated& a, const Thresholds& th, const Judged& judged) {
  Checked out;
  auto limit = [&](const std::string& key, double value, double bound, bool is_min = false) {
    if (!std::isfinite(bound) || !std::isfinite(value)) return;
    if (is_min ? value < bound : value > bound) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "%s: %.6g %s %.6g", key.c_str(), value, is_min ? "<" : ">", bound);
      out.failures.push_back(buf);
    }
  };
  out.recall = a.eligible ? static_cast<double>(a.recalled) / a.eligible : kNaN;
  if (judged.poses) {
    limit("rotation_deg_median", median(a.rot_deg), th.rotation_deg_median);
    limit("rotation_deg_max", max_of(a.rot_deg), th.rotation_deg_max);
    limit("translation_mm_median", median(a.pos_mm), th.translation_mm_median);
    limit("translation_mm_max", max_of(a.pos_mm), th.translation_mm_max);
  }
  if (a.intrinsics_estimated) limit("focal_percent_max", a.focal_err, th.focal_percent_max);
  limit("facet_normal_deg_max", max_of(a.facet_normal_deg), th.facet_normal_deg_max);
  limit("facet_offset_mm_max", max_of(a.facet_offset_mm), th.facet_offset_mm_max);
  if (judged.reprojection) {
    limit("reprojection_rms_px_max", a.reproj_rms, th.reprojection_rms_px_max);
    if (!std::isfinite(a.reproj_rms) && std::isfinite(th.reprojection_rms_px_max))
      out.failures.push_back("reprojection_rms_px_max: undetermined (a calibration states no finite solver.rms_px)");
  }
  if (judged.detections) {
    limit("recall_min", out.recall, th.recall_min, true);
    limit("false_detections_max", a.false_det, th.false_detections_max);
  }
  if (judged.poses) {
    if (a.views_missing > 0) out.failures.push_back(std::to_string(a.views_missing) + " view(s) without a pose");
    if (a.rot_deg.empty()) out.failures.push_back("no view has a pose");
  }
  return out;
}

// ---------------------------------------------------------------------------
// Stage 3: report (verification.json's contents, the terminal table, the
// Markdown page and the plots).

std::optional<double> finite(double x) { return std::isfinite(x) ? std::optional<double>(x) : std::nullopt; }

formats::Verification verification_of(const Accumulated& a, const Checked& c, const Thresholds& th,
                                      const std::vector<Judging>& cals) {
  formats::Verification v;
  v.passed = c.passed();
  v.failures = c.failures;
  for (const Judging& j : cals) v.calibrations.push_back(j.where);
  {
    const auto k = Thresholds::keys();
    const double vals[] = {th.rotation_deg_median, th.rotation_deg_max,     th.translation_mm_median,
                           th.translation_mm_max,  th.focal_percent_max,    th.facet_normal_deg_max,
                           th.facet_offset_mm_max, th.reprojection_rms_px_max, th.recall_min,
                           th.false_detections_max};
    for (std::size_t i = 0; i < k.size(); ++i) v.thresholds[k[i]] = finite(vals[i]);
  }
  v.poses.views = a.views_total;
  v.poses.without_pose = a.views_missing;
  v.poses.status = a.status_counts;
  v.poses.rotation_deg = {finite(median(a.rot_deg)), finite(percentile(a.rot_deg, 0.95)), finite(max_of(a.rot_deg))};
  v.poses.translation_mm = {finite(median(a.pos_mm)), finite(percentile(a.pos_mm, 0.95)), finite(max_of(a.pos_mm))};
  v.poses.per_view = a.views_out;
  if (a.intrinsics_estimated) v.intrinsics = {finite(a.focal_err), finite(a.cx_err), finite(a.cy_err)};
  if (!a.facets_out.empty())
    v.facets = formats::FacetErrors{{finite(median(a.facet_normal_deg)), finite(max_of(a.facet_normal_deg))},
                                    {finite(median(a.facet_offset_mm)), finite(max_of(a.facet_offset_mm))},
                                    a.facet_wrong,
                                    a.facets_out};
  v.reprojection_rms_px = a.reproj_rms;
  v.detection = {a.eligible, a.recalled, finite(c.recall), a.false_det,
                 {finite(median(a.corner_refined)), finite(percentile(a.corner_refined, 0.95)),
                  finite(median(a.corner_library)), finite(percentile(a.corner_library, 0.95)), a.corner_refined.size()}};
  v.uncertainty = {a.pose_sigma.check(), a.intrinsic_sigma.check(), a.facet_sigma.check(),
                   "normalised errors pooled over every view" +
                       std::string(cals.size() > 1 ? " of every calibration" : "") +
                       "; an honest Gaussian covariance gives 68.3 / 95.4 / 99.7 % and mean d2 = 6"};
  return v;
}

// The trajectory metrics' rows of the table (verify --poses).
std::string trajectory_lines(const formats::TrajectoryErrors& tr) {
  std::ostringstream t;
  auto line = [&](const std::string& what, const std::string& value) {
    char buf[320];
    std::snprintf(buf, sizeof buf, "  %-34s %s\n", what.c_str(), value.c_str());
    t << buf;
  };
  auto three = [&](const formats::ErrorStatistics& s, double k, const char* f) {
    auto g = [&](const std::optional<double>& x) { return fmt(f, x ? *x * k : kNaN); };
    return g(s.rmse) + " / " + g(s.median) + " / " + g(s.max);
  };
  line("poses", tr.poses_file + " (" + tr.format + ": " + tr.format_note + ")");
  line("matched", tr.matching);
  line("alignment", tr.alignment + (tr.alignment == "sim3" ? ", scale " + fmt("%.6g", tr.scale) : ""));
  line("ATE (mm) rmse / median / max", three(tr.ate_translation_m, 1e3, "%.4f"));
  line("ATE rotation (deg) rmse / median / max", three(tr.ate_rotation_deg, 1, "%.5f"));
  const std::string over = "over " + fmt("%g", tr.rpe_delta) + " " + tr.rpe_unit + ", " +
                           std::to_string(tr.rpe_translation_m.count) + " pairs";
  line("RPE (mm) rmse / median / max", three(tr.rpe_translation_m, 1e3, "%.4f") + "  (" + over + ")");
  line("RPE rotation (deg) rmse / median / max", three(tr.rpe_rotation_deg, 1, "%.5f"));
  return t.str();
}

std::string table_of(const Accumulated& a, const Checked& c, const Thresholds& th, const fs::path& root,
                     std::size_t calibrations, const Judged& judged, const std::string& extra, bool external_corners) {
  std::ostringstream t;
  auto line = [&](const std::string& what, const std::string& value, const std::string& limit) {
    char buf[256];
    std::snprintf(buf, sizeof buf, "  %-34s %-28s %s\n", what.c_str(), value.c_str(), limit.c_str());
    t << buf;
  };
  t << "verification of " << root.string()
    << (calibrations > 1 ? " (" + std::to_string(calibrations) + " calibrations pooled)" : "") << "\n";
  if (judged.poses) {
    line("views with a pose", std::to_string(a.views_total - a.views_missing) + " / " + std::to_string(a.views_total), "");
    line("rotation error (deg) median / max", fmt("%.5f", median(a.rot_deg)) + " / " + fmt("%.5f", max_of(a.rot_deg)),
         "<= " + fmt("%g", th.rotation_deg_median) + " / " + fmt("%g", th.rotation_deg_max));
    line("translation error (mm) median / max", fmt("%.4f", median(a.pos_mm)) + " / " + fmt("%.4f", max_of(a.pos_mm)),
         "<= " + fmt("%g", th.translation_mm_median) + " / " + fmt("%g", th.translation_mm_max));
  }
  if (a.intrinsics_estimated) line("focal length error (%)", fmt("%.5f", a.focal_err), "<= " + fmt("%g", th.focal_percent_max));
  if (!a.facet_normal_deg.empty()) {
    line("facet normal error (deg) max", fmt("%.5f", max_of(a.facet_normal_deg)), "<= " + fmt("%g", th.facet_normal_deg_max));
    line("facet offset error (mm) max", fmt("%.4f", max_of(a.facet_offset_mm)), "<= " + fmt("%g", th.facet_offset_mm_max));
    line("wrong facet assignments", std::to_string(a.facet_wrong), "");
  }
  if (judged.reprojection)
    line("reprojection RMS (px)", fmt("%.4f", a.reproj_rms), "<= " + fmt("%g", th.reprojection_rms_px_max));
  if (judged.detections) {
    line("detection recall", std::to_string(a.recalled) + " / " + std::to_string(a.eligible), ">= " + fmt("%g", th.recall_min));
    line("false detections", std::to_string(a.false_det), "<= " + fmt("%g", th.false_detections_max));
    if (external_corners)
      line("corner error (px) median / p95",
           fmt("%.4f", median(a.corner_refined)) + " / " + fmt("%.4f", percentile(a.corner_refined, 0.95)), "");
    else
      line("corner error (px) median: refined / library",
           fmt("%.4f", median(a.corner_refined)) + " / " + fmt("%.4f", median(a.corner_library)), "");
  }
  if (a.boards_judged) {
    line("board detections used / truth", std::to_string(a.board_detections_used) + " / " +
                                               std::to_string(a.board_truth_observations), "");
    line("board corner error (px) median / max",
         fmt("%.4f", median(a.board_corner_px)) + " / " + fmt("%.4f", max_of(a.board_corner_px)), "");
  }
  if (!a.board_rot_deg.empty())
    line("board pose error (deg / mm) max", fmt("%.5f", max_of(a.board_rot_deg)) + " / " + fmt("%.4f", max_of(a.board_pos_mm)),
         "");
  const formats::SigmaCheck ps = a.pose_sigma.check();
  if (!a.pose_sigma.z.empty())
    line("pose errors within 1/2/3 sigma (%)",
         fmt("%.1f", 100 * *ps.within_1_sigma) + " / " + fmt("%.1f", 100 * *ps.within_2_sigma) + " / " +
             fmt("%.1f", 100 * *ps.within_3_sigma),
         "honest: 68.3 / 95.4 / 99.7");
  if (!a.pose_sigma.d2.empty())
    line("pose Mahalanobis mean d2", fmt("%.3f", ps.mahalanobis->mean_d2), "honest: 6 (chi2, 6 dof)");
  t << extra;
  t << (c.passed() ? "PASSED\n" : "FAILED:\n");
  for (const std::string& f : c.failures) t << "  " << f << "\n";
  return t.str();
}

std::string markdown_of(const Accumulated& a, const Checked& c, const std::string& table, const fs::path& root) {
  std::ostringstream md;
  md << "# Verification: " << root.filename().string() << "\n\n**" << (c.passed() ? "PASSED" : "FAILED") << "**\n\n";
  for (const std::string& f : c.failures) md << "- " << f << "\n";
  md << "\n```\n" << table << "```\n\n"
     << "![rotation error](verification/rotation_error.png)\n\n"
     << "![translation error](verification/translation_error.png)\n\n"
     << "![normalised errors](verification/normalised_errors.png)\n\n"
     << "| view | status | rotation (deg) | translation (mm) | RMS (px) | d2 |\n|---|---|---|---|---|---|\n";
  for (const formats::ViewError& r : a.views_out)
    md << "| " << r.name << " | " << r.status << " | " << fmt("%.5f", r.rotation_error_deg.value_or(kNaN)) << " | "
       << fmt("%.4f", r.translation_error_mm.value_or(kNaN)) << " | " << fmt("%.4f", r.rms_px.value_or(kNaN)) << " | "
       << fmt("%.2f", r.mahalanobis_d2.value_or(kNaN)) << " |\n";
  if (!a.facets_out.empty()) {
    md << "\n| facet | status | normal (deg) | offset (mm) |\n|---|---|---|---|\n";
    for (const formats::FacetError& r : a.facets_out)
      md << "| " << r.id << " | " << r.status << " | " << fmt("%.5f", r.normal_error_deg.value_or(kNaN)) << " | "
         << fmt("%.4f", r.offset_error_mm.value_or(kNaN)) << " |\n";
  }
  return md.str();
}

// Writes the plots; without gnuplot (or when it fails) one warning, and the
// numbers (verification.json, verification.md) are written all the same. A
// warning, not progress: printed with -q too.
void write_plots(const fs::path& dir, const Accumulated& a, const Thresholds& th) {
  if (!plot::available()) {
    std::fprintf(stderr, "verify: warning: plots left out: gnuplot not found on PATH (Debian: gnuplot-nox); "
                           "the numbers are in verification.json and verification.md\n");
    return;
  }
  try {
    plot::write_png(bars_figure("rotation error", "deg", a.rot_deg, a.rot_sigma_deg, th.rotation_deg_max),
                    dir / "rotation_error.png");
    plot::write_png(bars_figure("translation error", "mm", a.pos_mm, a.pos_sigma_mm, th.translation_mm_max),
                    dir / "translation_error.png");
    plot::write_png(histogram_figure(a.pose_sigma.z), dir / "normalised_errors.png");
  } catch (const std::exception& e) {
    std::fprintf(stderr, "verify: warning: plots left out: %s\n", e.what());
  }
}

// verification.json, verification.md and the plots.
void write_report(const fs::path& dir, const Accumulated& a, const Thresholds& th, const std::string& markdown,
                  const Json& verification) {
  fs::create_directories(dir / "verification");
  write_plots(dir / "verification", a, th);
  write_file_atomic(dir / "verification.md", markdown);
  write_json_file_atomic(dir / "verification.json", verification);  // formats::to_json(Verification) + "boards"
}

}  // namespace

VerifyResult verify(const fs::path& folder, const VerifyOptions& options) {
  const Dataset ds = load_dataset(folder);
  const std::optional<Truth> truth = load_truth(folder);
  if (!truth)
    throw InputError(folder.string() + ": no truth.json: a dataset without ground truth can be calibrated, not verified");
  std::vector<Judging> cals;
  Judged judged;
  std::optional<detail::ExternalCalibration> ext;
  if (options.external.any()) {
    if (!options.calibrations.empty())
      throw InputError("--calibration and --poses/--detections: expected one of them (--poses FILE.json judges a "
                       "calibration.json together with its trajectory metrics)");
    ext = detail::external_calibration(ds, *truth, options.external);
    judged = ext->judged;
    cals.push_back(Judging{ext->calibration, ext->where});
  } else {
    std::vector<fs::path> cal_files = options.calibrations;
    if (cal_files.empty()) cal_files.push_back(ds.root / "calibration.json");
    for (const fs::path& f : cal_files) cals.push_back(Judging{formats::read_calibration(f), f.string()});
  }

  const Accumulated acc = accumulate(*truth, cals, judged);
  const Checked checked = check(acc, options.thresholds, judged);
  VerifyResult out;
  out.failures = checked.failures;
  out.passed = checked.passed();
  formats::Verification v = verification_of(acc, checked, options.thresholds, cals);
  if (ext) {
    v.trajectory = ext->trajectory;
    v.external_detections = ext->detections;
  }
  out.verification = formats::to_json(v);
  if (acc.boards_judged) {
    const auto num = [](double x) { return std::isfinite(x) ? Json(x) : Json(nullptr); };
    out.verification["boards"] = {
        {"detections", acc.board_detections},
        {"detections_used", acc.board_detections_used},
        {"truth_observations", acc.board_truth_observations},
        {"corners", acc.board_corner_px.size()},
        {"corner_error_px", {{"median", num(median(acc.board_corner_px))},
                             {"p95", num(percentile(acc.board_corner_px, 0.95))},
                             {"max", num(max_of(acc.board_corner_px))}}},
        {"pose_error", {{"rotation_deg_max", num(max_of(acc.board_rot_deg))},
                        {"translation_mm_max", num(max_of(acc.board_pos_mm))}}}};
  }
  out.table = table_of(acc, checked, options.thresholds, ds.root, cals.size(), judged,
                       v.trajectory ? trajectory_lines(*v.trajectory) : std::string(),
                       v.external_detections.has_value());
  write_report(options.output_dir.empty() ? ds.root : options.output_dir, acc, options.thresholds,
               markdown_of(acc, checked, out.table, ds.root), out.verification);
  return out;
}

}  // namespace lfsim::calib
