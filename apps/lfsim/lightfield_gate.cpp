// The gate before a light slab is built (lightfield_gate.h).
#include "lightfield_gate.h"

#include <atomic>
#include <optional>
#include <string>

#include <unistd.h>

#include "lfsim/core/error.h"
#include "lfsim/core/json.h"
#include "lfsim/formats/truth.h"

namespace fs = std::filesystem;

namespace lfsim::cli {

calib::Thresholds thresholds_from_args(const std::string& file, const std::vector<std::string>& pairs) {
  calib::Thresholds t;
  if (!file.empty()) t.load(file);
  for (const std::string& kv : pairs) {
    const auto eq = kv.find('=');
    double value = 0;
    std::size_t used = 0;
    try {
      if (eq == std::string::npos) throw std::invalid_argument("");
      value = std::stod(kv.substr(eq + 1), &used);
      if (used != kv.size() - eq - 1) throw std::invalid_argument("");
    } catch (const std::exception&) {
      throw InputError("--threshold " + kv + ": expected key=number, e.g. --threshold rotation_deg_median=0.01");
    }
    t.set(kv.substr(0, eq), value, "--threshold");
  }
  return t;
}

GateResult gate_capture(const fs::path& dataset, const GateSettings& a, lightfield::Capture& cap) {
  GateResult g;
  if (formats::read_truth(dataset)) {
    calib::VerifyOptions vo;
    vo.thresholds = a.thresholds;
    if (!a.calibration.empty()) vo.calibrations.push_back(a.calibration);
    vo.quiet = true;
    // verify writes its report files; the gate keeps them out of the dataset.
    static std::atomic<int> serial{0};
    const fs::path tmp = fs::temp_directory_path() /
                         ("lfsim-gate-" + std::to_string(::getpid()) + "-" + std::to_string(serial++));
    fs::create_directories(tmp);
    vo.output_dir = tmp;
    calib::VerifyResult vr;
    try {
      vr = calib::verify(dataset, vo);
    } catch (...) {
      std::error_code ec;
      fs::remove_all(tmp, ec);
      throw;
    }
    std::error_code ec;
    fs::remove_all(tmp, ec);
    g.passed = vr.passed;
    Json failures = Json::array();
    for (const std::string& f : vr.failures) {
      failures.push_back(f);
      g.report += "  verification failed: " + f + "\n";
    }
    cap.gate = Json{{"type", "verification"}, {"passed", vr.passed}, {"failures", failures}};
    if (g.passed) g.report = "gate: verification against truth.json passed\n";
    return g;
  }
  const lightfield::CovarianceGate cg = lightfield::covariance_gate(
      dataset, a.calibration, a.max_ray_error_px, a.focal_depth > 0 ? std::optional<double>(a.focal_depth) : std::nullopt, cap);
  g.passed = cg.passed;
  g.report = cg.summary + "\n";
  for (const std::string& r : cg.refused) g.report += "  refused " + r + "\n";
  return g;
}

namespace {

bool is_lfsim_dataset(const fs::path& p) {
  std::error_code ec;
  return fs::is_regular_file(p / "dataset.json", ec);
}

}  // namespace

GatedCapture read_and_gate(const fs::path& in, const std::string& poses, const GateSettings& settings,
                           const fs::path& images) {
  if (poses != "calibration" && poses != "truth")
    throw InputError("--poses " + poses + ": expected calibration or truth");
  std::error_code ec;
  if (!fs::exists(in, ec))
    throw InputError(in.string() + ": not found (an lfsim dataset, a COLMAP text model or an HCI scene folder)");
  GatedCapture g;
  if (!is_lfsim_dataset(in)) {
    g.capture = lightfield::capture_from_folder(in, images);
    return g;
  }
  const lightfield::PoseSource src = poses == "truth" ? lightfield::PoseSource::kTruth : lightfield::PoseSource::kCalibration;
  g.capture = lightfield::capture_from_dataset(in, src, settings.calibration);
  if (src == lightfield::PoseSource::kCalibration) g.gate = gate_capture(in, settings, g.capture);
  return g;
}

}  // namespace lfsim::cli
