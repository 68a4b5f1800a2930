#include "lfsim/scenes/board.h"

#include <algorithm>
#include <cmath>

#include "lfsim/core/error.h"
#include "polygon.h"

namespace lfsim::scenes {
namespace {

int floor_div(double x, double step) { return static_cast<int>(std::floor(x / step)); }

// A marker's printed cells: (bits + 2) across, a 1-cell black border.
struct MarkerCells {
  const ArucoDictionary* dict = nullptr;
  int n = 0;  // cells across, bits + 2
  bool black(int id, int r, int c) const {
    if (r == 0 || c == 0 || r == n - 1 || c == n - 1) return true;
    const std::size_t bits = static_cast<std::size_t>(dict->bits);
    return dict->table[(static_cast<std::size_t>(id) * bits + (r - 1)) * bits + (c - 1)] == 0;
  }
};

MarkerCells marker_cells(const ArucoDictionary* dict) {
  MarkerCells m;
  if (!dict) return m;
  m.dict = dict;
  m.n = dict->bits + 2;
  return m;
}

// Marker id of the white square (i, j) (the square is white).
int marker_of_square(const BoardLayout& l, int i, int j) {
  // Markers before row i: white squares of the rows above.
  int before = 0;
  for (int r = 0; r < i; ++r) {
    const int first = l.black_square(r, 0) ? 1 : 0;
    before += (l.squares_x - first + 1) / 2;
  }
  return before + j / 2;
}

}  // namespace

void PrintedBoard::Check() const {
  layout.Check();
  if (!std::isfinite(margin)) throw InputError(layout.type + ": margin must be a length in metres");
  if (!(black >= 0 && black <= 1) || !(white >= 0 && white <= 1))
    throw InputError(layout.type + ": reflectances 'black' and 'white' must lie in [0, 1]");
  dict();
}

const ArucoDictionary* PrintedBoard::dict() const {
  if (!layout.is_charuco()) return nullptr;
  if (!dict_) dict_ = &aruco_dictionary(layout.dictionary);
  return dict_;
}

Vec2 PrintedBoard::lo() const {
  const double m = margin < 0 ? layout.square : margin;
  return Vec2::Constant(-m);
}

Vec2 PrintedBoard::hi() const {
  const double m = margin < 0 ? layout.square : margin;
  return Vec2(layout.squares_x * layout.square + m, layout.squares_y * layout.square + m);
}

std::string PrintedBoard::tag_family() const {
  if (!layout.is_charuco()) return "";
  return layout.dictionary == "DICT_APRILTAG_36h11" ? "tag36h11" : layout.dictionary;
}

std::vector<TagMarker> PrintedBoard::tags() const {
  std::vector<TagMarker> out;
  for (int m = 0; m < layout.marker_count(); ++m) {
    const auto [i, j] = layout.marker_square(m);
    TagMarker t;
    t.family = tag_family();
    t.id = m;
    t.size = layout.marker;
    t.black = black;
    t.white = white;
    Rigid3 T_board_tag = Rigid3::Identity();
    if (t.family == "tag36h11") T_board_tag.linear() = Vec3(-1, -1, 1).asDiagonal();  // the code turned 180 deg
    T_board_tag.translation() = Vec3((j + 0.5) * layout.square, (i + 0.5) * layout.square, 0);
    t.T_world_tag = T_world_board * T_board_tag;
    out.push_back(t);
  }
  return out;
}

double PrintedBoard::reflectance(double x, double y) const {
  const double s = layout.square;
  const int j = floor_div(x, s), i = floor_div(y, s);
  if (i < 0 || i >= layout.squares_y || j < 0 || j >= layout.squares_x) return white;
  if (layout.black_square(i, j)) return black;
  if (!layout.is_charuco()) return white;
  const MarkerCells cells = marker_cells(dict());
  const double m = layout.marker, cell = m / cells.n;
  const double u = x - (j * s + 0.5 * (s - m)), v = y - (i * s + 0.5 * (s - m));
  if (!(u >= 0 && u < m && v >= 0 && v < m)) return white;
  const int c = std::min(cells.n - 1, floor_div(u, cell)), r = std::min(cells.n - 1, floor_div(v, cell));
  return cells.black(marker_of_square(layout, i, j), r, c) ? black : white;
}

double PrintedBoard::average_reflectance(const std::vector<Vec2>& polygon) const {
  const double total = detail::polygon_area(polygon);
  if (!(total > 0)) {
    Vec2 c = Vec2::Zero();
    for (const Vec2& q : polygon) c += q;
    c /= std::max<std::size_t>(1, polygon.size());
    return reflectance(c.x(), c.y());
  }
  Vec2 lo_p = polygon[0], hi_p = polygon[0];
  for (const Vec2& q : polygon) lo_p = lo_p.cwiseMin(q), hi_p = hi_p.cwiseMax(q);
  const double s = layout.square, m = layout.marker;
  const int j0 = std::max(0, floor_div(lo_p.x(), s)), j1 = std::min(layout.squares_x - 1, floor_div(hi_p.x(), s));
  const int i0 = std::max(0, floor_div(lo_p.y(), s)), i1 = std::min(layout.squares_y - 1, floor_div(hi_p.y(), s));
  const MarkerCells cells = marker_cells(dict());
  double black_area = 0;
  std::vector<Vec2> a, b;
  for (int i = i0; i <= i1; ++i)
    for (int j = j0; j <= j1; ++j) {
      if (layout.black_square(i, j)) {
        black_area += detail::area_in_box(polygon, j * s, i * s, (j + 1) * s, (i + 1) * s, a, b);
        continue;
      }
      if (!layout.is_charuco()) continue;
      const double x0 = j * s + 0.5 * (s - m), y0 = i * s + 0.5 * (s - m), cell = m / cells.n;
      if (hi_p.x() < x0 || lo_p.x() > x0 + m || hi_p.y() < y0 || lo_p.y() > y0 + m) continue;
      const int id = marker_of_square(layout, i, j);
      const int c0 = std::max(0, floor_div(lo_p.x() - x0, cell)), c1 = std::min(cells.n - 1, floor_div(hi_p.x() - x0, cell));
      const int r0 = std::max(0, floor_div(lo_p.y() - y0, cell)), r1 = std::min(cells.n - 1, floor_div(hi_p.y() - y0, cell));
      for (int r = r0; r <= r1; ++r)
        for (int c = c0; c <= c1; ++c)
          if (cells.black(id, r, c))
            black_area += detail::area_in_box(polygon, x0 + c * cell, y0 + r * cell, x0 + (c + 1) * cell,
                                              y0 + (r + 1) * cell, a, b);
    }
  const double f = std::clamp(black_area / total, 0.0, 1.0);
  return f * black + (1 - f) * white;
}

}  // namespace lfsim::scenes
