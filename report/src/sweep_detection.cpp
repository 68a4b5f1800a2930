// The detection sweep (report.h): AprilTag quad decimation x corner
// refinement x threads on a small tag-room grid dataset, each setting timed
// per image and measured against truth: corner error (detections matched to
// the projected truth corners) and the pose error of a PnP on the
// detections (against the true camera poses).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <thread>

#include "lfsim/calib/dataset.h"
#include "lfsim/calib/detect.h"
#include "lfsim/calib/pnp.h"
#include "lfsim/core/error.h"
#include "lfsim/report/report.h"
#include "lfsim/sim/rig.h"
#include "lfsim/sim/simulate.h"
#include "sweep_util.h"

namespace lfsim::report {

namespace fs = std::filesystem;

namespace {

// The small tag-room grid of the quick report (the built-in tagroom-grid's
// poses, fewer views, half the resolution, a cheaper render).
constexpr const char* kQuickRig = R"(# tag room, 2x2 grid at 640x480 (the report's quick detection data)
scene: tagroom
render: {spp: 4, integrator: direct, seed: 1}
camera: {width: 640, height: 480, fx: 410, fy: 410}
path:
  type: grid
  rows: 2
  columns: 2
  spacing: 0.1
  centre: [0, 1.45, 1.35]
  target: [0, 0.95, -0.6]
  up: [0, 1, 0]
  aim: parallel
)";

}  // namespace

DetectionMeasure measure_detection(const calib::Dataset& dataset, const formats::Truth& truth,
                                   const calib::DetectorOptions& options) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<calib::ViewDetections> views = calib::detect_views(dataset, options, true);
  DetectionMeasure m;
  m.seconds_per_image =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() / std::max<std::size_t>(views.size(), 1);
  std::map<std::pair<std::string, int>, const formats::TruthObservation*> direct;
  int eligible = 0;
  for (const formats::TruthObservation& o : truth.observations) {
    if (o.facet != -1) continue;
    direct[{o.view, o.tag}] = &o;
    const bool all = std::all_of(o.visible.begin(), o.visible.end(), [](bool v) { return v; });
    if (all && o.shortest_side_px && *o.shortest_side_px >= 10) ++eligible;
  }
  std::vector<double> corner, pos_mm, rot_deg;
  int found = 0;
  for (std::size_t v = 0; v < views.size(); ++v) {
    for (const calib::TagDetection& d : views[v].tags) {
      const auto it = direct.find({views[v].view, d.id});
      if (d.mirrored || it == direct.end()) {
        ++m.false_detections;
        continue;
      }
      ++found;
      for (int k = 0; k < 4; ++k)
        if (it->second->corners_px[k]) corner.push_back((d.corners[k] - *it->second->corners_px[k]).norm());
    }
    const auto tv = std::find_if(truth.views.begin(), truth.views.end(),
                                 [&](const formats::TruthView& t) { return t.name == views[v].view; });
    if (!dataset.camera || tv == truth.views.end()) continue;
    const calib::ViewPose pose = calib::estimate_view_pose(*dataset.camera, views[v].tags, dataset.markers);
    if (pose.status != calib::Status::kOk || pose.ambiguous) continue;
    pos_mm.push_back((pose.T_world_cam.translation() - tv->T_world_cam.translation()).norm() * 1e3);
    rot_deg.push_back(rotation_angle_between(pose.T_world_cam.linear(), tv->T_world_cam.linear()) * 180.0 / M_PI);
  }
  m.detections = found;
  m.recall = eligible > 0 ? std::min(1.0, static_cast<double>(found) / eligible) : std::nan("");
  m.corner_median_px = median(corner);
  m.corner_p90_px = quantile(corner, 0.9);
  m.translation_median_mm = median(pos_mm);
  m.rotation_median_deg = median(rot_deg);
  m.views_posed = static_cast<int>(pos_mm.size());
  return m;
}

fs::path detection_dataset(const SweepContext& ctx) {
  const fs::path ds = ctx.work / "dataset";
  if (fs::exists(ds / "dataset.json")) return ds;
  sim::Rig rig;
  if (ctx.options.quick) {
    write_file_atomic(ctx.work / "tagroom-grid-small.yaml", kQuickRig);
    rig = sim::load_rig((ctx.work / "tagroom-grid-small.yaml").string());
  } else {
    // The built-in grid (25 views, 1280 x 960) with direct lighting at 4
    // spp, as the demo renders it: what detection needs, in minutes.
    rig = sim::load_rig("tagroom-grid");
    sim::apply_overrides(rig, 4, "direct");
  }
  rig.render.seed = ctx.options.seed;
  sim::SimulateOptions so;
  so.output = ds;
  so.threads = ctx.options.threads;
  so.quiet = true;
  so.progress = false;
  sim::simulate(rig, so);
  return ds;
}

Sweep run_detection_sweep(const SweepContext& ctx) {
  const int cores = ctx.options.threads > 0 ? ctx.options.threads
                                            : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::vector<int> thread_counts{1};
  if (cores > 1) thread_counts.push_back(cores);
  const std::vector<int> decimations{1, 2, 3};
  ctx.progress.add_work(1 + static_cast<int>(decimations.size() * 2 * thread_counts.size()), "detection");
  const fs::path ds_dir = detection_dataset(ctx);
  ctx.progress.step("dataset simulated");
  const calib::Dataset dataset = calib::load_dataset(ds_dir);
  const std::optional<formats::Truth> truth = calib::load_truth(ds_dir);
  LFSIM_CHECK(truth.has_value());

  Sweep s;
  s.id = "detection";
  s.title = "Detection: time per image against corner and pose error";
  s.intro = "AprilTag 3 quad decimation (1, 2, 3) \u00d7 sub-pixel corner refinement (on, off) \u00d7 worker threads, on " +
            std::to_string(dataset.views.size()) + " views of the tag room (" +
            std::to_string(dataset.camera ? dataset.camera->width : 0) + "\u00d7" +
            std::to_string(dataset.camera ? dataset.camera->height : 0) +
            " pixels, simulated for this report). Corner error: detected corners against the projected true corners; "
            "pose: a PnP of each view on its detections against the true camera pose. Time: wall time of the whole "
            "batch divided by the number of images (reading and linearising the image included).";
  s.table.columns = {{"setting", "setting", ""},
                     {"variant", "refinement and threads", ""},
                     {"decimate", "decimation", ""},
                     {"refine", "refinement", ""},
                     {"threads", "threads", ""},
                     {"seconds_per_image", "time per image", "s"},
                     {"corner_median_px", "corner error median", "px"},
                     {"corner_p90_px", "corner error 90 %", "px"},
                     {"rotation_median_deg", "rotation median", "deg"},
                     {"translation_median_mm", "translation median", "mm"},
                     {"detections", "detections", ""},
                     {"recall", "recall (tags \u2265 10 px)", ""},
                     {"false_detections", "false detections", ""},
                     {"views_posed", "views posed", ""}};
  for (int threads : thread_counts)
    for (bool refine : {true, false})
      for (int dec : decimations) {
        calib::DetectorOptions o;
        o.family = dataset.default_family;
        o.decimate = dec;
        o.refine = refine;
        o.threads = threads;
        const DetectionMeasure m = measure_detection(dataset, *truth, o);
        const std::string name = "d" + std::to_string(dec) + (refine ? " refined" : " library") + ", " +
                                 std::to_string(threads) + (threads == 1 ? " thread" : " threads");
        const std::string variant = std::string(refine ? "refined" : "library") + ", " + std::to_string(threads) +
                                    (threads == 1 ? " thread" : " threads");
        s.table.rows.push_back({name, variant, dec, refine, threads, num(m.seconds_per_image), num(m.corner_median_px),
                                num(m.corner_p90_px), num(m.rotation_median_deg), num(m.translation_median_mm),
                                m.detections, num(m.recall), m.false_detections, m.views_posed});
        ctx.progress.step(name);
      }
  s.plots.push_back({"detection-corner", "Corner error against time per image", "seconds_per_image", "corner_median_px",
                     "variant", false, true, true, "", ""});
  s.plots.push_back({"detection-pose", "Translation error against time per image", "seconds_per_image",
                     "translation_median_mm", "variant", false, true, true, "", ""});
  for (double target : {0.1, 0.3}) {
    const auto best = cheapest_within(s.table, "seconds_per_image", "corner_median_px", target);
    s.recommendations.push_back(
        best ? "For a median corner error of " + fmt(target) + " px on this data, use " +
                   s.table.rows[*best][0].get<std::string>() + ": " + fmt(s.table.rows[*best][5].get<double>()) +
                   " s per image (median " + fmt(s.table.rows[*best][6].get<double>()) + " px)."
             : "No setting reaches a median corner error of " + fmt(target) + " px on this data.");
  }
  const auto best_pose = cheapest_within(s.table, "seconds_per_image", "translation_median_mm", 1.0);
  if (best_pose)
    s.recommendations.push_back("For a single-view PnP translation median of 1 mm, use " +
                                s.table.rows[*best_pose][0].get<std::string>() + ": " +
                                fmt(s.table.rows[*best_pose][5].get<double>()) + " s per image.");
  s.notes.push_back("Times on a shared machine vary from run to run by tens of per cent; errors do not (same images, "
                    "same settings give the same corners whatever the thread count).");
  return s;
}

}  // namespace lfsim::report
