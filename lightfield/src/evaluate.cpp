// Evaluation against the truth (evaluate.h): the image measures, the
// held-out list and the driver. The reports are in evaluate_report.cpp.
#include "lfsim/lightfield/evaluate.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <set>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "lfsim/core/error.h"
#include "lfsim/formats/calibration.h"
#include "lfsim/formats/dataset.h"
#include "lfsim/formats/truth.h"
#include "lfsim/lightfield/build.h"
#include "lfsim/lightfield/lightfield.h"
#include "lfsim/lightfield/output.h"
#include "lfsim/render/image_io.h"

namespace lfsim::lightfield {

namespace fs = std::filesystem;

const char* pose_source_name(PoseSource p) { return p == PoseSource::kTruth ? "truth" : "calibration"; }

// ---------------------------------------------------------------- images

Rgb8Image to_srgb8(const NovelView& v) {
  Rgb8Image out;
  out.width = v.width;
  out.height = v.height;
  out.rgb.resize(v.rgb.size());
  for (std::size_t i = 0; i < v.rgb.size(); ++i) out.rgb[i] = srgb_encode(v.rgb[i]);
  return out;
}

namespace {

std::string lower_ext(const fs::path& p) {
  std::string e = p.extension().string();
  std::transform(e.begin(), e.end(), e.begin(), [](unsigned char c) { return std::tolower(c); });
  return e;
}

// 8- or 16-bit samples of an integer image file -> sRGB code values, as the
// slab build converts them (a 16-bit sRGB value v becomes round(v / 257)).
cv::Mat integer_to_srgb8(cv::Mat img, const std::string& file, bool linear) {
  if (img.depth() == CV_16U) {
    cv::Mat m8(img.size(), CV_8UC(img.channels()));
    if (linear) {
      const std::uint16_t* src = img.ptr<std::uint16_t>();
      std::uint8_t* dst = m8.ptr<std::uint8_t>();
      for (std::size_t i = 0; i < img.total() * img.channels(); ++i) dst[i] = srgb_encode(static_cast<float>(src[i] / 65535.0));
    } else {
      img.convertTo(m8, CV_8U, 1 / 257.0);
    }
    return m8;
  }
  if (img.depth() != CV_8U) throw InputError(file + ": unsupported sample type (expected 8- or 16-bit integers, or EXR)");
  if (linear) {
    cv::Mat lut(1, 256, CV_8U);
    for (int i = 0; i < 256; ++i) lut.at<std::uint8_t>(i) = srgb_encode(static_cast<float>(i / 255.0));
    cv::LUT(img, lut, img);
  }
  return img;
}

}  // namespace

Rgb8Image read_srgb8(const fs::path& image, const std::string& encoding) {
  const std::string file = image.string();
  std::error_code ec;
  if (!fs::is_regular_file(image, ec)) throw InputError(file + ": image not found");
  Rgb8Image out;
  const std::string ext = lower_ext(image);
  if (ext == ".exr" || ext == ".hdr") {
    const render::ImageBuffer im = render::read_image(image);
    out.width = im.width;
    out.height = im.height;
    const int nc = static_cast<int>(im.channels.size());
    out.rgb.resize(std::size_t(im.width) * im.height * 3);
    for (int y = 0; y < im.height; ++y)
      for (int x = 0; x < im.width; ++x)
        for (int c = 0; c < 3; ++c)
          out.rgb[(std::size_t(y) * im.width + x) * 3 + c] = srgb_encode(static_cast<float>(im.at(std::min(c, nc - 1), x, y)));
    return out;
  }
  render::check_image_size(image, 2);  // before OpenCV decodes what the header asks for
  cv::Mat img;
  try {
    img = cv::imread(file, cv::IMREAD_UNCHANGED);
  } catch (const cv::Exception& e) {
    throw InputError(file + ": cannot read the image: " + e.err);
  }
  if (img.empty()) throw InputError(file + ": cannot read the image (not a PNG, JPEG or other format OpenCV reads?)");
  img = integer_to_srgb8(img, file, encoding == "linear");
  cv::Mat rgb;
  switch (img.channels()) {
    case 1: cv::cvtColor(img, rgb, cv::COLOR_GRAY2RGB); break;
    case 3: cv::cvtColor(img, rgb, cv::COLOR_BGR2RGB); break;
    case 4: cv::cvtColor(img, rgb, cv::COLOR_BGRA2RGB); break;
    default: throw InputError(file + ": " + std::to_string(img.channels()) + " channels (expected 1, 3 or 4)");
  }
  out.width = rgb.cols;
  out.height = rgb.rows;
  out.rgb.assign(rgb.ptr<std::uint8_t>(), rgb.ptr<std::uint8_t>() + rgb.total() * 3);
  return out;
}

double psnr(const Rgb8Image& a, const Rgb8Image& b) {
  LFSIM_CHECK_EQ(a.width, b.width);
  LFSIM_CHECK_EQ(a.height, b.height);
  LFSIM_CHECK_EQ(a.rgb.size(), b.rgb.size());
  LFSIM_CHECK(!a.rgb.empty());
  std::uint64_t sse = 0;  // exact: integers
  for (std::size_t i = 0; i < a.rgb.size(); ++i) {
    const int d = int(a.rgb[i]) - int(b.rgb[i]);
    sse += std::uint64_t(d * d);
  }
  if (sse == 0) return std::numeric_limits<double>::infinity();
  const double mse = double(sse) / double(a.rgb.size());
  return 10.0 * std::log10(255.0 * 255.0 / mse);
}

namespace {

// The SSIM map of one channel (double code values), averaged over the
// pixels whose 11x11 window lies inside the image.
double ssim_channel(const cv::Mat& x, const cv::Mat& y) {
  constexpr double C1 = (0.01 * 255) * (0.01 * 255), C2 = (0.03 * 255) * (0.03 * 255);
  const cv::Size win(11, 11);
  constexpr double sigma = 1.5;
  auto blur = [&](const cv::Mat& m) {
    cv::Mat out;
    cv::GaussianBlur(m, out, win, sigma, sigma, cv::BORDER_REFLECT_101);
    return out;
  };
  const cv::Mat mx = blur(x), my = blur(y);
  const cv::Mat sxx = blur(x.mul(x)) - mx.mul(mx), syy = blur(y.mul(y)) - my.mul(my), sxy = blur(x.mul(y)) - mx.mul(my);
  const int r = 5;
  const bool valid = x.cols > 2 * r && x.rows > 2 * r;
  const int x0 = valid ? r : 0, y0 = valid ? r : 0, x1 = valid ? x.cols - r : x.cols, y1 = valid ? x.rows - r : x.rows;
  double sum = 0;
  for (int i = y0; i < y1; ++i)
    for (int j = x0; j < x1; ++j) {
      const double ux = mx.at<double>(i, j), uy = my.at<double>(i, j);
      const double num = (2 * ux * uy + C1) * (2 * sxy.at<double>(i, j) + C2);
      const double den = (ux * ux + uy * uy + C1) * (sxx.at<double>(i, j) + syy.at<double>(i, j) + C2);
      sum += num / den;
    }
  return sum / (double(x1 - x0) * double(y1 - y0));
}

}  // namespace

double ssim(const Rgb8Image& a, const Rgb8Image& b) {
  LFSIM_CHECK_EQ(a.width, b.width);
  LFSIM_CHECK_EQ(a.height, b.height);
  LFSIM_CHECK_EQ(a.rgb.size(), std::size_t(a.width) * a.height * 3);
  LFSIM_CHECK_EQ(b.rgb.size(), a.rgb.size());
  LFSIM_CHECK(a.width > 0 && a.height > 0);
  const cv::Mat ma(a.height, a.width, CV_8UC3, const_cast<std::uint8_t*>(a.rgb.data()));
  const cv::Mat mb(b.height, b.width, CV_8UC3, const_cast<std::uint8_t*>(b.rgb.data()));
  std::vector<cv::Mat> ca, cb;
  cv::split(ma, ca);
  cv::split(mb, cb);
  double total = 0;
  for (int c = 0; c < 3; ++c) {
    cv::Mat x, y;
    ca[c].convertTo(x, CV_64F);
    cb[c].convertTo(y, CV_64F);
    total += ssim_channel(x, y);
  }
  return total / 3;
}

Rgb8Image error_image(const Rgb8Image& a, const Rgb8Image& b, int gain) {
  LFSIM_CHECK_EQ(a.rgb.size(), b.rgb.size());
  Rgb8Image e;
  e.width = a.width;
  e.height = a.height;
  e.rgb.resize(a.rgb.size());
  for (std::size_t i = 0; i < a.rgb.size(); ++i)
    e.rgb[i] = static_cast<std::uint8_t>(std::min(255, std::abs(int(a.rgb[i]) - int(b.rgb[i])) * gain));
  return e;
}

void write_rgb8_png(const fs::path& path, const Rgb8Image& image) {
  render::write_png(path, image.width, image.height, 3, 8, std::vector<std::uint16_t>(image.rgb.begin(), image.rgb.end()));
}

// ---------------------------------------------------------------- held-out list

namespace {

std::optional<int> parse_index(const std::string& s) {
  if (s.empty() || s.size() > 9 || !std::all_of(s.begin(), s.end(), [](unsigned char c) { return std::isdigit(c); }))
    return std::nullopt;
  return std::stoi(s);
}

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t p = s.find(sep, start);
    out.push_back(s.substr(start, p == std::string::npos ? std::string::npos : p - start));
    if (p == std::string::npos) return out;
    start = p + 1;
  }
}

}  // namespace

std::vector<std::string> parse_holdout(const std::string& spec, const std::vector<std::string>& names) {
  const int n = static_cast<int>(names.size());
  const std::string what = "--holdout " + spec + ": ";
  std::set<int> held;
  auto index = [&](const std::string& item, const std::string& s) {
    const std::optional<int> i = parse_index(s);
    if (!i || *i >= n)
      throw InputError(what + "'" + item + "' is neither a view name nor an index below " + std::to_string(n) +
                       " (views " + (n ? names.front() + " .. " + names.back() : std::string("none")) + ")");
    return *i;
  };
  for (const std::string& item : split(spec, ',')) {
    if (item.empty()) throw InputError(what + "an empty item (expected view names, indices, a-b or every:N)");
    if (const auto it = std::find(names.begin(), names.end(), item); it != names.end()) {
      held.insert(int(it - names.begin()));
    } else if (item.rfind("every:", 0) == 0) {
      const std::vector<std::string> f = split(item.substr(6), ':');
      const std::optional<int> step = f.size() <= 2 ? parse_index(f[0]) : std::nullopt;
      const std::optional<int> first = f.size() == 2 ? parse_index(f[1]) : std::optional<int>(0);
      if (!step || *step < 1 || !first || *first >= n)
        throw InputError(what + "'" + item + "': expected every:N or every:N:K (N >= 1, K a view index)");
      for (int i = *first; i < n; i += *step) held.insert(i);
    } else if (const auto dash = item.find('-'); dash != std::string::npos && dash > 0) {
      const int a = index(item, item.substr(0, dash)), b = index(item, item.substr(dash + 1));
      if (b < a) throw InputError(what + "'" + item + "': a range a-b needs a <= b");
      for (int i = a; i <= b; ++i) held.insert(i);
    } else {
      held.insert(index(item, item));
    }
  }
  if (held.empty()) throw InputError(what + "no view held out");
  if (static_cast<int>(held.size()) == n)
    throw InputError(what + "holds out all " + std::to_string(n) + " views, leaving none to build the light field from");
  std::vector<std::string> out;
  for (int i : held) out.push_back(names[i]);
  return out;
}

// ---------------------------------------------------------------- driver

std::optional<TimedView> render_timed(const LightField& lf, const CameraModel& camera, const Rigid3& T_world_cam,
                                      Method m, int threads, std::string* reason) {
  RenderOptions ro;
  ro.method = m;
  ro.threads = threads;
  TimedView t;
  const auto t0 = std::chrono::steady_clock::now();
  try {
    t.view = render_view(lf, camera, T_world_cam, ro);
  } catch (const InputError& e) {
    if (reason) *reason = e.what();
    return std::nullopt;
  }
  t.ms = 1e3 * std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return t;
}

namespace {

// What a held-out view is compared with: its image, camera and pose.
struct Reference {
  std::string name;
  CameraModel camera;
  Rigid3 T_world_cam = Rigid3::Identity();
  Rgb8Image image;
};

std::vector<Reference> references(const EvaluateOptions& o, const formats::Dataset& ds,
                                  const std::optional<formats::Truth>& truth, const fs::path& calibration_file,
                                  const std::vector<std::string>& holdout) {
  std::optional<formats::Calibration> cal;
  if (!truth) cal = formats::read_calibration(calibration_file);
  std::vector<Reference> refs;
  for (const std::string& name : holdout) {
    Reference r;
    r.name = name;
    if (truth) {
      const auto it = std::find_if(truth->views.begin(), truth->views.end(), [&](const auto& v) { return v.name == name; });
      if (it == truth->views.end()) throw InputError((o.dataset / "truth.json").string() + ": no pose for held-out view " + name);
      r.camera = truth->camera;
      r.T_world_cam = it->T_world_cam;
    } else {
      const auto it = std::find_if(cal->views.begin(), cal->views.end(), [&](const auto& v) { return v.name == name; });
      if (it == cal->views.end() || !it->T_world_cam || it->status != formats::Status::kOk)
        throw InputError(calibration_file.string() + ": held-out view " + name +
                         " has no usable calibrated pose (and the dataset has no truth.json)");
      r.camera = cal->camera.model;
      r.T_world_cam = *it->T_world_cam;
    }
    const auto v = std::find_if(ds.views.begin(), ds.views.end(), [&](const auto& x) { return x.name == name; });
    r.image = read_srgb8(v->image, ds.images.encoding);
    if (r.image.width != r.camera.width || r.image.height != r.camera.height)
      throw InputError(v->image.string() + ": " + std::to_string(r.image.width) + "x" + std::to_string(r.image.height) +
                       " pixels, but the camera is " + std::to_string(r.camera.width) + "x" + std::to_string(r.camera.height));
    refs.push_back(std::move(r));
  }
  return refs;
}

std::vector<PoseSource> resolve_poses(const EvaluateOptions& o, bool has_truth, bool has_calibration,
                                      const fs::path& calibration_file) {
  std::vector<PoseSource> p = o.poses;
  if (p.empty()) {
    if (has_calibration) p.push_back(PoseSource::kCalibration);
    if (has_truth) p.push_back(PoseSource::kTruth);
    if (p.empty())
      throw InputError(o.dataset.string() + ": neither calibration.json nor truth.json; nothing gives the views' poses");
  }
  for (PoseSource s : p) {
    if (s == PoseSource::kTruth && !has_truth)
      throw InputError((o.dataset / "truth.json").string() + ": not found; --poses truth or both needs a simulated dataset");
    if (s == PoseSource::kCalibration && !has_calibration)
      throw InputError(calibration_file.string() + ": not found; --poses calibration or both needs a calibration "
                       "(lfsim calibrate), or use --poses truth");
  }
  return p;
}

MethodScore score(const LightField& lf, const Reference& ref, Method m, PoseSource src, const EvaluateOptions& o) {
  MethodScore s;
  s.method = m;
  std::optional<TimedView> t = render_timed(lf, ref.camera, ref.T_world_cam, m, o.threads, &s.reason);
  if (!t) return s;
  const NovelView& v = t->view;
  s.render_ms = t->ms;
  s.available = true;
  s.uncovered = v.uncovered;
  const Rgb8Image img = to_srgb8(v);
  s.psnr_db = psnr(img, ref.image);
  s.ssim = ssim(img, ref.image);
  const std::string stem = std::string(pose_source_name(src)) + "-" + ref.name + "-" + method_name(m) + ".png";
  s.image = "views/" + stem;
  s.error_image = "errors/" + stem;
  write_rgb8_png(o.output / s.image, img);
  write_rgb8_png(o.output / s.error_image, error_image(img, ref.image));
  return s;
}

std::vector<MethodSummary> summarise(const std::vector<ViewScores>& views, const std::vector<Method>& methods) {
  std::vector<MethodSummary> out;
  for (std::size_t k = 0; k < methods.size(); ++k) {
    MethodSummary m;
    m.method = methods[k];
    m.available = !views.empty();
    double psnr_sum = 0;
    int finite = 0;
    for (const ViewScores& v : views) {
      const MethodScore& s = v.methods[k];
      m.available = m.available && s.available;
      if (!s.available) continue;
      if (std::isinf(s.psnr_db)) {
        ++m.identical_views;
      } else {
        psnr_sum += s.psnr_db;
        ++finite;
      }
      m.ssim_mean += s.ssim / views.size();
      m.render_ms_mean += s.render_ms / views.size();
    }
    if (m.available && finite > 0) m.psnr_mean_db = psnr_sum / finite;
    if (!m.available) m.ssim_mean = m.render_ms_mean = 0;
    out.push_back(m);
  }
  return out;
}

PoseRun run_poses(const EvaluateOptions& o, PoseSource src, const fs::path& calibration_file,
                  const std::vector<Reference>& refs, const std::vector<Method>& methods, std::optional<double>& focal_depth) {
  PoseRun run;
  run.poses = src;
  Capture cap = capture_from_dataset(o.dataset, src, src == PoseSource::kCalibration ? calibration_file : fs::path());
  std::set<std::string> held;
  for (const Reference& r : refs) held.insert(r.name);
  std::erase_if(cap.views, [&](const PosedView& v) { return held.count(v.name) > 0; });
  if (cap.views.empty())
    throw InputError(o.dataset.string() + ": no view with a usable " + pose_source_name(src) + " pose is left once the held-out views are removed");
  std::string names;
  for (const Reference& r : refs) names += (names.empty() ? "" : ", ") + r.name;
  cap.notes.push_back("held out for evaluation: " + names);
  if (src == PoseSource::kCalibration) {
    cap.gate = o.verification.is_object() ? o.verification : Json{{"type", "none"}, {"note", "no truth.json: not verified"}};
    cap.gate["enforced"] = false;  // evaluation measures; it does not gate
  }
  run.notes = cap.notes;
  BuildOptions bo;
  bo.focal_depth = focal_depth;
  run.focal_depth_reused = focal_depth.has_value() && !o.focal_depth;
  bo.threads = o.threads;
  bo.quiet = true;
  run.slab = std::string(pose_source_name(src)) + ".slab";
  const BuildReport br = build_slab(cap, o.output / run.slab, bo);
  run.build_s = br.seconds;
  if (!focal_depth) focal_depth = br.header.planes.focal_depth;  // the next build uses the same focal plane
  const LightField lf = LightField::open(o.output / run.slab);
  run.slab_info = slab_info(lf);
  // A calibration whose world frame is a tag's (no marker map): the
  // reference poses, truth's, are taken into that frame through the gauge
  // tag's truth pose (the tag is the identity in the calibration's frame).
  std::vector<Reference> in_frame = refs;
  if (src == PoseSource::kCalibration)
    if (const std::optional<formats::Truth> truth = formats::read_truth(o.dataset)) {
      const formats::Calibration cal = formats::read_calibration(calibration_file);
      if (cal.gauge.type == "tag") {
        const auto t = std::find_if(truth->tags.begin(), truth->tags.end(), [&](const auto& x) { return x.id == cal.gauge.tag; });
        if (t == truth->tags.end())
          throw InputError(calibration_file.string() + ": gauge tag " + std::to_string(cal.gauge.tag) + " is not in truth.json");
        for (Reference& r : in_frame) r.T_world_cam = t->T_world_tag.inverse() * r.T_world_cam;
        run.notes.push_back("calibration frame: gauge tag " + std::to_string(cal.gauge.tag) +
                            "; held-out truth poses taken into it");
      }
    }
  for (const Reference& ref : in_frame) {
    ViewScores vs;
    vs.view = ref.name;
    for (Method m : methods) {
      vs.methods.push_back(score(lf, ref, m, src, o));
      const MethodScore& s = vs.methods.back();
      if (!o.quiet) {
        if (s.available)
          std::fprintf(stderr, "lfsim lightfield evaluate: %s poses, %s, %s: %.2f dB, SSIM %.4f, %.1f ms\n", pose_source_name(src),
                       ref.name.c_str(), method_name(m), s.psnr_db, s.ssim, s.render_ms);
        else
          std::fprintf(stderr, "lfsim lightfield evaluate: %s: unavailable (%s)\n", method_name(m), s.reason.c_str());
      }
    }
    run.views.push_back(std::move(vs));
  }
  run.summary = summarise(run.views, methods);
  return run;
}

void calibration_loss(Evaluation& e) {
  const PoseRun *cal = nullptr, *tru = nullptr;
  for (const PoseRun& r : e.runs) (r.poses == PoseSource::kTruth ? tru : cal) = &r;
  if (!cal || !tru) return;
  for (std::size_t k = 0; k < e.methods.size(); ++k) {
    const auto& a = tru->summary[k].psnr_mean_db;
    const auto& b = cal->summary[k].psnr_mean_db;
    e.calibration_loss_db.emplace_back(e.methods[k], a && b ? std::optional<double>(*a - *b) : std::nullopt);
  }
}

}  // namespace

Evaluation evaluate(const EvaluateOptions& o) {
  if (o.output.empty()) throw InputError("lfsim lightfield evaluate: no output folder");
  const formats::Dataset ds = formats::read_dataset(o.dataset);
  if (ds.facet_count > 0)
    throw InputError(o.dataset.string() + ": a mirror-array dataset; evaluation holds out whole views of a camera array "
                     "and renders them at their truth poses, which its virtual views do not have");
  std::vector<std::string> names;
  for (const formats::ViewInfo& v : ds.views) names.push_back(v.name);
  Evaluation e;
  e.dataset = o.dataset.string();
  e.holdout = parse_holdout(o.holdout, names);
  e.methods = o.methods.empty() ? all_methods() : o.methods;
  e.verification = o.verification;
  if (o.focal_depth && !(*o.focal_depth > 0 && std::isfinite(*o.focal_depth)))
    throw InputError("--focal-depth: expected a positive depth in metres");
  const std::optional<formats::Truth> truth = formats::read_truth(o.dataset);
  const fs::path calibration_file = o.calibration.empty() ? o.dataset / "calibration.json" : o.calibration;
  std::error_code ec;
  const bool has_calibration = fs::is_regular_file(calibration_file, ec);
  const std::vector<PoseSource> poses = resolve_poses(o, truth.has_value(), has_calibration, calibration_file);
  e.reference_poses = truth ? "truth" : "calibration";
  const std::vector<Reference> refs = references(o, ds, truth, calibration_file, e.holdout);
  if (fs::exists(o.output, ec) && !fs::is_directory(o.output, ec))
    throw InputError(o.output.string() + ": exists and is not a folder");

  const bool created = !fs::exists(o.output, ec);
  try {
    fs::create_directories(o.output / "errors");
    fs::create_directories(o.output / "views");
    std::optional<double> focal_depth = o.focal_depth;
    for (PoseSource src : poses) e.runs.push_back(run_poses(o, src, calibration_file, refs, e.methods, focal_depth));
    calibration_loss(e);
    write_file_atomic(o.output / "evaluation.json", to_json(e).dump(2) + "\n");
    write_file_atomic(o.output / "evaluation.md", evaluation_markdown(e));
    write_psnr_plot(o.output / "psnr.png", e);
  } catch (...) {
    if (created) fs::remove_all(o.output, ec);
    throw;
  }
  return e;
}

}  // namespace lfsim::lightfield
