// Two `lfsim simulate` runs on one output folder: the second is refused with
// exit 2 naming the first one's pid (an advisory lock on OUTPUT/.lfsim-lock),
// and writes nothing; a lock file left by a killed run is taken over, and a
// finished dataset holds no lock file.
#include <gtest/gtest.h>
#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <string>
#include <thread>

#include "run_lfsim.h"
#include "scratch_dir.h"

namespace {

namespace fs = std::filesystem;
using lfsim::test::LfsimProcess;
using lfsim::test::read_text;
using lfsim::test::run_lfsim;
using lfsim::test::ScratchDir;

std::string rig_yaml(int rows, int width, int spp) {
  return "scene: tagroom\n"
         "camera: {width: " + std::to_string(width) + ", height: " + std::to_string(width * 3 / 4) +
         ", fx: " + std::to_string(width) + ", fy: " + std::to_string(width) + "}\n"
         "render: {spp: " + std::to_string(spp) + ", integrator: direct, seed: 3}\n"
         "path: {type: grid, rows: " + std::to_string(rows) + ", columns: " + std::to_string(rows) +
         ", spacing: 0.1, centre: [0, 1.45, 1.35], target: [0, 0.95, -0.6], up: [0, 1, 0]}\n";
}

TEST(FolderLock, SimulateRefusesAFolderAnotherProcessHoldsNamingIt) {
  ScratchDir dir("folder_lock_held");
  const fs::path rig = dir.write("rig.yaml", rig_yaml(2, 64, 1));
  const fs::path out = dir.path() / "ds";
  fs::create_directories(out);
  // This test process holds the lock, as a running simulate would.
  const int fd = ::open((out / ".lfsim-lock").c_str(), O_RDWR | O_CREAT, 0644);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::flock(fd, LOCK_EX | LOCK_NB), 0);
  const std::string pid = std::to_string(::getpid());
  ASSERT_EQ(::write(fd, (pid + "\n").data(), pid.size() + 1), static_cast<ssize_t>(pid.size() + 1));
  const auto r = run_lfsim({"simulate", rig.string(), "-o", out.string(), "-q"}, dir.path() / "log");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("another lfsim simulate (pid " + pid + ")"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(out.string()), std::string::npos) << r.err;
  // Nothing but the lock file.
  int entries = 0;
  for (const auto& e : fs::directory_iterator(out)) {
    ++entries;
    EXPECT_EQ(e.path().filename(), ".lfsim-lock");
  }
  EXPECT_EQ(entries, 1);
  ::close(fd);
  // Released (as when its holder dies), the stale file is taken over: the run
  // finishes and removes it.
  const auto r2 = run_lfsim({"simulate", rig.string(), "-o", out.string(), "-q"}, dir.path() / "log2");
  EXPECT_EQ(r2.exit_code, 0) << r2.err;
  EXPECT_TRUE(fs::exists(out / "dataset.json"));
  EXPECT_FALSE(fs::exists(out / ".lfsim-lock"));
}

TEST(FolderLock, TwoSimulateProcessesOnOneFolder) {
  ScratchDir dir("folder_lock_two");
  // Enough views that the first run is still rendering when the second starts.
  const fs::path rig = dir.write("rig.yaml", rig_yaml(5, 160, 16));
  const fs::path out = dir.path() / "ds";
  LfsimProcess first({"simulate", rig.string(), "-o", out.string(), "-q"}, dir.path() / "log1");
  ASSERT_TRUE(first.started());
  // Wait until the first run holds the lock (its pid in the file).
  std::string holder;
  while (!first.exited()) {
    holder = read_text(out / ".lfsim-lock");
    if (!holder.empty() && holder.back() == '\n') break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_FALSE(first.exited()) << "the first run ended before it was seen holding the lock";
  LfsimProcess second({"simulate", rig.string(), "-o", out.string(), "-q"}, dir.path() / "log2");
  const auto r2 = second.wait();
  if (first.exited()) GTEST_SKIP() << "the first run finished before the second was refused";
  EXPECT_EQ(r2.exit_code, 2) << r2.err;
  holder.pop_back();
  EXPECT_NE(r2.err.find("(pid " + holder + ")"), std::string::npos) << r2.err;
  // The first run is not disturbed: it finishes, and leaves no lock file.
  const auto r1 = first.wait();
  EXPECT_EQ(r1.exit_code, 0) << r1.err;
  EXPECT_TRUE(fs::exists(out / "dataset.json"));
  EXPECT_FALSE(fs::exists(out / ".lfsim-lock"));
}

}  // namespace
