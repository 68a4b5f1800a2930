// A folder that the test processes of one suite make once and then share.
// ctest runs every test in a process of its own, so a suite's
// SetUpTestSuite runs again for each of its tests; a simulated (and
// calibrated) dataset that the tests only read can instead be made by the
// first of them and reused by the rest, and by later runs.
//
// shared_folder(name, key, make) returns <dir of the test executable>/shared/<name>:
// reused when its stamp file holds `key` plus the size and modification
// time of the lfsim binary and of the test executable (so a rebuild, or
// another rig text in the key, makes it again); otherwise removed and made by `make(folder)`, which
// returns false (or fails an assertion) when it could not. The tests must
// not write into it. An exclusive lock on <name>.lock is held while the
// folder is made, a shared one while this process may read it (until it
// exits), so two processes never make it at once and none is made again
// under a reader. LFSIM_TEST_NO_SHARED=1 makes a fresh folder each time
// (under the test temporary directory, kept like a ScratchDir).
#pragma once

#include <algorithm>
#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <system_error>
#include <vector>

#include <gtest/gtest.h>

#include "scratch_dir.h"

namespace lfsim::test {

namespace shared_folder_detail {

inline std::string read_all(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// A file's identity: a rebuild changes its modification time.
inline std::string file_identity(const std::filesystem::path& p) {
  struct stat st {};
  if (::stat(p.c_str(), &st) != 0) return p.string() + " missing";
  return p.string() + " " + std::to_string(st.st_size) + " " + std::to_string(st.st_mtim.tv_sec) + "." +
         std::to_string(st.st_mtim.tv_nsec);
}

// The lfsim binary's and this test executable's identities.
inline std::string binary_identity() {
  std::error_code ec;
  std::string id = file_identity(std::filesystem::read_symlink("/proc/self/exe", ec));
#ifdef LFSIM_BINARY
  id += "\n" + file_identity(LFSIM_BINARY);
#endif
  // The built-in scenes and rigs are read from the source tree at run time:
  // an edited scene, texture or rig file makes the data stale too.
  const auto tree = [&](const char* dir) {
    std::vector<std::string> files;
    for (const auto& e : std::filesystem::recursive_directory_iterator(dir, ec))
      if (e.is_regular_file(ec)) files.push_back(file_identity(e.path()));
    std::sort(files.begin(), files.end());
    for (const std::string& f : files) id += "\n" + f;
  };
#ifdef LFSIM_SCENE_DIR
  tree(LFSIM_SCENE_DIR);
#endif
#ifdef LFSIM_RIG_DIR
  tree(LFSIM_RIG_DIR);
#endif
  return id;
}

inline std::filesystem::path root() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  return (ec ? std::filesystem::path(::testing::TempDir()) : exe.parent_path()) / "shared";
}

}  // namespace shared_folder_detail

inline std::filesystem::path shared_folder(const std::string& name, const std::string& key,
                                           const std::function<bool(const std::filesystem::path&)>& make) {
  namespace fs = std::filesystem;
  namespace d = shared_folder_detail;
  if (const char* no = std::getenv("LFSIM_TEST_NO_SHARED"); no && std::string(no) == "1") {
    static std::map<std::string, std::unique_ptr<ScratchDir>> fresh;
    auto& slot = fresh[name];
    if (!slot) {
      slot = std::make_unique<ScratchDir>("shared_" + name);
      if (!make(slot->path() / name)) ADD_FAILURE() << "making the shared folder " << name << " failed";
    }
    return slot->path() / name;
  }
  const fs::path dir = d::root() / name, stamp = d::root() / (name + ".key");
  fs::create_directories(d::root());
  const std::string want = key + "\n" + d::binary_identity() + "\n";
  // Kept open (and locked) until the process exits: one per name.
  static std::map<std::string, int> locks;
  int& fd = locks[name];
  if (fd <= 0) fd = ::open((d::root() / (name + ".lock")).c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) {
    ADD_FAILURE() << "cannot open the lock of the shared folder " << dir;
    return dir;
  }
  const auto valid = [&] { return fs::is_directory(dir) && d::read_all(stamp) == want; };
  for (;;) {
    ::flock(fd, LOCK_SH);  // waits while another process makes the folder
    if (valid()) return dir;
    // Stale or missing. Converting to exclusive drops the shared lock first;
    // when another process holds the lock (making the folder, or reading an
    // older one until it exits), try again shortly.
    if (::flock(fd, LOCK_EX | LOCK_NB) == 0) break;
    ::usleep(50 * 1000);
  }
  if (!valid()) {
    std::error_code ec;
    fs::remove(stamp, ec);
    fs::remove_all(dir, ec);
    const bool ok = make(dir) && !::testing::Test::HasFatalFailure();
    if (ok) {
      std::ofstream(stamp, std::ios::binary) << want;
    } else {
      ADD_FAILURE() << "making the shared folder " << dir << " failed";
    }
  }
  ::flock(fd, LOCK_SH);
  return dir;
}

}  // namespace lfsim::test
