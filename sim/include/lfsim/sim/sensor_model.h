// The opt-in sensor model: linear radiance over an exposure -> electrons
// (photon shot noise, full-well clipping) -> read noise -> ADC (gain, black
// level, bit depth) -> encoded 8/16-bit samples (sRGB or linear). Every
// random number derives from (seed, view, pixel, channel), so images are
// identical whatever the thread count.
//
// Without the model (enabled = false) an image is the noise-free rendering:
// radiance clipped to [0, 1] and encoded.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "lfsim/core/camera.h"
#include "lfsim/render/base/integrator.h"

namespace lfsim::sim {

struct SensorModelOptions {
  bool enabled = false;
  // Electrons collected per second per pixel from radiance 1 (per channel):
  // mean electrons = radiance * exposure_s * responsivity * vignetting.
  double responsivity = 1e6;
  double full_well_e = 10000;   // electrons; collected charge (mean or Poisson draw) is clipped here
  bool shot_noise = true;       // Poisson photon noise
  double read_noise_e = 2.0;    // Gaussian sigma, electrons, added after clipping to the full well
  int adc_bits = 12;            // ADC resolution, 1..16
  double gain_e_per_dn = 0;     // electrons per DN; 0 = full_well_e / (2^adc_bits - 1)
  double black_level_dn = 0;    // offset added before quantisation (DN)
  // Vignetting factor on the mean, from the undistorted normalised radius r
  // of the pixel centre (r^2 = x^2 + y^2 at z = 1):
  //   "none"; "cos4": cos^4(theta) = 1 / (1 + r^2)^2;
  //   "polynomial": max(0, 1 + v[0] r^2 + v[1] r^4 + v[2] r^6).
  // A pixel without a preimage (beyond the valid radius) collects nothing.
  std::string vignetting = "none";
  std::array<double, 3> vignetting_poly{0, 0, 0};

  double gain() const;           // gain_e_per_dn resolved
  double max_dn() const;         // 2^adc_bits - 1
  // InputError located at `where` (e.g. the rig file) for impossible values;
  // the message names the field ("sensor.adc_bits: expected ...").
  void Check(const std::string& where) const;
};

struct OutputEncoding {
  std::string encoding = "srgb";  // "srgb" or "linear"
  int bits = 8;                   // 8 or 16
  // As SensorModelOptions::Check; fields named "images.encoding", "images.bits".
  void Check(const std::string& where) const;
};

// Linear radiance (channels R, G, B) -> digital numbers per channel (exact
// integers in [0, max_dn], stored as double), channels R, G, B.
// `camera` gives each pixel's radius for vignetting.
render::ImageBuffer expose(const render::ImageBuffer& radiance, const CameraModel& camera, double exposure_s,
                           const SensorModelOptions& options, std::uint64_t seed, std::uint32_t view);

// Encoded samples, interleaved RGB, row-major, ready for a PNG of `bits` bits.
// With the model: v = (DN - black) / (max_dn - black), clipped to [0, 1];
//   srgb: round(srgb(v) * (2^bits - 1));
//   linear: DN itself rescaled to `bits` (DN << (bits - adc_bits), or rounded
//   DN >> (adc_bits - bits)), so a 12-bit ADC in a 16-bit PNG is MSB-aligned.
// Without the model (`dn` is radiance): v = clip(radiance, 0, 1), then
//   srgb or linear round(v * (2^bits - 1)).
std::vector<std::uint16_t> encode(const render::ImageBuffer& dn_or_radiance, const SensorModelOptions& options,
                                  const OutputEncoding& output);

}  // namespace lfsim::sim
