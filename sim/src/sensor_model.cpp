#include "lfsim/sim/sensor_model.h"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <sstream>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include "lfsim/core/error.h"
#include "lfsim/render/image_io.h"

namespace lfsim::sim {

// ---------------------------------------------------------------------------
// Options

double SensorModelOptions::gain() const { return gain_e_per_dn > 0 ? gain_e_per_dn : full_well_e / max_dn(); }

double SensorModelOptions::max_dn() const { return std::ldexp(1.0, adc_bits) - 1.0; }

namespace {

std::string num(double v) {
  std::ostringstream os;
  os.precision(10);
  os << v;
  return os.str();
}

[[noreturn]] void bad(const std::string& where, const std::string& message) {
  throw InputError(SourceLocation{where}, message);
}

}  // namespace

void SensorModelOptions::Check(const std::string& where) const {
  if (!(std::isfinite(responsivity) && responsivity > 0))
    bad(where, "sensor.responsivity: expected a finite number > 0 (electrons per second at radiance 1), got " +
                   num(responsivity));
  if (!(std::isfinite(full_well_e) && full_well_e > 0))
    bad(where, "sensor.full_well_e: expected a finite number of electrons > 0, got " + num(full_well_e));
  if (!(std::isfinite(read_noise_e) && read_noise_e >= 0))
    bad(where, "sensor.read_noise_e: expected a finite sigma in electrons >= 0, got " + num(read_noise_e));
  if (adc_bits < 1 || adc_bits > 16)
    bad(where, "sensor.adc_bits: expected an integer in 1..16, got " + std::to_string(adc_bits));
  if (!(std::isfinite(gain_e_per_dn) && gain_e_per_dn >= 0))
    bad(where, "sensor.gain_e_per_dn: expected a finite number >= 0 (0 = full_well_e / (2^adc_bits - 1)), got " +
                   num(gain_e_per_dn));
  if (!(std::isfinite(black_level_dn) && black_level_dn >= 0 && black_level_dn < max_dn()))
    bad(where, "sensor.black_level_dn: expected a number in [0, " + num(max_dn()) + ") for a " +
                   std::to_string(adc_bits) + "-bit ADC, got " + num(black_level_dn));
  if (vignetting != "none" && vignetting != "cos4" && vignetting != "polynomial")
    bad(where, "sensor.vignetting: expected \"none\", \"cos4\" or \"polynomial\", got \"" + vignetting + "\"");
  if (vignetting == "polynomial")
    for (int i = 0; i < 3; ++i)
      if (!std::isfinite(vignetting_poly[i]))
        bad(where, "sensor.vignetting_poly[" + std::to_string(i) + "]: expected a finite number, got " +
                       num(vignetting_poly[i]));
}

void OutputEncoding::Check(const std::string& where) const {
  if (encoding != "srgb" && encoding != "linear")
    bad(where, "images.encoding: expected \"srgb\" or \"linear\", got \"" + encoding + "\"");
  if (bits != 8 && bits != 16) bad(where, "images.bits: expected 8 or 16, got " + std::to_string(bits));
}

// ---------------------------------------------------------------------------
// Counter-based random numbers: a value depends only on its key, never on the
// order of evaluation, so any thread partition gives identical images.

namespace {

std::uint64_t splitmix64(std::uint64_t z) {
  z += 0x9e3779b97f4a7c15ULL;
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

enum class Stream : std::uint32_t { kShot = 1, kRead = 2 };

// Uniforms in (0, 1) for one (seed, view, pixel, channel, stream), draw index
// counting up. Each key component is folded through a full avalanche so that
// neighbouring keys give unrelated streams.
class CounterStream {
 public:
  CounterStream(std::uint64_t seed, std::uint32_t view, std::uint64_t pixel, int channel, Stream stream) {
    std::uint64_t h = splitmix64(seed ^ 0x6c6673696d2d736eULL);
    h = splitmix64(h ^ view);
    h = splitmix64(h ^ pixel);
    h = splitmix64(h ^ ((static_cast<std::uint64_t>(channel) << 32) | static_cast<std::uint32_t>(stream)));
    key_ = h;
  }
  // 53 random bits at the centre of their cell: never 0 or 1, so log() is safe.
  double uniform() {
    const std::uint64_t bits = splitmix64(key_ ^ splitmix64(counter_++)) >> 11;
    return (static_cast<double>(bits) + 0.5) * 0x1.0p-53;
  }

 private:
  std::uint64_t key_;
  std::uint64_t counter_ = 0;
};

// Box-Muller (cosine branch only: one normal per pair of uniforms keeps the
// draw index of every value fixed).
double standard_normal(CounterStream& s) {
  const double u1 = s.uniform(), u2 = s.uniform();
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

// log(k!) : exact sums below 10, Stirling series above (error < 1e-12 for
// k + 1 >= 10, far below what the rejection test can resolve).
double log_factorial(double k) {
  if (k < 10) {
    double s = 0;
    for (int i = 2; i <= static_cast<int>(k); ++i) s += std::log(static_cast<double>(i));
    return s;
  }
  const double x = k + 1, x2 = x * x;
  return (x - 0.5) * std::log(x) - x + 0.91893853320467274178 /* ln sqrt(2 pi) */ +
         (1.0 / 12 - (1.0 / 360 - (1.0 / 1260 - 1.0 / (1680 * x2)) / x2) / x2) / x;
}

// Poisson(mu), exact. Inversion (sequential search of the CDF) for small mu;
// Hörmann's PTRS transformed rejection ("The transformed rejection method
// for generating Poisson random variables", 1993) otherwise: exact for all
// mu >= 10 with acceptance > 0.9 and O(1) uniforms per sample, so no normal
// approximation is needed even at full well.
double poisson(double mu, CounterStream& s) {
  if (!(mu > 0)) return 0;
  if (mu < 30) {
    const double u = s.uniform();
    double p = std::exp(-mu), F = p, k = 0;
    // F can stall just below 1 in floating point: cap far in the tail
    // (Chernoff: P(K > mu + 60) < 1e-16 for mu < 30).
    while (u > F && k < mu + 60) {
      k += 1;
      p *= mu / k;
      F += p;
    }
    return k;
  }
  const double smu = std::sqrt(mu), log_mu = std::log(mu);
  const double b = 0.931 + 2.53 * smu;
  const double a = -0.059 + 0.02483 * b;
  const double inv_alpha = 1.1239 + 1.1328 / (b - 3.4);
  const double vr = 0.9277 - 3.6224 / (b - 2);
  for (;;) {
    const double U = s.uniform() - 0.5;
    const double V = s.uniform();
    const double us = 0.5 - std::abs(U);
    const double k = std::floor((2 * a / us + b) * U + mu + 0.43);
    if (us >= 0.07 && V <= vr) return k;
    if (k < 0 || (us < 0.013 && V > us)) continue;
    if (std::log(V) + std::log(inv_alpha) - std::log(a / (us * us) + b) <= -mu + k * log_mu - log_factorial(k))
      return k;
  }
}

double vignetting_factor(const SensorModelOptions& o, const CameraModel& camera, int x, int y) {
  if (o.vignetting == "none") return 1.0;
  const std::optional<Vec2> xy = camera.unproject_normalized(Vec2(x, y));
  // No preimage: the renderer leaves such pixels black; no light reaches them.
  if (!xy) return 0.0;
  const double r2 = xy->squaredNorm();
  if (o.vignetting == "cos4") return 1.0 / ((1 + r2) * (1 + r2));
  const auto& v = o.vignetting_poly;
  return std::max(0.0, 1 + r2 * (v[0] + r2 * (v[1] + r2 * v[2])));
}

}  // namespace

// ---------------------------------------------------------------------------
// Exposure

render::ImageBuffer expose(const render::ImageBuffer& radiance, const CameraModel& camera, double exposure_s,
                           const SensorModelOptions& options, std::uint64_t seed, std::uint32_t view) {
  options.Check("sensor model");
  if (!(std::isfinite(exposure_s) && exposure_s >= 0))
    throw InputError("exposure_s: expected a finite time in seconds >= 0, got " + num(exposure_s));
  const int ch[3] = {radiance.channel("R"), radiance.channel("G"), radiance.channel("B")};
  if (ch[0] < 0 || ch[1] < 0 || ch[2] < 0)
    throw InputError("the sensor model needs R, G, B radiance; this image has " +
                     std::to_string(radiance.channels.size()) + " other channels");
  const int W = radiance.width, H = radiance.height;
  if (options.vignetting != "none") {
    LFSIM_CHECK_EQ(camera.width, W);
    LFSIM_CHECK_EQ(camera.height, H);
  }
  const double scale = exposure_s * options.responsivity;
  const double full_well = options.full_well_e;
  const double inv_gain = 1.0 / options.gain();
  const double black = options.black_level_dn;
  const double max_dn = options.max_dn();
  const double read_sigma = options.read_noise_e;

  render::ImageBuffer dn;
  dn.resize(W, H, {"R", "G", "B"});
  tbb::parallel_for(tbb::blocked_range<int>(0, H), [&](const tbb::blocked_range<int>& rows) {
    for (int y = rows.begin(); y < rows.end(); ++y)
      for (int x = 0; x < W; ++x) {
        const double vig = vignetting_factor(options, camera, x, y);
        const std::uint64_t pixel = static_cast<std::uint64_t>(y) * W + x;
        for (int c = 0; c < 3; ++c) {
          const double L = radiance.at(ch[c], x, y);
          // NaN and negative radiance fail `> 0` and collect nothing.
          double mu = L > 0 ? L * scale * vig : 0.0;
          if (!(mu > 0)) mu = 0;
          // The well saturates on the collected charge, so the Poisson draw
          // uses the unclipped mean and is clipped after (clipping the mean
          // first would leave half of all saturated pixels a shot-noise
          // deviation below full well). Beyond fw + 12 sqrt(mu) the Chernoff
          // bound P(K < fw) <= exp(-(mu - fw)^2 / (2 mu)) < 1e-31 makes the
          // draw certain, which also covers infinite radiance.
          double e = std::min(mu, full_well);
          if (options.shot_noise && !(mu - full_well >= 12 * std::sqrt(mu))) {
            CounterStream shot(seed, view, pixel, c, Stream::kShot);
            e = std::min(poisson(mu, shot), full_well);
          }
          if (read_sigma > 0) {
            CounterStream read(seed, view, pixel, c, Stream::kRead);
            e += read_sigma * standard_normal(read);
          }
          dn.at(c, x, y) = std::clamp(std::floor(e * inv_gain + black + 0.5), 0.0, max_dn);
        }
      }
  });
  return dn;
}

// ---------------------------------------------------------------------------
// Encoding

std::vector<std::uint16_t> encode(const render::ImageBuffer& dn_or_radiance, const SensorModelOptions& options,
                                  const OutputEncoding& output) {
  output.Check("output encoding");
  if (options.enabled) options.Check("sensor model");
  const render::ImageBuffer& img = dn_or_radiance;
  const int ch[3] = {img.channel("R"), img.channel("G"), img.channel("B")};
  if (ch[0] < 0 || ch[1] < 0 || ch[2] < 0)
    throw InputError("encoding needs R, G, B channels; this image has " + std::to_string(img.channels.size()) +
                     " other channels");
  const int W = img.width, H = img.height;
  const bool srgb = output.encoding == "srgb";
  const double out_max = std::ldexp(1.0, output.bits) - 1.0;
  const double max_dn = options.max_dn(), black = options.black_level_dn;
  const int shift = output.bits - options.adc_bits;

  auto code = [&](double v) -> std::uint16_t {
    if (!(v > 0)) v = 0;  // also NaN
    v = std::min(v, 1.0);
    if (srgb) v = render::linear_to_srgb(v);
    return static_cast<std::uint16_t>(std::clamp(std::floor(v * out_max + 0.5), 0.0, out_max));
  };

  std::vector<std::uint16_t> out(static_cast<std::size_t>(W) * H * 3);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      for (int c = 0; c < 3; ++c) {
        const double v = img.at(ch[c], x, y);
        std::uint16_t s;
        if (!options.enabled) {
          s = code(v);
        } else if (srgb) {
          s = code((v - black) / (max_dn - black));
        } else {
          // Linear keeps the ADC's codes (black level included): MSB-aligned
          // when the PNG is deeper, rounded when it is shallower.
          const double d = std::isfinite(v) ? std::clamp(std::floor(v + 0.5), 0.0, max_dn) : 0.0;
          const double r = shift >= 0 ? std::ldexp(d, shift) : std::floor(std::ldexp(d, shift) + 0.5);
          s = static_cast<std::uint16_t>(std::min(r, out_max));
        }
        out[(static_cast<std::size_t>(y) * W + x) * 3 + c] = s;
      }
  return out;
}

}  // namespace lfsim::sim
