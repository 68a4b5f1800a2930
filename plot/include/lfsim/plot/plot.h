// Plots drawn by gnuplot (Debian's gnuplot-nox), so that every plot of the
// project looks alike: the report's SVGs and verify's PNGs. gnuplot runs as
// a child process on a script written to a temporary file; its data are
// written with full precision. Without gnuplot on PATH, available() is false
// and the drawing functions throw std::runtime_error naming the missing
// program and the package that provides it.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace lfsim::plot {

struct Series {
  std::string name;
  std::vector<double> x, y;
  std::vector<double> y_err;   // optional error bars (same length as y) or empty
  enum class Style { Points, LinesPoints, Lines, Bars, Steps } style = Style::LinesPoints;
  bool highlight = false;      // drawn thick in the highlight colour (a Pareto front)
};

struct Figure {
  std::string title, x_label, y_label;
  bool log_x = false, log_y = false;
  std::vector<Series> series;
  std::vector<std::string> x_tick_labels;  // for bar charts: one label per x = 0, 1, ...
  std::vector<double> h_lines;              // horizontal reference lines (thresholds)
  int width = 640, height = 400;            // pixels
};

// Points that cannot be drawn (not finite, or not positive on a log axis) are
// left out; a figure with nothing to draw is an empty frame saying "no data".
bool available();                     // gnuplot found on PATH
// The driver's primitives, for callers with scripts of their own: gnuplot's
// path on PATH (nullopt without it), and one run of it on `script` with stdin
// from /dev/null and its messages in `log` (throws std::runtime_error with
// those messages unless it exits 0).
std::optional<std::filesystem::path> gnuplot_path();
void run_gnuplot(const std::filesystem::path& script, const std::filesystem::path& log);
std::string svg(const Figure& figure);  // the SVG document as text
void write_png(const Figure& figure, const std::filesystem::path& path);  // atomically

}  // namespace lfsim::plot
