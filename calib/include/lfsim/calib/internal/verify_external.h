// `verify --poses / --detections` (verify.h, ExternalInputs): another
// program's poses and corners turned into the calibration that verify's
// accumulation judges, plus the trajectory metrics.
//
// Internal interface of lfsim_calib (verify.cpp and tests/calib); not part of
// the library's public API.
#pragma once

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "lfsim/calib/dataset.h"
#include "lfsim/calib/verify.h"
#include "lfsim/formats/calibration.h"
#include "lfsim/formats/verification.h"

namespace lfsim::calib::detail {

// What verify judges of a calibration; everything for lfsim's own.
struct Judged {
  bool poses = true, detections = true, reprojection = true;
};

struct ExternalCalibration {
  formats::Calibration calibration;  // views in truth's order; detections
  std::string where;                 // the file named in messages and in verification.json
  Judged judged;
  std::optional<formats::TrajectoryErrors> trajectory;
  std::optional<formats::ExternalDetectionsInfo> detections;
  std::vector<std::string> notes;  // printed under the table
};

// A dataset view named by another program: its view name, its image file as
// dataset.json gives it, that file relative to images/ (COLMAP's NAME), or
// the file's name alone when no other view has it.
class ViewNames {
 public:
  explicit ViewNames(const Dataset& dataset);
  std::optional<std::string> find(const std::string& name) const;  // the view's name

 private:
  std::map<std::string, std::string> exact_;
  std::map<std::string, std::string> base_;  // empty value: two views share it
};

// Throws InputError naming the file, the line or key and what was expected.
ExternalCalibration external_calibration(const Dataset& dataset, const Truth& truth, const ExternalInputs& inputs);

}  // namespace lfsim::calib::detail
