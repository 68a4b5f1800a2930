#include "lfsim/core/json.h"

#include "lfsim/core/fault.h"

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <unistd.h>

#include "lfsim/core/error.h"
#include "lfsim/core/limits.h"

namespace lfsim {

Json to_json(const Mat4& m) {
  Json rows = Json::array();
  for (int r = 0; r < 4; ++r) {
    Json row = Json::array();
    for (int c = 0; c < 4; ++c) row.push_back(m(r, c));
    rows.push_back(row);
  }
  return rows;
}

Mat4 mat4_from_json(const Json& j, const std::string& what) {
  if (!j.is_array() || j.size() != 4)
    throw InputError(what + ": expected a 4x4 row-major nested array of numbers");
  Mat4 m;
  for (int r = 0; r < 4; ++r) {
    if (!j[r].is_array() || j[r].size() != 4)
      throw InputError(what + ": row " + std::to_string(r) + " is not an array of 4 numbers");
    for (int c = 0; c < 4; ++c) {
      if (!j[r][c].is_number())
        throw InputError(what + ": element [" + std::to_string(r) + "][" + std::to_string(c) +
                         "] is not a number");
      m(r, c) = j[r][c].get<double>();
    }
  }
  return m;
}

Json to_json(const CameraModel& camera) {
  return Json{{"model", "opencv"},   {"width", camera.width}, {"height", camera.height},
              {"fx", camera.fx},     {"fy", camera.fy},       {"cx", camera.cx},
              {"cy", camera.cy},     {"dist", camera.dist}};
}

namespace {
double number_at(const Json& j, const std::string& key, const std::string& what) {
  if (!j.contains(key) || !j[key].is_number())
    throw InputError(what + ": key '" + key + "' must be a number");
  return j[key].get<double>();
}
}  // namespace

CameraModel camera_from_json(const Json& j, const std::string& what) {
  if (!j.is_object()) throw InputError(what + ": expected an object");
  if (j.contains("model") && j["model"] != "opencv")
    throw InputError(what + ": key 'model' must be \"opencv\"");
  CameraModel c;
  // Range-checked before the cast: a width of 1e12 does not fit an int.
  const auto size_at = [&](const char* key) {
    const double v = number_at(j, key, what);
    if (!(v >= 1 && v <= (1 << 20) && v == std::floor(v)))
      throw InputError(what + ": key '" + key + "' must be an integer in 1..1048576");
    return static_cast<int>(v);
  };
  c.width = size_at("width");
  c.height = size_at("height");
  c.fx = number_at(j, "fx", what);
  c.fy = number_at(j, "fy", what);
  c.cx = number_at(j, "cx", what);
  c.cy = number_at(j, "cy", what);
  if (j.contains("dist")) {
    const Json& d = j["dist"];
    if (!d.is_array() || d.size() != 5)
      throw InputError(what + ": key 'dist' must be [k1, k2, p1, p2, k3]");
    for (int k = 0; k < 5; ++k) {
      if (!d[k].is_number()) throw InputError(what + ": 'dist' holds a non-number");
      c.dist[k] = d[k].get<double>();
    }
  }
  try {
    c.Check();
  } catch (const InputError& e) {
    throw InputError(what + ": " + e.detail());
  }
  return c;
}

Json read_json_file(const std::filesystem::path& path) {
  const std::string text = read_input_file(path, "JSON file");
  try {
    return Json::parse(text);
  } catch (const Json::parse_error& e) {
    // nlohmann reports a byte offset; turn it into line:column.
    SourceLocation where{path.string(), 1, 1};
    for (std::size_t k = 0; k + 1 < e.byte && k < text.size(); ++k) {
      if (text[k] == '\n') {
        ++where.line;
        where.column = 1;
      } else {
        ++where.column;
      }
    }
    throw InputError(where, std::string("invalid JSON: ") + e.what());
  } catch (const Json::exception& e) {
    // A number beyond double range ("number overflow parsing '1e400'") has no
    // offset: locate its first occurrence in the text.
    const std::string what = e.what();
    SourceLocation where{path.string(), 0, 0};
    const std::size_t q = what.find('\''), q2 = q == std::string::npos ? q : what.find('\'', q + 1);
    if (q2 != std::string::npos) {
      const std::size_t at = text.find(what.substr(q + 1, q2 - q - 1));
      if (at != std::string::npos) {
        const std::size_t line_start = at == 0 ? 0 : text.rfind('\n', at - 1) + 1;  // npos + 1 == 0
        where.line = 1 + static_cast<int>(std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(at), '\n'));
        where.column = static_cast<int>(at - line_start) + 1;
      }
    }
    const std::size_t bracket = what.find("] ");
    throw InputError(where, "invalid JSON: " + (bracket == std::string::npos ? what : what.substr(bracket + 2)) +
                                "; expected finite numbers within double range");
  }
}

void write_file_atomic(const std::filesystem::path& path, const std::string& bytes) {
  const std::filesystem::path tmp =
      path.parent_path() / ("." + path.filename().string() + ".tmp" + std::to_string(::getpid()));
  fault_point("before", path);
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(path.string() + ": cannot write (folder missing or not writable)");
    // Half, then the rest: a fault "during" leaves a partial temporary file.
    const std::size_t half = bytes.size() / 2;
    out.write(bytes.data(), static_cast<std::streamsize>(half));
    out.flush();
    fault_point("during", path);
    out.write(bytes.data() + half, static_cast<std::streamsize>(bytes.size() - half));
    out.flush();
    if (!out) {
      std::error_code ec;
      std::filesystem::remove(tmp, ec);
      throw InputError(path.string() + ": write failed");
    }
  }
  std::filesystem::rename(tmp, path);
  fault_point("after", path);
}

void write_json_file_atomic(const std::filesystem::path& path, const Json& j) {
  write_file_atomic(path, j.dump(2) + "\n");
}

}  // namespace lfsim
