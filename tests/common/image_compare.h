// Statistical comparison of two noisy renders of one scene, as Mitsuba's
// test_renders.py does it: never exact equality, but block means compared
// with their variances.
//
// Each image comes with a per-pixel variance of its value (the variance of
// the Monte Carlo mean, estimated from independently seeded parts). Pixels are
// independent with a box pixel filter (every sample lands in one pixel), so a
// block of n pixels has mean m = sum x_p / n and variance v = sum var_p / n^2.
// Per block and channel
//   z = (m_a - m_b) / sqrt(v_a + v_b),
// which is standard normal when both renderers compute the same image. Over
// N = blocks x channels values, sum z^2 is chi-square with N degrees of
// freedom: mean z^2 must not exceed the 1 - alpha quantile of chi2_N / N, and
// max |z| must stay below the Bonferroni bound Phi^-1(1 - alpha / (2 N)); each
// raises a false alarm with probability alpha or less.
//
// The acceptance region is one-sided on purpose. The variances are estimates
// from few independent parts, and Monte Carlo noise is skewed (rare bright
// paths): a bright outlier raises a block's difference and its variance
// estimate together, so the self-normalised z^2 tends to average below 1
// (measured on 128 x 128 Cornell boxes, where the images are the same by
// construction: 0.79 to 1.04 for lfsim against itself, 0.89 and 0.92 for
// Cycles against itself). A mean z^2 below the chi-square lower
// quantile therefore says "variance overestimated", not "images differ". The
// opposite skew, a block whose parts all missed the rare paths, gives a large
// |z|: a render needs enough samples that its variance estimate sees them.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "lfsim/render/base/integrator.h"
#include "lfsim/render/image_io.h"

namespace lfsim::test {

// x with P(Z > x) = p for a standard normal Z: bisection on erfc, which
// is monotonic; 200 halvings of [-40, 40] reach double precision.
inline double normal_upper_quantile(double p) {
  double lo = -40, hi = 40;
  for (int i = 0; i < 200; ++i) {
    const double mid = 0.5 * (lo + hi);
    if (0.5 * std::erfc(mid / std::sqrt(2.0)) > p) lo = mid;
    else hi = mid;
  }
  return 0.5 * (lo + hi);
}

// x with P(X > x) = p for X ~ chi-square with k degrees of freedom,
// Wilson and Hilferty's cube-root normal approximation (relative error of a
// few 1e-4 for k >= 100 down to p = 1e-6).
inline double chi2_upper_quantile(double k, double p) {
  const double z = normal_upper_quantile(p), s = 2.0 / (9.0 * k);
  const double c = 1.0 - s + z * std::sqrt(s);
  return k * c * c * c;
}

// A render's mean and the per-pixel variance of that mean (R, G, B each).
struct NoisyImage {
  render::ImageBuffer mean, var;
};

// Mean and variance of the mean from K >= 2 independently seeded renders:
// var = sum (x_k - mean)^2 / (K (K - 1)).
inline NoisyImage noisy_from_parts(const std::vector<render::ImageBuffer>& parts) {
  const std::size_t K = parts.size();
  NoisyImage out;
  out.mean = parts.at(0);
  out.var = parts.at(0);
  for (std::size_t i = 0; i < out.mean.data.size(); ++i) {
    double m = 0;
    for (const auto& p : parts) m += p.data[i];
    m /= K;
    double ss = 0;
    for (const auto& p : parts) ss += (p.data[i] - m) * (p.data[i] - m);
    out.mean.data[i] = m;
    out.var.data[i] = ss / (K * (K - 1.0));
  }
  return out;
}

struct BlockComparison {
  int block = 0, blocks_x = 0, blocks_y = 0;
  int n = 0;                  // z values: blocks x channels (blocks with zero variance and equal means left out)
  int skipped = 0;
  double alpha = 0;
  double mean_z2 = 0;
  double mean_z2_hi = 0;      // acceptance region of mean z^2: [0, hi]
  double mean_z2_lo = 0;      // chi-square's lower alpha quantile, for information only
  double max_abs_z = 0, z_bound = 0;      // Bonferroni bound on max |z|
  int worst_x = -1, worst_y = -1, worst_c = -1;  // block of max |z|
  double mean_diff_rel = 0;   // sum (a - b) / sum b over all pixels and channels
  render::ImageBuffer z;      // per block (block resolution), channels R, G, B
  render::ImageBuffer diff;   // a - b per pixel
  bool chi2_ok() const { return mean_z2 <= mean_z2_hi; }
  bool max_ok() const { return max_abs_z <= z_bound; }
  bool pass() const { return chi2_ok() && max_ok(); }
  std::string summary() const {
    char buf[512];
    std::snprintf(buf, sizeof buf,
                  "%d z values (%dx%d blocks of %d px, 3 channels, %d skipped): mean z^2 = %.4f (accept <= %.4f; chi-square "
                  "lower quantile %.4f), "
                  "max |z| = %.3f at block (%d, %d) channel %d (bound %.3f), mean (a - b) / b = %+.5f; alpha %.0e: %s",
                  n, blocks_x, blocks_y, block, skipped, mean_z2, mean_z2_hi, mean_z2_lo, max_abs_z, worst_x, worst_y,
                  worst_c, z_bound, mean_diff_rel, alpha, pass() ? "same image" : "DIFFERENT");
    return buf;
  }
};

inline int rgb_index(const render::ImageBuffer& im, int k) {
  static const char* names[3] = {"R", "G", "B"};
  const int c = im.channel(names[k]);
  if (c < 0) throw std::runtime_error(std::string("image has no channel ") + names[k]);
  return c;
}

// Blocks of `block` x `block` pixels (the image size must be a multiple).
inline BlockComparison compare_blocks(const NoisyImage& a, const NoisyImage& b, int block, double alpha) {
  const int W = a.mean.width, H = a.mean.height;
  if (b.mean.width != W || b.mean.height != H || a.var.width != W || a.var.height != H || b.var.width != W ||
      b.var.height != H || W % block || H % block)
    throw std::runtime_error("compare_blocks: image sizes differ or are no multiple of the block");
  BlockComparison r;
  r.block = block;
  r.alpha = alpha;
  r.blocks_x = W / block;
  r.blocks_y = H / block;
  r.z.resize(r.blocks_x, r.blocks_y, {"R", "G", "B"});
  r.diff.resize(W, H, {"R", "G", "B"});
  double sum_z2 = 0, sum_d = 0, sum_b = 0;
  const double n_px = static_cast<double>(block) * block;
  for (int k = 0; k < 3; ++k) {
    const int ca = rgb_index(a.mean, k), cva = rgb_index(a.var, k);
    const int cb = rgb_index(b.mean, k), cvb = rgb_index(b.var, k);
    for (int by = 0; by < r.blocks_y; ++by)
      for (int bx = 0; bx < r.blocks_x; ++bx) {
        double ma = 0, mb = 0, va = 0, vb = 0;
        for (int y = by * block; y < (by + 1) * block; ++y)
          for (int x = bx * block; x < (bx + 1) * block; ++x) {
            const double xa = a.mean.at(ca, x, y), xb = b.mean.at(cb, x, y);
            ma += xa;
            mb += xb;
            va += a.var.at(cva, x, y);
            vb += b.var.at(cvb, x, y);
            r.diff.at(k, x, y) = xa - xb;
            sum_d += xa - xb;
            sum_b += xb;
          }
        ma /= n_px;
        mb /= n_px;
        va /= n_px * n_px;
        vb /= n_px * n_px;
        double z;
        if (va + vb > 0) z = (ma - mb) / std::sqrt(va + vb);
        else if (ma == mb) {
          ++r.skipped;
          r.z.at(k, bx, by) = 0;
          continue;
        } else
          z = std::numeric_limits<double>::infinity();
        r.z.at(k, bx, by) = z;
        sum_z2 += z * z;
        ++r.n;
        if (std::abs(z) > r.max_abs_z) {
          r.max_abs_z = std::abs(z);
          r.worst_x = bx, r.worst_y = by, r.worst_c = k;
        }
      }
  }
  if (r.n == 0) throw std::runtime_error("compare_blocks: every block was skipped; nothing to compare");
  r.mean_z2 = sum_z2 / r.n;
  r.mean_z2_hi = chi2_upper_quantile(r.n, alpha) / r.n;
  r.mean_z2_lo = chi2_upper_quantile(r.n, 1 - alpha) / r.n;
  r.z_bound = normal_upper_quantile(alpha / (2.0 * r.n));
  r.mean_diff_rel = sum_b != 0 ? sum_d / sum_b : 0;
  return r;
}

// Signed values as a viewable colour image: positive red, negative blue,
// |v| = scale full intensity; each value drawn as `zoom` x `zoom` pixels.
inline render::ImageBuffer signed_view(const render::ImageBuffer& v, double scale, int zoom) {
  render::ImageBuffer out;
  out.resize(v.width * zoom, v.height * zoom, {"R", "G", "B"});
  for (int y = 0; y < out.height; ++y)
    for (int x = 0; x < out.width; ++x) {
      double s = 0;  // luminance-free: the largest channel magnitude, signed
      for (int k = 0; k < 3; ++k) {
        const double c = v.at(k, x / zoom, y / zoom);
        if (std::abs(c) > std::abs(s)) s = c;
      }
      const double t = std::min(1.0, std::abs(s) / scale);
      out.at(0, x, y) = s > 0 ? t : 0;
      out.at(1, x, y) = 0;
      out.at(2, x, y) = s < 0 ? t : 0;
    }
  return out;
}

// The difference image and the z map, as EXR (raw values) and PNG (signed
// view: red where a > b, blue where a < b; z saturates at the Bonferroni
// bound; the z map drawn at pixel resolution), into `dir`. Returns the paths
// written.
inline std::vector<std::filesystem::path> write_comparison_images(const BlockComparison& r,
                                                                  const std::filesystem::path& dir,
                                                                  const std::string& name) {
  std::filesystem::create_directories(dir);
  // The difference's PNG saturates at its 99th percentile (the light's edges
  // would otherwise leave the rest black).
  std::vector<double> mags;
  for (double d : r.diff.data) mags.push_back(std::abs(d));
  double scale = 0;
  if (!mags.empty()) {
    auto q = mags.begin() + static_cast<std::ptrdiff_t>(0.99 * (mags.size() - 1));
    std::nth_element(mags.begin(), q, mags.end());
    scale = *q;
  }
  std::vector<std::filesystem::path> paths = {dir / (name + "_diff.exr"), dir / (name + "_diff.png"),
                                              dir / (name + "_z.exr"), dir / (name + "_z.png")};
  render::write_image(paths[0], r.diff);
  render::write_image(paths[1], signed_view(r.diff, scale > 0 ? scale : 1, 1));
  render::write_image(paths[2], r.z);
  render::write_image(paths[3], signed_view(r.z, r.z_bound, r.block));
  return paths;
}

}  // namespace lfsim::test
