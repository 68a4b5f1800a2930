// The gate before a light slab is built (docs/lightfield.md): shared by
// `lfsim lightfield build|evaluate` and the Python module.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "lfsim/calib/verify.h"
#include "lfsim/lightfield/capture.h"

namespace lfsim::cli {

// --thresholds FILE and --threshold key=limit, as `lfsim verify` takes them.
calib::Thresholds thresholds_from_args(const std::string& file, const std::vector<std::string>& pairs);

struct GateSettings {
  std::filesystem::path calibration;  // empty: <dataset>/calibration.json
  calib::Thresholds thresholds;       // with truth: verify's limits
  double focal_depth = 0;             // without truth: where ray errors are measured (0: the slab's)
  double max_ray_error_px = 0.5;      // without truth: the covariance gate's limit
};

struct GateResult {
  bool passed = true;
  std::string report;  // lines for the terminal
};

// With truth, the verification of `lfsim verify` (its checks and
// thresholds); without, the calibration's own pose covariances turned into
// ray errors at the focal plane. Records the decision in cap.gate.
GateResult gate_capture(const std::filesystem::path& dataset, const GateSettings& settings, lightfield::Capture& cap);

struct GatedCapture {
  lightfield::Capture capture;
  GateResult gate;  // passed when no gate applies (truth poses, COLMAP, HCI)
};

// The capture of `lfsim lightfield build INPUT`: an lfsim dataset with poses
// "calibration" (gated) or "truth", else a COLMAP model or an HCI scene
// folder (`images`: COLMAP's image folder). InputError for a missing input
// or another poses value.
GatedCapture read_and_gate(const std::filesystem::path& input, const std::string& poses, const GateSettings& settings,
                           const std::filesystem::path& images = {});

}  // namespace lfsim::cli
