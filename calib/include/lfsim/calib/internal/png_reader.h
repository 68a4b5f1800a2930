// A fast PNG decoder for the common dataset images (docs/calibration.md
// "Cost"): non-interlaced 8- or 16-bit grey, RGB or RGBA without a tRNS
// chunk, inflated by libdeflate (about twice zlib's speed) and unfiltered
// here. It gives exactly what cv::imread(path, cv::IMREAD_UNCHANGED) gives
// for such a file (BGR or BGRA order, 16-bit samples in native order), and
// nothing for any other file, for a chunk whose CRC-32 does not match or a
// stream that does not inflate to the rows the header declares: the caller
// then decodes with OpenCV, whose result and errors are unchanged.
//
// Internal interface of lfsim_calib (dataset.cpp and tests/calib); not part
// of the library's public API.
#pragma once

#include <cstddef>
#include <optional>

#include <opencv2/core.hpp>

namespace lfsim::calib {

std::optional<cv::Mat> decode_png_fast(const unsigned char* data, std::size_t size);

}  // namespace lfsim::calib
