// Kalibr's AprilGrid marker shape: the layout against Kalibr's own formulas,
// written out here from GridCalibrationTargetAprilgrid (the target points and
// the point indices of each tag) and kalibr_create_target_pdf (the drawing:
// 2-bit black border, code bits, corner squares); and the reader of Kalibr's
// target YAML with its errors.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <string>

#include "lfsim/core/error.h"
#include "lfsim/scenes/aprilgrid.h"
#include "scratch_dir.h"

namespace lfsim::scenes {
namespace {

AprilGrid test_grid() {
  AprilGrid g;
  g.rows = 4;
  g.cols = 5;
  g.size = 0.05;
  g.spacing = 0.3;
  g.T_world_grid = Rigid3::Identity();
  g.T_world_grid.linear() = Eigen::AngleAxisd(0.4, Vec3(0.3, -0.5, 0.8).normalized()).toRotationMatrix();
  g.T_world_grid.translation() = Vec3(0.2, -1.1, 0.7);
  return g;
}

// Kalibr: the target has 2 tagRows x 2 tagCols points, point (r, c) at
// x = floor(c / 2) (1 + spacing) size + (c mod 2) size, likewise y from r,
// numbered r * 2 tagCols + c; tag id's four points are baseId, baseId + 1,
// baseId + 2 tagCols + 1, baseId + 2 tagCols with
// baseId = floor(id / tagCols) * 2 tagCols * 2 + (id mod tagCols) * 2.
Vec3 kalibr_point(const AprilGrid& g, int index) {
  const int cols = 2 * g.cols, r = index / cols, c = index % cols;
  return Vec3((c / 2) * (1 + g.spacing) * g.size + (c % 2) * g.size,
              (r / 2) * (1 + g.spacing) * g.size + (r % 2) * g.size, 0.0);
}

TEST(AprilGrid, TagCornersAreKalibrsTargetPoints) {
  const AprilGrid g = test_grid();
  g.Check();
  const std::vector<TagMarker> tags = g.tags();
  ASSERT_EQ(tags.size(), 20u);
  const int cols2 = 2 * g.cols;
  for (int id = 0; id < 20; ++id) {
    SCOPED_TRACE(id);
    EXPECT_EQ(tags[id].id, id);
    EXPECT_EQ(tags[id].family, "tag36h11b2");
    EXPECT_DOUBLE_EQ(tags[id].size, g.size);
    const int base = (id / g.cols) * cols2 * 2 + (id % g.cols) * 2;
    const int index[4] = {base, base + 1, base + cols2 + 1, base + cols2};
    for (int k = 0; k < 4; ++k) {
      const Vec3 expected = g.T_world_grid * kalibr_point(g, index[k]);
      EXPECT_LT((tags[id].corner_world(k) - expected).norm(), 1e-12) << "corner " << k;
    }
    // The printed face looks along the grid's +z, so along the tag's -z.
    EXPECT_LT((tags[id].T_world_tag.linear().col(2) + g.T_world_grid.linear().col(2)).norm(), 1e-12);
  }
  // Tag (r, c) = id r * cols + c, with first_id (Kalibr's codeOffset) added.
  AprilGrid o = g;
  o.first_id = 100;
  EXPECT_EQ(o.tag(2, 3).id, 100 + 2 * 5 + 3);
  EXPECT_LT((o.tag(2, 3).corner_world(0) - g.tag(2, 3).corner_world(0)).norm(), 1e-15);
}

// kalibr_create_target_pdf's drawing of tag `code` at lower-left (x0, y0),
// 36 bits: black where the bit is 0, the matrix of bit (6 i + j) rotated by
// 180 degrees (np.rot90(m, 2)), bit (i, j) of the rotated matrix at
// x0 + (j + 2) b, y0 + (7 - i) b with b = size / 10; the 2-bit border black.
bool kalibr_tag_black(std::uint64_t code, double size, double u, double v) {
  const double b = size / 10;
  const int cx = static_cast<int>(std::floor(u / b)), cy = static_cast<int>(std::floor(v / b));
  if (cx < 2 || cx > 7 || cy < 2 || cy > 7) return true;  // the border
  const int j = cx - 2, i = 7 - cy;                        // rotated matrix cell
  const int oi = 5 - i, oj = 5 - j;                        // before the rotation
  return !(code & (std::uint64_t{1} << (6 * oi + oj)));
}

TEST(AprilGrid, PrintedPatternIsKalibrsDrawing) {
  AprilGrid g;
  g.rows = 2;
  g.cols = 2;
  g.size = 0.1;
  g.spacing = 0.3;
  // Kalibr's t36h11 codes for ids 0..3 (its AprilTagCodes.t36h11, the
  // AprilTag 2 code table).
  const std::uint64_t codes[4] = {0xd5d628584, 0xd97f18b49, 0xdd280910e, 0xe479e9c98};
  const double p = g.pitch(), b = g.size / 10;
  int checked = 0;
  for (int id = 0; id < 4; ++id) {
    const double x0 = (id % 2) * p, y0 = (id / 2) * p;  // pos = (x (1 + spacing) size, y (1 + spacing) size)
    for (int cy = 0; cy < 10; ++cy)
      for (int cx = 0; cx < 10; ++cx) {
        const double u = (cx + 0.5) * b, v = (cy + 0.5) * b;
        const bool black = kalibr_tag_black(codes[id], g.size, u, v);
        EXPECT_EQ(g.reflectance(x0 + u, y0 + v), black ? g.black : g.white) << "id " << id << " cell " << cx << "," << cy;
        ++checked;
      }
  }
  EXPECT_EQ(checked, 400);
  // Corner squares (side spacing * size) at each tag corner, outside it:
  // [x0 - s, x0] x [y0 - s, y0], [x0 + size, x0 + size + s] x ..., etc.
  const double s = g.spacing * g.size;
  for (int i = 0; i <= 2; ++i)
    for (int j = 0; j <= 2; ++j) {
      const double cx = j * p - 0.5 * s, cy = i * p - 0.5 * s;
      EXPECT_EQ(g.reflectance(cx, cy), g.black) << "square " << i << "," << j;
      // The gap beside a square (between two tags' sides) is white paper.
      if (j < 2) {
        EXPECT_EQ(g.reflectance(j * p + 0.5 * g.size, cy), g.white);
      }
    }
  EXPECT_EQ(g.reflectance(-2 * s, 0.05), g.white);  // the margin
  // Exact footprint average: a box half on a corner square, half on paper.
  const double h = 0.2 * s;
  const std::vector<Vec2> box = {Vec2(g.size + s - h, g.size + 0.5 * s - h), Vec2(g.size + s + h, g.size + 0.5 * s - h),
                                 Vec2(g.size + s + h, g.size + 0.5 * s + h), Vec2(g.size + s - h, g.size + 0.5 * s + h)};
  EXPECT_NEAR(g.average_reflectance(box), 0.5 * (g.black + g.white), 1e-12);
}

TEST(AprilGrid, ChecksItsValues) {
  AprilGrid g;
  g.spacing = 0;
  EXPECT_THROW(g.Check(), InputError);
  g = AprilGrid();
  g.family = "tagStandard41h12";  // data bits outside the quad
  EXPECT_THROW(g.Check(), InputError);
  g = AprilGrid();
  g.rows = 30;
  g.cols = 20;  // 600 ids > 587 codes of tag36h11
  EXPECT_THROW(g.Check(), InputError);
  g = AprilGrid();
  g.family = "tag36h11";  // AprilTag 3's own 1-bit border
  EXPECT_NO_THROW(g.Check());
}

// ---- Kalibr's target YAML ----------------------------------------------------

std::string error_of(const std::filesystem::path& file) {
  AprilGrid g;
  try {
    read_kalibr_aprilgrid(file, g);
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(KalibrTargetYaml, ReadsKalibrsOwnFile) {
  test::ScratchDir dir("aprilgrid_yaml");
  const auto f = dir.write("april_6x6.yaml",
                           "target_type: 'aprilgrid' #gridtype\n"
                           "tagCols: 6               #number of apriltags\n"
                           "tagRows: 7               #number of apriltags\n"
                           "tagSize: 0.088           #size of apriltag, edge to edge [m]\n"
                           "tagSpacing: 0.3          #ratio of space between tags to tagSize\n"
                           "codeOffset: 12\n");
  AprilGrid g;
  read_kalibr_aprilgrid(f, g);
  EXPECT_EQ(g.cols, 6);
  EXPECT_EQ(g.rows, 7);
  EXPECT_DOUBLE_EQ(g.size, 0.088);
  EXPECT_DOUBLE_EQ(g.spacing, 0.3);
  EXPECT_EQ(g.first_id, 12);
}

TEST(KalibrTargetYaml, ErrorsNameTheFileTheKeyAndTheLine) {
  test::ScratchDir dir("aprilgrid_yaml_bad");
  const std::string good_head = "target_type: 'aprilgrid'\ntagCols: 6\ntagRows: 6\n";
  struct Case {
    std::string text, expect;
  } cases[] = {
      {good_head + "tagSize: -0.088\ntagSpacing: 0.3\n", ":4:10: tagSize: expected a positive length"},
      {good_head + "tagSpacing: 0.3\n", "missing key 'tagSize'"},
      {good_head + "tagSize: big\ntagSpacing: 0.3\n", ":4:10: tagSize: expected the tag's edge in metres, got 'big'"},
      {good_head + "tagSize: 0.088\ntagSpacing: 1.5\n", ":5:13: tagSpacing: expected a ratio in (0, 1]"},
      {"target_type: 'checkerboard'\ntargetCols: 6\n", ":1:14: target_type: expected 'aprilgrid', got 'checkerboard'"},
      {"tagCols: 6\n", "missing key 'target_type'"},
      {good_head + "tagSize: 0.088\ntagSpacing: 0.3\ntagsize: 0.1\n", ":6:1: unknown key 'tagsize'"},
      {"target_type: [aprilgrid\n", "not valid YAML"},
      {"tagCols: 40\ntagRows: 40\ntarget_type: aprilgrid\ntagSize: 0.01\ntagSpacing: 0.3\n", "do not fit in tag36h11b2"},
  };
  int i = 0;
  for (const Case& c : cases) {
    const auto f = dir.write("t" + std::to_string(i++) + ".yaml", c.text);
    const std::string e = error_of(f);
    EXPECT_NE(e.find(f.string()), std::string::npos) << e;
    EXPECT_NE(e.find(c.expect), std::string::npos) << "got: " << e << "\nexpected: " << c.expect;
  }
  const std::string missing = error_of(dir.path() / "absent.yaml");
  EXPECT_NE(missing.find("absent.yaml: cannot open"), std::string::npos) << missing;
}

}  // namespace
}  // namespace lfsim::scenes
