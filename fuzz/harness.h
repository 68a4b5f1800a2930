// Shared by the fuzz harnesses (one per input kind, docs/testing.md, "Fuzzing"). Each
// harness defines LLVMFuzzerTestOneInput, which libFuzzer calls in the fuzz
// build (-DLFSIM_FUZZ=ON) and regression_main.cpp calls once per corpus file
// in the normal build. A documented refusal (InputError) is a normal outcome;
// anything else that escapes (another exception, a crash, a sanitizer report,
// a hang) is a finding.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <system_error>

#include "lfsim/core/error.h"

namespace lfsim::fuzz {

inline std::string text(const std::uint8_t* data, std::size_t size) {
  return std::string(reinterpret_cast<const char*>(data), size);
}

// A folder of this process for entry points that read files: in /dev/shm
// when the machine has one (no disk traffic per execution); removed at exit.
inline const std::filesystem::path& scratch_dir() {
  static const std::filesystem::path dir = [] {
    namespace fs = std::filesystem;
    const fs::path base = fs::is_directory("/dev/shm") ? fs::path("/dev/shm") : fs::temp_directory_path();
    const fs::path d = base / ("lfsim-fuzz-" + std::to_string(::getpid()));
    fs::create_directories(d);
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(scratch_dir(), ec);
    });
    return d;
  }();
  return dir;
}

// Writes the input to scratch_dir()/name and returns that path.
inline std::filesystem::path write_input(const std::string& name, const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path p = scratch_dir() / name;
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return p;
}

// Runs f(): true when it refused the input with an InputError. Every other
// exception escapes (libFuzzer reports it as a crash; the regression runner
// names the input).
template <typename F>
bool refused(F&& f) {
  try {
    f();
    return false;
  } catch (const InputError&) {
    return true;
  }
}

}  // namespace lfsim::fuzz
