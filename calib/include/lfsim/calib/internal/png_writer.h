// A fast lossless PNG encoder for the overlay images (docs/calibration.md
// "Cost"): 8-bit RGB, no interlace, filter type None on every row, the zlib
// stream compressed by libdeflate. Measured on the 1280x960 overlays of a
// rendered capture (noisy): 22 ms and 1.58 MB a view against 38 ms and 2.38 MB
// for cv::imencode's default (zlib level 1, Z_RLE, libpng's adaptive
// filters); the PNG filters only helped on smooth images, and there by 10 %.
// The bytes depend on the pixels and the level only (the same whatever the
// thread count).
//
// Internal interface of lfsim_calib (output.cpp and tests/calib); not part
// of the library's public API.
#pragma once

#include <vector>

#include <opencv2/core.hpp>

namespace lfsim::calib {

// The PNG file of an 8-bit, 3-channel image in OpenCV's BGR order; `level`
// is libdeflate's compression level (0 stored, 1 fastest, 12 smallest).
std::vector<unsigned char> encode_png_bgr8(const cv::Mat& bgr, int level = 1);

}  // namespace lfsim::calib
