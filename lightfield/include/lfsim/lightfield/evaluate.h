// Evaluation against the truth (docs/lightfield.md "Evaluation"): a slab
// built from the views not held out renders every held-out view with each
// method, and the render is compared with the held-out image (PSNR, SSIM,
// an error image), per view and method, for calibrated and exact poses.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "lfsim/core/json.h"
#include "lfsim/lightfield/capture.h"
#include "lfsim/lightfield/render.h"

namespace lfsim::lightfield {

// "calibration" or "truth".
const char* pose_source_name(PoseSource poses);

// An 8-bit sRGB RGB image, interleaved, row-major: what the comparisons see.
struct Rgb8Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;  // width * height * 3
};

// A novel view's linear RGB encoded to 8-bit sRGB (srgb_encode: rounded).
Rgb8Image to_srgb8(const NovelView& view);
// An image file as the slab build decodes it (`encoding` "srgb" or "linear"
// for integer files; EXR and HDR are linear): 8-bit sRGB RGB. InputError
// naming the file when it is missing or unreadable.
Rgb8Image read_srgb8(const std::filesystem::path& image, const std::string& encoding);

// PSNR in dB of 8-bit sRGB over all pixels and all three channels:
// 10 log10(255^2 / MSE). +infinity for identical images (MSE 0).
// A novel view by method m, timed; nullopt, with the method's refusal in
// *reason, when the method cannot serve the slab (an InputError of
// render_view, e.g. depth from truth without depth layers).
struct TimedView {
  NovelView view;
  double ms = 0;
};
std::optional<TimedView> render_timed(const LightField& lf, const CameraModel& camera, const Rigid3& T_world_cam,
                                      Method m, int threads, std::string* reason);

double psnr(const Rgb8Image& a, const Rgb8Image& b);
// SSIM (Wang, Bovik, Sheikh, Simoncelli 2004) on the sRGB code values of
// each channel (L = 255, K1 = 0.01, K2 = 0.03, an 11x11 Gaussian window of
// sigma 1.5 normalised to sum 1), its map averaged over the pixels whose
// window lies inside the image (the reference implementation's 'valid'
// filtering), then the mean of the three channels. Images smaller than
// 11x11 average the map over every pixel (windows mirrored at the border).
double ssim(const Rgb8Image& a, const Rgb8Image& b);
// |a - b| * gain per channel, clamped to 255.
Rgb8Image error_image(const Rgb8Image& a, const Rgb8Image& b, int gain = 4);
// An 8-bit RGB PNG, atomically (byte-identical for identical pixels).
void write_rgb8_png(const std::filesystem::path& path, const Rgb8Image& image);

// The held-out views from a --holdout list (comma-separated; each item a
// view name, an index, an inclusive index range "a-b", or "every:N" /
// "every:N:K" for the indices K, K + N, K + 2N, ...), in dataset order.
// InputError naming the item for an unknown view or index, an empty list
// and a list that holds out every view.
std::vector<std::string> parse_holdout(const std::string& spec, const std::vector<std::string>& view_names);

struct EvaluateOptions {
  std::filesystem::path dataset;
  std::filesystem::path output;       // folder: slabs, views/, errors/, evaluation.{md,json}, psnr.png
  std::filesystem::path calibration;  // default: DATASET/calibration.json
  std::string holdout;                // the --holdout list (parse_holdout)
  std::vector<Method> methods;        // empty: all_methods()
  // Pose sources of the builds; empty: calibration and truth when the
  // dataset has both calibration.json and truth.json, else the one it has.
  std::vector<PoseSource> poses;
  std::optional<double> focal_depth;  // default: the first build's plane sweep, reused by the second
  // What the verification of the calibration against truth.json found (the
  // command line runs it; the library stays free of calib). Recorded in the
  // report and the calibrated slab's provenance, never enforced: evaluation
  // measures what a calibration costs, good or bad.
  Json verification;
  int threads = 0;  // 0: all cores
  bool quiet = false;
};

struct MethodScore {
  Method method = Method::kNearest;
  bool available = false;
  std::string reason;  // why not available (the renderer's message)
  double psnr_db = 0;  // +infinity: identical to the held-out image
  double ssim = 0;
  double render_ms = 0;
  std::uint64_t uncovered = 0;  // pixels no captured ray covered
  std::string error_image, image;  // relative to the output folder
};

struct ViewScores {
  std::string view;
  std::vector<MethodScore> methods;  // in EvaluateOptions::methods order
};

struct MethodSummary {
  Method method = Method::kNearest;
  bool available = false;
  // Means over the held-out views; views identical to the held-out image
  // (PSNR infinite) are counted in identical_views and left out of the PSNR
  // mean (nullopt when every view was identical).
  std::optional<double> psnr_mean_db;
  int identical_views = 0;
  double ssim_mean = 0, render_ms_mean = 0;
};

struct PoseRun {
  PoseSource poses = PoseSource::kTruth;
  std::string slab;  // relative to the output folder
  Json slab_info;    // slab_info() of the built slab
  bool focal_depth_reused = false;  // the focal depth the first build's sweep found, not this slab's own
  double build_s = 0;
  std::vector<std::string> notes;  // the capture's notes (views left out)
  std::vector<ViewScores> views;   // one per held-out view
  std::vector<MethodSummary> summary;
};

struct Evaluation {
  std::string dataset;
  std::string reference_poses;  // "truth", or "calibration" without truth.json
  std::vector<std::string> holdout;
  std::vector<Method> methods;
  Json verification;
  std::vector<PoseRun> runs;
  // PSNR lost to calibration error per method (mean PSNR with exact poses
  // minus with calibrated poses), when both runs were made and both means exist.
  std::vector<std::pair<Method, std::optional<double>>> calibration_loss_db;
};

// Builds, renders and compares; writes the slabs, views/<poses>-<view>-<method>.png,
// errors/<poses>-<view>-<method>.png, evaluation.md, evaluation.json and
// psnr.png into options.output. The held-out list, the pose sources and the
// output folder are checked before anything is written (InputError); when
// the folder did not exist and the evaluation fails, it is removed again.
Evaluation evaluate(const EvaluateOptions& options);

Json to_json(const Evaluation& evaluation);
std::string evaluation_markdown(const Evaluation& evaluation);
// PSNR per method as bars, one per pose source, drawn with OpenCV.
void write_psnr_plot(const std::filesystem::path& path, const Evaluation& evaluation);

}  // namespace lfsim::lightfield
