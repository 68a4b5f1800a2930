// Helpers of the formats tests: scratch folders, JSON edits, error text.
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <string>

#include "lfsim/core/error.h"
#include "lfsim/core/json.h"

namespace lfsim::formats::test {

inline std::filesystem::path scratch(const std::string& name) {
  const std::filesystem::path p = std::filesystem::path(::testing::TempDir()) / ("lfsim_formats_" + name);
  std::filesystem::remove_all(p);
  std::filesystem::create_directories(p);
  return p;
}

inline std::string read_text(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The message of the InputError `f` throws ("" and a test failure when it does not).
inline std::string input_error(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no InputError";
  return "";
}

// Expects the message to name the file and the key path, and say what was expected.
#define EXPECT_NAMES(message, file, key_path, expected)                                  \
  do {                                                                                   \
    const std::string m_ = (message);                                                    \
    EXPECT_NE(m_.find(std::string(file) + ": " + (key_path) + ": expected"), std::string::npos) << m_; \
    EXPECT_NE(m_.find(expected), std::string::npos) << m_;                               \
  } while (0)

inline Mat4 rigid_matrix(const Vec3& omega, const Vec3& t) {
  Mat4 m = Mat4::Identity();
  m.topLeftCorner<3, 3>() = so3_exp(omega);
  m.topRightCorner<3, 1>() = t;
  return m;
}

inline Rigid3 rigid(const Vec3& omega, const Vec3& t) {
  Rigid3 T = Rigid3::Identity();
  T.linear() = so3_exp(omega);
  T.translation() = t;
  return T;
}

}  // namespace lfsim::formats::test
