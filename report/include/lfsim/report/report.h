// `lfsim report`: speed against error, as one generated report. Each sweep
// runs one family of settings (rendering, simulation -> calibration,
// detection, light field, numerical stability) and returns a Sweep: a table
// with every number, the plots to draw from it (error against time, with its
// Pareto front), pictures, and sentences that say what to choose for a given
// accuracy. write_report turns the sweeps into one self-contained HTML file
// (plots and pictures inline, no network) and a JSON file with every number.
#pragma once

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "lfsim/core/json.h"

namespace lfsim::report {

// One column of a sweep's table. `key` names the value in report.json.
struct Column {
  std::string key;
  std::string title;  // as shown in the HTML table
  std::string unit;   // "s", "px", "mm", "deg", "dB", "" (none)
};

// Rows hold numbers, strings, booleans or null (a value that does not exist,
// never NaN), one per column in column order.
struct Table {
  std::vector<Column> columns;
  std::vector<std::vector<Json>> rows;
  int column(const std::string& key) const;  // index, or -1
};

// A plot of one table column against another: one series per distinct value
// of `series` (empty: one series), points joined in row order. `pareto`
// draws the front of rows that no other row beats in both x and y (both
// minimised).
struct PlotSpec {
  std::string id;     // unique in the report, used for file names
  std::string title;
  std::string x, y;   // column keys
  std::string series; // column key, or empty
  bool log_x = false, log_y = false;  // set where the data span decades
  bool pareto = true;
  // Only the rows whose `filter` column reads `filter_value` (as the HTML
  // table shows it), e.g. one scene of a table of several; empty: all rows.
  std::string filter, filter_value;
};

// A picture shown in a strip under the sweep (overlay thumbnails, error
// images). Embedded in the HTML as base64; `path` is read when the report is
// written, so it must exist until then.
struct Picture {
  std::filesystem::path path;  // PNG or JPEG
  std::string caption;
};

struct Sweep {
  std::string id;      // "rendering", "calibration", "detection", "lightfield", "stability"
  std::string title;
  std::string intro;   // one paragraph: what was varied, on what, measured how
  Table table;
  std::vector<PlotSpec> plots;
  std::vector<Picture> pictures;
  // "For a translation median of 0.01 mm on tagroom-grid, use direct at 64 spp: 4.2 s per view."
  std::vector<std::string> recommendations;
  std::vector<std::string> notes;  // cells left out and why, warnings
};

// Where it runs: never mixed with figures from another machine.
struct Machine {
  std::string processor;     // model name
  int cores = 0;             // hardware threads the run may use
  std::string simd;          // the SIMD target the batched kernels picked (e.g. "AVX2")
  std::string lfsim_version;
  std::string build_type;    // CMAKE_BUILD_TYPE of this binary
  std::string date;          // ISO 8601, UTC
  std::string os;
  Json to_json() const;
};
Machine describe_machine();
// Highway's name of the best SIMD target both compiled in and supported here.
std::string best_simd_target();

// Progress over the whole report: each sweep declares its units of work up
// front (add_work), then reports each finished unit with its wall time; the
// bar shows done/total and the expected remaining time from the mean time per
// unit so far. Draws on stderr only when it is a terminal and not quiet.
// With a plan (the sweeps to come and their expected shares of the time) the
// remaining time covers the sweeps not started yet as well: the current
// sweep's rest (the larger of its mean time per unit times its units left
// and its share less its time so far), plus the later sweeps' shares, all
// shares scaled by how long the finished sweeps took against theirs (or, in
// the first sweep, by how long it is heading to take).
class Progress {
 public:
  explicit Progress(bool quiet);
  // Sweep ids in the order they will run, each with its expected share
  // (seconds on the reference machine; only the ratios matter).
  void plan(const std::vector<std::pair<std::string, double>>& shares);
  void add_work(int units, const std::string& sweep);
  void step(const std::string& what);  // one unit done
  void finish();
  double elapsed_s() const;
 private:
  struct State;
  std::shared_ptr<State> state_;
};

// The remaining time Progress shows for a planned report: `plan` the sweeps'
// expected shares in order, `current` the running sweep's index in it,
// `in_sweep_s` its time so far, `sweep_done` / `sweep_total` its units,
// `finished_s` the time the sweeps before it took and `finished_share` their
// shares' sum.
double planned_remaining_s(const std::vector<std::pair<std::string, double>>& plan, int current, double in_sweep_s,
                           int sweep_done, int sweep_total, double finished_s, double finished_share);

struct ReportOptions {
  bool quick = false;                  // <= 5 min on 2 cores; the full report <= 1 h
  std::optional<std::string> rig;      // a rig file or built-in rig instead of the built-in set
  std::filesystem::path out;           // folder: report.html, report.json, work/ (datasets, images)
  int threads = 0;                     // 0 = all cores
  std::uint64_t seed = 1;
  bool quiet = false;
  std::vector<std::string> only;       // sweep ids to run; empty = all
  void check() const;                  // InputError for impossible values
};

struct SweepContext {
  const ReportOptions& options;
  std::filesystem::path work;          // scratch folder of this sweep inside out/work
  Progress& progress;
};

Sweep run_rendering_sweep(const SweepContext& ctx);
Sweep run_calibration_sweep(const SweepContext& ctx);
Sweep run_detection_sweep(const SweepContext& ctx);
Sweep run_lightfield_sweep(const SweepContext& ctx);
Sweep run_stability_sweep(const SweepContext& ctx);

// Rows of `table` on the Pareto front of (x, y), both minimised; rows whose x
// or y is not a finite number are left out. Indices in row order.
std::vector<std::size_t> pareto_front(const Table& table, const std::string& x, const std::string& y);

// The cheapest row (by `cost`) whose `error` is at most `target`, or nullopt.
std::optional<std::size_t> cheapest_within(const Table& table, const std::string& cost,
                                           const std::string& error, double target);

// Writes report.html and report.json into `out` (atomically: each file is
// written to a temporary name and renamed). Returns the HTML file's path.
std::filesystem::path write_report(const std::vector<Sweep>& sweeps, const Machine& machine,
                                   const ReportOptions& options);

// A sweep built from given rows (e.g. `lfsim demo` handing over the figures it
// measured): non-finite numbers become null. Add plots, recommendations and
// notes to the result as needed.
Sweep sweep_from_rows(std::string id, std::string title, std::string intro, std::vector<Column> columns,
                      std::vector<std::vector<Json>> rows);

// Runs the sweeps options.only names (all by default) and writes the report.
std::filesystem::path run_report(const ReportOptions& options);

}  // namespace lfsim::report
