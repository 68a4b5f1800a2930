// Image output through OpenImageIO: EXR (linear float, any channels) and PNG
// (sRGB 8 bit from radiance, or pre-encoded 8/16-bit samples). Written to a
// temporary name and renamed.
#pragma once

#include <cstdint>
#include <filesystem>
#include <vector>

#include "lfsim/render/base/integrator.h"
#include "lfsim/render/base/sensor.h"

namespace lfsim::render {

// By extension: .exr writes every channel as float (as half floats with
// exr_half, values beyond +-65504, half's largest, clamped to it); .png writes R,
// G, B (and A), or Y (and A), encoded sRGB with alpha linear. InputError for
// other extensions, unwritable paths, or a PNG of channels it cannot hold
// (X, Y, Z).
void write_image(const std::filesystem::path& path, const ImageBuffer& image, bool exr_half = false);
// Already-encoded integer samples (interleaved, row-major, `channels` 1..4,
// each below 2^bits) as an 8- or 16-bit PNG, without colour-space or time
// metadata: identical samples give byte-identical files. read_image(path,
// true) returns sample / (2^bits - 1). InputError for unwritable paths.
void write_png(const std::filesystem::path& path, int width, int height, int channels, int bits,
               const std::vector<std::uint16_t>& samples);
// Checks up front (before any rendering) that write_image can write `path`:
// a known extension and an existing folder. InputError otherwise.
void check_image_path(const std::filesystem::path& path);
// Refuses (InputError naming the file) an image whose header is damaged or
// declares more than kMaxImageSamples (core/image_header.h; other formats
// than OpenEXR and PNG through OpenImageIO's header), before anything decodes
// its pixels. For readers other than read_image (OpenCV).
void check_image_size(const std::filesystem::path& path, int bytes_per_sample);
// Reads any OpenImageIO format as linear float channels (sRGB PNG/JPEG
// decoded to linear unless raw); the header is checked first as by
// check_image_size.
ImageBuffer read_image(const std::filesystem::path& path, bool raw = false);

// Converts a rendered R, G, B (, A) image to a film pixel format in place:
// channels Y (luminance of linear sRGB, types.h), X, Y, Z (CIE 1931 from
// linear sRGB, D65, IEC 61966-2-1's matrix), alpha kept. Rgb and Rgba leave
// the image as it is.
void convert_pixel_format(ImageBuffer& image, PixelFormat format);

double srgb_to_linear(double v);
double linear_to_srgb(double v);

}  // namespace lfsim::render
