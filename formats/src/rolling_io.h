// A view's "rolling_shutter" object in dataset.json and truth.json:
// {"frame_start_s": t0, "line_delay_s": d}, absent for a global shutter.
#pragma once

#include <optional>

#include "json_reader.h"
#include "lfsim/formats/dataset.h"

namespace lfsim::formats::detail {

inline std::optional<RollingShutter> read_rolling_shutter(const JsonReader& r, const Json& view, const std::string& p) {
  const Json* j = r.find_value(view, p, "rolling_shutter");
  if (!j) return std::nullopt;
  const std::string q = JsonReader::at_key(p, "rolling_shutter");
  r.object(*j, q);
  RollingShutter rs;
  rs.frame_start_s = r.number_at(*j, q, "frame_start_s");
  rs.line_delay_s = r.number_at(*j, q, "line_delay_s");
  if (!(rs.line_delay_s > 0)) r.fail(JsonReader::at_key(q, "line_delay_s"), "a positive line delay in seconds");
  return rs;
}

inline Json rolling_shutter_json(const RollingShutter& rs) {
  return Json{{"frame_start_s", rs.frame_start_s}, {"line_delay_s", rs.line_delay_s}};
}

}  // namespace lfsim::formats::detail
