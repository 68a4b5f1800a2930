// The report's pieces that are not sweeps or the writer (report.h): tables
// and their Pareto front, the options, the progress bar, the machine
// description, and run_report, which runs the sweeps in order.
#include "lfsim/report/report.h"

#include <sched.h>
#include <sys/resource.h>
#include <sys/utsname.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <ctime>
#include <fstream>
#include <mutex>
#include <numeric>
#include <stdexcept>
#include <thread>

#include <hwy/targets.h>
#include <tbb/global_control.h>

#include "lfsim/core/error.h"

namespace lfsim::report {

namespace fs = std::filesystem;

namespace {

const std::vector<std::string>& sweep_ids() {
  static const std::vector<std::string> ids{"rendering", "calibration", "detection", "lightfield", "stability"};
  return ids;
}

bool finite_number(const Json& v, double* out) {
  if (!v.is_number()) return false;
  *out = v.get<double>();
  return std::isfinite(*out);
}

std::string format_seconds(double s) {
  char buf[32];
  if (!std::isfinite(s) || s < 0) return "?";
  const long t = std::lround(s);
  if (t >= 3600) std::snprintf(buf, sizeof buf, "%ldh%02ldm", t / 3600, (t / 60) % 60);
  else if (t >= 60) std::snprintf(buf, sizeof buf, "%ldm%02lds", t / 60, t % 60);
  else std::snprintf(buf, sizeof buf, "%lds", t);
  return buf;
}

}  // namespace

int Table::column(const std::string& key) const {
  for (std::size_t i = 0; i < columns.size(); ++i)
    if (columns[i].key == key) return static_cast<int>(i);
  return -1;
}

std::vector<std::size_t> pareto_front(const Table& table, const std::string& x, const std::string& y) {
  const int cx = table.column(x), cy = table.column(y);
  if (cx < 0 || cy < 0) throw std::invalid_argument("pareto_front: no column '" + (cx < 0 ? x : y) + "'");
  std::vector<std::size_t> candidates;
  std::vector<std::pair<double, double>> xy(table.rows.size());
  for (std::size_t i = 0; i < table.rows.size(); ++i) {
    double vx = 0, vy = 0;
    if (finite_number(table.rows[i][cx], &vx) && finite_number(table.rows[i][cy], &vy)) {
      xy[i] = {vx, vy};
      candidates.push_back(i);
    }
  }
  std::vector<std::size_t> front;
  for (std::size_t i : candidates) {
    bool dominated = false;
    for (std::size_t j : candidates) {
      if (j == i) continue;
      const bool no_worse = xy[j].first <= xy[i].first && xy[j].second <= xy[i].second;
      const bool better = xy[j].first < xy[i].first || xy[j].second < xy[i].second;
      // Equal points: the first in row order stays on the front.
      const bool twin = xy[j] == xy[i] && j < i;
      if ((no_worse && better) || twin) {
        dominated = true;
        break;
      }
    }
    if (!dominated) front.push_back(i);
  }
  return front;
}

std::optional<std::size_t> cheapest_within(const Table& table, const std::string& cost, const std::string& error,
                                           double target) {
  const int cc = table.column(cost), ce = table.column(error);
  if (cc < 0 || ce < 0)
    throw std::invalid_argument("cheapest_within: no column '" + (cc < 0 ? cost : error) + "'");
  std::optional<std::size_t> best;
  double best_cost = 0;
  for (std::size_t i = 0; i < table.rows.size(); ++i) {
    double c = 0, e = 0;
    if (!finite_number(table.rows[i][cc], &c) || !finite_number(table.rows[i][ce], &e)) continue;
    if (e > target) continue;
    if (!best || c < best_cost) {
      best = i;
      best_cost = c;
    }
  }
  return best;
}

void ReportOptions::check() const {
  if (out.empty()) throw InputError("report: the output folder (-o FOLDER) is empty");
  if (threads < 0) throw InputError("report: --threads must be 0 (all cores) or positive, not " + std::to_string(threads));
  for (const std::string& id : only)
    if (std::find(sweep_ids().begin(), sweep_ids().end(), id) == sweep_ids().end())
      throw InputError("report: --only '" + id +
                       "' is not a sweep (expected rendering, calibration, detection, lightfield or stability)");
  if (rig && rig->empty()) throw InputError("report: --rig is empty (expected a rig file or a built-in rig name)");
  if (fs::exists(out) && !fs::is_directory(out))
    throw InputError("report: " + out.string() + " exists and is not a folder");
}

// ---------------------------------------------------------------------------
// Progress

struct Progress::State {
  bool quiet = false, tty = false;
  int total = 0, done = 0;
  std::string sweep;
  std::vector<std::pair<std::string, double>> plan;
  int current = -1;  // the running sweep's index in plan (-1: not in it)
  double sweep_start = 0;
  int sweep_total = 0, sweep_done = 0;
  double finished_s = 0, finished_share = 0;  // the planned sweeps done so far
  std::chrono::steady_clock::time_point start = std::chrono::steady_clock::now();
  std::mutex mutex;
  bool drawn = false;
};

Progress::Progress(bool quiet) : state_(std::make_shared<State>()) {
  state_->quiet = quiet;
  state_->tty = ::isatty(STDERR_FILENO) == 1;
}

double Progress::elapsed_s() const {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - state_->start).count();
}

void Progress::plan(const std::vector<std::pair<std::string, double>>& shares) {
  std::lock_guard<std::mutex> lock(state_->mutex);
  state_->plan = shares;
}

void Progress::add_work(int units, const std::string& sweep) {
  const double elapsed = elapsed_s();
  std::lock_guard<std::mutex> lock(state_->mutex);
  State& s = *state_;
  if (sweep != s.sweep) {  // the previous sweep ended
    if (s.current >= 0) {
      s.finished_s += elapsed - s.sweep_start;
      s.finished_share += s.plan[s.current].second;
    }
    s.current = -1;
    for (std::size_t i = 0; i < s.plan.size(); ++i)
      if (s.plan[i].first == sweep) s.current = static_cast<int>(i);
    s.sweep_start = elapsed;
    s.sweep_total = s.sweep_done = 0;
  }
  s.total += std::max(units, 0);
  s.sweep_total += std::max(units, 0);
  s.sweep = sweep;
}

double planned_remaining_s(const std::vector<std::pair<std::string, double>>& plan, int current, double in_sweep,
                           int sweep_done, int sweep_total, double finished_s, double finished_share) {
  LFSIM_CHECK(current >= 0 && current < static_cast<int>(plan.size()));
  const double share = std::max(plan[current].second, 1e-9);
  const int left = std::max(sweep_total - sweep_done, 0);
  const double mean_left = sweep_done > 0 ? in_sweep / sweep_done * left : 0;
  const double rate = finished_share > 0 ? finished_s / finished_share : (in_sweep + mean_left) / share;
  const double current_left = left == 0 ? 0 : std::max(mean_left, share * rate - in_sweep);
  double later = 0;
  for (std::size_t i = current + 1; i < plan.size(); ++i) later += plan[i].second;
  return current_left + later * rate;
}

void Progress::step(const std::string& what) {
  const double elapsed = elapsed_s();
  std::lock_guard<std::mutex> lock(state_->mutex);
  State& s = *state_;
  ++s.done;
  ++s.sweep_done;
  if (s.quiet) return;
  const int total = std::max(s.total, s.done);
  const bool planned = s.current >= 0;
  const double eta = planned ? planned_remaining_s(s.plan, s.current, elapsed - s.sweep_start, s.sweep_done,
                                                   s.sweep_total, s.finished_s, s.finished_share)
                             : elapsed / s.done * (total - s.done);
  const std::string tail = s.sweep + ": " + what + "  elapsed " + format_seconds(elapsed) + ", about " +
                           format_seconds(eta) + " left";
  if (s.tty) {
    constexpr int kWidth = 30;
    // Planned: the bar is the share of the expected time done.
    const int filled = planned   ? static_cast<int>(kWidth * elapsed / std::max(elapsed + eta, 1e-9))
                       : total ? kWidth * s.done / total
                               : kWidth;
    std::string bar(filled, '#');
    bar.resize(kWidth, '-');
    std::string line = "[" + bar + "] " + std::to_string(s.done) + "/" + std::to_string(total) + " " + tail;
    if (line.size() > 150) line.resize(150);
    std::fprintf(stderr, "\r\033[K%s", line.c_str());
    s.drawn = true;
  } else {
    // The process's CPU time (every thread) so far: on a shared machine the
    // wall time says little, the CPU time what the work costs.
    rusage ru{};
    getrusage(RUSAGE_SELF, &ru);
    const double cpu = static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
                       1e-6 * static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec);
    std::fprintf(stderr, "report %d/%d %s (cpu %.1f s)\n", s.done, total, tail.c_str(), cpu);
  }
  std::fflush(stderr);
}

void Progress::finish() {
  std::lock_guard<std::mutex> lock(state_->mutex);
  if (state_->drawn) std::fprintf(stderr, "\n");
  state_->drawn = false;
}

// ---------------------------------------------------------------------------
// Machine

namespace {

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("model name", 0) == 0) {
      const std::size_t colon = line.find(':');
      if (colon != std::string::npos) {
        std::string v = line.substr(colon + 1);
        v.erase(0, v.find_first_not_of(" \t"));
        return v;
      }
    }
  }
  return "unknown";
}

std::string os_name() {
  std::string pretty;
  std::ifstream in("/etc/os-release");
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("PRETTY_NAME=", 0) == 0) {
      pretty = line.substr(12);
      pretty.erase(std::remove(pretty.begin(), pretty.end(), '"'), pretty.end());
    }
  struct utsname u {};
  std::string kernel;
  if (::uname(&u) == 0) kernel = std::string(u.sysname) + " " + u.release + " " + u.machine;
  if (pretty.empty()) return kernel;
  return kernel.empty() ? pretty : pretty + " (" + kernel + ")";
}

int usable_cores() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (::sched_getaffinity(0, sizeof set, &set) == 0) return CPU_COUNT(&set);
  return static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
}

std::string utc_now() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  ::gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

}  // namespace

std::string best_simd_target() {
  // Targets are bits, better ones lower: the lowest bit both compiled in
  // and supported by this processor is the one Highway's dispatch picks.
  const std::int64_t usable = hwy::SupportedTargets() & static_cast<std::int64_t>(HWY_TARGETS);
  if (usable == 0) return "none";
  return hwy::TargetName(usable & -usable);
}

Json Machine::to_json() const {
  return Json{{"processor", processor}, {"cores", cores},     {"simd", simd}, {"lfsim_version", lfsim_version},
              {"build_type", build_type}, {"date", date}, {"os", os}};
}

Machine describe_machine() {
  Machine m;
  m.processor = cpu_model();
  m.cores = usable_cores();
  m.simd = best_simd_target();
  m.lfsim_version = LFSIM_VERSION;
  m.build_type = LFSIM_BUILD_TYPE;
  m.date = utc_now();
  m.os = os_name();
  return m;
}

// ---------------------------------------------------------------------------
// run_report

Sweep sweep_from_rows(std::string id, std::string title, std::string intro, std::vector<Column> columns,
                      std::vector<std::vector<Json>> rows) {
  Sweep s;
  s.id = std::move(id);
  s.title = std::move(title);
  s.intro = std::move(intro);
  s.table.columns = std::move(columns);
  for (std::vector<Json>& r : rows) {
    if (r.size() != s.table.columns.size())
      throw std::invalid_argument("sweep_from_rows: a row's length differs from the columns'");
    for (Json& v : r)
      if (v.is_number_float() && !std::isfinite(v.get<double>())) v = nullptr;
  }
  s.table.rows = std::move(rows);
  return s;
}

namespace {

std::string title_of(const std::string& id) {
  if (id == "rendering") return "Rendering: relMSE against render time";
  if (id == "calibration") return "Simulation to calibration: error against simulation time";
  if (id == "detection") return "Detection: time per image against corner and pose error";
  if (id == "lightfield") return "Light field: novel-view PSNR against time per view";
  return "Numerical stability: the hard cases";
}

// Each sweep's expected wall time in seconds on the 2-core development
// machine when quiet (docs/report.md, "How long it takes"): the progress
// bar's plan, so that its remaining time covers the sweeps still to come.
double expected_seconds(const std::string& id, bool quick) {
  struct Share {
    const char* id;
    double quick, full;
  };
  static const Share shares[] = {{"rendering", 6, 120}, {"calibration", 18, 1750}, {"detection", 4, 80},
                                 {"lightfield", 6, 150}, {"stability", 8, 8}};
  for (const Share& s : shares)
    if (id == s.id) return quick ? s.quick : s.full;
  return 1;
}

Sweep run_one(const std::string& id, const SweepContext& ctx) {
  if (id == "rendering") return run_rendering_sweep(ctx);
  if (id == "calibration") return run_calibration_sweep(ctx);
  if (id == "detection") return run_detection_sweep(ctx);
  if (id == "lightfield") return run_lightfield_sweep(ctx);
  return run_stability_sweep(ctx);
}

}  // namespace

std::filesystem::path run_report(const ReportOptions& options) {
  options.check();
  fs::create_directories(options.out / "work");
  std::optional<tbb::global_control> limit;
  if (options.threads > 0) limit.emplace(tbb::global_control::max_allowed_parallelism, options.threads);
  Machine machine = describe_machine();
  if (options.threads > 0) machine.cores = std::min(machine.cores, options.threads);
  Progress progress(options.quiet);
  std::vector<std::string> ids;
  std::vector<std::pair<std::string, double>> plan;
  for (const std::string& id : sweep_ids())
    if (options.only.empty() || std::find(options.only.begin(), options.only.end(), id) != options.only.end()) {
      ids.push_back(id);
      plan.emplace_back(id, expected_seconds(id, options.quick));
    }
  progress.plan(plan);
  std::vector<Sweep> sweeps;
  for (const std::string& id : ids) {
    const fs::path work = options.out / "work" / id;
    fs::create_directories(work);
    const SweepContext ctx{options, work, progress};
    const double t0 = progress.elapsed_s();
    try {
      sweeps.push_back(run_one(id, ctx));
    } catch (const std::exception& e) {
      Sweep failed;
      failed.id = id;
      failed.title = title_of(id);
      failed.notes.push_back(std::string("This sweep did not run to the end: ") + e.what());
      sweeps.push_back(std::move(failed));
    }
    sweeps.back().notes.push_back("Sweep wall time: " + format_seconds(progress.elapsed_s() - t0) + ".");
  }
  progress.finish();
  return write_report(sweeps, machine, options);
}

}  // namespace lfsim::report
