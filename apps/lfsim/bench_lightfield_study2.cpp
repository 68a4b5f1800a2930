// `lfsim bench lightfield`, study 2: capture designs at equal capture cost.
// One photo of a 3x3 mirror array at W x H gives nine virtual views; the
// time-sequential design moves the same camera, binned to W/3 x H/3 (the
// same field of view, the same total of rendered pixels, the same samples per
// pixel), through those nine virtual viewpoints. Each is calibrated from its
// own images (lfsim calibrate) and verified (lfsim verify: recorded, not
// enforced, since the study measures what calibration error costs), built
// with exact and with calibrated poses, and rendered to the same held-out
// views in the tag room.
#include <algorithm>

#include "bench_lightfield_internal.h"
#include "lfsim/calib/calibrate.h"
#include "lfsim/calib/verify.h"
#include "lfsim/core/error.h"
#include "lfsim/formats/calibration.h"
#include "lfsim/formats/truth.h"
#include "lfsim/lightfield/capture.h"
#include "lfsim/render/scene.h"
#include "lfsim/sim/simulate.h"

namespace fs = std::filesystem;

namespace lfsim::cli {

namespace {

using lightfield::StudyReference;
using lightfield::StudyRun;

const Vec3 kTarget(0, 1.45, -1.5);  // the back wall with the tags: every facet's virtual camera looks here

sim::Rig mirror_rig(Context& c, const CameraModel& photo) {
  const std::string yaml =
      "# lfsim bench lightfield, study 2: one photo of a 3x3 mirror array in the tag room\n"
      "scene: tagroom\nrender: {spp: " + std::to_string(c.sizes.mirror_spp) + ", integrator: path, seed: 3}\n" +
      camera_yaml(photo) +
      "path:\n  type: poses\n  poses:\n    - {position: [0, 1.3, -0.7], target: [0, 1.3, 0.3], up: [0, 1, 0]}\n"
      "mirrors:\n  rows: 3\n  columns: 3\n  facet_size: 0.3\n  gap: 0.01\n  centre: [0, 1.3, 0.3]\n  up: [0, 1, 0]\n"
      "  tilt: aim\n  target: " + vec3(kTarget) + "\n  frame_tags: {ids: [40, 41], size: 0.12}\n";
  return write_and_load_rig(c, "study2-mirrors", yaml);
}

sim::Rig poses_rig(Context& c, const std::string& name, const std::string& what, const CameraModel& cam,
                   const std::vector<Rigid3>& poses, int seed) {
  std::string yaml = "# lfsim bench lightfield, study 2: " + what + "\nscene: tagroom\nrender: {spp: " +
                     std::to_string(c.sizes.mirror_spp) + ", integrator: path, seed: " + std::to_string(seed) + "}\n" +
                     camera_yaml(cam) + "path:\n  type: poses\n  poses:\n";
  for (const Rigid3& T : poses) yaml += pose_yaml(T);
  return write_and_load_rig(c, name, yaml);
}

// The held-out poses: around the central virtual camera, in fractions of the
// virtual cameras' spacing, each looking at the target.
std::vector<Rigid3> novel_poses(const Rigid3& centre, double spacing) {
  // The last repeats the first: two exact renders of one pose give the render noise floor.
  const double offs[][3] = {{0.25, 0.25, 0}, {-0.35, 0.15, 0}, {0.2, -0.3, 0.3}, {-0.15, -0.4, 0}, {0.25, 0.25, 0}};
  std::vector<Rigid3> out;
  for (const auto& o : offs) {
    const Vec3 p = centre.translation() + centre.linear() * Vec3(o[0] * spacing, o[1] * spacing, o[2]);
    out.push_back(sim::camera_look_at(p, kTarget, -centre.linear().col(1)));
  }
  return out;
}

// Calibrates and verifies `dataset`; the result, or the error that stopped it.
Json calibrate_and_verify(Context& c, const fs::path& dataset) {
  calib::CalibrateOptions co;
  co.bundle.threads = c.args.threads > 0 ? c.args.threads : 2;
  co.detector.threads = c.args.threads;
  co.quiet = true;
  co.overlays = false;
  Json j;
  try {
    const calib::CalibrationReport r = calib::calibrate(dataset, co);
    j = {{"views", r.views}, {"views_ok", r.views_ok}, {"detections", r.detections}, {"through_mirrors", r.mirrored},
         {"reprojection_rms_px", r.rms_px}, {"seconds", r.times.total()}};
    calib::VerifyOptions vo;
    vo.quiet = true;
    const calib::VerifyResult vr = calib::verify(dataset, vo);
    j["verification"] = {{"passed", vr.passed}, {"failures", vr.failures}, {"report", (dataset / "verification.md").string()}};
    const Json& v = vr.verification;
    if (v.contains("poses")) {
      j["verification"]["rotation_deg"] = v["poses"].value("rotation_deg", Json());
      j["verification"]["translation_mm"] = v["poses"].value("translation_mm", Json());
    }
    if (v.contains("facets") && v["facets"].is_object()) {
      j["verification"]["facet_normal_deg"] = v["facets"].value("normal_error_deg", Json());
      j["verification"]["facet_offset_mm"] = v["facets"].value("offset_error_mm", Json());
    }
  } catch (const InputError& e) {
    j = {{"error", e.what()}};
  }
  return j;
}

// The references in the calibration's world frame: a calibration gauged on
// a tag (no marker map) has that tag as its origin.
std::vector<StudyReference> in_calibration_frame(const fs::path& dataset, std::vector<StudyReference> refs) {
  const formats::Calibration cal = formats::read_calibration(dataset / "calibration.json");
  if (cal.gauge.type != "tag") return refs;
  const formats::Truth truth = formats::read_truth(dataset).value();
  const auto t = std::find_if(truth.tags.begin(), truth.tags.end(), [&](const auto& x) { return x.id == cal.gauge.tag; });
  LFSIM_CHECK(t != truth.tags.end());
  for (StudyReference& r : refs) r.T_world_cam = t->T_world_tag.inverse() * r.T_world_cam;
  return refs;
}

Design score_design(Context& c, const std::string& name, const fs::path& ds, const std::vector<std::string>& cameras,
                    const std::vector<std::vector<StudyReference>>& refs) {
  Design d;
  d.name = name;
  c.progress("study 2: calibrating the " + name + " capture from its own images");
  const Json cal = calibrate_and_verify(c, ds);
  const lightfield::Capture truth_cap = lightfield::capture_from_dataset(ds, lightfield::PoseSource::kTruth);
  std::optional<lightfield::Capture> cal_cap;
  Json cal_json = cal;
  if (!cal.contains("error")) try {
      cal_cap = lightfield::capture_from_dataset(ds, lightfield::PoseSource::kCalibration);
      cal_json["notes"] = cal_cap->notes;
    } catch (const InputError& e) {
      cal_json["error"] = e.what();
    }
  lightfield::StudyRunOptions o;
  o.methods = c.methods;
  o.threads = c.args.threads;
  o.image_dir = c.out / "images";
  fs::create_directories(o.image_dir);
  const fs::path slab = c.out / "slabs" / ("study2-" + name + ".slab");
  fs::create_directories(slab.parent_path());
  for (std::size_t k = 0; k < cameras.size(); ++k) {
    o.focal_depth.reset();
    o.image_prefix = "study2-" + name + "-truth-";
    StudyRun t = lightfield::run_study(truth_cap, slab, refs[k], o);
    t.label = name + " / truth / " + cameras[k];
    t.params = {{"design", name}, {"poses", "truth"}, {"camera", cameras[k]}};
    o.focal_depth = t.focal_depth;  // the calibrated build uses the same focal plane: only the poses differ
    d.truth.push_back(std::move(t));
    if (!cal_cap) continue;
    o.image_prefix = "study2-" + name + "-calibration-";
    StudyRun r = lightfield::run_study(*cal_cap, slab, in_calibration_frame(ds, refs[k]), o);
    r.label = name + " / calibration / " + cameras[k];
    r.params = {{"design", name}, {"poses", "calibration"}, {"camera", cameras[k]}};
    d.calibrated.push_back(std::move(r));
  }
  std::error_code ec;
  fs::remove(slab, ec);
  const StudyRun& t0 = d.truth.front();
  d.capture = {{"dataset", ds.string()}, {"views", t0.views.size()}, {"captured_pixels", t0.captured_pixels},
               {"view_size", {truth_cap.views.front().camera.width, truth_cap.views.front().camera.height}},
               {"calibration", cal_json}};
  c.progress("study 2: " + name + " scored (" + std::to_string(t0.views.size()) + " views, " +
             std::to_string(t0.captured_pixels) + " captured pixels)");
  return d;
}

}  // namespace

Study2 run_study2(Context& c) {
  Study2 st;
  const Sizes& s = c.sizes;
  const std::unique_ptr<render::Scene> room = render::load_scene("tagroom");
  LFSIM_CHECK(room->sensor().camera_model());
  const CameraModel photo = scaled(*room->sensor().camera_model(), s.photo_width);
  c.progress("study 2: simulating one photo of the mirror array (" + std::to_string(photo.width) + "x" +
             std::to_string(photo.height) + ", " + std::to_string(s.mirror_spp) + " spp)");
  const fs::path mirror_ds = simulate(c, mirror_rig(c, photo), "study2-mirrors");
  // The nine virtual viewpoints (truth), facet order.
  const lightfield::Capture virt = lightfield::capture_from_dataset(mirror_ds, lightfield::PoseSource::kTruth);
  LFSIM_CHECK_EQ(virt.views.size(), 9u);
  std::vector<Rigid3> viewpoints;
  for (const lightfield::PosedView& v : virt.views) viewpoints.push_back(v.T_world_cam);
  const CameraModel binned = scaled(photo, photo.width / 3);
  c.progress("study 2: simulating the grid through the same nine viewpoints (" + std::to_string(binned.width) + "x" +
             std::to_string(binned.height) + ")");
  const fs::path grid_ds =
      simulate(c, poses_rig(c, "study2-grid", "a camera moved through the mirror array's nine virtual viewpoints, "
                                              "binned to a third of the photo's width and height", binned, viewpoints, 5),
               "study2-grid");

  const Rigid3 centre = viewpoints[4];
  const double spacing = 0.5 * ((viewpoints[5].translation() - viewpoints[3].translation()).norm() +
                                (viewpoints[7].translation() - viewpoints[1].translation()).norm()) / 2;
  const std::vector<Rigid3> novel = novel_poses(centre, spacing);
  CameraModel narrow = binned;
  narrow.fx = photo.fx;
  narrow.fy = photo.fy;
  st.cameras = {"wide", "narrow"};
  std::vector<std::vector<StudyReference>> refs;
  Json floors = Json::object();
  int seed = 7;
  for (const auto& [cam_name, cam] : {std::pair<std::string, CameraModel>{"wide", binned}, {"narrow", narrow}}) {
    const std::string n = "study2-novel-" + cam_name;
    refs.push_back(references_of(simulate(c, poses_rig(c, n, "the held-out views (" + cam_name + ")", cam, novel, seed), n),
                                 cam_name + "-"));
    floors[cam_name] = lightfield::psnr(refs.back().front().image, refs.back().back().image);
    refs.back().pop_back();
    seed += 2;
  }
  // The mirrors' footprint in each held-out view: the pixels their light
  // field (exact poses, quadrilinear) covers. Both designs are also scored
  // over it: the same pixels for both.
  lightfield::StudyRunOptions fo;
  fo.methods = {lightfield::Method::kQuadrilinear};
  fo.threads = c.args.threads;
  fs::create_directories(c.out / "slabs");
  for (std::vector<StudyReference>& rk : refs) {
    const StudyRun f = lightfield::run_study(virt, c.out / "slabs" / "study2-footprint.slab", rk, fo);
    for (std::size_t r = 0; r < rk.size(); ++r) rk[r].footprint = f.scores[r][0].coverage_mask;
  }
  std::error_code ec;
  fs::remove(c.out / "slabs" / "study2-footprint.slab", ec);
  st.designs.push_back(score_design(c, "grid", grid_ds, st.cameras, refs));
  st.designs.push_back(score_design(c, "mirrors", mirror_ds, st.cameras, refs));
  st.setup = {{"scene", "tagroom"},
              {"photo", {photo.width, photo.height}},
              {"grid_view", {binned.width, binned.height}},
              {"spp", s.mirror_spp},
              {"integrator", "path"},
              {"viewpoint_spacing_m", spacing},
              {"noise_floor_db", floors},
              {"cameras",
               {{"wide", {{"size", {binned.width, binned.height}}, {"fx", binned.fx}}},
                {"narrow", {{"size", {narrow.width, narrow.height}}, {"fx", narrow.fx}}}}},
              {"equal_cost", "equal rendered pixels and samples per pixel: one W x H photo against nine W/3 x H/3 views"}};
  return st;
}

}  // namespace lfsim::cli
