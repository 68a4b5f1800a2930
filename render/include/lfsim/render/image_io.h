// Image output through OpenImageIO: EXR (linear float, any channels) and PNG
// (sRGB 8 bit from radiance, or pre-encoded 8/16-bit samples). Written to a
// temporary name and renamed.
#pragma once

#include <cstdint>
#include <filesystem>
#include <vector>

#include "lfsim/render/base/integrator.h"

namespace lfsim::render {

// By extension: .exr writes every channel as float; .png writes R, G, B
// encoded sRGB. InputError for other extensions or unwritable paths.
void write_image(const std::filesystem::path& path, const ImageBuffer& image);
// Already-encoded integer samples (interleaved, row-major, `channels` 1..4,
// each below 2^bits) as an 8- or 16-bit PNG, without colour-space or time
// metadata: identical samples give byte-identical files. read_image(path,
// true) returns sample / (2^bits - 1). InputError for unwritable paths.
void write_png(const std::filesystem::path& path, int width, int height, int channels, int bits,
               const std::vector<std::uint16_t>& samples);
// Checks up front (before any rendering) that write_image can write `path`:
// a known extension and an existing folder. InputError otherwise.
void check_image_path(const std::filesystem::path& path);
// Reads any OpenImageIO format as linear float channels (sRGB PNG/JPEG
// decoded to linear unless raw).
ImageBuffer read_image(const std::filesystem::path& path, bool raw = false);

double srgb_to_linear(double v);
double linear_to_srgb(double v);

}  // namespace lfsim::render
