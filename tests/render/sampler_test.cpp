// The sampler's points, checked against properties of the construction that
// do not depend on its code: for 2^m samples, every 2-D dimension pair of an
// Owen-scrambled Sobol (0,2)-sequence is a (0,m,2)-net (every elementary
// interval of area 2^-m holds exactly one point), whatever the scramble and
// whatever order the samples are shuffled into.
#include <cmath>
#include <set>
#include <vector>

#include <gtest/gtest.h>

#include "lfsim/render/sampler.h"

using lfsim::Vec2;
using lfsim::render::Sampler;

namespace {

// Points of 2-D dimension pair `pair` (0 = the first get2d) of one pixel.
std::vector<Vec2> pair_points(std::uint64_t seed, std::uint64_t pixel, int spp, int pair) {
  Sampler s(seed, spp);
  std::vector<Vec2> pts;
  for (int i = 0; i < spp; ++i) {
    s.start(pixel, i);
    Vec2 p;
    for (int k = 0; k <= pair; ++k) p = s.get2d();
    pts.push_back(p);
  }
  return pts;
}

int net_violations(const std::vector<Vec2>& pts, int m) {
  int bad = 0;
  for (int a = 0; a <= m; ++a) {
    const int nx = 1 << a, ny = 1 << (m - a);
    std::vector<int> count(static_cast<std::size_t>(nx) * ny, 0);
    for (const Vec2& p : pts) {
      const int ix = std::min(nx - 1, static_cast<int>(p.x() * nx));
      const int iy = std::min(ny - 1, static_cast<int>(p.y() * ny));
      ++count[static_cast<std::size_t>(iy) * nx + ix];
    }
    for (int c : count) bad += c != 1;
  }
  return bad;
}

}  // namespace

TEST(Sampler, PowerOfTwoCountsFormZeroMTwoNetsInEveryDimensionPair) {
  for (int m : {4, 6, 8}) {
    for (std::uint64_t pixel : {0ull, 17ull, 123456ull}) {
      for (int pair = 0; pair < 5; ++pair) {
        const auto pts = pair_points(7, pixel, 1 << m, pair);
        EXPECT_EQ(net_violations(pts, m), 0) << "m=" << m << " pixel=" << pixel << " pair=" << pair;
        for (const Vec2& p : pts) {
          ASSERT_GE(p.x(), 0.0);
          ASSERT_LT(p.x(), 1.0);
          ASSERT_GE(p.y(), 0.0);
          ASSERT_LT(p.y(), 1.0);
        }
      }
    }
  }
}

TEST(Sampler, DimensionPairsAndPixelsAreDecorrelated) {
  // Two dimension pairs of the same samples must not repeat each other, and
  // two pixels must not share points: the scrambles differ.
  const auto a = pair_points(1, 5, 64, 0), b = pair_points(1, 5, 64, 1), c = pair_points(1, 6, 64, 0);
  int same_ab = 0, same_ac = 0;
  for (int i = 0; i < 64; ++i) {
    same_ab += a[i] == b[i];
    same_ac += a[i] == c[i];
  }
  EXPECT_EQ(same_ab, 0);
  EXPECT_EQ(same_ac, 0);
  // Correlation between dimension 0 of pair 0 and pair 1 across samples.
  double sa = 0, sb = 0, sab = 0, saa = 0, sbb = 0;
  const auto A = pair_points(3, 9, 4096, 0), B = pair_points(3, 9, 4096, 1);
  for (int i = 0; i < 4096; ++i) {
    sa += A[i].x(), sb += B[i].x(), sab += A[i].x() * B[i].x(), saa += A[i].x() * A[i].x(), sbb += B[i].x() * B[i].x();
  }
  const double n = 4096, cov = sab / n - sa * sb / n / n;
  const double corr = cov / std::sqrt((saa / n - sa * sa / n / n) * (sbb / n - sb * sb / n / n));
  EXPECT_LT(std::abs(corr), 4.0 / std::sqrt(n)) << "correlation " << corr;
}

TEST(Sampler, NonPowerOfTwoCountsStayUniform) {
  // 100 samples: chi-square over 10 bins per axis, pooled over many pixels.
  constexpr int kBins = 10, kPixels = 200, kSpp = 100;
  std::vector<double> hist(kBins, 0);
  for (int px = 0; px < kPixels; ++px)
    for (const Vec2& p : pair_points(11, px, kSpp, 2)) hist[std::min(kBins - 1, static_cast<int>(p.x() * kBins))] += 1;
  const double expected = static_cast<double>(kPixels) * kSpp / kBins;
  double chi2 = 0;
  for (double h : hist) chi2 += (h - expected) * (h - expected) / expected;
  // 9 degrees of freedom: P(chi2 > 27.9) = 0.001.
  EXPECT_LT(chi2, 27.9);
}

TEST(Sampler, SamplesDependOnlyOnSeedPixelSampleAndDimension) {
  Sampler a(42, 16), b(42, 16);
  a.start(1000, 3);
  const Vec2 a0 = a.get2d();
  const double a1 = a.get1d();
  for (int i = 0; i < 16; ++i) {  // other samples and pixels in between
    b.start(999 + i, i);
    b.get2d();
  }
  b.start(1000, 3);
  EXPECT_EQ(a0, b.get2d());
  EXPECT_EQ(a1, b.get1d());
  Sampler c(43, 16);
  c.start(1000, 3);
  EXPECT_NE(a0, c.get2d());
}

// One sampler serving many samples and pixels (as a tile does, with its
// per-pixel cache of dimension hashes) draws what a fresh sampler started at
// each (pixel, sample) draws, also past the cached dimensions.
TEST(Sampler, ReusedSamplerDrawsWhatAFreshOneDraws) {
  constexpr int kSpp = 8, kDims = 90;
  Sampler reused(7, kSpp);
  const std::uint64_t pixels[] = {0, 5, 5, 0, 6, 5, 123456789, 6};
  for (const std::uint64_t pixel : pixels) {
    for (int s = 0; s < kSpp; ++s) {
      Sampler fresh(7, kSpp);
      reused.start(pixel, s);
      fresh.start(pixel, s);
      // A varying mix of 1-D and 2-D draws, as paths of different lengths make.
      for (int d = 0; d < kDims;) {
        if ((d + s + static_cast<int>(pixel)) % 3 == 0) {
          ASSERT_EQ(reused.get1d(), fresh.get1d()) << "pixel " << pixel << " sample " << s << " dim " << d;
          d += 1;
        } else {
          ASSERT_EQ(reused.get2d(), fresh.get2d()) << "pixel " << pixel << " sample " << s << " dim " << d;
          d += 2;
        }
      }
    }
  }
}

// Values pinned from the sampler as it was before its tables, byte reversal
// and per-pixel cache were rewritten for speed (the rewrite must not change
// a single image): draws 0-1 (2-D), 2 (1-D), 3-4 (2-D) and 70 (1-D) of
// (seed, pixel, sample) for power-of-two and other sample counts.
TEST(Sampler, DrawsMatchPinnedValues) {
  struct Pinned {
    std::uint64_t seed, pixel;
    int spp, sample;
    double a0, a1, b, c0, c1, e;
  };
  const Pinned pinned[] = {
      {0u, 0u, 64, 0, 0x1.67ec28c6p-1, 0x1.af1230dap-1, 0x1.95b70c76p-1, 0x1.9150ad3p-2, 0x1.d9173ddep-1, 0x1.79615cp-7},
      {0u, 0u, 64, 63, 0x1.52dead7p-2, 0x1.12ba43ecp-1, 0x1.2b1a7c98p-2, 0x1.0e329ecp-5, 0x1.cc0a3d64p-2, 0x1.3cad1968p-2},
      {7u, 359999u, 16, 5, 0x1.60a4de2cp-1, 0x1.486a2888p-2, 0x1.9ff9813p-2, 0x1.fb91fbcp-5, 0x1.e4c72c7ap-1, 0x1.acc264c4p-1},
      {12345u, 42u, 12, 7, 0x1.de221eep-5, 0x1.c3a0c064p-2, 0x1.fa626ebp-1, 0x1.4c9d402cp-2, 0x1.931303bp-4, 0x1.0ec184bp-1},
  };
  for (const Pinned& p : pinned) {
    Sampler s(p.seed, p.spp);
    s.start(p.pixel, p.sample);
    const Vec2 a = s.get2d();
    const double b = s.get1d();
    const Vec2 c = s.get2d();
    for (int d = 5; d < 70; ++d) s.get1d();
    const double e = s.get1d();
    EXPECT_EQ(a.x(), p.a0);
    EXPECT_EQ(a.y(), p.a1);
    EXPECT_EQ(b, p.b);
    EXPECT_EQ(c.x(), p.c0);
    EXPECT_EQ(c.y(), p.c1);
    EXPECT_EQ(e, p.e) << "seed " << p.seed << " pixel " << p.pixel;
  }
}
