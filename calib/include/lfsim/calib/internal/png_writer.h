// A fast lossless PNG encoder for the overlay images (docs/calibration.md
// "Cost"): 8-bit palette indices, no interlace, filter type None on every
// row, the zlib stream made by libdeflate at the level asked for. An
// overlay is a grey photo with a few colours of marks, so one byte a pixel
// holds it exactly. The overlays are stored (level 0): on the 1280x960
// views of a rendered capture (noisy) 2.1 ms and 1.23 MB a view, against
// 13.9 ms and 0.84 MB at level 1. The bytes depend on the pixels, the
// palette and the level only (the same whatever the thread count).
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
