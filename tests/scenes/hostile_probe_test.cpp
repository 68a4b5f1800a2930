// Scene inputs of a hostile tester that used to be ignored without a word:
// projective, all-zero and singular transforms, and the list of files a scene
// reads (which no output may overwrite).
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "lfsim/scenes/loader.h"
#include "scene_test_util.h"

namespace lfsim::scenes {
namespace {

namespace fs = std::filesystem;
using testing::expect_input_error;
using testing::TempDir;

NodePtr shape_with(const std::string& body) {
  return load_scene_string("<scene version=\"3.0.0\">\n<shape type=\"sphere\">\n" + body + "\n</shape>\n</scene>",
                           fs::temp_directory_path());
}

void expect_refused(const std::string& body, int line, const std::string& message) {
  const InputError e = expect_input_error([&] { shape_with(body); });
  EXPECT_EQ(e.where().line, line) << e.what();
  EXPECT_EQ(e.where().file, "<string>") << e.what();
  EXPECT_NE(std::string(e.what()).find(message), std::string::npos) << e.what() << "\nexpected: " << message;
}

TEST(HostileProbeScene, ProjectiveMatrixIsRefusedAtItsLine) {
  expect_refused("<transform name=\"to_world\">\n<matrix value=\"1 0 0 0  0 1 0 0  0 0 1 0  0 0 1 1\"/></transform>", 4,
                 "the last row is 0 0 1 1; expected 0 0 0 1");
  expect_refused("<transform name=\"to_world\">\n<matrix value=\"1 0 0 0  0 1 0 0  0 0 1 0  0 0 0 2\"/></transform>", 4,
                 "the last row is 0 0 0 2");
  // Not only to_world: no transform of the format is projective.
  expect_refused("<transform name=\"to_uv\"><matrix value=\"1 0 0 0  0 1 0 0  0 0 1 0  0.5 0 0 1\"/></transform>", 3,
                 "the last row is 0.5 0 0 1");
}

TEST(HostileProbeScene, AllZeroMatrixIsRefused) {
  expect_refused("<transform name=\"to_world\"><matrix value=\"0 0 0 0  0 0 0 0  0 0 0 0  0 0 0 0\"/></transform>", 3,
                 "is all zero");
  expect_refused("<transform name=\"to_world\"><matrix value=\"0 0 0  0 0 0  0 0 0\"/></transform>", 3, "is all zero");
}

TEST(HostileProbeScene, SingularToWorldIsRefusedWithItsRank) {
  // Rank 2: the third row is the sum of the first two.
  expect_refused("<transform name=\"to_world\"><matrix value=\"1 2 3 0  4 5 6 0  5 7 9 0  0 0 0 1\"/></transform>", 3,
                 "has rank 2");
  // Rank 1 by a composition of two invertible-looking operations is still rank 1.
  expect_refused("<transform name=\"to_world\"><scale x=\"1\" y=\"0\" z=\"0\"/><translate x=\"1\"/></transform>", 3,
                 "has rank 1");
  // Well conditioned enough although far from a rotation: accepted, and kept exactly.
  const NodePtr s =
      shape_with("<transform name=\"to_world\"><matrix value=\"1e5 0 0 0  0 1e-5 0 0  0 0 1 0  0 0 0 1\"/></transform>");
  ASSERT_EQ(s->children.size(), 1u);
  const Mat4 m = s->children[0]->params.at(0).m;
  EXPECT_EQ(m(0, 0), 1e5);
  EXPECT_EQ(m(1, 1), 1e-5);
  const Mat3 linear = m.topLeftCorner<3, 3>();
  EXPECT_DOUBLE_EQ(linear.determinant(), 1.0);
}

TEST(HostileProbeScene, HugeAttributeValueIsCutInTheMessage) {
  const std::string huge = "x" + std::string(100000, '7');
  for (const std::string& body : {"<float name=\"radius\" value=\"" + huge + "\"/>",
                                  "<rgb name=\"r\" value=\"1, 2, " + huge + "\"/>",
                                  "<boolean name=\"b\" value=\"" + huge + "\"/>",
                                  "<float name=\"" + huge + "\" value=\"x\"/>"}) {
    const InputError e = expect_input_error([&] { shape_with(body); });
    const std::string m = e.what();
    EXPECT_LT(m.size(), 1000u) << m.substr(0, 2000);
    EXPECT_NE(m.find("\u2026 (100001 characters)"), std::string::npos) << m.substr(0, 2000);
    EXPECT_EQ(e.where().line, 3) << m.substr(0, 2000);
  }
}

TEST(HostileProbeScene, LookatFarAwayIsNotTakenForTargetEqualsOrigin) {
  // Norms of 1e308 overflow a plain norm: the old test said "target equals origin".
  expect_refused("<transform name=\"to_world\"><lookat origin=\"1e308, 0, 0\" target=\"0, 0, 0\" up=\"0, 1, 0\"/>"
                 "</transform>", 3, "<lookat> origin beyond the renderer's float range");
  const InputError e = expect_input_error([] {
    shape_with("<transform name=\"to_world\"><lookat origin=\"1e30, 0, 0\" target=\"1e30, 0, 0\" up=\"0, 1, 0\"/></transform>");
  });
  EXPECT_NE(std::string(e.what()).find("target equals origin"), std::string::npos) << e.what();
  // Far but within range, and distinct: accepted, the direction exact.
  const NodePtr s = shape_with(
      "<transform name=\"to_world\"><lookat origin=\"1e30, 0, 0\" target=\"0, 0, 0\" up=\"0, 1, 0\"/></transform>");
  const Mat4 m = s->children.at(0)->params.at(0).m;
  EXPECT_EQ(m(0, 2), -1.0);
  EXPECT_EQ(m(0, 3), 1e30);
}

TEST(HostileProbeScene, SceneListsEveryFileItReads) {
  const TempDir dir("hostile_scene_files");
  const fs::path d = fs::absolute(dir.path());
  fs::create_directories(d / "parts");
  std::ofstream(d / "parts" / "tex.png") << "not read by the loader";
  std::ofstream(d / "parts" / "white.spd") << "400 0.5\n700 0.5\n";
  std::ofstream(d / "parts" / "inc.xml")
      << "<scene version=\"3.0.0\"><shape type=\"rectangle\"><bsdf type=\"diffuse\"><texture type=\"bitmap\" "
         "name=\"reflectance\"><string name=\"filename\" value=\"tex.png\"/></texture></bsdf></shape></scene>\n";
  std::ofstream(d / "main.xml") << "<scene version=\"3.0.0\"><include filename=\"parts/inc.xml\"/>"
                                   "<emitter type=\"constant\"><spectrum name=\"radiance\" filename=\"parts/white.spd\"/>"
                                   "</emitter></scene>\n";
  const NodePtr scene = load_scene_file(d / "main.xml");
  std::vector<fs::path> expected{d / "main.xml", d / "parts" / "inc.xml", d / "parts" / "tex.png",
                                 d / "parts" / "white.spd"};
  EXPECT_EQ(scene->files, expected);
}

}  // namespace
}  // namespace lfsim::scenes
