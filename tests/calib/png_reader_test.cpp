// The fast PNG decoder of dataset images (internal/png_reader.h) against
// OpenCV's (libpng): the very same matrix for every file it decodes, among
// them files written by OpenCV (libpng's adaptive filters at several levels
// and strategies) and files built here row by row with each of the five
// filter types; and nothing for the files it leaves to OpenCV (interlaced,
// palette, tRNS, an unknown critical chunk, a bad CRC, a cut or damaged
// stream), so that those decode and fail exactly as before.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "lfsim/calib/internal/png_reader.h"
#include "lfsim/calib/internal/png_writer.h"

namespace lfsim::calib {
namespace {

using Bytes = std::vector<unsigned char>;

// Smooth ramps under noise, so that libpng's filter heuristics pick
// different filters on different rows.
cv::Mat test_image(int rows, int cols, int type, std::uint64_t seed) {
  cv::Mat m(rows, cols, type);
  cv::RNG rng(seed);
  const int channels = CV_MAT_CN(type);
  const double top = CV_MAT_DEPTH(type) == CV_16U ? 65535 : 255;
  for (int y = 0; y < rows; ++y)
    for (int x = 0; x < cols; ++x)
      for (int c = 0; c < channels; ++c) {
        const double ramp = top * (0.5 + 0.4 * std::sin(0.05 * x + 0.07 * y + c));
        const double v = y % 3 == 0 ? rng.uniform(0.0, top) : ramp + rng.gaussian(top * 0.01);
        const double clamped = std::min(top, std::max(0.0, v));
        if (CV_MAT_DEPTH(type) == CV_16U)
          m.ptr<std::uint16_t>(y)[x * channels + c] = static_cast<std::uint16_t>(clamped);
        else
          m.ptr<std::uint8_t>(y)[x * channels + c] = static_cast<std::uint8_t>(clamped);
      }
  return m;
}

void expect_same(const Bytes& png, const std::string& what) {
  const cv::Mat ref = cv::imdecode(png, cv::IMREAD_UNCHANGED);
  ASSERT_FALSE(ref.empty()) << what;
  const std::optional<cv::Mat> fast = decode_png_fast(png.data(), png.size());
  ASSERT_TRUE(fast.has_value()) << what;
  ASSERT_EQ(fast->type(), ref.type()) << what;
  ASSERT_EQ(fast->size(), ref.size()) << what;
  EXPECT_EQ(cv::norm(*fast, ref, cv::NORM_INF), 0.0) << what;
}

TEST(PngReader, SameAsOpenCvOnOpenCvsFiles) {
  for (const int depth : {CV_8U, CV_16U})
    for (const int channels : {1, 3, 4})
      for (const cv::Size size : {cv::Size(1, 1), cv::Size(37, 23), cv::Size(301, 200)})
        for (const int level : {0, 1, 9})
          for (const int strategy : {cv::IMWRITE_PNG_STRATEGY_DEFAULT, cv::IMWRITE_PNG_STRATEGY_FILTERED,
                                     cv::IMWRITE_PNG_STRATEGY_RLE}) {
            const cv::Mat im = test_image(size.height, size.width, CV_MAKETYPE(depth, channels), 3 + size.area());
            Bytes png;
            ASSERT_TRUE(cv::imencode(".png", im, png,
                                     {cv::IMWRITE_PNG_COMPRESSION, level, cv::IMWRITE_PNG_STRATEGY, strategy}));
            expect_same(png, "depth " + std::to_string(depth) + ", " + std::to_string(channels) + " channels, " +
                                 std::to_string(size.width) + "x" + std::to_string(size.height) + ", level " +
                                 std::to_string(level) + ", strategy " + std::to_string(strategy));
          }
}

// A PNG built here: a chosen filter type on each row, stored (uncompressed)
// deflate blocks, optional extra chunks before IDAT.
std::uint32_t crc32(const unsigned char* p, std::size_t n) {
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < n; ++i) {
    c ^= p[i];
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xEDB88320u & (0u - (c & 1u)));
  }
  return c ^ 0xFFFFFFFFu;
}

void put32(Bytes& out, std::uint32_t v) {
  for (int s = 24; s >= 0; s -= 8) out.push_back(static_cast<unsigned char>(v >> s));
}

void put_chunk(Bytes& out, const std::string& type, const Bytes& body) {
  put32(out, static_cast<std::uint32_t>(body.size()));
  const std::size_t start = out.size();
  out.insert(out.end(), type.begin(), type.end());
  out.insert(out.end(), body.begin(), body.end());
  put32(out, crc32(out.data() + start, out.size() - start));
}

Bytes zlib_stored(const Bytes& raw) {
  Bytes z = {0x78, 0x01};
  std::size_t at = 0;
  do {
    const std::size_t n = std::min<std::size_t>(65535, raw.size() - at);
    z.push_back(at + n == raw.size() ? 1 : 0);
    z.push_back(static_cast<unsigned char>(n & 0xFF));
    z.push_back(static_cast<unsigned char>(n >> 8));
    z.push_back(static_cast<unsigned char>(~n & 0xFF));
    z.push_back(static_cast<unsigned char>((~n >> 8) & 0xFF));
    z.insert(z.end(), raw.begin() + static_cast<long>(at), raw.begin() + static_cast<long>(at + n));
    at += n;
  } while (at < raw.size());
  std::uint32_t a = 1, b = 0;
  for (unsigned char c : raw) a = (a + c) % 65521, b = (b + a) % 65521;
  put32(z, b << 16 | a);
  return z;
}

int paeth(int a, int b, int c) {
  const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  return pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
}

// 8-bit RGB `rgb_rows` (R, G, B per pixel) with row y filtered by type y % 5.
Bytes filtered_png(const std::vector<Bytes>& rgb_rows, int width, const std::vector<std::pair<std::string, Bytes>>& extra,
                   int interlace = 0) {
  const std::size_t bpp = 3, n = rgb_rows[0].size();
  Bytes raw;
  for (std::size_t y = 0; y < rgb_rows.size(); ++y) {
    const int type = static_cast<int>(y % 5);
    raw.push_back(static_cast<unsigned char>(type));
    for (std::size_t i = 0; i < n; ++i) {
      const int x = rgb_rows[y][i], a = i >= bpp ? rgb_rows[y][i - bpp] : 0, b = y > 0 ? rgb_rows[y - 1][i] : 0;
      const int c = (y > 0 && i >= bpp) ? rgb_rows[y - 1][i - bpp] : 0;
      const int pred = type == 0 ? 0 : type == 1 ? a : type == 2 ? b : type == 3 ? (a + b) / 2 : paeth(a, b, c);
      raw.push_back(static_cast<unsigned char>((x - pred) & 0xFF));
    }
  }
  Bytes out = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  Bytes ihdr;
  put32(ihdr, static_cast<std::uint32_t>(width));
  put32(ihdr, static_cast<std::uint32_t>(rgb_rows.size()));
  ihdr.insert(ihdr.end(), {8, 2, 0, 0, static_cast<unsigned char>(interlace)});
  put_chunk(out, "IHDR", ihdr);
  for (const auto& [type, body] : extra) put_chunk(out, type, body);
  put_chunk(out, "IDAT", zlib_stored(raw));
  put_chunk(out, "IEND", {});
  return out;
}

std::vector<Bytes> random_rows(int width, int height, std::uint64_t seed) {
  cv::RNG rng(seed);
  std::vector<Bytes> rows(static_cast<std::size_t>(height), Bytes(static_cast<std::size_t>(3 * width)));
  for (Bytes& r : rows)
    for (unsigned char& v : r) v = static_cast<unsigned char>(rng.uniform(0, 256));
  return rows;
}

TEST(PngReader, EveryFilterTypeAsLibpngUndoesIt) {
  for (const int width : {1, 2, 17, 256}) {
    const Bytes png = filtered_png(random_rows(width, 11, 40 + width), width, {});
    expect_same(png, "width " + std::to_string(width));
    // Ancillary chunks (gAMA, a text) and a suggested palette do not change the pixels.
    const Bytes gama = {0, 0, 0xB1, 0x8F};
    const Bytes text = {'a', 0, 'b'};
    const Bytes plte = {1, 2, 3, 4, 5, 6};
    expect_same(filtered_png(random_rows(width, 11, 40 + width), width, {{"gAMA", gama}, {"tEXt", text}, {"PLTE", plte}}),
                "with ancillary chunks, width " + std::to_string(width));
  }
}

TEST(PngReader, LeavesOtherFilesToOpenCv) {
  const std::vector<Bytes> rows = random_rows(9, 7, 5);
  auto fast = [](const Bytes& png) { return decode_png_fast(png.data(), png.size()).has_value(); };
  ASSERT_TRUE(fast(filtered_png(rows, 9, {})));
  EXPECT_FALSE(fast(filtered_png(rows, 9, {}, 1))) << "interlaced";
  EXPECT_FALSE(fast(filtered_png(rows, 9, {{"tRNS", {0, 1, 0, 2, 0, 3}}}))) << "tRNS";
  EXPECT_FALSE(fast(filtered_png(rows, 9, {{"ABCD", {1}}}))) << "an unknown critical chunk";
  // A palette image (the overlays' writer).
  cv::Mat idx(5, 6, CV_8UC1, cv::Scalar(1));
  EXPECT_FALSE(fast(encode_png_indexed8(idx, {{0, 0, 0}, {9, 9, 9}}))) << "palette";
  // A bad CRC, a damaged stream (CRC made right), a cut file, no signature.
  const Bytes good = filtered_png(rows, 9, {});
  Bytes bad_crc = good;
  bad_crc[bad_crc.size() - 20] ^= 1;  // inside the IDAT data
  EXPECT_FALSE(fast(bad_crc));
  Bytes bad_adler = good;
  const std::size_t idat = 8 + 25;  // after the signature and IHDR
  const std::uint32_t len = std::uint32_t{bad_adler[idat]} << 24 | std::uint32_t{bad_adler[idat + 1]} << 16 |
                            std::uint32_t{bad_adler[idat + 2]} << 8 | bad_adler[idat + 3];
  bad_adler[idat + 8 + len - 1] ^= 0x40;  // the stream's Adler-32
  const std::uint32_t crc = crc32(bad_adler.data() + idat + 4, len + 4);
  for (int k = 0; k < 4; ++k) bad_adler[idat + 8 + len + k] = static_cast<unsigned char>(crc >> (24 - 8 * k));
  EXPECT_FALSE(fast(bad_adler)) << "a stream whose checksum is wrong";
  EXPECT_FALSE(fast(Bytes(good.begin(), good.end() - 12))) << "no IEND";
  EXPECT_FALSE(fast(Bytes(good.begin(), good.begin() + 40))) << "cut inside IDAT";
  Bytes no_sig = good;
  no_sig[1] = 'Q';
  EXPECT_FALSE(fast(no_sig));
  EXPECT_FALSE(fast(Bytes{}));
}

}  // namespace
}  // namespace lfsim::calib
