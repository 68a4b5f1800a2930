// Size limits on input (core/limits.h): files are refused before they are
// read when they are not regular files or exceed the limit, and image sizes
// are checked against kMaxImageSamples with the memory they would take.
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <filesystem>
#include <functional>
#include <string>

#include "hostile_input.h"
#include "lfsim/core/camera.h"
#include "lfsim/core/json.h"
#include "lfsim/core/limits.h"
#include "scratch_dir.h"

namespace lfsim {
namespace {

namespace fs = std::filesystem;

using lfsim::test::refusal;

long peak_rss_kib() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_maxrss;
}

TEST(MemoryLimits, ByteSizesInBinaryUnits) {
  EXPECT_EQ(byte_size_text(100), "100 bytes");
  EXPECT_EQ(byte_size_text(1536), "1.5 KiB");
  EXPECT_EQ(byte_size_text(64.0 * 1024 * 1024), "64 MiB");
  EXPECT_EQ(byte_size_text(96.0 * 1024 * 1024 * 1024), "96 GiB");
}

TEST(MemoryLimits, ImageSizeBoundaryIsTwoToThe28Samples) {
  // 2^28 / 3 = 89478485.3 RGB pixels: 9459^2 = 89472681 fits, 9460^2 = 89491600 does not.
  EXPECT_EQ(image_size_problem(9459, 9459, 3, 8), "");
  EXPECT_NE(image_size_problem(9460, 9460, 3, 8), "");
  EXPECT_EQ(image_size_problem(16384, 16384, 1, 8), "");
  EXPECT_NE(image_size_problem(16384, 16385, 1, 8), "");
  // 100000 x 100000 x 3 x 12 bytes = 3.6e11 bytes = 335.3 GiB.
  const std::string why = image_size_problem(100000, 100000, 3, 12);
  EXPECT_NE(why.find("100000x100000 pixels x 3 channels"), std::string::npos) << why;
  EXPECT_NE(why.find("335 GiB"), std::string::npos) << why;
  EXPECT_NE(why.find("268435456"), std::string::npos) << why;
  // Sizes whose products overflow 64-bit integers are still refused, not wrapped around.
  EXPECT_NE(image_size_problem(1LL << 40, 1LL << 40, 1LL << 20, 8), "");
  EXPECT_NE(image_size_problem(0, 10, 3, 8).find("expected a positive"), std::string::npos);
  EXPECT_NE(image_size_problem(10, -1, 3, 8).find("expected a positive"), std::string::npos);
}

TEST(MemoryLimits, DevicesFoldersAndMissingFilesAreRefusedBeforeReading) {
  const test::ScratchDir dir("limits_files");
  const long rss0 = peak_rss_kib();
  std::string m = refusal([] { read_input_file("/dev/zero", "scene file"); });
  EXPECT_NE(m.find("'/dev/zero'"), std::string::npos) << m;
  EXPECT_NE(m.find("not a regular file"), std::string::npos) << m;
  m = refusal([&] { read_input_file(dir.path(), "rig file"); });
  EXPECT_NE(m.find("is a folder"), std::string::npos) << m;
  m = refusal([&] { read_input_file(dir.path() / "none.json", "JSON file"); });
  EXPECT_NE(m.find("none.json"), std::string::npos) << m;
  EXPECT_NE(m.find("no such file"), std::string::npos) << m;
  // Read through the JSON reader too, with the location given.
  m = refusal([] { read_json_file("/dev/zero"); });
  EXPECT_NE(m.find("not a regular file"), std::string::npos) << m;
  m = refusal([] { check_input_file("/dev/zero", "scene file", kMaxTextFileBytes, SourceLocation{"rig.yaml", 2, 8}); });
  EXPECT_EQ(m.rfind("rig.yaml:2:8: cannot open scene file '/dev/zero'", 0), 0u) << m;
  EXPECT_LT(peak_rss_kib() - rss0, 64 * 1024);
}

TEST(MemoryLimits, FileAboveTheLimitIsRefusedByItsSize) {
  const test::ScratchDir dir("limits_size");
  // Sparse: 64 MiB + 1 byte on paper, nothing on disk; refused without a read.
  const fs::path big = dir.write("big.json", "");
  fs::resize_file(big, kMaxTextFileBytes + 1);
  const long rss0 = peak_rss_kib();
  const std::string m = refusal([&] { read_json_file(big); });
  EXPECT_NE(m.find("big.json"), std::string::npos) << m;
  EXPECT_NE(m.find("64 MiB"), std::string::npos) << m;
  EXPECT_NE(m.find(std::to_string(kMaxTextFileBytes + 1) + " bytes"), std::string::npos) << m;
  EXPECT_LT(peak_rss_kib() - rss0, 32 * 1024);
  // At the limit a file is read whole (a small limit keeps the test small).
  const fs::path ok = dir.write("ok.txt", std::string(1000, 'a'));
  EXPECT_EQ(read_input_file(ok, "text", 1000), std::string(1000, 'a'));
  EXPECT_NE(refusal([&] { read_input_file(ok, "text", 999); }).find("expected at most 999 bytes"), std::string::npos);
}

TEST(MemoryLimits, CameraSizesInJsonAreRangeChecked) {
  // A width beyond int range is refused by value, not cast.
  Json j = to_json(CameraModel::pinhole(64, 48, 50, 50));
  j["width"] = 1e12;
  EXPECT_NE(refusal([&] { camera_from_json(j, "truth.json: camera"); }).find("key 'width' must be an integer in 1..1048576"),
            std::string::npos);
  j["width"] = 64.5;
  EXPECT_NE(refusal([&] { camera_from_json(j, "truth.json: camera"); }).find("key 'width'"), std::string::npos);
  j["width"] = 64;
  EXPECT_EQ(camera_from_json(j, "truth.json: camera").width, 64);
}

}  // namespace
}  // namespace lfsim
