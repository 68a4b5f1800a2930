// Typed access to a parsed JSON document for the readers of formats/.
// Every error is an InputError naming the file and the key path
// ("views[3].T_world_cam: expected a 4x4 matrix of numbers"); JSON keeps no
// line numbers, so the key path is the location.
#pragma once

#include <array>
#include <cmath>
#include <optional>
#include <string>

#include <Eigen/Core>

#include "lfsim/core/camera.h"
#include "lfsim/core/json.h"
#include "lfsim/core/transform.h"

namespace lfsim::formats::detail {

class JsonReader {
 public:
  explicit JsonReader(std::string file) : file_(std::move(file)) {}
  const std::string& file() const { return file_; }

  [[noreturn]] void fail(const std::string& path, const std::string& expected) const;

  // Key paths: "views" + 3 -> "views[3]", "views[3]" + "name" -> "views[3].name".
  static std::string at_index(const std::string& path, std::size_t i);
  static std::string at_key(const std::string& path, const std::string& key);

  // `j` must be an object (named `path`); the key must be present.
  const Json& at(const Json& j, const std::string& path, const std::string& key) const;
  // nullptr when the key is absent.
  const Json* find(const Json& j, const std::string& path, const std::string& key) const;
  // nullptr when the key is absent or null.
  const Json* find_value(const Json& j, const std::string& path, const std::string& key) const;

  void object(const Json& j, const std::string& path) const;
  const Json& array(const Json& j, const std::string& path) const;
  double number(const Json& j, const std::string& path) const;  // finite
  int integer(const Json& j, const std::string& path, long long lo, long long hi) const;
  bool boolean(const Json& j, const std::string& path) const;
  std::string string(const Json& j, const std::string& path) const;
  Vec2 vec2(const Json& j, const std::string& path) const;
  Vec3 vec3(const Json& j, const std::string& path) const;
  std::array<Vec3, 4> corners(const Json& j, const std::string& path) const;
  Mat4 mat4(const Json& j, const std::string& path) const;
  Rigid3 pose(const Json& j, const std::string& path) const;
  Eigen::MatrixXd square(const Json& j, const std::string& path, int n) const;
  CameraModel camera(const Json& j, const std::string& path) const;

  // The top level: an object with this `format` and a known `version`.
  void header(const Json& j, const std::string& format, int version) const;

  // Shorthands: at(j, path, key) read as a type, named path.key.
  double number_at(const Json& j, const std::string& path, const std::string& key) const {
    return number(at(j, path, key), at_key(path, key));
  }
  std::string string_at(const Json& j, const std::string& path, const std::string& key) const {
    return string(at(j, path, key), at_key(path, key));
  }
  bool boolean_at(const Json& j, const std::string& path, const std::string& key) const {
    return boolean(at(j, path, key), at_key(path, key));
  }
  int integer_at(const Json& j, const std::string& path, const std::string& key, long long lo,
                 long long hi) const {
    return integer(at(j, path, key), at_key(path, key), lo, hi);
  }
  std::optional<double> optional_number(const Json& j, const std::string& path, const std::string& key) const {
    const Json* v = find_value(j, path, key);
    return v ? std::optional<double>(number(*v, at_key(path, key))) : std::nullopt;
  }

 private:
  std::string file_;
};

// Writers: a number, or null when it is not finite (JSON has no NaN).
inline Json number_or_null(double x) { return std::isfinite(x) ? Json(x) : Json(nullptr); }
inline Json to_json(const Vec2& v) { return Json::array({v.x(), v.y()}); }
inline Json to_json(const Vec3& v) { return Json::array({v.x(), v.y(), v.z()}); }
Json corners_json(const std::array<Vec3, 4>& c);
template <typename Derived>
Json matrix_json(const Eigen::MatrixBase<Derived>& m) {
  Json rows = Json::array();
  for (int i = 0; i < m.rows(); ++i) {
    Json r = Json::array();
    for (int k = 0; k < m.cols(); ++k) r.push_back(m(i, k));
    rows.push_back(r);
  }
  return rows;
}

}  // namespace lfsim::formats::detail
