// Readers of other programs' poses and detections (external.h).
#include "lfsim/formats/external.h"

#include <charconv>
#include <cmath>
#include <map>
#include <sstream>

#include <Eigen/Geometry>

#include "json_reader.h"
#include "lfsim/core/error.h"
#include "lfsim/core/json.h"
#include "lfsim/core/limits.h"

namespace lfsim::formats {

namespace fs = std::filesystem;

namespace {

struct Line {
  int number = 0;
  std::string text;  // without the line ending, trimmed
};

std::string trim(const std::string& s) {
  const auto a = s.find_first_not_of(" \t\r");
  if (a == std::string::npos) return "";
  const auto b = s.find_last_not_of(" \t\r");
  return s.substr(a, b - a + 1);
}

// Every line of a text file (bounded as every text input, core/limits.h).
std::vector<Line> read_lines(const fs::path& file, const std::string& what) {
  std::istringstream in(read_input_file(file, what));
  std::vector<Line> out;
  std::string s;
  for (int n = 1; std::getline(in, s); ++n) out.push_back(Line{n, trim(s)});
  return out;
}

bool skipped(const Line& l) { return l.text.empty() || l.text[0] == '#'; }

std::vector<std::string> split_ws(const std::string& s) {
  std::istringstream in(s);
  std::vector<std::string> f;
  for (std::string x; in >> x;) f.push_back(x);
  return f;
}

std::vector<std::string> split_commas(const std::string& s) {
  std::vector<std::string> f;
  std::size_t a = 0;
  while (true) {
    const auto b = s.find(',', a);
    f.push_back(trim(s.substr(a, b == std::string::npos ? std::string::npos : b - a)));
    if (b == std::string::npos) break;
    a = b + 1;
  }
  return f;
}

std::optional<double> to_number(const std::string& s) {
  double v = 0;
  const char* end = s.data() + s.size();
  const auto [p, ec] = std::from_chars(s.data(), end, v);
  if (ec != std::errc() || p != end || !std::isfinite(v)) return std::nullopt;
  return v;
}
std::optional<long long> to_integer(const std::string& s) {
  long long v = 0;
  const char* end = s.data() + s.size();
  const auto [p, ec] = std::from_chars(s.data(), end, v);
  if (ec != std::errc() || p != end) return std::nullopt;
  return v;
}

double number(const std::string& s, const SourceLocation& at, const std::string& name) {
  const auto v = to_number(s);
  if (!v) throw InputError(at, name + ": '" + s + "' is not a finite number");
  return *v;
}

// A unit quaternion from text (norm within 1e-3 of 1), normalised.
Mat3 rotation(double w, double x, double y, double z, const SourceLocation& at, const std::string& names) {
  Eigen::Quaterniond q(w, x, y, z);
  const double n = q.norm();
  if (!(std::abs(n - 1) <= 1e-3))
    throw InputError(at, "quaternion (" + names + ") has norm " + std::to_string(n) + ", expected a unit quaternion");
  return q.normalized().toRotationMatrix();
}

void check_increasing(const std::vector<StampedPose>& poses, const fs::path& file) {
  for (std::size_t i = 1; i < poses.size(); ++i)
    if (!(poses[i].time_s > poses[i - 1].time_s))
      throw InputError(SourceLocation{file.string(), poses[i].line},
                       "timestamp does not increase (line " + std::to_string(poses[i - 1].line) +
                           " has the same or a later one); expected strictly increasing timestamps");
}

}  // namespace

const char* pose_format_name(PoseFormat f) {
  switch (f) {
    case PoseFormat::kTum: return "tum";
    case PoseFormat::kEuroc: return "euroc";
    case PoseFormat::kColmap: return "colmap";
    case PoseFormat::kLfsim: return "lfsim";
  }
  return "?";
}

PoseFormat pose_format_from_name(const std::string& name, const std::string& where) {
  for (PoseFormat f : {PoseFormat::kTum, PoseFormat::kEuroc, PoseFormat::kColmap, PoseFormat::kLfsim})
    if (name == pose_format_name(f)) return f;
  throw InputError(where + ": unknown poses format '" + name + "'; expected tum, euroc, colmap or lfsim");
}

PoseFormat guess_pose_format(const fs::path& file, std::string* how) {
  const std::string fname = file.filename().string();
  auto say = [&](const std::string& s) {
    if (how) *how = s;
  };
  if (fname == "images.txt") {
    say("COLMAP images.txt (from the file name; --format overrides)");
    return PoseFormat::kColmap;
  }
  if (file.extension() == ".json") {
    say("lfsim calibration.json (from the .json extension; --format overrides)");
    return PoseFormat::kLfsim;
  }
  for (const Line& l : read_lines(file, "poses file")) {
    if (l.text.empty()) continue;
    if (l.text[0] == '#') {
      if (l.text.find("p_RS_R_x") != std::string::npos || l.text.find("timestamp [ns]") != std::string::npos) {
        say("EuRoC/ASL csv (from its header on line " + std::to_string(l.number) + "; --format overrides)");
        return PoseFormat::kEuroc;
      }
      continue;
    }
    const std::vector<std::string> c = split_commas(l.text);
    if (c.size() >= 8 && to_integer(c[0])) {
      say("EuRoC/ASL csv (line " + std::to_string(l.number) + " has " + std::to_string(c.size()) +
          " comma-separated fields, the first an integer; --format overrides)");
      return PoseFormat::kEuroc;
    }
    const std::vector<std::string> w = split_ws(l.text);
    bool numbers = w.size() == 8;
    for (const std::string& x : w) numbers = numbers && to_number(x).has_value();
    if (numbers) {
      say("TUM trajectory (line " + std::to_string(l.number) + " holds 8 numbers; --format overrides)");
      return PoseFormat::kTum;
    }
    throw InputError(SourceLocation{file.string(), l.number},
                     "cannot tell the poses format: expected 8 numbers 'timestamp tx ty tz qx qy qz qw' (TUM) or "
                     "comma-separated 'timestamp_ns, px, py, pz, qw, qx, qy, qz, ...' (EuRoC); COLMAP's file is "
                     "named images.txt, lfsim's ends in .json (or give --format tum|euroc|colmap|lfsim)");
  }
  throw InputError(file.string() + ": no poses (only blank or comment lines); expected a TUM, EuRoC or COLMAP file");
}

std::vector<StampedPose> read_tum_trajectory(const fs::path& file) {
  std::vector<StampedPose> out;
  for (const Line& l : read_lines(file, "TUM trajectory")) {
    if (skipped(l)) continue;
    const SourceLocation at{file.string(), l.number};
    const std::vector<std::string> f = split_ws(l.text);
    if (f.size() != 8)
      throw InputError(at, "expected 8 numbers 'timestamp tx ty tz qx qy qz qw', found " + std::to_string(f.size()) +
                               " fields");
    static const char* names[8] = {"timestamp", "tx", "ty", "tz", "qx", "qy", "qz", "qw"};
    double v[8];
    for (int k = 0; k < 8; ++k) v[k] = number(f[k], at, names[k]);
    StampedPose p;
    p.time_s = v[0];
    p.line = l.number;
    p.T_world_cam.linear() = rotation(v[7], v[4], v[5], v[6], at, "qx qy qz qw");
    p.T_world_cam.translation() = Vec3(v[1], v[2], v[3]);
    out.push_back(p);
  }
  if (out.empty()) throw InputError(file.string() + ": no poses; expected lines 'timestamp tx ty tz qx qy qz qw'");
  check_increasing(out, file);
  return out;
}

std::vector<StampedPose> read_euroc_trajectory(const fs::path& file) {
  std::vector<StampedPose> out;
  std::size_t columns = 0;
  int columns_line = 0;
  for (const Line& l : read_lines(file, "EuRoC csv")) {
    if (skipped(l)) continue;
    const SourceLocation at{file.string(), l.number};
    const std::vector<std::string> f = split_commas(l.text);
    if (f.size() < 8)
      throw InputError(at, "expected at least 8 comma-separated fields 'timestamp [ns], p_RS_R_x, p_RS_R_y, "
                           "p_RS_R_z, q_RS_w, q_RS_x, q_RS_y, q_RS_z', found " + std::to_string(f.size()));
    if (columns && f.size() != columns)
      throw InputError(at, "has " + std::to_string(f.size()) + " fields, line " + std::to_string(columns_line) +
                               " has " + std::to_string(columns) + "; expected the same number on every line");
    if (!columns) columns = f.size(), columns_line = l.number;
    const auto ns = to_integer(f[0]);
    if (!ns || *ns < 0) throw InputError(at, "timestamp '" + f[0] + "': expected an integer number of nanoseconds >= 0");
    static const char* names[8] = {"", "p_RS_R_x", "p_RS_R_y", "p_RS_R_z", "q_RS_w", "q_RS_x", "q_RS_y", "q_RS_z"};
    double v[8];
    for (int k = 1; k < 8; ++k) v[k] = number(f[k], at, names[k]);
    for (std::size_t k = 8; k < f.size(); ++k) number(f[k], at, "column " + std::to_string(k + 1));
    StampedPose p;
    p.time_s = static_cast<double>(*ns) * 1e-9;
    p.line = l.number;
    p.T_world_cam.linear() = rotation(v[4], v[5], v[6], v[7], at, "q_RS_w q_RS_x q_RS_y q_RS_z");
    p.T_world_cam.translation() = Vec3(v[1], v[2], v[3]);
    out.push_back(p);
  }
  if (out.empty()) throw InputError(file.string() + ": no poses; expected lines 'timestamp_ns, px, py, pz, qw, qx, qy, qz'");
  check_increasing(out, file);
  return out;
}

std::vector<NamedPose> read_colmap_images(const fs::path& file) {
  const std::vector<Line> lines = read_lines(file, "COLMAP images.txt");
  std::vector<NamedPose> out;
  std::map<std::string, int> name_line;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const Line& l = lines[i];
    if (skipped(l)) continue;
    const SourceLocation at{file.string(), l.number};
    const std::vector<std::string> f = split_ws(l.text);
    if (f.size() < 10)
      throw InputError(at, "expected 'IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME', found " +
                               std::to_string(f.size()) + " fields");
    if (!to_integer(f[0])) throw InputError(at, "IMAGE_ID '" + f[0] + "': expected an integer");
    static const char* names[8] = {"", "QW", "QX", "QY", "QZ", "TX", "TY", "TZ"};
    double v[8];
    for (int k = 1; k < 8; ++k) v[k] = number(f[k], at, names[k]);
    if (!to_integer(f[8])) throw InputError(at, "CAMERA_ID '" + f[8] + "': expected an integer");
    // NAME: the rest of the line (it may hold spaces).
    std::size_t pos = 0;
    for (int k = 0; k < 9; ++k) {
      pos = l.text.find_first_not_of(" \t", pos);
      pos = l.text.find_first_of(" \t", pos);
    }
    NamedPose p;
    p.name = trim(l.text.substr(pos));
    p.line = l.number;
    Rigid3 T_cam_world = Rigid3::Identity();
    T_cam_world.linear() = rotation(v[1], v[2], v[3], v[4], at, "QW QX QY QZ");
    T_cam_world.translation() = Vec3(v[5], v[6], v[7]);
    p.T_world_cam = T_cam_world.inverse();
    if (!name_line.emplace(p.name, l.number).second)
      throw InputError(at, "image NAME '" + p.name + "' appears twice (first on line " +
                               std::to_string(name_line[p.name]) + ")");
    // The points line follows at once (COLMAP writes it even when empty).
    if (i + 1 < lines.size()) {
      const Line& pts = lines[++i];
      const std::size_t n = pts.text.empty() || pts.text[0] == '#' ? 0 : split_ws(pts.text).size();
      if (n % 3 != 0)
        throw InputError(SourceLocation{file.string(), pts.number},
                         "expected the points line of the image on line " + std::to_string(l.number) +
                             " (X Y POINT3D_ID triples), found " + std::to_string(n) + " fields");
    }
    out.push_back(std::move(p));
  }
  if (out.empty()) throw InputError(file.string() + ": no images; expected 'IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME' lines");
  return out;
}

// ---------------------------------------------------------------------------
// Detections

const char* pixel_convention_name(PixelConvention c) { return c == PixelConvention::kOpenCv ? "opencv" : "plus-half"; }

PixelConvention pixel_convention_from_name(const std::string& name, const std::string& where) {
  if (name == "opencv") return PixelConvention::kOpenCv;
  if (name == "plus-half") return PixelConvention::kPlusHalf;
  throw InputError(where + ": unknown pixel convention '" + name +
                   "'; expected opencv (pixel (i, j) centred at x = j, y = i) or plus-half (at x = j + 0.5, y = i + 0.5)");
}

namespace {

std::vector<ExternalDetection> read_detections_json(const fs::path& file, PixelConvention* convention,
                                                    bool convention_given) {
  const Json j = read_json_file(file);
  const detail::JsonReader r(file.string());
  r.header(j, "lfsim-detections", 1);
  if (const Json* c = r.find(j, "", "pixel_convention")) {
    const PixelConvention own =
        pixel_convention_from_name(r.string(*c, "pixel_convention"), file.string() + ": pixel_convention");
    if (convention_given && own != *convention)
      throw InputError(file.string() + ": pixel_convention is '" + pixel_convention_name(own) +
                       "' but the command line says '" + pixel_convention_name(*convention) +
                       "'; expected one convention (leave out --pixel-convention)");
    *convention = own;
  }
  const Json& a = r.array(r.at(j, "", "detections"), "detections");
  std::vector<ExternalDetection> out;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const std::string p = detail::JsonReader::at_index("detections", i);
    ExternalDetection d;
    d.view = r.string_at(a[i], p, "view");
    d.tag = r.integer_at(a[i], p, "tag", 0, 1 << 20);
    const std::string cp = p + ".corners_px";
    const Json& c = r.array(r.at(a[i], p, "corners_px"), cp);
    if (c.size() != 4) r.fail(cp, "expected 4 corners [[x, y], ...], found " + std::to_string(c.size()));
    for (int k = 0; k < 4; ++k) d.corners_px[k] = r.vec2(c[k], detail::JsonReader::at_index(cp, k));
    d.where = file.string() + ": " + p;
    out.push_back(std::move(d));
  }
  return out;
}

std::vector<ExternalDetection> read_detections_csv(const fs::path& file) {
  std::vector<ExternalDetection> out;
  static const char* header = "view,tag,x0,y0,x1,y1,x2,y2,x3,y3";
  bool first = true;
  for (const Line& l : read_lines(file, "detections csv")) {
    if (skipped(l)) continue;
    const SourceLocation at{file.string(), l.number};
    const std::vector<std::string> f = split_commas(l.text);
    if (first && f.size() >= 2 && f[1] == "tag") {
      std::string h;
      for (const std::string& x : f) h += (h.empty() ? "" : ",") + x;
      if (h != header) throw InputError(at, "header '" + h + "': expected '" + header + "'");
      first = false;
      continue;
    }
    first = false;
    if (f.size() != 10)
      throw InputError(at, "expected 10 comma-separated fields '" + std::string(header) + "', found " +
                               std::to_string(f.size()));
    ExternalDetection d;
    d.view = f[0];
    if (d.view.empty()) throw InputError(at, "view: expected a view name or image file, found an empty field");
    const auto tag = to_integer(f[1]);
    if (!tag || *tag < 0 || *tag > (1 << 20)) throw InputError(at, "tag '" + f[1] + "': expected an integer id >= 0");
    d.tag = static_cast<int>(*tag);
    for (int k = 0; k < 4; ++k)
      d.corners_px[k] = Vec2(number(f[2 + 2 * k], at, "x" + std::to_string(k)),
                             number(f[3 + 2 * k], at, "y" + std::to_string(k)));
    d.where = at.str();
    out.push_back(std::move(d));
  }
  return out;
}

}  // namespace

const char* corner_order_name(CornerOrder o) { return o == CornerOrder::kLfsim ? "lfsim" : "aruco"; }

CornerOrder corner_order_from_name(const std::string& name, const std::string& where) {
  if (name == "lfsim") return CornerOrder::kLfsim;
  if (name == "aruco") return CornerOrder::kAruco;
  throw InputError(where + ": unknown corner order '" + name +
                   "'; expected lfsim (AprilTag's p[k], docs/design.md) or aruco (OpenCV's detectMarkers)");
}

std::vector<ExternalDetection> read_detections(const fs::path& file, PixelConvention convention,
                                               bool convention_given, PixelConvention* applied, CornerOrder order) {
  std::vector<ExternalDetection> out = file.extension() == ".json"
                                           ? read_detections_json(file, &convention, convention_given)
                                           : read_detections_csv(file);
  if (convention == PixelConvention::kPlusHalf)
    for (ExternalDetection& d : out)
      for (Vec2& c : d.corners_px) c -= Vec2(0.5, 0.5);
  if (order == CornerOrder::kAruco)
    for (ExternalDetection& d : out) {
      const std::array<Vec2, 4> a = d.corners_px;
      for (int k = 0; k < 4; ++k) d.corners_px[k] = a[(5 - k) % 4];
    }
  if (applied) *applied = convention;
  return out;
}

}  // namespace lfsim::formats
