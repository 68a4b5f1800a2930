// The light-field sweep (report.h, run_lightfield_sweep): rendering method x
// number of views x baseline -> novel-view error against render time. One
// dense planar grid of the scene is simulated once; each setting is a
// centred sub-grid of it (n x n views, `stride` dense spacings apart), built
// into a slab and rendered with every method to held-out poses between the
// grid's views, whose exact images are simulated too (lightfield::run_study,
// as `lfsim bench lightfield` does).
//
// Files in ctx.work: rigs/lightfield-grid.yaml, data/grid and data/holdouts
// (the datasets), views/<setting>/<reference>-<method>.png (the renders of
// the pictured setting) and errors/<setting>-<method>.png (its error images).
#include <algorithm>
#include <array>
#include <cmath>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "lfsim/core/error.h"
#include "lfsim/core/json.h"
#include "lfsim/formats/dataset.h"
#include "lfsim/formats/truth.h"
#include "lfsim/lightfield/capture.h"
#include "lfsim/lightfield/evaluate.h"
#include "lfsim/lightfield/render.h"
#include "lfsim/lightfield/study.h"
#include "lfsim/report/report.h"
#include "lfsim/sim/rig.h"
#include "lfsim/sim/simulate.h"
#include "sweep_shared.h"

namespace fs = std::filesystem;

namespace lfsim::report {

namespace {

using detail::cell;
using detail::num;
using lightfield::Method;

struct Setting {
  int n = 0;       // n x n views
  int stride = 0;  // dense spacings between neighbours
  std::string id() const {
    return std::to_string(n) + "x" + std::to_string(n) + "-stride" + std::to_string(stride);
  }
};

struct Plan {
  std::string scene = "tagroom";
  int width = 0, spp = 0, dense = 0;
  double spacing = 0.05;  // metres between neighbouring dense views
  std::vector<Setting> settings;  // the first (the largest) finds the focal depth the others reuse
  Setting pictured;               // the setting whose error images are shown
};

Plan make_plan(const ReportOptions& o) {
  Plan p;
  if (o.rig) p.scene = sim::load_rig(*o.rig).scene_path.string();
  if (o.quick) {
    p.width = 160, p.spp = 16, p.dense = 5;
    p.settings = {{5, 1}, {2, 2}, {3, 1}, {3, 2}};
    p.pictured = {3, 2};
  } else {
    p.width = 320, p.spp = 64, p.dense = 9;
    p.settings = {{9, 1}, {2, 2}, {2, 4}, {3, 1}, {3, 2}, {3, 4}, {5, 1}, {5, 2}};
    p.pictured = {3, 2};
  }
  return p;
}

std::string vec3(const Vec3& v) { return "[" + num(v.x(), "%.9g") + ", " + num(v.y(), "%.9g") + ", " + num(v.z(), "%.9g") + "]"; }

// The dense grid, centred on the scene's camera, parallel views, with depth
// layers (the depth method's input), direct lighting (the least noise per
// sample in the tag room).
sim::Rig grid_rig(const Plan& p, const fs::path& work, std::uint64_t seed) {
  const detail::SceneCamera sc = detail::scene_camera(p.scene);
  const CameraModel c = detail::scaled_camera(sc.model, p.width);
  const Rigid3& T = sc.T_world_cam;
  const Vec3 pos = T.translation(), z = T.linear().col(2), y = T.linear().col(1);
  std::string dist;
  for (double d : c.dist) dist += (dist.empty() ? "" : ", ") + num(d, "%.17g");
  const std::string yaml =
      "# lfsim report, light-field sweep: the dense grid every setting is taken from\n"
      "scene: " + p.scene + "\nrender: {spp: " + std::to_string(p.spp) + ", integrator: direct, seed: " +
      std::to_string(seed) + "}\ncamera: {width: " + std::to_string(c.width) + ", height: " + std::to_string(c.height) +
      ", fx: " + num(c.fx, "%.17g") + ", fy: " + num(c.fy, "%.17g") + ", cx: " + num(c.cx, "%.17g") + ", cy: " +
      num(c.cy, "%.17g") + ", dist: [" + dist + "]}\npath:\n  type: grid\n  rows: " + std::to_string(p.dense) +
      "\n  columns: " + std::to_string(p.dense) + "\n  spacing: " + num(p.spacing, "%.17g") + "\n  centre: " + vec3(pos) +
      "\n  target: " + vec3(pos + 2.0 * z) + "\n  up: " + vec3(-y) + "\n  aim: parallel\naov: true\n";
  const fs::path file = work / "rigs" / "lightfield-grid.yaml";
  fs::create_directories(file.parent_path());
  write_file_atomic(file, yaml);
  return sim::load_rig(file.string());
}

// Held-out poses around the centre view, offsets in dense spacings in its
// frame: inside the hull of every setting, rendered at four times the grid's
// samples. The last repeats the first with independent noise: the
// references' own noise floor.
sim::Rig holdout_rig(const sim::Rig& grid, const Rigid3& centre, double h) {
  struct Off {
    const char* name;
    double x, y, z;
  };
  const Off offs[] = {{"between", 0.5, 0.5, 0}, {"off-lattice", -0.7, 0.3, 0}, {"forward", 0.25, -0.25, 3},
                      {"between-again", 0.5, 0.5, 0}};
  sim::Rig held = grid;
  held.views.clear();
  for (const Off& o : offs) {
    Rigid3 T = centre;
    T.translation() += centre.linear() * Vec3(o.x * h, o.y * h, o.z * h);
    held.views.push_back(sim::View{o.name, T});
  }
  held.grid.reset();
  held.path_type = "poses";
  held.aov = false;
  held.render.seed += 1;  // noise independent of the grid's
  held.render.spp *= 4;   // references with half the grid's noise
  held.fingerprint += ":report-holdouts";
  return held;
}

fs::path simulate(const sim::Rig& rig, const fs::path& folder, int threads) {
  std::error_code ec;
  fs::remove_all(folder, ec);
  fs::create_directories(folder.parent_path());
  sim::SimulateOptions so;
  so.output = folder;
  so.threads = threads;
  so.quiet = true;
  so.progress = false;
  sim::simulate(rig, so);
  return folder;
}

std::vector<lightfield::StudyReference> references_of(const fs::path& dataset) {
  const formats::Dataset ds = formats::read_dataset(dataset);
  const formats::Truth truth = formats::read_truth(dataset).value();
  std::vector<lightfield::StudyReference> refs;
  for (std::size_t i = 0; i < ds.views.size(); ++i) {
    LFSIM_CHECK(truth.views.at(i).name == ds.views[i].name);
    lightfield::StudyReference r;
    r.name = ds.views[i].name;
    r.camera = truth.camera;
    r.T_world_cam = truth.views[i].T_world_cam;
    r.image = lightfield::read_srgb8(ds.views[i].image, ds.images.encoding);
    refs.push_back(std::move(r));
  }
  return refs;
}

std::vector<Column> columns() {
  return {{"method", "method", ""},
          {"views", "views", ""},
          {"baseline_m", "baseline (neighbour spacing)", "m"},
          {"psnr_db", "novel-view PSNR, mean", "dB"},
          {"rmse", "novel-view RMS error (8-bit sRGB)", ""},
          {"ssim", "SSIM, mean", ""},
          {"coverage", "pixels covered by captured rays", ""},
          {"ms_per_view", "render per novel view", "ms"},
          {"build_s", "slab build", "s"}};
}

// One row per method of a setting's run; rmse is the root of the mean
// squared error over every novel view's pixels, from each view's PSNR.
void add_rows(Table& t, const Setting& st, double spacing, const lightfield::StudyRun& run,
              const std::vector<lightfield::StudyReference>& refs, std::vector<std::string>* notes) {
  for (std::size_t m = 0; m < run.summary.size(); ++m) {
    const lightfield::StudyMethodSummary& sm = run.summary[m];
    const std::string name = lightfield::method_name(sm.method);
    std::vector<Json> row = {name, st.n * st.n, st.n > 1 ? Json(st.stride * spacing) : Json(nullptr)};
    if (!sm.available) {
      for (std::size_t r = 0; r < refs.size(); ++r)
        if (!run.scores[r][m].available) {
          notes->push_back(name + ", " + std::to_string(st.n * st.n) + " views: not available (" +
                           run.scores[r][m].reason + ")");
          break;
        }
      row.resize(columns().size(), nullptr);
      row.back() = run.build_s;
      t.rows.push_back(std::move(row));
      continue;
    }
    double mse = 0;
    int novel = 0;
    for (std::size_t r = 0; r < refs.size(); ++r)
      if (!refs[r].captured && run.scores[r][m].available) {
        mse += 255.0 * 255.0 * std::pow(10.0, -run.scores[r][m].psnr_db / 10);  // 0 for identical images
        ++novel;
      }
    row.push_back(cell(sm.psnr_db));
    row.push_back(novel ? cell(std::sqrt(mse / novel)) : Json(nullptr));
    row.push_back(cell(sm.ssim));
    row.push_back(cell(sm.coverage));
    row.push_back(cell(sm.render_ms));
    row.push_back(cell(run.build_s));
    t.rows.push_back(std::move(row));
  }
}

// The pictured setting's error images: |render - truth| x 4 of the first
// novel view, one per method.
void add_pictures(Sweep& s, const fs::path& work, const Setting& st, double spacing,
                  const lightfield::StudyRun& run, const std::vector<lightfield::StudyReference>& refs) {
  const fs::path views = work / "views" / st.id();
  for (std::size_t m = 0; m < run.summary.size(); ++m) {
    const lightfield::StudyScore& sc = run.scores.front()[m];
    if (!sc.available) continue;
    const std::string name = lightfield::method_name(sc.method);
    const fs::path render = views / (refs.front().name + "-" + name + ".png");
    const lightfield::Rgb8Image img = lightfield::read_srgb8(render, "srgb");
    const fs::path err = work / "errors" / (st.id() + "-" + name + ".png");
    fs::create_directories(err.parent_path());
    lightfield::write_rgb8_png(err, lightfield::error_image(img, refs.front().image, 4));
    s.pictures.push_back({err, name + ", " + std::to_string(st.n * st.n) + " views " + num(st.stride * spacing * 1e3, "%.0f") +
                                   " mm apart, view '" + refs.front().name + "': |render - truth| x 4, PSNR " +
                                   lightfield::format_db(sc.psnr_db) + " dB"});
  }
}

// Rows by method (in all_methods() order), each method's by render time: a
// plot's series then runs from fast to slow.
void sort_rows(Table& t) {
  const int mi = t.column("method"), ti = t.column("ms_per_view");
  auto rank = [&](const std::vector<Json>& r) {
    const auto& all = lightfield::all_methods();
    const std::optional<Method> m = lightfield::method_from_name(r[mi].get<std::string>());
    return m ? std::find(all.begin(), all.end(), *m) - all.begin() : std::ptrdiff_t(all.size());
  };
  auto cost = [&](const std::vector<Json>& r) { return r[ti].is_number() ? r[ti].get<double>() : 1e300; };
  std::stable_sort(t.rows.begin(), t.rows.end(), [&](const auto& a, const auto& b) {
    return rank(a) != rank(b) ? rank(a) < rank(b) : cost(a) < cost(b);
  });
}

// "For a novel-view PSNR of 30 dB ...": the cheapest row whose RMS error over
// all novel pixels is at most 255 / 10^(PSNR / 20), i.e. whose pooled PSNR
// reaches the target.
std::vector<std::string> recommendations(const Table& t) {
  std::vector<std::string> out;
  for (double db : {25.0, 30.0, 35.0}) {
    const double rmse = 255 * std::pow(10.0, -db / 20);
    const std::string head = "For a novel-view PSNR of " + num(db, "%.0f") + " dB (RMS error " + num(rmse, "%.2g") +
                             " of 255)";
    const std::optional<std::size_t> best = cheapest_within(t, "ms_per_view", "rmse", rmse);
    if (!best) {
      out.push_back(head + ", no setting of this sweep suffices.");
      continue;
    }
    const auto& row = t.rows[*best];
    const int views = row[t.column("views")].get<int>();
    const Json& b = row[t.column("baseline_m")];
    out.push_back(head + ", use " + row[t.column("method")].get<std::string>() + " with " + std::to_string(views) +
                  " views" + (b.is_number() ? " " + num(b.get<double>() * 1e3, "%.0f") + " mm apart" : std::string()) +
                  ": " + detail::short_num(row[t.column("ms_per_view")].get<double>()) + " ms per view.");
  }
  return out;
}

}  // namespace

Sweep run_lightfield_sweep(const SweepContext& ctx) {
  const ReportOptions& o = ctx.options;
  const Plan plan = make_plan(o);
  Sweep s;
  s.id = "lightfield";
  s.title = "Light field";
  s.table.columns = columns();
  ctx.progress.add_work(2 + static_cast<int>(plan.settings.size()), s.id);

  const sim::Rig grid = grid_rig(plan, ctx.work, o.seed);
  const fs::path grid_ds = simulate(grid, ctx.work / "data" / "grid", o.threads);
  ctx.progress.step("light-field grid simulated");
  const formats::Truth truth = formats::read_truth(grid_ds).value();
  std::map<std::array<int, 2>, std::string> names;
  for (const formats::TruthView& v : truth.views)
    if (v.grid) names[*v.grid] = v.name;
  const std::string& centre_name = names.at({plan.dense / 2, plan.dense / 2});
  const auto centre = std::find_if(truth.views.begin(), truth.views.end(), [&](const auto& v) { return v.name == centre_name; });
  std::vector<lightfield::StudyReference> refs =
      references_of(simulate(holdout_rig(grid, centre->T_world_cam, plan.spacing), ctx.work / "data" / "holdouts", o.threads));
  const double noise_floor_db = lightfield::psnr(refs.front().image, refs.back().image);
  refs.pop_back();
  ctx.progress.step("light-field held-out views simulated");

  const lightfield::Capture dense = lightfield::capture_from_dataset(grid_ds, lightfield::PoseSource::kTruth);
  std::optional<double> focal;
  for (const Setting& st : plan.settings) {
    std::vector<std::string> views;
    for (const auto& rc : lightfield::centred_subgrid(plan.dense, plan.dense, st.n, st.n, st.stride)) views.push_back(names.at(rc));
    lightfield::StudyRunOptions so;
    so.focal_depth = focal;
    so.threads = o.threads;
    const bool pictured = st.n == plan.pictured.n && st.stride == plan.pictured.stride;
    if (pictured) so.image_dir = ctx.work / "views" / st.id();
    if (pictured) fs::create_directories(so.image_dir);
    const fs::path slab = ctx.work / "slabs" / (st.id() + ".slab");
    fs::create_directories(slab.parent_path());
    const lightfield::StudyRun run = lightfield::run_study(lightfield::subset_capture(dense, views), slab, refs, so);
    std::error_code ec;
    fs::remove(slab, ec);  // a by-product: the numbers are the result
    if (!focal) focal = run.focal_depth;
    add_rows(s.table, st, plan.spacing, run, refs, &s.notes);
    if (pictured) add_pictures(s, ctx.work, st, plan.spacing, run, refs);
    ctx.progress.step("light field " + st.id());
  }

  sort_rows(s.table);
  s.recommendations = recommendations(s.table);
  s.intro = "A dense " + std::to_string(plan.dense) + "x" + std::to_string(plan.dense) + " planar grid of " +
            fs::path(plan.scene).stem().string() + " (" + num(plan.spacing * 1e3, "%.0f") + " mm spacing, " +
            std::to_string(grid.camera->width) + "x" + std::to_string(grid.camera->height) + " px, direct lighting at " +
            std::to_string(plan.spp) + " spp, exact poses) is simulated once; each setting is a centred n x n sub-grid "
            "of it (the baseline: the spacing of neighbouring views), built into a light slab and rendered with every "
            "method to " + std::to_string(refs.size()) + " held-out poses between the grid's views (" +
            "one moved toward the scene), compared with their simulated images. PSNR and RMS error are over every "
            "pixel of the 8-bit sRGB images; the time is the render of one novel view (mean), the build the slab's. "
            "The plot shows the RMS error (lower is better, so that the Pareto front minimises both axes); the table "
            "also gives the PSNR, 20 log10(255 / RMS error) per view, averaged.";
  s.notes.push_back("The held-out views are rendered at " + std::to_string(4 * plan.spp) +
                    " spp (the grid at " + std::to_string(plan.spp) + "): one of them rendered twice with independent "
                    "noise differs by " + lightfield::format_db(noise_floor_db) +
                    " dB PSNR, the reference noise no render can get below; the grid's own noise lowers every "
                    "method's score too.");
  s.notes.push_back("Focal plane of every slab: " + num(focal.value_or(0), "%.3f") + " m, from the plane sweep of the " +
                    std::to_string(plan.settings.front().n * plan.settings.front().n) + "-view setting.");
  s.plots.push_back({"lightfield-rmse", "Novel-view RMS error against render time per view", "ms_per_view", "rmse",
                     "method", true, false, true, "", ""});
  s.plots.push_back({"lightfield-psnr", "Novel-view PSNR against render time per view", "ms_per_view", "psnr_db",
                     "method", true, false, false, "", ""});
  return s;
}

}  // namespace lfsim::report
