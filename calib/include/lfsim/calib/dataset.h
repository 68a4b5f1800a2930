// A dataset folder as calibration sees it (docs/design.md "Files between
// modules"): dataset.json and truth.json, read by lfsim_formats (the types
// below are formats' own, under calibration's names), and the images,
// linearised here. Works on real captures: everything but the views and the
// tag sizes is optional.
#pragma once

#include <atomic>
#include <cstddef>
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

struct ImageSize {
  int width = 0, height = 0;
};

// Every view's image size, read from its file header (no pixel is decoded),
// against the declared camera (camera.width / camera.height), or, without a
// camera, against the first view's image: one set of intrinsics cannot
// describe images of different sizes. Throws InputError naming dataset.json,
// the key, the image and both sizes; also for an image that cannot be read.
// Returns the (common) size; every header is checked as checked_image_size does.
ImageSize check_image_sizes(const Dataset& dataset);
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
// A dataset image decoded as stored (cv::IMREAD_UNCHANGED): read_image_checked,
// then 8 or 16 bit, grey, RGB or RGBA (BGR(A) in OpenCV's order), else an
// InputError naming the file.
cv::Mat read_dataset_image(const std::filesystem::path& path);
// Throws unless `decoded` is what read_dataset_image accepts (`path` for the message).
void check_decoded_image(const cv::Mat& decoded, const std::filesystem::path& path);
// The sRGB transfer function, encoded value in [0, 1] -> linear.
double srgb_to_linear(double encoded);
// A decoded image (read_dataset_image) linearised with the dataset's encoding
// (black level removed); its bit depth must be images.bits (InputError naming `path`).
GreyImage grey_image(const cv::Mat& decoded, const ImageEncoding& encoding, const std::filesystem::path& path);
// read_dataset_image, then grey_image. Throws InputError naming the file.
GreyImage load_grey(const std::filesystem::path& path, const ImageEncoding& encoding);

// The views' decoded images (read_dataset_image) for one calibrate run, so
// that each file is decoded once: detection (every pass), the encoding check
// and the overlays take them from here. An image is held from its first
// decode until take() or release_all(), up to `budget_bytes` in all; an
// image beyond the budget is decoded again when asked for again (the same
// pixels). The headers must have been checked (check_image_sizes): get()
// does not read them again. get() and take() may run concurrently for
// different views.
class ViewImages {
 public:
  // 1 GiB: 290 decoded 8-bit RGB views of 1280x960.
  static constexpr std::size_t kDefaultBudgetBytes = std::size_t{1} << 30;
  explicit ViewImages(const Dataset& dataset, std::size_t budget_bytes = kDefaultBudgetBytes);
  cv::Mat get(std::size_t view);   // held, or decoded now (and held while within the budget)
  cv::Mat take(std::size_t view);  // get, no longer held afterwards
  void release_all();
  int decodes() const { return decodes_.load(); }  // files decoded so far

 private:
  const Dataset& dataset_;
  std::size_t budget_;
  std::vector<cv::Mat> held_;
  std::atomic<std::size_t> held_bytes_{0};
  std::atomic<int> decodes_{0};
};

// truth.json (read by verify and benchmarks, never by calibrate).
using formats::Truth;
using formats::TruthObservation;
std::optional<Truth> load_truth(const std::filesystem::path& folder);  // nullopt: no truth.json

}  // namespace lfsim::calib
