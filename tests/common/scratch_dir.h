// A scratch folder for one test (or one suite), under the test temporary
// directory, removed with the object unless a test has failed, when it is
// kept for inspection and its path printed. Its name carries a tag, the
// process id and a counter, so test processes running in parallel never
// share one. LFSIM_KEEP=1 in the environment keeps every folder. The one
// scratch-folder helper of the tests.
#pragma once

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <system_error>

#include <gtest/gtest.h>

namespace lfsim::test {

class ScratchDir {
 public:
  explicit ScratchDir(const std::string& tag = "scratch") {
    static int counter = 0;
    path_ = std::filesystem::path(::testing::TempDir()) /
            ("lfsim_" + tag + "_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScratchDir() {
    if (::testing::Test::HasFailure() || ::testing::UnitTest::GetInstance()->Failed() || std::getenv("LFSIM_KEEP")) {
      std::printf("kept %s for inspection\n", path_.c_str());
      return;
    }
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  ScratchDir(const ScratchDir&) = delete;
  ScratchDir& operator=(const ScratchDir&) = delete;

  const std::filesystem::path& path() const { return path_; }
  // Writes `bytes` to `name` (relative to the folder, as given; its folders
  // are created) and returns its path.
  std::filesystem::path write(const std::string& name, const std::string& bytes) const {
    const std::filesystem::path p = path_ / name;
    std::filesystem::create_directories(p.parent_path());
    std::ofstream(p, std::ios::binary) << bytes;
    return p;
  }

 private:
  std::filesystem::path path_;
};

}  // namespace lfsim::test
