// The images' tone curve checked against the tags' edges (docs/calibration.md
// "Encoding check"): dataset.json images.encoding says how code values map
// to linear intensity, and edge refinement (refine.h) is only unbiased on a
// correctly linearised image. Across a printed black-white edge such an
// image holds the pixel filter / blur integrated against a step, symmetric
// about the edge, so the profile's area edge (refinement's estimate) is the
// edge. A wrong tone curve moves every edge towards its dark or bright side.
// Two measures per candidate curve:
//  - edge bias (decisive): the shift common to every black-white cell
//    boundary of a tag's printed pattern against where the detected quad's
//    homography puts it (black cells narrower or wider than printed);
//  - profile asymmetry A = crossing - area edge
//    = integral_0^w [f(c + s) + f(c - s) - 1] ds of each side's edge spread
//    function (f normalised between its plateaus, c its mid-level
//    crossing): the integrated odd part; weaker and blur-dependent.
// The curve with the smaller |edge bias| is the likely encoding.
//
// Internal interface of lfsim_calib (calibrate.cpp and
// tests/calib/encoding_test.cpp); not part of the library's public API.
#pragma once

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "lfsim/calib/dataset.h"
#include "lfsim/calib/types.h"

namespace lfsim::calib {

// The tone curves compared: the two of dataset.json, and a plain 2.2 power
// (what many cameras and other renderers write without saying so; close to
// sRGB except in the shadows).
enum class ToneCurve { kSrgb, kLinear, kGamma22 };
constexpr std::array<ToneCurve, 3> kToneCurves = {ToneCurve::kSrgb, ToneCurve::kLinear, ToneCurve::kGamma22};
const char* tone_curve_name(ToneCurve c);  // "srgb", "linear", "gamma2.2"

// An image's code values as stored (8 or 16 bit, grey, RGB or RGBA;
// interleaved R, G, B in that order), before any tone curve.
struct CodeImage {
  int width = 0, height = 0, channels = 1, bits = 8;
  std::vector<std::uint16_t> codes;
};
// The codes of a decoded image (read_dataset_image; `path` names it in an
// InputError), and of a file read with read_dataset_image.
CodeImage codes_of(const cv::Mat& decoded, const std::filesystem::path& path);
CodeImage load_codes(const std::filesystem::path& path);
// Linear luminance (Rec. 709 weights on linear R, G, B) of every pixel under `curve`,
// codes normalised to [0, 1] first. An affine map of the codes (a black
// level, a gain) does not change a profile normalised between its plateaus,
// so "linear" needs no black level here.
std::vector<float> linearise(const CodeImage& image, ToneCurve curve);

struct EncodingCheckOptions {
  int max_views = 6;             // views sampled, spread evenly over the dataset
  int max_tags = 120;            // refined detections measured in all
  int threads = 0;               // views decoded and measured in parallel (0: all cores)
  double min_side_px = 10;       // shorter sides: no profile asymmetry
  int min_boundaries = 24;       // cell boundaries a tag needs for its edge bias
  // Tags needed before the check says anything (each tag gives one edge
  // bias, so this is the sample size of the pooled value).
  int min_tags = 4;
  // A declared encoding is contradicted when the likely one's edge bias is
  // smaller by more than z_margin standard errors of the difference and by
  // at least floor_px. Measured (docs/calibration.md "Encoding check"): the
  // right curve's |bias| stays below 0.02 px, the wrong one's is 0.1-0.6 px.
  double z_margin = 6;
  double floor_px = 0.05;
};

// What the check measures under one tone curve.
struct CurveMeasures {
  ToneCurve curve = ToneCurve::kSrgb;
  // Edge bias: the shift (px, along dark -> bright) common to every
  // black-white boundary of the tags' printed patterns, against the
  // positions the detected quad predicts for them (a correctly linearised
  // image has none: for a symmetric blur the area edge is the edge).
  // < 0: black cells look narrower, white ones wider.
  double bias_px = 0, bias_stderr_px = 0;
  // Profile asymmetry A (encoding_check.h's header comment) of the quad's
  // sides; a weaker, blur-dependent measure, reported beside the bias.
  double asymmetry_px = 0, asymmetry_stderr_px = 0;
};

struct EncodingCheck {
  std::string declared;  // images.encoding as dataset.json states it ("srgb", "linear", "auto")
  int views = 0, tags = 0, sides = 0;
  std::vector<CurveMeasures> curves;  // in kToneCurves order; empty: nothing measured
  // The declarable encoding ("srgb" or "linear") with the smaller |edge
  // bias|; empty when fewer than min_tags tags were measured.
  std::string likely;
  // The declared encoding ("srgb" or "linear") is clearly contradicted by
  // the images: likely differs and the margin test passes.
  bool contradicted = false;
  std::string summary;  // one line: the measures, for the note and the terminal
};

// Per-tag edge biases and per-side profile asymmetries, one vector per
// curve of kToneCurves.
struct EdgeSamples {
  std::array<std::vector<double>, 3> tag_bias, side_asymmetry;
};

// Per-side profile asymmetry A (px) of one quad's sides (corners in OpenCV
// pixels, detection order), one vector per curve (a side enters all or
// none). Sides too short, too faint, off the image or within a few degrees
// of a pixel row or column are skipped.
std::array<std::vector<double>, 3> side_asymmetries(const std::array<std::vector<float>, 3>& linear, int width,
                                                    int height, const std::array<Vec2, 4>& corners,
                                                    const EncodingCheckOptions& options);

// Edge bias of one detection per curve: the area edge of every black-white
// boundary of its printed pattern (tag_pattern) at 30, 50 and 70 % of the
// boundary, against its position through the quad's homography, fitted as
// one common shift plus one offset per quad side (the quad's own sides are
// located under the declared curve, so each may be shifted). nullopt: too
// few boundaries measured.
std::optional<std::array<double, 3>> tag_edge_bias(const std::array<std::vector<float>, 3>& linear, int width,
                                                   int height, const TagDetection& detection,
                                                   const EncodingCheckOptions& options);

// Both measures of one detection appended to `samples`.
void measure_detection(const std::array<std::vector<float>, 3>& linear, int width, int height,
                       const TagDetection& detection, const EncodingCheckOptions& options, EdgeSamples* samples);

// Pools the samples (20 % trimmed means; standard errors from the median
// absolute deviation) and decides (likely, contradicted) for `declared`.
EncodingCheck decide_encoding(const std::string& declared, const EdgeSamples& samples,
                              const EncodingCheckOptions& options);

// The check on a dataset: the refined detections of up to max_views views
// (their images from `images` when given, else read as codes), decided
// against dataset.images.encoding.
EncodingCheck check_encoding(const Dataset& dataset, const std::vector<ViewDetections>& detections,
                             const EncodingCheckOptions& options, ViewImages* images = nullptr);

// The warning for a contradicted encoding (empty otherwise), naming where
// it was declared (`source`: "dataset.json images.encoding", "--encoding"),
// the likely encoding and the measured figures.
std::string encoding_warning(const EncodingCheck& check, const std::string& source);

}  // namespace lfsim::calib
