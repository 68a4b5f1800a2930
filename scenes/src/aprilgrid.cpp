#include "lfsim/scenes/aprilgrid.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <set>

#include <yaml-cpp/yaml.h>

#include "lfsim/core/apriltag.h"
#include "lfsim/core/error.h"
#include "polygon.h"

namespace lfsim::scenes {

void AprilGrid::Check() const {
  const TagFamilyInfo& f = tag_family(family);
  if (f.reversed_border)
    throw InputError("aprilgrid: family " + family +
                     " has data bits outside its quad; a grid takes tag36h11b2, tag36h11, tag25h9 or tag16h5");
  if (rows < 1 || cols < 1) throw InputError("aprilgrid: tagRows and tagCols must be at least 1");
  if (!(size > 0) || !std::isfinite(size)) throw InputError("aprilgrid: tagSize must be a positive length in metres");
  if (!(spacing > 0 && spacing <= 1))
    throw InputError("aprilgrid: tagSpacing must lie in (0, 1] (the gap between tags as a fraction of tagSize)");
  if (first_id < 0 || static_cast<long long>(first_id) + static_cast<long long>(rows) * cols > f.ncodes)
    throw InputError("aprilgrid: ids " + std::to_string(first_id) + ".." +
                     std::to_string(static_cast<long long>(first_id) + static_cast<long long>(rows) * cols - 1) +
                     " do not fit in " + family + " (0.." + std::to_string(f.ncodes - 1) + ")");
  if (!std::isfinite(margin)) throw InputError("aprilgrid: margin must be a length in metres");
  if (!(black >= 0 && black <= 1) || !(white >= 0 && white <= 1))
    throw InputError("aprilgrid: reflectances 'black' and 'white' must lie in [0, 1]");
}

Vec2 AprilGrid::lo() const {
  const double m = margin < 0 ? 0.5 * size : margin;
  return Vec2::Constant(-spacing * size - m);
}

Vec2 AprilGrid::hi() const {
  const double m = margin < 0 ? 0.5 * size : margin;
  return Vec2(cols * pitch() + m, rows * pitch() + m);
}

TagMarker AprilGrid::tag(int r, int c) const {
  LFSIM_CHECK(r >= 0 && r < rows && c >= 0 && c < cols);
  TagMarker t;
  t.family = family;
  t.id = first_id + r * cols + c;
  t.size = size;
  t.black = black;
  t.white = white;
  // Tag frame: x along the grid's x, y down the printed tag (grid -y), z into
  // the board (grid -z).
  Rigid3 T_grid_tag = Rigid3::Identity();
  T_grid_tag.linear() = Vec3(1, -1, -1).asDiagonal();
  T_grid_tag.translation() = Vec3(c * pitch() + 0.5 * size, r * pitch() + 0.5 * size, 0);
  t.T_world_tag = T_world_grid * T_grid_tag;
  return t;
}

std::vector<TagMarker> AprilGrid::tags() const {
  std::vector<TagMarker> out;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) out.push_back(tag(r, c));
  return out;
}

namespace {

struct Layout {
  const std::vector<std::uint8_t>* pattern;
  int total = 0, quad = 0, start = 0;  // cells: printed, across the quad, first quad cell
};

Layout layout(const AprilGrid& g, int id) {
  const TagFamilyInfo& f = tag_family(g.family);
  return {&tag_pattern(g.family, id), f.total_width, f.width_at_border, (f.total_width - f.width_at_border) / 2};
}

// Cell (row from the bottom rb, column cc) of the quad: black?
bool black_cell(const Layout& l, int rb, int cc) {
  const int row = l.start + (l.quad - 1 - rb), col = l.start + cc;
  return (*l.pattern)[row * l.total + col] == 0;
}

int floor_div(double x, double step) { return static_cast<int>(std::floor(x / step)); }

}  // namespace

double AprilGrid::reflectance(double x, double y) const {
  const double p = pitch();
  const int c = floor_div(x, p), r = floor_div(y, p);
  const double u = x - c * p, v = y - r * p;
  if (u < size && v < size) {
    if (r < 0 || r >= rows || c < 0 || c >= cols) return white;
    const Layout l = layout(*this, first_id + r * cols + c);
    const double cell = size / l.quad;
    const int rb = std::min(l.quad - 1, floor_div(v, cell)), cc = std::min(l.quad - 1, floor_div(u, cell));
    return black_cell(l, rb, cc) ? black : white;
  }
  // A corner square fills the crossing of two gaps.
  if (u >= size && v >= size && r >= -1 && r < rows && c >= -1 && c < cols) return black;
  return white;
}

double AprilGrid::average_reflectance(const std::vector<Vec2>& polygon) const {
  const double total = detail::polygon_area(polygon);
  if (!(total > 0)) {
    Vec2 m = Vec2::Zero();
    for (const Vec2& q : polygon) m += q;
    m /= std::max<std::size_t>(1, polygon.size());
    return reflectance(m.x(), m.y());
  }
  Vec2 lo_p = polygon[0], hi_p = polygon[0];
  for (const Vec2& q : polygon) lo_p = lo_p.cwiseMin(q), hi_p = hi_p.cwiseMax(q);
  const double p = pitch(), gap = spacing * size;
  const int c0 = std::max(-1, floor_div(lo_p.x(), p)), c1 = std::min(cols - 1, floor_div(hi_p.x(), p));
  const int r0 = std::max(-1, floor_div(lo_p.y(), p)), r1 = std::min(rows - 1, floor_div(hi_p.y(), p));
  double black_area = 0;
  std::vector<Vec2> a, b;
  for (int r = r0; r <= r1; ++r)
    for (int c = c0; c <= c1; ++c) {
      const double x0 = c * p, y0 = r * p;
      // The square at the crossing above and right of tag (r, c).
      black_area += detail::area_in_box(polygon, x0 + size, y0 + size, x0 + size + gap, y0 + size + gap, a, b);
      if (r < 0 || c < 0) continue;
      if (hi_p.x() < x0 || lo_p.x() > x0 + size || hi_p.y() < y0 || lo_p.y() > y0 + size) continue;
      const Layout l = layout(*this, first_id + r * cols + c);
      const double cell = size / l.quad;
      const int cc0 = std::max(0, floor_div(lo_p.x() - x0, cell)), cc1 = std::min(l.quad - 1, floor_div(hi_p.x() - x0, cell));
      const int rb0 = std::max(0, floor_div(lo_p.y() - y0, cell)), rb1 = std::min(l.quad - 1, floor_div(hi_p.y() - y0, cell));
      for (int rb = rb0; rb <= rb1; ++rb)
        for (int cc = cc0; cc <= cc1; ++cc)
          if (black_cell(l, rb, cc))
            black_area += detail::area_in_box(polygon, x0 + cc * cell, y0 + rb * cell, x0 + (cc + 1) * cell,
                                              y0 + (rb + 1) * cell, a, b);
    }
  const double f = std::clamp(black_area / total, 0.0, 1.0);
  return f * black + (1 - f) * white;
}

// ---- Kalibr's target YAML -------------------------------------------------------

namespace {

SourceLocation where(const std::filesystem::path& file, const YAML::Node& n) {
  const YAML::Mark m = n.Mark();
  return {file.string(), m.line >= 0 ? m.line + 1 : 0, m.column >= 0 ? m.column + 1 : 0};
}

template <class T>
T scalar(const std::filesystem::path& file, const YAML::Node& root, const char* key, const char* expected) {
  const YAML::Node n = root[key];
  if (!n) throw InputError(where(file, root), std::string("missing key '") + key + "' (" + expected + ")");
  if (!n.IsScalar()) throw InputError(where(file, n), std::string(key) + ": expected " + expected);
  try {
    return n.as<T>();
  } catch (const YAML::Exception&) {
    throw InputError(where(file, n), std::string(key) + ": expected " + expected + ", got '" + n.Scalar() + "'");
  }
}

}  // namespace

void read_kalibr_aprilgrid(const std::filesystem::path& file, AprilGrid& grid) {
  std::ifstream in(file, std::ios::binary);
  if (!in) throw InputError(file.string() + ": cannot open the Kalibr target file");
  YAML::Node root;
  try {
    root = YAML::Load(in);
  } catch (const YAML::Exception& e) {
    throw InputError(SourceLocation{file.string(), e.mark.line + 1, e.mark.column + 1},
                     "not valid YAML (" + e.msg + ")");
  }
  if (!root.IsMap())
    throw InputError(SourceLocation{file.string(), 1, 1}, "expected a Kalibr target: a mapping with target_type 'aprilgrid'");
  const std::string type = scalar<std::string>(file, root, "target_type", "'aprilgrid'");
  if (type != "aprilgrid")
    throw InputError(where(file, root["target_type"]),
                     "target_type: expected 'aprilgrid', got '" + type + "' (only Kalibr's AprilGrid is a marker shape)");
  static const std::set<std::string> known = {"target_type", "tagCols", "tagRows", "tagSize", "tagSpacing", "codeOffset"};
  for (auto it = root.begin(); it != root.end(); ++it)
    if (!known.count(it->first.Scalar()))
      throw InputError(where(file, it->first), "unknown key '" + it->first.Scalar() +
                                                   "' in an aprilgrid target (expected target_type, tagCols, tagRows, "
                                                   "tagSize, tagSpacing, codeOffset)");
  AprilGrid g = grid;
  g.cols = scalar<int>(file, root, "tagCols", "a positive number of tags");
  if (g.cols < 1) throw InputError(where(file, root["tagCols"]), "tagCols: expected a positive number of tags");
  g.rows = scalar<int>(file, root, "tagRows", "a positive number of tags");
  if (g.rows < 1) throw InputError(where(file, root["tagRows"]), "tagRows: expected a positive number of tags");
  g.size = scalar<double>(file, root, "tagSize", "the tag's edge in metres");
  if (!(g.size > 0) || !std::isfinite(g.size))
    throw InputError(where(file, root["tagSize"]), "tagSize: expected a positive length in metres");
  g.spacing = scalar<double>(file, root, "tagSpacing", "the gap between tags as a fraction of tagSize");
  if (!(g.spacing > 0 && g.spacing <= 1))
    throw InputError(where(file, root["tagSpacing"]), "tagSpacing: expected a ratio in (0, 1] of tagSize");
  if (root["codeOffset"]) {
    g.first_id = scalar<int>(file, root, "codeOffset", "the id of the first tag");
    if (g.first_id < 0) throw InputError(where(file, root["codeOffset"]), "codeOffset: expected a non-negative tag id");
  }
  try {
    g.Check();
  } catch (const InputError& e) {
    throw InputError(SourceLocation{file.string(), 1, 1}, e.detail());
  }
  grid = g;
}

}  // namespace lfsim::scenes
