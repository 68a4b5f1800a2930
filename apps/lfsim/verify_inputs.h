// What `lfsim verify` and the Python module's verify() take besides the
// dataset: another program's poses or detections (docs/calibration.md
// "Verifying another tracker"), and the check that no output overwrites an
// input. One home for both, so that they refuse the same things with the same
// messages, each under its own spelling of the option names.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "lfsim/calib/verify.h"

namespace lfsim::cli {

struct ExternalArgs {
  std::optional<std::filesystem::path> poses, detections;
  std::optional<std::string> format, pixel_convention, corner_order;
  std::string align = "se3", rpe_unit = "frames";
  double time_tolerance_s = 0.01, time_offset_s = 0, rpe_delta = 1;
};

// How the caller spells an option in messages: the command line's
// "--pixel-convention X" and "--detections FILE", Python's
// "pixel_convention=X" and "detections=FILE".
enum class OptionSpelling { kCommandLine, kPython };

// Throws InputError naming the option (in `spelling`) and what was expected.
calib::ExternalInputs external_inputs(const ExternalArgs& a, OptionSpelling spelling);

// An output that is one of the command's inputs would destroy that input:
// refused before anything is written. Only an existing output can be one.
void refuse_overwriting_inputs(const std::filesystem::path& output, const std::vector<std::filesystem::path>& inputs,
                               const std::string& option);

// verify's inputs (dataset.json, truth.json, the calibrations or the
// dataset's calibration.json, the poses and detections files) against its
// outputs verification.json and verification.md in `output` (empty: the
// dataset folder, named "the default output"; else `option`).
void refuse_verify_overwriting_inputs(const std::filesystem::path& dataset,
                                      const std::vector<std::filesystem::path>& calibrations,
                                      const ExternalArgs& external, const std::filesystem::path& output,
                                      const std::string& option);

}  // namespace lfsim::cli
