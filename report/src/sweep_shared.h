// Helpers the calibration and light-field sweeps share (sweep_calibration.cpp,
// sweep_lightfield.cpp): timing, table cells, the scene's camera at another
// width, thumbnails.
#pragma once

#include <chrono>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "lfsim/core/camera.h"
#include "lfsim/core/json.h"
#include "lfsim/core/transform.h"
#include "lfsim/report/report.h"

namespace lfsim::report::detail {

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0);

// printf-style number ("%.3g" by default).
std::string num(double v, const char* fmt = "%.3g");
// Two significant digits for a sentence, without an exponent: 0.75, 56, 277.
std::string short_num(double v);

// A table cell: the number, or null when it is absent or not finite.
Json cell(std::optional<double> v);

// The rows of `table` whose column `key` holds the string `value`, as a table
// of their own (same columns), and their indices in `table`.
Table rows_where(const Table& table, const std::string& key, const std::string& value,
                 std::vector<std::size_t>* indices = nullptr);

// A built-in scene's (or scene file's) camera and pose, from its sensor.
// InputError when the sensor has no pinhole camera model.
struct SceneCamera {
  CameraModel model;
  Rigid3 T_world_cam = Rigid3::Identity();
};
SceneCamera scene_camera(const std::string& scene_argument);

// `c` at width `w`: the same field of view and distortion, pixel centres kept
// in place (OpenCV convention, docs/conventions.md).
CameraModel scaled_camera(const CameraModel& c, int w);

// `src` (any image OpenCV reads) downscaled to `width` pixels wide (area
// averaging; never enlarged) and written to `dst` as PNG. False (and no file)
// when `src` cannot be read.
bool write_thumbnail(const std::filesystem::path& src, const std::filesystem::path& dst, int width = 320);

}  // namespace lfsim::report::detail
