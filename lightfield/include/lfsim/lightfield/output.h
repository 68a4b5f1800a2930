// What `lfsim lightfield info` prints and the files `render` writes.
#pragma once

#include <filesystem>
#include <string>

#include "lfsim/core/json.h"
#include "lfsim/lightfield/lightfield.h"
#include "lfsim/lightfield/render.h"

namespace lfsim::lightfield {

// The planes, views, grid, how far the views lie off the camera plane, the
// focal plane's coverage (the area seen by at least one view and by every
// view), the memory it maps and how it was built.
Json slab_info(const LightField& lf);
std::string slab_info_text(const Json& info);

// .png (sRGB 8 bit) or .exr (linear float) by extension; atomically.
void write_novel_view(const std::filesystem::path& path, const NovelView& view);
// The coverage mask as an 8-bit grey PNG (255 covered, 0 filled).
void write_coverage(const std::filesystem::path& path, const NovelView& view);
// The depth map as a one-channel EXR ("depth", z in the output camera).
void write_depth(const std::filesystem::path& path, const NovelView& view);

}  // namespace lfsim::lightfield
