// A fast lossless PNG encoder for the overlay images (docs/calibration.md
// "Cost"): 8-bit palette indices, no interlace, filter type None on every
// row, the zlib stream compressed by libdeflate at level 1. An overlay is a
// grey photo with a few colours of marks, so one byte a pixel holds it
// exactly: on the 1280x960 overlays of a rendered capture (noisy), 0.81 MB
// a view against 1.53 MB (averages over 100 views) for the same writer on
// RGB rows, and the whole overlay 13-18 ms of CPU against 23-31 ms. The
// bytes depend on the pixels, the palette and the level only (the same
// whatever the thread count).
//
// Internal interface of lfsim_calib (output.cpp and tests/calib); not part
// of the library's public API.
#pragma once

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

namespace lfsim::calib {

struct PaletteColour {
  std::uint8_t r, g, b;
};

// The PNG file of an 8-bit, one-channel image of indices into `palette` (at
// most 256 colours; every index must name one); `level` is libdeflate's
// compression level (0 stored, 1 fastest, 12 smallest).
std::vector<unsigned char> encode_png_indexed8(const cv::Mat& indices, const std::vector<PaletteColour>& palette,
                                               int level = 1);

}  // namespace lfsim::calib
