// load_grey's 8-bit detector copy is re-encoded through a threshold table
// (dataset.cpp Encoder8) instead of a pow per pixel: it must give the very
// codes of the direct formula, and the same linear values, for every code of
// 8- and 16-bit grey and colour images under both encodings (the direct
// formula is written out here as docs/calibration.md states it).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "lfsim/calib/dataset.h"
#include "scratch_dir.h"

namespace lfsim::calib {
namespace {

struct Direct {
  std::vector<float> linear;
  std::vector<std::uint8_t> encoded;
};

// The per-pixel formula: code -> linear (sRGB curve or linear, black level
// removed), Rec. 709 luminance of R, G, B, then lround(255 * encoded).
Direct direct_formula(const cv::Mat& m, const ImageEncoding& enc) {
  const int bits = m.depth() == CV_8U ? 8 : 16;
  const double code_max = std::ldexp(1.0, bits) - 1.0;
  const auto linear_of = [&](int code) {
    double v;
    const double e = code / code_max;
    if (enc.encoding == "srgb")
      v = e <= 0.04045 ? e / 12.92 : std::pow((e + 0.055) / 1.055, 2.4);
    else if (enc.adc_bits > 0)
      v = (std::ldexp(static_cast<double>(code), enc.adc_bits - bits) - enc.black_level_dn) /
          (std::ldexp(1.0, enc.adc_bits) - 1.0 - enc.black_level_dn);
    else
      v = e;
    return static_cast<double>(static_cast<float>(v));
  };
  Direct out;
  const int ch = m.channels();
  for (int y = 0; y < m.rows; ++y)
    for (int x = 0; x < m.cols; ++x) {
      const auto code = [&](int c) {
        return bits == 8 ? int{m.ptr<std::uint8_t>(y)[x * ch + c]} : int{m.ptr<std::uint16_t>(y)[x * ch + c]};
      };
      const double L = ch == 1 ? linear_of(code(0))
                               : 0.2126 * linear_of(code(2)) + 0.7152 * linear_of(code(1)) + 0.0722 * linear_of(code(0));
      out.linear.push_back(static_cast<float>(L));
      const double e = std::clamp(L, 0.0, 1.0);
      const double v = enc.encoding == "srgb" ? (e <= 0.0031308 ? 12.92 * e : 1.055 * std::pow(e, 1 / 2.4) - 0.055) : e;
      out.encoded.push_back(static_cast<std::uint8_t>(std::lround(255.0 * v)));
    }
  return out;
}

// Every code of the depth in a grey image, then random colour codes.
cv::Mat all_codes(int depth, int channels, std::uint32_t seed) {
  const int codes = depth == CV_8U ? 256 : 65536;
  const int width = 256, height = (codes + width - 1) / width + 64;
  cv::Mat m(height, width, CV_MAKETYPE(depth, channels));
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> any(0, codes - 1);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      for (int c = 0; c < channels; ++c) {
        const int i = y * width + x;
        const int code = i < codes ? i : any(rng);
        if (depth == CV_8U)
          m.ptr<std::uint8_t>(y)[x * channels + c] = static_cast<std::uint8_t>(code);
        else
          m.ptr<std::uint16_t>(y)[x * channels + c] = static_cast<std::uint16_t>(code);
      }
  return m;
}

void expect_same_as_direct(const cv::Mat& m, const ImageEncoding& enc, const std::string& name) {
  test::ScratchDir dir("cost_load_grey");
  const auto file = dir.path() / (name + ".png");
  ASSERT_TRUE(cv::imwrite(file.string(), m));
  const GreyImage g = load_grey(file, enc);
  const Direct d = direct_formula(m, enc);
  ASSERT_EQ(g.encoded.size(), d.encoded.size());
  std::size_t code_diff = 0, linear_diff = 0;
  for (std::size_t i = 0; i < d.encoded.size(); ++i) {
    code_diff += g.encoded[i] != d.encoded[i];
    linear_diff += g.linear[i] != d.linear[i];
  }
  EXPECT_EQ(code_diff, 0u) << name << " " << enc.encoding;
  EXPECT_EQ(linear_diff, 0u) << name << " " << enc.encoding;
  // Not a constant image: the codes span the range.
  EXPECT_EQ(*std::max_element(g.encoded.begin(), g.encoded.end()), 255) << name;
  EXPECT_EQ(*std::min_element(g.encoded.begin(), g.encoded.end()), 0) << name;
}

TEST(CostLoadGrey, EightBitCodesMatchTheDirectFormula) {
  for (const char* encoding : {"srgb", "linear"}) {
    ImageEncoding enc;
    enc.encoding = encoding;
    enc.bits = 8;
    expect_same_as_direct(all_codes(CV_8U, 1, 1), enc, "grey8");
    expect_same_as_direct(all_codes(CV_8U, 3, 2), enc, "bgr8");
    expect_same_as_direct(all_codes(CV_8U, 4, 3), enc, "bgra8");
  }
}

TEST(CostLoadGrey, SixteenBitCodesMatchTheDirectFormula) {
  ImageEncoding enc;
  enc.bits = 16;
  enc.encoding = "srgb";
  expect_same_as_direct(all_codes(CV_16U, 1, 4), enc, "grey16");
  expect_same_as_direct(all_codes(CV_16U, 3, 5), enc, "bgr16");
  enc.encoding = "linear";
  expect_same_as_direct(all_codes(CV_16U, 3, 6), enc, "bgr16");
  // A sensor model's 12-bit ADC codes, MSB-aligned, with a black level:
  // negative luminances below it clamp to code 0.
  enc.adc_bits = 12;
  enc.black_level_dn = 64;
  expect_same_as_direct(all_codes(CV_16U, 1, 7), enc, "adc12");
}

}  // namespace
}  // namespace lfsim::calib
