// Light-field studies (`lfsim bench lightfield`, docs/lightfield.md
// "Benchmarks: lfsim bench lightfield"): a posed capture, or a subset of its
// views, built into a slab and rendered to reference views with each method,
// scored against the references' exact images (PSNR over every pixel and
// over the covered ones, SSIM, coverage, render time); the sub-grids the
// studies take from one dense capture; the plots, drawn by gnuplot.
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "lfsim/core/camera.h"
#include "lfsim/core/json.h"
#include "lfsim/core/transform.h"
#include "lfsim/lightfield/capture.h"
#include "lfsim/lightfield/evaluate.h"
#include "lfsim/lightfield/render.h"

namespace lfsim::lightfield {

// What a render is compared with: an exact image at a pose.
struct StudyReference {
  std::string name;
  CameraModel camera;
  Rigid3 T_world_cam = Rigid3::Identity();
  Rgb8Image image;
  // The pose (and image) of a captured view: a consistency check, kept out
  // of the novel-view means.
  bool captured = false;
  // Optional, one byte per pixel (non-zero: inside): a region the renders
  // are also scored over, e.g. another capture's coverage, so that two
  // captures can be compared on the same pixels.
  std::vector<std::uint8_t> footprint;
};

struct StudyScore {
  Method method = Method::kQuadrilinear;
  bool available = false;
  std::string reason;          // why not (the renderer's message)
  double psnr_db = 0;          // every pixel; +infinity: identical
  double psnr_covered_db = 0;  // the pixels captured rays cover; +infinity: identical there (or none covered)
  double ssim = 0;
  std::optional<double> psnr_footprint_db;  // over the reference's footprint, when it has one
  double coverage = 0;         // fraction of the pixels covered by captured rays
  double render_ms = 0;
  std::vector<std::uint8_t> coverage_mask;  // the render's (255 covered, 0 filled); not in to_json
};

struct StudyMethodSummary {
  Method method = Method::kQuadrilinear;
  bool available = false;
  // Means over the novel (not captured) references; PSNR means leave out
  // identical images (+infinity) and are +infinity when all were, nullopt
  // when there were none. captured_psnr_db: the same over the captured ones.
  std::optional<double> psnr_db, psnr_covered_db, psnr_footprint_db, captured_psnr_db;
  double ssim = 0, coverage = 0, render_ms = 0;
};

struct StudyRun {
  std::string label;                // e.g. "N=9", "spacing 0.04 m", "grid / calibration"
  Json params = Json::object();     // what varies: views, spacing_m, design, poses, ...
  std::vector<std::string> views;   // the captured views the slab holds
  std::uint64_t captured_pixels = 0;
  double focal_depth = 0, build_s = 0;
  std::vector<std::string> references;          // names, in the order of scores
  std::vector<std::vector<StudyScore>> scores;  // [reference][method]
  std::vector<StudyMethodSummary> summary;      // one per method
};

// The views of `capture` named in `names`, in capture order; InputError
// naming the first name the capture does not hold.
Capture subset_capture(const Capture& capture, const std::vector<std::string>& names);

// The grid indices (row, column) of an n_rows x n_columns sub-grid with
// `stride` between neighbours whose centre is the centre of a dense
// rows x columns grid. InputError when it does not fit or cannot be
// centred (the centre of an even sub-grid must fall halfway between two
// dense points: stride even for odd dense sizes).
std::vector<std::array<int, 2>> centred_subgrid(int rows, int columns, int n_rows, int n_columns, int stride);

// PSNR (as psnr()) over the pixels whose mask is non-zero; +infinity when
// they are identical or the mask is empty.
double psnr_masked(const Rgb8Image& a, const Rgb8Image& b, const std::vector<std::uint8_t>& mask);

struct StudyRunOptions {
  std::vector<Method> methods;        // empty: all_methods()
  std::optional<double> focal_depth;  // default: the build's plane sweep
  int threads = 0;
  std::filesystem::path image_dir;    // when set: <image_prefix><reference>-<method>.png written there
  std::string image_prefix;
};

// Builds `capture` into `slab` (kept: the caller removes it) and scores
// every method on every reference.
StudyRun run_study(const Capture& capture, const std::filesystem::path& slab, const std::vector<StudyReference>& references,
                   const StudyRunOptions& options);

// PSNRs of identical images (+infinity) are written as the string "inf".
Json to_json(const StudyRun& run);
// "12.34", "inf" for +infinity, "-" for nullopt.
std::string format_db(const std::optional<double>& db);

// ---- plots (gnuplot) -------------------------------------------------------
struct PlotSeries {
  std::string name;
  std::vector<double> y;  // one per x (or per category); NaN: no point
};

struct Plot {
  std::string title, xlabel, ylabel;
  std::vector<double> x;                // numeric abscissae (lines and points)
  std::vector<std::string> categories;  // or: categories (clustered bars); x is then ignored
  bool logx = false;
  std::vector<PlotSeries> series;
};

// The plot as `stem`.svg and `stem`.png (the data and scripts as
// `stem`.dat, `stem`.svg.gp and `stem`.png.gp beside them, to redraw it).
// Returns the files written, or an empty list and `why` when gnuplot is
// absent or failed; never throws for that.
std::vector<std::filesystem::path> write_plot(const Plot& plot, const std::filesystem::path& stem, std::string* why);

}  // namespace lfsim::lightfield
