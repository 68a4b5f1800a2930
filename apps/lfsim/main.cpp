// The lfsim command line: parsing and dispatch only (docs/design.md).
// Exit codes (docs/design.md): 0 success, 1 a verification or threshold failed,
// 2 bad input or usage, 3 an internal error (a bug to report).
#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <new>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "lfsim/calib/calibrate.h"
#include "lfsim/calib/verify.h"
#include "lfsim/core/apriltag.h"
#include "lfsim/core/error.h"
#include "lfsim/core/json.h"
#include "lfsim/formats/dataset.h"
#include "lfsim/formats/external.h"
#include "lfsim/formats/truth.h"
#include "lfsim/lightfield/build.h"
#include "lfsim/lightfield/capture.h"
#include "lfsim/lightfield/evaluate.h"
#include "lfsim/lightfield/lightfield.h"
#include "lfsim/lightfield/render.h"
#include "lfsim/render/image_io.h"
#include "lfsim/render/registry.h"
#include "lfsim/render/renderer.h"
#include "lfsim/render/scene.h"
#include "lfsim/render/study.h"
#include "lfsim/report/report.h"
#include "lfsim/scenes/loader.h"
#include "lfsim/sim/rig.h"
#include "lfsim/sim/simulate.h"
#include "bench_lightfield_cli.h"
#include "lightfield_cli.h"
#include "verify_inputs.h"

namespace fs = std::filesystem;
using namespace lfsim;

namespace {

std::map<std::string, std::string> parse_defines(const std::vector<std::string>& defs) {
  std::map<std::string, std::string> out;
  for (const std::string& d : defs) {
    const auto eq = d.find('=');
    if (eq == std::string::npos || eq == 0)
      throw InputError("-D " + d + ": expected name=value (e.g. -D spp=256)");
    out[d.substr(0, eq)] = d.substr(eq + 1);
  }
  return out;
}

void list_plugins() {
  std::string category, last_doc;
  for (const render::PluginInfo* p : render::Registry::instance().all()) {
    if (p->category != category) {
      category = p->category;
      std::printf("\n== %s ==\n", category.c_str());
    }
    if (p->doc != last_doc) std::printf("\n%s\n", p->doc.c_str());  // aliases share one table
    last_doc = p->doc;
  }
}

struct RenderArgs {
  std::string scene;
  std::string output;
  std::vector<std::string> defines;
  std::string integrator;
  int spp = 0;
  long long seed = -1;
  int threads = 0;
  bool quiet = false;
};

int run_render(const RenderArgs& a) {
  render::check_image_path(a.output);
  render::SceneOptions so;
  so.load.defines = parse_defines(a.defines);
  so.integrator_override = a.integrator;
  so.spp_override = a.spp;
  so.seed_override = a.seed;
  const scenes::NodePtr root = scenes::load_scene_file(scenes::resolve_scene_argument(a.scene), so.load);
  cli::refuse_overwriting_inputs(a.output, root->files, "-o");
  auto scene = render::build_scene(*root, so);
  const std::string ext = fs::path(a.output).extension().string();
  if ((ext == ".png" || ext == ".PNG") && scene->integrator->channels().size() != 3)
    throw InputError(a.output + ": the " + scene->integrator->name() + " integrator writes " +
                     std::to_string(scene->integrator->channels().size()) +
                     " channels, which only .exr holds; use an .exr output");
  render::RenderOptions ro;
  ro.threads = a.threads;
  ro.quiet = a.quiet;
  const render::RenderResult r = render::render(*scene, ro);
  render::write_image(a.output, r.image, scene->sensor().film.exr_half);
  if (!a.quiet) {
    std::fprintf(stderr, "%s\nwrote %s\n", r.summary().c_str(), a.output.c_str());
    return 0;
  }
  // -q hides the summary, not its warnings.
  if (r.nonfinite)
    std::fprintf(stderr, "lfsim render: warning: %llu non-finite samples were dropped\n",
                 static_cast<unsigned long long>(r.nonfinite));
  if (r.no_preimage)
    std::fprintf(stderr, "lfsim render: warning: %llu pixels lie outside the camera model's valid radius (black)\n",
                 static_cast<unsigned long long>(r.no_preimage));
  for (const std::string& note : r.notes) std::fprintf(stderr, "lfsim render: warning: %s\n", note.c_str());
  return 0;
}

struct SimulateArgs {
  std::string rig;
  std::string output;
  std::string shard = "1/1";
  std::vector<std::string> exports;
  int threads = 0;
  bool quiet = false;
  bool list = false;
  int spp = 0;
  std::string integrator;
  std::vector<std::string> parameters;  // -D name=value: the rig's parameters
};

void list_rigs() {
  for (const auto& name : sim::builtin_rig_names())
    std::printf("%-18s %s\n", name.c_str(), sim::builtin_rig_summary(name).c_str());
}

int run_simulate(const SimulateArgs& a) {
  sim::SimulateOptions o;
  o.output = a.output;
  o.threads = a.threads;
  o.quiet = a.quiet;
  o.exports = a.exports;
  const auto slash = a.shard.find('/');
  try {
    if (slash == std::string::npos) throw std::invalid_argument("");
    std::size_t n1 = 0, n2 = 0;
    o.shard = std::stoi(a.shard.substr(0, slash), &n1);
    o.shard_count = std::stoi(a.shard.substr(slash + 1), &n2);
    if (n1 != slash || n2 != a.shard.size() - slash - 1) throw std::invalid_argument("");
  } catch (const std::exception&) {
    throw InputError("--shard " + a.shard + ": expected K/N, e.g. --shard 3/8");
  }
  o.Check();
  sim::Rig rig = sim::load_rig(a.rig, parse_defines(a.parameters));
  sim::apply_overrides(rig, a.spp, a.integrator);
  cli::refuse_overwriting_inputs(a.output, {rig.file, rig.scene_path}, "-o");
  sim::simulate(rig, o);
  if (!a.quiet) std::printf("dataset: %s\n", fs::absolute(a.output).string().c_str());
  return 0;
}

struct BenchIntegratorsArgs {
  render::StudyOptions o;
  std::string output = "lfsim-bench-integrators";
  bool quiet = false;
};

// The study's default scenes: every built-in scene that loads as it is. The
// light-field scenes (redball-lightfield*) name a slab the user builds first
// (-D slab=...), so they are left out, and said so.
std::vector<std::string> self_contained_builtin_scenes() {
  std::vector<std::string> names;
  for (const std::string& name : scenes::builtin_scene_names()) {
    try {
      scenes::load_scene_file(scenes::builtin_scene_path(name));
      names.push_back(name);
    } catch (const InputError& e) {
      std::fprintf(stderr, "bench integrators: warning: leaving out %s (it needs an input: %s)\n", name.c_str(), e.what());
    }
  }
  return names;
}

int run_bench_integrators(BenchIntegratorsArgs& a) {
  if (a.o.scenes.empty()) a.o.scenes = self_contained_builtin_scenes();
  a.o.progress = !a.quiet;
  a.o.Check();
  const fs::path dir = a.output;
  fs::create_directories(dir);
  const render::StudyResult r = render::run_integrator_study(a.o, (dir / "images").string());
  const std::string md = r.markdown();
  write_file_atomic(dir / "integrators.md", md);
  write_file_atomic(dir / "integrators.json", r.to_json().dump(2) + "\n");
  if (!a.quiet) std::printf("%s\nreport: %s (images in %s)\n", md.c_str(), (dir / "integrators.md").string().c_str(),
                            (dir / "images").string().c_str());
  return 0;
}

struct CalibrateArgs {
  std::string dataset;
  std::string output;
  std::string overlay_dir;
  calib::CalibrateOptions o;
  bool no_refine = false, no_overlays = false, autodiff = false;
};

int run_calibrate(CalibrateArgs& a) {
  a.o.detector.refine = !a.no_refine;
  a.o.overlays = !a.no_overlays;
  a.o.bundle.analytic_derivatives = !a.autodiff;
  a.o.bundle.threads = a.o.detector.threads > 0 ? a.o.detector.threads : 2;
  a.o.output = a.output;
  a.o.overlay_dir = a.overlay_dir;
  if (!a.o.detector.family.empty()) {
    try {
      tag_family(a.o.detector.family);
    } catch (const InputError& e) {
      throw InputError("--family " + a.o.detector.family + ": " + e.detail());
    }
  }
  {
    // The dataset's files: what calibrate reads (and truth.json, never read but never to lose).
    const formats::Dataset ds = formats::read_dataset(a.dataset);
    std::vector<fs::path> inputs{ds.root / "dataset.json", ds.root / "truth.json"};
    for (const formats::ViewInfo& v : ds.views) inputs.push_back(v.image);
    // calibrate's own paths (and its refusals: -o a folder, or in one that does not exist).
    const calib::CalibrateOutputs out = calib::calibrate_outputs(a.o, ds);
    cli::refuse_overwriting_inputs(out.json, inputs, a.output.empty() ? "the default output" : "-o");
    if (a.o.overlays)
      for (const formats::ViewInfo& v : ds.views)
        cli::refuse_overwriting_inputs(out.overlays / (v.name + ".png"), inputs,
                                  a.overlay_dir.empty() ? "overlay" : "--overlay");
  }
  const calib::CalibrationReport r = calib::calibrate(a.dataset, a.o);
  // -q hides the summary, never a warning.
  if (!a.o.quiet) std::printf("%s\n", r.summary(false).c_str());
  for (const std::string& w : r.warnings) std::fprintf(stderr, "lfsim calibrate: warning: %s\n", w.c_str());
  if (r.failure.empty()) return 0;
  std::fprintf(stderr, "lfsim calibrate: calibration failed: %s\n", r.failure.c_str());
  return 1;
}

struct VerifyArgs {
  std::string dataset;
  std::vector<std::string> calibrations;
  std::string thresholds_file;
  std::vector<std::string> thresholds;
  std::string output;
  bool quiet = false;
  // Another program's output (docs/calibration.md "Verifying another tracker").
  std::string poses, format, detections, align = "se3", rpe_unit = "frames", pixel_convention, corner_order;
  double time_tolerance_s = 0.01, time_offset_s = 0, rpe_delta = 1;
};

cli::ExternalArgs external_args(const VerifyArgs& a) {
  cli::ExternalArgs e;
  auto opt = [](const std::string& v) { return v.empty() ? std::nullopt : std::optional<std::string>(v); };
  if (!a.poses.empty()) e.poses = a.poses;
  if (!a.detections.empty()) e.detections = a.detections;
  e.format = opt(a.format);
  e.pixel_convention = opt(a.pixel_convention);
  e.corner_order = opt(a.corner_order);
  e.align = a.align;
  e.rpe_unit = a.rpe_unit;
  e.time_tolerance_s = a.time_tolerance_s;
  e.time_offset_s = a.time_offset_s;
  e.rpe_delta = a.rpe_delta;
  return e;
}

int run_verify(const VerifyArgs& a) {
  calib::VerifyOptions o;
  o.thresholds = cli::thresholds_from_args(a.thresholds_file, a.thresholds);
  const cli::ExternalArgs external = external_args(a);
  o.external = cli::external_inputs(external, cli::OptionSpelling::kCommandLine);
  for (const std::string& c : a.calibrations) o.calibrations.push_back(c);
  o.output_dir = a.output;
  o.quiet = a.quiet;
  cli::refuse_verify_overwriting_inputs(a.dataset, o.calibrations, external, a.output, "-o");
  const calib::VerifyResult r = calib::verify(a.dataset, o);
  if (!a.quiet) std::printf("%s", r.table.c_str());
  return r.passed ? 0 : 1;
}

// The demo's light field inside a scene: the slab on a rectangle carrying the
// lightfield emitter, in the focal plane across the novel camera's view, and
// that camera (the dataset's model, distortion included) as the scene's
// sensor, sampling pixel centres. Rendered as any scene (auto), it gives the
// novel view again: its PSNR against the exact render and the novel view's.
std::string demo_emitter(const fs::path& slab, const lightfield::LightField& lf, const CameraModel& camera,
                         const Rigid3& T_world_novel, const lightfield::Rgb8Image& exact,
                         const lightfield::Rgb8Image& quadrilinear, const fs::path& out_dir, int spp, int threads) {
  const formats::SlabPlanes& p = lf.planes();
  const Vec3 o = T_world_novel.translation(), forward = T_world_novel.linear().col(2);
  const Vec3 centre = o + forward * ((p.focal_depth - (o - p.origin).dot(p.normal)) / forward.dot(p.normal));
  const double half = p.focal_depth * std::max(camera.width / camera.fx, camera.height / camera.fy);  // twice the view
  const Vec3 z = -p.normal, x = p.s_axis * half, y = z.cross(p.s_axis) * half;
  auto row = [](double a, double b, double c, double d) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "%.17g %.17g %.17g %.17g  ", a, b, c, d);
    return std::string(buf);
  };
  const Mat4 T = T_world_novel.matrix();
  std::string sensor_m, rect_m;
  for (int r = 0; r < 4; ++r) sensor_m += row(T(r, 0), T(r, 1), T(r, 2), T(r, 3));
  for (int r = 0; r < 3; ++r) rect_m += row(x[r], y[r], z[r], centre[r]);
  rect_m += row(0, 0, 0, 1);
  char cam[512];
  std::snprintf(cam, sizeof cam,
                "<float name=\"fx\" value=\"%.17g\"/><float name=\"fy\" value=\"%.17g\"/><float name=\"cx\" value=\"%.17g\"/>"
                "<float name=\"cy\" value=\"%.17g\"/><float name=\"k1\" value=\"%.17g\"/><float name=\"k2\" value=\"%.17g\"/>"
                "<float name=\"p1\" value=\"%.17g\"/><float name=\"p2\" value=\"%.17g\"/><float name=\"k3\" value=\"%.17g\"/>",
                camera.fx, camera.fy, camera.cx, camera.cy, camera.dist[0], camera.dist[1], camera.dist[2], camera.dist[3],
                camera.dist[4]);
  const fs::path scene_file = out_dir / "emitter-scene.xml";
  {
    std::ofstream f(scene_file);
    f << "<scene version=\"3.0.0\">\n  <!-- the light field of the demo's grid on a rectangle, seen by the novel camera -->\n"
      << "  <sensor type=\"opencv\">" << cam << "\n    <transform name=\"to_world\"><matrix value=\"" << sensor_m
      << "\"/></transform>\n    <sampler type=\"independent\"><integer name=\"sample_count\" value=\"" << spp
      << "\"/></sampler>\n    <film type=\"hdrfilm\"><integer name=\"width\" value=\"" << camera.width
      << "\"/><integer name=\"height\" value=\"" << camera.height
      << "\"/><rfilter type=\"gaussian\"><float name=\"stddev\" value=\"0.01\"/></rfilter></film>\n  </sensor>\n"
      << "  <shape type=\"rectangle\">\n    <transform name=\"to_world\"><matrix value=\"" << rect_m << "\"/></transform>\n"
      << "    <bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"0\"/></bsdf>\n"
      << "    <emitter type=\"lightfield\"><string name=\"filename\" value=\"" << fs::absolute(slab).string()
      << "\"/></emitter>\n  </shape>\n</scene>\n";
  }
  std::fprintf(stderr, "lfsim demo: rendering the light field inside a scene (the lightfield emitter)\n");
  render::RenderOptions ro;
  ro.threads = threads;
  ro.quiet = true;
  const auto scene = render::load_scene(scene_file.string());
  const render::RenderResult r = render::render(*scene, ro);
  const fs::path png = out_dir / "novel-view-emitter.png";
  render::write_image(png, r.image);
  const lightfield::Rgb8Image img = lightfield::read_srgb8(png, "srgb");
  char buf[640];
  std::snprintf(buf, sizeof buf,
                "light field in a scene (%s, the lightfield emitter on a rectangle): %s at %d spp in %.2f s, PSNR %.2f dB "
                "against the exact render, %.2f dB against the quadrilinear novel view (%s)\n",
                scene_file.string().c_str(), r.integrator.c_str(), spp, r.seconds, lightfield::psnr(img, exact),
                lightfield::psnr(img, quadrilinear), png.string().c_str());
  return buf;
}

// The demo's light-field step (docs/lightfield.md "Evaluation"): the grid's
// light field built from its calibration (the gate is the verification just
// run), one novel view between the grid views (the centre camera moved by
// half a spacing in x and y) rendered from it, and the exact image of that
// pose simulated as a one-view rig with the grid's scene and render settings.
std::string demo_light_field(const sim::Rig& grid_rig, const fs::path& dataset, const fs::path& out_dir,
                             const calib::VerifyResult& verification, int threads) {
  using Clock = std::chrono::steady_clock;
  auto since = [](Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); };
  std::string text = "\n== light field of " + grid_rig.name + " ==\n";
  if (!verification.passed)
    return text + "not built: the gate refused the calibration (its verification failed, see above)\n";
  std::fprintf(stderr, "lfsim demo: building the light field of %s\n", grid_rig.name.c_str());
  lightfield::Capture cap = lightfield::capture_from_dataset(dataset, lightfield::PoseSource::kCalibration);
  cap.gate = Json{{"type", "verification"}, {"passed", true}, {"failures", Json::array()}};
  lightfield::BuildOptions bo;
  bo.threads = threads;
  bo.quiet = true;
  const fs::path slab = out_dir / (grid_rig.name + ".slab");
  const lightfield::BuildReport br = lightfield::build_slab(cap, slab, bo);
  const lightfield::LightField lf = lightfield::LightField::open(slab);

  // The novel pose: the centre view moved by half a grid spacing along its x and y.
  const std::optional<formats::Truth> truth_file = formats::read_truth(dataset);
  LFSIM_CHECK(truth_file && truth_file->capture && truth_file->capture->grid);  // a simulated grid
  const formats::Truth& truth = *truth_file;
  const formats::TruthGrid grid = *truth.capture->grid;
  const auto centre = std::find_if(truth.views.begin(), truth.views.end(), [&](const formats::TruthView& v) {
    return v.grid == std::array<int, 2>{grid.rows / 2, grid.columns / 2};
  });
  LFSIM_CHECK(centre != truth.views.end());
  Rigid3 T_world_novel = centre->T_world_cam;
  T_world_novel.translation() += T_world_novel.linear() * Vec3(0.5 * grid.spacing_x, 0.5 * grid.spacing_y, 0);
  const CameraModel camera = formats::read_dataset(dataset).camera.value_or(truth.camera);

  std::fprintf(stderr, "lfsim demo: rendering the exact image of the novel view\n");
  sim::Rig one = grid_rig;
  one.views = {sim::View{"novel", T_world_novel}};
  one.grid.reset();
  one.path_type = "poses";
  one.aov = false;
  one.exports.clear();
  one.render.seed += 1;  // noise independent of the grid's views
  one.fingerprint += ":novel-view";
  sim::SimulateOptions so;
  so.output = out_dir / (grid_rig.name + "-novel-view");
  so.threads = threads;
  so.quiet = true;
  Clock::time_point t0 = Clock::now();
  const sim::SimulateReport exact_run = sim::simulate(one, so);
  const double t_exact = since(t0);
  const formats::Dataset exact_ds = formats::read_dataset(so.output);
  const lightfield::Rgb8Image exact = lightfield::read_srgb8(exact_ds.views.at(0).image, exact_ds.images.encoding);
  lightfield::write_rgb8_png(out_dir / "novel-view-exact.png", exact);
  // The render noise floor: the same pose rendered again with another seed.
  // Every PSNR below is measured against a render that is itself this noisy.
  sim::Rig again = one;
  again.render.seed += 1;
  again.fingerprint += ":second-seed";
  so.output = out_dir / (grid_rig.name + "-novel-view-second-seed");
  sim::simulate(again, so);
  const formats::Dataset again_ds = formats::read_dataset(so.output);
  const double floor_db =
      lightfield::psnr(lightfield::read_srgb8(again_ds.views.at(0).image, again_ds.images.encoding), exact);

  char buf[512];
  std::snprintf(buf, sizeof buf, "slab %s: %zu views from the calibration (gate: verification passed), built in %.2f s, focal depth %.3f m\n",
                slab.string().c_str(), br.header.views.size(), br.seconds, lf.planes().focal_depth);
  text += buf;
  char secs[32];
  std::snprintf(secs, sizeof secs, "%.1f s", t_exact);
  const std::string exact_time = exact_run.views_rendered > 0 ? std::string(secs) : "reused from " + so.output.string();
  std::snprintf(buf, sizeof buf, "novel view: the centre camera moved by (%.3f, %.3f) m; exact render %s (%s)\n",
                0.5 * grid.spacing_x, 0.5 * grid.spacing_y, exact_time.c_str(),
                (out_dir / "novel-view-exact.png").string().c_str());
  text += buf;
  std::snprintf(buf, sizeof buf,
                "render noise floor: the exact render and a second one with another seed differ by %.2f dB "
                "(%s: the PSNRs below are capped near it)\n",
                floor_db, one.render.spp > 0 ? (std::to_string(one.render.spp) + " spp").c_str() : "the scene's spp");
  text += buf;
  lightfield::Rgb8Image quadrilinear;
  for (const lightfield::Method m : {lightfield::Method::kDepth, lightfield::Method::kQuadrilinear, lightfield::Method::kNearest}) {
    lightfield::RenderOptions ro;
    ro.method = m;
    ro.threads = threads;
    t0 = Clock::now();
    const lightfield::NovelView v = lightfield::render_view(lf, camera, T_world_novel, ro);
    const double t_render = since(t0);
    const lightfield::Rgb8Image img = lightfield::to_srgb8(v);
    const std::string name = lightfield::method_name(m);
    lightfield::write_rgb8_png(out_dir / ("novel-view-" + name + ".png"), img);
    lightfield::write_rgb8_png(out_dir / ("novel-view-" + name + "-error.png"), lightfield::error_image(img, exact));
    std::snprintf(buf, sizeof buf, "  %-13s PSNR %.2f dB, SSIM %.4f against the exact render, rendered in %.1f ms (%s)\n",
                  name.c_str(), lightfield::psnr(img, exact), lightfield::ssim(img, exact), 1e3 * t_render,
                  (out_dir / ("novel-view-" + name + ".png")).string().c_str());
    text += buf;
    if (m == lightfield::Method::kQuadrilinear) quadrilinear = img;
  }
  return text + demo_emitter(slab, lf, camera, T_world_novel, exact, quadrilinear, out_dir,
                             one.render.spp > 0 ? one.render.spp : 16, threads);
}

// The mirror array's light field: every facet a virtual view of the one photo.
std::string demo_mirror_light_field(const sim::Rig& rig, const fs::path& dataset, const fs::path& out_dir,
                                    const calib::VerifyResult& verification, int threads) {
  std::string text = "\n== light field of " + rig.name + " ==\n";
  if (!verification.passed)
    return text + "not built: the gate refused the calibration (its verification failed, see above)\n";
  lightfield::Capture cap = lightfield::capture_from_dataset(dataset, lightfield::PoseSource::kCalibration);
  cap.gate = Json{{"type", "verification"}, {"passed", true}, {"failures", Json::array()}};
  lightfield::BuildOptions bo;
  bo.threads = threads;
  bo.quiet = true;
  const fs::path slab = out_dir / (rig.name + ".slab");
  const lightfield::BuildReport br = lightfield::build_slab(cap, slab, bo);
  const formats::SlabHeader& h = br.header;
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "slab %s: %zu virtual views (one per facet, flipped and masked)%s from the calibration, built in "
                "%.2f s, focal depth %.3f m (lfsim lightfield info %s)\n",
                slab.string().c_str(), h.views.size(),
                h.grid ? (" on a " + std::to_string(h.grid->rows) + "x" + std::to_string(h.grid->columns) + " grid").c_str() : "",
                br.seconds, h.planes.focal_depth, slab.string().c_str());
  return text + buf;
}

// One row of the demo's report: what it measured on one capture.
std::vector<Json> demo_report_row(const std::string& rig, const std::string& integrator, int spp,
                                  const formats::Truth& truth, double t_sim, double t_cal,
                                  const calib::CalibrationReport& cr, const calib::VerifyResult& vr) {
  const Json& v = vr.verification;
  auto at = [&v](const char* a, const char* b, const char* c) -> Json {
    const Json* p = &v;
    for (const char* k : {a, b, c}) {
      if (!k) break;
      if (!p->is_object() || !p->contains(k)) return nullptr;
      p = &(*p)[k];
    }
    return p->is_number() ? *p : Json(nullptr);
  };
  const double views = static_cast<double>(std::max<std::size_t>(truth.views.size(), 1));
  return {rig, integrator, spp, static_cast<int>(truth.views.size()), t_sim / views, t_cal,
          cr.times.detection, at("detection", "corner_error_px", "refined_median"),
          at("poses", "rotation_deg", "median"), at("poses", "translation_mm", "median"),
          at("reprojection_rms_px", nullptr, nullptr), vr.passed};
}

// The demo's report: its own figures only (no extra sweep).
fs::path write_demo_report(const std::string& out_dir, std::vector<std::vector<Json>> rows, int threads) {
  report::Sweep s = report::sweep_from_rows(
      "demo", "The demo's captures: simulation, calibration and verification",
      "What lfsim demo measured on its own run: each capture simulated, calibrated and verified against its truth.",
      {{"rig", "rig", ""},
       {"integrator", "integrator", ""},
       {"spp", "samples per pixel", ""},
       {"views", "views", ""},
       {"simulate_s_per_view", "simulation per view", "s"},
       {"calibrate_s", "calibration", "s"},
       {"detection_s", "of which detection", "s"},
       {"corner_median_px", "refined corner error median", "px"},
       {"rotation_median_deg", "rotation median", "deg"},
       {"translation_median_mm", "translation median", "mm"},
       {"reprojection_rms_px", "reprojection RMS", "px"},
       {"passed", "verification passed", ""}},
      std::move(rows));
  s.plots.push_back({"demo-translation", "Translation median against simulation time per view", "simulate_s_per_view",
                     "translation_median_mm", "rig", false, false, false, "", ""});
  s.notes.push_back("For the full sweeps (rendering, calibration, detection, light field, stability), run lfsim report.");
  report::ReportOptions ro;
  ro.out = fs::path(out_dir) / "report";
  ro.threads = threads;
  ro.quiet = true;
  report::Machine m = report::describe_machine();
  if (threads > 0) m.cores = std::min(m.cores, threads);
  return report::write_report({s}, m, ro);
}

struct ReportArgs {
  report::ReportOptions o;
  std::string out = "lfsim-report";
  std::string rig;
};

int run_report_command(ReportArgs& a) {
  a.o.out = a.out;
  if (!a.rig.empty()) a.o.rig = a.rig;
  const fs::path html = report::run_report(a.o);
  std::printf("%s\n", fs::absolute(html).string().c_str());
  return 0;
}

// The demo: a small planar-grid capture of the tag room (direct lighting,
// 4 spp: enough for the tags) and one mirror-array image (direct lighting
// through the facets' specular chains, 16 spp).
int run_demo(const std::string& out_dir, int spp, int threads) {
  fs::create_directories(out_dir);
  using Clock = std::chrono::steady_clock;
  auto since = [](Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); };
  std::string tables;
  bool all_passed = true;
  std::vector<std::vector<Json>> report_rows;  // the demo's own figures, for its report
  struct Step {
    const char* rig;
    int spp;
    const char* integrator;
  };
  const Step steps[] = {{"tagroom-grid", spp > 0 ? spp : 4, "direct"}, {"tagroom-mirrors", spp > 0 ? spp : 16, "direct"}};
  for (const Step& st : steps) {
    std::fprintf(stderr, "lfsim demo: simulating %s\n", st.rig);
    sim::Rig rig = sim::load_rig(st.rig);
    sim::apply_overrides(rig, st.spp, st.integrator);
    sim::SimulateOptions o;
    o.output = fs::path(out_dir) / st.rig;
    o.threads = threads;
    o.exports = {"colmap", "tum"};
    Clock::time_point t0 = Clock::now();
    sim::simulate(rig, o);
    const double t_sim = since(t0);
    const formats::Truth truth = formats::read_truth(o.output).value();
    int full = 0;
    for (const formats::TruthObservation& ob : truth.observations)
      full += ob.visible == std::array<bool, 4>{true, true, true, true};
    std::printf("dataset %s: %zu views, %zu tag observations (%d with all corners visible): %s\n", st.rig,
                truth.views.size(), truth.observations.size(), full, fs::absolute(o.output).string().c_str());

    std::fprintf(stderr, "lfsim demo: calibrating %s\n", st.rig);
    calib::CalibrateOptions co;
    co.bundle.threads = threads > 0 ? threads : 2;
    co.detector.threads = threads;
    co.quiet = true;
    t0 = Clock::now();
    const calib::CalibrationReport cr = calib::calibrate(o.output, co);
    const double t_cal = since(t0);
    t0 = Clock::now();
    calib::VerifyOptions vo;
    vo.quiet = true;
    const calib::VerifyResult vr = calib::verify(o.output, vo);
    const double t_ver = since(t0);
    all_passed = all_passed && vr.passed;
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "\n== %s ==\ntime: simulate %.1f s, calibrate %.1f s (detection %.2f, PnP %.3f, bundle adjustment "
                  "%.3f, facets %.3f), verify %.2f s\n",
                  st.rig, t_sim, t_cal, cr.times.detection, cr.times.pnp, cr.times.bundle, cr.times.facets, t_ver);
    tables += buf + vr.table + "report: " + (o.output / "verification.md").string() + "\n";
    report_rows.push_back(demo_report_row(st.rig, st.integrator, st.spp, truth, t_sim, t_cal, cr, vr));
    if (rig.grid) tables += demo_light_field(rig, o.output, out_dir, vr, threads);
    if (rig.mirrors) tables += demo_mirror_light_field(rig, o.output, out_dir, vr, threads);
  }
  std::printf("%s", tables.c_str());
  // The demo's job is to run the loop and show the verification; a FAILED
  // table above says which threshold a capture missed and by how much.
  std::printf("\ndemo finished: verification %s\n", all_passed ? "passed for every capture" : "FAILED for at least one capture (see above)");
  std::printf("report: %s\n", fs::absolute(write_demo_report(out_dir, std::move(report_rows), threads)).string().c_str());
  return 0;
}

// `lfsim calibrate` options into `ca`.
CLI::App* add_calibrate_command(CLI::App& app, CalibrateArgs& ca) {
  auto* cal_cmd = app.add_subcommand("calibrate", "Recover camera poses, intrinsics and mirror facets from a dataset's images");
  cal_cmd->add_option("dataset", ca.dataset, "dataset folder (dataset.json + images; truth.json is never read)")->required();
  cal_cmd->add_option("-o,--output", ca.output, "calibration.json to write (default: DATASET/calibration.json); its folder must exist. The overlays stay in DATASET/overlay (--overlay)");
  cal_cmd->add_option("--family", ca.o.detector.family, "tag family to detect (default: the marker map's default family)");
  cal_cmd->add_option("--decimate", ca.o.detector.decimate, "AprilTag quad_decimate")->capture_default_str();
  cal_cmd->add_option("--sigma", ca.o.detector.sigma, "AprilTag quad_sigma (px)")->capture_default_str();
  cal_cmd->add_option("--max-hamming", ca.o.detector.max_hamming, "largest number of corrected bits")->capture_default_str();
  cal_cmd->add_option("-t,--threads", ca.o.detector.threads, "worker threads (0 = all cores)")->check(CLI::Range(0, 1024));
  cal_cmd->add_option("--encoding", ca.o.encoding,
                      "images' tone curve: srgb, linear or auto (estimated from the tags); default: dataset.json images.encoding");
  cal_cmd->add_flag("--no-refine", ca.no_refine, "keep the AprilTag library's corners (no edge refinement)");
  cal_cmd->add_flag("--intrinsics", ca.o.estimate_intrinsics, "estimate intrinsics even when dataset.json has a camera");
  cal_cmd->add_flag("--k3", ca.o.estimate_k3, "with intrinsics: also estimate k3");
  cal_cmd->add_option("--loss", ca.o.bundle.loss, "robust loss: none, huber, cauchy")->capture_default_str();
  cal_cmd->add_option("--loss-scale", ca.o.bundle.loss_scale_px, "robust loss scale (px)")->capture_default_str();
  cal_cmd->add_flag("--autodiff", ca.autodiff, "automatic instead of analytic derivatives");
  cal_cmd->add_flag("--no-overlays", ca.no_overlays, "do not write overlay/<view>.png");
  cal_cmd->add_option("--overlay", ca.overlay_dir,
                      "folder of the overlay images (default: DATASET/overlay, also with -o; created, its parent must exist)");
  cal_cmd->add_option("--residual-gain", ca.o.overlay_residual_gain, "overlay residual magnification")->capture_default_str();
  cal_cmd->add_flag("-q,--quiet", ca.o.quiet, "no progress or summary (warnings are still printed)");
  return cal_cmd;
}

// `lfsim verify` options into `va`.
CLI::App* add_verify_command(CLI::App& app, VerifyArgs& va) {
  auto* ver_cmd = app.add_subcommand("verify", "Check calibration.json against truth.json; exit 1 when a threshold is exceeded");
  ver_cmd->add_option("dataset", va.dataset, "dataset folder with truth.json")->required();
  ver_cmd->add_option("--calibration", va.calibrations,
                      "calibration file(s); several (e.g. of re-noised copies) are pooled for the uncertainty check")->take_all();
  ver_cmd->add_option("--thresholds", va.thresholds_file, "JSON file {\"key\": limit, ...}");
  ver_cmd->add_option("--threshold", va.thresholds, "key=limit (repeatable), keys: " + [] {
    std::string k;
    for (const auto& s : calib::Thresholds::keys()) k += (k.empty() ? "" : ", ") + s;
    return k;
  }());
  ver_cmd->add_option("-o,--output", va.output, "folder for verification.json, verification.md and plots (default: DATASET)");
  ver_cmd->add_option("--poses", va.poses,
                      "another program's poses instead of calibration.json: TUM trajectory, EuRoC/ASL data.csv "
                      "(matched by timestamp), COLMAP images.txt (by image name) or a calibration.json");
  ver_cmd->add_option("--format", va.format, "format of --poses: tum, euroc, colmap or lfsim (default: from its name and content)");
  ver_cmd->add_option("--time-tolerance", va.time_tolerance_s, "largest |pose time - view time| that matches (s)")
      ->capture_default_str();
  ver_cmd->add_option("--time-offset", va.time_offset_s, "added to the pose file's timestamps before matching (s)")
      ->capture_default_str();
  ver_cmd->add_option("--align", va.align, "alignment of --poses before the errors (Umeyama): se3, sim3 or none")
      ->capture_default_str();
  ver_cmd->add_option("--rpe-delta", va.rpe_delta, "relative pose error over this many frames or metres")->capture_default_str();
  ver_cmd->add_option("--rpe-unit", va.rpe_unit, "unit of --rpe-delta: frames or m")->capture_default_str();
  ver_cmd->add_option("--detections", va.detections,
                      "another detector's corners (JSON lfsim-detections or CSV view,tag,x0,y0,...,x3,y3)");
  ver_cmd->add_option("--pixel-convention", va.pixel_convention,
                      "pixel centres of --detections: opencv (pixel (i,j) at x=j, y=i; the default) or plus-half (x=j+0.5)");
  ver_cmd->add_option("--corner-order", va.corner_order,
                      "corner order of --detections: lfsim (AprilTag's p[k], the default) or aruco (OpenCV's detectMarkers)");
  ver_cmd->add_flag("-q,--quiet", va.quiet, "no table");
  return ver_cmd;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"lfsim: light-field acquisition simulator with calibration verification"};
  app.require_subcommand(1);
  app.set_version_flag("--version", "lfsim " LFSIM_VERSION);

  RenderArgs ra;
  bool list = false;
  auto* render_cmd = app.add_subcommand("render", "Render a scene file (Mitsuba 3 XML subset) or a built-in scene");
  std::string scene_names;
  for (const auto& name : scenes::builtin_scene_names()) scene_names += (scene_names.empty() ? "" : ", ") + name;
  render_cmd->add_option("scene", ra.scene, "scene file, or a built-in scene name (" + scene_names + ")");
  render_cmd->add_option("-o,--output", ra.output, "output image: .exr (linear float) or .png (sRGB 8-bit)");
  render_cmd->add_option("-D,--define", ra.defines, "give the scene's $name a value, with or without a <default>, e.g. -D spp=256")
      ->take_all()
      ->allow_extra_args(false);
  render_cmd->add_option("--integrator", ra.integrator, "override the scene's integrator (auto, path, direct, aov)");
  render_cmd->add_option("--spp", ra.spp, "override the samples per pixel")->check(CLI::Range(1, 1 << 16));
  render_cmd->add_option("--seed", ra.seed, "override the sampler's seed: renders with different seeds are independent")
      ->check(CLI::Range(0LL, (1LL << 62)));
  render_cmd->add_option("-t,--threads", ra.threads, "worker threads (0 = all cores)")->check(CLI::Range(0, 1024));
  render_cmd->add_flag("-q,--quiet", ra.quiet, "no progress or summary");
  render_cmd->add_flag("--list-plugins", list, "list the scene plugins with their parameters");

  SimulateArgs sa;
  auto* sim_cmd = app.add_subcommand("simulate", "Simulate a capture: render a rig's views into a dataset with exact ground truth");
  sim_cmd->add_option("rig", sa.rig, "rig file (YAML, docs/rigs.md), or a built-in rig name (--list-rigs)");
  sim_cmd->add_option("-o,--output", sa.output, "dataset folder (new, or a partial run of the same command to resume)");
  sim_cmd->add_option("--shard", sa.shard, "render shard K of N (views i with i % N == K-1); join with lfsim merge")
      ->capture_default_str();
  sim_cmd->add_option("--export", sa.exports, "also export: colmap, tum, hci, euroc, kalibr (repeatable)")->take_all();
  sim_cmd->add_option("-t,--threads", sa.threads, "worker threads (0 = all cores)")->check(CLI::Range(0, 1024));
  sim_cmd->add_flag("-q,--quiet", sa.quiet, "no progress or summary");
  sim_cmd->add_flag("--list-rigs", sa.list, "list the built-in rigs");
  sim_cmd->add_option("--spp", sa.spp, "override the rig's samples per pixel")->check(CLI::Range(1, 1 << 16));
  sim_cmd->add_option("--integrator", sa.integrator, "override the rig's integrator (auto, path, direct)");
  sim_cmd->add_option("-D,--define", sa.parameters, "set a rig parameter (its `parameters:`), e.g. -D side=3")
      ->take_all()
      ->allow_extra_args(false);

  std::vector<std::string> merge_in;
  std::string merge_out;
  bool merge_quiet = false;
  auto* merge_cmd = app.add_subcommand("merge", "Join the shard folders of one simulate run into one dataset");
  merge_cmd->add_option("shards", merge_in, "shard folders (all N of one run)")->required();
  merge_cmd->add_option("-o,--output", merge_out, "dataset folder to write")->required();
  merge_cmd->add_flag("-q,--quiet", merge_quiet, "no summary");

  std::string demo_dir = "lfsim-demo";
  int demo_spp = 0, demo_threads = 0;
  auto* demo_cmd = app.add_subcommand("demo", "Run the demo pipeline on the built-in tag room: simulate a grid capture and a mirror-array image, calibrate, verify, build the grid's light field and render a novel view");
  demo_cmd->add_option("-o,--output", demo_dir, "output folder")->capture_default_str();
  demo_cmd->add_option("--spp", demo_spp, "samples per pixel (default: 4 for the grid, 16 for the mirrors)")->check(CLI::Range(1, 1 << 16));
  demo_cmd->add_option("-t,--threads", demo_threads, "worker threads (0 = all cores)")->check(CLI::Range(0, 1024));

  auto* bench_cmd = app.add_subcommand("bench", "Benchmarks: `bench integrators` (the integrator study), `bench lightfield` (the light-field studies)");
  bench_cmd->require_subcommand(1);
  BenchIntegratorsArgs bi;
  auto* bench_int = bench_cmd->add_subcommand(
      "integrators", "Render every scene with every integrator at several sample counts against a reference: "
                     "time, relMSE, efficiency, and whether auto picks the most efficient");
  bench_int->add_option("--scenes", bi.o.scenes, "scene files or built-in names (default: every built-in scene that needs no input)")
      ->delimiter(',');
  bench_int->add_option("--integrators", bi.o.integrators, "integrators to compare")->delimiter(',')->capture_default_str();
  bench_int->add_option("--spp", bi.o.spp, "sample counts")->delimiter(',')->capture_default_str();
  bench_int->add_option("--reference-spp", bi.o.reference_spp, "samples per pixel of the reference (path)")
      ->capture_default_str();
  bench_int->add_option("--repeat", bi.o.repeats, "timing repetitions per cell (median)")->capture_default_str();
  bench_int->add_option("--scale", bi.o.scale, "image resolution scale")->capture_default_str();
  bench_int->add_option("-t,--threads", bi.o.threads, "worker threads (0 = all cores)")->check(CLI::Range(0, 1024));
  bench_int->add_option("-o,--output", bi.output, "output folder (integrators.md, integrators.json, images/)")
      ->capture_default_str();
  bench_int->add_flag("-q,--quiet", bi.quiet, "no progress or table");
  cli::BenchLightfieldArgs bl;
  CLI::App* bench_lf = cli::add_bench_lightfield_command(*bench_cmd, bl);

  ReportArgs rpa;
  auto* report_cmd = app.add_subcommand(
      "report", "Speed against error: run the sweeps (rendering, calibration, detection, light field, stability) and "
                "write one self-contained report.html and report.json");
  report_cmd->add_option("-o,--output", rpa.out, "output folder (report.html, report.json, work/)")->capture_default_str();
  report_cmd->add_flag("--quick", rpa.o.quick, "small sweeps: a few minutes on 2 cores (the full report: up to an hour)");
  report_cmd->add_option("--rig", rpa.rig, "a rig file or built-in rig for the calibration sweep instead of the built-in set");
  report_cmd->add_option("--only", rpa.o.only, "sweeps to run: rendering, calibration, detection, lightfield, stability");
  report_cmd->add_option("-t,--threads", rpa.o.threads, "worker threads (0 = all cores)")->check(CLI::Range(0, 1024));
  report_cmd->add_option("--seed", rpa.o.seed, "random seed of every simulation")->capture_default_str();
  report_cmd->add_flag("-q,--quiet", rpa.o.quiet, "no progress on stderr");

  CalibrateArgs ca;
  CLI::App* cal_cmd = add_calibrate_command(app, ca);
  VerifyArgs va;
  CLI::App* ver_cmd = add_verify_command(app, va);

  const cli::LightfieldCommands lf_cmds = cli::add_lightfield_commands(app);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 2;
  }
  try {
    if (*render_cmd) {
      if (list) {
        list_plugins();
        return 0;
      }
      if (ra.scene.empty()) throw InputError("lfsim render: missing SCENE (a file or a built-in name)");
      if (ra.output.empty()) throw InputError("lfsim render: missing -o IMAGE (.exr or .png)");
      return run_render(ra);
    }
    if (*sim_cmd) {
      if (sa.list) {
        list_rigs();
        return 0;
      }
      if (sa.rig.empty()) throw InputError("lfsim simulate: missing RIG (a rig file or a built-in rig name; --list-rigs)");
      if (sa.output.empty()) throw InputError("lfsim simulate: missing -o DATASET");
      return run_simulate(sa);
    }
    if (*merge_cmd) {
      std::vector<fs::path> shards(merge_in.begin(), merge_in.end());
      sim::merge(shards, merge_out, merge_quiet);
      return 0;
    }
    if (*cal_cmd) return run_calibrate(ca);
    if (*ver_cmd) return run_verify(va);
    if (*demo_cmd) return run_demo(demo_dir, demo_spp, demo_threads);
    if (*report_cmd) return run_report_command(rpa);
    if (*bench_int) return run_bench_integrators(bi);
    if (*bench_lf) return cli::run_bench_lightfield(bl);
    if (*lf_cmds.lightfield) return cli::run_lightfield(lf_cmds);
  } catch (const InputError& e) {
    std::fprintf(stderr, "lfsim: error: %s\n", e.what());
    return 2;
  } catch (const InternalError& e) {
    std::fprintf(stderr, "lfsim: internal error (please report): %s\n", e.what());
    return 3;
  } catch (const std::bad_alloc&) {
    // Inputs are bounded before allocation (docs/design.md, Limits); what is
    // left is a machine with less memory than the input needs.
    std::fprintf(stderr, "lfsim: error: out of memory: the input needs more memory than this machine could give "
                         "(docs/design.md, Limits, lists the sizes lfsim accepts); try a smaller image, film or mesh\n");
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "lfsim: error: %s\n", e.what());
    return 2;
  }
  return 0;
}
