#include "yaml_reader.h"

#include "lfsim/core/limits.h"

#include <cerrno>
#include <cmath>
#include <fstream>
#include <limits>
#include <map>
#include <sstream>

namespace lfsim::sim {

namespace {
SourceLocation mark_location(const std::string& file, const YAML::Mark& m) {
  SourceLocation loc;
  loc.file = file;
  if (m.line >= 0) loc.line = m.line + 1;
  if (m.column >= 0) loc.column = m.column + 1;
  return loc;
}

std::string show(const YAML::Node& n) {
  if (n.IsScalar()) return "'" + n.Scalar() + "'";
  if (n.IsSequence()) return "a list";
  if (n.IsMap()) return "a mapping";
  return "nothing";
}
}  // namespace

SourceLocation YamlValue::where() const { return mark_location(file_, node_.Mark()); }

void YamlValue::fail(const std::string& expected) const {
  throw InputError(where(), key_ + ": expected " + expected + ", got " + show(node_));
}

double YamlValue::number() const {
  if (!node_.IsScalar()) fail("a number");
  const std::string s = node_.Scalar();
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || end != s.c_str() + s.size() || !std::isfinite(v)) fail("a finite number");
  return v;
}

double YamlValue::positive() const {
  const double v = number();
  if (!(v > 0)) fail("a positive number");
  return v;
}

double YamlValue::non_negative() const {
  const double v = number();
  if (!(v >= 0)) fail("a number >= 0");
  return v;
}

long long YamlValue::integer() const {
  if (!node_.IsScalar()) fail("an integer");
  const std::string s = node_.Scalar();
  char* end = nullptr;
  errno = 0;
  const long long v = std::strtoll(s.c_str(), &end, 10);
  if (s.empty() || end != s.c_str() + s.size() || errno == ERANGE) fail("an integer");
  return v;
}

long long YamlValue::integer_at_least(long long lo) const {
  const long long v = integer();
  if (v < lo) fail("an integer >= " + std::to_string(lo));
  return v;
}

int YamlValue::integer_in(long long lo, long long hi) const {
  const long long v = integer();
  const std::string range = "an integer in " + std::to_string(lo) + ".." + std::to_string(hi);
  // Name only the bound that matters to the user.
  if (v < lo) fail(hi >= std::numeric_limits<int>::max() ? "an integer >= " + std::to_string(lo) : range);
  if (v > hi || v > std::numeric_limits<int>::max()) fail(range);
  return static_cast<int>(v);
}

bool YamlValue::boolean() const {
  if (!node_.IsScalar()) fail("true or false");
  const std::string s = node_.Scalar();
  if (s == "true") return true;
  if (s == "false") return false;
  fail("true or false");
}

std::string YamlValue::string() const {
  if (!node_.IsScalar()) fail("a string");
  return node_.Scalar();
}

std::string YamlValue::one_of(const std::vector<std::string>& choices) const {
  const std::string s = string();
  std::string list;
  for (const auto& c : choices) {
    if (c == s) return s;
    list += (list.empty() ? "" : ", ") + c;
  }
  fail("one of " + list);
}

std::vector<double> YamlValue::numbers() const {
  if (!node_.IsSequence()) fail("a list of numbers");
  std::vector<double> out;
  for (const auto& item : items()) out.push_back(item.number());
  return out;
}

Vec3 YamlValue::vec3() const {
  if (!node_.IsSequence() || node_.size() != 3) fail("a list of 3 numbers [x, y, z]");
  const auto v = numbers();
  return Vec3(v[0], v[1], v[2]);
}

Mat4 YamlValue::mat4() const {
  if (!node_.IsSequence() || node_.size() != 4) fail("a 4x4 matrix (4 rows of 4 numbers, row-major)");
  Mat4 m;
  const auto rows = items();
  for (int r = 0; r < 4; ++r) {
    if (!rows[r].node().IsSequence() || rows[r].node().size() != 4)
      rows[r].fail("a row of 4 numbers");
    const auto v = rows[r].numbers();
    for (int c = 0; c < 4; ++c) m(r, c) = v[c];
  }
  return m;
}

std::vector<YamlValue> YamlValue::items() const {
  if (!node_.IsSequence()) fail("a list");
  std::vector<YamlValue> out;
  for (std::size_t i = 0; i < node_.size(); ++i)
    out.emplace_back(node_[i], file_, key_ + "[" + std::to_string(i) + "]");
  return out;
}

YamlMap YamlValue::map() const {
  if (!node_.IsMap()) fail("a mapping of keys to values");
  return YamlMap(node_, file_, key_);
}

YamlMap::YamlMap(YAML::Node node, std::string file, std::string path)
    : node_(node), file_(std::move(file)), path_(std::move(path)) {}

bool YamlMap::has(const std::string& key) const {
  asked_.insert(key);
  return static_cast<bool>(node_[key]);
}

YamlValue YamlMap::get(const std::string& key) const {
  asked_.insert(key);
  const YAML::Node n = node_[key];
  if (!n) fail("missing key '" + key + "'");
  return YamlValue(n, file_, path_.empty() ? key : path_ + "." + key);
}

double YamlMap::number(const std::string& key, double def) const { return has(key) ? get(key).number() : def; }
long long YamlMap::integer(const std::string& key, long long def) const {
  return has(key) ? get(key).integer() : def;
}
bool YamlMap::boolean(const std::string& key, bool def) const { return has(key) ? get(key).boolean() : def; }
std::string YamlMap::string(const std::string& key, const std::string& def) const {
  return has(key) ? get(key).string() : def;
}

SourceLocation YamlMap::where() const { return mark_location(file_, node_.Mark()); }

void YamlMap::fail(const std::string& message) const {
  throw InputError(where(), (path_.empty() ? std::string("rig") : path_) + ": " + message);
}

void YamlMap::check_all_read() const {
  // yaml-cpp keeps duplicate keys and lookups see only the first.
  std::map<std::string, int> first_line;
  for (auto it = node_.begin(); it != node_.end(); ++it) {
    const SourceLocation loc = mark_location(file_, it->first.Mark());
    const auto [prev, fresh] = first_line.emplace(it->first.Scalar(), loc.line);
    if (!fresh)
      throw InputError(loc, (path_.empty() ? std::string("rig") : path_) + ": '" + it->first.Scalar() +
                                "' given twice (first on line " + std::to_string(prev->second) + ")");
  }
  for (auto it = node_.begin(); it != node_.end(); ++it) {
    const std::string key = it->first.Scalar();
    if (asked_.count(key)) continue;
    std::string known;
    for (const auto& k : asked_) known += (known.empty() ? "" : ", ") + k;
    const std::string where = path_.empty() ? "the rig" : "'" + path_ + "'";
    throw InputError(mark_location(file_, it->first.Mark()),
                     "unknown key '" + key + "' in " + where + " (expected one of: " + known + ")");
  }
}

YAML::Node load_yaml_file(const std::string& file) {
  const std::string text = read_input_file(file, "rig file");
  try {
    YAML::Node root = YAML::Load(text);
    return root;
  } catch (const YAML::Exception& e) {
    SourceLocation loc = mark_location(file, e.mark);
    throw InputError(loc, "YAML syntax error: " + e.msg);
  }
}

}  // namespace lfsim::sim
