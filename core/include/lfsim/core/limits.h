// Size limits on user input, checked before anything is allocated: a file or
// a header that asks for more is refused with InputError naming the file, the
// size and the memory it would take, never answered by std::bad_alloc.
// docs/design.md (Limits) lists them; docs/scene-format.md and docs/rigs.md
// say where each applies.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>

#include "lfsim/core/error.h"

namespace lfsim {

// A text input (scene XML, rig YAML, JSON manifests and reports, trajectories)
// is a regular file of at most 64 MiB: a device such as /dev/zero, a pipe or a
// folder is refused before it is read.
inline constexpr std::uintmax_t kMaxTextFileBytes = std::uintmax_t{64} << 20;

// A mesh file (PLY, OBJ, Mitsuba serialized) is a regular file of at most
// 2 GiB; the element counts of its header are checked against its size.
inline constexpr std::uintmax_t kMaxMeshFileBytes = std::uintmax_t{2} << 30;

// An image in memory (a texture or environment map read from a file, a film's
// crop window, a rig camera's images) holds at most 2^28 samples (width x
// height x channels: 16384 x 16384 grey, about 9460 x 9460 RGB).
inline constexpr std::uint64_t kMaxImageSamples = std::uint64_t{1} << 28;

// "1.5 GiB", "12 KiB", "100 bytes".
std::string byte_size_text(double bytes);

// Empty when a width x height image of `channels` channels fits
// kMaxImageSamples; otherwise the reason, with the memory it would take at
// `bytes_per_sample` bytes a sample, e.g. "100000x100000 pixels x 3 channels,
// which would take 335 GiB (...); expected at most 268435456 samples (...)".
std::string image_size_problem(long long width, long long height, long long channels, int bytes_per_sample);

// Throws InputError (at `where` when known, else naming the file) unless
// `path` is a regular file of at most `max_bytes`; returns its size. `what`
// names the file's role in messages ("scene file", "rig file").
std::uintmax_t check_input_file(const std::filesystem::path& path, const std::string& what,
                                std::uintmax_t max_bytes = kMaxTextFileBytes, const SourceLocation& where = {});
// check_input_file, then the whole file; never reads more than max_bytes
// (a file that grows while it is read is refused as well).
std::string read_input_file(const std::filesystem::path& path, const std::string& what,
                            std::uintmax_t max_bytes = kMaxTextFileBytes, const SourceLocation& where = {});

}  // namespace lfsim
