// Rig inputs the fuzz harness found (fuzz/corpus/rig_yaml/finding_*), with
// the refusal each must now give.
#include <fstream>
#include <string>

#include <gtest/gtest.h>

#include "lfsim/core/error.h"
#include "lfsim/sim/rig.h"
#include "scratch_dir.h"

namespace lfsim::sim {
namespace {

// A name longer than a path component may be (ENAMETOOLONG) made
// std::filesystem::exists throw filesystem_error, which is not an InputError.
TEST(FuzzFindings, SceneNameTooLongForAPathIsAnInputErrorAtItsLine) {
  test::ScratchDir dir("rig_long_scene");
  const std::filesystem::path rig = dir.path() / "rig.yaml";
  std::ofstream(rig) << "scene: " << std::string(300, 'x') << "\npath: {type: poses, poses: [{position: [0, 0, 0], "
                        "target: [0, 0, 1], up: [0, 1, 0]}]}\n";
  try {
    load_rig(rig.string());
    FAIL() << "accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().line, 1) << e.what();
    EXPECT_NE(std::string(e.what()).find("neither a file"), std::string::npos) << e.what();
  }
  // The same for the rig argument itself.
  EXPECT_THROW(load_rig(std::string(300, 'y')), InputError);
}

}  // namespace
}  // namespace lfsim::sim
