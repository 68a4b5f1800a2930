#include "lfsim/render/image_io.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <functional>
#include <unistd.h>

#include <OpenImageIO/imageio.h>

#include "lfsim/core/error.h"
#include "lfsim/core/fault.h"
#include "lfsim/core/image_header.h"
#include "lfsim/core/limits.h"

namespace lfsim::render {

double srgb_to_linear(double v) {
  return v <= 0.04045 ? v / 12.92 : std::pow((v + 0.055) / 1.055, 2.4);
}
double linear_to_srgb(double v) {
  return v <= 0.0031308 ? 12.92 * v : 1.055 * std::pow(v, 1.0 / 2.4) - 0.055;
}

namespace {
std::string lower_extension(const std::filesystem::path& path) {
  std::string ext = path.extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
  return ext;
}

// A hidden name in the destination folder, so the final rename is atomic and
// an interrupted write never leaves a truncated image under the real name.
std::filesystem::path temp_path(const std::filesystem::path& path) {
  const std::filesystem::path dir = path.parent_path().empty() ? std::filesystem::path(".") : path.parent_path();
  return dir / ("." + path.stem().string() + ".tmp" + std::to_string(::getpid()) + lower_extension(path));
}

void rename_into_place(const std::filesystem::path& tmp, const std::filesystem::path& path) {
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    throw InputError(path.string() + ": cannot write the image: " + ec.message());
  }
}

// Writes through `write(out, tmp)` (which opens tmp and writes the pixels,
// returning false on failure) into a temporary file that is renamed into
// place only when complete; on failure the temporary file is removed and the
// error names `path`. The fault points let tests interrupt each step.
void write_atomically(const std::filesystem::path& path,
                      const std::function<bool(OIIO::ImageOutput& out, const std::string& tmp)>& write) {
  const std::filesystem::path tmp = temp_path(path);
  bool ok = false;
  std::string err;
  fault_point("before", path);
  {
    auto out = OIIO::ImageOutput::create(tmp.string());
    if (!out) throw InputError(path.string() + ": cannot create an image writer: " + OIIO::geterror());
    ok = write(*out, tmp.string());
    if (!ok) err = out->geterror();
    ok = out->close() && ok;
  }
  if (!ok) {
    std::error_code ec;
    std::filesystem::remove(tmp, ec);
    throw InputError(path.string() + ": writing the image failed: " + err);
  }
  fault_point("during", path);  // the temporary file is complete, not yet renamed
  rename_into_place(tmp, path);
  fault_point("after", path);
}
}  // namespace

void check_image_path(const std::filesystem::path& path) {
  const std::string ext = lower_extension(path);
  if (ext != ".exr" && ext != ".png")
    throw InputError(path.string() + ": unsupported output extension '" + ext + "'; expected .exr (linear) or .png (sRGB)");
  const std::filesystem::path dir = path.parent_path().empty() ? std::filesystem::path(".") : path.parent_path();
  std::error_code ec;
  if (!std::filesystem::is_directory(dir, ec)) throw InputError(path.string() + ": the folder does not exist");
  if (std::filesystem::is_directory(path, ec)) throw InputError(path.string() + ": is a folder; expected an image file name");
}

// The largest finite half float: larger values would become infinite.
constexpr double kHalfMax = 65504.0;

void write_image(const std::filesystem::path& path, const ImageBuffer& image, bool exr_half) {
  check_image_path(path);
  // No infinity or NaN reaches a file: a sample beyond float's range would
  // be stored as infinity in an EXR and as white in a PNG.
  for (int c = 0; c < static_cast<int>(image.channels.size()); ++c)
    for (int y = 0; y < image.height; ++y)
      for (int x = 0; x < image.width; ++x) {
        const double v = image.at(c, x, y);
        if (!(std::abs(v) <= std::numeric_limits<float>::max()))
          throw InputError(path.string() + ": pixel (" + std::to_string(x) + ", " + std::to_string(y) + ") channel " +
                           image.channels[c] + " is " + std::to_string(v) +
                           ", not a finite float (radiance overflowed?); nothing written");
      }
  const std::string ext = lower_extension(path);
  const int W = image.width, H = image.height;
  write_atomically(path, [&](OIIO::ImageOutput& out, const std::string& tmp) {
    if (ext == ".exr") {
      const int nc = static_cast<int>(image.channels.size());
      OIIO::ImageSpec spec(W, H, nc, exr_half ? OIIO::TypeDesc::HALF : OIIO::TypeDesc::FLOAT);
      spec.channelnames = image.channels;
      spec.attribute("compression", "zip");
      // OpenImageIO's EXR writer stamps the current time (capDate) unless a
      // DateTime is given; a fixed one keeps identical images byte-identical.
      spec.attribute("DateTime", "2000:01:01 00:00:00");
      std::vector<float> px(static_cast<std::size_t>(W) * H * nc);
      for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x)
          for (int c = 0; c < nc; ++c)
            px[(static_cast<std::size_t>(y) * W + x) * nc + c] =
                exr_half ? static_cast<float>(std::clamp(image.at(c, x, y), -kHalfMax, kHalfMax))
                         : static_cast<float>(image.at(c, x, y));
      return out.open(tmp, spec) && out.write_image(OIIO::TypeDesc::FLOAT, px.data());
    }
    // Colour channels sRGB-encoded; alpha, when there is one, linear.
    const int r = image.channel("R"), g = image.channel("G"), b = image.channel("B");
    const int Y = image.channel("Y"), a = image.channel("A");
    std::vector<int> ch;
    if (r >= 0 && g >= 0 && b >= 0) ch = {r, g, b};
    else if (Y >= 0 && image.channel("X") < 0) ch = {Y};
    else
      throw InputError(path.string() + ": PNG holds R, G, B or luminance Y (each optionally with A); write this "
                       "image (" + std::to_string(image.channels.size()) + " channels) as .exr");
    const int ncolour = static_cast<int>(ch.size());
    if (a >= 0) ch.push_back(a);
    const int nc = static_cast<int>(ch.size());
    OIIO::ImageSpec spec(W, H, nc, OIIO::TypeDesc::UINT8);
    spec.attribute("oiio:ColorSpace", "sRGB");
    if (a >= 0) {
      // Stored as given: the colour is the pixel's mean radiance, not to be
      // divided by alpha.
      spec.alpha_channel = nc - 1;
      spec.attribute("oiio:UnassociatedAlpha", 1);
    }
    std::vector<unsigned char> px(static_cast<std::size_t>(W) * H * nc);
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x)
        for (int c = 0; c < nc; ++c) {
          const double lin = std::max(0.0, image.at(ch[c], x, y));
          const double v = std::clamp(c < ncolour ? linear_to_srgb(lin) : lin, 0.0, 1.0);
          px[(static_cast<std::size_t>(y) * W + x) * nc + c] = static_cast<unsigned char>(std::lround(v * 255.0));
        }
    return out.open(tmp, spec) && out.write_image(OIIO::TypeDesc::UINT8, px.data());
  });
}

void write_png(const std::filesystem::path& path, int width, int height, int channels, int bits,
               const std::vector<std::uint16_t>& samples) {
  if (lower_extension(path) != ".png") throw InputError(path.string() + ": expected a .png file name");
  check_image_path(path);
  LFSIM_CHECK(bits == 8 || bits == 16);
  LFSIM_CHECK(channels >= 1 && channels <= 4);
  LFSIM_CHECK(width > 0 && height > 0);
  LFSIM_CHECK_EQ(samples.size(), static_cast<std::size_t>(width) * height * channels);
  const int max_code = (1 << bits) - 1;
  for (std::uint16_t v : samples) LFSIM_CHECK_LE(static_cast<int>(v), max_code);

  write_atomically(path, [&](OIIO::ImageOutput& out, const std::string& tmp) {
    // No colour-space, time or software metadata: the samples are already
    // encoded (dataset.json states how), and identical samples must give
    // identical files.
    OIIO::ImageSpec spec(width, height, channels, bits == 8 ? OIIO::TypeDesc::UINT8 : OIIO::TypeDesc::UINT16);
    if (bits == 8) {
      std::vector<unsigned char> px(samples.begin(), samples.end());
      return out.open(tmp, spec) && out.write_image(OIIO::TypeDesc::UINT8, px.data());
    }
    return out.open(tmp, spec) && out.write_image(OIIO::TypeDesc::UINT16, samples.data());
  });
}

void convert_pixel_format(ImageBuffer& image, PixelFormat format) {
  if (format == PixelFormat::Rgb || format == PixelFormat::Rgba) return;
  const int r = image.channel("R"), g = image.channel("G"), b = image.channel("B"), a = image.channel("A");
  LFSIM_CHECK(r >= 0 && g >= 0 && b >= 0);
  const bool xyz = format == PixelFormat::Xyz || format == PixelFormat::Xyza;
  const bool alpha = has_alpha(format);
  LFSIM_CHECK(!alpha || a >= 0);
  std::vector<std::string> names = xyz ? std::vector<std::string>{"X", "Y", "Z"} : std::vector<std::string>{"Y"};
  if (alpha) names.push_back("A");
  const std::size_t n_in = image.channels.size(), n_out = names.size();
  // In place, front to back: pixel k's output never overwrites input of a
  // pixel after it (n_out <= n_in).
  LFSIM_CHECK_LE(n_out, n_in);
  const std::size_t n = static_cast<std::size_t>(image.width) * image.height;
  for (std::size_t k = 0; k < n; ++k) {
    const double* in = &image.data[k * n_in];
    const Color c(in[r], in[g], in[b]);
    double v[4];
    int m = 0;
    if (xyz) {
      v[m++] = 0.4124 * c[0] + 0.3576 * c[1] + 0.1805 * c[2];
      v[m++] = luminance(c);
      v[m++] = 0.0193 * c[0] + 0.1192 * c[1] + 0.9505 * c[2];
    } else {
      v[m++] = luminance(c);
    }
    if (alpha) v[m++] = in[a];
    for (int j = 0; j < m; ++j) image.data[k * n_out + j] = v[j];
  }
  image.data.resize(n * n_out);
  image.channels = names;
}

void check_image_size(const std::filesystem::path& path, int bytes_per_sample) {
  if (check_image_header(path, bytes_per_sample)) return;
  auto in = OIIO::ImageInput::open(path.string());
  if (!in) throw InputError(path.string() + ": cannot read image: " + OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  if (const std::string why = image_size_problem(spec.width, spec.height, spec.nchannels, bytes_per_sample);
      !why.empty())
    throw InputError(path.string() + ": the image header declares " + why);
}

ImageBuffer read_image(const std::filesystem::path& path, bool raw) {
  // A regular file of any size (the pixels are bounded below), never a
  // device; an OpenEXR or PNG header is checked before OpenImageIO reads it.
  check_image_header(path, 12);
  auto in = OIIO::ImageInput::open(path.string());
  if (!in) throw InputError(path.string() + ": cannot read image: " + OIIO::geterror());
  const OIIO::ImageSpec& spec = in->spec();
  const int W = spec.width, H = spec.height, nc = spec.nchannels;
  // The header says how much the pixels take (a float copy while reading, then
  // double): refused before that is allocated.
  if (const std::string why = image_size_problem(W, H, nc, 12); !why.empty())
    throw InputError(path.string() + ": the image header declares " + why);
  const std::size_t n_samples = static_cast<std::size_t>(W) * H * nc;
  std::vector<float> px(n_samples);
  if (spec.channelformats.empty() && spec.tile_width == 0 && !spec.deep) {
    // Scanlines in the file's own sample type, then converted as OpenImageIO
    // converts: its read_image allocates a scratch buffer of 64 MiB per call
    // whatever the image's size (most of a small file's reading time).
    std::vector<unsigned char> native(n_samples * spec.format.size());
    in->lock();
    const bool ok = in->read_native_scanlines(0, 0, spec.y, spec.y + H, spec.z, 0, nc, native.data());
    in->unlock();
    if (!ok) throw InputError(path.string() + ": cannot read image: " + in->geterror());
    if (!OIIO::convert_pixel_values(spec.format, native.data(), OIIO::TypeDesc::FLOAT, px.data(),
                                    static_cast<int>(n_samples)))
      throw InputError(path.string() + ": cannot convert the image's samples to float");
  } else if (!in->read_image(0, 0, 0, nc, OIIO::TypeDesc::FLOAT, px.data())) {
    throw InputError(path.string() + ": cannot read image: " + in->geterror());
  }
  const bool integer = spec.format.basetype == OIIO::TypeDesc::UINT8 || spec.format.basetype == OIIO::TypeDesc::UINT16;
  const bool decode = integer && !raw;
  ImageBuffer img;
  std::vector<std::string> names = spec.channelnames;
  if (static_cast<int>(names.size()) != nc) names.assign(nc, "");
  img.resize(W, H, names);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x)
      for (int c = 0; c < nc; ++c) {
        double v = px[(static_cast<std::size_t>(y) * W + x) * nc + c];
        // Alpha stays linear.
        if (decode && !(nc == 4 && c == 3) && !(nc == 2 && c == 1)) v = srgb_to_linear(v);
        img.at(c, x, y) = v;
      }
  return img;
}

}  // namespace lfsim::render
