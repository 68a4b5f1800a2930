// The evaluation's reports (evaluate.h): evaluation.json, evaluation.md and
// the PSNR plot, drawn with OpenCV's drawing functions.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include <opencv2/imgproc.hpp>

#include "lfsim/core/error.h"
#include "lfsim/lightfield/evaluate.h"

namespace lfsim::lightfield {

namespace {

// PSNR as JSON: a number, or null for identical images (infinite PSNR).
Json psnr_json(double db) { return std::isinf(db) ? Json(nullptr) : Json(db); }
Json optional_json(const std::optional<double>& v) { return v ? Json(*v) : Json(nullptr); }

Json run_json(const PoseRun& r, const std::vector<Method>& methods) {
  Json views = Json::array();
  for (const ViewScores& v : r.views) {
    Json ms = Json::array();
    for (const MethodScore& s : v.methods) {
      Json j = {{"method", method_name(s.method)}, {"available", s.available}};
      if (s.available) {
        j["psnr_db"] = psnr_json(s.psnr_db);
        j["identical"] = std::isinf(s.psnr_db);
        j["ssim"] = s.ssim;
        j["render_ms"] = s.render_ms;
        j["uncovered_pixels"] = s.uncovered;
        j["image"] = s.image;
        j["error_image"] = s.error_image;
      } else {
        j["reason"] = s.reason;
      }
      ms.push_back(j);
    }
    views.push_back({{"view", v.view}, {"methods", ms}});
  }
  Json summary = Json::array();
  for (std::size_t k = 0; k < methods.size(); ++k) {
    const MethodSummary& m = r.summary[k];
    Json j = {{"method", method_name(m.method)}, {"available", m.available}};
    if (m.available) {
      j["psnr_mean_db"] = optional_json(m.psnr_mean_db);
      j["identical_views"] = m.identical_views;
      j["ssim_mean"] = m.ssim_mean;
      j["render_ms_mean"] = m.render_ms_mean;
    }
    summary.push_back(j);
  }
  return {{"poses", pose_source_name(r.poses)},
          {"slab", r.slab},
          {"slab_info", r.slab_info},
          {"focal_depth_from_first_build", r.focal_depth_reused},
          {"build_s", r.build_s},
          {"notes", r.notes},
          {"views", views},
          {"summary", summary}};
}

std::string fmt(const char* f, double v) {
  char b[64];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

std::string psnr_text(double db) { return std::isinf(db) ? "identical" : fmt("%.2f", db); }

std::string verification_text(const Json& v) {
  if (!v.is_object() || !v.contains("passed")) return "not verified (no truth.json)";
  if (v["passed"].get<bool>()) return "passed";
  std::string s = "FAILED (";
  bool first = true;
  for (const Json& f : v["failures"]) s += (first ? "" : "; ") + f.get<std::string>(), first = false;
  return s + ")";
}

}  // namespace

Json to_json(const Evaluation& e) {
  Json j;
  j["format"] = "lfsim-lightfield-evaluation";
  j["version"] = 1;
  j["dataset"] = e.dataset;
  j["reference_poses"] = e.reference_poses;
  j["holdout"] = e.holdout;
  Json methods = Json::array();
  for (Method m : e.methods) methods.push_back(method_name(m));
  j["methods"] = methods;
  j["measures"] = {
      {"psnr", "8-bit sRGB, every pixel, R, G and B: 10 log10(255^2 / MSE); null with identical: true when MSE is 0"},
      {"ssim", "Wang et al. 2004 per channel on sRGB code values (L 255, K1 0.01, K2 0.03, 11x11 Gaussian sigma 1.5), "
               "mean over the pixels whose window lies inside the image, then over R, G, B"},
      {"psnr_mean_db", "mean of the per-view PSNR over the views not identical to the held-out image"},
      {"error_image", "|render - held-out image| x 4 per channel, 8-bit sRGB"}};
  j["verification"] = e.verification.is_null() ? Json(nullptr) : e.verification;
  j["verification_enforced"] = false;
  Json runs = Json::array();
  for (const PoseRun& r : e.runs) runs.push_back(run_json(r, e.methods));
  j["runs"] = runs;
  Json loss = Json::array();
  for (const auto& [m, db] : e.calibration_loss_db) loss.push_back({{"method", method_name(m)}, {"psnr_lost_db", optional_json(db)}});
  j["calibration_loss"] = loss;
  return j;
}

std::string evaluation_markdown(const Evaluation& e) {
  std::ostringstream s;
  s << "# Light-field evaluation of " << e.dataset << "\n\n";
  std::string held;
  for (const std::string& h : e.holdout) held += (held.empty() ? "" : ", ") + h;
  const bool one = e.holdout.size() == 1;
  s << "Held out: " << held << " (" << e.holdout.size() << (one ? " view" : " views") << "), rendered at "
    << (one ? "its " : "their ")
    << (e.reference_poses == "truth" ? (one ? "exact pose with the truth camera" : "exact poses with the truth camera")
                                     : (one ? "calibrated pose (no truth.json)" : "calibrated poses (no truth.json)"))
    << " and compared with " << (one ? "its image" : "their images") << ".\n\n"
    << "PSNR: 8-bit sRGB over every pixel and the three channels (\"identical\": no difference, infinite PSNR). "
       "SSIM: Wang et al. 2004, 11x11 Gaussian window (sigma 1.5), per channel on the sRGB code values, mean of R, G, B. "
       "Error images: |difference| x 4 in errors/.\n\n"
    << "Verification of the calibration (recorded, not enforced): " << verification_text(e.verification) << "\n\n";

  s << "## Summary (means over the held-out views)\n\n| method |";
  for (const PoseRun& r : e.runs) s << " PSNR " << pose_source_name(r.poses) << " (dB) |";
  if (!e.calibration_loss_db.empty()) s << " lost to calibration (dB) |";
  for (const PoseRun& r : e.runs) s << " SSIM " << pose_source_name(r.poses) << " |";
  s << " render (ms) |\n|---|";
  const std::size_t cols = 2 * e.runs.size() + (e.calibration_loss_db.empty() ? 0 : 1) + 1;
  for (std::size_t c = 0; c < cols; ++c) s << "---:|";
  s << "\n";
  for (std::size_t k = 0; k < e.methods.size(); ++k) {
    s << "| " << method_name(e.methods[k]) << " |";
    const bool available = !e.runs.empty() && e.runs.front().summary[k].available;
    for (const PoseRun& r : e.runs) {
      const MethodSummary& m = r.summary[k];
      s << " " << (!m.available ? "unavailable" : m.psnr_mean_db ? fmt("%.2f", *m.psnr_mean_db) : "identical")
        << (m.available && m.identical_views > 0 && m.psnr_mean_db ? " (+" + std::to_string(m.identical_views) + " identical)" : "")
        << " |";
    }
    if (!e.calibration_loss_db.empty())
      s << " " << (e.calibration_loss_db[k].second ? fmt("%.3f", *e.calibration_loss_db[k].second) : "-") << " |";
    for (const PoseRun& r : e.runs) s << " " << (r.summary[k].available ? fmt("%.4f", r.summary[k].ssim_mean) : "-") << " |";
    s << " " << (available ? fmt("%.1f", e.runs.front().summary[k].render_ms_mean) : "-") << " |\n";
  }

  for (const PoseRun& r : e.runs) {
    const Json& planes = r.slab_info["planes"];
    s << "\n## Poses: " << pose_source_name(r.poses) << "\n\nSlab " << r.slab << ": " << r.slab_info["views"]["count"].get<int>()
      << " views, focal depth " << fmt("%.4f", planes["focal_depth_m"].get<double>()) << " m ("
      << (r.focal_depth_reused ? std::string("the first build's") : planes["focal_depth_source"].get<std::string>())
      << "), built in " << fmt("%.2f", r.build_s) << " s.\n";
    for (const std::string& n : r.notes) s << "- note: " << n << "\n";
    s << "\nPSNR (dB) / SSIM / render time (ms) per held-out view:\n\n| view |";
    for (Method m : e.methods) s << " " << method_name(m) << " |";
    s << "\n|---|";
    for (std::size_t k = 0; k < e.methods.size(); ++k) s << "---:|";
    s << "\n";
    for (const ViewScores& v : r.views) {
      s << "| " << v.view << " |";
      for (const MethodScore& m : v.methods)
        s << " " << (m.available ? psnr_text(m.psnr_db) + " / " + fmt("%.4f", m.ssim) + " / " + fmt("%.1f", m.render_ms) : "unavailable")
          << " |";
      s << "\n";
    }
  }
  bool any_unavailable = false;
  for (std::size_t k = 0; k < e.methods.size(); ++k)
    if (!e.runs.empty() && !e.runs.front().summary[k].available && !e.runs.front().views.empty()) {
      if (!any_unavailable) s << "\n## Unavailable methods\n\n";
      any_unavailable = true;
      s << "- " << method_name(e.methods[k]) << ": " << e.runs.front().views.front().methods[k].reason << "\n";
    }
  return s.str();
}

void write_psnr_plot(const std::filesystem::path& path, const Evaluation& e) {
  const int W = 900, H = 500, left = 70, right = 20, top = 60, bottom = 70;
  cv::Mat img(H, W, CV_8UC3, cv::Scalar(255, 255, 255));
  const cv::Scalar black(0, 0, 0), grey(215, 215, 215);
  // BGR: calibration blue, truth orange.
  const cv::Scalar colours[2] = {cv::Scalar(180, 119, 31), cv::Scalar(14, 127, 255)};
  double top_db = 10;
  for (const PoseRun& r : e.runs)
    for (const MethodSummary& m : r.summary)
      if (m.psnr_mean_db) top_db = std::max(top_db, *m.psnr_mean_db);
  const double step = top_db > 60 ? 10 : 5;
  top_db = step * std::ceil(top_db * 1.08 / step);  // room for the labels above the bars
  const int plot_h = H - top - bottom, plot_w = W - left - right;
  auto y_of = [&](double db) { return top + plot_h - int(std::lround(std::clamp(db, 0.0, top_db) / top_db * plot_h)); };
  const int font = cv::FONT_HERSHEY_SIMPLEX;
  for (double db = 0; db <= top_db + 1e-9; db += step) {
    const int y = y_of(db);
    cv::line(img, {left, y}, {W - right, y}, grey, 1);
    cv::putText(img, fmt("%.0f", db), {left - 40, y + 5}, font, 0.45, black, 1, cv::LINE_AA);
  }
  cv::line(img, {left, top}, {left, top + plot_h}, black, 1);
  cv::line(img, {left, top + plot_h}, {W - right, top + plot_h}, black, 1);
  cv::putText(img, "PSNR (dB)", {8, top - 20}, font, 0.5, black, 1, cv::LINE_AA);
  cv::putText(img, "PSNR of " + std::to_string(e.holdout.size()) + " held-out view(s), mean per method", {left + 90, 25}, font,
              0.6, black, 1, cv::LINE_AA);

  const int groups = std::max<int>(1, static_cast<int>(e.methods.size()));
  const int runs = std::max<int>(1, static_cast<int>(e.runs.size()));
  const double group_w = double(plot_w) / groups;
  const int bar_w = std::max(4, int(group_w * 0.7 / runs));
  for (int k = 0; k < static_cast<int>(e.methods.size()); ++k) {
    const int gx = left + int(group_w * k + group_w * 0.15);
    for (int r = 0; r < static_cast<int>(e.runs.size()); ++r) {
      const MethodSummary& m = e.runs[r].summary[k];
      const int x0 = gx + r * bar_w, x1 = x0 + bar_w - 2;
      const cv::Scalar& c = colours[e.runs[r].poses == PoseSource::kTruth ? 1 : 0];
      std::string label;
      int y = top + plot_h;
      if (!m.available) {
        label = "n/a";
      } else if (!m.psnr_mean_db) {
        y = top;
        label = "identical";
      } else {
        y = y_of(*m.psnr_mean_db);
        label = fmt("%.1f", *m.psnr_mean_db);
      }
      if (y < top + plot_h) cv::rectangle(img, {x0, y}, {x1, top + plot_h}, c, cv::FILLED);
      cv::putText(img, label, {x0, y - 5}, font, 0.35, black, 1, cv::LINE_AA);
    }
    const std::string name = method_name(e.methods[k]);
    int base = 0;
    const cv::Size ts = cv::getTextSize(name, font, 0.45, 1, &base);
    cv::putText(img, name, {left + int(group_w * (k + 0.5)) - ts.width / 2, top + plot_h + 22}, font, 0.45, black, 1,
                cv::LINE_AA);
  }
  int lx = left + 10;
  for (const PoseRun& r : e.runs) {
    const int y = H - 18;
    const std::string label = std::string(pose_source_name(r.poses)) + " poses";
    int base = 0;
    const int tw = cv::getTextSize(label, font, 0.45, 1, &base).width;
    cv::rectangle(img, {lx, y - 11}, {lx + 14, y + 1}, colours[r.poses == PoseSource::kTruth ? 1 : 0], cv::FILLED);
    cv::putText(img, label, {lx + 20, y}, font, 0.45, black, 1, cv::LINE_AA);
    lx += 20 + tw + 30;
  }
  Rgb8Image out;
  out.width = W;
  out.height = H;
  cv::Mat rgb;
  cv::cvtColor(img, rgb, cv::COLOR_BGR2RGB);
  out.rgb.assign(rgb.ptr<std::uint8_t>(), rgb.ptr<std::uint8_t>() + rgb.total() * 3);
  write_rgb8_png(path, out);
}

}  // namespace lfsim::lightfield
