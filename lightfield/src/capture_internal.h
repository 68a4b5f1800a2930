// Internal to the capture readers.
#pragma once

#include <array>

#include "lfsim/formats/calibration.h"
#include "lfsim/formats/dataset.h"
#include "lfsim/formats/truth.h"
#include "lfsim/lightfield/capture.h"

namespace lfsim::lightfield::detail {

// The four corners of a tag of side `size` (docs/conventions.md order).
std::array<Vec3, 4> tag_corners(const Rigid3& T_world_tag, double size);

// A mirror-array dataset's virtual views (one per facet and photo) with the
// facet planes of the pose source: calibration (calibration.json facets,
// camera poses) or truth.
void add_mirror_views(const formats::Dataset& dataset, const formats::Truth* truth,
                      const formats::Calibration* calibration, PoseSource source, Capture& capture);

// A COLMAP text model (colmap_import.cpp) and an HCI benchmark scene folder
// (hci_import.cpp); capture_from_folder chooses between them.
Capture capture_from_colmap(const std::filesystem::path& folder, const std::filesystem::path& images);
Capture capture_from_hci(const std::filesystem::path& folder);

}  // namespace lfsim::lightfield::detail
