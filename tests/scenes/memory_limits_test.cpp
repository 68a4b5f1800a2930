// Memory bounds of the scene loader (docs/scene-format.md, Limits): a
// <default> substitution bomb, substitution that adds up over many
// attributes, inclusions that add up, files above the size limit, and
// transforms beyond the renderer's float range, each refused at its line
// before the memory is taken.
#include <gtest/gtest.h>
#include <sys/resource.h>

#include <filesystem>
#include <string>

#include "hostile_input.h"
#include "lfsim/core/limits.h"
#include "lfsim/scenes/loader.h"
#include "scene_test_util.h"

namespace lfsim::scenes {
namespace {

namespace fs = std::filesystem;
using testing::expect_input_error;
using testing::TempDir;

constexpr std::size_t kValueLimit = std::size_t{1} << 20;   // docs/scene-format.md
constexpr std::size_t kTotalLimit = std::size_t{64} << 20;  // docs/scene-format.md

using lfsim::test::peak_rss_mib;

// a0 holds 10 characters, a_k names a_(k-1) ten times: 10^(k+1) characters.
std::string bomb(int levels) {
  std::string xml = "<scene version=\"3.0.0\">\n<default name=\"a0\" value=\"xxxxxxxxxx\"/>\n";
  for (int k = 1; k <= levels; ++k) {
    std::string v;
    for (int r = 0; r < 10; ++r) v += "$a" + std::to_string(k - 1);
    xml += "<default name=\"a" + std::to_string(k) + "\" value=\"" + v + "\"/>\n";
  }
  return xml + "<shape type=\"sphere\"><string name=\"s\" value=\"$a" + std::to_string(levels) + "\"/></shape>\n</scene>\n";
}

TEST(MemoryLimitsScene, DefaultBombIsRefusedAtTheFirstValueBeyondTheLimit) {
  const TempDir dir("bomb");
  const fs::path file = dir.write("bomb.xml", bomb(12));  // 10^13 characters at the end
  // The first default that grows beyond 1 MiB: 10^(k+1) > 2^20.
  int k = 1;
  long long size = 100;
  while (size <= static_cast<long long>(kValueLimit)) size *= 10, ++k;
  EXPECT_EQ(k, 6);
  const long rss0 = peak_rss_mib();
  const InputError e = expect_input_error([&] { load_scene_file(file); });
  EXPECT_EQ(e.where().file, file.string()) << e.what();
  EXPECT_EQ(e.where().line, 2 + k) << e.what();  // a0 is on line 2
  const std::string m = e.what();
  EXPECT_NE(m.find("grows beyond 1.0 MiB by $name substitution"), std::string::npos) << m;
  EXPECT_NE(m.find("$a" + std::to_string(k - 1) + " of 977 KiB"), std::string::npos) << m;  // 10^6 bytes
  EXPECT_LT(peak_rss_mib() - rss0, 200);
  // Below the limit the same chain loads, and expands exactly.
  const NodePtr s = load_scene_string(bomb(4), dir.path());
  EXPECT_EQ(s->children.at(0)->params.at(0).s, std::string(100000, 'x'));
}

TEST(MemoryLimitsScene, SubstitutionAddsUpOverAttributes) {
  // A 600 KiB default (not substituted itself) used by many attributes: each
  // is within the value limit, their sum is not.
  const std::size_t big = 600 * 1024;
  std::string xml = "<scene version=\"3.0.0\">\n<default name=\"big\" value=\"" + std::string(big, 'y') +
                    "\"/>\n<shape type=\"sphere\">\n";
  const int n = 130;
  for (int i = 0; i < n; ++i) xml += "<string name=\"p" + std::to_string(i) + "\" value=\"$big\"/>\n";
  xml += "</shape>\n</scene>\n";
  const std::size_t first_over = kTotalLimit / big + 1;  // 1-based attribute
  ASSERT_LT(first_over, static_cast<std::size_t>(n));
  const long rss0 = peak_rss_mib();
  const InputError e = expect_input_error([&] { load_scene_string(xml, fs::temp_directory_path()); });
  EXPECT_EQ(e.where().line, static_cast<int>(3 + first_over)) << e.what();
  EXPECT_NE(std::string(e.what()).find("expected at most 64 MiB in one scene"), std::string::npos) << e.what();
  EXPECT_LT(peak_rss_mib() - rss0, 400);
}

TEST(MemoryLimitsScene, InclusionsAddUp) {
  const TempDir dir("include_sum");
  // One file of about 1 MiB included again and again (no cycle): the sum is bounded.
  const std::string part = "<scene version=\"3.0.0\">\n<!-- " + std::string(1 << 20, 'z') + " -->\n</scene>\n";
  dir.write("part.xml", part);
  std::string head = "<scene version=\"3.0.0\">\n";
  std::string body;
  const int n = 70;
  for (int i = 0; i < n; ++i) body += "<include filename=\"part.xml\"/>\n";
  const std::string xml = head + body + "</scene>\n";
  const fs::path main = dir.write("main.xml", xml);
  // The first inclusion that brings the sum above 64 MiB.
  const std::size_t first_over = (kTotalLimit - xml.size()) / part.size() + 1;
  ASSERT_LT(first_over, static_cast<std::size_t>(n));
  const InputError e = expect_input_error([&] { load_scene_file(main); });
  EXPECT_EQ(e.where().file, main.string()) << e.what();
  EXPECT_EQ(e.where().line, static_cast<int>(1 + first_over)) << e.what();
  EXPECT_NE(std::string(e.what()).find("expected at most 64 MiB in all"), std::string::npos) << e.what();
}

TEST(MemoryLimitsScene, FilesAboveTheLimitAreRefusedUnread) {
  const TempDir dir("big_scene");
  // Sparse files: 64 MiB + 1 byte on paper, nothing on disk.
  const fs::path big = dir.write("big.xml", "");
  fs::resize_file(big, kMaxTextFileBytes + 1);
  const long rss0 = peak_rss_mib();
  InputError e = expect_input_error([&] { load_scene_file(big); });
  EXPECT_NE(std::string(e.what()).find("cannot open scene file '" + big.string() + "'"), std::string::npos) << e.what();
  EXPECT_NE(std::string(e.what()).find("(67108865 bytes); expected at most 64 MiB"), std::string::npos) << e.what();
  // Included, it is refused at the include's line.
  const fs::path main = dir.write("main.xml", "<scene version=\"3.0.0\">\n\n<include filename=\"big.xml\"/>\n</scene>\n");
  e = expect_input_error([&] { load_scene_file(main); });
  EXPECT_EQ(e.where().file, main.string()) << e.what();
  EXPECT_EQ(e.where().line, 3) << e.what();
  EXPECT_NE(std::string(e.what()).find("included scene file"), std::string::npos) << e.what();
  // And so is a spectrum file.
  const fs::path spd = dir.write("big.spd", "");
  fs::resize_file(spd, kMaxTextFileBytes + 1);
  e = expect_input_error([&] {
    load_scene_string("<scene version=\"3.0.0\">\n<emitter type=\"constant\">\n<spectrum name=\"radiance\" "
                      "filename=\"big.spd\"/></emitter></scene>",
                      dir.path());
  });
  EXPECT_EQ(e.where().line, 3) << e.what();
  EXPECT_NE(std::string(e.what()).find("cannot open spectrum file"), std::string::npos) << e.what();
  EXPECT_LT(peak_rss_mib() - rss0, 32);
}

NodePtr shape_with(const std::string& transform_ops) {
  return load_scene_string("<scene version=\"3.0.0\">\n<shape type=\"cube\">\n<transform name=\"to_world\">" +
                               transform_ops + "</transform>\n</shape>\n</scene>",
                           fs::temp_directory_path());
}

TEST(MemoryLimitsScene, TransformsBeyondFloatRangeAreRefusedAtTheirLine) {
  for (const std::string ops : {"<scale value=\"1e39\"/>", "<translate x=\"-4e38\"/>",
                                "<scale value=\"1e20\"/><scale value=\"1e20\"/>",
                                // Composed to infinity: not taken for a singular matrix.
                                "<scale value=\"1e200\"/><scale value=\"1e200\"/>",
                                "<matrix value=\"1 0 0 1e300  0 1 0 0  0 0 1 0  0 0 0 1\"/>"}) {
    const InputError e = expect_input_error([&] { shape_with(ops); });
    EXPECT_EQ(e.where().line, 3) << ops << ": " << e.what();
    EXPECT_NE(std::string(e.what()).find("beyond the renderer's float range"), std::string::npos) << e.what();
  }
  // What is within float range once composed is kept as it is.
  EXPECT_EQ(shape_with("<scale value=\"1e20\"/><scale value=\"1e-20\"/>")->children.at(0)->params.at(0).m(0, 0), 1.0);
  EXPECT_EQ(shape_with("<translate x=\"3e38\"/>")->children.at(0)->params.at(0).m(0, 3), 3e38);
}

}  // namespace
}  // namespace lfsim::scenes
