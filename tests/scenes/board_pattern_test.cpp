// The charuco and checkerboard patterns (scenes/board.h). Independent truths:
// OpenCV's own cv::aruco::CharucoBoard::draw for ChArUco boards, a
// checkerboard drawn here from its definition, and brute-force supersampling
// for the exact footprint mean.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <opencv2/aruco.hpp>
#include <opencv2/aruco/charuco.hpp>

#include "lfsim/scenes/board.h"

namespace lfsim::scenes {
namespace {

PrintedBoard charuco(int sx, int sy, double square, double marker, const std::string& dict, bool legacy = false) {
  PrintedBoard b;
  b.layout.type = "charuco";
  b.layout.squares_x = sx;
  b.layout.squares_y = sy;
  b.layout.square = square;
  b.layout.marker = marker;
  b.layout.dictionary = dict;
  b.layout.legacy = legacy;
  b.Check();
  return b;
}

// Pixels per square 64, per marker 48, per marker cell 8 (a 4x4 dictionary:
// 6 cells across), so every edge of OpenCV's drawing lies on a multiple of 8
// px; pixel centres at least 1 px from those lines are compared.
TEST(BoardPattern, CharucoMatchesOpenCvDraw) {
  const int pp = 64;
  for (auto [sx, sy] : std::vector<std::pair<int, int>>{{5, 7}, {6, 4}, {3, 3}}) {
    SCOPED_TRACE(std::to_string(sx) + " x " + std::to_string(sy));
    const PrintedBoard b = charuco(sx, sy, 0.04, 0.03, "DICT_4X4_50");
    const auto cvb = cv::aruco::CharucoBoard::create(sx, sy, 0.04f, 0.03f,
                                                     cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_50));
    cv::Mat img;
    cvb->draw(cv::Size(sx * pp, sy * pp), img, 0, 1);
    ASSERT_EQ(img.cols, sx * pp);
    ASSERT_EQ(img.rows, sy * pp);
    int compared = 0, black = 0;
    for (int y = 0; y < img.rows; ++y)
      for (int x = 0; x < img.cols; ++x) {
        if (x % 8 == 0 || x % 8 == 7 || y % 8 == 0 || y % 8 == 7) continue;
        const double r = b.reflectance((x + 0.5) / pp * 0.04, (y + 0.5) / pp * 0.04);
        const bool cv_black = img.at<std::uint8_t>(y, x) < 128;
        ASSERT_EQ(r == b.black, cv_black) << "pixel " << x << ", " << y;
        ASSERT_TRUE(r == b.black || r == b.white);
        ++compared;
        black += cv_black;
      }
    EXPECT_GT(compared, sx * sy * pp * pp / 3);
    EXPECT_GT(black, compared / 2);  // squares and marker borders
    EXPECT_LT(black, 9 * compared / 10);
  }
}

// The legacy pattern of an even-row board is OpenCV's drawing with the
// colours of the squares swapped and the markers in the other squares: a
// white top-left square whose neighbour holds marker 0.
TEST(BoardPattern, LegacyWhiteTopLeftOnEvenRows) {
  const PrintedBoard b = charuco(5, 4, 0.04, 0.03, "DICT_4X4_50", true);
  EXPECT_EQ(b.reflectance(0.002, 0.002), b.white);   // top-left square, outside any marker
  EXPECT_EQ(b.reflectance(0.006, 0.006), b.black);   // marker 0's border inside it
  EXPECT_EQ(b.reflectance(0.042, 0.002), b.black);   // square (0, 1)
  const PrintedBoard modern = charuco(5, 4, 0.04, 0.03, "DICT_4X4_50");
  EXPECT_EQ(modern.reflectance(0.002, 0.002), b.black);
  EXPECT_EQ(modern.reflectance(0.046, 0.006), b.black);  // marker 0 in square (0, 1)
}

TEST(BoardPattern, CheckerboardMatchesDefinition) {
  PrintedBoard b;
  b.layout.type = "checkerboard";
  b.layout.squares_x = 9;
  b.layout.squares_y = 6;
  b.layout.square = 0.025;
  b.Check();
  const int pp = 10;
  for (int y = -20; y < 6 * pp + 20; ++y)
    for (int x = -20; x < 9 * pp + 20; ++x) {
      const double r = b.reflectance((x + 0.5) / pp * 0.025, (y + 0.5) / pp * 0.025);
      const int i = y >= 0 ? y / pp : -1, j = x >= 0 ? x / pp : -1;
      const bool inside = i >= 0 && i < 6 && j >= 0 && j < 9;
      ASSERT_EQ(r, inside && (i + j) % 2 == 0 ? b.black : b.white) << x << ", " << y;
    }
  EXPECT_TRUE(b.tags().empty());
}

bool inside_convex(const std::vector<Vec2>& p, const Vec2& q) {
  int sign = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Vec2 a = p[i], e = p[(i + 1) % p.size()] - a, d = q - a;
    const double c = e.x() * d.y() - e.y() * d.x();
    const int s = c > 0 ? 1 : (c < 0 ? -1 : 0);
    if (s != 0 && sign != 0 && s != sign) return false;
    if (s != 0) sign = s;
  }
  return true;
}

// The exact mean over a footprint (any size: a fraction of a cell to several
// squares) against a 500 x 500 point supersampling of the polygon's box.
TEST(BoardPattern, FootprintMeanMatchesSupersampling) {
  const PrintedBoard board = charuco(7, 5, 0.08, 0.06, "DICT_APRILTAG_36h11");
  PrintedBoard checker = board;
  checker.layout.type = "checkerboard";
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0, 1);
  int cases = 0;
  for (const PrintedBoard* b : std::vector<const PrintedBoard*>{&board, &checker})
    for (double scale : {0.003, 0.02, 0.15}) {
      for (int n = 0; n < 6; ++n) {
        const Vec2 c(-0.02 + 0.6 * u(rng), -0.02 + 0.44 * u(rng));
        const double a = 2 * M_PI * u(rng);
        const Vec2 ex = scale * Vec2(std::cos(a), std::sin(a)), ey = scale * (0.6 + 0.8 * u(rng)) * Vec2(-std::sin(a + 0.3), std::cos(a + 0.3));
        const std::vector<Vec2> poly = {c - ex - ey, c + ex - ey, c + ex + ey, c - ex + ey};
        Vec2 lo = poly[0], hi = poly[0];
        for (const Vec2& q : poly) lo = lo.cwiseMin(q), hi = hi.cwiseMax(q);
        const int N = 500;
        double sum = 0;
        int in = 0;
        for (int iy = 0; iy < N; ++iy)
          for (int ix = 0; ix < N; ++ix) {
            const Vec2 q(lo.x() + (ix + 0.5) / N * (hi.x() - lo.x()), lo.y() + (iy + 0.5) / N * (hi.y() - lo.y()));
            if (!inside_convex(poly, q)) continue;
            sum += b->reflectance(q.x(), q.y());
            ++in;
          }
        ASSERT_GT(in, 1000);
        const double exact = b->average_reflectance(poly);
        EXPECT_NEAR(exact, sum / in, 0.01 * (b->white - b->black)) << b->layout.type << " scale " << scale << " case " << n;
        ++cases;
      }
    }
  EXPECT_EQ(cases, 36);
  // A degenerate polygon: the point value.
  const std::vector<Vec2> point(4, Vec2(0.01, 0.01));
  EXPECT_EQ(board.average_reflectance(point), board.reflectance(0.01, 0.01));
}

}  // namespace
}  // namespace lfsim::scenes
