// Folders that are not lfsim datasets: a COLMAP text model or an HCI
// benchmark scene (capture.h; colmap_import.cpp, hci_import.cpp).
#include "capture_internal.h"
#include "lfsim/core/error.h"
#include "lfsim/lightfield/capture.h"

namespace lfsim::lightfield {

namespace fs = std::filesystem;

Capture capture_from_folder(const fs::path& folder, const fs::path& images) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec))
    throw InputError(folder.string() + ": not a folder (expected an lfsim dataset, a COLMAP text model folder or an HCI scene folder)");
  const auto has = [&](const char* name) { return fs::is_regular_file(folder / name, ec); };
  if (has("cameras.txt") || has("images.txt")) return detail::capture_from_colmap(folder, images);
  if (has("parameters.cfg")) {
    if (!images.empty())
      throw InputError("--images " + images.string() + ": only for COLMAP models; an HCI scene's views are " +
                       (folder / "input_Cam000.png").string() + ", ...");
    return detail::capture_from_hci(folder);
  }
  if (has("cameras.bin") || has("images.bin"))
    throw InputError(folder.string() + ": a binary COLMAP model (cameras.bin, images.bin); convert it to text with "
                     "`colmap model_converter --input_path " + folder.string() + " --output_path DIR --output_type TXT`");
  std::string hint;
  if (fs::is_regular_file(folder / "sparse" / "0" / "cameras.txt", ec))
    hint = "; its COLMAP model is " + (folder / "sparse" / "0").string();
  throw InputError(folder.string() + ": not a capture lfsim can read: no dataset.json (lfsim dataset), no cameras.txt and "
                   "images.txt (COLMAP text model), no parameters.cfg (HCI scene)" + hint);
}

}  // namespace lfsim::lightfield
