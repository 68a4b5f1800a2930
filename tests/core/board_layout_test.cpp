// Board layout tests (core/board.h). Independent truths: OpenCV's own
// cv::aruco::CharucoBoard::create (chessboardCorners, objPoints, ids) and
// cv::aruco::drawMarker (one pixel per cell).
#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <opencv2/aruco.hpp>
#include <opencv2/aruco/charuco.hpp>

#include "lfsim/core/apriltag.h"
#include "lfsim/core/board.h"
#include "lfsim/core/error.h"
#include "lfsim/core/opencv_dictionary.h"

namespace lfsim {
namespace {

BoardLayout charuco(int sx, int sy, double square, double marker, const std::string& dict = "DICT_4X4_250") {
  BoardLayout b;
  b.type = "charuco";
  b.squares_x = sx;
  b.squares_y = sy;
  b.square = square;
  b.marker = marker;
  b.dictionary = dict;
  return b;
}

cv::aruco::PREDEFINED_DICTIONARY_NAME cv_name(const std::string& name) {
  const std::vector<std::string> names = aruco_dictionary_names();
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return static_cast<cv::aruco::PREDEFINED_DICTIONARY_NAME>(i);
  ADD_FAILURE() << name;
  return cv::aruco::DICT_4X4_50;
}

TEST(BoardLayout, MatchesOpenCvCharucoBoard) {
  const std::vector<std::pair<int, int>> sizes = {{5, 4}, {5, 5}, {4, 6}, {7, 5}, {3, 3}, {6, 9}, {8, 8}};
  for (auto [sx, sy] : sizes) {
    SCOPED_TRACE(std::to_string(sx) + " x " + std::to_string(sy));
    const BoardLayout b = charuco(sx, sy, 0.04, 0.03);
    ASSERT_NO_THROW(b.Check());
    const auto cvb = cv::aruco::CharucoBoard::create(sx, sy, 0.04f, 0.03f,
                                                     cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_250));
    ASSERT_EQ(static_cast<int>(cvb->chessboardCorners.size()), b.inner_corner_count());
    for (int k = 0; k < b.inner_corner_count(); ++k) {
      const Vec3 p = b.inner_corner(k);
      const cv::Point3f q = cvb->chessboardCorners[k];
      EXPECT_NEAR(p.x(), q.x, 1e-6) << k;
      EXPECT_NEAR(p.y(), q.y, 1e-6) << k;
      EXPECT_NEAR(p.z(), q.z, 1e-9) << k;
    }
    ASSERT_EQ(static_cast<int>(cvb->objPoints.size()), b.marker_count());
    for (int m = 0; m < b.marker_count(); ++m) {
      EXPECT_EQ(cvb->ids[m], m);
      const auto corners = b.marker_corners(m);
      for (int q = 0; q < 4; ++q) {
        EXPECT_NEAR(corners[q].x(), cvb->objPoints[m][q].x, 1e-6) << m << " " << q;
        EXPECT_NEAR(corners[q].y(), cvb->objPoints[m][q].y, 1e-6) << m << " " << q;
        EXPECT_NEAR(corners[q].z(), cvb->objPoints[m][q].z, 1e-9) << m << " " << q;
      }
      // The marker's square holds its centre and is white.
      const auto [i, j] = b.marker_square(m);
      const double cx = 0.25 * (corners[0].x() + corners[1].x() + corners[2].x() + corners[3].x());
      const double cy = 0.25 * (corners[0].y() + corners[1].y() + corners[2].y() + corners[3].y());
      EXPECT_NEAR(cx, (j + 0.5) * b.square, 1e-12);
      EXPECT_NEAR(cy, (i + 0.5) * b.square, 1e-12);
      EXPECT_FALSE(b.black_square(i, j));
    }
    EXPECT_TRUE(b.black_square(0, 0));
  }
}

TEST(BoardLayout, LegacyPatternOnEvenRows) {
  for (auto [sx, sy] : std::vector<std::pair<int, int>>{{5, 4}, {4, 6}, {7, 8}}) {
    SCOPED_TRACE(std::to_string(sx) + " x " + std::to_string(sy));
    BoardLayout modern = charuco(sx, sy, 0.05, 0.035);
    BoardLayout old = modern;
    old.legacy = true;
    ASSERT_NO_THROW(old.Check());
    EXPECT_FALSE(old.black_square(0, 0));
    std::set<std::pair<int, int>> modern_squares, old_squares;
    for (int m = 0; m < modern.marker_count(); ++m) {
      const auto s = modern.marker_square(m);
      modern_squares.insert({s[0], s[1]});
    }
    for (int m = 0; m < old.marker_count(); ++m) {
      const auto s = old.marker_square(m);
      EXPECT_FALSE(old.black_square(s[0], s[1]));
      EXPECT_TRUE(modern.black_square(s[0], s[1]));
      old_squares.insert({s[0], s[1]});
      if (m > 0) {  // row by row from the top, left to right
        const auto p = old.marker_square(m - 1);
        EXPECT_TRUE(p[0] < s[0] || (p[0] == s[0] && p[1] < s[1]));
      }
    }
    EXPECT_EQ(static_cast<int>(modern_squares.size() + old_squares.size()), sx * sy);
    for (const auto& s : old_squares) EXPECT_EQ(modern_squares.count(s), 0u);
    // Same frame and inner corners.
    for (int k = 0; k < old.inner_corner_count(); ++k) EXPECT_EQ(old.inner_corner(k), modern.inner_corner(k));
  }
  // Odd rows: the legacy pattern is the same board.
  BoardLayout odd = charuco(5, 5, 0.04, 0.03);
  BoardLayout odd_legacy = odd;
  odd_legacy.legacy = true;
  ASSERT_EQ(odd.marker_count(), odd_legacy.marker_count());
  for (int m = 0; m < odd.marker_count(); ++m) EXPECT_EQ(odd.marker_square(m), odd_legacy.marker_square(m));
}

TEST(BoardLayout, CheckerboardHasNoMarkers) {
  BoardLayout b;
  b.type = "checkerboard";
  b.squares_x = 9;
  b.squares_y = 6;
  b.square = 0.025;
  ASSERT_NO_THROW(b.Check());
  EXPECT_EQ(b.marker_count(), 0);
  EXPECT_EQ(b.inner_corner_count(), 40);
  EXPECT_EQ(b.inner_corner(0), Vec3(0.025, 0.025, 0));
  EXPECT_EQ(b.inner_corner(7), Vec3(0.2, 0.025, 0));
  EXPECT_EQ(b.inner_corner(8), Vec3(0.025, 0.05, 0));
  EXPECT_TRUE(b.black_square(0, 0));
  EXPECT_FALSE(b.black_square(0, 1));
}

TEST(ArucoDictionary, BitsMatchOpenCvDrawMarker) {
  const std::vector<std::pair<std::string, std::vector<int>>> cases = {
      {"DICT_4X4_50", {0, 1, 17, 49}},        {"DICT_5X5_1000", {0, 500, 999}},
      {"DICT_6X6_250", {3, 249}},             {"DICT_7X7_100", {0, 99}},
      {"DICT_ARUCO_ORIGINAL", {0, 1023}},     {"DICT_APRILTAG_16h5", {0, 29}},
      {"DICT_APRILTAG_36h11", {0, 1, 586}},   {"DICT_APRILTAG_36h10", {2319}},
      {"DICT_APRILTAG_25h9", {0, 34}},
  };
  for (const auto& [name, ids] : cases) {
    const ArucoDictionary& d = aruco_dictionary(name);
    const auto cvd = cv::aruco::getPredefinedDictionary(cv_name(name));
    EXPECT_EQ(d.name, name);
    EXPECT_EQ(d.bits, cvd->markerSize);
    EXPECT_EQ(d.count, cvd->bytesList.rows);
    EXPECT_EQ(d.max_correction, cvd->maxCorrectionBits);
    for (int id : ids) {
      SCOPED_TRACE(name + " " + std::to_string(id));
      const int n = d.bits;
      cv::Mat img;
      cv::aruco::drawMarker(cvd, id, n + 2, img, 1);
      ASSERT_EQ(img.rows, n + 2);
      const std::vector<std::uint8_t> bits = d.marker_bits(id);
      ASSERT_EQ(static_cast<int>(bits.size()), n * n);
      int white = 0;
      for (int r = 0; r < n + 2; ++r)
        for (int c = 0; c < n + 2; ++c) {
          const bool border = r == 0 || c == 0 || r == n + 1 || c == n + 1;
          const int expected = border ? 0 : bits[(r - 1) * n + (c - 1)];
          EXPECT_EQ(img.at<std::uint8_t>(r, c) > 127 ? 1 : 0, expected) << r << " " << c;
          white += expected;
        }
      EXPECT_GT(white, 0);
      EXPECT_LT(white, n * n);
    }
  }
  EXPECT_EQ(aruco_dictionary("DICT_APRILTAG_36h11").bits, 6);
  EXPECT_EQ(aruco_dictionary("DICT_APRILTAG_36h11").count, 587);
  EXPECT_EQ(aruco_dictionary_names().size(), 21u);
}

void expect_refused(const BoardLayout& b, const std::string& needle) {
  try {
    b.Check();
    ADD_FAILURE() << "accepted; expected an error naming " << needle;
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(BoardLayout, CheckRefusesBadValues) {
  const BoardLayout good = charuco(5, 7, 0.04, 0.03, "DICT_4X4_50");
  ASSERT_NO_THROW(good.Check());
  BoardLayout b = good;
  b.type = "chessboard";
  expect_refused(b, "chessboard");
  b = good;
  b.squares_x = 2;
  expect_refused(b, "squares_x = 2");
  b = good;
  b.squares_y = 0;
  expect_refused(b, "squares_y = 0");
  b = good;
  b.square = -0.04;
  expect_refused(b, "square = -0.04");
  b = good;
  b.square = std::numeric_limits<double>::quiet_NaN();
  expect_refused(b, "square = nan");
  b = good;
  b.marker = 0.04;
  expect_refused(b, "marker = 0.04");
  b = good;
  b.marker = 0;
  expect_refused(b, "marker = 0");
  b = good;
  b.dictionary = "DICT_4X4_51";
  expect_refused(b, "DICT_4X4_51");
  b = good;
  b.dictionary = "";
  expect_refused(b, "DICT_APRILTAG_36h11");  // the list of known names
  b = charuco(11, 11, 0.04, 0.03, "DICT_4X4_50");  // 60 markers
  expect_refused(b, "DICT_4X4_50 has 50 markers");
  b.dictionary = "DICT_4X4_100";
  EXPECT_NO_THROW(b.Check());
  BoardLayout c;
  c.type = "checkerboard";
  c.squares_x = 2;
  c.squares_y = 2;
  c.square = 0.03;
  EXPECT_NO_THROW(c.Check());
  c.squares_y = 1;
  expect_refused(c, "squares_y = 1");
  EXPECT_THROW(aruco_dictionary("DICT_4X4_50").marker_bits(50), InputError);
  EXPECT_THROW(aruco_dictionary("nope"), InputError);
}

// OpenCV's DICT_APRILTAG_36h11 marker k is the AprilTag library's tag36h11
// code k turned by 180 degrees: the AprilTag rendering's 6 x 6 data cells
// (inside its 1-cell white ring and 1-cell black border) equal OpenCV's bits
// read backwards, for every code, and in no code the same way round. So a
// ChArUco board of that dictionary is a tag36h11 layout whose tag frames are
// the board's turned half a turn about z (scenes/board.h).
// The names map to OpenCV's own enum values (each one's table is OpenCV's
// table of that value: BitsMatchOpenCvDrawMarker), and an unknown name is
// refused naming the known ones.
TEST(ArucoDictionary, NamesMapToOpenCvsEnum) {
  EXPECT_EQ(opencv_dictionary_id("DICT_4X4_50"), cv::aruco::DICT_4X4_50);
  EXPECT_EQ(opencv_dictionary_id("DICT_6X6_250"), cv::aruco::DICT_6X6_250);
  EXPECT_EQ(opencv_dictionary_id("DICT_ARUCO_ORIGINAL"), cv::aruco::DICT_ARUCO_ORIGINAL);
  EXPECT_EQ(opencv_dictionary_id("DICT_APRILTAG_36h11"), cv::aruco::DICT_APRILTAG_36h11);
  for (const std::string& name : aruco_dictionary_names()) {
    const cv::Ptr<cv::aruco::Dictionary> d =
        cv::aruco::getPredefinedDictionary(cv::aruco::PREDEFINED_DICTIONARY_NAME(opencv_dictionary_id(name)));
    EXPECT_EQ(d->markerSize, aruco_dictionary(name).bits) << name;
    EXPECT_EQ(d->bytesList.rows, aruco_dictionary(name).count) << name;
  }
  try {
    opencv_dictionary_id("DICT_3X3_9");
    ADD_FAILURE() << "an unknown name was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("DICT_3X3_9"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("DICT_4X4_50"), std::string::npos) << e.what();
  }
}

TEST(ArucoDictionary, AprilTag36h11IsTag36h11) {
  const ArucoDictionary& d = aruco_dictionary("DICT_APRILTAG_36h11");
  const TagFamilyInfo& f = tag_family("tag36h11");
  ASSERT_EQ(d.count, f.ncodes);
  ASSERT_EQ(f.total_width, 10);
  ASSERT_EQ(f.width_at_border, 8);
  int upright_equal = 0;
  for (int id = 0; id < d.count; ++id) {
    const std::vector<std::uint8_t> bits = d.marker_bits(id);
    const std::vector<std::uint8_t>& cells = tag_pattern("tag36h11", id);
    bool half_turn = true, upright = true;
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 6; ++c) {
        half_turn = half_turn && cells[(7 - r) * 10 + (7 - c)] == bits[r * 6 + c];
        upright = upright && cells[(r + 2) * 10 + (c + 2)] == bits[r * 6 + c];
      }
    for (int i = 1; i < 9; ++i) {  // the black border
      EXPECT_EQ(cells[1 * 10 + i], 0);
      EXPECT_EQ(cells[8 * 10 + i], 0);
      EXPECT_EQ(cells[i * 10 + 1], 0);
      EXPECT_EQ(cells[i * 10 + 8], 0);
    }
    EXPECT_TRUE(half_turn) << "code " << id;
    upright_equal += upright ? 1 : 0;
  }
  EXPECT_EQ(upright_equal, 0);
}

// Other dictionaries are tag families of their own: the quad is the whole
// marker, the pattern its black border around OpenCV's bits.
TEST(ArucoDictionary, DictionariesAreTagFamilies) {
  for (const std::string name : {"DICT_4X4_50", "DICT_5X5_100", "DICT_ARUCO_ORIGINAL", "DICT_7X7_1000"}) {
    const ArucoDictionary& d = aruco_dictionary(name);
    const TagFamilyInfo& f = tag_family(name);
    EXPECT_EQ(f.width_at_border, d.bits + 2) << name;
    EXPECT_EQ(f.total_width, d.bits + 2) << name;
    EXPECT_EQ(f.ncodes, d.count) << name;
    EXPECT_FALSE(f.reversed_border);
    const auto cvd = cv::aruco::getPredefinedDictionary(cv_name(name));
    for (int id : {0, d.count - 1}) {
      cv::Mat img;
      cv::aruco::drawMarker(cvd, id, d.bits + 2, img, 1);
      const std::vector<std::uint8_t>& cells = tag_pattern(name, id);
      ASSERT_EQ(static_cast<int>(cells.size()), (d.bits + 2) * (d.bits + 2));
      for (int r = 0; r < d.bits + 2; ++r)
        for (int c = 0; c < d.bits + 2; ++c)
          EXPECT_EQ(cells[r * (d.bits + 2) + c], img.at<std::uint8_t>(r, c) > 127 ? 1 : 0) << name << " " << id;
    }
    EXPECT_THROW(tag_pattern(name, d.count), InputError);
    // The AprilTag library cannot decode them: refused as input, not a crash.
    try {
      make_apriltag_family(name);
      ADD_FAILURE() << name;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("ArUco"), std::string::npos) << e.what();
    }
  }
  const std::vector<std::string> names = tag_family_names();  // AprilTag's own families only
  EXPECT_EQ(std::count(names.begin(), names.end(), "DICT_4X4_50"), 0);
}

}  // namespace
}  // namespace lfsim
