// The dataset as calibration reads it: dataset.json and truth.json through
// lfsim_formats, and image linearisation.
#include "lfsim/calib/dataset.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cstdint>
#include <cmath>
#include <fstream>
#include <memory>
#include <new>
#include <optional>
#include <string>
#include <vector>

#include <OpenImageIO/imageio.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "lfsim/calib/internal/png_reader.h"
#include "lfsim/core/error.h"
#include "lfsim/core/image_header.h"
#include "lfsim/core/limits.h"

namespace lfsim::calib {

namespace fs = std::filesystem;

Dataset load_dataset(const fs::path& folder) {
  Dataset ds = formats::read_dataset(folder);
  // A dataset without markers is a valid file (a rendering, an export), but
  // nothing to calibrate.
  if (ds.markers.empty())
    throw InputError(SourceLocation{(folder / "dataset.json").string(), 0, 0},
                     "markers.tags: expected a non-empty array of tags");
  return ds;
}


ImageSize checked_image_size(const fs::path& path) {
  if (!fs::is_regular_file(path)) throw InputError(path.string() + ": image file not found");
  // OpenEXR and PNG headers are walked by hand first (no decoder allocates on
  // their word); other formats through OpenImageIO's header. 4 bytes a
  // sample: OpenCV's copy plus the linear float and 8-bit copies of load_grey.
  if (const std::optional<ImageHeaderSize> h = check_image_header(path, 4))
    return {static_cast<int>(h->width), static_cast<int>(h->height)};
  std::unique_ptr<OIIO::ImageInput> in = OIIO::ImageInput::open(path.string());
  if (!in) {
    OIIO::geterror();  // cleared: the message below says what was expected
    throw InputError(path.string() + ": cannot read the image header (expected PNG, 8 or 16 bit)");
  }
  const OIIO::ImageSpec& spec = in->spec();
  if (const std::string why = image_size_problem(spec.width, spec.height, spec.nchannels, 4); !why.empty())
    throw InputError(path.string() + ": the image header declares " + why);
  return {spec.width, spec.height};
}

namespace {
// cv::imread of a file whose header was checked; a refusal is an InputError.
cv::Mat imread_checked_header(const fs::path& path, int flags) {
  cv::Mat m;
  try {
    m = cv::imread(path.string(), flags);
  } catch (const cv::Exception& e) {
    throw InputError(path.string() + ": cannot read the image: " + e.err);
  }
  if (m.empty()) throw InputError(path.string() + ": cannot read the image (expected PNG, 8 or 16 bit)");
  return m;
}

// The fast PNG decoder's reading of `path`: only a PNG of at most 1 GiB is
// read whole; anything else, or a failed allocation, is nothing (OpenCV
// then decodes it).
std::optional<cv::Mat> decode_png_file_fast(const fs::path& path) {
  constexpr std::uintmax_t kLargestRead = std::uintmax_t{1} << 30;
  std::error_code ec;
  const std::uintmax_t size = fs::file_size(path, ec);
  if (ec || size < 8 || size > kLargestRead) return std::nullopt;
  std::ifstream in(path, std::ios::binary);
  unsigned char signature[8] = {};
  if (!in.read(reinterpret_cast<char*>(signature), 8) || signature[0] != 0x89 || signature[1] != 'P')
    return std::nullopt;
  try {
    std::vector<unsigned char> bytes(static_cast<std::size_t>(size));
    std::copy(signature, signature + 8, bytes.begin());
    if (!in.read(reinterpret_cast<char*>(bytes.data()) + 8, static_cast<std::streamsize>(bytes.size() - 8)))
      return std::nullopt;
    return decode_png_fast(bytes.data(), bytes.size());
  } catch (const std::bad_alloc&) {
    return std::nullopt;
  }
}

// The decode of read_dataset_image after the header check: the fast PNG
// decoder for the files it covers, OpenCV's for the others (the same pixels).
cv::Mat decode_dataset_image(const fs::path& path) {
  std::optional<cv::Mat> fast = decode_png_file_fast(path);
  cv::Mat m = fast ? std::move(*fast) : imread_checked_header(path, cv::IMREAD_UNCHANGED);
  check_decoded_image(m, path);
  return m;
}
}  // namespace

cv::Mat read_image_checked(const fs::path& path, int flags) {
  checked_image_size(path);  // before OpenCV decodes what the header asks for
  return imread_checked_header(path, flags);
}

void check_decoded_image(const cv::Mat& m, const fs::path& path) {
  if (m.depth() != CV_8U && m.depth() != CV_16U)
    throw InputError(path.string() + ": expected an 8- or 16-bit image");
  const int ch = m.channels();
  if (ch != 1 && ch != 3 && ch != 4)
    throw InputError(path.string() + ": expected a grey, RGB or RGBA image, got " + std::to_string(ch) + " channels");
}

cv::Mat read_dataset_image(const fs::path& path) {
  checked_image_size(path);
  return decode_dataset_image(path);
}

ViewImages::ViewImages(const Dataset& dataset, std::size_t budget_bytes)
    : dataset_(dataset), budget_(budget_bytes), held_(dataset.views.size()) {}

cv::Mat ViewImages::get(std::size_t v) {
  LFSIM_CHECK(v < held_.size());
  if (!held_[v].empty()) return held_[v];
  cv::Mat m = decode_dataset_image(dataset_.views[v].image);
  ++decodes_;
  const std::size_t bytes = m.total() * m.elemSize();
  if (held_bytes_.fetch_add(bytes) + bytes <= budget_)
    held_[v] = m;
  else
    held_bytes_ -= bytes;
  return m;
}

cv::Mat ViewImages::take(std::size_t v) {
  cv::Mat m = get(v);
  if (!held_[v].empty()) {
    held_bytes_ -= m.total() * m.elemSize();
    held_[v].release();
  }
  return m;
}

void ViewImages::release_all() {
  for (cv::Mat& m : held_) m.release();
  held_bytes_ = 0;
}

namespace {
std::string size_text(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }
}  // namespace

ImageSize check_image_sizes(const Dataset& ds) {
  const std::string manifest = (ds.root / "dataset.json").string();
  std::optional<ImageSize> first;
  for (const ViewInfo& v : ds.views) {
    const ImageSize s = checked_image_size(v.image);
    if (ds.camera) {
      if (s.width != ds.camera->width || s.height != ds.camera->height)
        throw InputError(SourceLocation{manifest, 0, 0},
                         std::string(s.width != ds.camera->width ? "camera.width" : "camera.height") +
                             ": the camera is declared " + size_text(ds.camera->width, ds.camera->height) +
                             " px (camera.width x camera.height) but " + v.file + " (view " + v.name + ") is " +
                             size_text(s.width, s.height) + " px; the declared camera must be the images' camera");
    } else if (!first) {
      first = s;
    } else if (s.width != first->width || s.height != first->height) {
      throw InputError(SourceLocation{manifest, 0, 0},
                       "views: " + v.file + " (view " + v.name + ") is " + size_text(s.width, s.height) + " px but " +
                           ds.views.front().file + " is " + size_text(first->width, first->height) +
                           " px; every view of one camera must have the same size");
    }
  }
  if (ds.camera) return {ds.camera->width, ds.camera->height};
  return first.value_or(ImageSize{});
}

// ---------------------------------------------------------------------------
// Images

double srgb_to_linear(double e) { return e <= 0.04045 ? e / 12.92 : std::pow((e + 0.055) / 1.055, 2.4); }

namespace {

// The detector's 8-bit code of a linear luminance: L re-encoded the way the
// file is encoded.
std::uint8_t encode8(double L, bool srgb) {
  const double e = std::clamp(L, 0.0, 1.0);
  const double enc8 = srgb ? (e <= 0.0031308 ? 12.92 * e : 1.055 * std::pow(e, 1 / 2.4) - 0.055) : e;
  return static_cast<std::uint8_t>(std::lround(255.0 * enc8));
}

// encode8 without a pow per pixel, to the bit: code k is reached at t[k],
// the smallest double with encode8(t[k]) >= k, found by bisection over the
// ordered bit patterns of the doubles in [0, 1] (encode8 is monotonic). A
// luminance within kGuard of a threshold is encoded directly, so no
// rounding in pow near a threshold can make the two differ. The luminances
// in (0, 1) are split into kBuckets equal buckets (L * kBuckets is exact): a
// bucket without a threshold within kGuard holds its one code, the few
// others (-1) search the thresholds.
class Encoder8 {
 public:
  explicit Encoder8(bool srgb) : srgb_(srgb) {
    t_[0] = -HUGE_VAL;
    t_[256] = HUGE_VAL;
    const std::uint64_t one = std::bit_cast<std::uint64_t>(1.0);
    for (int k = 1; k < 256; ++k) {
      std::uint64_t lo = 0, hi = one;  // encode8(lo) < k <= encode8(hi)
      while (hi - lo > 1) {
        const std::uint64_t mid = lo + (hi - lo) / 2;
        (encode8(std::bit_cast<double>(mid), srgb) >= k ? hi : lo) = mid;
      }
      t_[k] = std::bit_cast<double>(hi);
    }
    for (int b = 0; b < kBuckets; ++b) {
      const double lo = static_cast<double>(b) / kBuckets, hi = static_cast<double>(b + 1) / kBuckets;
      const int k = code_of_threshold(lo);
      const bool clean = t_[k + 1] >= hi + kGuard && lo - t_[k] >= kGuard;
      bucket_[b] = static_cast<std::int16_t>(clean ? k : -1);
    }
  }
  std::uint8_t operator()(double L) const {
    if (!(L > 0)) return 0;   // clamped to 0 (L is finite: a table value)
    if (L >= 1) return 255;   // clamped to 1
    const int b = bucket_[static_cast<std::size_t>(L * kBuckets)];
    if (b >= 0) return static_cast<std::uint8_t>(b);
    const int k = code_of_threshold(L);
    if ((k < 255 && t_[k + 1] - L < kGuard) || (k > 0 && L - t_[k] < kGuard)) return encode8(L, srgb_);
    return static_cast<std::uint8_t>(k);
  }

 private:
  static constexpr double kGuard = 1e-12;
  static constexpr int kBuckets = 1 << 14;
  // The number of thresholds t[1..255] at or below L.
  int code_of_threshold(double L) const {
    return static_cast<int>(std::upper_bound(t_.begin() + 1, t_.begin() + 256, L) - t_.begin()) - 1;
  }
  bool srgb_;
  std::array<double, 257> t_;
  std::array<std::int16_t, kBuckets> bucket_;
};

const Encoder8& encoder8(bool srgb) {
  static const Encoder8 srgb_encoder(true), linear_encoder(false);
  return srgb ? srgb_encoder : linear_encoder;
}

// Luminance (Rec. 709) in linear light of each pixel of m (grey, BGR or
// BGRA; T the sample type) through the code table `lut`, into g.
template <typename T>
void linearise_into(const cv::Mat& m, const std::vector<float>& lut, const Encoder8& encode, GreyImage& g) {
  const int ch = m.channels();
  for (int y = 0; y < g.height; ++y) {
    const T* row = m.ptr<T>(y);
    float* lin = g.linear.data() + static_cast<std::size_t>(y) * g.width;
    std::uint8_t* enc = g.encoded.data() + static_cast<std::size_t>(y) * g.width;
    for (int x = 0; x < g.width; ++x) {
      const T* p = row + static_cast<std::size_t>(x) * ch;
      // OpenCV stores BGR.
      const double L = ch == 1 ? double{lut[p[0]]}
                               : 0.2126 * double{lut[p[2]]} + 0.7152 * double{lut[p[1]]} + 0.0722 * double{lut[p[0]]};
      lin[x] = static_cast<float>(L);
      enc[x] = encode(L);
    }
  }
}
}  // namespace

GreyImage load_grey(const fs::path& path, const ImageEncoding& enc) {
  return grey_image(read_dataset_image(path), enc, path);
}

GreyImage grey_image(const cv::Mat& m, const ImageEncoding& enc, const fs::path& path) {
  // "auto" is resolved by calibrate (encoding_check.h) before any image is linearised.
  LFSIM_CHECK(enc.encoding == "srgb" || enc.encoding == "linear");
  check_decoded_image(m, path);
  const int file_bits = m.depth() == CV_8U ? 8 : 16;
  if (file_bits != enc.bits)
    throw InputError(path.string() + ": dataset.json says images.bits = " + std::to_string(enc.bits) +
                     ", the file has " + std::to_string(file_bits) + " bits");

  // Code value -> linear intensity, one table for every code.
  const double code_max = std::ldexp(1.0, file_bits) - 1.0;
  std::vector<float> lut(static_cast<std::size_t>(code_max) + 1);
  for (std::size_t c = 0; c < lut.size(); ++c) {
    double v;
    if (enc.encoding == "srgb") {
      v = srgb_to_linear(c / code_max);
    } else if (enc.adc_bits > 0) {
      // Linear sensor-model images keep ADC codes MSB-aligned, black level included.
      const double dn = std::ldexp(static_cast<double>(c), enc.adc_bits - file_bits);
      const double max_dn = std::ldexp(1.0, enc.adc_bits) - 1.0;
      v = (dn - enc.black_level_dn) / (max_dn - enc.black_level_dn);
    } else {
      v = c / code_max;
    }
    lut[c] = static_cast<float>(v);
  }

  GreyImage g;
  g.width = m.cols;
  g.height = m.rows;
  const std::size_t n = static_cast<std::size_t>(g.width) * g.height;
  g.linear.resize(n);
  g.encoded.resize(n);
  // Luminance (Rec. 709) in linear light; the detector's 8-bit copy re-encodes
  // it the way the file is encoded.
  const Encoder8& encode = encoder8(enc.encoding == "srgb");
  if (file_bits == 8)
    linearise_into<std::uint8_t>(m, lut, encode, g);
  else
    linearise_into<std::uint16_t>(m, lut, encode, g);
  return g;
}

// ---------------------------------------------------------------------------
// truth.json

std::optional<Truth> load_truth(const fs::path& folder) { return formats::read_truth(folder); }

}  // namespace lfsim::calib
