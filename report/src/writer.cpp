// write_report (report.h): report.html, one self-contained file (CSS inline,
// plots as inline SVG drawn by gnuplot, pictures as base64 data URIs, no
// external reference), written as well-formed XHTML-compatible markup, and
// report.json with every number.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <map>
#include <sstream>

#include <Eigen/Core>
#include <opencv2/core/version.hpp>
#include <tbb/version.h>

#include "lfsim/core/error.h"
#include "lfsim/plot/plot.h"
#include "lfsim/report/report.h"

namespace lfsim::report {

namespace fs = std::filesystem;

namespace {

std::string escape(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      case '\'': out += "&#39;"; break;
      default: out += c;
    }
  }
  return out;
}

std::string base64(const std::string& bytes) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = (static_cast<unsigned char>(bytes[i]) << 16) | (static_cast<unsigned char>(bytes[i + 1]) << 8) |
                       static_cast<unsigned char>(bytes[i + 2]);
    out += k[(v >> 18) & 63];
    out += k[(v >> 12) & 63];
    out += k[(v >> 6) & 63];
    out += k[v & 63];
  }
  if (i < bytes.size()) {
    unsigned v = static_cast<unsigned char>(bytes[i]) << 16;
    if (i + 1 < bytes.size()) v |= static_cast<unsigned char>(bytes[i + 1]) << 8;
    out += k[(v >> 18) & 63];
    out += k[(v >> 12) & 63];
    out += i + 1 < bytes.size() ? k[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read " + p.string());
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::string cell_text(const Json& v) {
  if (v.is_null()) return "\u2014";
  if (v.is_boolean()) return v.get<bool>() ? "yes" : "no";
  if (v.is_number_integer() || v.is_number_unsigned()) return v.dump();
  if (v.is_number()) {
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.4g", v.get<double>());
    return buf;
  }
  if (v.is_string()) return v.get<std::string>();
  return v.dump();
}

std::string header_text(const Column& c) { return c.unit.empty() ? c.title : c.title + " (" + c.unit + ")"; }

// An SVG document from gnuplot made fit to sit inside the HTML: no XML
// prolog or doctype, no namespace URLs (HTML's parser supplies them), every
// id and reference prefixed so that several plots on one page never share one.
std::string inline_svg(std::string svg, const std::string& prefix) {
  const std::size_t start = svg.find("<svg");
  if (start == std::string::npos) throw std::runtime_error("gnuplot's SVG has no <svg> element");
  svg.erase(0, start);
  auto replace_all = [&svg](const std::string& from, const std::string& to) {
    for (std::size_t p = svg.find(from); p != std::string::npos; p = svg.find(from, p + to.size()))
      svg.replace(p, from.size(), to);
  };
  replace_all(" xmlns=\"http://www.w3.org/2000/svg\"", "");
  replace_all("\n xmlns=\"http://www.w3.org/2000/svg\"", "");
  replace_all(" xmlns:xlink=\"http://www.w3.org/1999/xlink\"", "");
  replace_all("\n xmlns:xlink=\"http://www.w3.org/1999/xlink\"", "");
  replace_all("id='", "id='" + prefix);
  replace_all("id=\"", "id=\"" + prefix);
  replace_all("href='#", "href='#" + prefix);
  replace_all("href=\"#", "href=\"#" + prefix);
  replace_all("url(#", "url(#" + prefix);
  return svg;
}

std::string axis_label(const Table& t, const std::string& key) {
  const int c = t.column(key);
  return c < 0 ? key : header_text(t.columns[c]);
}

// The figure of one PlotSpec: a series per distinct value of the series
// column (in order of first appearance), and the Pareto front on top.
// The rows a plot draws (PlotSpec::filter).
Table plotted_rows(const Table& table, const PlotSpec& spec) {
  if (spec.filter.empty()) return table;
  const int c = table.column(spec.filter);
  if (c < 0) throw std::runtime_error("plot " + spec.id + ": no column '" + spec.filter + "'");
  Table t;
  t.columns = table.columns;
  for (const std::vector<Json>& row : table.rows)
    if (cell_text(row[c]) == spec.filter_value) t.rows.push_back(row);
  return t;
}

plot::Figure figure_of(const Sweep& sweep, const PlotSpec& spec) {
  const Table t = plotted_rows(sweep.table, spec);
  const int cx = t.column(spec.x), cy = t.column(spec.y), cs = spec.series.empty() ? -1 : t.column(spec.series);
  if (cx < 0 || cy < 0) throw std::runtime_error("plot " + spec.id + ": no column '" + (cx < 0 ? spec.x : spec.y) + "'");
  plot::Figure f;
  f.title = spec.title;
  f.x_label = axis_label(t, spec.x);
  f.y_label = axis_label(t, spec.y);
  f.log_x = spec.log_x;
  f.log_y = spec.log_y;
  f.width = 760;
  f.height = 430;
  std::map<std::string, std::size_t> index;
  for (const std::vector<Json>& row : t.rows) {
    const std::string name = cs < 0 ? spec.y : cell_text(row[cs]);
    auto [it, fresh] = index.emplace(name, f.series.size());
    if (fresh) f.series.push_back(plot::Series{name, {}, {}, {}});
    plot::Series& s = f.series[it->second];
    const Json& x = row[cx];
    const Json& y = row[cy];
    s.x.push_back(x.is_number() ? x.get<double>() : std::nan(""));
    s.y.push_back(y.is_number() ? y.get<double>() : std::nan(""));
  }
  if (spec.pareto) {
    std::vector<std::size_t> front = pareto_front(t, spec.x, spec.y);
    std::sort(front.begin(), front.end(), [&](std::size_t a, std::size_t b) {
      return t.rows[a][cx].get<double>() < t.rows[b][cx].get<double>();
    });
    plot::Series p{"Pareto front", {}, {}, {}, plot::Series::Style::Lines};
    p.highlight = true;
    for (std::size_t i : front) {
      p.x.push_back(t.rows[i][cx].get<double>());
      p.y.push_back(t.rows[i][cy].get<double>());
    }
    if (!front.empty()) f.series.push_back(std::move(p));
  }
  return f;
}

constexpr const char* kStyle = R"(
body{font-family:sans-serif;margin:0 auto;max-width:1100px;padding:1em 2em;color:#222;background:#fff;line-height:1.45}
h1{font-size:1.7em;margin-bottom:.2em}h2{margin-top:2em;border-bottom:2px solid #0072b2;padding-bottom:.2em}
table{border-collapse:collapse;font-size:.85em;margin:1em 0;display:block;overflow-x:auto;max-height:32em;overflow-y:auto}
th,td{border:1px solid #ccc;padding:.2em .5em;text-align:right;white-space:nowrap}
th{background:#eef3f8;position:sticky;top:0}td.s{text-align:left}
tr.front td{background:#fff3d6}
.plots{display:flex;flex-wrap:wrap;gap:1em}.plot{flex:0 1 calc(50% - .5em);min-width:420px}
.plot svg{display:block;width:100%;height:auto;border:1px solid #eee}
.strip{display:flex;flex-wrap:wrap;gap:.6em}.strip figure{margin:0;width:220px;font-size:.8em}
.strip img{width:220px;height:auto;border:1px solid #ccc;display:block}
.rec{background:#eaf6ec;border-left:4px solid #009e73;padding:.5em 1em}
.note{color:#555;font-size:.9em}.warn{color:#a33}
dl.machine{display:grid;grid-template-columns:max-content auto;gap:.2em 1em}dl.machine dt{font-weight:bold}
dl.machine dd{margin:0}
)";

void write_table(std::ostringstream& h, const Sweep& s) {
  const Table& t = s.table;
  if (t.rows.empty()) {
    h << "<p class=\"note\">No rows.</p>\n";
    return;
  }
  // Rows on the front of the plots of the first plot's axes (each plot's
  // own rows: one scene's front, say).
  std::vector<bool> on_front(t.rows.size(), false);
  const PlotSpec* first = nullptr;
  for (const PlotSpec& p : s.plots)
    if (p.pareto && t.column(p.x) >= 0 && t.column(p.y) >= 0 && (p.filter.empty() || t.column(p.filter) >= 0)) {
      if (!first) first = &p;
      if (p.x != first->x || p.y != first->y) continue;
      const int fc = p.filter.empty() ? -1 : t.column(p.filter);
      std::vector<std::size_t> index;
      Table sub;
      sub.columns = t.columns;
      for (std::size_t i = 0; i < t.rows.size(); ++i)
        if (fc < 0 || cell_text(t.rows[i][fc]) == p.filter_value) {
          sub.rows.push_back(t.rows[i]);
          index.push_back(i);
        }
      for (std::size_t i : pareto_front(sub, p.x, p.y)) on_front[index[i]] = true;
    }
  h << "<table id=\"table-" << escape(s.id) << "\"><thead><tr>";
  for (const Column& c : t.columns) h << "<th>" << escape(header_text(c)) << "</th>";
  h << "</tr></thead><tbody>\n";
  for (std::size_t i = 0; i < t.rows.size(); ++i) {
    h << (on_front[i] ? "<tr class=\"front\">" : "<tr>");
    for (const Json& v : t.rows[i])
      h << (v.is_string() || v.is_boolean() ? "<td class=\"s\">" : "<td>") << escape(cell_text(v)) << "</td>";
    h << "</tr>\n";
  }
  h << "</tbody></table>\n";
  for (const PlotSpec& p : s.plots)
    if (p.pareto) {
      h << "<p class=\"note\">Highlighted rows: the Pareto front of " << escape(axis_label(t, p.y)) << " against "
        << escape(axis_label(t, p.x)) << " (no other row is both faster and more accurate).</p>\n";
      break;
    }
}

void write_plots(std::ostringstream& h, const Sweep& s, int* counter, std::vector<std::string>* notes) {
  if (s.plots.empty()) return;
  if (!plot::available()) {
    notes->push_back("Plots of " + s.id + " left out: gnuplot not found on PATH (Debian: apt-get install gnuplot-nox).");
    h << "<p class=\"warn\">Plots left out: gnuplot is not installed (Debian: gnuplot-nox).</p>\n";
    return;
  }
  h << "<div class=\"plots\">\n";
  for (const PlotSpec& p : s.plots) {
    try {
      const std::string svg = plot::svg(figure_of(s, p));
      h << "<div class=\"plot\" id=\"plot-" << escape(p.id) << "\">"
        << inline_svg(svg, "p" + std::to_string((*counter)++) + "_") << "</div>\n";
    } catch (const std::exception& e) {
      h << "<p class=\"warn\">Plot " << escape(p.id) << " left out: " << escape(e.what()) << "</p>\n";
      notes->push_back("Plot " + p.id + " left out: " + e.what());
    }
  }
  h << "</div>\n";
}

void write_pictures(std::ostringstream& h, const Sweep& s, std::vector<std::string>* notes) {
  if (s.pictures.empty()) return;
  h << "<div class=\"strip\">\n";
  for (const Picture& p : s.pictures) {
    std::string ext = p.path.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
    const char* mime = ext == ".jpg" || ext == ".jpeg" ? "image/jpeg" : ext == ".png" ? "image/png" : nullptr;
    std::string bytes;
    try {
      if (!mime) throw std::runtime_error("not a PNG or JPEG");
      bytes = read_bytes(p.path);
      if (bytes.empty()) throw std::runtime_error("empty file");
    } catch (const std::exception& e) {
      notes->push_back("Picture " + p.path.filename().string() + " left out: " + e.what());
      continue;
    }
    h << "<figure><img src=\"data:" << mime << ";base64," << base64(bytes) << "\" alt=\"" << escape(p.caption)
      << "\"/><figcaption>" << escape(p.caption) << "</figcaption></figure>\n";
  }
  h << "</div>\n";
}

void write_machine(std::ostringstream& h, const Machine& m, const ReportOptions& o) {
  h << "<h2 id=\"machine\">Where it runs</h2>\n<dl class=\"machine\">";
  auto item = [&h](const char* k, const std::string& v) { h << "<dt>" << k << "</dt><dd>" << escape(v) << "</dd>"; };
  item("Processor", m.processor);
  item("Cores used", std::to_string(m.cores));
  item("SIMD target", m.simd);
  item("lfsim", m.lfsim_version + " (" + m.build_type + ")");
  item("Date (UTC)", m.date);
  item("OS", m.os);
  item("Mode", std::string(o.quick ? "quick" : "full") + ", seed " + std::to_string(o.seed) +
                   (o.rig ? ", rig " + *o.rig : std::string()));
  h << "</dl>\n<p class=\"note\">Every figure of this report was measured in this run on this machine; "
       "none comes from another machine.</p>\n";
}

std::string html(const std::vector<Sweep>& sweeps, const Machine& machine, const ReportOptions& options) {
  std::ostringstream h;
  h << "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"/>"
       "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\"/>"
       "<title>lfsim report: speed against error</title><style>"
    << kStyle << "</style></head>\n<body>\n<h1>lfsim report: speed against error</h1>\n";
  h << "<p>What each setting costs and what it buys, from the render to the light field. " << (options.quick ? "Quick" : "Full")
    << " run of " << escape(machine.date) << "; every number is also in report.json.</p>\n<ul>";
  for (const Sweep& s : sweeps) h << "<li><a href=\"#" << escape(s.id) << "\">" << escape(s.title) << "</a></li>";
  h << "<li><a href=\"#machine\">Where it runs</a></li></ul>\n";
  int counter = 0;
  for (const Sweep& s : sweeps) {
    std::vector<std::string> notes = s.notes;
    h << "<section><h2 id=\"" << escape(s.id) << "\">" << escape(s.title) << "</h2>\n";
    if (!s.intro.empty()) h << "<p>" << escape(s.intro) << "</p>\n";
    for (const std::string& r : s.recommendations) h << "<p class=\"rec\">" << escape(r) << "</p>\n";
    write_table(h, s);
    write_plots(h, s, &counter, &notes);
    write_pictures(h, s, &notes);
    for (const std::string& n : notes) h << "<p class=\"note\">" << escape(n) << "</p>\n";
    h << "</section>\n";
  }
  write_machine(h, machine, options);
  h << "</body></html>\n";
  return h.str();
}

Json options_json(const ReportOptions& o) {
  return Json{{"quick", o.quick},   {"rig", o.rig ? Json(*o.rig) : Json(nullptr)},
              {"threads", o.threads}, {"seed", o.seed},
              {"only", o.only},     {"out", o.out.string()}};
}

Json versions_json(const Machine& m) {
  return Json{{"lfsim", m.lfsim_version},
              {"opencv", CV_VERSION},
              {"eigen", std::to_string(EIGEN_WORLD_VERSION) + "." + std::to_string(EIGEN_MAJOR_VERSION) + "." +
                            std::to_string(EIGEN_MINOR_VERSION)},
              {"tbb", std::to_string(TBB_VERSION_MAJOR) + "." + std::to_string(TBB_VERSION_MINOR)},
              {"nlohmann_json", std::to_string(NLOHMANN_JSON_VERSION_MAJOR) + "." +
                                    std::to_string(NLOHMANN_JSON_VERSION_MINOR) + "." +
                                    std::to_string(NLOHMANN_JSON_VERSION_PATCH)},
              {"gnuplot_available", plot::available()}};
}

Json sweep_json(const Sweep& s) {
  Json rows = Json::array();
  for (const std::vector<Json>& r : s.table.rows) {
    Json o = Json::object();
    for (std::size_t c = 0; c < s.table.columns.size() && c < r.size(); ++c) {
      const Json& v = r[c];
      o[s.table.columns[c].key] = v.is_number_float() && !std::isfinite(v.get<double>()) ? Json(nullptr) : v;
    }
    rows.push_back(std::move(o));
  }
  Json columns = Json::array();
  for (const Column& c : s.table.columns) columns.push_back({{"key", c.key}, {"title", c.title}, {"unit", c.unit}});
  Json plots = Json::array();
  for (const PlotSpec& p : s.plots)
    plots.push_back({{"id", p.id}, {"title", p.title}, {"x", p.x}, {"y", p.y}, {"series", p.series},
                     {"log_x", p.log_x}, {"log_y", p.log_y}, {"pareto", p.pareto}, {"filter", p.filter},
                     {"filter_value", p.filter_value}});
  Json pictures = Json::array();
  for (const Picture& p : s.pictures) pictures.push_back({{"file", p.path.filename().string()}, {"caption", p.caption}});
  return Json{{"id", s.id},       {"title", s.title},     {"intro", s.intro},
              {"columns", columns}, {"rows", rows},         {"plots", plots},
              {"pictures", pictures}, {"recommendations", s.recommendations}, {"notes", s.notes}};
}

}  // namespace

std::filesystem::path write_report(const std::vector<Sweep>& sweeps, const Machine& machine,
                                   const ReportOptions& options) {
  for (const Sweep& s : sweeps)
    for (const std::vector<Json>& r : s.table.rows)
      if (r.size() != s.table.columns.size())
        throw std::invalid_argument("sweep " + s.id + ": a row's length differs from the columns'");
  fs::create_directories(options.out);
  Json j{{"machine", machine.to_json()}, {"options", options_json(options)}, {"versions", versions_json(machine)}};
  j["sweeps"] = Json::array();
  for (const Sweep& s : sweeps) j["sweeps"].push_back(sweep_json(s));
  const std::string page = html(sweeps, machine, options);
  write_json_file_atomic(options.out / "report.json", j);
  const fs::path out = options.out / "report.html";
  write_file_atomic(out, page);
  return out;
}

}  // namespace lfsim::report
