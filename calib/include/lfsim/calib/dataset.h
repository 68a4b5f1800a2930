// A dataset folder as calibration sees it (docs/design.md "Files between
// modules"): dataset.json and truth.json, read by lfsim_formats (the types
// below are formats' own, under calibration's names), and the images,
// linearised here. Works on real captures: everything but the views and the
// tag sizes is optional.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <opencv2/core.hpp>

#include "lfsim/calib/types.h"
#include "lfsim/core/camera.h"
#include "lfsim/core/json.h"
#include "lfsim/formats/dataset.h"
#include "lfsim/formats/truth.h"

namespace lfsim::calib {

using formats::Dataset;
using formats::FacetNominal;
using formats::ImageEncoding;
using formats::ViewInfo;

// Throws InputError naming dataset.json and the key for anything malformed.
Dataset load_dataset(const std::filesystem::path& folder);

// Every view's image size, read from its file header (no pixel is decoded),
// against the declared camera (camera.width / camera.height), or, without a
// camera, against the first view's image: one set of intrinsics cannot
// describe images of different sizes. Throws InputError naming dataset.json,
// the key, the image and both sizes; also for an image that cannot be read.
void check_image_sizes(const Dataset& dataset);

struct ImageSize {
  int width = 0, height = 0;
};
// The size an image file's header declares, checked before any decoder reads
// the file: a damaged OpenEXR or PNG header, or one declaring more than
// kMaxImageSamples (core/limits.h, core/image_header.h), is an InputError
// naming the file, the size and the memory it would take. Every read of a
// dataset image (OpenCV or OpenImageIO) calls it first.
ImageSize checked_image_size(const std::filesystem::path& path);
// checked_image_size, then cv::imread(path, flags); an image OpenCV refuses
// (an empty result or a cv::Exception, e.g. a width beyond its own limit) is
// an InputError naming the file.
cv::Mat read_image_checked(const std::filesystem::path& path, int flags);

// A grey image in linear intensity (0 black .. 1 white of the encoding range)
// plus the 8-bit encoded grey the detector sees.
struct GreyImage {
  int width = 0, height = 0;
  std::vector<float> linear;          // row-major
  std::vector<std::uint8_t> encoded;  // row-major, as stored (sRGB or linear), 8 bit
  float at(int x, int y) const { return linear[static_cast<size_t>(y) * width + x]; }
};
// Loads an image (PNG 8/16 bit, grey or RGB), linearises it with the
// dataset's encoding (black level removed). Throws InputError naming the file.
GreyImage load_grey(const std::filesystem::path& path, const ImageEncoding& encoding);

// truth.json (read by verify and benchmarks, never by calibrate).
using formats::Truth;
using formats::TruthObservation;
std::optional<Truth> load_truth(const std::filesystem::path& folder);  // nullopt: no truth.json

}  // namespace lfsim::calib
