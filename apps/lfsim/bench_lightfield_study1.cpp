// `lfsim bench lightfield` (bench_lightfield_cli.h): the helpers both
// studies share, and study 1. Study 1 renders one
// dense planar grid and a few held-out poses, and takes every capture it
// scores from that grid (sub-grids at one stride, 3x3 grids at several), so
// no view is rendered twice. Study 2 simulates one photo of a 3x3 mirror
// array and a camera moved through its nine virtual viewpoints at a third of
// the photo's width and height (the same number of rendered pixels),
// calibrates each from its own images, and renders both light fields, with
// exact and with calibrated poses, to the same held-out views.
#include "bench_lightfield_internal.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>

#include "lfsim/calib/calibrate.h"
#include "lfsim/calib/verify.h"
#include "lfsim/core/error.h"
#include "lfsim/core/json.h"
#include "lfsim/formats/calibration.h"
#include "lfsim/formats/dataset.h"
#include "lfsim/formats/truth.h"
#include "lfsim/lightfield/capture.h"
#include "lfsim/lightfield/evaluate.h"
#include "lfsim/lightfield/study.h"
#include "lfsim/render/scene.h"
#include "lfsim/scenes/loader.h"
#include "lfsim/sim/rig.h"
#include "lfsim/sim/simulate.h"

namespace fs = std::filesystem;

namespace lfsim::cli {

using lightfield::Method;
using lightfield::StudyReference;
using lightfield::StudyRun;

Sizes sizes_for(bool quick) {
  Sizes s;
  if (quick) {
    s.width = 160;
    s.spp = 16;
    s.photo_width = 720;
    s.mirror_spp = 16;
  }
  return s;
}


std::string num(double v, const char* fmt) {
  char buf[64];
  std::snprintf(buf, sizeof buf, fmt, v);
  return buf;
}
std::string vec3(const Vec3& v) { return "[" + num(v.x()) + ", " + num(v.y()) + ", " + num(v.z()) + "]"; }

std::string camera_yaml(const CameraModel& c) {
  std::string d;
  for (double x : c.dist) d += (d.empty() ? "" : ", ") + num(x);
  return "camera: {width: " + std::to_string(c.width) + ", height: " + std::to_string(c.height) + ", fx: " + num(c.fx) +
         ", fy: " + num(c.fy) + ", cx: " + num(c.cx) + ", cy: " + num(c.cy) + ", dist: [" + d + "]}\n";
}

// `c` at width `w` (the same field of view; pixel centres kept in place).
CameraModel scaled(const CameraModel& c, int w) {
  const double s = double(w) / c.width;
  CameraModel o = c;
  o.width = w;
  o.height = std::max(1, int(std::lround(c.height * s)));
  o.fx *= s;
  o.fy *= s;
  o.cx = (c.cx + 0.5) * s - 0.5;
  o.cy = (c.cy + 0.5) * s - 0.5;
  return o;
}

std::string pose_yaml(const Rigid3& T) {
  const Vec3 p = T.translation(), z = T.linear().col(2), y = T.linear().col(1);
  return "    - {position: " + vec3(p) + ", target: " + vec3(p + 2.0 * z) + ", up: " + vec3(-y) + "}\n";
}

sim::Rig write_and_load_rig(Context& c, const std::string& name, const std::string& yaml) {
  const fs::path file = c.out / "rigs" / (name + ".yaml");
  fs::create_directories(file.parent_path());
  write_file_atomic(file, yaml);
  return sim::load_rig(file.string());
}

fs::path simulate(Context& c, const sim::Rig& rig, const std::string& name) {
  sim::SimulateOptions so;
  so.output = c.out / "data" / name;
  so.threads = c.args.threads;
  so.quiet = c.args.quiet;
  const auto t0 = std::chrono::steady_clock::now();
  const sim::SimulateReport r = sim::simulate(rig, so);
  c.progress("simulated " + name + ": " + std::to_string(r.views_total) + " views (" + std::to_string(r.views_rendered) +
             " rendered now) in " + num(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count(), "%.1f") + " s");
  return so.output;
}

// The views of a simulated poses rig as references (truth poses and images).
std::vector<StudyReference> references_of(const fs::path& dataset, const std::string& prefix) {
  const formats::Dataset ds = formats::read_dataset(dataset);
  const formats::Truth truth = formats::read_truth(dataset).value();
  std::vector<StudyReference> refs;
  for (std::size_t i = 0; i < ds.views.size(); ++i) {
    StudyReference r;
    r.name = prefix + ds.views[i].name;
    r.camera = truth.camera;
    r.T_world_cam = truth.views.at(i).T_world_cam;
    LFSIM_CHECK(truth.views[i].name == ds.views[i].name);
    r.image = lightfield::read_srgb8(ds.views[i].image, ds.images.encoding);
    refs.push_back(std::move(r));
  }
  return refs;
}

std::string scene_yaml_value(const std::string& scene) {
  std::error_code ec;
  return fs::is_regular_file(scene, ec) ? fs::absolute(scene).string() : scene;
}

// ---- study 1 ----------------------------------------------------------------

namespace {

// The held-out poses around the dense grid's centre view (offsets in its
// frame, in dense spacings h): between grid points, off the lattice, moved
// toward the scene, and turned. Each lies inside every capture's hull but
// the single view's.
std::vector<std::pair<std::string, Rigid3>> holdout_poses(const Rigid3& centre, double h) {
  struct Off {
    const char* name;
    double x, y, z, yaw_deg;
  };
  const Off offs[] = {{"between", 0.5, 0.5, 0, 0}, {"off-lattice", -0.7, 0.3, 0, 0}, {"forward", 0.25, -0.25, 5, 0},
                      {"turned", 0.5, -0.5, 0, 2}, {"between-again", 0.5, 0.5, 0, 0}};
  std::vector<std::pair<std::string, Rigid3>> out;
  for (const Off& o : offs) {
    Rigid3 T = centre;
    T.translation() += centre.linear() * Vec3(o.x * h, o.y * h, o.z * h);
    T.linear() = centre.linear() * Eigen::AngleAxisd(o.yaw_deg * M_PI / 180, Vec3::UnitY()).toRotationMatrix();
    out.emplace_back(o.name, T);
  }
  return out;
}

}  // namespace

SceneCamera scene_camera(const std::string& scene_argument) {
  const std::unique_ptr<render::Scene> scene = render::load_scene(scene_argument);
  const CameraModel* model = scene->sensor().camera_model();
  if (!model) throw InputError("--scene " + scene_argument + ": its sensor has no camera model to place the grid with");
  return {*model, scene->sensor().T_world_cam()};
}

sim::Rig study1_grid_rig(Context& c) {
  const CameraModel cam = scaled(c.scene_camera.model, c.sizes.width);
  const Rigid3 T = c.scene_camera.T_world_cam;
  const Vec3 p = T.translation(), z = T.linear().col(2), y = T.linear().col(1);
  const Sizes& s = c.sizes;
  const std::string yaml = "# lfsim bench lightfield, study 1: the dense grid every capture is taken from\nscene: " +
                           scene_yaml_value(c.args.scene) + "\nrender: {spp: " + std::to_string(s.spp) + ", integrator: " +
                           s.integrator + ", seed: 1}\n" + camera_yaml(cam) + "path:\n  type: grid\n  rows: " +
                           std::to_string(s.dense) + "\n  columns: " + std::to_string(s.dense) + "\n  spacing: " +
                           num(s.spacing) + "\n  centre: " + vec3(p) + "\n  target: " + vec3(p + 2.0 * z) + "\n  up: " +
                           vec3(-y) + "\n  aim: parallel\naov: true\n";
  return write_and_load_rig(c, "study1-grid", yaml);
}

namespace {

// The dense grid's view names by (row, column).
std::map<std::array<int, 2>, std::string> grid_names(const formats::Truth& truth) {
  std::map<std::array<int, 2>, std::string> out;
  for (const formats::TruthView& v : truth.views)
    if (v.grid) out[*v.grid] = v.name;
  return out;
}

StudyRun study1_case(Context& c, const lightfield::Capture& dense, const std::map<std::array<int, 2>, std::string>& names,
                     int n, int stride, const std::vector<StudyReference>& refs, std::optional<double> focal_depth) {
  std::vector<std::string> views;
  for (const auto& rc : lightfield::centred_subgrid(c.sizes.dense, c.sizes.dense, n, n, stride)) views.push_back(names.at(rc));
  lightfield::StudyRunOptions o;
  o.methods = c.methods;
  o.focal_depth = focal_depth;
  o.threads = c.args.threads;
  const fs::path slab = c.out / "slabs" / ("study1-" + std::to_string(n) + "x" + std::to_string(n) + "-stride" +
                                          std::to_string(stride) + ".slab");
  fs::create_directories(slab.parent_path());
  StudyRun r = lightfield::run_study(lightfield::subset_capture(dense, views), slab, refs, o);
  std::error_code ec;
  fs::remove(slab, ec);  // a by-product: the numbers are the result
  r.label = std::to_string(n * n) + (n == 1 ? " view" : " views") + ", spacing " + num(1e3 * stride * c.sizes.spacing, "%.0f") + " mm";
  r.params = {{"views", n * n}, {"grid", {n, n}}, {"stride", stride}, {"spacing_m", stride * c.sizes.spacing}};
  std::string line = "study 1: " + r.label + ":";
  for (const auto& m : r.summary) line += std::string(" ") + lightfield::method_name(m.method) + " " + lightfield::format_db(m.psnr_db);
  c.progress(line + " dB");
  return r;
}

}  // namespace

Study1 run_study1(Context& c) {
  Study1 st;
  c.progress("study 1: simulating the dense " + std::to_string(c.sizes.dense) + "x" + std::to_string(c.sizes.dense) +
             " grid of " + c.args.scene);
  const sim::Rig grid_rig = study1_grid_rig(c);
  const fs::path dense_ds = simulate(c, grid_rig, "study1-grid");
  const formats::Truth truth = formats::read_truth(dense_ds).value();
  const auto names = grid_names(truth);
  const int mid = c.sizes.dense / 2;
  const formats::TruthView& centre =
      *std::find_if(truth.views.begin(), truth.views.end(), [&](const auto& v) { return v.grid == std::array<int, 2>{mid, mid}; });

  sim::Rig held = grid_rig;
  held.views.clear();
  for (const auto& [name, T] : holdout_poses(centre.T_world_cam, c.sizes.spacing)) held.views.push_back(sim::View{name, T});
  held.grid.reset();
  held.path_type = "poses";
  held.aov = false;
  held.render.seed += 1;  // noise independent of the grid's
  held.fingerprint += ":bench-holdouts";
  std::vector<StudyReference> refs = references_of(simulate(c, held, "study1-holdouts"), "");
  // The render noise floor: the same pose rendered twice with independent noise.
  st.noise_floor_db = lightfield::psnr(refs[0].image, refs[4].image);
  refs.pop_back();
  // A captured pose with its captured image: every capture holding that view must reproduce it.
  StudyReference cap;
  cap.name = "captured-centre";
  cap.camera = truth.camera;
  cap.T_world_cam = centre.T_world_cam;
  cap.captured = true;
  const formats::Dataset ds = formats::read_dataset(dense_ds);
  for (const formats::ViewInfo& v : ds.views)
    if (v.name == centre.name) cap.image = lightfield::read_srgb8(v.image, ds.images.encoding);
  refs.push_back(cap);

  const lightfield::Capture dense = lightfield::capture_from_dataset(dense_ds, lightfield::PoseSource::kTruth);
  // The 5x5 grid first: its plane sweep gives the focal depth every capture uses.
  StudyRun first = study1_case(c, dense, names, 5, 2, refs, std::nullopt);
  const double focal = first.focal_depth;
  for (int n = 1; n <= 4; ++n) st.views_runs.push_back(study1_case(c, dense, names, n, 2, refs, focal));
  st.views_runs.push_back(std::move(first));
  for (int stride : {1, 2, 4})
    st.spacing_runs.push_back(stride == 2 ? st.views_runs[2] : study1_case(c, dense, names, 3, stride, refs, focal));
  Json rj = Json::array();
  for (const StudyReference& r : refs) rj.push_back({{"name", r.name}, {"captured", r.captured}});
  st.setup = {{"scene", c.args.scene}, {"dense_grid", {c.sizes.dense, c.sizes.dense}}, {"dense_spacing_m", c.sizes.spacing},
              {"image", {truth.camera.width, truth.camera.height}}, {"spp", c.sizes.spp}, {"integrator", c.sizes.integrator},
              {"focal_depth_m", focal}, {"references", rj}, {"noise_floor_db", st.noise_floor_db},
              {"rig", (c.out / "rigs" / "study1-grid.yaml").string()}};
  return st;
}

}  // namespace lfsim::cli
