// PNG writer of the overlays (internal/png_writer.h). The container is the
// PNG specification's (signature, IHDR, PLTE, IDAT, IEND, each chunk with its
// CRC-32); the compression and the checksums are libdeflate's.
#include "lfsim/calib/internal/png_writer.h"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <memory>

#include <libdeflate.h>

#include "lfsim/core/error.h"

namespace lfsim::calib {

namespace {

void put_be32(std::vector<unsigned char>& out, std::uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8) out.push_back(static_cast<unsigned char>(v >> shift));
}

// A chunk: length, type, data, CRC-32 of type and data.
void put_chunk(std::vector<unsigned char>& out, const char (&type)[5], const unsigned char* data, std::size_t n) {
  put_be32(out, static_cast<std::uint32_t>(n));
  const std::size_t start = out.size();
  out.insert(out.end(), type, type + 4);
  if (n > 0) out.insert(out.end(), data, data + n);
  put_be32(out, libdeflate_crc32(0, out.data() + start, n + 4));
}

struct CompressorDeleter {
  void operator()(libdeflate_compressor* c) const { libdeflate_free_compressor(c); }
};

}  // namespace

std::vector<unsigned char> encode_png_indexed8(const cv::Mat& indices, const std::vector<PaletteColour>& palette,
                                               int level) {
  LFSIM_CHECK(indices.type() == CV_8UC1 && !indices.empty());
  LFSIM_CHECK(!palette.empty() && palette.size() <= 256);
  double largest = 0;
  cv::minMaxLoc(indices, nullptr, &largest);
  LFSIM_CHECK(largest < static_cast<double>(palette.size()));  // every index names a colour
  const std::size_t w = static_cast<std::size_t>(indices.cols), h = static_cast<std::size_t>(indices.rows);
  const std::size_t row_bytes = 1 + w;  // filter type byte, then one index per pixel
  std::vector<unsigned char> raw(h * row_bytes);
  for (std::size_t y = 0; y < h; ++y) {
    unsigned char* dst = raw.data() + y * row_bytes;
    dst[0] = 0;  // filter type None
    std::memcpy(dst + 1, indices.ptr<unsigned char>(static_cast<int>(y)), w);
  }
  const std::unique_ptr<libdeflate_compressor, CompressorDeleter> compressor(libdeflate_alloc_compressor(level));
  LFSIM_CHECK(compressor != nullptr);
  std::vector<unsigned char> z(libdeflate_zlib_compress_bound(compressor.get(), raw.size()));
  const std::size_t z_size = libdeflate_zlib_compress(compressor.get(), raw.data(), raw.size(), z.data(), z.size());
  LFSIM_CHECK(z_size > 0);

  constexpr std::size_t kIdatBytes = std::size_t{1} << 20;  // well below the 2^31 - 1 a chunk may hold
  std::vector<unsigned char> out = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  out.reserve(out.size() + 25 + 12 + 3 * palette.size() + z_size + (z_size / kIdatBytes + 1) * 12 + 12);
  std::vector<unsigned char> ihdr;
  put_be32(ihdr, static_cast<std::uint32_t>(w));
  put_be32(ihdr, static_cast<std::uint32_t>(h));
  ihdr.insert(ihdr.end(), {8, 3, 0, 0, 0});  // 8 bit, palette, deflate, adaptive filtering method, no interlace
  put_chunk(out, "IHDR", ihdr.data(), ihdr.size());
  std::vector<unsigned char> plte;
  for (const PaletteColour& c : palette) plte.insert(plte.end(), {c.r, c.g, c.b});
  put_chunk(out, "PLTE", plte.data(), plte.size());
  for (std::size_t at = 0; at < z_size; at += kIdatBytes)
    put_chunk(out, "IDAT", z.data() + at, std::min(kIdatBytes, z_size - at));
  put_chunk(out, "IEND", nullptr, 0);
  return out;
}

}  // namespace lfsim::calib
