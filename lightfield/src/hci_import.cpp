// HCI 4D light-field benchmark scene folders as posed captures
// (docs/lightfield.md, "COLMAP and HCI input"). The layout is the one the
// benchmark's Blender add-on writes (lightfield-analysis/blender-addon,
// lightfield_simulator.py) and its tools read (evaluation-toolkit
// scenes/base_scene.py), and the one sim/src/exports.cpp's export_hci
// writes, which this reader inverts:
//  - parameters.cfg (INI): [intrinsics] image_resolution_x_px,
//    image_resolution_y_px, focal_length_mm, sensor_size_mm; [extrinsics]
//    num_cams_x, num_cams_y, baseline_mm, focus_distance_m, center_cam_{x,y,z}_m,
//    center_cam_{rx,ry,rz}_rad; [meta] disp_min, disp_max (optional here).
//  - input_Cam%03d.png, index row * num_cams_x + column, row 0 at the top
//    and column 0 at the left as the camera sees it.
// Geometry: the add-on places camera (row i, column j) at
// ((j - (nx-1)/2) b, ((ny-1)/2 - i) b, 0) in the grid's frame, whose axes are
// a Blender camera's (x right, y up, z backward) rotated by the XYZ Euler
// angles center_cam_r*_rad (R = Rz Ry Rx) and placed at center_cam_*_m; in
// OpenCV axes (x right, y down) the camera sits at
// ((j - (nx-1)/2) b, (i - (ny-1)/2) b, 0) and R_world_cam = R_blender diag(1, -1, -1).
// f_px = focal_length_mm / sensor_size_mm * max(W, H). Focused at
// focus_distance_m = D > 0, each camera's sensor is shifted so that the
// cameras converge at D (shift_x = -x f / (sensor D), in units of the larger
// sensor side): cx = W/2 - 0.5 + f_px x / D, cy = H/2 - 0.5 + f_px y / D with
// (x, y) the camera's offset in OpenCV axes; D = 0 means focused at infinity,
// no shift. Disparity between neighbours, relative to the focus distance
// (base_scene.py disp2depth): 1 / z = disp / (b f_px) + 1 / D.
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <string>

#include "capture_internal.h"
#include "import_text.h"
#include "lfsim/core/error.h"

namespace lfsim::lightfield::detail {

namespace fs = std::filesystem;

namespace {

struct IniValue {
  std::string text;
  int line = 0;
};

// Python ConfigParser's subset that the benchmark uses: [section] headers,
// `key = value` or `key: value`, '#' and ';' comment lines; keys are case
// insensitive. A key twice in one section is refused, as Python 3's strict
// parser does.
class HciConfig {
 public:
  explicit HciConfig(const fs::path& file) : file_(file.string()) {
    std::string section;
    for (const TextLine& l : read_lines(file)) {
      if (l.text.empty() || l.text[0] == '#' || l.text[0] == ';') continue;
      const SourceLocation at{file_, l.number};
      if (l.text.front() == '[') {
        if (l.text.back() != ']') throw InputError(at, "expected a section header [name], found '" + l.text + "'");
        section = lower(trim(l.text.substr(1, l.text.size() - 2)));
        continue;
      }
      const std::size_t eq = l.text.find_first_of("=:");
      if (eq == std::string::npos || eq == 0)
        throw InputError(at, "expected [section] or key = value, found '" + l.text + "'");
      if (section.empty()) throw InputError(at, "key '" + trim(l.text.substr(0, eq)) + "' outside any [section]");
      const std::string key = lower(trim(l.text.substr(0, eq)));
      auto& keys = sections_[section];
      if (keys.count(key))
        throw InputError(at, "[" + section + "] " + key + " is given twice (first on line " +
                                 std::to_string(keys[key].line) + ")");
      keys[key] = {trim(l.text.substr(eq + 1)), l.number};
    }
  }

  const IniValue* find(const std::string& section, const std::string& key) const {
    const auto s = sections_.find(section);
    if (s == sections_.end()) return nullptr;
    const auto k = s->second.find(key);
    return k == s->second.end() ? nullptr : &k->second;
  }

  const IniValue& get(const std::string& section, const std::string& key, const std::string& expected) const {
    const IniValue* v = find(section, key);
    if (!v)
      throw InputError(file_ + ": [" + section + "] " + key + ": missing (expected " + expected +
                       (sections_.count(section) ? "" : "; the file has no [" + section + "] section") + ")");
    return *v;
  }

  double number(const std::string& section, const std::string& key) const {
    const IniValue& v = get(section, key, "a number");
    return parse_number(v.text, {file_, v.line}, "[" + section + "] " + key);
  }

  // A number, refused (naming the key) unless `ok` holds.
  template <class Pred>
  double number(const std::string& section, const std::string& key, Pred ok, const std::string& expected) const {
    const double x = number(section, key);
    if (!ok(x)) throw InputError(at(section, key), "[" + section + "] " + key + " = " + find(section, key)->text +
                                                       ": expected " + expected);
    return x;
  }

  long long integer(const std::string& section, const std::string& key, long long min, long long max) const {
    const IniValue& v = get(section, key, "a whole number");
    const long long x = parse_integer(v.text, {file_, v.line}, "[" + section + "] " + key);
    if (x < min || x > max)
      throw InputError(at(section, key), "[" + section + "] " + key + " = " + v.text + ": expected a whole number from " +
                                             std::to_string(min) + " to " + std::to_string(max));
    return x;
  }

  SourceLocation at(const std::string& section, const std::string& key) const {
    const IniValue* v = find(section, key);
    return {file_, v ? v->line : 0};
  }
  const std::string& file() const { return file_; }

 private:
  static std::string lower(std::string s) {
    for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return s;
  }
  std::string file_;
  std::map<std::string, std::map<std::string, IniValue>> sections_;
};

struct HciGrid {
  int width = 0, height = 0, nx = 0, ny = 0;
  double f_px = 0, baseline_m = 0, focus_m = 0;
  Rigid3 T_world_centre = Rigid3::Identity();  // OpenCV axes
};

HciGrid read_grid(const HciConfig& cfg) {
  HciGrid g;
  const auto positive = [](double x) { return x > 0; };
  g.width = static_cast<int>(cfg.integer("intrinsics", "image_resolution_x_px", 1, 1'000'000));
  g.height = static_cast<int>(cfg.integer("intrinsics", "image_resolution_y_px", 1, 1'000'000));
  const double focal_mm = cfg.number("intrinsics", "focal_length_mm", positive, "a positive focal length (mm)");
  const double sensor_mm = cfg.number("intrinsics", "sensor_size_mm", positive, "a positive sensor size (mm)");
  g.f_px = focal_mm / sensor_mm * std::max(g.width, g.height);
  g.nx = static_cast<int>(cfg.integer("extrinsics", "num_cams_x", 1, 1000));
  g.ny = static_cast<int>(cfg.integer("extrinsics", "num_cams_y", 1, 1000));
  g.baseline_m = cfg.number("extrinsics", "baseline_mm", positive,
                            "a positive baseline (mm) between neighbouring cameras") / 1000.0;
  g.focus_m = cfg.number("extrinsics", "focus_distance_m", [](double x) { return x >= 0; },
                         "a focus distance >= 0 m (0: focused at infinity)");
  const Vec3 centre(cfg.number("extrinsics", "center_cam_x_m"), cfg.number("extrinsics", "center_cam_y_m"),
                    cfg.number("extrinsics", "center_cam_z_m"));
  const double rx = cfg.number("extrinsics", "center_cam_rx_rad"), ry = cfg.number("extrinsics", "center_cam_ry_rad"),
               rz = cfg.number("extrinsics", "center_cam_rz_rad");
  const Mat3 R_world_blender = (Eigen::AngleAxisd(rz, Vec3::UnitZ()) * Eigen::AngleAxisd(ry, Vec3::UnitY()) *
                                Eigen::AngleAxisd(rx, Vec3::UnitX()))
                                   .toRotationMatrix();
  g.T_world_centre.linear() = R_world_blender * Vec3(1, -1, -1).asDiagonal();
  g.T_world_centre.translation() = centre;
  return g;
}

// The scene's depth range from [meta] disp_min, disp_max (both or neither).
std::optional<std::array<double, 2>> read_depth_range(const HciConfig& cfg, const HciGrid& g, Capture& cap) {
  const bool has_min = cfg.find("meta", "disp_min") != nullptr, has_max = cfg.find("meta", "disp_max") != nullptr;
  if (!has_min && !has_max) return std::nullopt;
  const double dmin = cfg.number("meta", "disp_min"), dmax = cfg.number("meta", "disp_max");
  if (!(dmin < dmax))
    throw InputError(cfg.at("meta", "disp_max"), "[meta] disp_min = " + cfg.find("meta", "disp_min")->text +
                                                     ", disp_max = " + cfg.find("meta", "disp_max")->text +
                                                     ": expected disp_min < disp_max");
  const double bf = g.baseline_m * g.f_px, inv_focus = g.focus_m > 0 ? 1 / g.focus_m : 0.0;
  const double inv_near = dmax / bf + inv_focus;
  double inv_far = dmin / bf + inv_focus;
  if (!(inv_near > 0))
    throw InputError(cfg.at("meta", "disp_max"),
                     "[meta] disp_max = " + cfg.find("meta", "disp_max")->text +
                         " px puts the nearest scene point beyond infinity (1/z = disp / (baseline f_px) + "
                         "1 / focus_distance_m <= 0); expected a larger disp_max");
  if (!(inv_far > inv_near * 1e-3)) {
    inv_far = inv_near * 1e-3;
    cap.notes.push_back("HCI [meta] disp_min reaches infinity; the far depth is taken as 1000 x the near depth");
  }
  return std::array<double, 2>{1 / inv_near, 1 / inv_far};
}

std::string cam_file(long long index) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "input_Cam%03lld.png", index);
  return buf;
}

// input_Cam<digits>.png beyond the grid: a folder that does not match its
// parameters.cfg.
void refuse_extra_views(const fs::path& folder, const HciConfig& cfg, const HciGrid& g) {
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(folder, ec)) {
    const std::string f = e.path().filename().string();
    if (f.rfind("input_Cam", 0) != 0 || e.path().extension() != ".png") continue;
    const std::string digits = f.substr(9, f.size() - 13);
    if (digits.empty() || digits.find_first_not_of("0123456789") != std::string::npos) continue;
    const long long index = std::stoll(digits.substr(0, 9));
    if (index >= static_cast<long long>(g.nx) * g.ny)
      throw InputError(cfg.at("extrinsics", "num_cams_x"),
                       (folder / f).string() + " lies beyond the " + std::to_string(g.nx) + " x " +
                           std::to_string(g.ny) + " grid (views input_Cam000.png to " + cam_file(g.nx * g.ny - 1) +
                           ") that num_cams_x and num_cams_y say");
  }
}

}  // namespace

Capture capture_from_hci(const fs::path& folder) {
  const HciConfig cfg(folder / "parameters.cfg");
  const HciGrid g = read_grid(cfg);
  Capture cap;
  cap.input = folder.string();
  cap.input_type = "hci";
  cap.poses = "hci";
  cap.depth_range = read_depth_range(cfg, g, cap);
  refuse_extra_views(folder, cfg, g);
  std::vector<std::string> absent;
  std::error_code ec;
  for (int i = 0; i < g.ny; ++i)
    for (int j = 0; j < g.nx; ++j) {
      const long long index = static_cast<long long>(i) * g.nx + j;
      const fs::path file = folder / cam_file(index);
      if (!fs::is_regular_file(file, ec)) {
        absent.push_back(cam_file(index));
        continue;
      }
      // The camera's offset from the grid centre, OpenCV axes.
      const Vec3 offset((j - 0.5 * (g.nx - 1)) * g.baseline_m, (i - 0.5 * (g.ny - 1)) * g.baseline_m, 0.0);
      PosedView v;
      v.name = fs::path(cam_file(index)).stem().string();
      v.image = file;
      v.camera = CameraModel::pinhole(g.width, g.height, g.f_px, g.f_px);
      if (g.focus_m > 0) {
        v.camera.cx += g.f_px * offset.x() / g.focus_m;
        v.camera.cy += g.f_px * offset.y() / g.focus_m;
      }
      v.T_world_cam = g.T_world_centre;
      v.T_world_cam.translation() = g.T_world_centre * offset;
      cap.views.push_back(std::move(v));
    }
  if (cap.views.empty())
    throw InputError(folder.string() + ": no views: none of input_Cam000.png to " + cam_file(g.nx * g.ny - 1) +
                     " (the " + std::to_string(g.nx) + " x " + std::to_string(g.ny) + " grid of " + cfg.file() +
                     ") is there");
  if (!absent.empty()) {
    std::string list;
    for (std::size_t k = 0; k < absent.size() && k < 8; ++k) list += (k ? ", " : "") + absent[k];
    if (absent.size() > 8) list += ", ...";
    cap.notes.push_back(std::to_string(absent.size()) + " of the " + std::to_string(g.nx * g.ny) +
                        " HCI views are absent and left out: " + list);
  }
  return cap;
}

}  // namespace lfsim::lightfield::detail
