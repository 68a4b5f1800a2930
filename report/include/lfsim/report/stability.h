// The stability sweep's synthetic cases (report.h, run_stability_sweep), for
// tests that re-measure one of its figures directly: the image of one view
// of a named case, its camera, and the true corners of the tags it shows.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "lfsim/calib/dataset.h"
#include "lfsim/core/camera.h"

namespace lfsim::report {

struct StabilityTruth {
  int id = -1;
  std::string family;
  bool mirrored = false;            // seen through the case's mirror
  std::array<Vec2, 4> corners_px;   // corner k (conventions.md order), OpenCV pixels
  bool projected = false;           // all four corners project
};

struct StabilityCaseImage {
  calib::GreyImage image;
  CameraModel camera;
  std::vector<StabilityTruth> truth;
  int views = 1;
};

std::vector<std::string> stability_case_names();
// Throws std::invalid_argument for an unknown case or view.
StabilityCaseImage stability_case_image(const std::string& name, int view, std::uint64_t seed);

}  // namespace lfsim::report
