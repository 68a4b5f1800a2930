// The sensor model against closed forms derived here, not from its code:
//  - photon transfer: mean DN = mu / g + black, variance DN = (mu + sigma_r^2)
//    / g^2 + q^2 / 12 (Poisson variance = mean, read noise added in
//    quadrature, uniform rounding error of one DN step q = 1);
//  - Poisson draws: mean, variance, P(0) = exp(-mu) and a chi-square test
//    against the pmf;
//  - cos^4 vignetting from the pinhole formula x = (u - cx) / fx;
//  - the sRGB transfer function (IEC 61966-2-1) and MSB alignment;
//  - PNG round trips and byte-identical rewrites.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <tbb/task_arena.h>
#include "lfsim/core/camera.h"
#include "lfsim/core/error.h"
#include "lfsim/render/image_io.h"
#include "lfsim/sim/sensor_model.h"
#include "scratch_dir.h"

using lfsim::CameraModel;
using lfsim::InputError;
using lfsim::render::ImageBuffer;
using lfsim::sim::encode;
using lfsim::sim::expose;
using lfsim::sim::OutputEncoding;
using lfsim::sim::SensorModelOptions;

namespace {

ImageBuffer flat(int w, int h, double radiance) {
  ImageBuffer img;
  img.resize(w, h, {"R", "G", "B"});
  for (double& v : img.data) v = radiance;
  return img;
}

struct Moments {
  double mean = 0, var = 0;
  std::size_t n = 0;
};

Moments moments(const std::vector<double>& v) {
  Moments m;
  m.n = v.size();
  long double s = 0;
  for (double x : v) s += x;
  m.mean = static_cast<double>(s / m.n);
  long double ss = 0;
  for (double x : v) ss += (x - m.mean) * (x - m.mean);
  m.var = static_cast<double>(ss / (m.n - 1));
  return m;
}

// sRGB encoding, IEC 61966-2-1.
double srgb_oetf(double v) { return v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1 / 2.4) - 0.055; }

std::string input_error_message(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "<no InputError>";
}

std::string file_bytes(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

constexpr int kW = 200, kH = 100;  // 2e4 pixels x 3 independent channels per patch

}  // namespace

// ---------------------------------------------------------------------------
// Photon transfer

TEST(SensorModel, PhotonTransferMeanAndVariance) {
  struct Setting {
    int adc_bits;
    double gain;  // e-/DN, 0 = full well / max DN
    double read_noise;
    double black;
  };
  // Each setting keeps mu / g + black + 6 sigma below max DN at the highest
  // exposure, so no sample clips, and sigma_read / g >= 0.5 DN so the
  // electron lattice is smoothed and Sheppard's q^2/12 applies.
  const Setting settings[] = {
      {12, 0, 2.0, 0},     // g = 10000 / 4095 = 2.442
      {14, 0.75, 2.0, 64},  // finer than one electron per DN
      {12, 4.0, 5.0, 128},
  };
  const double mus[] = {50, 400, 2500, 9000};  // full well 10000
  std::uint64_t seed = 1000;                    // one per case: independent evidence
  for (const Setting& st : settings)
    for (double mu : mus) {
      ++seed;
      SensorModelOptions o;
      o.enabled = true;
      o.responsivity = 1e6;
      o.full_well_e = 10000;
      o.read_noise_e = st.read_noise;
      o.adc_bits = st.adc_bits;
      o.gain_e_per_dn = st.gain;
      o.black_level_dn = st.black;
      const double g = st.gain > 0 ? st.gain : 10000 / (std::ldexp(1.0, st.adc_bits) - 1);
      const double radiance = 0.5, exposure = mu / (radiance * o.responsivity);
      const ImageBuffer dn = expose(flat(kW, kH, radiance), CameraModel::pinhole(kW, kH, 200, 200), exposure, o,
                                    seed, 7 /* view */);
      const Moments m = moments(dn.data);
      const double mean_expected = mu / g + st.black;
      const double var_expected = (mu + st.read_noise * st.read_noise) / (g * g) + 1.0 / 12;
      const double mean_rel = (m.mean - mean_expected) / mean_expected;
      const double var_rel = (m.var - var_expected) / var_expected;
      const double se = std::sqrt(var_expected / m.n);
      std::printf("[ptc] bits %2d g %.4f read %.1f black %5.1f mu %6.0f | mean %10.4f exp %10.4f rel %+.2e (%+.2f SE)"
                  " | var %9.4f exp %9.4f rel %+.2e\n",
                  st.adc_bits, g, st.read_noise, st.black, mu, m.mean, mean_expected, mean_rel,
                  (m.mean - mean_expected) / se, m.var, var_expected, var_rel);
      EXPECT_LT(std::abs(mean_rel), 0.05) << "mu " << mu << " g " << g;
      EXPECT_LT(std::abs(m.mean - mean_expected), 5 * se) << "mu " << mu << " g " << g;
      EXPECT_LT(std::abs(var_rel), 0.05) << "mu " << mu << " g " << g << ": var " << m.var << " vs " << var_expected;
    }
}

// With gain 1 e-/DN and no read noise DN = electrons, so the Poisson draws
// themselves are visible: both samplers (inversion below mu 30, transformed
// rejection above) and the boundary between them.
TEST(SensorModel, PoissonElectronCounts) {
  std::uint64_t seed = 2000;
  for (double mu : {0.5, 3.0, 12.0, 29.9, 30.1, 80.0, 1000.0, 20000.0}) {
    ++seed;
    SensorModelOptions o;
    o.enabled = true;
    o.responsivity = 1e6;
    o.full_well_e = 60000;
    o.read_noise_e = 0;
    o.adc_bits = 16;
    o.gain_e_per_dn = 1;
    const ImageBuffer dn =
        expose(flat(kW, kH, 1.0), CameraModel::pinhole(kW, kH, 200, 200), mu / 1e6, o, seed, 0 /* view */);
    const Moments m = moments(dn.data);
    std::size_t zeros = 0;
    for (double v : dn.data) {
      ASSERT_EQ(v, std::floor(v));
      zeros += v == 0;
    }
    const double se_mean = std::sqrt(mu / m.n);
    // Var of the sample variance of a Poisson: (mu + 2 mu^2) / n (fourth cumulant mu).
    const double se_var = std::sqrt((mu + 2 * mu * mu) / m.n);
    std::printf("[poisson] mu %8.1f | mean %10.4f (%+.2f SE) | var %10.4f rel %+.2e (%+.2f SE)\n", mu, m.mean,
                (m.mean - mu) / se_mean, m.var, (m.var - mu) / mu, (m.var - mu) / se_var);
    EXPECT_LT(std::abs(m.mean - mu), 5 * se_mean) << mu;
    EXPECT_LT(std::abs(m.var - mu), 5 * se_var) << mu;
    EXPECT_LT(std::abs(m.var - mu) / mu, 0.05) << mu;
    if (mu <= 3) {
      const double p0 = std::exp(-mu), se_p0 = std::sqrt(p0 * (1 - p0) / m.n);
      EXPECT_LT(std::abs(static_cast<double>(zeros) / m.n - p0), 5 * se_p0) << mu;
    }
  }
}

// Pearson chi-square of the electron histogram against the Poisson pmf, bins
// with expected count >= 20 and the tails pooled.
TEST(SensorModel, PoissonHistogramChiSquare) {
  for (double mu : {4.0, 25.0, 40.0, 300.0}) {
    SensorModelOptions o;
    o.enabled = true;
    o.responsivity = 1e6;
    o.full_well_e = 60000;
    o.read_noise_e = 0;
    o.adc_bits = 16;
    o.gain_e_per_dn = 1;
    const ImageBuffer dn =
        expose(flat(kW, kH, 1.0), CameraModel::pinhole(kW, kH, 200, 200), mu / 1e6, o, 5 /* seed */, 3 /* view */);
    const double n = static_cast<double>(dn.data.size());
    const int kmax = static_cast<int>(mu + 12 * std::sqrt(mu) + 20);
    std::vector<double> observed(kmax + 1, 0.0), expected(kmax + 1, 0.0);
    for (double v : dn.data) ++observed[std::min(kmax, static_cast<int>(v))];
    double tail = 1;
    for (int k = 0; k < kmax; ++k) {
      expected[k] = n * std::exp(-mu + k * std::log(mu) - std::lgamma(k + 1.0));
      tail -= expected[k] / n;
    }
    expected[kmax] = n * std::max(tail, 0.0);
    // Pool low-count bins into their neighbours (from both ends towards the mode).
    std::vector<std::pair<double, double>> bins;
    double eo = 0, ee = 0;
    for (int k = 0; k <= kmax; ++k) {
      eo += observed[k];
      ee += expected[k];
      if (ee >= 20) {
        bins.push_back({eo, ee});
        eo = ee = 0;
      }
    }
    bins.back().first += eo;
    bins.back().second += ee;
    double chi2 = 0;
    for (auto [ob, ex] : bins) chi2 += (ob - ex) * (ob - ex) / ex;
    const double df = static_cast<double>(bins.size()) - 1;
    // Wilson-Hilferty: chi2/df is about normal with mean 1 - 2/(9 df) in cube root;
    // z = 4.26 is a one-sided p of 1e-5.
    const double z = (std::cbrt(chi2 / df) - (1 - 2 / (9 * df))) / std::sqrt(2 / (9 * df));
    std::printf("[chi2] mu %6.1f | bins %3zu chi2 %8.2f df %4.0f z %+.2f\n", mu, bins.size(), chi2, df, z);
    EXPECT_LT(z, 4.26) << "mu " << mu << " chi2 " << chi2 << " df " << df;
  }
}

// ---------------------------------------------------------------------------
// Determinism

namespace {
SensorModelOptions noisy_options() {
  SensorModelOptions o;
  o.enabled = true;
  o.read_noise_e = 3;
  o.black_level_dn = 32;
  o.vignetting = "cos4";
  return o;
}
}  // namespace

TEST(SensorModel, SameKeySameImageOtherViewOrSeedDiffers) {
  const CameraModel cam = CameraModel::pinhole(kW, kH, 150, 150);
  const ImageBuffer L = flat(kW, kH, 0.3);
  const SensorModelOptions o = noisy_options();
  const ImageBuffer a = expose(L, cam, 0.01, o, 42 /* seed */, 1 /* view */);
  const ImageBuffer b = expose(L, cam, 0.01, o, 42, 1);
  EXPECT_EQ(a.data, b.data);
  auto fraction_differing = [&](const ImageBuffer& x, const ImageBuffer& y) {
    std::size_t d = 0;
    for (std::size_t i = 0; i < x.data.size(); ++i) d += x.data[i] != y.data[i];
    return static_cast<double>(d) / x.data.size();
  };
  // sigma about 22 DN: two independent draws coincide for ~1/(2 sqrt(pi) sigma) = 1.3 % of samples.
  EXPECT_GT(fraction_differing(a, expose(L, cam, 0.01, o, 42, 2)), 0.9);
  EXPECT_GT(fraction_differing(a, expose(L, cam, 0.01, o, 43, 1)), 0.9);
  // Channels are independent streams, not copies.
  std::size_t same_rg = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) same_rg += a.at(0, x, y) == a.at(1, x, y);
  EXPECT_LT(static_cast<double>(same_rg) / (kW * kH), 0.1);
}

TEST(SensorModel, ThreadCountDoesNotChangeTheImage) {
  const CameraModel cam = CameraModel::pinhole(kW, kH, 150, 150);
  const ImageBuffer L = flat(kW, kH, 0.3);
  const SensorModelOptions o = noisy_options();
  ImageBuffer one, two;
  tbb::task_arena(1).execute([&] { one = expose(L, cam, 0.01, o, 42, 1); });
  tbb::task_arena(2).execute([&] { two = expose(L, cam, 0.01, o, 42, 1); });
  const ImageBuffer dflt = expose(L, cam, 0.01, o, 42, 1);
  EXPECT_EQ(one.data, two.data);
  EXPECT_EQ(one.data, dflt.data);
}

// ---------------------------------------------------------------------------
// Saturation and invalid radiance

TEST(SensorModel, SaturationClipsToMaxDnAndCollapsesVariance) {
  const CameraModel cam = CameraModel::pinhole(kW, kH, 150, 150);
  SensorModelOptions o;
  o.enabled = true;
  o.read_noise_e = 0;  // default gain maps the full well onto max DN exactly
  const ImageBuffer dn = expose(flat(kW, kH, 1.0), cam, 1.0 /* 100 x full well */, o, 1, 0);
  for (double v : dn.data) ASSERT_EQ(v, 4095.0);

  // Mean exactly at full well: the charge is Poisson(fw) clipped at fw, so a
  // sample reads max DN when k / g rounds to 4095, i.e. k >= 9999 (g = 10000 / 4095).
  {
    const ImageBuffer at_fw = expose(flat(kW, kH, 1.0), cam, 0.01, o, 2, 0);
    std::size_t top = 0;
    for (double v : at_fw.data) top += v == 4095.0;
    double p_below = 0;
    for (int k = 0; k < 9999; ++k) p_below += std::exp(-1e4 + k * std::log(1e4) - std::lgamma(k + 1.0));
    const double p = 1 - p_below, n = static_cast<double>(at_fw.data.size());
    std::printf("[saturation] mu = full well: fraction at max DN %.4f, expected %.4f\n", top / n, p);
    EXPECT_LT(std::abs(top / n - p), 5 * std::sqrt(p * (1 - p) / n));
  }

  // Full well 10000 e- at 4 e-/DN is 2500 DN, below max DN: the shot noise of
  // the (clipped) well is gone, only read noise and rounding remain.
  o.gain_e_per_dn = 4;
  o.read_noise_e = 8;
  o.black_level_dn = 100;
  const Moments m = moments(expose(flat(kW, kH, 1.0), cam, 1.0, o, 1, 0).data);
  const double var_expected = 8.0 * 8.0 / 16 + 1.0 / 12;
  std::printf("[saturation] mean %.4f exp %.4f | var %.4f exp %.4f (unsaturated would be %.0f)\n", m.mean, 2600.0,
              m.var, var_expected, (1e6 + 64) / 16 + 1.0 / 12);
  EXPECT_LT(std::abs(m.mean - 2600), 5 * std::sqrt(var_expected / m.n));
  EXPECT_LT(std::abs(m.var - var_expected) / var_expected, 0.05);
}

TEST(SensorModel, NonFiniteAndNegativeRadianceGiveFiniteCodes) {
  const int W = 4, H = 1;
  ImageBuffer L;
  L.resize(W, H, {"R", "G", "B"});
  const double values[W] = {std::numeric_limits<double>::quiet_NaN(), -1.0,
                            -std::numeric_limits<double>::infinity(), std::numeric_limits<double>::infinity()};
  for (int x = 0; x < W; ++x)
    for (int c = 0; c < 3; ++c) L.at(c, x, 0) = values[x];
  SensorModelOptions o;
  o.enabled = true;
  o.read_noise_e = 0;
  o.black_level_dn = 10;
  const ImageBuffer dn = expose(L, CameraModel::pinhole(W, H, 10, 10), 0.01, o, 1, 0);
  for (int c = 0; c < 3; ++c) {
    for (int x = 0; x < 3; ++x) EXPECT_EQ(dn.at(c, x, 0), 10.0) << "x " << x;  // no light: black level
    EXPECT_EQ(dn.at(c, 3, 0), 4095.0);                                         // +inf saturates
  }
}

// ---------------------------------------------------------------------------
// Vignetting

TEST(SensorModel, Cos4VignettingFollowsThePinholeRadius) {
  const int W = 160, H = 120;
  const double f = 100;
  const CameraModel cam = CameraModel::pinhole(W, H, f, f);
  SensorModelOptions o;
  o.enabled = true;
  o.shot_noise = false;
  o.read_noise_e = 0;
  o.adc_bits = 16;
  o.full_well_e = 65535;  // 1 e-/DN
  o.vignetting = "cos4";
  const double mu0 = 60000;  // on axis
  const ImageBuffer dn = expose(flat(W, H, 1.0), cam, mu0 / o.responsivity, o, 1, 0);
  // Pinhole, principal point at the image centre (W/2 - 0.5, H/2 - 0.5).
  auto r2 = [&](int x, int y) {
    const double u = (x - (W / 2.0 - 0.5)) / f, v = (y - (H / 2.0 - 0.5)) / f;
    return u * u + v * v;
  };
  double worst = 0;
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const double expected = mu0 / std::pow(1 + r2(x, y), 2);
      worst = std::max(worst, std::abs(dn.at(1, x, y) - expected));
    }
  EXPECT_LE(worst, 0.5 + 1e-6);  // rounding to whole DN only
  const double ratio = dn.at(0, 0, 0) / dn.at(0, W / 2, H / 2);
  const double ratio_expected = std::pow((1 + r2(W / 2, H / 2)) / (1 + r2(0, 0)), 2);
  // Each DN is within 0.5 of its exact value.
  const double tol = 0.5 / dn.at(0, W / 2, H / 2) * (1 + ratio_expected) + 1e-12;
  std::printf("[cos4] corner/centre %.6f expected %.6f (r^2 corner %.4f)\n", ratio, ratio_expected, r2(0, 0));
  EXPECT_NEAR(ratio, ratio_expected, tol);
}

TEST(SensorModel, PolynomialVignetting) {
  const int W = 80, H = 60;
  const double f = 70;
  const CameraModel cam = CameraModel::pinhole(W, H, f, f);
  SensorModelOptions o;
  o.enabled = true;
  o.shot_noise = false;
  o.read_noise_e = 0;
  o.adc_bits = 16;
  o.full_well_e = 65535;
  o.vignetting = "polynomial";
  o.vignetting_poly = {-0.3, 0.05, -0.01};
  const double mu0 = 50000;
  const ImageBuffer dn = expose(flat(W, H, 1.0), cam, mu0 / o.responsivity, o, 1, 0);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) {
      const double u = (x - cam.cx) / f, v = (y - cam.cy) / f, q = u * u + v * v;
      ASSERT_NEAR(dn.at(2, x, y), mu0 * (1 - 0.3 * q + 0.05 * q * q - 0.01 * q * q * q), 0.5 + 1e-6);
    }
}

// ---------------------------------------------------------------------------
// Encoding

TEST(SensorEncode, SrgbOfKnownValues) {
  SensorModelOptions o;
  o.enabled = true;
  o.adc_bits = 12;
  o.black_level_dn = 255;
  // v = (DN - black) / (max - black); max - black = 3840.
  const double v_values[] = {0.0, 0.002, 0.0031308, 0.18, 0.5, 1.0};
  ImageBuffer dn;
  dn.resize(6, 1, {"R", "G", "B"});
  for (int x = 0; x < 6; ++x)
    for (int c = 0; c < 3; ++c) dn.at(c, x, 0) = 255 + v_values[x] * 3840;
  for (int bits : {8, 16}) {
    const auto s = encode(dn, o, OutputEncoding{"srgb", bits});
    const double top = std::ldexp(1.0, bits) - 1;
    for (int x = 0; x < 6; ++x)
      EXPECT_EQ(s[x * 3 + 1], std::lround(srgb_oetf(v_values[x]) * top)) << "v " << v_values[x] << " bits " << bits;
  }
  // Known anchors: sRGB(0.5) = 0.735357, sRGB(0.18) = 0.461356.
  const auto s8 = encode(dn, o, OutputEncoding{"srgb", 8});
  EXPECT_EQ(s8[4 * 3], 188);  // 0.735357 * 255 = 187.52
  EXPECT_EQ(s8[3 * 3], 118);  // 0.461356 * 255 = 117.65
  EXPECT_EQ(s8[5 * 3], 255);
  // Below black and above max clip to [0, 1].
  dn.at(0, 0, 0) = 0;
  dn.at(0, 5, 0) = 5000;
  const auto clipped = encode(dn, o, OutputEncoding{"srgb", 16});
  EXPECT_EQ(clipped[0], 0);
  EXPECT_EQ(clipped[5 * 3], 65535);
}

TEST(SensorEncode, LinearIsMsbAlignedOrRoundedShift) {
  SensorModelOptions o;
  o.enabled = true;
  o.adc_bits = 12;
  o.black_level_dn = 64;  // linear keeps the ADC codes, black included
  ImageBuffer dn;
  dn.resize(5, 1, {"R", "G", "B"});
  const double codes[] = {0, 1, 64, 2048, 4095};
  for (int x = 0; x < 5; ++x)
    for (int c = 0; c < 3; ++c) dn.at(c, x, 0) = codes[x];
  const auto s16 = encode(dn, o, OutputEncoding{"linear", 16});
  const int want16[] = {0, 16, 1024, 32768, 65520};  // DN * 2^4
  for (int x = 0; x < 5; ++x) EXPECT_EQ(s16[x * 3 + 2], want16[x]) << codes[x];
  const auto s8 = encode(dn, o, OutputEncoding{"linear", 8});
  // DN / 16 rounded (0.0625 -> 0, 4, 128, 255.94 -> 256 clipped to 255).
  const int want8[] = {0, 0, 4, 128, 255};
  for (int x = 0; x < 5; ++x) EXPECT_EQ(s8[x * 3], want8[x]) << codes[x];
  // A 16-bit ADC into a 16-bit PNG is the identity.
  o.adc_bits = 16;
  dn.at(0, 4, 0) = 65535;
  dn.at(0, 3, 0) = 12345;
  const auto id = encode(dn, o, OutputEncoding{"linear", 16});
  EXPECT_EQ(id[4 * 3], 65535);
  EXPECT_EQ(id[3 * 3], 12345);
}

TEST(SensorEncode, NoiseFreePathClipsRadiance) {
  SensorModelOptions o;  // disabled
  ImageBuffer L;
  L.resize(6, 1, {"R", "G", "B"});
  const double values[] = {2.0, 1.0, 0.25, -0.5, std::numeric_limits<double>::quiet_NaN(), 0.5};
  for (int x = 0; x < 6; ++x)
    for (int c = 0; c < 3; ++c) L.at(c, x, 0) = values[x];
  const auto lin = encode(L, o, OutputEncoding{"linear", 16});
  EXPECT_EQ(lin[0], 65535);
  EXPECT_EQ(lin[3], 65535);
  EXPECT_EQ(lin[6], 16384);  // 0.25 * 65535 = 16383.75
  EXPECT_EQ(lin[9], 0);
  EXPECT_EQ(lin[12], 0);
  const auto srgb = encode(L, o, OutputEncoding{"srgb", 8});
  EXPECT_EQ(srgb[0], 255);
  EXPECT_EQ(srgb[15], 188);  // sRGB(0.5) * 255 = 187.52
  EXPECT_EQ(srgb[6], std::lround(srgb_oetf(0.25) * 255));
}

// ---------------------------------------------------------------------------
// Option checks

TEST(SensorCheck, RejectsImpossibleValues) {
  const std::string where = "rigs/test.yaml";
  auto msg = [&](auto mutate) {
    SensorModelOptions o;
    mutate(o);
    return input_error_message([&] { o.Check(where); });
  };
  auto has = [](const std::string& m, const std::string& part) { return m.find(part) != std::string::npos; };

  EXPECT_NO_THROW(SensorModelOptions().Check(where));
  EXPECT_THROW(
      [] {
        SensorModelOptions o;
        o.adc_bits = 20;
        o.Check("x");
      }(),
      InputError);

  std::string m = msg([](SensorModelOptions& o) { o.adc_bits = 20; });
  EXPECT_TRUE(has(m, where)) << m;
  EXPECT_TRUE(has(m, "sensor.adc_bits: expected an integer in 1..16, got 20")) << m;
  m = msg([](SensorModelOptions& o) { o.adc_bits = 0; });
  EXPECT_TRUE(has(m, "sensor.adc_bits") && has(m, "got 0")) << m;
  m = msg([](SensorModelOptions& o) { o.responsivity = 0; });
  EXPECT_TRUE(has(m, "sensor.responsivity") && has(m, "> 0")) << m;
  m = msg([](SensorModelOptions& o) { o.responsivity = std::numeric_limits<double>::quiet_NaN(); });
  EXPECT_TRUE(has(m, "sensor.responsivity") && has(m, "nan")) << m;
  m = msg([](SensorModelOptions& o) { o.full_well_e = -5; });
  EXPECT_TRUE(has(m, "sensor.full_well_e") && has(m, "got -5")) << m;
  m = msg([](SensorModelOptions& o) { o.read_noise_e = -1; });
  EXPECT_TRUE(has(m, "sensor.read_noise_e") && has(m, ">= 0")) << m;
  m = msg([](SensorModelOptions& o) { o.gain_e_per_dn = -0.5; });
  EXPECT_TRUE(has(m, "sensor.gain_e_per_dn") && has(m, "got -0.5")) << m;
  m = msg([](SensorModelOptions& o) { o.black_level_dn = -1; });
  EXPECT_TRUE(has(m, "sensor.black_level_dn") && has(m, "[0, 4095)")) << m;
  m = msg([](SensorModelOptions& o) { o.black_level_dn = 4095; });  // leaves no signal range
  EXPECT_TRUE(has(m, "sensor.black_level_dn") && has(m, "got 4095")) << m;
  EXPECT_NO_THROW([] {
    SensorModelOptions o;
    o.adc_bits = 8;
    o.black_level_dn = 254;
    o.Check("x");
  }());
  m = msg([](SensorModelOptions& o) { o.vignetting = "cos3"; });
  EXPECT_TRUE(has(m, "sensor.vignetting") && has(m, "\"cos4\"") && has(m, "cos3")) << m;
  m = msg([](SensorModelOptions& o) {
    o.vignetting = "polynomial";
    o.vignetting_poly[1] = std::numeric_limits<double>::infinity();
  });
  EXPECT_TRUE(has(m, "sensor.vignetting_poly[1]")) << m;

  EXPECT_NO_THROW((OutputEncoding{"linear", 8}.Check(where)));  // fewer bits than the ADC: rounded shift
  EXPECT_THROW((OutputEncoding{"gamma", 8}.Check(where)), InputError);
  m = input_error_message([&] { OutputEncoding{"gamma", 8}.Check(where); });
  EXPECT_TRUE(has(m, where) && has(m, "images.encoding") && has(m, "\"srgb\" or \"linear\"") && has(m, "gamma"))
      << m;
  m = input_error_message([&] { OutputEncoding{"srgb", 12}.Check(where); });
  EXPECT_TRUE(has(m, "images.bits: expected 8 or 16, got 12")) << m;
}

// ---------------------------------------------------------------------------
// PNG output


TEST(PngIo, RoundTripsRawSamplesAndRewritesIdentically) {
  const lfsim::test::ScratchDir scratch("png_roundtrip");
  const auto& dir = scratch.path();
  for (int bits : {8, 16})
    for (int channels : {1, 3}) {
      const int W = 37, H = 11, top = (1 << bits) - 1;
      std::vector<std::uint16_t> samples(static_cast<std::size_t>(W) * H * channels);
      // Every code reachable at 8 bit; at 16 bit a pseudo-random spread plus both ends.
      for (std::size_t i = 0; i < samples.size(); ++i)
        samples[i] = static_cast<std::uint16_t>((i * 40503u + 17) % (top + 1));
      samples[0] = 0;
      samples[1] = static_cast<std::uint16_t>(top);
      const auto a = dir / ("a" + std::to_string(bits) + "_" + std::to_string(channels) + ".png");
      const auto b = dir / ("b" + std::to_string(bits) + "_" + std::to_string(channels) + ".png");
      lfsim::render::write_png(a, W, H, channels, bits, samples);
      lfsim::render::write_png(b, W, H, channels, bits, samples);
      EXPECT_EQ(file_bytes(a), file_bytes(b)) << a;
      lfsim::render::write_png(a, W, H, channels, bits, samples);  // overwrite in place
      EXPECT_EQ(file_bytes(a), file_bytes(b)) << a;

      const ImageBuffer back = lfsim::render::read_image(a, true /* raw */);
      ASSERT_EQ(back.width, W);
      ASSERT_EQ(back.height, H);
      ASSERT_EQ(static_cast<int>(back.channels.size()), channels);
      for (std::size_t i = 0; i < samples.size(); ++i) {
        // Raw read: sample / (2^bits - 1), within float precision.
        ASSERT_NEAR(back.data[i], samples[i] / static_cast<double>(top), 5e-7) << "bits " << bits << " i " << i;
        ASSERT_EQ(std::lround(back.data[i] * top), samples[i]);
      }
    }
  // No temporary files left behind.
  for (const auto& e : std::filesystem::directory_iterator(dir))
    EXPECT_EQ(e.path().filename().string().rfind('.', 0), std::string::npos) << e.path();
  std::filesystem::remove_all(dir);
}

TEST(PngIo, EncodedSensorImageRoundTrips) {
  const lfsim::test::ScratchDir scratch("png_sensor");
  const auto& dir = scratch.path();
  SensorModelOptions o = noisy_options();
  const CameraModel cam = CameraModel::pinhole(64, 48, 60, 60);
  const ImageBuffer dn = expose(flat(64, 48, 0.4), cam, 0.01, o, 8, 2);
  const auto s = encode(dn, o, OutputEncoding{"linear", 16});
  lfsim::render::write_png(dir / "v.png", 64, 48, 3, 16, s);
  const ImageBuffer back = lfsim::render::read_image(dir / "v.png", true);
  for (int y = 0; y < 48; ++y)
    for (int x = 0; x < 64; ++x)
      for (int c = 0; c < 3; ++c)
        ASSERT_EQ(std::lround(back.at(c, x, y) * 65535) >> 4, std::lround(dn.at(c, x, y)));  // 12-bit MSB-aligned
  std::filesystem::remove_all(dir);
}

TEST(PngIo, RejectsBadPaths) {
  const std::vector<std::uint16_t> s(3, 0);
  EXPECT_THROW(lfsim::render::write_png("/nonexistent-folder/x.png", 1, 1, 3, 8, s), InputError);
  EXPECT_THROW(lfsim::render::write_png(std::filesystem::temp_directory_path() / "x.exr", 1, 1, 3, 8, s), InputError);
}
