// calibration.json (built as formats::Calibration from the pipeline's state,
// written by lfsim_formats) and overlay images.
#include "lfsim/calib/internal/output.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdint>
#include <cstdlib>
#include <iterator>
#include <limits>

#include <Eigen/Eigenvalues>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "lfsim/calib/internal/png_writer.h"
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
// uncertainty means and keeps calibration.json bit-identical. A value that
// is not finite stays so: the writer turns it into null (the null rule).
double stated(double x) {
  if (!std::isfinite(x)) return x;
  if (x == 0) return 0.0;
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.10g", x);
  return std::strtod(buf, nullptr);
}

template <int N>
Eigen::Matrix<double, N, N> stated(const Eigen::Matrix<double, N, N>& m) {
  Eigen::Matrix<double, N, N> out;
  for (int i = 0; i < N; ++i)
    for (int k = 0; k < N; ++k) out(i, k) = stated(m(i, k));
  return out;
}

// Standard deviation from a variance; not finite when the variance is not.
double sigma_of(double variance) {
  return std::isfinite(variance) ? stated(std::sqrt(std::max(0.0, variance))) : variance;
}

// Largest standard deviation of a symmetric block (worst direction, mrcal style).
double worst_sigma(const Eigen::MatrixXd& block) {
  if (!block.allFinite()) return std::numeric_limits<double>::quiet_NaN();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(block);
  return std::sqrt(std::max(0.0, es.eigenvalues().maxCoeff()));
}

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

bool solved(const CalibrationState& st) { return st.bundle->status != Status::kInsufficient; }

// Pixel where the estimate puts inner corner `id` of a board detection in view v.
std::optional<Vec2> board_reprojection(const CalibrationState& st, std::size_t v, const BoardDetection& d, int id) {
  const BundleResult& ba = *st.bundle;
  const int vs = st.view_slot[v];
  if (vs < 0 || !solved(st) || d.board < 0 || st.board_slot[d.board] < 0) return std::nullopt;
  const Vec3 X = ba.T_world_tag[st.board_slot[d.board]] * st.dataset->boards[d.board].layout.inner_corner(id);
  return ba.camera.project(ba.T_world_cam[vs].inverse() * X);
}

// A covariance the bundle adjustment could not determine is written as null
// with status ill_conditioned, never as the zeros BundleResult holds for it:
// zero would state an exact estimate.
constexpr const char* kUnknownCovariance =
    "covariance undetermined (the data do not fix this estimate in every direction), written as null";

void append_note(std::string& note, const std::string& text) { note += (note.empty() ? "" : "; ") + text; }

formats::CameraEstimate camera_estimate(const CalibrationState& st) {
  const BundleResult& ba = *st.bundle;
  formats::CameraEstimate c;
  c.model = st.camera;
  c.estimated = st.intrinsics_estimated;
  if (st.intrinsics_estimated) c.status = solved(st) ? st.intrinsics_status : Status::kInsufficient;
  if (st.intrinsics_estimated && solved(st) && !ba.covariance_known) {
    c.status = Status::kIllConditioned;
    append_note(c.note, kUnknownCovariance);
  } else if (st.intrinsics_estimated && solved(st)) {
    c.covariance = stated(ba.camera_covariance);
    std::array<double, 9> sigma;
    for (int i = 0; i < 9; ++i) sigma[i] = sigma_of(ba.camera_covariance(i, i));
    c.sigma = sigma;
  }
  std::string note = st.intrinsics_note;
  if (!c.note.empty()) append_note(note, c.note);
  c.note = note;
  return c;
}

formats::Gauge gauge_of(const CalibrationState& st) {
  if (!st.layout_estimated) return {"marker_map", -1, "world frame of the marker map in dataset.json", ""};
  if (st.gauge_tag_id < 0) {
    const auto given = std::count(st.tag_given.begin(), st.tag_given.end(), true);
    std::string note = "world frame of the marker map in dataset.json: the " + std::to_string(given) +
                       " tag(s) with T_world_tag keep their given poses (held), the others are estimated";
    if (!st.layout_note.empty()) note += "; " + st.layout_note;
    return {"marker_map", -1, note, ""};
  }
  return {"tag", st.gauge_tag_id,
          "marker map without poses: tag " + std::to_string(st.gauge_tag_id) +
              " defines the world frame (T_world_tag = identity); " + st.layout_note, ""};
}

formats::ViewEstimate view_estimate(const CalibrationState& st, std::size_t v) {
  const BundleResult& ba = *st.bundle;
  const int vs = st.view_slot[v];
  formats::ViewEstimate e;
  e.name = st.dataset->views[v].name;
  e.status = st.poses[v].status;
  e.note = st.poses[v].note;
  if (!st.view_notes[v].empty()) e.note += (e.note.empty() ? "" : "; ") + st.view_notes[v];
  if (vs >= 0 && solved(st)) {
    e.status = ba.view_status[vs] == Status::kOk ? e.status : ba.view_status[vs];
    e.T_world_cam = ba.T_world_cam[vs];
    e.rms_px = ba.view_rms_px[vs];
    if (ba.view_status[vs] == Status::kInsufficient) {
      append_note(e.note, "fewer than 4 usable corners: held at its initial pose, no covariance");
    } else if (ba.view_status[vs] == Status::kIllConditioned || !ba.covariance_known) {
      e.status = Status::kIllConditioned;
      append_note(e.note, kUnknownCovariance);
    } else {
      const Mat6& c = ba.view_covariance[vs];
      e.covariance = stated(c);
      e.sigma_rotation_deg = stated(worst_sigma(c.topLeftCorner<3, 3>()) * kRadToDeg);
      e.sigma_position_mm = stated(worst_sigma(c.bottomRightCorner<3, 3>()) * 1e3);
    }
  } else {
    if (e.status == Status::kOk) e.status = Status::kInsufficient;
    if (e.note.empty()) e.note = "no pose: not enough observations";
  }
  if (v < st.inconsistency.size() && !st.inconsistency[v].empty()) {
    e.status = Status::kInconsistent;
    append_note(e.note, st.inconsistency[v]);
  }
  e.tags_used = st.poses[v].tags;
  e.ippe_ambiguous = st.poses[v].ambiguous;
  return e;
}

formats::TagEstimate tag_estimate(const CalibrationState& st, std::size_t i) {
  const BundleResult& ba = *st.bundle;
  formats::TagEstimate t;
  t.id = st.markers[i].id;
  t.family = st.markers[i].family;
  t.size = st.markers[i].size;
  const int ts = st.tag_slot[i];
  if (ts >= 0 && solved(st)) {
    t.T_world_tag = ba.T_world_tag[ts];
    t.gauge = st.markers[i].id == st.gauge_tag_id;
    t.status = ba.tag_status[ts];
    const bool given = i < st.tag_given.size() && st.tag_given[i];
    if (given) {
      t.status = Status::kOk;
      t.note = "pose given by dataset.json, held";
      t.covariance = Mat6::Zero();
    } else if (t.status == Status::kInsufficient) {
      t.note = "fewer than 4 usable corners: held at its initial pose";
    } else if (!t.gauge && (t.status == Status::kIllConditioned || !ba.covariance_known)) {
      t.status = Status::kIllConditioned;
      t.note = kUnknownCovariance;
    } else {
      t.covariance = stated(ba.tag_covariance[ts]);
    }
    if (!given && !t.gauge && i < st.tag_notes.size() && !st.tag_notes[i].empty() && t.status != Status::kInsufficient) {
      if (t.status == Status::kOk) t.status = Status::kIllConditioned;
      append_note(t.note, st.tag_notes[i]);
    }
  } else {
    t.status = Status::kInsufficient;
    t.note = "never detected";
  }
  return t;
}

formats::FacetEstimate facet_estimate(const CalibrationState& st, int f) {
  const BundleResult& ba = *st.bundle;
  formats::FacetEstimate e;
  e.id = f;
  e.note = st.facet_notes[f];
  const int slot = st.facet_slot[f];
  if (slot >= 0 && solved(st)) {
    e.plane = ba.facets[slot];
    e.status = ba.facet_status[slot];
    if (e.status == Status::kIllConditioned || (e.status == Status::kOk && !ba.covariance_known)) {
      e.status = Status::kIllConditioned;
      append_note(e.note, kUnknownCovariance);
    } else if (e.status != Status::kInsufficient) {
      const Eigen::Matrix4d& c = ba.facet_covariance[slot];
      e.covariance = stated(c);
      const Eigen::Matrix3d cn = c.topLeftCorner<3, 3>();
      e.sigma_normal_deg = stated(worst_sigma(cn) * kRadToDeg);
      e.sigma_offset_mm = std::isfinite(c(3, 3)) ? stated(std::sqrt(std::max(0.0, c(3, 3))) * 1e3) : c(3, 3);
    }
  } else {
    e.status = Status::kInsufficient;
  }
  return e;
}

std::vector<formats::Detection> detections_of(const CalibrationState& st) {
  std::vector<formats::Detection> out;
  for (std::size_t v = 0; v < st.detections->size(); ++v)
    for (const TagDetection& d : (*st.detections)[v].tags) {
      formats::Detection e;
      e.view = st.dataset->views[v].name;
      e.tag = d.id;
      e.family = d.family;
      e.mirrored = d.mirrored;
      e.facet = d.facet >= 0 ? d.facet : -1;
      for (int k = 0; k < 4; ++k) {
        e.corners_px[k] = d.corners[k];
        e.library_corners_px[k] = d.corners_library[k];
        e.reprojected_px[k] = reprojection(st, v, d, k);
      }
      e.refined = d.refined;
      e.refine_note = d.refine_note;
      e.hamming = d.hamming;
      e.decision_margin = d.decision_margin;
      const std::size_t i = static_cast<std::size_t>(&d - (*st.detections)[v].tags.data());
      const bool excluded = st.excluded && v < st.excluded->size() && i < (*st.excluded)[v].size() &&
                            !(*st.excluded)[v][i].empty();
      e.used = !d.rejected && !excluded && static_cast<bool>(reprojection(st, v, d, 0));
      e.rejected_as_outlier = d.rejected;
      out.push_back(e);
    }
  return out;
}

formats::SolverReport solver_report(const CalibrationState& st) {
  const BundleResult& ba = *st.bundle;
  const BundleOptions& bo = st.bundle_options;
  formats::SolverReport s;
  s.status = ba.status;
  s.message = ba.message;
  s.rms_px = ba.rms_px;
  s.sigma_px = ba.sigma_px;
  s.iterations = ba.iterations;
  s.residuals = ba.residuals;
  s.parameters = ba.parameters;
  s.loss = bo.loss;
  s.loss_scale_px = bo.loss_scale_px;
  s.derivatives = bo.analytic_derivatives ? "analytic" : "automatic";
  for (const Json& c : st.noise_model) {
    formats::NoiseClass n;
    n.corners = c.at("corners").get<std::string>();
    n.shortest_side_px_from = c.at("shortest_side_px_from").get<double>();
    if (!c.at("shortest_side_px_to").is_null()) n.shortest_side_px_to = c["shortest_side_px_to"].get<double>();
    n.detections = c.at("detections").get<int>();
    if (!c.at("sigma_px").is_null()) n.sigma_px = c["sigma_px"].get<double>();
    s.noise_model.push_back(n);
  }
  s.estimated_intrinsics = bo.estimate_intrinsics;
  s.estimated_tags = bo.estimate_tags;
  s.estimated_facets = bo.estimate_facets;
  return s;
}

// calibration.json "boards" (docs/calibration.md "Boards"): per dataset
// board its estimated pose, covariance (as a tag's) and status.
std::vector<formats::BoardEstimate> boards_of(const CalibrationState& st) {
  const BundleResult& ba = *st.bundle;
  std::vector<formats::BoardEstimate> out;
  for (std::size_t b = 0; b < st.dataset->boards.size(); ++b) {
    const formats::BoardInfo& info = st.dataset->boards[b];
    const int bs = st.board_slot[b];
    formats::BoardEstimate e;
    e.name = info.name;
    e.type = info.layout.type;
    e.note = st.board_poses->notes[b];
    const bool held = st.board_poses->held[b], gauge = static_cast<int>(b) == st.board_poses->gauge;
    if (bs >= 0 && solved(st)) {
      e.T_world_board = ba.T_world_tag[bs];
      e.status = held || gauge ? Status::kOk : ba.tag_status[bs];
      if (held || gauge) {
        e.covariance = Mat6::Zero();
      } else if (e.status == Status::kOk && ba.covariance_known) {
        e.covariance = Mat6(stated(ba.tag_covariance[bs]));
      } else if (e.status != Status::kInsufficient) {
        e.status = Status::kIllConditioned;
        append_note(e.note, kUnknownCovariance);
      }
    } else if (e.note.empty()) {
      e.note = "never detected";
    }
    e.gauge = gauge && bs >= 0;
    out.push_back(e);
  }
  return out;
}

// calibration.json "board_detections": every board found in every view,
// its corners by id with the estimate's reprojections.
std::vector<formats::BoardDetection> board_detections_of(const CalibrationState& st) {
  std::vector<formats::BoardDetection> out;
  for (std::size_t v = 0; v < st.boards->views.size(); ++v)
    for (const BoardDetection& d : st.boards->views[v]) {
      formats::BoardDetection e;
      e.view = st.dataset->views[v].name;
      e.board = st.dataset->boards[d.board].name;
      e.markers = d.markers;
      e.ids = d.ids;
      e.corners_px = d.corners;
      for (std::size_t i = 0; i < d.ids.size(); ++i) {
        const std::optional<Vec2> q = board_reprojection(st, v, d, d.ids[i]);
        e.reprojected_px.push_back(q);
        e.used.push_back(d.usable() && !d.rejected[i] && q.has_value());
      }
      e.note = d.note;
      out.push_back(e);
    }
  return out;
}

}  // namespace

formats::Calibration calibration_of(const CalibrationState& st, const StageTimes& times) {
  formats::Calibration cal;
  cal.camera = camera_estimate(st);
  cal.gauge = gauge_of(st);
  for (std::size_t v = 0; v < st.dataset->views.size(); ++v) cal.views.push_back(view_estimate(st, v));
  if (st.layout_estimated)
    for (std::size_t i = 0; i < st.markers.size(); ++i) cal.tags.push_back(tag_estimate(st, i));
  for (int f = 0; f < st.dataset->facet_count; ++f) cal.facets.push_back(facet_estimate(st, f));
  cal.detections = detections_of(st);
  if (st.boards && !st.dataset->boards.empty()) {
    cal.boards = boards_of(st);
    cal.board_detections = board_detections_of(st);
    const int g = st.board_poses->gauge;
    if (g >= 0 && st.board_slot[g] >= 0) {
      const std::string& name = st.dataset->boards[g].name;
      cal.gauge = {"board", -1,
                   "no tag of known pose seen: board " + name + " defines the world frame (T_world_board = identity)",
                   name};
    }
  }
  cal.solver = solver_report(st);
  const DetectorOptions& d = st.detector;
  cal.detector = {d.family, d.decimate, d.sigma, d.max_hamming, d.mirrored, d.refine};
  cal.times = {times.load, times.detection, times.pnp, times.intrinsics, times.bundle, times.facets, times.write};
  cal.images = st.encoding;
  cal.warnings = st.warnings;
  return cal;
}

void write_calibration_json(const CalibrationState& st, const fs::path& path, const StageTimes& times) {
  formats::write_calibration(path, calibration_of(st, times));
}

cv::Mat overlay_base(const cv::Mat& decoded) {
  LFSIM_CHECK(decoded.depth() == CV_8U || decoded.depth() == CV_16U);
  cv::Mat bytes = decoded;
  if (decoded.depth() == CV_16U) {
    // libpng's 16 -> 8 bit conversion under cv::IMREAD_COLOR: the high byte.
    bytes.create(decoded.size(), CV_MAKETYPE(CV_8U, decoded.channels()));
    for (int y = 0; y < decoded.rows; ++y) {
      const std::uint16_t* src = decoded.ptr<std::uint16_t>(y);
      std::uint8_t* dst = bytes.ptr<std::uint8_t>(y);
      for (std::size_t i = 0; i < static_cast<std::size_t>(decoded.cols) * decoded.channels(); ++i)
        dst[i] = static_cast<std::uint8_t>(src[i] >> 8);
    }
  }
  cv::Mat grey;
  if (bytes.channels() == 3)
    cv::cvtColor(bytes, grey, cv::COLOR_BGR2GRAY);
  else if (bytes.channels() == 4)
    cv::cvtColor(bytes, grey, cv::COLOR_BGRA2GRAY);  // alpha dropped, as imread does
  else
    grey = bytes;
  // Dimmed so the marks stand out (a new matrix: `decoded` is not written):
  // the grey levels 0 .. kOverlayGreys - 1, which are also their palette indices.
  static const cv::Mat dim = [] {
    cv::Mat lut(1, 256, CV_8U);
    for (int g = 0; g < 256; ++g) lut.at<std::uint8_t>(g) = cv::saturate_cast<std::uint8_t>(g * 0.6);
    return lut;
  }();
  cv::Mat dimmed;
  cv::LUT(grey, dim, dimmed);
  return dimmed;
}

const std::vector<PaletteColour>& overlay_palette() {
  // The marks' colours in OverlayMark's order.
  static constexpr PaletteColour kMarks[] = {
      {0, 255, 0},      // detected
      {255, 0, 255},    // mirrored
      {255, 0, 0},      // reprojected
      {255, 220, 0},    // residual
      {0, 255, 255},    // board
      {64, 128, 255},   // board_unused
      {255, 255, 255},  // legend
  };
  static_assert(std::size(kMarks) == static_cast<std::size_t>(OverlayMark::legend) + 1);
  static const std::vector<PaletteColour> palette = [] {
    std::vector<PaletteColour> p;
    for (int g = 0; g < kOverlayGreys; ++g) {
      const auto v = static_cast<std::uint8_t>(g);
      p.push_back({v, v, v});
    }
    p.insert(p.end(), std::begin(kMarks), std::end(kMarks));
    return p;
  }();
  return palette;
}

namespace {

cv::Scalar mark(OverlayMark m) { return cv::Scalar(kOverlayGreys + static_cast<int>(m)); }

// View v's overlay on its decoded image, PNG-encoded.
std::vector<unsigned char> overlay_png(const CalibrationState& st, std::size_t v, const cv::Mat& decoded, double gain) {
  const Dataset& ds = *st.dataset;
  cv::Mat img = overlay_base(decoded);
  const int shift = 4, one = 1 << shift;
  auto P = [&](const Vec2& q) { return cv::Point(static_cast<int>(std::lround((q.x()) * one)),
                                                 static_cast<int>(std::lround((q.y()) * one))); };
  // Palette indices do not blend: the marks are drawn without anti-aliasing.
  for (const TagDetection& d : (*st.detections)[v].tags) {
    const cv::Scalar det_colour = mark(d.mirrored ? OverlayMark::mirrored : OverlayMark::detected);
    for (int k = 0; k < 4; ++k)
      cv::line(img, P(d.corners[k]), P(d.corners[(k + 1) % 4]), det_colour, 1, cv::LINE_8, shift);
    for (int k = 0; k < 4; ++k) {
      cv::circle(img, P(d.corners[k]), 3 * one, det_colour, 1, cv::LINE_8, shift);
      if (const auto q = reprojection(st, v, d, k)) {
        const Vec2 tip = d.corners[k] + gain * (*q - d.corners[k]);
        cv::line(img, P(d.corners[k]), P(tip), mark(OverlayMark::residual), 1, cv::LINE_8, shift);
        cv::drawMarker(img, cv::Point(static_cast<int>(std::lround(q->x())), static_cast<int>(std::lround(q->y()))),
                       mark(OverlayMark::reprojected), cv::MARKER_CROSS, 6, 1);
      }
    }
    const Vec2 c = (d.corners[0] + d.corners[2]) * 0.5;
    const std::string label = std::to_string(d.id) + (d.mirrored ? " f" + std::to_string(d.facet) : "");
    cv::putText(img, label, cv::Point(static_cast<int>(c.x()) - 8, static_cast<int>(c.y()) + 4),
                cv::FONT_HERSHEY_SIMPLEX, 0.4, det_colour, 1, cv::LINE_8);
  }
  if (st.boards && v < st.boards->views.size())
    for (const BoardDetection& d : st.boards->views[v]) {
      const cv::Scalar colour = mark(d.usable() ? OverlayMark::board : OverlayMark::board_unused);
      for (std::size_t i = 0; i < d.ids.size(); ++i) {
        cv::circle(img, P(d.corners[i]), 2 * one, colour, 1, cv::LINE_8, shift);
        if (const auto q = board_reprojection(st, v, d, d.ids[i])) {
          cv::line(img, P(d.corners[i]), P(d.corners[i] + gain * (*q - d.corners[i])), mark(OverlayMark::residual), 1,
                   cv::LINE_8, shift);
          cv::drawMarker(img, cv::Point(static_cast<int>(std::lround(q->x())), static_cast<int>(std::lround(q->y()))),
                         mark(OverlayMark::reprojected), cv::MARKER_CROSS, 4, 1);
        }
      }
    }
  char legend[200];
  std::snprintf(legend, sizeof legend, "%s: green/magenta detected (direct/mirror), red reprojected, yellow residual x%g",
                ds.views[v].name.c_str(), gain);
  cv::putText(img, legend, cv::Point(8, 18), cv::FONT_HERSHEY_SIMPLEX, 0.5, mark(OverlayMark::legend), 1, cv::LINE_8);
  // Stored, not compressed: deflating a noisy 1280x960 view costs 14 ms for
  // 0.84 MB, storing it 2 ms for 1.23 MB (docs/calibration.md "Cost").
  return encode_png_indexed8(img, overlay_palette(), 0);
}

}  // namespace

void write_overlays(const CalibrationState& st, const fs::path& folder, double gain, int threads, ViewImages& images) {
  fs::create_directories(folder);
  const Dataset& ds = *st.dataset;
  // Each view's overlay is its own file (draw on the decoded image, encode,
  // write; the image is then no longer held): the views in parallel, every
  // file the same whatever the thread count.
  tbb::task_arena arena(threads > 0 ? threads : tbb::task_arena::automatic);
  arena.execute([&] {
    tbb::parallel_for(std::size_t{0}, ds.views.size(), [&](std::size_t v) {
      const std::vector<unsigned char> png = overlay_png(st, v, images.take(v), gain);
      write_file_atomic(folder / (ds.views[v].name + ".png"), std::string(png.begin(), png.end()));
    });
  });
}

}  // namespace lfsim::calib
