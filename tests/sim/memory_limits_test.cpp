// Memory bounds of rig files (docs/rigs.md, Limits): a rig whose scene is
// /dev/zero, a rig or trajectory file above the size limit, a camera too
// large for memory and a parameter substitution bomb are refused at their key
// before anything is read, allocated or written.
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <filesystem>
#include <string>

#include "hostile_input.h"
#include "lfsim/core/error.h"
#include "lfsim/core/limits.h"
#include "lfsim/sim/rig.h"
#include "run_lfsim.h"
#include "scratch_dir.h"

namespace lfsim {
namespace {

namespace fs = std::filesystem;
using test::ScratchDir;

using lfsim::test::peak_rss_mib;

InputError refusal(const fs::path& rig) {
  try {
    sim::load_rig(rig.string());
  } catch (const InputError& e) {
    return e;
  }
  ADD_FAILURE() << "no InputError for " << rig;
  return InputError("(nothing thrown)");
}

const std::string kPath = "path: {type: grid, rows: 1, columns: 1, spacing: 0.1, centre: [0, 1.45, 1.35], "
                          "target: [0, 0.95, -0.6]}\n";

TEST(MemoryLimitsRig, SceneThatIsADeviceIsRefusedAtItsKey) {
  const ScratchDir dir("rig_dev_zero");
  const long rss0 = peak_rss_mib();
  const fs::path rig = dir.write("zero.yaml", "render: {spp: 1}\nscene: /dev/zero\n" + kPath);
  const InputError e = refusal(rig);
  EXPECT_EQ(e.where().file, rig.string()) << e.what();
  EXPECT_EQ(e.where().line, 2) << e.what();
  EXPECT_NE(std::string(e.what()).find("cannot open the scene file '/dev/zero': not a regular file"), std::string::npos)
      << e.what();
  EXPECT_LT(peak_rss_mib() - rss0, 32);
  // Through the command line: exit 2, and no dataset folder begun.
  const test::LfsimRun r = test::run_lfsim({"simulate", rig.string(), "-o", (dir.path() / "ds").string(), "-q"},
                                           dir.path() / "log");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("zero.yaml:2:"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir.path() / "ds"));
}

TEST(MemoryLimitsRig, RigAndTrajectoryFilesAboveTheLimitAreRefusedUnread) {
  const ScratchDir dir("rig_big");
  const long rss0 = peak_rss_mib();
  const fs::path big = dir.write("big.yaml", "");
  fs::resize_file(big, kMaxTextFileBytes + 1);  // sparse
  InputError e = refusal(big);
  EXPECT_NE(std::string(e.what()).find("cannot open rig file '" + big.string() + "'"), std::string::npos) << e.what();
  EXPECT_NE(std::string(e.what()).find("(67108865 bytes); expected at most 64 MiB"), std::string::npos) << e.what();
  e = refusal("/dev/zero");
  EXPECT_NE(std::string(e.what()).find("not a regular file"), std::string::npos) << e.what();

  const fs::path traj = dir.write("big.tum", "");
  fs::resize_file(traj, kMaxTextFileBytes + 1);
  const fs::path rig = dir.write("tum.yaml", "scene: tagroom\npath:\n  type: tum\n  file: big.tum\n");
  e = refusal(rig);
  EXPECT_EQ(e.where().line, 4) << e.what();
  EXPECT_NE(std::string(e.what()).find("cannot open the TUM trajectory"), std::string::npos) << e.what();
  EXPECT_LT(peak_rss_mib() - rss0, 32);
}

TEST(MemoryLimitsRig, CameraTooLargeForMemoryIsRefusedAtItsWidth) {
  const ScratchDir dir("rig_camera");
  const fs::path rig = dir.write("cam.yaml", "scene: tagroom\nrender: {spp: 1}\ncamera:\n  width: 100000\n  height: 100000\n"
                                             "  fx: 1000\n  fy: 1000\n" + kPath);
  const InputError e = refusal(rig);
  EXPECT_EQ(e.where().line, 4) << e.what();
  // 1e10 pixels x 3 channels x 8 bytes = 223.5 GiB.
  EXPECT_NE(std::string(e.what()).find("100000x100000 pixels x 3 channels, which would take 224 GiB"), std::string::npos)
      << e.what();
  const test::LfsimRun r = test::run_lfsim({"simulate", rig.string(), "-o", (dir.path() / "ds").string(), "-q"},
                                           dir.path() / "log");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_FALSE(fs::exists(dir.path() / "ds"));
}

TEST(MemoryLimitsRig, ParameterSubstitutionIsBounded) {
  const ScratchDir dir("rig_bomb");
  // A 100 KiB parameter named twenty times in one value: 2 MB, beyond 1 MiB.
  const std::string p(100 * 1024, 'x');
  std::string uses;
  for (int i = 0; i < 20; ++i) uses += "$p";
  const fs::path one = dir.write("one.yaml", "parameters: {p: " + p + "}\nscene: tagroom\nname: " + uses + "\n" + kPath);
  InputError e = refusal(one);
  EXPECT_EQ(e.where().line, 3) << e.what();
  EXPECT_NE(std::string(e.what()).find("name: the value grows beyond 1.0 MiB by parameter substitution"),
            std::string::npos) << e.what();
  // Ten uses a value (1000 KiB, within the limit) in 70 values: 68 MiB in all, beyond 64 MiB.
  std::string list = "defines:\n";
  for (int i = 0; i < 70; ++i) list += "  d" + std::to_string(i) + ": " + uses.substr(0, 20) + "\n";
  const fs::path many = dir.write("many.yaml", "parameters: {p: " + p + "}\nscene: tagroom\n" + list + kPath);
  const long rss0 = peak_rss_mib();
  e = refusal(many);
  // 64 MiB / 1000 KiB = 65.5: the 66th value (d65, on line 4 + 65) is the first beyond.
  EXPECT_EQ(e.where().line, 4 + 65) << e.what();
  EXPECT_NE(std::string(e.what()).find("expected at most 64 MiB in one rig"), std::string::npos) << e.what();
  EXPECT_LT(peak_rss_mib() - rss0, 300);
}

}  // namespace
}  // namespace lfsim
