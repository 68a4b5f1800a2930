// Dataset images are checked from their headers before OpenCV decodes them
// (calib::checked_image_size, core/image_header.h): a PNG whose IHDR claims
// 30000x30000 pixels is refused by check_image_sizes and load_grey without
// the 2.7 GB a decoder would take for it, and a valid image loads as before.
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "hostile_input.h"
#include "lfsim/calib/dataset.h"
#include "lfsim/core/error.h"
#include "scratch_dir.h"

namespace lfsim::calib {
namespace {

namespace fs = std::filesystem;

using lfsim::test::peak_rss_mib;

using lfsim::test::refusal;

using lfsim::test::crc32;
using lfsim::test::put_be32;

// A 16x12 grey 8-bit PNG with a ramp of codes.
cv::Mat ramp() {
  cv::Mat m(12, 16, CV_8UC1);
  for (int y = 0; y < m.rows; ++y)
    for (int x = 0; x < m.cols; ++x) m.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>((y * 16 + x) * 255 / 191);
  return m;
}

// `src`'s bytes with IHDR claiming width x height (CRC fixed, so that a
// decoder trusts it).
fs::path lying_copy(const fs::path& src, const fs::path& dst, std::uint32_t width, std::uint32_t height) {
  std::ifstream in(src, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(bytes.substr(12, 4), "IHDR");
  put_be32(bytes, 16, width);
  put_be32(bytes, 20, height);
  put_be32(bytes, 29, crc32(reinterpret_cast<const unsigned char*>(bytes.data()) + 12, 17));
  std::ofstream(dst, std::ios::binary | std::ios::trunc) << bytes;
  return dst;
}

TEST(ImageHeaderCalib, PngClaimingHugeSizeIsRefusedBeforeDecoding) {
  const test::ScratchDir dir("calib_image_header");
  const fs::path ok = dir.path() / "ok.png";
  ASSERT_TRUE(cv::imwrite(ok.string(), ramp()));
  const fs::path huge = lying_copy(ok, dir.path() / "huge.png", 30000, 30000);

  Dataset ds;
  ds.root = dir.path();
  ds.views.push_back({"v0", "huge.png", huge, std::nullopt, std::nullopt});
  const long rss0 = peak_rss_mib();
  std::string m = refusal([&] { check_image_sizes(ds); });
  EXPECT_NE(m.find(huge.string()), std::string::npos) << m;
  EXPECT_NE(m.find("30000x30000 pixels x 1 channel"), std::string::npos) << m;
  // 9e8 samples x 4 bytes = 3.35 GiB.
  EXPECT_NE(m.find("which would take 3.4 GiB"), std::string::npos) << m;
  ImageEncoding srgb8;
  m = refusal([&] { load_grey(huge, srgb8); });
  EXPECT_NE(m.find(huge.string()), std::string::npos) << m;
  EXPECT_NE(m.find("30000x30000 pixels"), std::string::npos) << m;
  // OpenCV would take 858 MiB for the 8-bit grey pixels alone.
  EXPECT_LT(peak_rss_mib() - rss0, 100);

  // The true header passes, and the image loads as it decodes: codes as
  // stored, linear values by the sRGB curve (IEC 61966-2-1).
  ds.views[0] = {"v0", "ok.png", ok, std::nullopt, std::nullopt};
  EXPECT_NO_THROW(check_image_sizes(ds));
  const ImageSize s = checked_image_size(ok);
  EXPECT_EQ(s.width, 16);
  EXPECT_EQ(s.height, 12);
  const GreyImage g = load_grey(ok, srgb8);
  ASSERT_EQ(g.width, 16);
  ASSERT_EQ(g.height, 12);
  const cv::Mat codes = ramp();
  for (int y = 0; y < 12; ++y)
    for (int x = 0; x < 16; ++x) {
      const int c = codes.at<std::uint8_t>(y, x);
      const double e = c / 255.0;
      const double lin = e <= 0.04045 ? e / 12.92 : std::pow((e + 0.055) / 1.055, 2.4);
      EXPECT_EQ(g.encoded[y * 16 + x], c);
      EXPECT_EQ(g.linear[y * 16 + x], static_cast<float>(lin));
    }
}

TEST(ImageHeaderCalib, DamagedHeadersAreRefusedNamingTheFile) {
  const test::ScratchDir dir("calib_image_header_damaged");
  const fs::path ok = dir.path() / "ok.png";
  ASSERT_TRUE(cv::imwrite(ok.string(), ramp()));
  // A PNG cut inside its IHDR chunk.
  std::ifstream in(ok, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const fs::path cut = dir.path() / "cut.png";
  std::ofstream(cut, std::ios::binary) << bytes.substr(0, 20);
  std::string m = refusal([&] { load_grey(cut, ImageEncoding{}); });
  EXPECT_NE(m.find("cut.png"), std::string::npos) << m;
  EXPECT_NE(m.find("IHDR"), std::string::npos) << m;
  // Zero width.
  const fs::path zero = lying_copy(ok, dir.path() / "zero.png", 0, 12);
  m = refusal([&] { checked_image_size(zero); });
  EXPECT_NE(m.find("zero.png"), std::string::npos) << m;
  EXPECT_NE(m.find("expected a positive width"), std::string::npos) << m;
}

}  // namespace
}  // namespace lfsim::calib
