// Image output through OpenImageIO: EXR (linear float, any channels) and PNG
// (sRGB, 8 bit). Written to a temporary name and renamed.
#pragma once

#include <filesystem>

#include "lfsim/render/base/integrator.h"

namespace lfsim::render {

// By extension: .exr writes every channel as float; .png writes R, G, B
// encoded sRGB. InputError for other extensions or unwritable paths.
void write_image(const std::filesystem::path& path, const ImageBuffer& image);
// Checks up front (before any rendering) that write_image can write `path`:
// a known extension and an existing folder. InputError otherwise.
void check_image_path(const std::filesystem::path& path);
// Reads any OpenImageIO format as linear float channels (sRGB PNG/JPEG
// decoded to linear unless raw).
ImageBuffer read_image(const std::filesystem::path& path, bool raw = false);

double srgb_to_linear(double v);
double linear_to_srgb(double v);

}  // namespace lfsim::render
