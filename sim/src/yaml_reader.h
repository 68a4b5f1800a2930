// Typed access to a YAML rig file with file:line:col in every error, and
// rejection of keys nobody read (STYLE.md: reject what nobody read).
#pragma once

#include <initializer_list>
#include <set>
#include <string>
#include <vector>

#include <yaml-cpp/yaml.h>

#include "lfsim/core/error.h"
#include "lfsim/core/transform.h"

namespace lfsim::sim {

class YamlMap;

class YamlValue {
 public:
  YamlValue(YAML::Node node, std::string file, std::string key) : node_(node), file_(std::move(file)), key_(std::move(key)) {}
  SourceLocation where() const;
  [[noreturn]] void fail(const std::string& expected) const;
  const std::string& key() const { return key_; }
  const YAML::Node& node() const { return node_; }

  double number() const;
  double positive() const;
  double non_negative() const;
  long long integer() const;
  long long integer_at_least(long long lo) const;
  // An integer in [lo, hi], safe to narrow (no silent wrap-around).
  int integer_in(long long lo, long long hi) const;
  bool boolean() const;
  std::string string() const;
  std::string one_of(const std::vector<std::string>& choices) const;
  Vec3 vec3() const;
  std::vector<double> numbers() const;   // a list of numbers
  Mat4 mat4() const;                     // 4x4 nested list, row-major
  bool is_sequence() const { return node_.IsSequence(); }
  std::vector<YamlValue> items() const;  // elements of a sequence
  YamlMap map() const;

 private:
  YAML::Node node_;
  std::string file_, key_;
};

class YamlMap {
 public:
  YamlMap(YAML::Node node, std::string file, std::string path);
  bool has(const std::string& key) const;
  YamlValue get(const std::string& key) const;  // required
  // Optional: nullptr-like check via has(); these return the default when absent.
  double number(const std::string& key, double def) const;
  long long integer(const std::string& key, long long def) const;
  bool boolean(const std::string& key, bool def) const;
  std::string string(const std::string& key, const std::string& def) const;
  // Declares keys as known (listed in unknown-key errors) without reading them.
  void known(std::initializer_list<const char*> keys) const { for (auto k : keys) asked_.insert(k); }
  // Throws at the first key no accessor asked for, listing the known keys.
  void check_all_read() const;
  SourceLocation where() const;
  [[noreturn]] void fail(const std::string& message) const;
  const std::string& path() const { return path_; }

 private:
  YAML::Node node_;
  std::string file_, path_;
  mutable std::set<std::string> asked_;
};

// Parses a YAML file; syntax errors as InputError at file:line:col.
YAML::Node load_yaml_file(const std::string& file);

}  // namespace lfsim::sim
