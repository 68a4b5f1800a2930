// Rig files (docs/rigs.md): parsing, path generation, mirror-array layout.
#include "lfsim/sim/rig.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <limits>
#include <sstream>

#include <Eigen/Geometry>

#include "hash.h"
#include "lfsim/core/limits.h"
#include "lfsim/scenes/loader.h"
#include "yaml_reader.h"

namespace lfsim::sim {

namespace {

constexpr double kDeg = M_PI / 180.0;
constexpr int kMaxViews = 100000;  // counts are checked before anything is generated
constexpr long long kMaxInt = std::numeric_limits<int>::max();

std::string view_name(const std::string& capture, std::size_t i) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%s_%03zu", capture == "array" ? "cam" : "view", i);
  return buf;
}

// Rotation about the optical axis (z) by roll, applied in the camera frame.
Rigid3 rolled(const Rigid3& T_world_cam, double roll_rad) {
  Rigid3 out = T_world_cam;
  out.linear() = T_world_cam.linear() * Eigen::AngleAxisd(roll_rad, Vec3::UnitZ()).toRotationMatrix();
  return out;
}

Vec3 unit(const YamlValue& v) {
  const Vec3 d = v.vec3();
  if (!(d.norm() > 1e-12)) v.fail("a non-zero direction");
  return d.normalized();
}

// A look-at pose whose up vector is not parallel to the viewing direction.
// up_key: the known key `up` came from, where an error points when it is given.
Rigid3 checked_look_at(const YamlMap& m, const Vec3& position, const Vec3& target, const Vec3& up,
                       const char* up_key) {
  const Vec3 dir = target - position;
  if (dir.norm() < 1e-9) m.fail("the camera position coincides with its target");
  if (dir.normalized().cross(up.normalized()).norm() < 1e-6) {
    const std::string msg = "the up vector is parallel to the viewing direction; choose another 'up'";
    if (m.has(up_key)) throw InputError(m.get(up_key).where(), m.get(up_key).key() + ": " + msg);
    m.fail(msg);
  }
  return camera_look_at(position, target, up);
}

// ---- paths -----------------------------------------------------------------

void parse_grid(const YamlMap& p, Rig& rig) {
  p.known({"type", "rows", "columns", "spacing", "centre", "target", "up", "aim"});
  GridInfo g;
  g.rows = p.get("rows").integer_in(1, kMaxViews);
  g.columns = p.get("columns").integer_in(1, kMaxViews);
  if (static_cast<long long>(g.rows) * g.columns > kMaxViews)
    p.get("columns").fail("rows x columns at most " + std::to_string(kMaxViews) + " views");
  const YamlValue sp = p.get("spacing");
  if (sp.is_sequence()) {
    const auto v = sp.numbers();
    if (v.size() != 2) sp.fail("a spacing in metres or [dx, dy]");
    g.spacing_x = v[0];
    g.spacing_y = v[1];
  } else {
    g.spacing_x = g.spacing_y = sp.number();
  }
  if (!(g.spacing_x > 0) || !(g.spacing_y > 0)) sp.fail("positive spacing in metres");
  const Vec3 centre = p.get("centre").vec3();
  const Vec3 target = p.get("target").vec3();
  const Vec3 up = p.has("up") ? unit(p.get("up")) : Vec3::UnitY();
  const std::string aim = p.has("aim") ? p.get("aim").one_of({"parallel", "target"}) : "parallel";
  g.parallel = aim == "parallel";
  // The grid plane is perpendicular to the central viewing direction; its
  // axes are the central camera's x (right) and y (down).
  const Rigid3 T_world_centre = checked_look_at(p, centre, target, up, "up");
  const Vec3 right = T_world_centre.linear().col(0), down = T_world_centre.linear().col(1);
  for (int r = 0; r < g.rows; ++r)
    for (int c = 0; c < g.columns; ++c) {
      View v;
      const Vec3 pos = centre + (c - 0.5 * (g.columns - 1)) * g.spacing_x * right +
                       (r - 0.5 * (g.rows - 1)) * g.spacing_y * down;
      v.T_world_cam = T_world_centre;
      v.T_world_cam.translation() = pos;
      if (!g.parallel) v.T_world_cam = checked_look_at(p, pos, target, up, "up");
      v.grid_row = r;
      v.grid_column = c;
      rig.views.push_back(v);
    }
  rig.grid = g;
}

// Range [a, b] from a number or a two-element list.
std::pair<double, double> range(const YamlMap& m, const std::string& key, std::pair<double, double> def) {
  if (!m.has(key)) return def;
  const YamlValue v = m.get(key);
  if (v.is_sequence()) {
    const auto n = v.numbers();
    if (n.size() != 2) v.fail("a number or [start, end]");
    return {n[0], n[1]};
  }
  const double x = v.number();
  return {x, x};
}

// Orthonormal (a, b) perpendicular to axis, a closest to `front`.
std::pair<Vec3, Vec3> basis_around(const Vec3& axis, Vec3 front) {
  front -= front.dot(axis) * axis;
  if (front.norm() < 1e-6) front = axis.unitOrthogonal();
  const Vec3 a = front.normalized();
  return {a, axis.cross(a)};
}

void parse_orbit(const YamlMap& p, Rig& rig) {
  p.known({"type", "target", "radius", "views", "elevation_deg", "azimuth_deg", "roll_deg", "axis", "front"});
  const Vec3 target = p.get("target").vec3();
  const double radius = p.get("radius").positive();
  const int n = p.get("views").integer_in(1, kMaxViews);
  const Vec3 axis = p.has("axis") ? unit(p.get("axis")) : Vec3::UnitY();
  const Vec3 front = p.has("front") ? unit(p.get("front")) : Vec3::UnitZ();
  const auto [az0, az1] = range(p, "azimuth_deg", {-30, 30});
  const auto [el0, el1] = range(p, "elevation_deg", {20, 20});
  const auto [roll0, roll1] = range(p, "roll_deg", {0, 0});
  if (std::abs(el0) >= 89.9 || std::abs(el1) >= 89.9) p.get("elevation_deg").fail("elevations within (-89.9, 89.9) degrees");
  const auto [a, b] = basis_around(axis, front);
  for (int i = 0; i < n; ++i) {
    const double f = n == 1 ? 0.5 : static_cast<double>(i) / (n - 1);
    const double az = (az0 + f * (az1 - az0)) * kDeg, el = (el0 + f * (el1 - el0)) * kDeg;
    const Vec3 pos = target + radius * (std::cos(el) * (std::cos(az) * a + std::sin(az) * b) + std::sin(el) * axis);
    View v;
    v.T_world_cam = rolled(checked_look_at(p, pos, target, axis, "axis"), (roll0 + f * (roll1 - roll0)) * kDeg);
    rig.views.push_back(v);
  }
}

void parse_cap(const YamlMap& p, Rig& rig) {
  p.known({"type", "target", "radius", "axis", "front", "half_angle_deg", "rings", "views_per_ring", "roll_deg"});
  const Vec3 target = p.get("target").vec3();
  const double radius = p.get("radius").positive();
  const Vec3 axis = p.has("axis") ? unit(p.get("axis")) : Vec3::UnitZ();
  const Vec3 front = p.has("front") ? unit(p.get("front")) : Vec3::UnitY();
  const double half = p.get("half_angle_deg").positive();
  if (half >= 90) p.get("half_angle_deg").fail("a half angle below 90 degrees");
  const int rings = p.get("rings").integer_in(1, kMaxViews);
  const int per_ring = p.get("views_per_ring").integer_in(1, kMaxViews);
  if (1 + static_cast<long long>(rings) * per_ring > kMaxViews)
    p.get("views_per_ring").fail("1 + rings x views_per_ring at most " + std::to_string(kMaxViews) + " views");
  const double roll = p.number("roll_deg", 0) * kDeg;
  // Not a structured binding: the lambda below captures a and b, which clang
  // before 16 refuses for bindings (the fuzz build uses clang 14).
  const std::pair<Vec3, Vec3> basis = basis_around(axis, front);
  const Vec3& a = basis.first;
  const Vec3& b = basis.second;
  // Up for look-at: the cap's front direction, never parallel to a view.
  auto add = [&](const Vec3& dir) {
    View v;
    const Vec3 pos = target + radius * dir;
    Vec3 up = a - a.dot(dir) * dir;
    if (up.norm() < 1e-6) up = b;
    v.T_world_cam = rolled(camera_look_at(pos, target, up), roll);
    rig.views.push_back(v);
  };
  add(axis);
  for (int r = 1; r <= rings; ++r) {
    const double theta = half * kDeg * r / rings;
    for (int k = 0; k < per_ring; ++k) {
      const double phi = 2 * M_PI * k / per_ring;
      add(std::cos(theta) * axis + std::sin(theta) * (std::cos(phi) * a + std::sin(phi) * b));
    }
  }
}

void parse_line(const YamlMap& p, Rig& rig) {
  p.known({"type", "start", "end", "views", "target", "direction", "up"});
  const Vec3 start = p.get("start").vec3(), end = p.get("end").vec3();
  const int n = p.get("views").integer_in(1, kMaxViews);
  const Vec3 up = p.has("up") ? unit(p.get("up")) : Vec3::UnitY();
  const bool has_target = p.has("target");
  if (has_target == p.has("direction")) p.fail("give exactly one of 'target' (a point) or 'direction'");
  const Vec3 look = has_target ? p.get("target").vec3() : unit(p.get("direction"));
  for (int i = 0; i < n; ++i) {
    const double f = n == 1 ? 0.5 : static_cast<double>(i) / (n - 1);
    const Vec3 pos = start + f * (end - start);
    const Vec3 target = has_target ? look : pos + look;
    View v;
    v.T_world_cam = checked_look_at(p, pos, target, up, "up");
    rig.views.push_back(v);
  }
}

Rigid3 parse_pose(const YamlMap& m) {
  m.known({"T_world_cam", "position", "target", "up", "roll_deg"});
  if (m.has("T_world_cam")) {
    const YamlValue v = m.get("T_world_cam");
    Rigid3 T;
    if (!to_rigid(v.mat4(), &T, 1e-6)) v.fail("a rigid 4x4 transform (rotation and translation only)");
    if (m.has("position") || m.has("target")) m.fail("give either T_world_cam or position/target, not both");
    return T;
  }
  const Vec3 pos = m.get("position").vec3();
  const Vec3 target = m.get("target").vec3();
  const Vec3 up = m.has("up") ? unit(m.get("up")) : Vec3::UnitY();
  return rolled(checked_look_at(m, pos, target, up, "up"), m.number("roll_deg", 0) * kDeg);
}

void parse_poses(const YamlMap& p, Rig& rig) {
  p.known({"type", "poses"});
  const YamlValue poses = p.get("poses");
  if (poses.is_sequence() && poses.node().size() == 0)
    throw InputError(poses.where(), "path.poses: the list is empty; the path has no views");
  for (const auto& item : poses.items()) {
    const YamlMap m = item.map();
    View v;
    v.T_world_cam = parse_pose(m);
    m.check_all_read();
    rig.views.push_back(v);
  }
}

// TUM RGB-D trajectory: "timestamp tx ty tz qx qy qz qw", T_world_cam.
void parse_tum(const YamlMap& p, Rig& rig) {
  p.known({"type", "file", "every", "max_views"});
  const YamlValue fv = p.get("file");
  std::filesystem::path file = fv.string();
  if (file.is_relative()) file = rig.file.parent_path() / file;
  const int every = p.has("every") ? p.get("every").integer_in(1, kMaxInt) : 1;
  const long long max_views = p.has("max_views") ? p.get("max_views").integer_at_least(1) : -1;
  std::istringstream in(read_input_file(file, "the TUM trajectory", kMaxTextFileBytes, fv.where()));
  std::string line;
  int line_no = 0, index = 0;
  while (std::getline(in, line)) {
    ++line_no;
    const auto first = line.find_first_not_of(" \t\r");
    if (first == std::string::npos || line[first] == '#') continue;
    std::istringstream ss(line);
    double t, x, y, z, qx, qy, qz, qw;
    std::string extra;
    SourceLocation loc{file.string(), line_no, 1};
    if (!(ss >> t >> x >> y >> z >> qx >> qy >> qz >> qw) || (ss >> extra))
      throw InputError(loc, "expected 8 numbers 'timestamp tx ty tz qx qy qz qw'");
    const Eigen::Quaterniond q(qw, qx, qy, qz);
    if (std::abs(q.norm() - 1) > 1e-3)
      throw InputError(loc, "quaternion of norm " + std::to_string(q.norm()) + "; expected a unit quaternion");
    if (index++ % every) continue;
    if (max_views > 0 && static_cast<long long>(rig.views.size()) >= max_views) break;
    View v;
    v.T_world_cam.linear() = q.normalized().toRotationMatrix();
    v.T_world_cam.translation() = Vec3(x, y, z);
    v.time_s = t;
    rig.views.push_back(v);
  }
  if (rig.views.empty())
    throw InputError(fv.where(), "path.file: the TUM trajectory '" + file.string() + "' has no poses; the path has no views");
  for (std::size_t i = 1; i < rig.views.size(); ++i)
    if (!(rig.views[i].time_s > rig.views[i - 1].time_s))
      throw InputError(fv.where(), "path.file: timestamps of '" + file.string() + "' must increase");
}

// ---- mirror arrays ----------------------------------------------------------

// rows, columns, facet_size, gap and reflectance: the array's size, no facets yet.
MirrorArray parse_array_size(const YamlMap& m) {
  MirrorArray a;
  a.rows = m.get("rows").integer_in(1, kMaxViews);
  a.columns = m.get("columns").integer_in(1, kMaxViews);
  if (static_cast<long long>(a.rows) * a.columns > kMaxViews)
    m.get("columns").fail("rows x columns at most " + std::to_string(kMaxViews) + " facets");
  const YamlValue fs = m.get("facet_size");
  if (fs.is_sequence()) {
    const auto v = fs.numbers();
    if (v.size() != 2) fs.fail("a facet side in metres or [width, height]");
    a.facet_width = v[0];
    a.facet_height = v[1];
  } else {
    a.facet_width = a.facet_height = fs.number();
  }
  if (!(a.facet_width > 0) || !(a.facet_height > 0)) fs.fail("a positive facet size in metres");
  a.gap = m.has("gap") ? m.get("gap").non_negative() : 0.0;
  a.reflectance = m.number("reflectance", 1.0);
  if (!(a.reflectance > 0 && a.reflectance <= 1)) m.get("reflectance").fail("a reflectance in (0, 1]");
  return a;
}

// The untilted array's frame in world coordinates, and the camera it faces.
struct ArrayFrame {
  Vec3 centre;
  Vec3 n0, up, right;  // base normal (toward the camera), up, and right as seen from the front
  Vec3 cam;            // the first view's camera centre
};

// centre, facing and up. The base normal faces the camera of the first view
// unless given.
ArrayFrame parse_array_frame(const YamlMap& m, const Rig& rig) {
  ArrayFrame f;
  f.centre = m.get("centre").vec3();
  f.cam = rig.views.front().T_world_cam.translation();
  const Vec3 &centre = f.centre, &cam = f.cam;
  if (m.has("facing")) {
    f.n0 = unit(m.get("facing"));
  } else {
    if ((cam - centre).norm() < 1e-9) m.fail("the array centre coincides with the camera");
    f.n0 = (cam - centre).normalized();
  }
  if ((cam - centre).dot(f.n0) <= 0) {
    const std::string msg = "the camera is behind the mirror array (its reflecting side faces away)";
    if (m.has("facing")) throw InputError(m.get("facing").where(), "mirrors.facing: " + msg);
    m.fail(msg);
  }
  Vec3 up = m.has("up") ? unit(m.get("up")) : Vec3::UnitY();
  up -= up.dot(f.n0) * f.n0;
  if (up.norm() < 1e-6) m.fail("'up' is parallel to the array's normal");
  up.normalize();
  f.up = up;
  f.right = up.cross(f.n0);  // right as seen from the front (camera x = up × n)
  return f;
}

// How the facets turn away from the base normal.
struct FacetTilts {
  std::string mode;                           // flat, aim or explicit
  std::vector<std::array<double, 2>> angles;  // explicit: [about_right_deg, about_up_deg] per facet
  Vec3 target = Vec3::Zero();                 // aim: the point every facet reflects the camera onto
};

// tilt, tilts_deg and target; each of the last two only with its mode.
FacetTilts parse_facet_tilts(const YamlMap& m, const MirrorArray& a) {
  FacetTilts t;
  t.mode = m.has("tilt") ? m.get("tilt").one_of({"flat", "aim", "explicit"}) : "flat";
  if (t.mode == "explicit") {
    const YamlValue tv = m.get("tilts_deg");
    const auto items = tv.items();
    if (static_cast<int>(items.size()) != a.rows * a.columns)
      tv.fail("one [about_right_deg, about_up_deg] pair per facet (" + std::to_string(a.rows * a.columns) + ")");
    for (const auto& it : items) {
      const auto v = it.numbers();
      if (v.size() != 2 || std::abs(v[0]) >= 60 || std::abs(v[1]) >= 60)
        it.fail("[about_right_deg, about_up_deg], each within (-60, 60)");
      t.angles.push_back({v[0], v[1]});
    }
  } else if (m.has("tilts_deg")) {
    m.get("tilts_deg").fail("no tilts_deg unless tilt: explicit");
  }
  if (t.mode == "aim") t.target = m.get("target").vec3();
  else if (m.has("target")) m.get("target").fail("no target unless tilt: aim");
  return t;
}

// The facet in row r, column c (row 0 at the top as the camera sees it).
Facet place_facet(const YamlMap& m, const MirrorArray& a, const ArrayFrame& fr, const FacetTilts& tilts, int r, int c) {
  Facet f;
  f.id = r * a.columns + c;
  f.width = a.facet_width;
  f.height = a.facet_height;
  f.centre = fr.centre + (c - 0.5 * (a.columns - 1)) * (a.facet_width + a.gap) * fr.right -
             (r - 0.5 * (a.rows - 1)) * (a.facet_height + a.gap) * fr.up;
  Mat3 R = Mat3::Identity();
  if (tilts.mode == "aim") {
    // The facet normal bisects the directions to the camera and to the
    // target, so the ray camera -> facet centre reflects onto the target.
    const Vec3 uc = (fr.cam - f.centre).normalized(), ut = (tilts.target - f.centre).normalized();
    if ((uc + ut).norm() < 1e-6) m.fail("the aim target lies straight behind the camera's line of sight");
    const Vec3 n = (uc + ut).normalized();
    R = Eigen::Quaterniond::FromTwoVectors(fr.n0, n).toRotationMatrix();
  } else if (tilts.mode == "explicit") {
    const auto& t = tilts.angles[f.id];
    R = (Eigen::AngleAxisd(t[0] * kDeg, fr.right) * Eigen::AngleAxisd(t[1] * kDeg, fr.up)).toRotationMatrix();
  }
  f.n = (R * fr.n0).normalized();
  f.right = R * fr.right;
  f.right = (f.right - f.right.dot(f.n) * f.n).normalized();
  f.up = f.n.cross(f.right);
  if ((fr.cam - f.centre).dot(f.n) <= 0)
    m.fail("facet " + std::to_string(f.id) + " is tilted so far that the camera sees its back");
  return f;
}

// Frame markers: left, right, top, bottom of the array (as the camera sees
// it), each centred on its side, its printed margin clear of the facets.
std::vector<FrameTag> parse_frame_tags(const YamlMap& ft, const MirrorArray& a, const ArrayFrame& fr) {
  ft.known({"ids", "size"});
  ft.check_all_read();
  const YamlValue idv = ft.get("ids");
  const std::vector<double> ids = idv.numbers();
  if (ids.empty() || ids.size() > 4) idv.fail("a list of 1 to 4 tag ids (left, right, top, bottom)");
  const double size = ft.get("size").positive();
  // The printed pattern spans size * 10 / 8 (tag36h11, the default family).
  const double half_print = 0.5 * size * 10.0 / 8.0, margin = 0.25 * size;
  const double half_w = 0.5 * (a.columns * a.facet_width + (a.columns - 1) * a.gap);
  const double half_h = 0.5 * (a.rows * a.facet_height + (a.rows - 1) * a.gap);
  const Vec3 &right = fr.right, &up = fr.up;
  const std::array<Vec3, 4> offsets = {-(half_w + margin + half_print) * right, (half_w + margin + half_print) * right,
                                       (half_h + margin + half_print) * up, -(half_h + margin + half_print) * up};
  std::vector<FrameTag> tags;
  for (std::size_t i = 0; i < ids.size(); ++i) {
    if (ids[i] != std::floor(ids[i]) || ids[i] < 0 || ids[i] > 1e6) idv.fail("non-negative integer tag ids");
    for (std::size_t j = 0; j < i; ++j)
      if (ids[j] == ids[i]) idv.fail("distinct tag ids");
    FrameTag t;
    t.id = static_cast<int>(ids[i]);
    t.size = size;
    // Tag frame (docs/design.md): x right, y down, z into the tag; the printed
    // face looks along -z, toward the camera.
    Mat3 R;
    R.col(2) = -fr.n0;
    R.col(1) = -up;
    R.col(0) = R.col(1).cross(R.col(2));
    t.T_world_tag.block<3, 3>(0, 0) = R;
    t.T_world_tag.block<3, 1>(0, 3) = fr.centre + offsets[i];
    tags.push_back(t);
  }
  return tags;
}

MirrorArray parse_mirrors(const YamlMap& m, const Rig& rig) {
  m.known({"rows", "columns", "facet_size", "gap", "centre", "facing", "up", "tilt", "target", "tilts_deg",
           "reflectance", "frame_tags"});
  MirrorArray a = parse_array_size(m);
  const ArrayFrame frame = parse_array_frame(m, rig);
  const FacetTilts tilts = parse_facet_tilts(m, a);
  for (int r = 0; r < a.rows; ++r)
    for (int c = 0; c < a.columns; ++c) a.facets.push_back(place_facet(m, a, frame, tilts, r, c));
  if (m.has("frame_tags")) a.frame_tags = parse_frame_tags(m.get("frame_tags").map(), a, frame);
  return a;
}

SensorModelOptions parse_sensor(const YamlMap& m) {
  m.known({"responsivity", "full_well_e", "shot_noise", "read_noise_e", "adc_bits", "gain_e_per_dn",
           "black_level_dn", "vignetting"});
  SensorModelOptions s;
  s.enabled = true;
  s.responsivity = m.number("responsivity", s.responsivity);
  s.full_well_e = m.number("full_well_e", s.full_well_e);
  s.shot_noise = m.boolean("shot_noise", s.shot_noise);
  s.read_noise_e = m.number("read_noise_e", s.read_noise_e);
  if (m.has("adc_bits")) s.adc_bits = m.get("adc_bits").integer_in(1, 16);
  s.gain_e_per_dn = m.number("gain_e_per_dn", s.gain_e_per_dn);
  s.black_level_dn = m.number("black_level_dn", s.black_level_dn);
  if (m.has("vignetting")) {
    const YamlValue v = m.get("vignetting");
    if (v.is_sequence()) {
      const auto c = v.numbers();
      if (c.size() != 3) v.fail("none, cos4, or three polynomial coefficients [v1, v2, v3]");
      s.vignetting = "polynomial";
      s.vignetting_poly = {c[0], c[1], c[2]};
    } else {
      s.vignetting = v.one_of({"none", "cos4"});
    }
  }
  try {
    s.Check("sensor");
  } catch (const InputError& e) {
    // Point at the key the message names ("sensor.<key>: ..."), else the section.
    const std::string& msg = e.detail();
    std::string key;
    if (msg.rfind("sensor.", 0) == 0) key = msg.substr(7, msg.find_first_of(":[", 7) - 7);
    if (key == "vignetting_poly") key = "vignetting";
    throw InputError(!key.empty() && m.has(key) ? m.get(key).where() : m.where(), msg);
  }
  return s;
}

CameraModel parse_camera(const YamlMap& m) {
  m.known({"width", "height", "fx", "fy", "cx", "cy", "dist", "exposure_s", "line_delay_s"});
  CameraModel c;
  c.width = m.get("width").integer_in(1, kMaxInt);
  c.height = m.get("height").integer_in(1, kMaxInt);
  // Each view is rendered as R, G, B in double before the sensor model.
  if (const std::string why = image_size_problem(c.width, c.height, 3, 8); !why.empty())
    throw InputError(m.get("width").where(), "camera: " + why);
  c.fx = m.get("fx").positive();
  c.fy = m.get("fy").positive();
  c.cx = m.number("cx", 0.5 * c.width - 0.5);
  c.cy = m.number("cy", 0.5 * c.height - 0.5);
  if (m.has("dist")) {
    const YamlValue d = m.get("dist");
    const auto v = d.numbers();
    if (v.size() != 4 && v.size() != 5) d.fail("[k1, k2, p1, p2] or [k1, k2, p1, p2, k3]");
    for (std::size_t k = 0; k < v.size(); ++k) c.dist[k] = v[k];
  }
  return c;
}

}  // namespace

Rigid3 camera_look_at(const Vec3& position, const Vec3& target, const Vec3& up) {
  const Vec3 z = (target - position).normalized();
  const Vec3 x = z.cross(up).normalized();
  const Vec3 y = z.cross(x);
  Rigid3 T = Rigid3::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = y;
  T.linear().col(2) = z;
  T.translation() = position;
  return T;
}

Vec3 Facet::corner(int k) const {
  static const double sx[4] = {-1, 1, 1, -1}, sy[4] = {1, 1, -1, -1};
  return centre + sx[k] * 0.5 * width * right + sy[k] * 0.5 * height * up;
}

Mat4 Facet::reflection() const {
  Mat4 M = Mat4::Identity();
  M.block<3, 3>(0, 0) -= 2 * n * n.transpose();
  M.block<3, 1>(0, 3) = 2 * d() * n;
  return M;
}

Rigid3 pose_at_time(const std::vector<View>& views, double t) {
  LFSIM_CHECK(!views.empty());
  if (views.size() == 1) return views[0].T_world_cam;
  std::size_t i = 0;
  while (i + 2 < views.size() && t > views[i + 1].time_s) ++i;
  const View &a = views[i], &b = views[i + 1];
  const double f = (t - a.time_s) / (b.time_s - a.time_s);
  Rigid3 T = Rigid3::Identity();
  const Eigen::Quaterniond qa(a.T_world_cam.linear()), qb(b.T_world_cam.linear());
  // slerp extrapolates poorly; outside [0, 1] extend the relative rotation.
  const Eigen::Quaterniond rel = qa.conjugate() * qb;
  const Eigen::AngleAxisd aa(rel);
  T.linear() = (qa * Eigen::Quaterniond(Eigen::AngleAxisd(f * aa.angle(), aa.axis()))).toRotationMatrix();
  T.translation() = a.T_world_cam.translation() + f * (b.T_world_cam.translation() - a.T_world_cam.translation());
  return T;
}

void apply_overrides(Rig& rig, int spp, const std::string& integrator) {
  if (spp <= 0 && integrator.empty()) return;
  Hasher h;
  h.add(rig.fingerprint);
  if (spp > 0) {
    rig.render.spp = spp;
    h.add("spp=" + std::to_string(spp));
  }
  if (!integrator.empty()) {
    rig.render.integrator = integrator;
    h.add("integrator=" + integrator);
  }
  rig.fingerprint = h.hex();
}

std::filesystem::path builtin_rig_path(const std::string& name) {
  const std::filesystem::path p = std::filesystem::path(LFSIM_RIG_DIR) / (name + ".yaml");
  std::error_code ec;  // a name too long for a path is no rig, not an exception
  return std::filesystem::exists(p, ec) ? p : std::filesystem::path();
}

std::vector<std::string> builtin_rig_names() {
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(LFSIM_RIG_DIR))
    if (e.path().extension() == ".yaml") names.push_back(e.path().stem().string());
  std::sort(names.begin(), names.end());
  return names;
}

std::string builtin_rig_summary(const std::string& name) {
  std::ifstream in(builtin_rig_path(name));
  std::string line;
  while (std::getline(in, line))
    if (line.rfind("# ", 0) == 0) {
      // "# name: summary" -> "summary"
      std::string text = line.substr(2);
      if (text.rfind(name + ": ", 0) == 0) text = text.substr(name.size() + 2);
      return text;
    }
  return "";
}

namespace {

// ---- rig file sections ------------------------------------------------------

// The argument as a path, else the built-in rig of that name.
std::filesystem::path resolve_rig_file(const std::string& rig_argument) {
  std::filesystem::path file = rig_argument;
  std::error_code ec;  // an argument too long for a path: no such file
  if (!std::filesystem::exists(file, ec)) {
    const auto builtin = builtin_rig_path(rig_argument);
    if (builtin.empty()) {
      std::string names;
      for (const auto& n : builtin_rig_names()) names += " " + n;
      throw InputError(rig_argument + ": no such rig file, and not a built-in rig (built-in:" + names + ")");
    }
    file = builtin;
  }
  return std::filesystem::absolute(file).lexically_normal();
}

// scene: a built-in name or a path relative to the rig file.
std::filesystem::path resolve_scene(const YamlMap& root, const std::filesystem::path& rig_file) {
  const YamlValue scene_v = root.get("scene");
  const std::string scene_arg = scene_v.string();
  std::filesystem::path scene_path = scene_arg;
  if (scene_path.is_relative()) scene_path = rig_file.parent_path() / scene_path;
  std::error_code ec;  // a name too long for a path (ENAMETOOLONG): no such file
  if (!std::filesystem::exists(scene_path, ec)) {
    scene_path = scenes::builtin_scene_path(scene_arg);
    if (scene_path.empty())
      throw InputError(scene_v.where(), "scene: '" + scene_arg + "' is neither a file (relative to the rig) nor a built-in scene");
  }
  check_input_file(scene_path, "the scene file", kMaxTextFileBytes, scene_v.where());
  return std::filesystem::absolute(scene_path).lexically_normal();
}

void read_defines(const YamlMap& root, const std::string& fname, Rig& rig) {
  if (!root.has("defines")) return;
  const YAML::Node d = root.get("defines").node();
  if (!d.IsMap()) root.get("defines").fail("a mapping of scene default names to values");
  for (auto it = d.begin(); it != d.end(); ++it) {
    if (!it->second.IsScalar()) YamlValue(it->second, fname, "defines." + it->first.Scalar()).fail("a value");
    rig.defines[it->first.Scalar()] = it->second.Scalar();
  }
}

void read_render(const YamlMap& root, Rig& rig) {
  if (!root.has("render")) return;
  const YamlMap r = root.get("render").map();
  r.known({"spp", "integrator", "seed"});
  if (r.has("spp")) rig.render.spp = r.get("spp").integer_in(1, kMaxRigSpp);
  rig.render.integrator = r.string("integrator", "");
  if (r.has("seed")) rig.render.seed = static_cast<std::uint64_t>(r.get("seed").integer_at_least(0));
  r.check_all_read();
}

void read_camera(const YamlMap& root, Rig& rig) {
  if (!root.has("camera")) return;
  const YamlMap c = root.get("camera").map();
  rig.camera = parse_camera(c);
  if (c.has("exposure_s")) rig.exposure_s = c.get("exposure_s").positive();
  if (c.has("line_delay_s")) {
    const YamlValue d = c.get("line_delay_s");
    const double delay = d.number();
    if (!(delay >= 0)) d.fail("a line delay of at least 0 seconds (0: a global shutter)");
    rig.line_delay_s = delay;
  }
  try {
    rig.camera->Check();
  } catch (const InputError& e) {
    throw InputError(c.where(), "camera: " + e.detail());
  }
  c.check_all_read();
}

void read_sensor(const YamlMap& root, Rig& rig) {
  if (!root.has("sensor")) return;
  const YamlMap s = root.get("sensor").map();
  rig.sensor = parse_sensor(s);
  s.check_all_read();
}

void read_images(const YamlMap& root, Rig& rig) {
  if (!root.has("images")) return;
  const YamlMap im = root.get("images").map();
  im.known({"encoding", "bits"});
  if (im.has("encoding")) rig.images.encoding = im.get("encoding").one_of({"srgb", "linear"});
  if (im.has("bits")) {
    const YamlValue b = im.get("bits");
    const long long bits = b.integer();
    if (bits != 8 && bits != 16) b.fail("8 or 16");
    rig.images.bits = static_cast<int>(bits);
  }
  im.check_all_read();
}

void read_timing(const YamlMap& root, Rig& rig) {
  if (!root.has("timing")) return;
  const YamlMap t = root.get("timing").map();
  t.known({"frame_interval_s"});
  rig.frame_interval_s = t.get("frame_interval_s").positive();
  t.check_all_read();
}

// After capture: an array of cameras has nothing that moves.
void read_motion_blur(const YamlMap& root, Rig& rig) {
  if (!root.has("motion_blur")) return;
  const YamlMap mb = root.get("motion_blur").map();
  mb.known({"steps"});
  rig.motion_blur.enabled = true;
  rig.motion_blur.steps = mb.has("steps") ? mb.get("steps").integer_in(2, kMaxRigSpp) : 8;
  rig.motion_blur.where = mb.has("steps") ? mb.get("steps").where() : mb.where();
  mb.check_all_read();
  // read_render came first; a scene's own spp is checked by simulate.
  if (rig.render.spp > 0 && rig.motion_blur.steps > rig.render.spp)
    throw InputError(rig.motion_blur.where, "motion_blur: " + std::to_string(rig.motion_blur.steps) +
                                                " steps exceed render.spp " + std::to_string(rig.render.spp) +
                                                "; expected at most one step per sample (each sub-frame takes spp / steps)");
  if (rig.capture == "array")
    throw InputError(mb.where(), "motion_blur: no motion blur for a simultaneous camera array (nothing moves)");
}

// path: the views, then their names and capture times (after capture, timing
// and motion_blur).
void read_path(const YamlMap& root, Rig& rig) {
  const YamlMap path = root.get("path").map();
  rig.path_type = path.get("type").one_of({"grid", "orbit", "cap", "line", "poses", "tum"});
  if (rig.path_type == "grid") parse_grid(path, rig);
  else if (rig.path_type == "orbit") parse_orbit(path, rig);
  else if (rig.path_type == "cap") parse_cap(path, rig);
  else if (rig.path_type == "line") parse_line(path, rig);
  else if (rig.path_type == "poses") parse_poses(path, rig);
  else parse_tum(path, rig);
  path.check_all_read();
  if (rig.views.empty()) path.fail("the path has no views");
  if (rig.views.size() > 100000) path.fail("more than 100000 views");
  for (std::size_t i = 0; i < rig.views.size(); ++i) {
    rig.views[i].name = view_name(rig.capture, i);
    if (rig.path_type != "tum") rig.views[i].time_s = rig.capture == "array" ? 0.0 : i * rig.frame_interval_s;
    else if (rig.capture == "array") rig.views[i].time_s = 0.0;
  }
  if (rig.motion_blur.enabled && rig.views.size() < 2)
    throw InputError(root.get("motion_blur").where(), "motion_blur: needs a moving camera: a path of at least 2 views");
}

// After the path: row times must stay within the frame, and an array of
// cameras has nothing that moves during a frame.
void check_line_delay(const YamlMap& root, const Rig& rig) {
  if (rig.line_delay_s == 0) return;
  const YamlValue d = root.get("camera").map().get("line_delay_s");
  const std::string key = "camera.line_delay_s: ";
  if (rig.capture == "array")
    throw InputError(d.where(), key + "no rolling shutter for a simultaneous camera array (nothing moves); "
                                      "expected 0 or capture: sequential");
  // The frame period: the time between consecutive views (the shortest, for
  // a TUM trajectory's own timestamps).
  double period = std::numeric_limits<double>::infinity();
  for (std::size_t i = 1; i < rig.views.size(); ++i)
    period = std::min(period, rig.views[i].time_s - rig.views[i - 1].time_s);
  if (rig.views.size() < 2) period = rig.frame_interval_s;
  const double readout = rig.line_delay_s * rig.camera->height;
  if (readout > period) {
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "%g s x %d rows = %g s of readout is longer than the frame period %g s; expected at most %g s",
                  rig.line_delay_s, rig.camera->height, readout, period, period / rig.camera->height);
    throw InputError(d.where(), key + buf);
  }
}

// After the path: the array's base normal faces the first view's camera.
void read_mirrors(const YamlMap& root, Rig& rig) {
  if (!root.has("mirrors")) return;
  const YamlMap m = root.get("mirrors").map();
  rig.mirrors = parse_mirrors(m, rig);
  m.check_all_read();
}

void read_exports(const YamlMap& root, Rig& rig) {
  if (!root.has("exports")) return;
  for (const auto& e : root.get("exports").items()) rig.exports.push_back(e.one_of({"colmap", "tum", "hci", "euroc", "kalibr"}));
}

void read_dataset(const YamlMap& root, Rig& rig) {
  if (!root.has("dataset")) return;
  const YamlMap d = root.get("dataset").map();
  d.known({"intrinsics", "marker_map", "facet_layout"});
  rig.dataset.intrinsics = d.boolean("intrinsics", true);
  rig.dataset.marker_map = d.boolean("marker_map", true);
  rig.dataset.facet_layout = d.boolean("facet_layout", true);
  d.check_all_read();
}

// ---- parameters --------------------------------------------------------------

bool is_parameter_name(const std::string& s) {
  if (s.empty() || !(std::isalpha(static_cast<unsigned char>(s[0])) || s[0] == '_')) return false;
  return std::all_of(s.begin(), s.end(), [](char c) { return std::isalnum(static_cast<unsigned char>(c)) || c == '_'; });
}

std::string parameter_list(const std::map<std::string, std::string>& params) {
  if (params.empty()) return "the rig declares no parameters";
  std::string list;
  for (const auto& [k, v] : params) list += (list.empty() ? "" : ", ") + k + " (default " + v + ")";
  return "its parameters: " + list;
}

// parameters: name -> default scalar, then the command line's values (-D),
// each of which must name a declared parameter.
std::map<std::string, std::string> read_parameters(const YAML::Node& root, const std::string& fname,
                                                   const std::map<std::string, std::string>& overrides) {
  std::map<std::string, std::string> params;
  if (const YAML::Node p = root["parameters"]) {
    if (!p.IsMap()) YamlValue(p, fname, "parameters").fail("a mapping of parameter names to default values");
    for (auto it = p.begin(); it != p.end(); ++it) {
      const std::string name = it->first.Scalar();
      const YamlValue v(it->second, fname, "parameters." + name);
      if (!is_parameter_name(name))
        throw InputError(YamlValue(it->first, fname, "parameters").where(),
                         "parameters: '" + name + "' is not a parameter name (letters, digits and _, not first a digit)");
      if (!it->second.IsScalar()) v.fail("a default value (a number or a word)");
      if (!params.emplace(name, it->second.Scalar()).second)
        throw InputError(v.where(), "parameters: '" + name + "' given twice");
    }
  }
  const std::map<std::string, std::string> defaults = params;
  for (const auto& [name, value] : overrides) {
    const auto it = params.find(name);
    if (it == params.end())
      throw InputError(fname + ": -D " + name + "=" + value + ": not a parameter of this rig (" +
                       parameter_list(defaults) + ")");
    it->second = value;
  }
  return params;
}

// Replaces $name and ${name} in one scalar; `key` and the node's mark for errors.
// A '$' not followed by a name is kept as it is.
// Substitution is bounded (docs/rigs.md, Parameters): a value of at most
// 1 MiB after substitution, and 64 MiB of substituted values in one rig, so
// that a long parameter named many times cannot exhaust memory.
constexpr std::size_t kMaxSubstitutedValueBytes = std::size_t{1} << 20;
constexpr std::size_t kMaxSubstitutedTotalBytes = std::size_t{64} << 20;

std::string substituted(const YAML::Node& n, const std::string& fname, const std::string& key,
                        const std::map<std::string, std::string>& params, std::size_t& total) {
  const std::string& s = n.Scalar();
  std::string out;
  std::size_t i = 0;
  while (i < s.size()) {
    if (s[i] != '$') {
      out += s[i++];
      continue;
    }
    const bool braced = i + 1 < s.size() && s[i + 1] == '{';
    const std::size_t start = i + (braced ? 2 : 1);
    std::size_t end = start;
    while (end < s.size() && (std::isalnum(static_cast<unsigned char>(s[end])) || s[end] == '_')) ++end;
    const std::string name = s.substr(start, end - start);
    if (!is_parameter_name(name) || (braced && (end >= s.size() || s[end] != '}'))) {
      out += s[i++];
      continue;
    }
    const auto it = params.find(name);
    if (it == params.end())
      throw InputError(YamlValue(n, fname, key).where(),
                       key + ": '$" + name + "' names no declared parameter (" + parameter_list(params) + ")");
    if (out.size() + it->second.size() > kMaxSubstitutedValueBytes)
      throw InputError(YamlValue(n, fname, key).where(),
                       key + ": the value grows beyond " + byte_size_text(kMaxSubstitutedValueBytes) +
                           " by parameter substitution ($" + name + " holds " +
                           byte_size_text(static_cast<double>(it->second.size())) + "); expected values of at most " +
                           byte_size_text(kMaxSubstitutedValueBytes) + " after substitution");
    out += it->second;
    i = end + (braced ? 1 : 0);
  }
  total += out.size();
  if (total > kMaxSubstitutedTotalBytes)
    throw InputError(YamlValue(n, fname, key).where(),
                     key + ": parameter substitution has produced " + byte_size_text(static_cast<double>(total)) +
                         " of values; expected at most " + byte_size_text(kMaxSubstitutedTotalBytes) + " in one rig");
  return out;
}

// Substitutes the parameters into every scalar value of the tree (not into
// keys, and not into the parameters mapping itself).
void substitute_parameters(YAML::Node node, const std::string& fname, const std::string& key,
                           const std::map<std::string, std::string>& params, std::size_t& total) {
  if (node.IsScalar()) {
    if (node.Scalar().find('$') != std::string::npos) node = substituted(node, fname, key, params, total);
  } else if (node.IsSequence()) {
    for (std::size_t i = 0; i < node.size(); ++i)
      substitute_parameters(node[i], fname, key + "[" + std::to_string(i) + "]", params, total);
  } else if (node.IsMap()) {
    for (auto it = node.begin(); it != node.end(); ++it) {
      const std::string k = it->first.Scalar();
      if (key.empty() && k == "parameters") continue;
      substitute_parameters(it->second, fname, key.empty() ? k : key + "." + k, params, total);
    }
  }
}

// Checks across sections, once every key has been read: an unknown top-level
// key first, then combinations no single section can refuse.
void check_rig(const YamlMap& root, const Rig& rig) {
  root.known({"name", "parameters", "scene", "defines", "render", "camera", "exposure_s", "sensor", "images", "timing",
              "capture", "motion_blur", "path", "mirrors", "aov", "exports", "dataset"});
  root.check_all_read();
  if (!rig.sensor.enabled && rig.images.encoding == "linear" && rig.images.bits == 8)
    throw InputError(root.get("images").where(),
                     "images: linear 8-bit images lose most of the dark range; use bits: 16 for linear");
}

// Fingerprint: the rig and scene bytes, the defines, the poses and the version.
std::string rig_fingerprint(const Rig& rig) {
  Hasher h;
  h.add_file(rig.file);
  h.add_file(rig.scene_path);
  for (const auto& [k, v] : rig.defines) h.add(k + "=" + v);
  for (const auto& [k, v] : rig.parameters) h.add("parameter:" + k + "=" + v);
  // The poses too: a TUM trajectory file is outside the rig file.
  for (const View& v : rig.views) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.17g", v.time_s);
    h.add(v.name + "@" + buf);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) {
        std::snprintf(buf, sizeof buf, "%.17g", v.T_world_cam.matrix()(r, c));
        h.add(buf);
      }
  }
  h.add(LFSIM_VERSION);
  return h.hex();
}

}  // namespace

Rig load_rig(const std::string& rig_argument, const std::map<std::string, std::string>& parameters) {
  Rig rig;
  rig.file = resolve_rig_file(rig_argument);
  const std::string fname = rig.file.string();
  const YAML::Node root_node = load_yaml_file(fname);
  if (!root_node.IsMap()) throw InputError(SourceLocation{fname, 1, 1}, "a rig file is a YAML mapping of keys (see docs/rigs.md)");
  rig.parameters = read_parameters(root_node, fname, parameters);
  std::size_t substituted_bytes = 0;
  substitute_parameters(root_node, fname, "", rig.parameters, substituted_bytes);
  const YamlMap root(root_node, fname, "");
  rig.name = root.string("name", rig.file.stem().string());
  rig.scene_path = resolve_scene(root, rig.file);
  read_defines(root, fname, rig);
  read_render(root, rig);
  read_camera(root, rig);
  if (root.has("exposure_s")) rig.exposure_s = root.get("exposure_s").positive();
  read_sensor(root, rig);
  read_images(root, rig);
  read_timing(root, rig);
  if (root.has("capture")) rig.capture = root.get("capture").one_of({"sequential", "array"});
  read_motion_blur(root, rig);
  read_path(root, rig);
  check_line_delay(root, rig);
  read_mirrors(root, rig);
  rig.aov = root.boolean("aov", false);
  read_exports(root, rig);
  read_dataset(root, rig);
  check_rig(root, rig);
  rig.fingerprint = rig_fingerprint(rig);
  return rig;
}

}  // namespace lfsim::sim
