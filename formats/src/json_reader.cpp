#include "json_reader.h"

#include <cmath>

#include "lfsim/core/error.h"

namespace lfsim::formats::detail {

void JsonReader::fail(const std::string& path, const std::string& expected) const {
  throw InputError(SourceLocation{file_, 0, 0}, (path.empty() ? "(top level)" : path) + ": expected " + expected);
}

std::string JsonReader::at_index(const std::string& path, std::size_t i) {
  return path + "[" + std::to_string(i) + "]";
}
std::string JsonReader::at_key(const std::string& path, const std::string& key) {
  return path.empty() ? key : path + "." + key;
}

void JsonReader::object(const Json& j, const std::string& path) const {
  if (!j.is_object()) fail(path, "an object");
}

const Json& JsonReader::at(const Json& j, const std::string& path, const std::string& key) const {
  object(j, path);
  const auto it = j.find(key);
  if (it == j.end()) fail(at_key(path, key), "a value (the key is missing)");
  return *it;
}

const Json* JsonReader::find(const Json& j, const std::string& path, const std::string& key) const {
  object(j, path);
  const auto it = j.find(key);
  return it == j.end() ? nullptr : &*it;
}

const Json* JsonReader::find_value(const Json& j, const std::string& path, const std::string& key) const {
  const Json* v = find(j, path, key);
  return v && !v->is_null() ? v : nullptr;
}

const Json& JsonReader::array(const Json& j, const std::string& path) const {
  if (!j.is_array()) fail(path, "an array");
  return j;
}

double JsonReader::number(const Json& j, const std::string& path) const {
  if (!j.is_number() || !std::isfinite(j.get<double>())) fail(path, "a finite number");
  return j.get<double>();
}

int JsonReader::integer(const Json& j, const std::string& path, long long lo, long long hi) const {
  if (!j.is_number_integer() || j.get<long long>() < lo || j.get<long long>() > hi)
    fail(path, "an integer in " + std::to_string(lo) + ".." + std::to_string(hi));
  return static_cast<int>(j.get<long long>());
}

bool JsonReader::boolean(const Json& j, const std::string& path) const {
  if (!j.is_boolean()) fail(path, "true or false");
  return j.get<bool>();
}

std::string JsonReader::string(const Json& j, const std::string& path) const {
  if (!j.is_string()) fail(path, "a string");
  return j.get<std::string>();
}

Vec2 JsonReader::vec2(const Json& j, const std::string& path) const {
  if (!j.is_array() || j.size() != 2) fail(path, "[x, y]");
  return Vec2(number(j[0], at_index(path, 0)), number(j[1], at_index(path, 1)));
}

Vec3 JsonReader::vec3(const Json& j, const std::string& path) const {
  if (!j.is_array() || j.size() != 3) fail(path, "[x, y, z]");
  return Vec3(number(j[0], at_index(path, 0)), number(j[1], at_index(path, 1)), number(j[2], at_index(path, 2)));
}

std::array<Vec3, 4> JsonReader::corners(const Json& j, const std::string& path) const {
  if (!j.is_array() || j.size() != 4) fail(path, "four [x, y, z] corners");
  std::array<Vec3, 4> c;
  for (int k = 0; k < 4; ++k) c[k] = vec3(j[k], at_index(path, k));
  return c;
}

Mat4 JsonReader::mat4(const Json& j, const std::string& path) const {
  bool ok = j.is_array() && j.size() == 4;
  for (std::size_t r = 0; ok && r < 4; ++r) {
    ok = j[r].is_array() && j[r].size() == 4;
    for (std::size_t c = 0; ok && c < 4; ++c) ok = j[r][c].is_number() && std::isfinite(j[r][c].get<double>());
  }
  if (!ok) fail(path, "a 4x4 matrix of numbers (row-major nested arrays)");
  Mat4 m;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m(r, c) = j[r][c].get<double>();
  return m;
}

Rigid3 JsonReader::pose(const Json& j, const std::string& path) const {
  Rigid3 out;
  if (!to_rigid(mat4(j, path), &out, 1e-6))
    fail(path, "a rigid motion (orthonormal rotation, det +1, last row 0 0 0 1)");
  return out;
}

Eigen::MatrixXd JsonReader::square(const Json& j, const std::string& path, int n) const {
  const std::string what = "a " + std::to_string(n) + "x" + std::to_string(n) + " matrix of numbers";
  if (!j.is_array() || static_cast<int>(j.size()) != n) fail(path, what);
  Eigen::MatrixXd m(n, n);
  for (int i = 0; i < n; ++i) {
    if (!j[i].is_array() || static_cast<int>(j[i].size()) != n) fail(path, what);
    for (int k = 0; k < n; ++k) {
      if (!j[i][k].is_number()) fail(path, what);
      m(i, k) = j[i][k].get<double>();
    }
  }
  return m;
}

CameraModel JsonReader::camera(const Json& j, const std::string& path) const {
  object(j, path);
  if (const Json* model = find(j, path, "model"); model && string(*model, at_key(path, "model")) != "opencv")
    fail(at_key(path, "model"), "\"opencv\"");
  CameraModel c;
  c.width = integer_at(j, path, "width", 1, 1 << 20);
  c.height = integer_at(j, path, "height", 1, 1 << 20);
  c.fx = number_at(j, path, "fx");
  c.fy = number_at(j, path, "fy");
  c.cx = number_at(j, path, "cx");
  c.cy = number_at(j, path, "cy");
  if (const Json* d = find(j, path, "dist")) {
    const std::string p = at_key(path, "dist");
    if (!d->is_array() || d->size() != 5) fail(p, "[k1, k2, p1, p2, k3]");
    for (int k = 0; k < 5; ++k) c.dist[k] = number((*d)[k], at_index(p, k));
  }
  try {
    c.Check();
  } catch (const InputError& e) {
    throw InputError(SourceLocation{file_, 0, 0}, path + ": " + e.detail());
  }
  return c;
}

void JsonReader::header(const Json& j, const std::string& format, int version) const {
  object(j, "");
  if (string_at(j, "", "format") != format) fail("format", "\"" + format + "\"");
  const Json& v = at(j, "", "version");
  if (!v.is_number_integer() || v.get<long long>() != version)
    fail("version", std::to_string(version) + " (the only version of " + format + " this lfsim reads)");
}

Json corners_json(const std::array<Vec3, 4>& c) {
  Json out = Json::array();
  for (const Vec3& p : c) out.push_back(to_json(p));
  return out;
}

}  // namespace lfsim::formats::detail
