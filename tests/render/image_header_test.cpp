// OpenEXR headers are walked before OpenImageIO (and OpenEXR) read them
// (core/image_header.h): an attribute declaring more bytes than the file has,
// a header that does not end within the file, or a data or display window
// beyond the image size limit is refused naming the file and the attribute,
// without OpenEXR allocating what the header asks for.
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include "hostile_input.h"
#include "lfsim/core/error.h"
#include "lfsim/core/image_header.h"
#include "lfsim/render/image_io.h"
#include "scratch_dir.h"

namespace lfsim::render {
namespace {

namespace fs = std::filesystem;

using lfsim::test::peak_rss_mib;

using lfsim::test::refusal;

std::string bytes_of(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}
void write_bytes(const fs::path& p, const std::string& s) { std::ofstream(p, std::ios::binary | std::ios::trunc) << s; }
void put_le32(std::string& s, std::size_t at, std::int32_t v) {
  for (int k = 0; k < 4; ++k) s[at + k] = static_cast<char>((static_cast<std::uint32_t>(v) >> (8 * k)) & 0xFF);
}
std::string le32(std::int32_t v) {
  std::string s(4, '\0');
  put_le32(s, 0, v);
  return s;
}

// A 3x2 RGB float EXR with distinct values, written by write_image.
ImageBuffer small_image() {
  ImageBuffer im;
  im.resize(3, 2, {"R", "G", "B"});
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 3; ++x)
      for (int c = 0; c < 3; ++c) im.at(c, x, y) = 0.125 * (1 + x + 3 * y) + 0.5 * c;
  return im;
}

// Byte offset of the value of attribute `name` (after name\0 type\0 size).
std::size_t value_at(const std::string& exr, const std::string& name, const std::string& type) {
  const std::string key = name + std::string(1, '\0') + type + std::string(1, '\0');
  const std::size_t at = exr.find(key);
  EXPECT_NE(at, std::string::npos) << name;
  return at + key.size() + 4;
}

class ImageHeaderExr : public ::testing::Test {
 protected:
  void SetUp() override {
    good_ = dir_.path() / "good.exr";
    write_image(good_, small_image());
    exr_ = bytes_of(good_);
    ASSERT_EQ(exr_.substr(0, 4), std::string("\x76\x2f\x31\x01"));
  }
  fs::path patched(const std::string& name, const std::string& bytes) {
    const fs::path p = dir_.path() / name;
    write_bytes(p, bytes);
    return p;
  }
  test::ScratchDir dir_{"image_header_exr"};
  fs::path good_;
  std::string exr_;
};

TEST_F(ImageHeaderExr, ValidFileReadsBackExactly) {
  const std::optional<ImageHeaderSize> h = check_image_header(good_, 12);
  ASSERT_TRUE(h);
  EXPECT_EQ(h->format, "OpenEXR");
  EXPECT_EQ(h->width, 3);
  EXPECT_EQ(h->height, 2);
  EXPECT_EQ(h->channels, 3);
  const ImageBuffer a = small_image(), b = read_image(good_);
  ASSERT_EQ(b.width, 3);
  ASSERT_EQ(b.height, 2);
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 3; ++x)
      for (int c = 0; c < 3; ++c) EXPECT_EQ(b.at(c, x, y), a.at(c, x, y));  // exact in float
}

TEST_F(ImageHeaderExr, AttributeSizeBeyondTheFileIsRefused) {
  // The channel list's size field claims 2^31 - 1 bytes.
  std::string bad = exr_;
  put_le32(bad, value_at(bad, "channels", "chlist") - 4, 0x7fffffff);
  const fs::path p = patched("big_chlist.exr", bad);
  const long rss0 = peak_rss_mib();
  std::string m = refusal([&] { read_image(p); });
  EXPECT_NE(m.find(p.string()), std::string::npos) << m;
  EXPECT_NE(m.find("'channels'"), std::string::npos) << m;
  EXPECT_NE(m.find("declares 2147483647 bytes"), std::string::npos) << m;

  // A string attribute of 10^9 declared bytes put first in the header (as
  // the fuzzer's findings had): OpenEXR would allocate it.
  const std::string attr = std::string("comments\0string\0", 16) + le32(1000000000) + "text";
  const fs::path q = patched("huge_string.exr", exr_.substr(0, 8) + attr + exr_.substr(8));
  m = refusal([&] { read_image(q); });
  EXPECT_NE(m.find(q.string()), std::string::npos) << m;
  EXPECT_NE(m.find("'comments' ('string') declares 1000000000 bytes"), std::string::npos) << m;
  // A negative size.
  put_le32(bad, value_at(bad, "channels", "chlist") - 4, -5);
  m = refusal([&] { read_image(patched("negative.exr", bad)); });
  EXPECT_NE(m.find("declares -5 bytes"), std::string::npos) << m;
  EXPECT_LT(peak_rss_mib() - rss0, 100);
}

TEST_F(ImageHeaderExr, HeaderCutShortIsRefused) {
  // Cut in the middle of the dataWindow attribute's name.
  const std::size_t at = exr_.find("dataWindow");
  ASSERT_NE(at, std::string::npos);
  const fs::path p = patched("cut.exr", exr_.substr(0, at + 4));
  const std::string m = refusal([&] { read_image(p); });
  EXPECT_NE(m.find(p.string()), std::string::npos) << m;
  EXPECT_NE(m.find("does not end within the file"), std::string::npos) << m;
  // A name without its NUL for 300 bytes.
  const fs::path q = patched("long_name.exr", exr_.substr(0, 8) + std::string(300, 'a') + exr_.substr(8));
  EXPECT_NE(refusal([&] { read_image(q); }).find("longer than 255 characters"), std::string::npos);
}

TEST_F(ImageHeaderExr, WindowsBeyondTheSizeLimitAreRefused) {
  // dataWindow (0, 0) - (99999, 99999) with the file's 3 channels.
  std::string bad = exr_;
  const std::size_t dw = value_at(bad, "dataWindow", "box2i");
  put_le32(bad, dw + 8, 99999);
  put_le32(bad, dw + 12, 99999);
  const fs::path p = patched("huge_data.exr", bad);
  std::string m = refusal([&] { read_image(p); });
  EXPECT_NE(m.find(p.string()), std::string::npos) << m;
  EXPECT_NE(m.find("'dataWindow' declares 100000x100000 pixels x 3 channels, which would take 335 GiB"),
            std::string::npos)
      << m;
  // An inverted window (xMax < xMin) has no pixels.
  put_le32(bad, dw + 8, -10);
  m = refusal([&] { read_image(patched("inverted.exr", bad)); });
  EXPECT_NE(m.find("expected a positive width"), std::string::npos) << m;

  std::string bad2 = exr_;
  const std::size_t sw = value_at(bad2, "displayWindow", "box2i");
  put_le32(bad2, sw, -2000000000);
  put_le32(bad2, sw + 8, 2000000000);
  m = refusal([&] { read_image(patched("huge_display.exr", bad2)); });
  EXPECT_NE(m.find("'displayWindow' declares 4000000001x2 pixels"), std::string::npos) << m;
}

TEST(ImageHeader, OtherFormatsAreLeftToTheirDecoder) {
  const test::ScratchDir dir("image_header_other");
  const fs::path p = dir.path() / "notes.txt";
  write_bytes(p, "not an image");
  EXPECT_FALSE(check_image_header(p, 4));
  EXPECT_THROW(read_image(p), InputError);
  EXPECT_THROW(check_image_header(dir.path(), 4), InputError);  // a folder
}

}  // namespace
}  // namespace lfsim::render
