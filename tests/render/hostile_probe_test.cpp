// Messages of the hostile probe: an instance whose to_world has determinant 1
// but entries far apart (diag(1e5, 1e-5, 1)) is invertible, not "singular";
// a truly singular one is refused at its transform's line.
#include <gtest/gtest.h>

#include <string>

#include "lfsim/core/error.h"
#include "lfsim/render/scene.h"
#include "lfsim/scenes/loader.h"

namespace lfsim::render {
namespace {

std::unique_ptr<Scene> instance_scene(const std::string& matrix) {
  const std::string xml =
      "<scene version=\"3.0.0\">\n"
      "<sensor type=\"perspective\"><film type=\"hdrfilm\"><integer name=\"width\" value=\"4\"/>"
      "<integer name=\"height\" value=\"4\"/></film></sensor>\n"
      "<shape type=\"shapegroup\" id=\"g\"><shape type=\"cube\"/></shape>\n"
      "<shape type=\"instance\"><ref id=\"g\"/>\n"
      "<transform name=\"to_world\"><matrix value=\"" + matrix + "\"/></transform></shape>\n"
      "</scene>\n";
  return build_scene(*scenes::load_scene_string(xml, "."), SceneOptions{});
}

TEST(HostileProbeRender, DeterminantOneInstanceIsNotSingular) {
  const auto scene = instance_scene("1e5 0 0 0  0 1e-5 0 0  0 0 1 0  0 0 0 1");
  // The cube [-1, 1]^3 stretched by 1e5 in x and squeezed by 1e-5 in y.
  EXPECT_NEAR(scene->bounds_max().x(), 1e5, 1e-6 * 1e5);
  EXPECT_NEAR(scene->bounds_max().y(), 1e-5, 1e-3 * 1e-5);
}

TEST(HostileProbeRender, SingularInstanceIsRefusedAtItsTransform) {
  try {
    instance_scene("1 0 0 0  0 1 0 0  0 0 1e-14 0  0 0 0 1");
    ADD_FAILURE() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().line, 5) << e.what();
    EXPECT_NE(std::string(e.what()).find("rank 2"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace lfsim::render
