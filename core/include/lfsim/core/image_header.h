// A look at an image file's header before any decoder sees it: the sizes a
// header declares are checked against the file and against kMaxImageSamples
// (limits.h), so that no header makes a decoder allocate (or loop over) what
// it asks for. Used by every read of a user's image file (render::read_image,
// calib's dataset images, lightfield's inputs).
#pragma once

#include <filesystem>
#include <optional>
#include <string>

namespace lfsim {

struct ImageHeaderSize {
  std::string format;  // "OpenEXR", "PNG"
  long long width = 0, height = 0, channels = 0;
};

// Throws InputError naming the file unless `path` is a regular file whose
// header is sound:
//  - OpenEXR (magic 76 2f 31 01): every attribute of every part (single- or
//    multi-part) is walked; an attribute name or type that does not end within
//    256 bytes, an attribute whose declared size exceeds the bytes left in the
//    file, a header that does not end within the file, or a dataWindow or
//    displayWindow breaking image_size_problem (with the channel count of
//    `channels`) is refused, naming the attribute;
//  - PNG: the IHDR chunk's width and height (and the channels of its colour
//    type) against image_size_problem.
// `bytes_per_sample` is the memory a sample takes in the caller, for the
// message. Returns the size of the (first) part; std::nullopt for other
// formats, which the caller checks from its decoder's header (OpenImageIO's
// ImageInput::open reads headers only).
std::optional<ImageHeaderSize> check_image_header(const std::filesystem::path& path, int bytes_per_sample);

}  // namespace lfsim
