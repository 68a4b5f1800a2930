// The rendering sweep (report.h): the integrator study of `lfsim bench
// integrators` (render/study.h) scene by scene, as one table of relMSE
// against render time, a log-log plot per scene with its Pareto front, the
// reference images, and the cheapest cell for a given relMSE.
#include <algorithm>

#include "lfsim/core/error.h"
#include "lfsim/render/study.h"
#include "lfsim/report/report.h"
#include "lfsim/scenes/loader.h"
#include "sweep_util.h"

namespace lfsim::report {

namespace fs = std::filesystem;

namespace {

// Every built-in scene that loads as it is (the light-field scenes need a
// slab the user builds first).
std::vector<std::string> self_contained_scenes() {
  std::vector<std::string> names;
  for (const std::string& name : scenes::builtin_scene_names()) {
    try {
      scenes::load_scene_file(scenes::builtin_scene_path(name));
      names.push_back(name);
    } catch (const InputError&) {
    }
  }
  return names;
}

std::string safe_name(std::string s) {
  for (char& c : s)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_') c = '_';
  return s;
}

render::StudyOptions study_options(const SweepContext& ctx) {
  render::StudyOptions o;
  o.threads = ctx.options.threads;
  o.seed = ctx.options.seed;
  o.progress = false;
  if (ctx.options.quick) {
    o.spp = {1, 4, 16, 64};
    o.reference_spp = 256;
    o.repeats = 1;
    o.scale = 0.125;
  } else {
    o.spp = {1, 4, 16, 64};
    o.reference_spp = 256;
    o.repeats = 1;
    o.scale = 0.25;
  }
  return o;
}

void add_scene(Sweep& s, const render::StudyScene& sc, const fs::path& images) {
  for (const render::StudyCell& c : sc.cells) {
    const auto i = static_cast<std::size_t>(&c - sc.cells.data()) % std::max<std::size_t>(sc.auto_choice.size(), 1);
    const bool is_auto = i < sc.auto_choice.size() && sc.auto_choice[i] == c.integrator;
    s.table.rows.push_back({sc.scene, c.integrator, c.spp, std::to_string(sc.width) + "x" + std::to_string(sc.height),
                            c.success, num(c.seconds), num(c.seconds_per_spp), c.success ? num(c.rel_mse) : Json(),
                            c.success ? num(c.efficiency) : Json(), num(sc.reference_rel_mse), is_auto,
                            c.failure.empty() ? Json() : Json(c.failure)});
  }
  s.plots.push_back({"rendering-" + sc.scene, sc.scene + ": relMSE against render time", "seconds", "rel_mse",
                     "integrator", true, true, true, "scene", sc.scene});
  const fs::path ref = images / (safe_name(sc.scene) + "_reference.png");
  if (fs::exists(ref))
    s.pictures.push_back({ref, sc.scene + ": reference (path, " + std::to_string(sc.width) + "\u00d7" +
                                   std::to_string(sc.height) + ")"});
  if (!sc.reference_converged)
    s.notes.push_back(sc.scene + ": the reference has not converged (its own relMSE " + fmt(sc.reference_rel_mse) +
                      "); its cells' relMSE holds the reference's error too and ranks nothing below it.");
}

// "For relMSE 0.01 on cornellbox, use path at 16 spp: 0.43 s per image."
void recommend(Sweep& s, const std::string& scene, double target) {
  Table t;
  t.columns = s.table.columns;
  std::vector<std::size_t> index;
  for (std::size_t i = 0; i < s.table.rows.size(); ++i)
    if (s.table.rows[i][0] == scene) {
      t.rows.push_back(s.table.rows[i]);
      index.push_back(i);
    }
  const auto best = cheapest_within(t, "seconds", "rel_mse", target);
  if (best) {
    const std::vector<Json>& r = t.rows[*best];
    s.recommendations.push_back("For a relMSE of " + fmt(target) + " on " + scene + " (" + r[3].get<std::string>() +
                                "), use " + r[1].get<std::string>() + " at " + std::to_string(r[2].get<int>()) +
                                " spp: " + fmt(r[5].get<double>()) + " s per image (relMSE " +
                                fmt(r[7].get<double>()) + ").");
  } else {
    s.recommendations.push_back("No cell reaches a relMSE of " + fmt(target) + " on " + scene +
                                " within the sample counts of this sweep; more samples are needed.");
  }
}

}  // namespace

Sweep run_rendering_sweep(const SweepContext& ctx) {
  std::vector<std::string> scenes = self_contained_scenes();
  if (ctx.options.quick) {
    const std::vector<std::string> quick{"cornellbox", "matpreview", "redball"};
    std::vector<std::string> kept;
    for (const std::string& q : quick)
      if (std::find(scenes.begin(), scenes.end(), q) != scenes.end()) kept.push_back(q);
    scenes = kept;
  }
  ctx.progress.add_work(static_cast<int>(scenes.size()), "rendering");
  const render::StudyOptions base = study_options(ctx);
  Sweep s;
  s.id = "rendering";
  s.title = "Rendering: relMSE against render time";
  s.intro = "Each built-in scene" + std::string(ctx.options.quick ? " of the quick set" : "") +
            " rendered with each integrator at " + std::to_string(base.spp.size()) +
            " sample counts, at " + fmt(base.scale) + " of its resolution, against a reference (path, " +
            std::to_string(base.reference_spp) +
            " spp, two independent halves whose difference gives the reference's own error). What `lfsim bench "
            "integrators` measures; time is the wall time of one render (median of " +
            std::to_string(base.repeats) + ").";
  s.table.columns = {{"scene", "scene", ""},
                     {"integrator", "integrator", ""},
                     {"spp", "samples per pixel", ""},
                     {"size", "image", "px"},
                     {"success", "success", ""},
                     {"seconds", "render time", "s"},
                     {"seconds_per_spp", "time per sample", "s"},
                     {"rel_mse", "relMSE", ""},
                     {"efficiency", "efficiency 1/(relMSE\u00b7s)", ""},
                     {"reference_rel_mse", "reference's own relMSE", ""},
                     {"auto", "auto's pick", ""},
                     {"failure", "failure", ""}};
  const fs::path images = ctx.work / "images";
  for (const std::string& scene : scenes) {
    render::StudyOptions o = base;
    o.scenes = {scene};
    try {
      const render::StudyResult r = render::run_integrator_study(o, images.string());
      for (const render::StudyScene& sc : r.scenes) add_scene(s, sc, images);
      recommend(s, scene, 0.01);
    } catch (const std::exception& e) {
      s.notes.push_back(scene + " left out: " + e.what());
    }
    ctx.progress.step(scene);
  }
  return s;
}

}  // namespace lfsim::report
