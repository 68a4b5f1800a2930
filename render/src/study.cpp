#include "lfsim/render/study.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "lfsim/core/error.h"
#include "lfsim/render/image_io.h"
#include "lfsim/render/integrators.h"
#include "lfsim/render/renderer.h"
#include "lfsim/render/scene.h"
#include "lfsim/scenes/loader.h"

namespace lfsim::render {

void StudyOptions::Check() const {
  auto bad = [](const std::string& what) { throw InputError("lfsim bench integrators: " + what); };
  if (integrators.empty()) bad("--integrators: expected at least one integrator");
  for (const std::string& i : integrators)
    if (i != "direct" && i != "path") bad("--integrators: '" + i + "' is not a light-transport integrator (direct, path)");
  if (spp.empty()) bad("--spp: expected at least one sample count");
  for (int s : spp)
    if (s < 1 || s > 65536) bad("--spp: sample counts must lie in 1..65536");
  if (reference_spp < 2 || reference_spp > 1 << 20) bad("--reference-spp: expected 2..1048576");
  if (repeats < 1 || repeats > 100) bad("--repeat: expected 1..100");
  if (!(scale > 0 && scale <= 4)) bad("--scale: expected a resolution scale in (0, 4]");
}

namespace {

// The scene's camera at `scale` times its resolution (focal lengths and
// principal point scaled with it, distortion unchanged).
void scale_resolution(Scene& scene, double scale, const std::string& name) {
  const Sensor& s = scene.sensor();
  const CameraModel* cm = s.camera_model();
  if (!cm)
    throw InputError(name + ": its sensor '" + s.plugin + "' has no pinhole camera model; the study cannot scale it");
  if (s.needs_lens_sample() || s.film.window_width() != s.film.width || s.film.window_height() != s.film.height)
    throw InputError(name + ": its sensor '" + s.plugin +
                     "' has a lens aperture or a crop window, which the study's rescaled pinhole camera would drop");
  CameraModel c = *cm;
  const int w = std::max(1, static_cast<int>(std::lround(c.width * scale)));
  const int h = std::max(1, static_cast<int>(std::lround(c.height * scale)));
  const double sx = static_cast<double>(w) / c.width, sy = static_cast<double>(h) / c.height;
  c.fx *= sx;
  c.fy *= sy;
  c.cx = (c.cx + 0.5) * sx - 0.5;
  c.cy = (c.cy + 0.5) * sy - 0.5;
  c.width = w;
  c.height = h;
  auto sensor = std::make_shared<CameraSensor>(c, s.T_world_cam());
  sensor->film = s.film;
  sensor->film.width = w;
  sensor->film.height = h;
  sensor->sampler = s.sampler;
  scene.set_sensor(sensor);
}

std::unique_ptr<Scene> load(const std::string& name, const std::string& integrator, const StudyOptions& o) {
  SceneOptions so;
  so.integrator_override = integrator;
  std::unique_ptr<Scene> scene = load_scene(name, so);
  scale_resolution(*scene, o.scale, name);
  return scene;
}

std::array<int, 3> rgb_channels(const ImageBuffer& im) {
  std::array<int, 3> c{im.channel("R"), im.channel("G"), im.channel("B")};
  for (int& k : c)
    if (k < 0) k = 0;
  return c;
}

// Mean over pixels and channels of (x - r)^2 / (n^2 + 0.01), n the
// normalising image (Rousselle et al.'s relMSE with n = r).
double rel_mse(const ImageBuffer& x, const ImageBuffer& r, const ImageBuffer& n) {
  LFSIM_CHECK_EQ(x.width, r.width);
  LFSIM_CHECK_EQ(x.height, r.height);
  LFSIM_CHECK_EQ(x.width, n.width);
  LFSIM_CHECK_EQ(x.height, n.height);
  const auto cx = rgb_channels(x), cr = rgb_channels(r), cn = rgb_channels(n);
  double sum = 0;
  for (int y = 0; y < x.height; ++y)
    for (int px = 0; px < x.width; ++px)
      for (int k = 0; k < 3; ++k) {
        const double a = x.at(cx[k], px, y), b = r.at(cr[k], px, y), m = n.at(cn[k], px, y);
        sum += (a - b) * (a - b) / (m * m + 0.01);
      }
  return sum / (3.0 * x.width * x.height);
}

double max_value(const ImageBuffer& im) {
  const auto c = rgb_channels(im);
  double m = 0;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x)
      for (int k = 0; k < 3; ++k) m = std::max(m, im.at(c[k], x, y));
  return m;
}

struct Timed {
  RenderResult result;
  double seconds = 0;
  std::string failure;
};

Timed render_timed(Scene& scene, const Integrator& integrator, int spp, std::uint64_t seed, int repeats,
                   const StudyOptions& o) {
  Timed t;
  scene.sensor().sampler.sample_count = spp;
  scene.sensor().sampler.seed = seed;
  RenderOptions ro;
  ro.threads = o.threads;
  ro.progress = false;
  ro.quiet = true;
  std::vector<double> seconds;
  for (int r = 0; r < repeats; ++r) {
    try {
      RenderResult res = render_with(scene, integrator, ro);
      seconds.push_back(res.seconds);
      if (r == 0) t.result = std::move(res);
    } catch (const std::exception& e) {
      t.failure = std::string("render failed: ") + e.what();
      return t;
    }
  }
  std::sort(seconds.begin(), seconds.end());
  t.seconds = seconds[seconds.size() / 2];
  if (t.result.nonfinite > 0)
    t.failure = std::to_string(t.result.nonfinite) + " samples were NaN or infinite";
  return t;
}

std::string safe_name(std::string s) {
  for (char& c : s)
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '-' && c != '_') c = '_';
  return s;
}

}  // namespace

StudyResult run_integrator_study(const StudyOptions& options, const std::string& image_dir) {
  options.Check();
  StudyResult out;
  out.options = options;
  std::vector<std::string> names = options.scenes.empty() ? scenes::builtin_scene_names() : options.scenes;
  if (!image_dir.empty()) std::filesystem::create_directories(image_dir);
  for (const std::string& name : names) {
    StudyScene row;
    row.scene = name;
    // Auto's pick on the scene as the study renders it, per sample count.
    {
      std::unique_ptr<Scene> s = load(name, "auto", options);
      row.width = s->sensor().film.width;
      row.height = s->sensor().film.height;
      for (int spp : options.spp) {
        s->sensor().sampler.sample_count = spp;
        const IntegratorChoice choice = choose_integrator(*s);
        row.auto_choice.push_back(choice.integrator->name());
        row.auto_reason.push_back(choice.reason);
      }
    }
    // Reference: path, two halves with their own seeds.
    std::unique_ptr<Scene> ref_scene = load(name, "path", options);
    const int half = options.reference_spp / 2;
    const Timed a = render_timed(*ref_scene, *ref_scene->integrator, half, options.seed + 1000003, 1, options);
    const Timed b = render_timed(*ref_scene, *ref_scene->integrator, half, options.seed + 2000003, 1, options);
    if (!a.failure.empty() || !b.failure.empty())
      throw InputError(name + ": the reference render (path, " + std::to_string(options.reference_spp) +
                       " spp) failed: " + (a.failure.empty() ? b.failure : a.failure));
    ImageBuffer ref = a.result.image;
    for (std::size_t i = 0; i < ref.data.size(); ++i) ref.data[i] = 0.5 * (a.result.image.data[i] + b.result.image.data[i]);
    row.reference_seconds = a.seconds + b.seconds;
    // Var(a - b) = 2 var(half) and var(mean) = var(half) / 2: a quarter.
    row.reference_rel_mse = 0.25 * rel_mse(a.result.image, b.result.image, ref);
    row.reference_converged = row.reference_rel_mse <= options.converged_rel_mse;
    const bool ref_black = !(max_value(ref) > 1e-9);
    if (!image_dir.empty()) write_image(std::filesystem::path(image_dir) / (safe_name(name) + "_reference.png"), ref);
    if (options.progress)
      std::fprintf(stderr, "[%s] %dx%d, reference path %d spp in %.1f s, its own relMSE %.2e (%s)\n", name.c_str(),
                   row.width, row.height, options.reference_spp, row.reference_seconds, row.reference_rel_mse,
                   row.reference_converged ? "converged" : "NOT converged");
    for (const std::string& integ : options.integrators) {
      std::unique_ptr<Scene> s = load(name, integ, options);
      std::string refusal;
      try {
        s->integrator->check_scene(*s);
      } catch (const std::exception& e) {
        refusal = e.what();
      }
      for (int spp : options.spp) {
        StudyCell cell;
        cell.integrator = integ;
        cell.spp = spp;
        if (!refusal.empty()) {
          cell.failure = "refuses the scene: " + refusal;
        } else {
          const Timed t = render_timed(*s, *s->integrator, spp, options.seed, options.repeats, options);
          cell.failure = t.failure;
          cell.seconds = t.seconds;
          cell.seconds_per_spp = t.seconds / spp;
          cell.rays_per_sample = t.result.samples > 0 ? static_cast<double>(t.result.rays) / t.result.samples : 0.0;
          if (t.failure.empty()) {
            if (!ref_black && !(max_value(t.result.image) > 1e-9)) cell.failure = "black image";
            cell.rel_mse = rel_mse(t.result.image, ref, ref);
            cell.efficiency = cell.rel_mse > 0 && cell.seconds > 0 ? 1.0 / (cell.rel_mse * cell.seconds) : 0.0;
            if (!image_dir.empty())
              write_image(std::filesystem::path(image_dir) /
                              (safe_name(name) + "_" + integ + "_" + std::to_string(spp) + "spp.png"),
                          t.result.image);
          }
        }
        cell.success = cell.failure.empty();
        if (options.progress)
          std::fprintf(stderr, "[%s] %-6s %5d spp: %s\n", name.c_str(), integ.c_str(), spp,
                       cell.success ? (std::to_string(cell.seconds) + " s, relMSE " + std::to_string(cell.rel_mse)).c_str()
                                    : cell.failure.c_str());
        row.cells.push_back(cell);
      }
    }
    // Ranked where the reference's own error is a tenth of every cell's or
    // less (a cell's relMSE against it is its own error plus the reference's).
    for (std::size_t i = 0; i < options.spp.size(); ++i) {
      const int spp = options.spp[i];
      double best = 0, mine = -1, least = INFINITY;
      for (const StudyCell& c : row.cells) {
        if (c.spp != spp || !c.success) continue;
        best = std::max(best, c.efficiency);
        least = std::min(least, c.rel_mse);
        if (c.integrator == row.auto_choice[i]) mine = c.efficiency;
      }
      const bool ranked = row.reference_converged && row.reference_rel_mse <= 0.1 * least;
      row.auto_ratio.push_back(ranked && mine >= 0 && best > 0 ? mine / best : -1.0);
    }
    out.scenes.push_back(std::move(row));
  }
  return out;
}

Json StudyResult::to_json() const {
  Json j;
  j["options"] = {{"integrators", options.integrators}, {"spp", options.spp},
                  {"reference_spp", options.reference_spp}, {"repeats", options.repeats},
                  {"scale", options.scale}, {"seed", options.seed}, {"converged_rel_mse", options.converged_rel_mse}};
  Json rows = Json::array();
  for (const StudyScene& s : scenes) {
    Json cells = Json::array();
    for (const StudyCell& c : s.cells)
      cells.push_back({{"integrator", c.integrator}, {"spp", c.spp}, {"success", c.success},
                       {"failure", c.failure.empty() ? Json(nullptr) : Json(c.failure)},
                       {"seconds", c.seconds}, {"seconds_per_spp", c.seconds_per_spp}, {"rays_per_sample", c.rays_per_sample},
                       {"rel_mse", c.success ? Json(c.rel_mse) : Json(nullptr)},
                       {"efficiency", c.success ? Json(c.efficiency) : Json(nullptr)}});
    Json ratio = Json::array();
    for (double r : s.auto_ratio) ratio.push_back(r >= 0 ? Json(r) : Json(nullptr));
    rows.push_back({{"scene", s.scene}, {"width", s.width}, {"height", s.height},
                    {"auto", s.auto_choice}, {"auto_reason", s.auto_reason},
                    {"reference", {{"integrator", "path"}, {"spp", options.reference_spp},
                                   {"seconds", s.reference_seconds}, {"own_rel_mse", s.reference_rel_mse},
                                   {"converged", s.reference_converged}}},
                    {"cells", cells}, {"auto_efficiency_over_best", ratio}});
  }
  j["scenes"] = rows;
  return j;
}

std::string StudyResult::markdown() const {
  std::string md = "# Integrator study\n\n";
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "Every cell: median of %d renders; relMSE = mean (x - r)^2 / (r^2 + 0.01) against the reference "
                "(path, %d spp, two halves of different seeds); efficiency = 1 / (relMSE x seconds). Images at "
                "%.2g x the scenes' resolution.\n\n",
                options.repeats, options.reference_spp, options.scale);
  md += buf;
  for (const StudyScene& s : scenes) {
    std::snprintf(buf, sizeof buf, "## %s (%d x %d)\n\nreference: %.1f s, its own relMSE %.2e%s\n\n", s.scene.c_str(),
                  s.width, s.height, s.reference_seconds, s.reference_rel_mse,
                  s.reference_converged ? "" : " — **not converged**: no implemented integrator reaches a reference "
                                               "here in this budget (fireflies, caustics), so no cell is ranked");
    md += buf;
    for (std::size_t i = 0; i < options.spp.size() && i < s.auto_choice.size(); ++i) {
      md += "auto at " + std::to_string(options.spp[i]) + " spp: **" + s.auto_choice[i] + "** (" + s.auto_reason[i] +
            ")\n\n";
    }
    md += "| integrator | spp | success | seconds | s / spp | relMSE | efficiency |\n|---|---|---|---|---|---|---|\n";
    for (const StudyCell& c : s.cells) {
      const auto at = std::find(options.spp.begin(), options.spp.end(), c.spp) - options.spp.begin();
      const bool is_auto = static_cast<std::size_t>(at) < s.auto_choice.size() && c.integrator == s.auto_choice[at];
      if (c.success)
        std::snprintf(buf, sizeof buf, "| %s%s | %d | yes | %.3f | %.4f | %.3e | %.3g |\n", c.integrator.c_str(),
                      is_auto ? " (auto)" : "", c.spp, c.seconds, c.seconds_per_spp, c.rel_mse,
                      c.efficiency);
      else
        std::snprintf(buf, sizeof buf, "| %s%s | %d | **no**: %s | | | | |\n", c.integrator.c_str(),
                      is_auto ? " (auto)" : "", c.spp, c.failure.c_str());
      md += buf;
    }
    md += "\nauto against the most efficient, per sample count:";
    for (std::size_t i = 0; i < s.auto_ratio.size(); ++i) {
      const double r = s.auto_ratio[i];
      if (r < 0) std::snprintf(buf, sizeof buf, " %d spp: not ranked (reference error not below a tenth of the cells');", options.spp[i]);
      else if (r >= 0.9) std::snprintf(buf, sizeof buf, " %d spp: %.0f %% (ok);", options.spp[i], 100 * r);
      else std::snprintf(buf, sizeof buf, " %d spp: %.0f %% (**below 90 %%**);", options.spp[i], 100 * r);
      md += buf;
    }
    md += "\n\n";
  }
  return md;
}

}  // namespace lfsim::render
