// Rig files (sim::load_rig, which takes a path: the input is written to a
// file first). Relative scene and TUM paths resolve beside it, built-in scene
// names to scenes/data.
#include "harness.h"
#include "lfsim/sim/rig.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::filesystem::path rig = lfsim::fuzz::write_input("rig.yaml", data, size);
  lfsim::fuzz::refused([&] { lfsim::sim::load_rig(rig.string()); });
  return 0;
}
