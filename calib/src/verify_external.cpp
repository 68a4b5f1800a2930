// Another program's poses and detections for `lfsim verify`
// (internal/verify_external.h; docs/calibration.md "Verifying another tracker").
#include "lfsim/calib/internal/verify_external.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <tuple>

#include "lfsim/core/error.h"
#include "lfsim/formats/external.h"

namespace lfsim::calib {

namespace fs = std::filesystem;

void ExternalInputs::Check() const {
  if (!(time_tolerance_s >= 0 && std::isfinite(time_tolerance_s)))
    throw InputError("--time-tolerance " + std::to_string(time_tolerance_s) + ": expected seconds >= 0");
  if (!std::isfinite(time_offset_s))
    throw InputError("--time-offset: expected a finite number of seconds");
  rpe.Check("--rpe-delta");
}

namespace detail {

namespace {

std::string seconds(double s) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9g s", s);
  return buf;
}

// The view times of truth.json, which timestamp matching needs: one per view,
// all different (an array capture takes every view at once).
std::vector<double> view_times(const Truth& truth, const std::string& poses_file) {
  std::vector<double> t;
  for (const formats::TruthView& v : truth.views) {
    if (!v.time_s)
      throw InputError(poses_file + ": TUM and EuRoC poses are matched to views by timestamp, but truth.json's view '" +
                       v.name + "' has no time_s; expected a sequential capture (or give COLMAP images.txt, "
                       "matched by image name, or a calibration.json)");
    t.push_back(*v.time_s);
  }
  std::vector<double> sorted = t;
  std::sort(sorted.begin(), sorted.end());
  if (std::adjacent_find(sorted.begin(), sorted.end()) != sorted.end())
    throw InputError(poses_file + ": TUM and EuRoC poses are matched to views by timestamp, but truth.json's views "
                     "share times (an array capture takes every view at the same time " + seconds(sorted.front()) +
                     "); expected distinct view times (or give COLMAP images.txt, matched by image name)");
  return t;
}

struct Matched {
  std::vector<std::optional<Rigid3>> estimate;  // per truth view
  std::string note;
};

Matched match_stamped(const Truth& truth, const std::vector<formats::StampedPose>& poses, const ExternalInputs& in,
                      const std::string& file) {
  const std::vector<double> vt = view_times(truth, file);
  std::vector<double> pt;
  for (const formats::StampedPose& p : poses) pt.push_back(p.time_s);
  const std::vector<int> m = match_by_time(vt, pt, in.time_tolerance_s, in.time_offset_s);
  Matched out;
  int n = 0;
  for (std::size_t v = 0; v < m.size(); ++v) {
    out.estimate.push_back(m[v] >= 0 ? std::optional<Rigid3>(poses[m[v]].T_world_cam) : std::nullopt);
    n += m[v] >= 0;
  }
  if (n == 0) {
    const auto [lo, hi] = std::minmax_element(vt.begin(), vt.end());
    throw InputError(file + ": no pose within " + seconds(in.time_tolerance_s) + " of a view: the views are at " +
                     seconds(*lo) + " .. " + seconds(*hi) + " (truth.json), the poses at " + seconds(pt.front()) +
                     " .. " + seconds(pt.back()) + (in.time_offset_s != 0 ? " + " + seconds(in.time_offset_s) : "") +
                     "; expected matching times (--time-offset shifts the file's, --time-tolerance widens the match)");
  }
  out.note = "by timestamp: the nearest pose within " + seconds(in.time_tolerance_s) + " of each view" +
             (in.time_offset_s != 0 ? " (file times + " + seconds(in.time_offset_s) + ")" : "") + "; " +
             std::to_string(n) + " of " + std::to_string(vt.size()) + " views matched, " +
             std::to_string(poses.size() - n) + " of " + std::to_string(poses.size()) + " poses matched no view";
  return out;
}

Matched match_named(const Dataset& ds, const Truth& truth, const std::vector<formats::NamedPose>& poses,
                    const std::string& file) {
  const ViewNames names(ds);
  std::map<std::string, Rigid3> by_view;
  int unmatched = 0;
  std::string first_unmatched;
  for (const formats::NamedPose& p : poses) {
    const auto v = names.find(p.name);
    if (!v) {
      if (!unmatched++) first_unmatched = "'" + p.name + "' (line " + std::to_string(p.line) + ")";
      continue;
    }
    if (by_view.count(*v))
      throw InputError(SourceLocation{file, p.line}, "image '" + p.name + "' is view '" + *v +
                                                         "', which an earlier image already names; expected one pose per view");
    by_view[*v] = p.T_world_cam;
  }
  if (by_view.empty())
    throw InputError(file + ": no image matches a view of dataset.json (first: " + first_unmatched +
                     "); expected NAME to be a view's image file (e.g. '" +
                     (ds.views.empty() ? std::string("view.png") : fs::path(ds.views[0].file).filename().string()) +
                     "') or its name");
  Matched out;
  for (const formats::TruthView& v : truth.views)
    out.estimate.push_back(by_view.count(v.name) ? std::optional<Rigid3>(by_view.at(v.name)) : std::nullopt);
  out.note = "by image name: " + std::to_string(by_view.size()) + " of " + std::to_string(truth.views.size()) +
             " views matched" +
             (unmatched ? ", " + std::to_string(unmatched) + " image(s) matched no view (first " + first_unmatched + ")"
                        : std::string());
  return out;
}

// A calibration.json's poses in truth's world frame: with a tag gauge its
// frame is that tag's, placed by the tag's true pose (as verify does).
Matched match_calibration(const formats::Calibration& cal, const Truth& truth, const std::string& file) {
  Rigid3 T_world_gauge = Rigid3::Identity();
  if (cal.gauge.type == "tag") {
    const auto t = std::find_if(truth.tags.begin(), truth.tags.end(), [&](const auto& x) { return x.id == cal.gauge.tag; });
    if (t == truth.tags.end()) throw InputError(file + ": gauge tag " + std::to_string(cal.gauge.tag) + " is not in truth.json");
    T_world_gauge = t->T_world_tag;
  }
  std::map<std::string, Rigid3> by_view;
  for (const formats::ViewEstimate& v : cal.views)
    if (v.T_world_cam) by_view[v.name] = T_world_gauge * *v.T_world_cam;
  Matched out;
  for (const formats::TruthView& v : truth.views)
    out.estimate.push_back(by_view.count(v.name) ? std::optional<Rigid3>(by_view.at(v.name)) : std::nullopt);
  out.note = "by view name: " + std::to_string(by_view.size()) + " of " + std::to_string(truth.views.size()) +
             " views with a pose";
  return out;
}

formats::ErrorStatistics stats_of(const ErrorStatistics& s) {
  auto f = [&](double x) { return std::isfinite(x) ? std::optional<double>(x) : std::nullopt; };
  return formats::ErrorStatistics{s.count, f(s.rmse), f(s.mean), f(s.median), f(s.std), f(s.min), f(s.max)};
}

// The trajectory metrics of the matched views, in view-time order when the
// views have times (else truth's order); `aligned` gets each matched view's
// aligned estimate.
formats::TrajectoryErrors trajectory_of(const Truth& truth, const Matched& m, const ExternalInputs& in,
                                        const std::string& file, std::vector<std::optional<Rigid3>>* aligned) {
  std::vector<std::size_t> order;
  for (std::size_t i = 0; i < truth.views.size(); ++i)
    if (m.estimate[i]) order.push_back(i);
  const bool timed = std::all_of(truth.views.begin(), truth.views.end(), [](const auto& v) { return v.time_s.has_value(); });
  if (timed)
    std::stable_sort(order.begin(), order.end(),
                     [&](std::size_t a, std::size_t b) { return *truth.views[a].time_s < *truth.views[b].time_s; });
  std::vector<Rigid3> tru, est;
  for (std::size_t i : order) tru.push_back(truth.views[i].T_world_cam), est.push_back(*m.estimate[i]);
  const Similarity sim = align_trajectory(tru, est, in.align, file);
  aligned->assign(truth.views.size(), std::nullopt);
  for (std::size_t k = 0; k < order.size(); ++k) (*aligned)[order[k]] = est[k] = sim.apply(est[k]);
  const AbsoluteError ate = absolute_trajectory_error(tru, est);
  const RelativeError rpe = relative_pose_error(tru, est, in.rpe);
  formats::TrajectoryErrors t;
  t.poses_file = file;
  t.matching = m.note;
  t.views = static_cast<int>(truth.views.size());
  t.matched = static_cast<int>(order.size());
  t.alignment = alignment_name(in.align);
  t.T_truth_estimate = sim.matrix();
  t.scale = sim.scale;
  t.ate_translation_m = stats_of(ate.translation);
  t.ate_rotation_deg = stats_of(ate.rotation);
  t.rpe_unit = in.rpe.unit == RpeOptions::Unit::kFrames ? "frames" : "m";
  t.rpe_delta = in.rpe.delta;
  t.rpe_translation_m = stats_of(rpe.translation);
  t.rpe_rotation_deg = stats_of(rpe.rotation);
  return t;
}

std::vector<formats::Detection> detections_of(const Dataset& ds, const std::vector<formats::ExternalDetection>& in) {
  const ViewNames names(ds);
  std::vector<formats::Detection> out;
  // (view, tag id, family) -> where its detection is: a second one of the
  // same tag in the same view would be matched to the same truth
  // observation. Views are compared as resolved (a name and an image file
  // may be one view). The file's detections name no family (docs/calibration.md):
  // the dataset's of that id, the same for both.
  std::map<std::tuple<std::string, int, std::string>, std::string> first;
  for (const formats::ExternalDetection& e : in) {
    const auto v = names.find(e.view);
    if (!v)
      throw InputError(e.where + ": view '" + e.view +
                       "' is not a view of dataset.json; expected a view name or a view's image file");
    formats::Detection d;
    d.view = *v;
    d.tag = e.tag;
    d.corners_px = d.library_corners_px = e.corners_px;
    d.used = true;
    const auto [it, fresh] = first.emplace(std::make_tuple(d.view, d.tag, d.family), e.where);
    if (!fresh)
      throw InputError(e.where + ": tag " + std::to_string(e.tag) + " in view '" + e.view + "'" +
                       (e.view == d.view ? std::string() : " (view '" + d.view + "')") +
                       " is detected a second time (first at " + it->second +
                       "); expected at most one detection of a tag in a view");
    out.push_back(d);
  }
  // Sorted (docs/design.md, determinism): the file's order does not matter.
  std::stable_sort(out.begin(), out.end(), [](const auto& a, const auto& b) {
    return std::tie(a.view, a.tag) < std::tie(b.view, b.tag);
  });
  return out;
}

}  // namespace

ViewNames::ViewNames(const Dataset& ds) {
  for (const formats::ViewInfo& v : ds.views) {
    const fs::path file = fs::path(v.file).lexically_normal();
    exact_[v.name] = v.name;
    exact_.emplace(file.generic_string(), v.name);
    const fs::path rel = file.lexically_relative("images");
    if (!rel.empty() && rel.generic_string().rfind("..", 0) != 0) exact_.emplace(rel.generic_string(), v.name);
    const std::string base = file.filename().string();
    const auto [it, fresh] = base_.emplace(base, v.name);
    if (!fresh && it->second != v.name) it->second.clear();
  }
}

std::optional<std::string> ViewNames::find(const std::string& name) const {
  if (const auto it = exact_.find(name); it != exact_.end()) return it->second;
  const std::string base = fs::path(name).filename().string();
  if (const auto it = base_.find(base); it != base_.end() && !it->second.empty()) return it->second;
  return std::nullopt;
}

ExternalCalibration external_calibration(const Dataset& ds, const Truth& truth, const ExternalInputs& in) {
  in.Check();
  ExternalCalibration out;
  std::string how;
  std::optional<formats::PoseFormat> format = in.poses_format;
  if (format)
    how = std::string("given (--format ") + formats::pose_format_name(*format) + ")";
  else if (!in.poses.empty())
    format = formats::guess_pose_format(in.poses, &how);
  const bool own = format == formats::PoseFormat::kLfsim;
  out.where = in.poses.empty() ? in.detections.string() : in.poses.string();
  out.judged = {!in.poses.empty(), !in.detections.empty() || own, own};
  if (own) {
    out.calibration = formats::read_calibration(in.poses);
  } else {
    out.calibration.camera.model = truth.camera;
    out.calibration.solver.rms_px = std::numeric_limits<double>::quiet_NaN();
  }
  if (format) {
    const std::string file = in.poses.string();
    Matched m;
    switch (*format) {
      case formats::PoseFormat::kTum: m = match_stamped(truth, formats::read_tum_trajectory(in.poses), in, file); break;
      case formats::PoseFormat::kEuroc: m = match_stamped(truth, formats::read_euroc_trajectory(in.poses), in, file); break;
      case formats::PoseFormat::kColmap: m = match_named(ds, truth, formats::read_colmap_images(in.poses), file); break;
      case formats::PoseFormat::kLfsim: m = match_calibration(out.calibration, truth, file); break;
    }
    std::vector<std::optional<Rigid3>> aligned;
    out.trajectory = trajectory_of(truth, m, in, file, &aligned);
    out.trajectory->format = formats::pose_format_name(*format);
    out.trajectory->format_note = how;
    if (!own) {
      for (std::size_t i = 0; i < truth.views.size(); ++i) {
        formats::ViewEstimate v;
        v.name = truth.views[i].name;
        v.T_world_cam = aligned[i];
        v.status = aligned[i] ? formats::Status::kOk : formats::Status::kInsufficient;
        out.calibration.views.push_back(v);
      }
    }
  }
  if (!in.detections.empty()) {
    formats::PixelConvention applied = in.pixel_convention;
    const auto dets = formats::read_detections(in.detections, in.pixel_convention, in.pixel_convention_given, &applied,
                                                in.corner_order);
    out.calibration.detections = detections_of(ds, dets);
    out.detections = formats::ExternalDetectionsInfo{in.detections.string(), formats::pixel_convention_name(applied),
                                                     static_cast<int>(dets.size()),
                                                     formats::corner_order_name(in.corner_order)};
  }
  return out;
}

}  // namespace detail
}  // namespace lfsim::calib
