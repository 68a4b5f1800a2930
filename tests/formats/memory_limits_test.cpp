// The typed readers of dataset.json, truth.json, calibration.json and
// verification.json read through the one bounded reader (core/limits.h): a
// file above 64 MiB or a device is refused naming the file and its size,
// before anything is read.
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <filesystem>
#include <functional>
#include <string>

#include "hostile_input.h"
#include "lfsim/core/limits.h"
#include "lfsim/formats/calibration.h"
#include "lfsim/formats/dataset.h"
#include "lfsim/formats/truth.h"
#include "lfsim/formats/verification.h"
#include "scratch_dir.h"

namespace lfsim::formats {
namespace {

namespace fs = std::filesystem;

using lfsim::test::refusal;

using lfsim::test::peak_rss_mib;

TEST(MemoryLimitsFormats, OversizedJsonFilesAreRefusedUnread) {
  const test::ScratchDir dir("formats_big");
  for (const std::string name : {"dataset.json", "truth.json", "calibration.json", "verification.json"}) {
    const fs::path f = dir.write(name, "");
    fs::resize_file(f, kMaxTextFileBytes + 1);  // sparse: nothing on disk
  }
  const long rss0 = peak_rss_mib();
  for (const std::string& m : {refusal([&] { read_dataset(dir.path()); }), refusal([&] { read_truth(dir.path()); }),
                               refusal([&] { read_calibration(dir.path() / "calibration.json"); }),
                               refusal([&] { read_verification(dir.path() / "verification.json"); })}) {
    EXPECT_NE(m.find("cannot open JSON file '" + dir.path().string() + "/"), std::string::npos) << m;
    EXPECT_NE(m.find("(67108865 bytes); expected at most 64 MiB"), std::string::npos) << m;
  }
  EXPECT_LT(peak_rss_mib() - rss0, 32);
  // A device is refused too (read_calibration finds no regular file there).
  const std::string m = refusal([] { read_calibration("/dev/zero"); });
  EXPECT_EQ(m.rfind("/dev/zero: ", 0), 0u) << m;
}

}  // namespace
}  // namespace lfsim::formats
