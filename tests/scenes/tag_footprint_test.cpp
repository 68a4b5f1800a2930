// TagMarker::average_reflectance (exact pixel-footprint filtering) against a
// brute-force point-sampled average over the same polygon.
#include <random>

#include <gtest/gtest.h>

#include "lfsim/scenes/apriltag_marker.h"

using lfsim::Vec2;
using lfsim::scenes::TagMarker;

namespace {

bool inside_convex(const std::vector<Vec2>& p, const Vec2& q) {
  int sign = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const Vec2 a = p[i], b = p[(i + 1) % p.size()];
    const double c = (b - a).x() * (q - a).y() - (b - a).y() * (q - a).x();
    const int s = c > 0 ? 1 : (c < 0 ? -1 : 0);
    if (s && sign && s != sign) return false;
    if (s) sign = s;
  }
  return true;
}

double brute_force(const TagMarker& tag, const std::vector<Vec2>& poly, int n) {
  Vec2 lo = poly[0], hi = poly[0];
  for (const Vec2& p : poly) lo = lo.cwiseMin(p), hi = hi.cwiseMax(p);
  double sum = 0;
  long count = 0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) {
      const Vec2 q(lo.x() + (i + 0.5) / n * (hi.x() - lo.x()), lo.y() + (j + 0.5) / n * (hi.y() - lo.y()));
      if (!inside_convex(poly, q)) continue;
      sum += tag.reflectance(q.x(), q.y());
      ++count;
    }
  return sum / count;
}

}  // namespace

TEST(TagFootprint, ExactAverageMatchesBruteForceOverRandomQuads) {
  TagMarker tag;
  tag.id = 7;
  tag.size = 0.16;
  tag.Check();
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> centre(-0.11, 0.11), scale(0.002, 0.03), angle(0, 6.283185307179586),
      skew(0.6, 1.4);
  double worst = 0;
  int mixed = 0;
  for (int trial = 0; trial < 200; ++trial) {
    // A perspective-like convex quad: a rotated, sheared square.
    const Vec2 c(centre(rng), centre(rng));
    const double s = scale(rng), a = angle(rng), k = skew(rng);
    const Vec2 ex(std::cos(a), std::sin(a)), ey(-std::sin(a) * k, std::cos(a) / k);
    std::vector<Vec2> poly = {c - s * ex - s * ey, c + s * ex - s * ey, c + 1.2 * s * ex + s * ey,
                              c - 0.8 * s * ex + s * ey};
    const double exact = tag.average_reflectance(poly);
    const double reference = brute_force(tag, poly, 600);
    worst = std::max(worst, std::abs(exact - reference));
    if (exact > tag.black + 0.01 && exact < tag.white - 0.01) ++mixed;
    // 600^2 samples: the reference's own error is ~ (white - black) * perimeter / n ~ 1e-3.
    ASSERT_NEAR(exact, reference, 4e-3) << "trial " << trial;
  }
  EXPECT_GT(mixed, 50) << "too few quads straddle an edge to test anything";
  std::printf("[tag footprint] worst |exact - brute force| over 200 quads: %.2e (%d straddle edges)\n", worst, mixed);
}

TEST(TagFootprint, OrientationAndDegenerateQuads) {
  TagMarker tag;
  tag.id = 3;
  tag.size = 0.1;
  tag.Check();
  std::vector<Vec2> ccw = {{-0.02, -0.01}, {0.03, -0.01}, {0.03, 0.02}, {-0.02, 0.02}};
  std::vector<Vec2> cw(ccw.rbegin(), ccw.rend());
  EXPECT_DOUBLE_EQ(tag.average_reflectance(ccw), tag.average_reflectance(cw));
  // Entirely outside the pattern: white (the margin).
  EXPECT_DOUBLE_EQ(tag.average_reflectance({{0.5, 0.5}, {0.6, 0.5}, {0.6, 0.6}, {0.5, 0.6}}), tag.white);
  // Zero area: the point value.
  EXPECT_DOUBLE_EQ(tag.average_reflectance({{0.0, 0.0}, {0.0, 0.0}, {0.0, 0.0}, {0.0, 0.0}}), tag.reflectance(0, 0));
  // A quad covering exactly one black border cell of tag36h11 (cell 1, 1 of 10).
  const double cell = tag.size / 8, h = 5 * cell;
  const double x0 = -h + cell, y0 = -h + cell;
  EXPECT_NEAR(tag.average_reflectance({{x0, y0}, {x0 + cell, y0}, {x0 + cell, y0 + cell}, {x0, y0 + cell}}), tag.black,
              1e-12);
}
