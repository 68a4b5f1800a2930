// Objects nested deeper than kMaxObjectDepth (shapes, twosided and blendbsdf
// chains 10^4 deep crashed the loader by recursion) are refused at the first
// object too deep, with its line; kMaxObjectDepth nested objects load.
#include <gtest/gtest.h>

#include <string>

#include "lfsim/scenes/loader.h"
#include "scene_test_util.h"

namespace lfsim::scenes {
namespace {

// One object per line from line 2 on: object k (1-based) is on line k + 1.
std::string chain(const std::string& version, const std::string& open, const std::string& leaf,
                  const std::string& close, int n) {
  std::string xml = "<scene version=\"" + version + "\">\n";
  for (int k = 0; k < n; ++k) xml += open + "\n";
  xml += leaf + "\n";
  for (int k = 0; k < n; ++k) xml += close + "\n";
  return xml + "</scene>\n";
}

// Depth of the nested chain below <scene>: the outer shape, n BSDFs and the leaf.
std::string bsdf_chain(const std::string& open, int n) {
  std::string xml = "<scene version=\"3.0.0\">\n<shape type=\"sphere\">\n";
  for (int k = 0; k < n; ++k) xml += open + "\n";
  xml += "<bsdf type=\"diffuse\"/>\n";
  for (int k = 0; k < n; ++k) xml += "</bsdf>\n";
  return xml + "</shape>\n</scene>\n";
}

void expect_too_deep(const std::string& xml, const std::string& tag) {
  const InputError e = testing::expect_input_error([&] { load_scene_string(xml, "."); });
  const std::string what = e.what();
  // Object kMaxObjectDepth + 1 sits on line kMaxObjectDepth + 2.
  EXPECT_EQ(e.where().line, kMaxObjectDepth + 2) << what;
  EXPECT_NE(what.find(tag + " is nested 65 objects deep"), std::string::npos) << what;
  EXPECT_NE(what.find("at most 64 nested objects"), std::string::npos) << what;
}

TEST(NestingDepth, ChainsTenThousandDeepAreRefusedAtTheFirstObjectTooDeep) {
  ASSERT_EQ(kMaxObjectDepth, 64);  // documented in docs/scene-format.md
  expect_too_deep(chain("3.0.0", "<shape type=\"sphere\">", "<bsdf type=\"diffuse\"/>", "</shape>", 10000),
                  "<shape type=\"sphere\">");
  expect_too_deep(bsdf_chain("<bsdf type=\"twosided\">", 10000), "<bsdf type=\"twosided\">");
  expect_too_deep(bsdf_chain("<bsdf type=\"blendbsdf\"><float name=\"weight\" value=\"0.5\"/>", 10000),
                  "<bsdf type=\"blendbsdf\">");
}

TEST(NestingDepth, LegacyFilesTooDeepAreRefusedAfterTheirUpgrade) {
  // The Mitsuba 0.5 upgrade walks every element before the loader counts.
  expect_too_deep(chain("0.5.0", "<shape type=\"sphere\">", "<bsdf type=\"diffuse\"/>", "</shape>", 100000),
                  "<shape type=\"sphere\">");
}

TEST(NestingDepth, TheLimitItselfLoads) {
  // shape + 62 twosided + diffuse = 64 nested objects.
  const NodePtr scene = load_scene_string(bsdf_chain("<bsdf type=\"twosided\">", kMaxObjectDepth - 2), ".");
  ASSERT_EQ(scene->children.size(), 1u);
  int depth = 0;
  for (const SceneNode* n = scene.get(); !n->children.empty(); n = n->children.front().get()) ++depth;
  EXPECT_EQ(depth, kMaxObjectDepth);
  // One more is refused: the leaf is then object 65.
  expect_too_deep(bsdf_chain("<bsdf type=\"twosided\">", kMaxObjectDepth - 1), "<bsdf type=\"diffuse\">");
}

}  // namespace
}  // namespace lfsim::scenes
