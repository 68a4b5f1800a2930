#include "lfsim/core/image_header.h"

#include <array>
#include <cstdint>
#include <cstring>
#include <fstream>
#include <limits>

#include "lfsim/core/error.h"
#include "lfsim/core/limits.h"

namespace lfsim {

namespace fs = std::filesystem;

namespace {

// Sequential reads of a file of known size; every read is checked against
// the bytes left, so that nothing is read on a header's word.
class HeaderReader {
 public:
  HeaderReader(const fs::path& path, std::uintmax_t size) : path_(path), size_(size), in_(path, std::ios::binary) {
    if (!in_) fail("cannot open the image file");
  }
  std::uintmax_t left() const { return size_ - pos_; }
  std::uintmax_t pos() const { return pos_; }
  bool bytes(void* out, std::size_t n) {
    if (n > left()) return false;
    if (!in_.read(static_cast<char*>(out), static_cast<std::streamsize>(n))) fail("cannot read the image file");
    pos_ += n;
    return true;
  }
  void skip(std::uintmax_t n) {
    LFSIM_CHECK(n <= left());
    in_.seekg(static_cast<std::streamoff>(n), std::ios::cur);
    pos_ += n;
  }
  // A NUL-terminated string of at most max_len characters; false when the
  // file ends first or the string is longer.
  bool cstring(std::string& out, std::size_t max_len) {
    out.clear();
    char c;
    while (bytes(&c, 1)) {
      if (c == '\0') return true;
      if (out.size() == max_len) return false;
      out.push_back(c);
    }
    return false;
  }
  [[noreturn]] void fail(const std::string& why) const { throw InputError(path_.string() + ": " + why); }

 private:
  fs::path path_;
  std::uintmax_t size_, pos_ = 0;
  std::ifstream in_;
};

std::int32_t le32(const unsigned char* p) {
  return static_cast<std::int32_t>(std::uint32_t{p[0]} | std::uint32_t{p[1]} << 8 | std::uint32_t{p[2]} << 16 |
                                   std::uint32_t{p[3]} << 24);
}
std::uint32_t be32(const unsigned char* p) {
  return std::uint32_t{p[0]} << 24 | std::uint32_t{p[1]} << 16 | std::uint32_t{p[2]} << 8 | std::uint32_t{p[3]};
}

std::string cut_name(const std::string& s) {
  // Names come from the file: cut, so that a long one is not echoed whole.
  return "'" + (s.size() > 64 ? s.substr(0, 64) + "..." : s) + "'";
}

// Channels in a chlist value (name\0, then pixel type, pLinear, reserved,
// xSampling, ySampling: 16 bytes; a NUL ends the list).
long long count_channels(const std::string& value) {
  long long n = 0;
  std::size_t i = 0;
  while (i < value.size() && value[i] != '\0') {
    const std::size_t end = value.find('\0', i);
    if (end == std::string::npos) return -1;
    i = end + 1 + 16;
    if (i > value.size()) return -1;
    ++n;
  }
  return n;
}

struct ExrPart {
  bool has_data = false, has_display = false;
  long long data_w = 0, data_h = 0, display_w = 0, display_h = 0, channels = 0;
};

// One header: attributes until an empty name; false for an empty header
// (which ends a multi-part file's list of headers).
bool read_exr_header(HeaderReader& r, int index, ExrPart& part) {
  // OpenEXR allows 31 characters without the long-names flag and 255 with
  // it; 255 either way here (the library refuses the rest itself).
  const std::size_t max_name = 255;
  const std::string where = index > 0 ? " (part " + std::to_string(index) + ")" : "";
  bool any = false;
  for (;;) {
    std::string name, type;
    if (!r.cstring(name, max_name))
      r.fail("the OpenEXR header" + where + " does not end within the file (or an attribute name longer than " +
             std::to_string(max_name) + " characters at byte " + std::to_string(r.pos()) + ")");
    if (name.empty()) return any;
    any = true;
    if (!r.cstring(type, max_name))
      r.fail("OpenEXR attribute " + cut_name(name) + where + ": its type name does not end within the file or " +
             std::to_string(max_name) + " characters");
    unsigned char s[4];
    if (!r.bytes(s, 4)) r.fail("OpenEXR attribute " + cut_name(name) + where + ": the file ends in its size field");
    const std::int32_t size = le32(s);
    if (size < 0 || static_cast<std::uintmax_t>(size) > r.left())
      r.fail("OpenEXR attribute " + cut_name(name) + " (" + cut_name(type) + ")" + where + " declares " +
             std::to_string(size) + " bytes but only " + std::to_string(r.left()) +
             " are left in the file; the header is damaged");
    if ((name == "dataWindow" || name == "displayWindow") && type == "box2i" && size == 16) {
      unsigned char b[16];
      r.bytes(b, 16);
      const long long w = static_cast<long long>(le32(b + 8)) - le32(b) + 1;
      const long long h = static_cast<long long>(le32(b + 12)) - le32(b + 4) + 1;
      (name == "dataWindow" ? part.data_w : part.display_w) = w;
      (name == "dataWindow" ? part.data_h : part.display_h) = h;
      (name == "dataWindow" ? part.has_data : part.has_display) = true;
    } else if (name == "channels" && type == "chlist") {
      std::string value(static_cast<std::size_t>(size), '\0');
      r.bytes(value.data(), value.size());
      part.channels = count_channels(value);
      if (part.channels < 0) r.fail("OpenEXR attribute 'channels'" + where + ": a damaged channel list");
    } else {
      r.skip(static_cast<std::uintmax_t>(size));
    }
  }
}

ImageHeaderSize check_exr(HeaderReader& r, int bytes_per_sample) {
  unsigned char v[4];
  if (!r.bytes(v, 4)) r.fail("an OpenEXR file that ends in its version field");
  const int version = v[0];
  const std::uint32_t flags = std::uint32_t{v[1]} << 8 | std::uint32_t{v[2]} << 16 | std::uint32_t{v[3]} << 24;
  if (version != 2) r.fail("OpenEXR file format version " + std::to_string(version) + "; expected 2");
  const bool multipart = flags & 0x1000;
  ImageHeaderSize first;
  first.format = "OpenEXR";
  for (int index = 0;; ++index) {
    ExrPart part;
    const bool any = read_exr_header(r, multipart ? index : 0, part);
    if (!any) {
      if (index == 0) r.fail("an OpenEXR header without attributes");
      break;  // the empty header that ends a multi-part file's headers
    }
    const std::string where = multipart ? " (part " + std::to_string(index) + ")" : "";
    if (!part.has_data) r.fail("OpenEXR header" + where + " without a dataWindow (box2i)");
    const long long nc = part.channels > 0 ? part.channels : 1;
    if (const std::string why = image_size_problem(part.data_w, part.data_h, nc, bytes_per_sample); !why.empty())
      r.fail("OpenEXR attribute 'dataWindow'" + where + " declares " + why);
    if (part.has_display) {
      if (const std::string why = image_size_problem(part.display_w, part.display_h, nc, bytes_per_sample);
          !why.empty())
        r.fail("OpenEXR attribute 'displayWindow'" + where + " declares " + why);
    }
    if (index == 0) {
      first.width = part.data_w;
      first.height = part.data_h;
      first.channels = nc;
    }
    if (!multipart) break;
  }
  return first;
}

ImageHeaderSize check_png(HeaderReader& r, int bytes_per_sample) {
  unsigned char h[8 + 8 + 13];
  if (!r.bytes(h, sizeof h) || std::memcmp(h + 12, "IHDR", 4) != 0 || be32(h + 8) != 13)
    r.fail("a PNG file without an IHDR chunk first; the file is damaged");
  const std::uint32_t w = be32(h + 16), hh = be32(h + 20);
  const int colour = h[25];
  const int channels = colour == 0 ? 1 : colour == 2 ? 3 : colour == 3 ? 3 : colour == 4 ? 2 : colour == 6 ? 4 : 0;
  if (channels == 0) r.fail("PNG colour type " + std::to_string(colour) + " in IHDR; expected 0, 2, 3, 4 or 6");
  if (const std::string why = image_size_problem(w, hh, channels, bytes_per_sample); !why.empty())
    r.fail("the image header declares " + why + " (PNG IHDR)");
  return {"PNG", static_cast<long long>(w), static_cast<long long>(hh), channels};
}

}  // namespace

std::optional<ImageHeaderSize> check_image_header(const fs::path& path, int bytes_per_sample) {
  const std::uintmax_t size = check_input_file(path, "image", std::numeric_limits<std::uintmax_t>::max());
  HeaderReader r(path, size);
  unsigned char magic[8] = {};
  const std::size_t n = size < 8 ? static_cast<std::size_t>(size) : 8;
  r.bytes(magic, n);
  if (n >= 4 && std::memcmp(magic, "\x76\x2f\x31\x01", 4) == 0) {
    // Back to byte 4: the version field.
    HeaderReader exr(path, size);
    exr.skip(4);
    return check_exr(exr, bytes_per_sample);
  }
  if (n == 8 && std::memcmp(magic, "\x89PNG\r\n\x1a\n", 8) == 0) {
    HeaderReader png(path, size);
    return check_png(png, bytes_per_sample);
  }
  return std::nullopt;
}

}  // namespace lfsim
