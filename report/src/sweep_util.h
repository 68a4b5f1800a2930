// Helpers shared by the report's sweeps (not part of report.h).
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "lfsim/calib/detect.h"
#include "lfsim/core/json.h"
#include "lfsim/formats/truth.h"

namespace lfsim::report {

// A table cell: null for a number that does not exist.
inline Json num(double v) { return std::isfinite(v) ? Json(v) : Json(nullptr); }

inline std::string fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}

// Linear interpolation between order statistics; NaN for no values.
inline double quantile(std::vector<double> v, double q) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const std::size_t i = static_cast<std::size_t>(pos);
  if (i + 1 >= v.size()) return v.back();
  return v[i] + (pos - static_cast<double>(i)) * (v[i + 1] - v[i]);
}
inline double median(const std::vector<double>& v) { return quantile(v, 0.5); }

// One detector setting on one dataset against its truth.
struct DetectionMeasure {
  double seconds_per_image = 0;
  double corner_median_px = 0, corner_p90_px = 0;
  double rotation_median_deg = 0, translation_median_mm = 0;
  double recall = 0;
  int detections = 0, false_detections = 0, views_posed = 0;
};
DetectionMeasure measure_detection(const calib::Dataset& dataset, const formats::Truth& truth,
                                   const calib::DetectorOptions& options);

}  // namespace lfsim::report
