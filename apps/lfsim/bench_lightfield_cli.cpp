// `lfsim bench lightfield` (bench_lightfield_cli.h): options, the report
// (lightfield-bench.md, lightfield-bench.json) and the plots.
#include "bench_lightfield_cli.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

#include "bench_lightfield_internal.h"
#include "lfsim/core/error.h"
#include "lfsim/scenes/loader.h"

namespace fs = std::filesystem;

namespace lfsim::cli {

namespace {

using lightfield::StudyMethodSummary;
using lightfield::StudyRun;

const double kNaN = std::numeric_limits<double>::quiet_NaN();

using Metric = std::function<std::string(const StudyMethodSummary&)>;

std::string table(const std::vector<StudyRun>& runs, const std::string& first_column,
                  const std::function<std::string(const StudyRun&)>& row_label, const Metric& metric) {
  std::string s = "| " + first_column + " |";
  std::string rule = "|---|";
  for (const StudyMethodSummary& m : runs.front().summary) {
    s += std::string(" ") + lightfield::method_name(m.method) + " |";
    rule += "---:|";
  }
  s += "\n" + rule + "\n";
  for (const StudyRun& r : runs) {
    s += "| " + row_label(r) + " |";
    for (const StudyMethodSummary& m : r.summary) s += " " + (m.available ? metric(m) : std::string("n/a")) + " |";
    s += "\n";
  }
  return s + "\n";
}

std::string study1_markdown(const Study1& st) {
  const Json& su = st.setup;
  std::string s = "## Study 1: novel views against the number of views and the spacing\n\n";
  s += "One dense " + std::to_string(su["dense_grid"][0].get<int>()) + "x" + std::to_string(su["dense_grid"][1].get<int>()) +
       " planar grid of `" + su["scene"].get<std::string>() + "` at " + num(1e3 * su["dense_spacing_m"].get<double>(), "%.0f") +
       " mm (" + std::to_string(su["image"][0].get<int>()) + "x" + std::to_string(su["image"][1].get<int>()) + ", " +
       std::to_string(su["spp"].get<int>()) + " spp, " + su["integrator"].get<std::string>() +
       ", exact poses); every capture is a centred sub-grid of it. Novel views: the dense centre view moved half a "
       "spacing diagonally, off the lattice, 5 spacings forward, and turned by 2 degrees, each rendered exactly. "
       "Focal plane " + num(su["focal_depth_m"].get<double>(), "%.3f") + " m (the 25-view build's plane sweep, used by every "
       "build). Render noise floor (one novel pose rendered twice with independent noise): " +
       num(st.noise_floor_db, "%.2f") + " dB: no PSNR below can exceed it by much.\n\n";
  auto views_label = [](const StudyRun& r) { return std::to_string(r.params["views"].get<int>()); };
  auto spacing_label = [](const StudyRun& r) { return num(1e3 * r.params["spacing_m"].get<double>(), "%.0f"); };
  const Metric psnr = [](const StudyMethodSummary& m) { return lightfield::format_db(m.psnr_db); };
  const Metric centre = [](const StudyMethodSummary& m) { return lightfield::format_db(m.captured_psnr_db); };
  const Metric cov = [](const StudyMethodSummary& m) { return num(100 * m.coverage, "%.1f"); };
  const Metric ssim = [](const StudyMethodSummary& m) { return num(m.ssim, "%.4f"); };
  const Metric ms = [](const StudyMethodSummary& m) { return num(m.render_ms, "%.1f"); };
  const std::string sp = num(1e3 * st.views_runs.front().params["spacing_m"].get<double>(), "%.0f");
  s += "### PSNR (dB) of the novel views against the number of views (spacing " + sp + " mm)\n\n" +
       table(st.views_runs, "views", views_label, psnr);
  s += "### PSNR (dB) at the centre pose against its captured image\n\nThe 1, 9 and 25 grids hold that view (expect a "
       "near-identical image); the 4 and 16 grids have no centre camera.\n\n" +
       table(st.views_runs, "views", views_label, centre);
  s += "### SSIM of the novel views against the number of views\n\n" + table(st.views_runs, "views", views_label, ssim);
  s += "### Coverage (%) of the novel views against the number of views\n\n" + table(st.views_runs, "views", views_label, cov);
  s += "### Render time (ms per novel view) against the number of views\n\n" + table(st.views_runs, "views", views_label, ms);
  s += "### PSNR (dB) of the novel views against the spacing (3x3 views)\n\n" +
       table(st.spacing_runs, "spacing (mm)", spacing_label, psnr);
  s += "### Coverage (%) of the novel views against the spacing (3x3 views)\n\n" +
       table(st.spacing_runs, "spacing (mm)", spacing_label, cov);
  return s;
}

// Mean PSNR lost to calibration: truth run minus calibrated run, per method.
std::optional<double> loss(const StudyMethodSummary& t, const StudyMethodSummary& c) {
  if (!t.psnr_db || !c.psnr_db) return std::nullopt;
  return *t.psnr_db - *c.psnr_db;
}

std::optional<double> footprint_loss(const StudyMethodSummary& t, const StudyMethodSummary& c) {
  if (!t.psnr_footprint_db || !c.psnr_footprint_db) return std::nullopt;
  return *t.psnr_footprint_db - *c.psnr_footprint_db;
}

std::string study2_markdown(const Study2& st) {
  const Json& su = st.setup;
  std::string s = "## Study 2: capture designs at equal capture cost\n\n";
  s += "The tag room. Mirrors: one " + std::to_string(su["photo"][0].get<int>()) + "x" +
       std::to_string(su["photo"][1].get<int>()) + " photo of a 3x3 mirror array (nine virtual views, each masked to its "
       "facet). Grid: the same camera binned to " + std::to_string(su["grid_view"][0].get<int>()) + "x" +
       std::to_string(su["grid_view"][1].get<int>()) + " (the same field of view) moved through the nine virtual "
       "viewpoints (" + num(1e3 * su["viewpoint_spacing_m"].get<double>(), "%.0f") + " mm apart): the same rendered pixels, " +
       std::to_string(su["spp"].get<int>()) + " spp path tracing for both. Each is calibrated from its own images and "
       "verified against the truth (recorded, not enforced). Four held-out views between the viewpoints, looking at the "
       "back wall, rendered exactly by two cameras: `wide` (the grid's camera) and `narrow` (the grid's size at the "
       "photo's focal length: the mirror views' resolution). PSNR over every pixel (uncovered ones as the method fills "
       "them) and over the mirrors' footprint (the pixels the mirrors' exact-pose light field covers with quadrilinear: "
       "the same pixels for both designs); calibration loss = PSNR with exact poses minus with calibrated ones. Render "
       "noise floor (one held-out pose rendered twice): " + num(su["noise_floor_db"]["wide"].get<double>(), "%.2f") +
       " dB wide, " + num(su["noise_floor_db"]["narrow"].get<double>(), "%.2f") + " dB narrow.\n\n";
  s += "| design | views | view size | captured pixels | calibrated views | reprojection RMS (px) | verification |\n"
       "|---|---:|---|---:|---:|---:|---|\n";
  for (const Design& d : st.designs) {
    const Json& cap = d.capture;
    const Json& cal = cap["calibration"];
    std::string verdict = cal.contains("error") ? "calibration failed: " + cal["error"].get<std::string>() : "";
    if (verdict.empty() && cal.contains("verification")) {
      const Json& v = cal["verification"];
      verdict = v["passed"].get<bool>() ? "passed" : "FAILED";
      for (const Json& f : v["failures"]) verdict += "; " + f.get<std::string>();
    }
    s += "| " + d.name + " | " + std::to_string(cap["views"].get<int>()) + " | " +
         std::to_string(cap["view_size"][0].get<int>()) + "x" + std::to_string(cap["view_size"][1].get<int>()) + " | " +
         std::to_string(cap["captured_pixels"].get<std::uint64_t>()) + " | " +
         (cal.contains("views_ok") ? std::to_string(cal["views_ok"].get<int>()) + " / " + std::to_string(cal["views"].get<int>()) : "-") +
         " | " + (cal.contains("reprojection_rms_px") ? num(cal["reprojection_rms_px"].get<double>(), "%.3f") : "-") + " | " +
         verdict + " |\n";
  }
  s += "\n| design | camera | method | PSNR truth (dB) | PSNR calibrated (dB) | calibration loss (dB) | "
       "PSNR in footprint, truth (dB) | PSNR in footprint, calibrated (dB) | calibration loss in footprint (dB) | "
       "coverage truth (%) | coverage calibrated (%) |\n|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|\n";
  for (const Design& d : st.designs)
    for (std::size_t k = 0; k < d.truth.size(); ++k)
      for (std::size_t m = 0; m < d.truth[k].summary.size(); ++m) {
        const StudyMethodSummary& t = d.truth[k].summary[m];
        const StudyMethodSummary* c = k < d.calibrated.size() ? &d.calibrated[k].summary[m] : nullptr;
        auto cal = [&](const std::optional<double>& v) { return c ? lightfield::format_db(v) : std::string("-"); };
        s += "| " + d.name + " | " + st.cameras[k] + " | " + lightfield::method_name(t.method) + " | " +
             lightfield::format_db(t.psnr_db) + " | " + cal(c ? c->psnr_db : std::nullopt) + " | " +
             cal(c ? loss(t, *c) : std::nullopt) + " | " + lightfield::format_db(t.psnr_footprint_db) + " | " +
             cal(c ? c->psnr_footprint_db : std::nullopt) + " | " + cal(c ? footprint_loss(t, *c) : std::nullopt) +
             " | " + num(100 * t.coverage, "%.1f") + " | " + (c ? num(100 * c->coverage, "%.1f") : std::string("-")) +
             " |\n";
      }
  return s + "\n";
}

double or_nan(const std::optional<double>& v) { return v && std::isfinite(*v) ? *v : kNaN; }

std::vector<lightfield::Plot> plots(const Study1& s1, const Study2& s2) {
  std::vector<lightfield::Plot> out;
  auto sweep = [&](const std::vector<StudyRun>& runs, const std::string& title, const std::string& xl,
                   const std::function<double(const StudyRun&)>& x) {
    lightfield::Plot p;
    p.title = title;
    p.xlabel = xl;
    p.ylabel = "PSNR of the novel views (dB)";
    for (const StudyRun& r : runs) p.x.push_back(x(r));
    for (std::size_t m = 0; m < runs.front().summary.size(); ++m) {
      lightfield::PlotSeries ser{lightfield::method_name(runs.front().summary[m].method), {}};
      for (const StudyRun& r : runs) ser.y.push_back(or_nan(r.summary[m].psnr_db));
      p.series.push_back(ser);
    }
    out.push_back(p);
  };
  sweep(s1.views_runs, "Novel-view PSNR against the number of captured views", "captured views",
        [](const StudyRun& r) { return double(r.params["views"].get<int>()); });
  sweep(s1.spacing_runs, "Novel-view PSNR against the grid spacing (3x3 views)", "spacing (mm)",
        [](const StudyRun& r) { return 1e3 * r.params["spacing_m"].get<double>(); });
  out.back().logx = true;
  for (std::size_t k = 0; k < s2.cameras.size(); ++k) {
    lightfield::Plot p;
    p.title = "Grid and mirror array at equal capture cost (" + s2.cameras[k] + " held-out camera)";
    p.xlabel = "method";
    p.ylabel = "PSNR in the mirrors' footprint (dB)";
    for (const auto& m : s2.designs.front().truth[k].summary) p.categories.push_back(lightfield::method_name(m.method));
    for (const Design& d : s2.designs)
      for (const auto* runs : {&d.truth, &d.calibrated}) {
        if (runs->size() <= k) continue;
        lightfield::PlotSeries ser{d.name + (runs == &d.truth ? ", exact poses" : ", calibrated"), {}};
        for (const auto& m : (*runs)[k].summary) ser.y.push_back(or_nan(m.psnr_footprint_db));
        p.series.push_back(ser);
      }
    out.push_back(p);
  }
  return out;
}

Json study2_json(const Study2& st) {
  Json designs = Json::array();
  for (const Design& d : st.designs) {
    Json t = Json::array(), c = Json::array(), losses = Json::object();
    for (const StudyRun& r : d.truth) t.push_back(lightfield::to_json(r));
    for (const StudyRun& r : d.calibrated) c.push_back(lightfield::to_json(r));
    for (std::size_t k = 0; k < d.calibrated.size(); ++k)
      for (std::size_t m = 0; m < d.truth[k].summary.size(); ++m) {
        const std::optional<double> l = loss(d.truth[k].summary[m], d.calibrated[k].summary[m]);
        const std::optional<double> lf = footprint_loss(d.truth[k].summary[m], d.calibrated[k].summary[m]);
        losses[st.cameras[k]][lightfield::method_name(d.truth[k].summary[m].method)] = {
            {"all_pixels", l ? Json(*l) : Json(nullptr)}, {"mirror_footprint", lf ? Json(*lf) : Json(nullptr)}};
      }
    designs.push_back({{"design", d.name}, {"capture", d.capture}, {"truth", t}, {"calibrated", c}, {"calibration_loss_db", losses}});
  }
  return {{"setup", st.setup}, {"cameras", st.cameras}, {"designs", designs}};
}

}  // namespace

CLI::App* add_bench_lightfield_command(CLI::App& bench, BenchLightfieldArgs& a) {
  CLI::App* c = bench.add_subcommand(
      "lightfield", "Light-field studies: novel-view PSNR against the number of views and the spacing, per method; a "
                    "camera grid and a mirror array at equal capture cost, each calibrated from its own images");
  c->add_option("-o,--output", a.output, "output folder (lightfield-bench.md, lightfield-bench.json, plots, data/)")
      ->capture_default_str();
  c->add_option("--scene", a.scene, "study 1's scene: a file or a built-in name (study 2 is the tag room's)")
      ->capture_default_str();
  c->add_option("--methods", a.methods, "methods to compare (default: all)")->delimiter(',');
  c->add_option("--spacing", a.spacing, "study 1: metres between neighbouring views of the dense 9x9 grid (default 0.05; "
                                        "the sub-grids take 1, 2 and 4 times it)")
      ->check(CLI::PositiveNumber);
  c->add_flag("--quick", a.quick, "small images and few samples (a few minutes on 2 cores)");
  c->add_option("-t,--threads", a.threads, "worker threads (0 = all cores)")->check(CLI::Range(0, 1024));
  c->add_flag("-q,--quiet", a.quiet, "no progress or table");
  return c;
}

int run_bench_lightfield(const BenchLightfieldArgs& a) {
  std::vector<lightfield::Method> methods;
  for (const std::string& name : a.methods) methods.push_back(lightfield::parse_method(name, "--methods"));
  if (methods.empty()) methods = lightfield::all_methods();
  const fs::path out = a.output;
  std::error_code ec;
  if (fs::exists(out, ec) && !fs::is_directory(out, ec)) throw InputError(a.output + ": exists and is not a folder");
  const std::vector<std::string> builtin = scenes::builtin_scene_names();
  if (std::find(builtin.begin(), builtin.end(), a.scene) == builtin.end() && !fs::is_regular_file(a.scene, ec))
    throw InputError("--scene " + a.scene + ": neither a scene file nor a built-in scene");
  const SceneCamera cam = scene_camera(a.scene);  // a bad scene is refused before anything is written
  fs::create_directories(out);
  Context c{a, sizes_for(a.quick), out, methods, cam};
  if (a.spacing > 0) c.sizes.spacing = a.spacing;
  const Study1 s1 = run_study1(c);
  const Study2 s2 = run_study2(c);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - c.t0).count();

  Json plot_files = Json::array();
  std::string plot_note;
  int index = 0;
  for (const lightfield::Plot& p : plots(s1, s2)) {
    static const char* const stems[] = {"study1-views", "study1-spacing", "study2-wide", "study2-narrow"};
    std::string why;
    for (const fs::path& f : lightfield::write_plot(p, out / stems[index++], &why)) plot_files.push_back(f.filename().string());
    if (!why.empty() && plot_note.empty()) plot_note = why;
  }
  std::string md = "# lfsim bench lightfield\n\n`lfsim bench lightfield" + std::string(a.quick ? " --quick" : "") +
                   " --scene " + a.scene + (a.spacing > 0 ? " --spacing " + num(a.spacing) : std::string()) +
                   (a.methods.empty() ? "" : " --methods " + [&] {
                     std::string m;
                     for (const std::string& x : a.methods) m += (m.empty() ? "" : ",") + x;
                     return m;
                   }()) + "`: " + num(wall, "%.0f") + " s wall time, " +
                   (a.threads ? std::to_string(a.threads) : std::string("all")) + " threads. Every number is in "
                   "lightfield-bench.json; the rigs simulated are in rigs/, their datasets in data/.\n\n";
  md += study1_markdown(s1) + study2_markdown(s2);
  md += "## Plots\n\n";
  if (plot_files.empty()) md += "No plots: " + plot_note + "\n";
  for (const Json& f : plot_files)
    if (f.get<std::string>().ends_with(".svg")) md += "![" + f.get<std::string>() + "](" + f.get<std::string>() + ")\n\n";
  Json s1runs_views = Json::array(), s1runs_spacing = Json::array();
  for (const StudyRun& r : s1.views_runs) s1runs_views.push_back(lightfield::to_json(r));
  for (const StudyRun& r : s1.spacing_runs) s1runs_spacing.push_back(lightfield::to_json(r));
  Json method_names = Json::array();
  for (lightfield::Method m : methods) method_names.push_back(lightfield::method_name(m));
  const Json j = {{"format", "lfsim-bench-lightfield"}, {"version", 1}, {"quick", a.quick}, {"threads", a.threads},
                  {"wall_s", wall}, {"methods", method_names},
                  {"study1", {{"setup", s1.setup}, {"views", s1runs_views}, {"spacing", s1runs_spacing}}},
                  {"study2", study2_json(s2)}, {"plots", plot_files}, {"plot_note", plot_note}};
  write_file_atomic(out / "lightfield-bench.json", j.dump(2) + "\n");
  write_file_atomic(out / "lightfield-bench.md", md);
  if (!a.quiet) {
    std::printf("%s", md.c_str());
    if (plot_files.empty()) std::fprintf(stderr, "lfsim bench lightfield: no plots (%s)\n", plot_note.c_str());
    std::printf("report: %s\n", (out / "lightfield-bench.md").string().c_str());
  }
  return 0;
}

}  // namespace lfsim::cli
