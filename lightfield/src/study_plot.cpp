// The studies' plots (study.h): a data file and a gnuplot script per plot,
// drawn as SVG and PNG by gnuplot (through lfsim_plot's driver) when it is
// installed.

#include <cmath>
#include <cstdio>

#include "lfsim/core/error.h"
#include "lfsim/lightfield/study.h"
#include "lfsim/plot/plot.h"

namespace lfsim::lightfield {

namespace fs = std::filesystem;

namespace {

// A gnuplot single-quoted string ('' is a quote inside it).
std::string quoted(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("''") : std::string(1, c);
  return out + "'";
}

std::string number(double v) {
  if (!std::isfinite(v)) return "NaN";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

std::string data_text(const Plot& p) {
  std::string out = "#";
  out += p.categories.empty() ? " x" : " category";
  for (const PlotSeries& s : p.series) out += " \"" + s.name + "\"";
  out += "\n";
  const std::size_t n = p.categories.empty() ? p.x.size() : p.categories.size();
  for (std::size_t i = 0; i < n; ++i) {
    out += p.categories.empty() ? number(p.x[i]) : "\"" + p.categories[i] + "\"";
    for (const PlotSeries& s : p.series) out += " " + (i < s.y.size() ? number(s.y[i]) : std::string("NaN"));
    out += "\n";
  }
  return out;
}

std::string script_text(const Plot& p, const fs::path& dat, const std::string& terminal, const fs::path& out) {
  std::string s = "set terminal " + terminal + "\nset output " + quoted(out.string()) + "\n";
  s += "set title " + quoted(p.title) + " noenhanced\nset xlabel " + quoted(p.xlabel) + " noenhanced\nset ylabel " +
       quoted(p.ylabel) + " noenhanced\n";
  s += "set grid\nset key outside right top noenhanced\nset datafile missing 'NaN'\n";
  std::string plot = "plot ";
  for (std::size_t k = 0; k < p.series.size(); ++k) {
    const std::string col = std::to_string(k + 2);
    plot += k ? ", '' " : quoted(dat.string()) + " ";
    if (p.categories.empty())
      plot += "using 1:" + col + " with linespoints lw 2 pt 7 title " + quoted(p.series[k].name);
    else
      plot += "using " + col + (k ? "" : ":xtic(1)") + " title " + quoted(p.series[k].name);
  }
  if (p.categories.empty()) {
    if (p.logx) s += "set logscale x 2\n";
    if (!p.x.empty()) s += "set xtics (" + [&] {
      std::string t;
      for (double x : p.x) t += (t.empty() ? "" : ", ") + number(x);
      return t;
    }() + ")\n";
  } else {
    s += "set style data histogram\nset style histogram cluster gap 1\nset style fill solid 0.8 border -1\n"
         "set boxwidth 0.9\nset xtics rotate by -30\n";
  }
  return s + plot + "\n";
}

}  // namespace

std::vector<fs::path> write_plot(const Plot& plot, const fs::path& stem, std::string* why) {
  const fs::path dat = fs::path(stem).concat(".dat");
  write_file_atomic(dat, data_text(plot));
  if (!plot::available()) {
    if (why) *why = "gnuplot not found on PATH (Debian: apt-get install gnuplot-nox); the data is in " + dat.string();
    return {};
  }
  std::vector<fs::path> written;
  const fs::path log = fs::path(stem).concat(".log");
  struct Format {
    const char* ext;
    const char* terminal;
  };
  for (const Format& f : {Format{".svg", "svg size 900,540 dynamic background rgb 'white'"},
                          Format{".png", "pngcairo size 900,540"}}) {
    const fs::path out = fs::path(stem).concat(f.ext);
    const fs::path gp = fs::path(stem).concat(std::string(f.ext) + ".gp");
    write_file_atomic(gp, script_text(plot, dat, f.terminal, out));
    try {
      plot::run_gnuplot(gp, log);
      written.push_back(out);
    } catch (const std::runtime_error& e) {
      if (why) *why = "gnuplot failed on " + gp.string() + ": " + e.what();
      std::error_code ec;
      fs::remove(out, ec);
    }
  }
  std::error_code ec;
  fs::remove(log, ec);
  return written;
}

}  // namespace lfsim::lightfield
