// Helpers of the COLMAP and HCI import tests: small simulated datasets,
// small PNG files, and the refusal check every malformed input must pass
// (exit 2, stderr naming the file and what was wrong, nothing written).
#pragma once

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "run_lfsim.h"

namespace lfsim::test {

// Simulates `rig_text` into <dir>/ds (stdout and stderr stay in `dir`).
inline std::filesystem::path simulate_rig(const std::filesystem::path& dir, const std::string& rig_text) {
  std::ofstream(dir / "rig.yaml") << rig_text;
  const LfsimRun r = run_lfsim({"simulate", (dir / "rig.yaml").string(), "-o", (dir / "ds").string(), "-q"}, dir);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return dir / "ds";
}

// A W x H RGB PNG with a pattern that differs between seeds.
inline void write_test_png(const std::filesystem::path& file, int width, int height, int seed) {
  std::filesystem::create_directories(file.parent_path());
  cv::Mat m(height, width, CV_8UC3);
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x)
      m.at<cv::Vec3b>(y, x) = cv::Vec3b(static_cast<unsigned char>(x * 7 + seed * 31),
                                        static_cast<unsigned char>(y * 11 + seed), static_cast<unsigned char>((x ^ y) + seed));
  ASSERT_TRUE(cv::imwrite(file.string(), m)) << file;
}

inline void write_text(const std::filesystem::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out << text;
  ASSERT_TRUE(out.good()) << file;
}

// `lfsim lightfield build input -o <out>/x.slab` must exit 2 with stderr
// naming `file` and containing `what`, and leave <out> empty.
inline void expect_build_refused(const std::filesystem::path& input, const std::filesystem::path& out,
                                 const std::string& file, const std::string& what,
                                 const std::vector<std::string>& extra = {}) {
  std::filesystem::create_directories(out);
  const std::filesystem::path logs = out.parent_path() / (out.filename().string() + "_logs");
  std::vector<std::string> args = {"lightfield", "build", input.string(), "-o", (out / "x.slab").string(), "-q"};
  args.insert(args.end(), extra.begin(), extra.end());
  const LfsimRun r = run_lfsim(args, logs);
  EXPECT_EQ(r.exit_code, 2) << input << ": " << r.err;
  EXPECT_NE(r.err.find(file), std::string::npos) << "stderr does not name " << file << ":\n" << r.err;
  EXPECT_NE(r.err.find(what), std::string::npos) << "stderr does not say '" << what << "':\n" << r.err;
  EXPECT_TRUE(std::filesystem::is_empty(out)) << out << " is not empty after a refused build";
}

}  // namespace lfsim::test
