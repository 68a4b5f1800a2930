#include "verify_inputs.h"

#include "lfsim/core/error.h"
#include "lfsim/calib/trajectory.h"
#include "lfsim/formats/external.h"

namespace fs = std::filesystem;

namespace lfsim::cli {

namespace {

// "--time-offset" or "time_offset" (name in Python's spelling).
std::string option(const std::string& name, OptionSpelling s) {
  if (s == OptionSpelling::kPython) return name;
  std::string o = "--" + name;
  for (char& c : o)
    if (c == '_') c = '-';
  return o;
}

// "--format tum" or "format=tum".
std::string given(const std::string& name, const std::string& value, OptionSpelling s) {
  return option(name, s) + (s == OptionSpelling::kPython ? "=" : " ") + value;
}

}  // namespace

calib::ExternalInputs external_inputs(const ExternalArgs& a, OptionSpelling s) {
  calib::ExternalInputs e;
  if (a.poses) e.poses = *a.poses;
  if (a.detections) e.detections = *a.detections;
  const std::string poses_file = given("poses", "FILE", s), detections_file = given("detections", "FILE", s);
  if (a.format) {
    if (!a.poses) throw InputError(given("format", *a.format, s) + ": expected " + poses_file + " with it");
    e.poses_format = formats::pose_format_from_name(*a.format, option("format", s));
  }
  e.time_tolerance_s = a.time_tolerance_s;
  e.time_offset_s = a.time_offset_s;
  e.align = calib::alignment_from_name(a.align, option("align", s));
  if (a.rpe_unit != "frames" && a.rpe_unit != "m")
    throw InputError(given("rpe_unit", a.rpe_unit, s) + ": expected frames or m");
  e.rpe.unit = a.rpe_unit == "m" ? calib::RpeOptions::Unit::kMetres : calib::RpeOptions::Unit::kFrames;
  e.rpe.delta = a.rpe_delta;
  if (a.pixel_convention) {
    if (!a.detections)
      throw InputError(given("pixel_convention", *a.pixel_convention, s) + ": expected " + detections_file + " with it");
    e.pixel_convention = formats::pixel_convention_from_name(*a.pixel_convention, option("pixel_convention", s));
    e.pixel_convention_given = true;
  }
  if (a.corner_order) {
    if (!a.detections)
      throw InputError(given("corner_order", *a.corner_order, s) + ": expected " + detections_file + " with it");
    e.corner_order = formats::corner_order_from_name(*a.corner_order, option("corner_order", s));
  }
  e.Check();
  return e;
}

void refuse_overwriting_inputs(const fs::path& output, const std::vector<fs::path>& inputs, const std::string& option) {
  std::error_code ec;
  if (!fs::exists(output, ec)) return;
  for (const fs::path& input : inputs)
    if (fs::equivalent(output, input, ec))
      throw InputError(output.string() + " (" + option + "): is one of this command's inputs (" + input.string() +
                       "); refusing to overwrite it, expected another output path");
}

void refuse_verify_overwriting_inputs(const fs::path& dataset, const std::vector<fs::path>& calibrations,
                                      const ExternalArgs& external, const fs::path& output, const std::string& option) {
  const fs::path out = output.empty() ? dataset : output;
  std::vector<fs::path> inputs{dataset / "dataset.json", dataset / "truth.json"};
  inputs.insert(inputs.end(), calibrations.begin(), calibrations.end());
  if (calibrations.empty()) inputs.push_back(dataset / "calibration.json");
  if (external.poses) inputs.push_back(*external.poses);
  if (external.detections) inputs.push_back(*external.detections);
  for (const char* name : {"verification.json", "verification.md"})
    refuse_overwriting_inputs(out / name, inputs, output.empty() ? "the default output" : option);
}

}  // namespace lfsim::cli
