// Fast PNG decoder of the common dataset images (internal/png_reader.h).
// The container is the PNG specification's: the signature, IHDR first,
// chunks each with its CRC-32, the IDAT chunks' zlib stream, IEND. Any file
// outside the subset it decodes is left to OpenCV.
#include "lfsim/calib/internal/png_reader.h"

#include <algorithm>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <vector>

#include <libdeflate.h>
#include <opencv2/imgproc.hpp>

namespace lfsim::calib {

namespace {

std::uint32_t be32(const unsigned char* p) {
  return std::uint32_t{p[0]} << 24 | std::uint32_t{p[1]} << 16 | std::uint32_t{p[2]} << 8 | std::uint32_t{p[3]};
}

struct DecompressorDeleter {
  void operator()(libdeflate_decompressor* d) const { libdeflate_free_decompressor(d); }
};

int paeth(int a, int b, int c) {
  const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  if (pa <= pb && pa <= pc) return a;
  return pb <= pc ? b : c;
}

// Undoes the filter of each row in place (`rows`: filter byte, then the
// row's bytes); false for an unknown filter type. The first pixel of a row
// has no left neighbour and the first row no prior one (zeros).
bool unfilter(unsigned char* rows, std::size_t height, std::size_t row_bytes, std::size_t bpp) {
  std::vector<unsigned char> zeros(row_bytes, 0);
  const unsigned char* up = zeros.data();
  for (std::size_t y = 0; y < height; ++y) {
    unsigned char* f = rows + y * (row_bytes + 1);
    unsigned char* r = f + 1;
    const std::size_t head = std::min(bpp, row_bytes);
    switch (*f) {
      case 0:
        break;
      case 1:
        for (std::size_t i = bpp; i < row_bytes; ++i) r[i] = static_cast<unsigned char>(r[i] + r[i - bpp]);
        break;
      case 2:
        for (std::size_t i = 0; i < row_bytes; ++i) r[i] = static_cast<unsigned char>(r[i] + up[i]);
        break;
      case 3:
        for (std::size_t i = 0; i < head; ++i) r[i] = static_cast<unsigned char>(r[i] + (up[i] >> 1));
        for (std::size_t i = bpp; i < row_bytes; ++i)
          r[i] = static_cast<unsigned char>(r[i] + ((r[i - bpp] + up[i]) >> 1));
        break;
      case 4:
        for (std::size_t i = 0; i < head; ++i) r[i] = static_cast<unsigned char>(r[i] + up[i]);  // paeth(0, b, 0) = b
        for (std::size_t i = bpp; i < row_bytes; ++i)
          r[i] = static_cast<unsigned char>(r[i] + paeth(r[i - bpp], up[i], up[i - bpp]));
        break;
      default:
        return false;
    }
    up = r;
  }
  return true;
}

}  // namespace

std::optional<cv::Mat> decode_png_fast(const unsigned char* data, std::size_t size) {
  static const unsigned char kSignature[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1a, '\n'};
  if (size < 8 + 25 || std::memcmp(data, kSignature, 8) != 0) return std::nullopt;
  std::uint32_t width = 0, height = 0;
  int depth = 0, colour = -1;
  std::vector<unsigned char> z;
  bool seen_ihdr = false, seen_iend = false, seen_plte = false, seen_idat = false, idat_ended = false;
  for (std::size_t at = 8; at < size && !seen_iend;) {
    if (size - at < 12) return std::nullopt;
    const std::uint32_t len = be32(data + at);
    if (len > 0x7FFFFFFFu || len > size - at - 12) return std::nullopt;  // libpng's limit, then the file's
    const unsigned char* type = data + at + 4;
    const unsigned char* body = type + 4;
    for (int k = 0; k < 4; ++k)
      if (!((type[k] >= 'A' && type[k] <= 'Z') || (type[k] >= 'a' && type[k] <= 'z'))) return std::nullopt;
    if (libdeflate_crc32(0, type, len + 4) != be32(body + len)) return std::nullopt;
    const bool is_idat = std::memcmp(type, "IDAT", 4) == 0;
    if (seen_idat && !is_idat) idat_ended = true;
    const bool critical = (type[0] & 0x20) == 0;
    if (std::memcmp(type, "IHDR", 4) == 0) {
      if (seen_ihdr || at != 8 || len != 13) return std::nullopt;
      seen_ihdr = true;
      width = be32(body);
      height = be32(body + 4);
      depth = body[8];
      colour = body[9];
      if (body[10] != 0 || body[11] != 0 || body[12] != 0) return std::nullopt;  // deflate, filter 0, no interlace
    } else if (!seen_ihdr) {
      return std::nullopt;
    } else if (is_idat) {
      if (idat_ended) return std::nullopt;  // the IDAT chunks must follow each other
      seen_idat = true;
      z.insert(z.end(), body, body + len);
    } else if (std::memcmp(type, "IEND", 4) == 0) {
      seen_iend = true;
    } else if (std::memcmp(type, "tRNS", 4) == 0) {
      return std::nullopt;  // OpenCV gives such an image an alpha channel
    } else if (std::memcmp(type, "PLTE", 4) == 0) {
      if (seen_plte || seen_idat) return std::nullopt;  // libpng refuses a second one, or one after the data
      seen_plte = true;  // a suggested palette (or, in a grey file, ignored): the pixels do not use it
    } else if (critical) {
      return std::nullopt;  // a critical chunk this decoder does not know
    }
    at += 12 + std::size_t{len};
  }
  if (!seen_iend || z.size() < 2 || (z[0] & 0x0F) != 8 || (z[0] >> 4) > 7) return std::nullopt;
  const int channels = colour == 0 ? 1 : colour == 2 ? 3 : colour == 6 ? 4 : 0;
  if (channels == 0 || (depth != 8 && depth != 16)) return std::nullopt;
  if (width == 0 || height == 0 || width > (1u << 16) || height > (1u << 16)) return std::nullopt;
  const std::size_t bytes = static_cast<std::size_t>(depth / 8);
  const std::size_t bpp = bytes * static_cast<std::size_t>(channels);
  const std::size_t row_bytes = bpp * width;
  if ((row_bytes + 1) * height > (std::size_t{1} << 31)) return std::nullopt;
  std::vector<unsigned char> raw((row_bytes + 1) * height);
  // libpng inflates within the window the zlib header declares; libdeflate
  // ignores it. A window below 32 KiB is only taken when it spans all the
  // data (writers shrink it so for small images): then no distance can exceed it.
  if (const std::size_t window = std::size_t{1} << ((z[0] >> 4) + 8); window < (1u << 15) && raw.size() > window)
    return std::nullopt;
  const std::unique_ptr<libdeflate_decompressor, DecompressorDeleter> d(libdeflate_alloc_decompressor());
  if (!d) return std::nullopt;
  // With no size returned, the stream must inflate to exactly the rows declared.
  if (libdeflate_zlib_decompress(d.get(), z.data(), z.size(), raw.data(), raw.size(), nullptr) != LIBDEFLATE_SUCCESS)
    return std::nullopt;
  if (!unfilter(raw.data(), height, row_bytes, bpp)) return std::nullopt;

  cv::Mat m;
  if (depth == 8) {
    // The rows in place (each after its filter byte), reordered by OpenCV.
    const cv::Mat rows(static_cast<int>(height), static_cast<int>(width), CV_8UC(channels), raw.data() + 1,
                       row_bytes + 1);
    if (channels == 1)
      rows.copyTo(m);
    else
      cv::cvtColor(rows, m, channels == 3 ? cv::COLOR_RGB2BGR : cv::COLOR_RGBA2BGRA);
    return m;
  }
  // 16 bit: big-endian samples to native ones, in OpenCV's order B, G, R (, A).
  m.create(static_cast<int>(height), static_cast<int>(width), CV_16UC(channels));
  const int order[4] = {channels >= 3 ? 2 : 0, 1, 0, 3};
  for (std::size_t y = 0; y < height; ++y) {
    const unsigned char* src = raw.data() + y * (row_bytes + 1) + 1;
    std::uint16_t* dst = m.ptr<std::uint16_t>(static_cast<int>(y));
    for (std::size_t x = 0; x < width; ++x, src += 2 * channels, dst += channels)
      for (int c = 0; c < channels; ++c) {
        const int k = order[c];
        dst[c] = static_cast<std::uint16_t>(src[2 * k] << 8 | src[2 * k + 1]);
      }
  }
  return m;
}

}  // namespace lfsim::calib
