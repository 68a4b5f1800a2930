// COLMAP text models and HCI benchmark folders as posed captures.
#include "lfsim/core/error.h"
#include "lfsim/lightfield/capture.h"

namespace lfsim::lightfield {

Capture capture_from_folder(const std::filesystem::path& folder, const std::filesystem::path&) {
  throw InputError(folder.string() + ": not an lfsim dataset (no dataset.json); COLMAP and HCI inputs are not supported yet");
}

}  // namespace lfsim::lightfield
