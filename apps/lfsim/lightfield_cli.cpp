// `lfsim lightfield build|render|info` (docs/lightfield.md).
#include "lightfield_cli.h"

#include "lightfield_gate.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <optional>

#include <unistd.h>

#include "lfsim/core/error.h"
#include "lfsim/formats/dataset.h"
#include "lfsim/formats/slab.h"
#include "lfsim/formats/truth.h"
#include "lfsim/lightfield/build.h"
#include "lfsim/lightfield/capture.h"
#include "lfsim/lightfield/evaluate.h"
#include "lfsim/lightfield/lightfield.h"
#include "lfsim/lightfield/output.h"
#include "lfsim/lightfield/render.h"
#include "lfsim/render/image_io.h"

namespace fs = std::filesystem;

namespace lfsim::cli {

namespace {

struct BuildArgs {
  std::string input, output, poses = "calibration", calibration, images;
  std::string thresholds_file;
  std::vector<std::string> thresholds;
  double focal_depth = 0;
  double max_ray_error_px = 0.5;
  double max_memory_gib = 0;
  bool force = false, quiet = false;
  int threads = 0;
};

struct RenderArgs {
  std::string slab, output, camera, method = "quadrilinear", coverage, depth_out, depth_from = "sweep";
  double focal_depth = 0, aperture = 0;
  std::vector<double> depth_range;
  int k = 4, threads = 0;
  bool quiet = false;
};

struct InfoArgs {
  std::string slab;
  bool json = false;
};

BuildArgs g_build;
RenderArgs g_render;
InfoArgs g_info;

int run_build(const BuildArgs& a) {
  if (a.output.empty()) throw InputError("lfsim lightfield build: missing -o SLAB");
  GateSettings gs;
  gs.calibration = a.calibration;
  gs.thresholds = thresholds_from_args(a.thresholds_file, a.thresholds);
  gs.focal_depth = a.focal_depth;
  gs.max_ray_error_px = a.max_ray_error_px;
  GatedCapture gc = read_and_gate(a.input, a.poses, gs, a.images);
  lightfield::Capture& cap = gc.capture;
  if (!gc.gate.passed) {
    if (!a.force) {
      std::fprintf(stderr, "lfsim lightfield build: the gate refused %s:\n%s", a.input.c_str(), gc.gate.report.c_str());
      std::fprintf(stderr, "nothing was built (--force builds anyway and records it in the slab)\n");
      return 1;
    }
    cap.forced = true;
    // A warning: printed with -q too.
    std::fprintf(stderr, "lfsim lightfield build: warning: the gate failed, building anyway (--force):\n%s",
                 gc.gate.report.c_str());
  } else if (!a.quiet && !gc.gate.report.empty()) {
    std::fprintf(stderr, "%s", gc.gate.report.c_str());
  }
  lightfield::BuildOptions bo;
  if (a.focal_depth > 0) bo.focal_depth = a.focal_depth;
  bo.max_memory = a.max_memory_gib > 0 ? static_cast<std::uint64_t>(a.max_memory_gib * double(1ull << 30)) : 0;
  bo.threads = a.threads;
  bo.quiet = a.quiet;
  const lightfield::BuildReport r = lightfield::build_slab(cap, a.output, bo);
  // Notes (views left out, import caveats) are warnings: printed with -q too.
  for (const std::string& n : cap.notes) std::fprintf(stderr, "note: %s\n", n.c_str());
  if (!a.quiet) {
    std::printf("built %s: %zu views, focal depth %.4f m (%s), %.1f MiB, %.2f s\n", a.output.c_str(),
                r.header.views.size(), r.header.planes.focal_depth, r.header.planes.focal_depth_source.c_str(),
                r.bytes / double(1 << 20), r.seconds);
  }
  return 0;
}

int run_render(const RenderArgs& a) {
  if (a.output.empty()) throw InputError("lfsim lightfield render: missing -o IMAGE (or a folder for a list of cameras)");
  if (a.camera.empty()) throw InputError("lfsim lightfield render: missing --camera CAMERA.json");
  const lightfield::Method method = lightfield::parse_method(a.method, "--method");
  if (a.depth_from != "sweep" && a.depth_from != "truth")
    throw InputError("--depth-from " + a.depth_from + ": expected sweep or truth");
  lightfield::RenderOptions o;
  o.method = method;
  if (a.focal_depth > 0) o.focal_depth = a.focal_depth;
  o.aperture = a.aperture;
  o.k = a.k;
  o.threads = a.threads;
  o.depth_from_truth = a.depth_from == "truth";
  if (!a.depth_range.empty()) {
    if (a.depth_range.size() != 2 || !(a.depth_range[0] > 0 && a.depth_range[1] > a.depth_range[0]))
      throw InputError("--depth-range: expected NEAR FAR with 0 < NEAR < FAR (metres)");
    o.depth_range = std::array<double, 2>{a.depth_range[0], a.depth_range[1]};
  }
  const formats::NovelCameras cams = formats::read_novel_cameras(a.camera);
  const fs::path out = a.output;
  std::vector<fs::path> targets;
  if (cams.list) {
    std::error_code ec;
    if (fs::exists(out, ec) && !fs::is_directory(out, ec))
      throw InputError(a.output + ": " + a.camera + " lists several cameras, so -o must be a folder");
    for (const formats::NovelCamera& c : cams.views) targets.push_back(out / (c.name + ".png"));
  } else {
    render::check_image_path(out);
    targets.push_back(out);
  }
  if (!a.depth_out.empty()) render::check_image_path(a.depth_out);
  if (!a.coverage.empty()) render::check_image_path(a.coverage);
  if (cams.list && (!a.depth_out.empty() || !a.coverage.empty()))
    throw InputError("--depth-out and --coverage take one camera; with a list of cameras they are written per view "
                     "only by lfsim lightfield evaluate");
  const lightfield::LightField lf = lightfield::LightField::open(a.slab);
  if (cams.list) fs::create_directories(out);
  for (std::size_t i = 0; i < cams.views.size(); ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    const lightfield::NovelView v = lightfield::render_view(lf, cams.views[i].camera, cams.views[i].T_world_cam, o);
    const double ms = 1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    lightfield::write_novel_view(targets[i], v);
    if (!a.coverage.empty()) lightfield::write_coverage(a.coverage, v);
    if (!a.depth_out.empty()) lightfield::write_depth(a.depth_out, v);
    if (!a.quiet) {
      const double frac = 100.0 * v.uncovered / std::max<std::size_t>(1, std::size_t(v.width) * v.height);
      std::printf("%s: %dx%d, %s, %.1f ms; %llu pixels (%.2f %%) not covered by captured rays%s\n",
                  targets[i].string().c_str(), v.width, v.height, a.method.c_str(), ms,
                  static_cast<unsigned long long>(v.uncovered), frac,
                  v.uncovered > 0 ? (a.coverage.empty() ? " (filled from the nearest data; --coverage FILE marks them)"
                                                        : " (filled from the nearest data, 0 in the coverage mask)")
                                  : "");
    }
  }
  return 0;
}

int run_info(const InfoArgs& a) {
  const lightfield::LightField lf = lightfield::LightField::open(a.slab);
  const Json info = lightfield::slab_info(lf);
  if (a.json)
    std::printf("%s\n", info.dump(2).c_str());
  else
    std::printf("%s", lightfield::slab_info_text(info).c_str());
  return 0;
}


// ---- lfsim lightfield evaluate (docs/lightfield.md "Evaluation") ----------
// Builds from the views not held out and compares renders of the held-out
// views with their images. The calibration is verified against truth.json
// when there is one, and the result recorded, but not enforced: evaluation
// measures what a calibration costs, whether it passes or not.

struct EvaluateArgs {
  std::string dataset, holdout, output, poses, calibration, thresholds_file;
  std::vector<std::string> methods, thresholds;
  double focal_depth = 0;
  int threads = 0;
  bool quiet = false;
};

EvaluateArgs g_evaluate;
CLI::App* g_evaluate_cmd = nullptr;

void add_evaluate_command(CLI::App& lightfield) {
  EvaluateArgs& e = g_evaluate;
  CLI::App* c = g_evaluate_cmd = lightfield.add_subcommand(
      "evaluate", "Hold out views of an lfsim dataset, build from the rest, render the held-out views with each "
                  "method and compare (PSNR, SSIM, error images, report)");
  c->add_option("dataset", e.dataset, "lfsim dataset folder (truth.json and/or calibration.json)")->required();
  c->add_option("--holdout", e.holdout, "views held out: names, indices, ranges a-b, every:N or every:N:K (comma list)")
      ->required();
  c->add_option("--methods", e.methods, "methods to compare (default: all)")->delimiter(',');
  c->add_option("-o,--output", e.output, "output folder (default: DATASET/evaluation)");
  c->add_option("--poses", e.poses,
                "calibration, truth or both (default: both when the dataset has calibration.json and truth.json)");
  c->add_option("--calibration", e.calibration, "calibration file (default: DATASET/calibration.json)");
  c->add_option("--focal-depth", e.focal_depth, "metres from the camera plane (default: the first build's plane sweep)")
      ->check(CLI::PositiveNumber);
  c->add_option("--thresholds", e.thresholds_file, "verification thresholds recorded in the report, as lfsim verify takes them");
  c->add_option("--threshold", e.thresholds, "key=limit (repeatable), as lfsim verify takes it");
  c->add_option("-t,--threads", e.threads, "worker threads (0 = all cores)")->check(CLI::Range(0, 1024));
  c->add_flag("-q,--quiet", e.quiet, "no progress or summary");
}

int run_evaluate(const EvaluateArgs& a) {
  lightfield::EvaluateOptions o;
  o.dataset = a.dataset;
  o.output = a.output.empty() ? fs::path(a.dataset) / "evaluation" : fs::path(a.output);
  o.calibration = a.calibration;
  o.holdout = a.holdout;
  o.threads = a.threads;
  o.quiet = a.quiet;
  if (a.focal_depth > 0) o.focal_depth = a.focal_depth;
  for (const std::string& name : a.methods) o.methods.push_back(lightfield::parse_method(name, "--methods"));
  if (a.poses == "calibration") o.poses = {lightfield::PoseSource::kCalibration};
  else if (a.poses == "truth") o.poses = {lightfield::PoseSource::kTruth};
  else if (a.poses == "both") o.poses = {lightfield::PoseSource::kCalibration, lightfield::PoseSource::kTruth};
  else if (!a.poses.empty()) throw InputError("--poses " + a.poses + ": expected calibration, truth or both");
  // The held-out list first: a bad one is refused before anything runs.
  std::vector<std::string> names;
  for (const formats::ViewInfo& v : formats::read_dataset(a.dataset).views) names.push_back(v.name);
  lightfield::parse_holdout(a.holdout, names);
  const bool calibrated = o.poses.empty() ? fs::exists(a.calibration.empty() ? fs::path(a.dataset) / "calibration.json"
                                                                             : fs::path(a.calibration))
                                          : o.poses.front() == lightfield::PoseSource::kCalibration;
  if (calibrated && formats::read_truth(a.dataset)) {
    GateSettings gs;
    gs.calibration = a.calibration;
    gs.thresholds = thresholds_from_args(a.thresholds_file, a.thresholds);
    lightfield::Capture scratch;
    gate_capture(a.dataset, gs, scratch);
    o.verification = scratch.gate;
  }
  const lightfield::Evaluation ev = lightfield::evaluate(o);
  if (a.quiet) return 0;
  const std::map<lightfield::Method, std::optional<double>> lost(ev.calibration_loss_db.begin(), ev.calibration_loss_db.end());
  for (std::size_t k = 0; k < ev.methods.size(); ++k) {
    std::printf("%-15s", lightfield::method_name(ev.methods[k]));
    for (const lightfield::PoseRun& r : ev.runs) {
      const lightfield::MethodSummary& m = r.summary[k];
      if (!m.available) std::printf("  %s: unavailable", lightfield::pose_source_name(r.poses));
      else if (!m.psnr_mean_db) std::printf("  %s: identical", lightfield::pose_source_name(r.poses));
      else std::printf("  %s: %.2f dB, SSIM %.4f, %.1f ms", lightfield::pose_source_name(r.poses), *m.psnr_mean_db, m.ssim_mean, m.render_ms_mean);
    }
    const auto it = lost.find(ev.methods[k]);
    if (it != lost.end() && it->second) std::printf("  (%.3f dB lost to calibration)", *it->second);
    std::printf("\n");
  }
  if (!ev.verification.is_null())
    std::printf("verification of the calibration (recorded, not enforced): %s\n",
                ev.verification.value("passed", false) ? "passed" : "FAILED");
  std::printf("report: %s\n", (o.output / "evaluation.md").string().c_str());
  return 0;
}
// ---- end of lfsim lightfield evaluate -------------------------------------
}  // namespace

LightfieldCommands add_lightfield_commands(CLI::App& app) {
  LightfieldCommands c;
  c.lightfield = app.add_subcommand("lightfield", "Light slabs: build from a posed capture, render novel views, inspect");
  c.lightfield->require_subcommand(1);

  BuildArgs& b = g_build;
  c.build = c.lightfield->add_subcommand(
      "build", "Build a light slab from an lfsim dataset (gated by verification), a COLMAP text model or an HCI scene");
  c.build->add_option("input", b.input, "lfsim dataset folder, COLMAP model folder (cameras.txt, images.txt) or HCI scene folder")
      ->required();
  c.build->add_option("-o,--output", b.output, "slab file to write")->required();
  c.build->add_option("--poses", b.poses, "lfsim datasets: calibration (gated) or truth (the exact poses)")->capture_default_str();
  c.build->add_option("--calibration", b.calibration, "calibration file (default: INPUT/calibration.json)");
  c.build->add_option("--images", b.images, "COLMAP: the images folder (default: INPUT/images, or the project's images/)");
  c.build->add_option("--focal-depth", b.focal_depth, "metres from the camera plane (default: a plane sweep)")
      ->check(CLI::PositiveNumber);
  c.build->add_option("--max-ray-error-px", b.max_ray_error_px,
                      "without truth: largest ray error a view's pose sigma may cause at the focal plane (px)")
      ->capture_default_str()
      ->check(CLI::PositiveNumber);
  c.build->add_option("--max-memory", b.max_memory_gib, "GiB the build may use (default: half of physical memory)")
      ->check(CLI::PositiveNumber);
  c.build->add_option("--thresholds", b.thresholds_file, "the gate's verification thresholds, as lfsim verify takes them");
  c.build->add_option("--threshold", b.thresholds, "key=limit (repeatable), as lfsim verify takes it");
  c.build->add_flag("--force", b.force, "build even when the gate fails (recorded in the slab)");
  c.build->add_option("-t,--threads", b.threads, "worker threads (0 = all cores)")->check(CLI::Range(0, 1024));
  c.build->add_flag("-q,--quiet", b.quiet, "no progress or summary");

  RenderArgs& r = g_render;
  c.render = c.lightfield->add_subcommand("render", "Render novel views from a light slab");
  c.render->add_option("slab", r.slab, "slab file (lfsim lightfield build)")->required();
  c.render->add_option("-o,--output", r.output, "image (.png or .exr), or a folder for a list of cameras")->required();
  c.render->add_option("--camera", r.camera, "camera file: {camera, T_world_cam} or {views: [...]}")->required();
  c.render->add_option("--method", r.method,
                       "nearest, nearest-kdtree, quadrilinear, blend, depth, refocus")->capture_default_str();
  c.render->add_option("--focal-depth", r.focal_depth, "metres (default: the slab's)")->check(CLI::PositiveNumber);
  c.render->add_option("--aperture", r.aperture, "refocus: aperture radius on the camera plane (m; default: the view spacing)")
      ->check(CLI::NonNegativeNumber);
  c.render->add_option("--k", r.k, "blend and depth: views blended")->capture_default_str()->check(CLI::Range(1, 64));
  c.render->add_option("--depth-from", r.depth_from, "depth: sweep (estimate) or truth (the slab's depth layers)")
      ->capture_default_str();
  c.render->add_option("--depth-range", r.depth_range, "depth: NEAR FAR in metres (default: what the input knew)")
      ->expected(2);
  c.render->add_option("--depth-out", r.depth_out, "depth: write the depth map (.exr)");
  c.render->add_option("--coverage", r.coverage, "write the coverage mask (.png: 255 covered, 0 filled)");
  c.render->add_option("-t,--threads", r.threads, "worker threads (0 = all cores)")->check(CLI::Range(0, 1024));
  c.render->add_flag("-q,--quiet", r.quiet, "no summary");

  InfoArgs& i = g_info;
  c.info = c.lightfield->add_subcommand("info", "Print a light slab's planes, views, coverage, memory and provenance");
  c.info->add_option("slab", i.slab, "slab file")->required();
  c.info->add_flag("--json", i.json, "as JSON");
  add_evaluate_command(*c.lightfield);
  return c;
}

int run_lightfield(const LightfieldCommands& c) {
  if (*c.build) return run_build(g_build);
  if (*c.render) return run_render(g_render);
  if (*c.info) return run_info(g_info);
  if (g_evaluate_cmd && *g_evaluate_cmd) return run_evaluate(g_evaluate);
  return 2;
}

}  // namespace lfsim::cli
