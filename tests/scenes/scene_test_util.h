// Helpers shared by the scene tests: temporary folders and error matching.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <string>

#include "lfsim/core/error.h"
#include "scratch_dir.h"

namespace lfsim::scenes::testing {

// A fresh folder for one test (tests/common/scratch_dir.h).
using TempDir = lfsim::test::ScratchDir;

// Runs `f`, which must throw InputError; returns it (or a default-constructed
// error after recording a failure).
inline InputError expect_input_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e;
  }
  ADD_FAILURE() << "expected an InputError, nothing was thrown";
  return InputError("(nothing thrown)");
}

}  // namespace lfsim::scenes::testing
