// The simulation -> calibration sweep (report.h, run_calibration_sweep): for
// each rig, integrator x samples per pixel x sensor model on/off, a capture is
// simulated, calibrated from its images alone and verified against its truth.
// The cost is the simulation's render time per view; the errors are what
// `lfsim verify` measures. The report's central plot: what a dataset whose
// errors are limited by the truth, not by render noise, costs.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "lfsim/calib/calibrate.h"
#include "lfsim/calib/verify.h"
#include "lfsim/core/error.h"
#include "lfsim/formats/dataset.h"
#include "lfsim/formats/verification.h"
#include "lfsim/report/report.h"
#include "lfsim/sim/rig.h"
#include "lfsim/sim/simulate.h"
#include "sweep_shared.h"

namespace fs = std::filesystem;

namespace lfsim::report {

namespace {

using detail::cell;
using detail::Clock;
using detail::num;
using detail::seconds_since;

struct Point {
  std::string rig;
  std::string integrator;
  int spp = 0;
  bool sensor = false;
  std::string id() const {
    return rig + "-" + integrator + "-" + std::to_string(spp) + (sensor ? "-sensor" : "");
  }
  std::string label() const {
    return rig + ", " + integrator + " at " + std::to_string(spp) + " spp, sensor model " + (sensor ? "on" : "off");
  }
};

struct Plan {
  std::vector<std::string> rigs;
  std::vector<std::string> integrators;
  std::vector<int> spp;
  std::vector<std::string> sensor_rigs;  // rigs also simulated with the sensor model
  // Points whose simulation is predicted (from the last point of the same rig
  // and integrator) to take longer than point_budget_s, or to end the sweep
  // after total_budget_s, are left out.
  double point_budget_s = 0, total_budget_s = 0;
};

Plan make_plan(const ReportOptions& o) {
  Plan p;
  p.rigs = o.rig ? std::vector<std::string>{*o.rig}
                 : std::vector<std::string>{"tagroom-grid", "tagroom-orbit", "tagroom-mirrors"};
  if (o.quick) {
    p.integrators = {"direct"};
    p.spp = {4, 16};
    p.sensor_rigs = {p.rigs.back()};  // the mirror rig by default: one view, the cheapest
    p.point_budget_s = p.total_budget_s = 1e9;
  } else {
    p.integrators = {"direct", "path"};
    p.spp = {4, 16, 64, 256};
    p.sensor_rigs = p.rigs;
    p.point_budget_s = 300;
    p.total_budget_s = 35 * 60;
  }
  return p;
}

// spp-major: the cheap settings of every rig first, so that what the budget
// leaves out is the most expensive end of each curve.
std::vector<Point> points_of(const Plan& p) {
  std::vector<Point> out;
  for (int spp : p.spp)
    for (const std::string& rig : p.rigs)
      for (const std::string& integ : p.integrators)
        for (bool sensor : {false, true}) {
          if (sensor && std::find(p.sensor_rigs.begin(), p.sensor_rigs.end(), rig) == p.sensor_rigs.end()) continue;
          if (sensor && integ != p.integrators.front()) continue;  // the sensor model's cost is the integrator's
          out.push_back({rig, integ, spp, sensor});
        }
  return out;
}

// The views a sweep point simulates: a grid keeps its four corners and its
// centre, so that the whole baseline stays; other paths keep 4 evenly spaced
// views. The pose errors are per view: fewer views change their medians'
// spread, not their level (the intrinsics come from dataset.json).
void thin_views(sim::Rig& rig) {
  std::vector<sim::View> kept;
  if (rig.grid && rig.grid->rows >= 3 && rig.grid->columns >= 3) {
    const int R = rig.grid->rows - 1, C = rig.grid->columns - 1;
    for (const sim::View& v : rig.views) {
      const int r = v.grid_row, c = v.grid_column;
      const bool edge_r = r == 0 || r == R, edge_c = c == 0 || c == C;
      const bool centre = 2 * r == R && 2 * c == C;
      if ((edge_r && edge_c) || centre) kept.push_back(v);
    }
  } else {
    const std::size_t n = std::min<std::size_t>(rig.views.size(), 4);
    for (std::size_t i = 0; i < n; ++i) kept.push_back(rig.views[i * rig.views.size() / n]);
  }
  for (sim::View& v : kept) v.grid_row = v.grid_column = -1;
  rig.views = std::move(kept);
  rig.grid.reset();  // a subset of the grid's views is no longer the full grid
  rig.path_type = "poses";
}

// The rig of a sweep point. Quick: the camera scaled down (the tags stay
// detectable: 480 px wide, 640 through mirrors).
sim::Rig point_rig(const Point& p, bool quick, std::uint64_t seed) {
  sim::Rig rig = sim::load_rig(p.rig);
  sim::apply_overrides(rig, p.spp, p.integrator);
  rig.render.seed += seed - 1;  // the report's default seed 1 keeps the rig's own
  rig.sensor.enabled = p.sensor;
  if (rig.views.size() > 1) thin_views(rig);
  if (quick) {
    const CameraModel cam = rig.camera ? *rig.camera : detail::scene_camera(rig.scene_path.string()).model;
    const int width = rig.mirrors ? 640 : 480;
    if (cam.width > width) rig.camera = detail::scaled_camera(cam, width);
  }
  rig.exports.clear();
  rig.aov = false;
  return rig;
}

struct Measured {
  int views = 0, width = 0;
  double s_per_view = 0, calibrate_s = 0;
  std::optional<formats::Verification> verification;
  std::string failure;
  fs::path overlay;  // the first view's overlay, when written
};

Measured run_point(const sim::Rig& rig, const fs::path& folder, int threads) {
  Measured m;
  std::error_code ec;
  fs::remove_all(folder, ec);  // a fresh capture: its render time is measured, not resumed
  fs::create_directories(folder.parent_path());
  sim::SimulateOptions so;
  so.output = folder;
  so.threads = threads;
  so.quiet = true;
  so.progress = false;
  const sim::SimulateReport sr = sim::simulate(rig, so);
  m.views = sr.views_rendered;
  m.s_per_view = sr.render_s / std::max(1, sr.views_rendered);

  calib::CalibrateOptions co;
  co.detector.threads = threads;
  co.quiet = true;
  const Clock::time_point t0 = Clock::now();
  const calib::CalibrationReport cr = calib::calibrate(folder, co);
  m.calibrate_s = seconds_since(t0);
  const formats::Dataset ds = formats::read_dataset(folder);
  if (ds.camera) m.width = ds.camera->width;
  if (!ds.views.empty()) {
    const fs::path overlay = folder / "overlay" / (ds.views.front().name + ".png");
    if (fs::exists(overlay)) m.overlay = overlay;
  }
  if (cr.calibration_json.empty()) {
    m.failure = cr.failure.empty() ? "no calibration written" : cr.failure;
    return m;
  }
  calib::VerifyOptions vo;
  vo.quiet = true;
  const calib::VerifyResult vr = calib::verify(folder, vo);
  m.verification = formats::verification_from_json(vr.verification, (folder / "verification.json").string());
  if (!cr.failure.empty()) m.failure = cr.failure;
  return m;
}

std::vector<Column> columns() {
  return {{"rig", "rig", ""},
          {"integrator", "integrator", ""},
          {"spp", "samples per pixel", ""},
          {"sensor_model", "sensor model", ""},
          {"views", "views", ""},
          {"width", "image width", "px"},
          {"s_per_view", "simulation per view", "s"},
          {"calibrate_s", "calibrate", "s"},
          {"refined_corner_px", "refined corner error, median", "px"},
          {"library_corner_px", "library corner error, median", "px"},
          {"rotation_deg", "rotation error, median", "deg"},
          {"translation_mm", "translation error, median", "mm"},
          {"facet_normal_deg_max", "facet normal error, max", "deg"},
          {"facet_offset_mm_max", "facet offset error, max", "mm"},
          {"sigma1", "pose errors within 1 sigma", ""},
          {"sigma2", "pose errors within 2 sigma", ""},
          {"sigma3", "pose errors within 3 sigma", ""},
          {"passed", "verification passed", ""}};
}

std::vector<Json> row_of(const Point& p, const Measured& m) {
  std::vector<Json> row = {p.rig, p.integrator, p.spp, p.sensor, m.views,
                           m.width > 0 ? Json(m.width) : Json(nullptr), cell(m.s_per_view), cell(m.calibrate_s)};
  if (!m.verification) {
    row.resize(columns().size(), nullptr);
    row.back() = false;
    return row;
  }
  const formats::Verification& v = *m.verification;
  row.push_back(cell(v.detection.corner_error_px.refined_median));
  row.push_back(cell(v.detection.corner_error_px.library_median));
  row.push_back(cell(v.poses.rotation_deg.median));
  row.push_back(cell(v.poses.translation_mm.median));
  row.push_back(v.facets ? cell(v.facets->normal_error_deg.max) : Json(nullptr));
  row.push_back(v.facets ? cell(v.facets->offset_error_mm.max) : Json(nullptr));
  row.push_back(cell(v.uncertainty.poses.within_1_sigma));
  row.push_back(cell(v.uncertainty.poses.within_2_sigma));
  row.push_back(cell(v.uncertainty.poses.within_3_sigma));
  row.push_back(v.passed);
  return row;
}

// Rows grouped by rig (in the plan's order), each rig's rows by simulation
// time per view: a plot's series then runs from cheap to dear.
void sort_rows(Table& t, const std::vector<std::string>& rigs) {
  const int ri = t.column("rig"), si = t.column("s_per_view");
  auto rank = [&](const std::vector<Json>& r) {
    return std::find(rigs.begin(), rigs.end(), r[ri].get<std::string>()) - rigs.begin();
  };
  auto cost = [&](const std::vector<Json>& r) { return r[si].is_number() ? r[si].get<double>() : 1e300; };
  std::stable_sort(t.rows.begin(), t.rows.end(), [&](const auto& a, const auto& b) {
    return rank(a) != rank(b) ? rank(a) < rank(b) : cost(a) < cost(b);
  });
}

std::string setting_text(const Table& t, std::size_t r, bool mention_sensor) {
  const auto& row = t.rows[r];
  std::string s = row[t.column("integrator")].get<std::string>() + " at " +
                  std::to_string(row[t.column("spp")].get<int>()) + " spp";
  if (mention_sensor) s += row[t.column("sensor_model")].get<bool>() ? " with the sensor model" : " without the sensor model";
  return s;
}

std::string mm_text(double mm) { return mm >= 1 ? num(mm, "%.0f") : mm >= 0.1 ? num(mm, "%.1f") : num(mm, "%.2f"); }

std::vector<std::string> recommendations(const Table& t, const std::vector<std::string>& rigs) {
  std::vector<std::string> out;
  for (const std::string& rig : rigs) {
    const Table sub = detail::rows_where(t, "rig", rig);
    if (sub.rows.empty()) continue;
    bool both_sensor = false;
    for (const auto& r : sub.rows) both_sensor = both_sensor || r[sub.column("sensor_model")].get<bool>();
    for (double target : {1.0, 0.1, 0.01}) {
      const std::optional<std::size_t> best = cheapest_within(sub, "s_per_view", "translation_mm", target);
      const std::string of = "For a translation median of " + mm_text(target) + " mm";
      if (best) {
        out.push_back(of + " on " + rig + ", use " + setting_text(sub, *best, both_sensor) + ": " +
                      detail::short_num(sub.rows[*best][sub.column("s_per_view")].get<double>()) + " s per view.");
        continue;
      }
      // The most accurate row, to say how far the sweep got; smaller targets
      // are then out of reach too.
      std::optional<std::size_t> closest;
      const int ti = sub.column("translation_mm");
      for (std::size_t r = 0; r < sub.rows.size(); ++r)
        if (sub.rows[r][ti].is_number() &&
            (!closest || sub.rows[r][ti].get<double>() < sub.rows[*closest][ti].get<double>()))
          closest = r;
      const std::string head = of + " or less on " + rig + ", no setting of this sweep suffices";
      out.push_back(closest ? head + " (the best, " +
                                  setting_text(sub, *closest, both_sensor) + ", reached " +
                                  detail::short_num(sub.rows[*closest][ti].get<double>()) + " mm)."
                            : head + " (none was verified).");
      break;
    }
  }
  return out;
}

// Why a point is left out (empty: it runs): its simulation, predicted from
// the render time per view and sample of the last point of its rig and
// integrator, would take longer than a point may, or than the sweep has left.
std::string over_budget(const Plan& plan, const Point& p, const sim::Rig& rig,
                        const std::map<std::string, double>& s_per_spp, double elapsed_s) {
  const auto it = s_per_spp.find(p.rig + "/" + p.integrator);
  if (it == s_per_spp.end()) return {};
  const double predicted = it->second * p.spp * double(rig.views.size());
  const double left = plan.total_budget_s - elapsed_s;
  const std::string head = "its simulation would take about " + num(predicted, "%.0f") + " s, more than ";
  if (predicted > plan.point_budget_s) return head + "the " + num(plan.point_budget_s, "%.0f") + " s a point may take.";
  if (predicted > left)
    return head + "the " + num(left, "%.0f") + " s left of the sweep's " + num(plan.total_budget_s / 60, "%.0f") + " min.";
  return {};
}

}  // namespace

Sweep run_calibration_sweep(const SweepContext& ctx) {
  const ReportOptions& o = ctx.options;
  const Plan plan = make_plan(o);
  const std::vector<Point> points = points_of(plan);
  Sweep s;
  s.id = "calibration";
  s.title = "Simulation to calibration";
  s.table.columns = columns();
  ctx.progress.add_work(static_cast<int>(points.size()), s.id);

  const Clock::time_point t_start = Clock::now();
  std::map<std::string, double> s_per_spp;  // rig/integrator -> render seconds per view and sample
  for (const Point& p : points) {
    const sim::Rig rig = point_rig(p, o.quick, o.seed);
    if (const std::string why = over_budget(plan, p, rig, s_per_spp, seconds_since(t_start)); !why.empty()) {
      s.notes.push_back(p.label() + ": left out, " + why);
      ctx.progress.step(p.id() + " (left out)");
      continue;
    }
    Measured m;
    try {
      m = run_point(rig, ctx.work / p.id(), o.threads);
    } catch (const std::exception& e) {
      m.failure = e.what();
    }
    if (m.s_per_view > 0) s_per_spp[p.rig + "/" + p.integrator] = m.s_per_view / p.spp;
    if (!m.failure.empty()) s.notes.push_back(p.label() + ": " + m.failure);
    s.table.rows.push_back(row_of(p, m));
    if (!m.overlay.empty()) {
      const fs::path thumb = ctx.work / "thumbnails" / (p.id() + ".png");
      if (detail::write_thumbnail(m.overlay, thumb)) s.pictures.push_back({thumb, p.label()});
    }
    ctx.progress.step(p.id());
  }
  sort_rows(s.table, plan.rigs);

  std::string spp_list;
  for (int n : plan.spp) spp_list += (spp_list.empty() ? "" : ", ") + std::to_string(n);
  std::string integ_list;
  for (const std::string& n : plan.integrators) integ_list += (integ_list.empty() ? "" : ", ") + n;
  s.intro = "Each rig is simulated with every integrator (" + integ_list + ") at " + spp_list +
            " samples per pixel, noise-free and (on " + std::to_string(plan.sensor_rigs.size()) +
            (plan.sensor_rigs.size() == 1 ? " rig" : " rigs") +
            ") with the sensor model (shot and read noise, 12-bit ADC); each capture is calibrated from its images "
            "(lfsim calibrate: detection, refinement, bundle adjustment, facets) and verified against its truth "
            "(lfsim verify). Cost: the simulation's render time per view. Errors: medians over the views (corners "
            "against the projected truth, poses against the exact poses), the largest facet errors, and the fractions "
            "of pose error components within 1, 2 and 3 stated sigma (honest: 0.683, 0.954, 0.997). " +
            "Grids keep their four corner views and the centre one, other paths 4 evenly spaced views. " +
            std::string(o.quick ? "Quick: images scaled down (480 px wide, 640 through mirrors), so the errors lie far "
                                  "above the full report's."
                                : "Full size images.");
  s.plots.push_back({"calibration-translation", "Translation error against simulation time per view", "s_per_view",
                     "translation_mm", "rig", true, true, true, "", ""});
  s.plots.push_back({"calibration-rotation", "Rotation error against simulation time per view", "s_per_view",
                     "rotation_deg", "rig", true, true, true, "", ""});
  s.recommendations = recommendations(s.table, plan.rigs);
  return s;
}

}  // namespace lfsim::report
