// Inputs the fuzz harnesses found (fuzz/corpus/*/finding_*), with the
// refusal each must now give: the corpus run (ctest fuzz_*) only checks that
// nothing crashes.
#include <string>

#include <gtest/gtest.h>

#include "lfsim/core/error.h"
#include "lfsim/render/internal/mesh_readers.h"

namespace lfsim::render {
namespace {

std::string triangle_ply(const std::string& face_line) {
  return "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
         "element face 1\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n" +
         face_line + "\n";
}

// Line 13 is the face's line; the message names the value and its type's range.
void expect_range_refusal(const std::string& face_line, const std::string& value) {
  try {
    parse_ply("t.ply", triangle_ply(face_line), false);
    FAIL() << "accepted: " << face_line;
  } catch (const InputError& e) {
    EXPECT_EQ(e.where().line, 13) << e.what();
    EXPECT_NE(std::string(e.what()).find("'" + value + "'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("outside the range of its type"), std::string::npos) << e.what();
  }
}

TEST(FuzzFindings, PlyAsciiValueOutsideItsIntegerTypeIsRefused) {
  EXPECT_EQ(parse_ply("t.ply", triangle_ply("3 0 1 2"), false).triangles.size(), 1u);
  // A uchar list length of 4e114 was cast to uint64 (undefined behaviour).
  expect_range_refusal("4e114 0 1 2", "4e114");
  expect_range_refusal("256 0 1 2", "256");
  expect_range_refusal("3 0 1 2147483648", "2147483648");
}

}  // namespace
}  // namespace lfsim::render
