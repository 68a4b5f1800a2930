// The stability sweep's synthetic cases (report.h, run_stability_sweep), for
// tests that re-measure one of its figures directly: the image of one view
// of a named case, its camera, and the true corners of the tags it shows.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "lfsim/calib/dataset.h"
#include "lfsim/calib/types.h"
#include "lfsim/core/camera.h"
#include "lfsim/core/json.h"

namespace lfsim::report {

struct StabilityTruth {
  int id = -1;
  std::string family;
  bool mirrored = false;            // seen through the case's mirror
  std::array<Vec2, 4> corners_px;   // corner k (conventions.md order), OpenCV pixels
  bool projected = false;           // all four corners project
  int facet = -1;                   // mirror arrays: the facet it is seen through; -1 direct
};

struct StabilityCaseImage {
  calib::GreyImage image;
  CameraModel camera;
  // Mirror arrays: one entry per sighting (a tag seen directly and through
  // facets, each with every corner in the image); otherwise one per tag.
  std::vector<StabilityTruth> truth;
  int views = 1;
  Rigid3 T_world_cam = Rigid3::Identity();  // this view's true pose
  std::vector<calib::Plane> facets;         // a mirror array's true planes (n towards the camera)
  std::vector<calib::MarkerInfo> markers;   // every tag of the case with its true pose
};

std::vector<std::string> stability_case_names();
// Throws std::invalid_argument for an unknown case or view.
StabilityCaseImage stability_case_image(const std::string& name, int view, std::uint64_t seed);

// One case run as the sweep runs it (no thumbnail): its row of the sweep's
// table as an object keyed by column (case, what, status, detected,
// corner_max_px, rotation_max_deg, translation_max_mm, facet_normal_max_deg,
// facet_offset_max_mm, seconds, note; null where a value does not exist).
// Throws std::invalid_argument for an unknown case.
Json stability_case_row(const std::string& name, std::uint64_t seed);

}  // namespace lfsim::report
