// The fast PNG decoder of dataset images (internal/png_reader.h) against
// OpenCV's (libpng): the very same matrix for every file it decodes, among
// them files written by OpenCV (libpng's adaptive filters at several levels
// and strategies) and files built here row by row with each of the five
// filter types on every row and pixel width; and nothing for the files it
// leaves to OpenCV (interlaced, palette, tRNS, unknown or misplaced chunks,
// a bad CRC, a cut or damaged stream, a small zlib window), so that those
// decode and fail exactly as before.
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

#include "hostile_input.h"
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
using lfsim::test::crc32;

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

// A PNG built here from raw rows (`bpp` bytes a pixel, as the header's
// colour type and depth say) with row y filtered by type (y + shift) % 5,
// its stream in stored deflate blocks, `extra` chunks before IDAT.
struct Built {
  std::vector<Bytes> rows;
  int width = 0, colour = 2, depth = 8, bpp = 3, shift = 0, interlace = 0;
  std::vector<std::pair<std::string, Bytes>> extra;
};

Bytes ihdr_of(const Built& b) {
  Bytes ihdr;
  put32(ihdr, static_cast<std::uint32_t>(b.width));
  put32(ihdr, static_cast<std::uint32_t>(b.rows.size()));
  ihdr.insert(ihdr.end(), {static_cast<unsigned char>(b.depth), static_cast<unsigned char>(b.colour), 0, 0,
                           static_cast<unsigned char>(b.interlace)});
  return ihdr;
}

Bytes filtered_stream(const Built& b) {
  const std::size_t bpp = static_cast<std::size_t>(b.bpp), n = b.rows[0].size();
  Bytes raw;
  for (std::size_t y = 0; y < b.rows.size(); ++y) {
    const int type = static_cast<int>((y + static_cast<std::size_t>(b.shift)) % 5);
    raw.push_back(static_cast<unsigned char>(type));
    for (std::size_t i = 0; i < n; ++i) {
      const int x = b.rows[y][i], l = i >= bpp ? b.rows[y][i - bpp] : 0, u = y > 0 ? b.rows[y - 1][i] : 0;
      const int ul = (y > 0 && i >= bpp) ? b.rows[y - 1][i - bpp] : 0;
      const int pred = type == 0 ? 0 : type == 1 ? l : type == 2 ? u : type == 3 ? (l + u) / 2 : paeth(l, u, ul);
      raw.push_back(static_cast<unsigned char>((x - pred) & 0xFF));
    }
  }
  return zlib_stored(raw);
}

Bytes signature() { return {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'}; }

Bytes build(const Built& b) {
  Bytes out = signature();
  put_chunk(out, "IHDR", ihdr_of(b));
  for (const auto& [type, body] : b.extra) put_chunk(out, type, body);
  put_chunk(out, "IDAT", filtered_stream(b));
  put_chunk(out, "IEND", {});
  return out;
}

Built random_image(int width, int height, int colour, int depth, std::uint64_t seed) {
  const int channels = colour == 0 ? 1 : colour == 2 ? 3 : 4;
  Built b;
  b.width = width, b.colour = colour, b.depth = depth, b.bpp = channels * depth / 8;
  cv::RNG rng(seed);
  b.rows.assign(static_cast<std::size_t>(height), Bytes(static_cast<std::size_t>(b.bpp * width)));
  for (Bytes& r : b.rows)
    for (unsigned char& v : r) v = static_cast<unsigned char>(rng.uniform(0, 256));
  return b;
}

TEST(PngReader, EveryFilterTypeOnEveryRowAndPixelWidthAsLibpngUndoesIt) {
  // Pixel widths 1, 2 (grey 8 and 16 bit), 3, 6 (RGB), 4, 8 (RGBA); every
  // filter type on the first row (no prior row) by the shift.
  for (const int colour : {0, 2, 6})
    for (const int depth : {8, 16})
      for (const int width : {1, 2, 17})
        for (int shift = 0; shift < 5; ++shift) {
          Built b = random_image(width, 7, colour, depth, 40 + width + 7 * shift);
          b.shift = shift;
          const std::string what = "colour type " + std::to_string(colour) + ", depth " + std::to_string(depth) +
                                   ", width " + std::to_string(width) + ", shift " + std::to_string(shift);
          expect_same(build(b), what);
          // Ancillary chunks (gAMA, sBIT, a text) and a suggested palette (in colour) do not change the pixels.
          b.extra = {{"gAMA", {0, 0, 0xB1, 0x8F}}, {"tEXt", {'a', 0, 'b'}}};
          if (colour != 0) b.extra.push_back({"PLTE", {1, 2, 3, 4, 5, 6}});
          if (colour == 2 && depth == 8) b.extra.push_back({"sBIT", {5, 6, 5}});
          expect_same(build(b), "with ancillary chunks, " + what);
        }
  // A chunk after IEND is not read, by libpng or here.
  const Built b = random_image(9, 7, 2, 8, 3);
  Bytes tail = build(b);
  put_chunk(tail, "tEXt", {'x', 0, 'y'});
  expect_same(tail, "a chunk after IEND");
}

TEST(PngReader, LeavesOtherFilesToOpenCv) {
  auto fast = [](const Bytes& png) { return decode_png_fast(png.data(), png.size()).has_value(); };
  const Built base = random_image(9, 7, 2, 8, 5);
  ASSERT_TRUE(fast(build(base)));
  Built b = base;
  b.interlace = 1;
  EXPECT_FALSE(fast(build(b))) << "interlaced";
  b = base;
  b.extra = {{"tRNS", {0, 1, 0, 2, 0, 3}}};
  EXPECT_FALSE(fast(build(b))) << "tRNS";
  b.extra = {{"ABCD", {1}}};
  EXPECT_FALSE(fast(build(b))) << "an unknown critical chunk";
  b.extra = {{"PLTE", {1, 2, 3}}, {"PLTE", {1, 2, 3}}};
  EXPECT_FALSE(fast(build(b))) << "two PLTE chunks";
  b.extra = {{"a1bc", {1}}};
  EXPECT_FALSE(fast(build(b))) << "a chunk name that is not four letters";
  b.extra = {{"IHDR", ihdr_of(base)}};
  EXPECT_FALSE(fast(build(b))) << "two IHDR chunks";
  {
    Bytes png = signature();
    put_chunk(png, "tEXt", {'a', 0, 'b'});
    put_chunk(png, "IHDR", ihdr_of(base));
    put_chunk(png, "IDAT", filtered_stream(base));
    put_chunk(png, "IEND", {});
    EXPECT_FALSE(fast(png)) << "IHDR not first";
  }
  {
    const Bytes z = filtered_stream(base);
    const std::size_t half = z.size() / 2;
    Bytes png = signature();
    put_chunk(png, "IHDR", ihdr_of(base));
    put_chunk(png, "IDAT", Bytes(z.begin(), z.begin() + static_cast<long>(half)));
    put_chunk(png, "tEXt", {'a', 0, 'b'});
    put_chunk(png, "IDAT", Bytes(z.begin() + static_cast<long>(half), z.end()));
    put_chunk(png, "IEND", {});
    EXPECT_FALSE(fast(png)) << "the IDAT chunks split by another chunk";
    Bytes empty_first = signature();
    put_chunk(empty_first, "IHDR", ihdr_of(base));
    put_chunk(empty_first, "IDAT", {});
    put_chunk(empty_first, "tEXt", {'a', 0, 'b'});
    put_chunk(empty_first, "IDAT", z);
    put_chunk(empty_first, "IEND", {});
    EXPECT_FALSE(fast(empty_first)) << "an empty IDAT, then another chunk, then the data";
    Bytes none = signature();
    put_chunk(none, "IHDR", ihdr_of(base));
    put_chunk(none, "IEND", {});
    EXPECT_FALSE(fast(none)) << "no IDAT";
    // A window smaller than the data (30 KB of rows).
    const Built wide = random_image(200, 50, 2, 8, 6);
    Bytes small_window = signature();
    Bytes z2 = filtered_stream(wide);
    z2[0] = 0x48;  // an 8 KiB window
    z2[1] = 0x0D;  // the header's check bits: 0x480D % 31 == 0
    put_chunk(small_window, "IHDR", ihdr_of(wide));
    put_chunk(small_window, "IDAT", z2);
    put_chunk(small_window, "IEND", {});
    EXPECT_FALSE(fast(small_window)) << "a window smaller than the data";
  }
  // A palette image (the overlays' writer).
  cv::Mat idx(5, 6, CV_8UC1, cv::Scalar(1));
  EXPECT_FALSE(fast(encode_png_indexed8(idx, {{0, 0, 0}, {9, 9, 9}}))) << "palette";
  // A wrong CRC, a damaged stream (its CRC made right), a cut file, no signature.
  const Bytes good = build(base);
  Bytes bad_crc = good;
  bad_crc[bad_crc.size() - 12 - 1] ^= 1;  // the last byte of IDAT's CRC
  EXPECT_FALSE(fast(bad_crc)) << "a wrong CRC";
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
