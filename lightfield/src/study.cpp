// Light-field studies (study.h): sub-grids, subsets, scoring a capture.
#include "lfsim/lightfield/study.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <set>

#include "lfsim/core/error.h"
#include "lfsim/lightfield/build.h"
#include "lfsim/lightfield/lightfield.h"

namespace lfsim::lightfield {

namespace fs = std::filesystem;

Capture subset_capture(const Capture& capture, const std::vector<std::string>& names) {
  const std::set<std::string> wanted(names.begin(), names.end());
  Capture out = capture;
  out.views.clear();
  for (const PosedView& v : capture.views)
    if (wanted.count(v.name)) out.views.push_back(v);
  if (out.views.size() != wanted.size())
    for (const std::string& n : names) {
      bool found = false;
      for (const PosedView& v : out.views) found = found || v.name == n;
      if (!found) throw InputError(capture.input + ": the capture has no view " + n + " (" + capture.poses + " poses)");
    }
  return out;
}

std::vector<std::array<int, 2>> centred_subgrid(int rows, int columns, int n_rows, int n_columns, int stride) {
  auto first = [&](int dense, int n, const char* what) {
    // The sub-grid's centre index, (dense - 1) / 2, equals first + stride (n - 1) / 2.
    const int twice = (dense - 1) - stride * (n - 1);
    if (n < 1 || stride < 1 || twice < 0 || twice % 2 != 0)
      throw InputError("a " + std::to_string(n_rows) + "x" + std::to_string(n_columns) + " sub-grid at stride " +
                       std::to_string(stride) + " does not fit centred in " + what + " " + std::to_string(dense) +
                       " of the dense " + std::to_string(rows) + "x" + std::to_string(columns) + " grid");
    return twice / 2;
  };
  const int r0 = first(rows, n_rows, "rows"), c0 = first(columns, n_columns, "columns");
  std::vector<std::array<int, 2>> out;
  for (int i = 0; i < n_rows; ++i)
    for (int j = 0; j < n_columns; ++j) out.push_back({r0 + i * stride, c0 + j * stride});
  return out;
}

double psnr_masked(const Rgb8Image& a, const Rgb8Image& b, const std::vector<std::uint8_t>& mask) {
  LFSIM_CHECK_EQ(a.rgb.size(), b.rgb.size());
  LFSIM_CHECK_EQ(mask.size() * 3, a.rgb.size());
  std::uint64_t sse = 0, n = 0;
  for (std::size_t p = 0; p < mask.size(); ++p) {
    if (!mask[p]) continue;
    for (int c = 0; c < 3; ++c) {
      const int d = int(a.rgb[3 * p + c]) - int(b.rgb[3 * p + c]);
      sse += std::uint64_t(d * d);
    }
    n += 3;
  }
  if (sse == 0) return std::numeric_limits<double>::infinity();
  return 10.0 * std::log10(255.0 * 255.0 / (double(sse) / double(n)));
}

namespace {

StudyScore score_one(const LightField& lf, const StudyReference& ref, Method m, const StudyRunOptions& o) {
  StudyScore s;
  s.method = m;
  std::optional<TimedView> t = render_timed(lf, ref.camera, ref.T_world_cam, m, o.threads, &s.reason);
  if (!t) return s;
  NovelView& v = t->view;
  s.render_ms = t->ms;
  s.available = true;
  const Rgb8Image img = to_srgb8(v);
  s.psnr_db = psnr(img, ref.image);
  s.psnr_covered_db = psnr_masked(img, ref.image, v.coverage);
  if (!ref.footprint.empty()) s.psnr_footprint_db = psnr_masked(img, ref.image, ref.footprint);
  s.coverage_mask = std::move(v.coverage);
  s.ssim = ssim(img, ref.image);
  s.coverage = 1.0 - double(v.uncovered) / double(std::max<std::size_t>(1, std::size_t(v.width) * v.height));
  if (!o.image_dir.empty())
    write_rgb8_png(o.image_dir / (o.image_prefix + ref.name + "-" + method_name(m) + ".png"), img);
  return s;
}

// PSNR means over the finite values (identical images, +infinity, left
// out as evaluate() does); +infinity when every value was; nullopt for none.
struct Mean {
  double sum = 0;
  int n = 0, identical = 0;
  void add(double v) {
    if (std::isfinite(v)) sum += v, ++n;
    else ++identical;
  }
  std::optional<double> get() const {
    if (n) return sum / n;
    if (identical) return std::numeric_limits<double>::infinity();
    return std::nullopt;
  }
};

std::vector<StudyMethodSummary> summarise(const StudyRun& run, const std::vector<StudyReference>& refs,
                                          const std::vector<Method>& methods) {
  std::vector<StudyMethodSummary> out;
  for (std::size_t k = 0; k < methods.size(); ++k) {
    StudyMethodSummary m;
    m.method = methods[k];
    m.available = true;
    Mean p, pc, pf, cap;
    int novel = 0;
    for (std::size_t r = 0; r < refs.size(); ++r) {
      const StudyScore& s = run.scores[r][k];
      m.available = m.available && s.available;
      if (!s.available) continue;
      if (refs[r].captured) {
        cap.add(s.psnr_db);
        continue;
      }
      ++novel;
      p.add(s.psnr_db);
      pc.add(s.psnr_covered_db);
      if (s.psnr_footprint_db) pf.add(*s.psnr_footprint_db);
      m.ssim += s.ssim;
      m.coverage += s.coverage;
      m.render_ms += s.render_ms;
    }
    if (m.available) {
      m.psnr_db = p.get();
      m.psnr_covered_db = pc.get();
      m.psnr_footprint_db = pf.get();
      m.captured_psnr_db = cap.get();
      if (novel > 0) m.ssim /= novel, m.coverage /= novel, m.render_ms /= novel;
    }
    out.push_back(m);
  }
  return out;
}

Json db_json(double v) { return std::isfinite(v) ? Json(v) : Json("inf"); }
// nullopt: null; +infinity (identical images): the string "inf".
Json opt_json(const std::optional<double>& v) {
  if (!v) return Json(nullptr);
  return std::isfinite(*v) ? Json(*v) : Json("inf");
}

}  // namespace

StudyRun run_study(const Capture& capture, const fs::path& slab, const std::vector<StudyReference>& refs,
                   const StudyRunOptions& o) {
  const std::vector<Method> methods = o.methods.empty() ? all_methods() : o.methods;
  StudyRun run;
  std::set<std::string> photos;
  for (const PosedView& v : capture.views) {
    run.views.push_back(v.name);
    // Virtual views of one mirror photo share its pixels: count the photo once.
    if (photos.insert(v.image.string()).second) run.captured_pixels += std::uint64_t(v.camera.width) * v.camera.height;
  }
  BuildOptions bo;
  bo.focal_depth = o.focal_depth;
  bo.threads = o.threads;
  bo.quiet = true;
  const BuildReport br = build_slab(capture, slab, bo);
  run.build_s = br.seconds;
  run.focal_depth = br.header.planes.focal_depth;
  const LightField lf = LightField::open(slab);
  for (const StudyReference& ref : refs) {
    run.references.push_back(ref.name);
    std::vector<StudyScore> row;
    for (Method m : methods) row.push_back(score_one(lf, ref, m, o));
    run.scores.push_back(std::move(row));
  }
  run.summary = summarise(run, refs, methods);
  return run;
}

std::string format_db(const std::optional<double>& db) {
  if (!db) return "-";
  if (std::isinf(*db)) return "inf";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f", *db);
  return buf;
}

Json to_json(const StudyRun& r) {
  Json refs = Json::array();
  for (std::size_t i = 0; i < r.references.size(); ++i) {
    Json ms = Json::array();
    for (const StudyScore& s : r.scores[i]) {
      Json j = {{"method", method_name(s.method)}, {"available", s.available}};
      if (s.available) {
        j["psnr_db"] = db_json(s.psnr_db);
        j["psnr_covered_db"] = db_json(s.psnr_covered_db);
        if (s.psnr_footprint_db) j["psnr_footprint_db"] = db_json(*s.psnr_footprint_db);
        j["ssim"] = s.ssim;
        j["coverage"] = s.coverage;
        j["render_ms"] = s.render_ms;
      } else {
        j["reason"] = s.reason;
      }
      ms.push_back(j);
    }
    refs.push_back({{"reference", r.references[i]}, {"methods", ms}});
  }
  Json summary = Json::array();
  for (const StudyMethodSummary& m : r.summary) {
    Json j = {{"method", method_name(m.method)}, {"available", m.available}};
    if (m.available) {
      j["psnr_db"] = opt_json(m.psnr_db);
      j["psnr_covered_db"] = opt_json(m.psnr_covered_db);
      j["psnr_footprint_db"] = opt_json(m.psnr_footprint_db);
      j["captured_psnr_db"] = opt_json(m.captured_psnr_db);
      j["ssim"] = m.ssim;
      j["coverage"] = m.coverage;
      j["render_ms"] = m.render_ms;
    }
    summary.push_back(j);
  }
  return {{"label", r.label},   {"params", r.params},         {"views", r.views},
          {"captured_pixels", r.captured_pixels}, {"focal_depth_m", r.focal_depth}, {"build_s", r.build_s},
          {"references", refs}, {"summary", summary}};
}

}  // namespace lfsim::lightfield
