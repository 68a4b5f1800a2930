// Text files of imported captures (COLMAP and HCI) are read through the one
// bounded reader (core/limits.h): a file above 64 MiB is refused (exit 2)
// naming it and its size, before it is read, and nothing is written.
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "colmap_hci_helpers.h"
#include "lfsim/core/limits.h"
#include "scratch_dir.h"

namespace lfsim::test {
namespace {

namespace fs = std::filesystem;

TEST(MemoryLimitsImport, OversizedColmapTextIsRefusedUnread) {
  const ScratchDir dir("import_big");
  const fs::path model = dir.path() / "model";
  fs::create_directories(model / "images");
  write_text(model / "images.txt", "# none\n");
  write_text(model / "points3D.txt", "# none\n");
  write_text(model / "cameras.txt", "");
  fs::resize_file(model / "cameras.txt", kMaxTextFileBytes + 1);  // sparse: nothing on disk
  expect_build_refused(model, dir.path() / "out", (model / "cameras.txt").string(),
                       "(67108865 bytes); expected at most 64 MiB");
}

}  // namespace
}  // namespace lfsim::test
