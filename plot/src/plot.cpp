// gnuplot driver (plot.h): a data file (one block per series, %.17g) and a
// script in a private temporary folder, gnuplot run on the script as a child
// process (posix_spawn, no shell), its output read back or renamed into place.
#include "lfsim/plot/plot.h"

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <optional>
#include <sstream>
#include <stdexcept>

#include "lfsim/core/json.h"

extern char** environ;

namespace lfsim::plot {

namespace fs = std::filesystem;

namespace {

std::optional<fs::path> find_gnuplot() {
  const char* path = std::getenv("PATH");
  if (!path) return std::nullopt;
  std::stringstream ss(path);
  std::string dir;
  while (std::getline(ss, dir, ':')) {
    if (dir.empty()) continue;
    const fs::path p = fs::path(dir) / "gnuplot";
    if (::access(p.c_str(), X_OK) == 0 && fs::is_regular_file(p)) return p;
  }
  return std::nullopt;
}

fs::path require_gnuplot() {
  const std::optional<fs::path> g = find_gnuplot();
  if (!g)
    throw std::runtime_error(
        "gnuplot not found on PATH: the plots need it (Debian: apt-get install gnuplot-nox)");
  return *g;
}

// A private temporary folder, removed with everything in it on destruction.
class TempDir {
 public:
  TempDir() {
    std::string tmpl = (fs::temp_directory_path() / "lfsim-plot-XXXXXX").string();
    if (!::mkdtemp(tmpl.data())) throw std::runtime_error("cannot create a temporary folder in " + tmpl);
    path_ = tmpl;
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

// A gnuplot single-quoted string ('' is a quote inside it).
std::string quoted(const std::string& s) {
  std::string out = "'";
  for (char c : s) {
    if (c == '\'') out += "''";
    else if (c == '\n' || c == '\r') out += ' ';
    else out += c;
  }
  return out + "'";
}

std::string number(double v) {
  if (!std::isfinite(v)) return "NaN";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// The palette: colour-blind friendly (Okabe-Ito), fixed order.
const char* colour(std::size_t k) {
  static const char* kColours[] = {"#0072b2", "#e69f00", "#009e73", "#cc79a7",
                                   "#56b4e9", "#d55e00", "#f0e442", "#000000"};
  return kColours[k % (sizeof kColours / sizeof kColours[0])];
}

bool plottable(const Figure& f, double x, double y) {
  if (!std::isfinite(x) || !std::isfinite(y)) return false;
  if (f.log_x && x <= 0) return false;
  if (f.log_y && y <= 0) return false;
  return true;
}

// Bars of several series side by side around each integer x.
double bar_offset(const Figure& f, std::size_t k, double* width) {
  std::size_t n = 0, index = 0;
  for (std::size_t i = 0; i < f.series.size(); ++i) {
    if (f.series[i].style != Series::Style::Bars) continue;
    if (i == k) index = n;
    ++n;
  }
  *width = 0.8 / static_cast<double>(std::max<std::size_t>(n, 1));
  return (static_cast<double>(index) - (static_cast<double>(n) - 1) / 2) * *width;
}

// One block per series (separated by two blank lines, gnuplot's `index`):
// x y [y_err]. Returns, per series, whether it holds a plottable point.
std::vector<bool> write_data(const Figure& f, const fs::path& path) {
  std::string out;
  std::vector<bool> has;
  for (std::size_t k = 0; k < f.series.size(); ++k) {
    const Series& s = f.series[k];
    if (s.x.size() != s.y.size() || (!s.y_err.empty() && s.y_err.size() != s.y.size()))
      throw std::invalid_argument("plot series '" + s.name + "': x, y and y_err differ in length");
    double width = 0;
    const double offset = s.style == Series::Style::Bars ? bar_offset(f, k, &width) : 0;
    bool any = false;
    out += "# " + s.name + "\n";
    for (std::size_t i = 0; i < s.x.size(); ++i) {
      const bool ok = plottable(f, s.x[i], s.y[i]);
      any = any || ok;
      out += number(s.x[i] + offset) + " " + (ok ? number(s.y[i]) : std::string("NaN"));
      if (!s.y_err.empty()) out += " " + number(s.y_err[i]);
      out += "\n";
    }
    if (!any) out += "NaN NaN" + std::string(s.y_err.empty() ? "" : " NaN") + "\n";
    out += "\n\n";
    has.push_back(any);
  }
  write_file_atomic(path, out);
  return has;
}

std::string plot_clause(const Figure& f, std::size_t k, const std::string& dat) {
  const Series& s = f.series[k];
  const std::string idx = " index " + std::to_string(k);
  const std::string lc = std::string(" lc rgb '") + (s.highlight ? "#d62728" : colour(k)) + "'";
  const std::string lw = s.highlight ? " lw 3" : " lw 1.5";
  const std::string title = " title " + quoted(s.name) + " noenhanced";
  const bool err = !s.y_err.empty();
  std::string c = quoted(dat) + idx;
  switch (s.style) {
    case Series::Style::Points:
      c += err ? " using 1:2:3 with yerrorbars" : " using 1:2 with points";
      return c + lc + " pt 7 ps 0.7" + title;
    case Series::Style::LinesPoints:
      c += err ? " using 1:2:3 with yerrorlines" : " using 1:2 with linespoints";
      return c + lc + lw + " pt 7 ps 0.7" + title;
    case Series::Style::Lines:
      return c + " using 1:2 with lines" + lc + lw + title;
    case Series::Style::Steps:
      return c + " using 1:2 with steps" + lc + lw + title;
    case Series::Style::Bars: {
      double width = 0;
      bar_offset(f, k, &width);
      c += " using 1:2:(" + number(width) + ") with boxes fill solid 0.7 border -1" + lc + title;
      if (err) c += ", " + quoted(dat) + idx + " using 1:2:3 with yerrorbars lc rgb '#333333' pt 0 notitle";
      return c;
    }
  }
  return c;
}

std::string script_text(const Figure& f, const std::string& terminal, const fs::path& out, const fs::path& dat) {
  std::string s = "set terminal " + terminal + "\nset output " + quoted(out.string()) + "\n";
  s += "set encoding utf8\nset datafile missing 'NaN'\nset grid lc rgb '#dddddd'\nset border lc rgb '#444444'\n";
  s += "set key outside right top noenhanced samplen 2\n";
  if (!f.title.empty()) s += "set title " + quoted(f.title) + " noenhanced\n";
  if (!f.x_label.empty()) s += "set xlabel " + quoted(f.x_label) + " noenhanced\n";
  if (!f.y_label.empty()) s += "set ylabel " + quoted(f.y_label) + " noenhanced\n";
  if (f.log_x) s += "set logscale x 10\nset format x '%g'\n";
  if (f.log_y) s += "set logscale y 10\nset format y '%g'\n";
  if (!f.x_tick_labels.empty()) {
    s += "set xtics (";
    for (std::size_t i = 0; i < f.x_tick_labels.size(); ++i)
      s += (i ? ", " : "") + quoted(f.x_tick_labels[i]) + " " + std::to_string(i);
    s += ") rotate by -30 noenhanced\n";
    s += "set xrange [-0.6:" + number(static_cast<double>(f.x_tick_labels.size()) - 0.4) + "]\n";
  }
  bool bars = false;
  for (const Series& se : f.series) bars = bars || se.style == Series::Style::Bars;
  if (bars && !f.log_y) s += "set yrange [0:*]\n";
  if (!f.h_lines.empty()) s += "set offsets 0, 0, graph 0.05, 0\n";  // a threshold never on the frame
  const std::vector<bool> has = write_data(f, dat);
  std::string plot;
  for (std::size_t k = 0; k < f.series.size(); ++k) {
    if (!has[k]) continue;
    plot += (plot.empty() ? "plot " : ", ") + plot_clause(f, k, dat.string());
  }
  // Threshold lines as constant functions, so that the y range takes them in.
  if (!plot.empty())
    for (double h : f.h_lines)
      if (std::isfinite(h) && !(f.log_y && h <= 0))
        plot += ", " + number(h) + " with lines lc rgb '#d62728' dt 2 lw 1.5 notitle";
  if (plot.empty()) {
    // Nothing to draw: an empty frame that says so.
    s += "set label 'no data' at graph 0.5, graph 0.5 center\nunset key\n";
    if (!f.log_x) s += "set xrange [0:1]\n";
    if (!f.log_y) s += "set yrange [0:1]\n";
    plot = std::string("plot ") + (f.log_y ? "[1:10][1:10] " : "") + "NaN notitle";
    if (!f.log_x && !f.log_y) plot = "plot [0:1][0:1] NaN notitle";
  }
  return s + plot + "\n";
}

std::string read_all(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Runs gnuplot on `script` with stdin from /dev/null and its messages in
// `log`; throws with those messages unless it exits 0.
void run_gnuplot(const fs::path& gnuplot, const fs::path& script, const fs::path& log) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
  posix_spawn_file_actions_adddup2(&fa, STDOUT_FILENO, STDERR_FILENO);
  std::string a0 = gnuplot.string(), a1 = script.string();
  char* argv[] = {a0.data(), a1.data(), nullptr};
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, a0.c_str(), &fa, nullptr, argv, environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) throw std::runtime_error("cannot start " + a0 + ": " + std::strerror(rc));
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) throw std::runtime_error("waiting for gnuplot failed");
  }
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0)
    throw std::runtime_error("gnuplot failed on its script: " + read_all(log));
}

// Draws `figure` with `terminal` into a file of the temporary folder and
// returns that file's path.
fs::path draw(const Figure& figure, const std::string& terminal, const TempDir& tmp, const char* ext) {
  const fs::path gnuplot = require_gnuplot();
  const fs::path dat = tmp.path() / "data.dat", gp = tmp.path() / "plot.gp", log = tmp.path() / "gnuplot.log";
  const fs::path out = tmp.path() / (std::string("plot") + ext);
  write_file_atomic(gp, script_text(figure, terminal, out, dat));
  run_gnuplot(gnuplot, gp, log);
  if (!fs::exists(out) || fs::file_size(out) == 0) throw std::runtime_error("gnuplot wrote no " + std::string(ext));
  return out;
}

std::string size(const Figure& f) {
  if (f.width < 16 || f.height < 16 || f.width > 10000 || f.height > 10000)
    throw std::invalid_argument("plot size " + std::to_string(f.width) + "x" + std::to_string(f.height) +
                                " out of range (16..10000 pixels)");
  return "size " + std::to_string(f.width) + "," + std::to_string(f.height);
}

}  // namespace

bool available() { return find_gnuplot().has_value(); }

std::optional<fs::path> gnuplot_path() { return find_gnuplot(); }

void run_gnuplot(const fs::path& script, const fs::path& log) { run_gnuplot(require_gnuplot(), script, log); }

std::string svg(const Figure& figure) {
  TempDir tmp;
  const fs::path out = draw(figure, "svg " + size(figure) + " dynamic enhanced font 'sans,11' background rgb 'white'",
                            tmp, ".svg");
  return read_all(out);
}

void write_png(const Figure& figure, const fs::path& path) {
  TempDir tmp;
  const fs::path out = draw(figure, "pngcairo " + size(figure) + " enhanced font 'sans,10' background rgb 'white'",
                            tmp, ".png");
  write_file_atomic(path, read_all(out));
}

}  // namespace lfsim::plot
