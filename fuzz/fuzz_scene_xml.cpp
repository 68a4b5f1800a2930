// Scene XML loader (scenes::load_scene_string): XML syntax, defaults and
// their substitution, includes (resolved against the built-in scene folder,
// so the seeds' includes exist), references, transforms, legacy upgrade.
#include "harness.h"
#include "lfsim/scenes/loader.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string xml = lfsim::fuzz::text(data, size);
  lfsim::fuzz::refused([&] { lfsim::scenes::load_scene_string(xml, LFSIM_SCENE_DIR); });
  return 0;
}
