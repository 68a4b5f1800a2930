// Calibrate's image costs (docs/calibration.md "Cost"): each image file is
// decoded once per run (ViewImages), the overlays are drawn on the grey of
// those decoded pixels as cv::IMREAD_COLOR would read them, and the PNG
// writer of the overlays (encode_png_indexed8) is lossless: OpenCV's decoder
// (libpng, which checks every chunk's CRC) reads back the very colours.
#include <gtest/gtest.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "hostile_input.h"
#include "lfsim/calib/calibrate.h"
#include "lfsim/calib/internal/output.h"
#include "lfsim/calib/internal/png_writer.h"
#include "lfsim/core/error.h"
#include "scratch_dir.h"
#include "synth_dataset.h"

namespace lfsim::calib {
namespace {

namespace fs = std::filesystem;
using lfsim::test::refusal;
using lfsim::test::ScratchDir;

std::string file_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

cv::Mat noise_image(int rows, int cols, int type, std::uint64_t seed) {
  cv::Mat m(rows, cols, type);
  cv::RNG rng(seed);
  rng.fill(m, cv::RNG::UNIFORM, 0, CV_MAT_DEPTH(type) == CV_16U ? 65536 : 256);
  return m;
}

int count_chunks(const std::vector<unsigned char>& png, const std::string& type) {
  int n = 0;
  std::size_t at = 8;  // after the signature
  while (at + 8 <= png.size()) {
    const std::uint32_t len = std::uint32_t{png[at]} << 24 | std::uint32_t{png[at + 1]} << 16 |
                              std::uint32_t{png[at + 2]} << 8 | std::uint32_t{png[at + 3]};
    n += std::string(png.begin() + static_cast<long>(at) + 4, png.begin() + static_cast<long>(at) + 8) == type;
    at += 12 + len;
  }
  EXPECT_EQ(at, png.size());  // the chunks tile the file
  return n;
}

// The palette image `indices` as a decoder should expand it: BGR.
cv::Mat expand(const cv::Mat& indices, const std::vector<PaletteColour>& palette) {
  cv::Mat bgr(indices.size(), CV_8UC3);
  for (int y = 0; y < indices.rows; ++y)
    for (int x = 0; x < indices.cols; ++x) {
      const PaletteColour& c = palette[indices.at<std::uint8_t>(y, x)];
      bgr.at<cv::Vec3b>(y, x) = cv::Vec3b(c.b, c.g, c.r);
    }
  return bgr;
}

TEST(OverlayCost, PngWriterIsLossless) {
  cv::RNG rng(5);
  std::vector<PaletteColour> palette(256);
  for (PaletteColour& c : palette)
    c = {static_cast<std::uint8_t>(rng.uniform(0, 256)), static_cast<std::uint8_t>(rng.uniform(0, 256)),
         static_cast<std::uint8_t>(rng.uniform(0, 256))};
  for (const cv::Size size : {cv::Size(1, 1), cv::Size(53, 37), cv::Size(1200, 1000)})
    for (const int level : {0, 1, 6}) {
      const cv::Mat indices = noise_image(size.height, size.width, CV_8UC1, 7 + size.area());
      const std::vector<unsigned char> png = encode_png_indexed8(indices, palette, level);
      const cv::Mat back = cv::imdecode(png, cv::IMREAD_UNCHANGED);
      ASSERT_FALSE(back.empty()) << size << " level " << level;
      ASSERT_EQ(back.type(), CV_8UC3);
      ASSERT_EQ(back.size(), indices.size());
      EXPECT_EQ(cv::norm(back, expand(indices, palette), cv::NORM_INF), 0.0) << size << " level " << level;
      // Noise does not compress: 1200 x 1000 bytes need two IDAT chunks of at most 1 MiB.
      EXPECT_EQ(count_chunks(png, "IDAT"), size.width == 1200 ? 2 : 1);
      EXPECT_EQ(count_chunks(png, "IHDR"), 1);
      EXPECT_EQ(count_chunks(png, "PLTE"), 1);
      EXPECT_EQ(count_chunks(png, "IEND"), 1);
    }
  // A shorter palette, and a row view (not continuous in memory), encode their own pixels.
  const std::vector<PaletteColour> three = {{0, 0, 0}, {255, 0, 0}, {10, 200, 30}};
  cv::Mat big(20, 30, CV_8UC1);
  for (int y = 0; y < big.rows; ++y)
    for (int x = 0; x < big.cols; ++x) big.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>((x * 7 + y) % 3);
  const cv::Mat roi = big(cv::Rect(5, 4, 17, 9));
  EXPECT_EQ(cv::norm(cv::imdecode(encode_png_indexed8(roi, three), cv::IMREAD_UNCHANGED), expand(roi, three),
                     cv::NORM_INF),
            0.0);
}

TEST(OverlayCost, OverlayBaseIsTheGreyOfTheColourReadDimmed) {
  const ScratchDir dir("overlay_cost_base");
  for (const int depth : {CV_8U, CV_16U})
    for (const int channels : {1, 3, 4}) {
      const fs::path file = dir.path() / ("im" + std::to_string(depth) + "_" + std::to_string(channels) + ".png");
      ASSERT_TRUE(cv::imwrite(file.string(), noise_image(23, 31, CV_MAKETYPE(depth, channels), 11 + channels)));
      cv::Mat grey;
      cv::cvtColor(cv::imread(file.string(), cv::IMREAD_COLOR), grey, cv::COLOR_BGR2GRAY);
      const cv::Mat expected = grey * 0.6;
      const cv::Mat decoded = read_dataset_image(file);
      const cv::Mat copy = decoded.clone();
      const cv::Mat base = overlay_base(decoded);
      ASSERT_EQ(base.type(), CV_8UC1);
      EXPECT_EQ(cv::norm(base, expected, cv::NORM_INF), 0.0) << file;
      double hi = 0;
      cv::minMaxLoc(base, nullptr, &hi);
      EXPECT_LT(hi, kOverlayGreys) << "a grey level is not its own palette index: " << file;
      EXPECT_EQ(cv::norm(decoded, copy, cv::NORM_INF), 0.0) << "the decoded image was written: " << file;
    }
  // Index g of the palette is grey g; the marks' colours follow.
  const std::vector<PaletteColour>& p = overlay_palette();
  ASSERT_EQ(p.size(), static_cast<std::size_t>(kOverlayGreys) + 7);
  for (int g = 0; g < kOverlayGreys; ++g) EXPECT_TRUE(p[g].r == g && p[g].g == g && p[g].b == g) << g;
}

TEST(OverlayCost, ViewImagesDecodeOnceWithinTheBudget) {
  const ScratchDir dir("overlay_cost_views");
  Dataset ds;
  ds.root = dir.path();
  for (int v = 0; v < 3; ++v) {
    const fs::path file = dir.path() / ("v" + std::to_string(v) + ".png");
    ASSERT_TRUE(cv::imwrite(file.string(), noise_image(10, 12, CV_8UC3, 20 + v)));
    ds.views.push_back({"v" + std::to_string(v), file.filename().string(), file, std::nullopt, std::nullopt});
  }
  ViewImages held(ds);
  for (int pass = 0; pass < 3; ++pass)
    for (std::size_t v = 0; v < 3; ++v)
      EXPECT_EQ(cv::norm(held.get(v), read_dataset_image(ds.views[v].image), cv::NORM_INF), 0.0);
  EXPECT_EQ(held.decodes(), 3);
  held.take(1);  // no longer held: decoded again when asked for again
  held.get(1);
  EXPECT_EQ(held.decodes(), 4);
  held.release_all();
  held.get(0);
  EXPECT_EQ(held.decodes(), 5);

  // One image's worth of budget: the first decoded is held, the others are decoded each time.
  ViewImages one(ds, 10 * 12 * 3);
  for (int pass = 0; pass < 2; ++pass)
    for (std::size_t v = 0; v < 3; ++v)
      EXPECT_EQ(cv::norm(one.get(v), read_dataset_image(ds.views[v].image), cv::NORM_INF), 0.0);
  EXPECT_EQ(one.decodes(), 5);
}

// A small tag room (grey 8-bit sRGB PNGs): 4 views, 480 x 360.
Dataset write_room(const fs::path& dir) {
  CameraModel cam = CameraModel::pinhole(480, 360, 310, 310);
  test::SynthDatasetOptions o;
  o.image.noise_sigma = 0.004;
  test::write_synth_dataset(dir, cam, test::room_views(4, 1.0), test::room_tags(9, 0.16), o);
  return load_dataset(dir);
}

TEST(OverlayCost, CalibrateDecodesEachImageOnce) {
  const ScratchDir scratch("overlay_cost_once");
  const Dataset ds = write_room(scratch.path());
  for (const std::string encoding : {"", "auto"}) {
    // "auto": the encoding check measures the images (sRGB, the provisional
    // encoding of 8-bit images, is kept) on the same decoded views.
    CalibrateOptions o = test::quiet_options();
    o.overlays = true;
    o.encoding = encoding;
    o.output = scratch.path() / ("cal" + encoding + ".json");
    o.overlay_dir = scratch.path() / ("overlay" + encoding);
    const CalibrationReport r = calibrate(scratch.path(), o);
    ASSERT_TRUE(r.failure.empty()) << r.failure;
    EXPECT_EQ(r.times.parts.images_decoded, 4) << "encoding " << encoding;
    EXPECT_EQ(r.times.parts.detection_passes, 1);
    EXPECT_NE(r.summary(false).find("of 4 decoded images"), std::string::npos) << r.summary(false);
    for (const ViewInfo& v : ds.views) {
      const cv::Mat overlay = cv::imread((o.overlay_dir / (v.name + ".png")).string(), cv::IMREAD_UNCHANGED);
      ASSERT_EQ(overlay.type(), CV_8UC3) << v.name;
      EXPECT_EQ(overlay.cols, 480);
      EXPECT_EQ(overlay.rows, 360);
    }
  }
}

// A view whose header is sound but whose pixel data is cut: the decode
// fails after the header check, in the detection pass; calibrate refuses,
// naming the file, and leaves no output behind.
TEST(OverlayCost, DamagedImageDataIsRefusedNamingTheFile) {
  const ScratchDir scratch("overlay_cost_damaged");
  const Dataset ds = write_room(scratch.path());
  const fs::path victim = ds.views[2].image;
  const std::string bytes = file_bytes(victim);
  std::ofstream(victim, std::ios::binary | std::ios::trunc) << bytes.substr(0, 33 + 40);  // IHDR and a little
  CalibrateOptions o = test::quiet_options();
  o.overlays = true;
  const std::string m = refusal([&] { calibrate(scratch.path(), o); });
  EXPECT_NE(m.find(victim.string()), std::string::npos) << m;
  EXPECT_NE(m.find("cannot read the image"), std::string::npos) << m;
  EXPECT_FALSE(fs::exists(scratch.path() / "calibration.json"));
  EXPECT_FALSE(fs::exists(scratch.path() / "overlay"));

  // A 16-bit image in an 8-bit dataset: refused by the one check of the
  // decoded image's bit depth (grey_image), naming the file.
  ASSERT_TRUE(cv::imwrite(victim.string(), cv::Mat(360, 480, CV_16UC1, cv::Scalar(30000))));
  const std::string m2 = refusal([&] { calibrate(scratch.path(), o); });
  EXPECT_NE(m2.find(victim.string()), std::string::npos) << m2;
  EXPECT_NE(m2.find("dataset.json says images.bits = 8, the file has 16 bits"), std::string::npos) << m2;
  EXPECT_FALSE(fs::exists(scratch.path() / "calibration.json"));
  EXPECT_FALSE(fs::exists(scratch.path() / "overlay"));
}

}  // namespace
}  // namespace lfsim::calib
