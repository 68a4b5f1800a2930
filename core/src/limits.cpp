#include "lfsim/core/limits.h"

#include <cmath>
#include <cstdio>
#include <fstream>

namespace lfsim {

namespace fs = std::filesystem;

std::string byte_size_text(double bytes) {
  static const char* kUnits[] = {"KiB", "MiB", "GiB", "TiB", "PiB", "EiB"};
  if (bytes < 1024) return std::to_string(static_cast<long long>(bytes)) + " bytes";
  int u = -1;
  while (bytes >= 1024 && u < 5) {
    bytes /= 1024;
    ++u;
  }
  char buf[64];
  std::snprintf(buf, sizeof buf, bytes < 10 ? "%.1f %s" : "%.0f %s", bytes, kUnits[u]);
  return buf;
}

std::string image_size_problem(long long width, long long height, long long channels, int bytes_per_sample) {
  // In double, so that no product of header sizes can overflow.
  const double samples = static_cast<double>(width) * static_cast<double>(height) * static_cast<double>(channels);
  const std::string size = std::to_string(width) + "x" + std::to_string(height) + " pixels x " +
                           std::to_string(channels) + (channels == 1 ? " channel" : " channels");
  if (width <= 0 || height <= 0 || channels <= 0) return size + "; expected a positive width, height and channel count";
  if (samples <= static_cast<double>(kMaxImageSamples)) return {};
  return size + ", which would take " + byte_size_text(samples * bytes_per_sample) + " (" + std::to_string(bytes_per_sample) +
         " bytes a sample); expected at most " + std::to_string(kMaxImageSamples) +
         " samples (width x height x channels, 2^28: 16384x16384 grey, about 9460x9460 RGB)";
}

namespace {
[[noreturn]] void refuse(const fs::path& path, const std::string& what, const SourceLocation& where,
                         const std::string& why) {
  const std::string message = "cannot open " + what + " '" + path.string() + "': " + why;
  if (where.known()) throw InputError(where, message);
  throw InputError(message);
}
std::string too_big(std::uintmax_t size, std::uintmax_t max_bytes) {
  return "it holds " + (size == 0 ? std::string("more than ") + byte_size_text(static_cast<double>(max_bytes))
                                  : byte_size_text(static_cast<double>(size)) + " (" + std::to_string(size) + " bytes)") +
         "; expected at most " + byte_size_text(static_cast<double>(max_bytes)) + " (" + std::to_string(max_bytes) +
         " bytes; docs/design.md, Limits)";
}
}  // namespace

std::uintmax_t check_input_file(const fs::path& path, const std::string& what, std::uintmax_t max_bytes,
                                const SourceLocation& where) {
  std::error_code ec;
  const fs::file_status st = fs::status(path, ec);
  if (ec || !fs::exists(st)) refuse(path, what, where, "no such file");
  if (fs::is_directory(st)) refuse(path, what, where, "it is a folder; expected a file");
  if (!fs::is_regular_file(st))
    refuse(path, what, where, "not a regular file (a device, pipe or socket); expected a file");
  const std::uintmax_t size = fs::file_size(path, ec);
  if (ec) refuse(path, what, where, ec.message());
  if (size > max_bytes) refuse(path, what, where, too_big(size, max_bytes));
  return size;
}

std::string read_input_file(const fs::path& path, const std::string& what, std::uintmax_t max_bytes,
                            const SourceLocation& where) {
  const std::uintmax_t size = check_input_file(path, what, max_bytes, where);
  std::ifstream in(path, std::ios::binary);
  if (!in) refuse(path, what, where, "cannot open it");
  // A file's size may change (or be reported as 0, as in /proc): read in
  // chunks up to the limit, and one byte more to tell a file that grew.
  std::string text;
  text.reserve(static_cast<std::size_t>(size));
  char buf[1 << 16];
  while (in.read(buf, sizeof buf) || in.gcount() > 0) {
    text.append(buf, static_cast<std::size_t>(in.gcount()));
    if (text.size() > max_bytes) refuse(path, what, where, too_big(0, max_bytes));
  }
  if (in.bad()) refuse(path, what, where, "a read error");
  return text;
}

}  // namespace lfsim
