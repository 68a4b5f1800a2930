// SceneNode: typed parameter access with usage tracking (scene_desc.h).
#include "lfsim/scenes/scene_desc.h"

#include <algorithm>
#include <filesystem>

namespace lfsim::scenes {

const char* to_string(ValueKind kind) {
  switch (kind) {
    case ValueKind::Float: return "float";
    case ValueKind::Integer: return "integer";
    case ValueKind::Boolean: return "boolean";
    case ValueKind::String: return "string";
    case ValueKind::Rgb: return "rgb";
    case ValueKind::Point: return "point";
    case ValueKind::Vector: return "vector";
    case ValueKind::Transform: return "transform";
    case ValueKind::Object: return "object";
  }
  return "?";
}

namespace {

// "a float", "an integer", "an rgb": for messages.
std::string with_article(ValueKind kind) {
  const std::string name = to_string(kind);
  const bool vowel = name[0] == 'a' || name[0] == 'i' || name[0] == 'o' || name[0] == 'r';
  return (vowel ? "an " : "a ") + name;
}

// The category and type only: "shape 'rectangle'" (or "scene").
std::string short_name(const SceneNode& node) {
  if (node.type.empty()) return node.category;
  return node.category + " '" + node.type + "'";
}

void note_query(const SceneNode& node, const std::string& name) {
  if (std::find(node.queried.begin(), node.queried.end(), name) == node.queried.end())
    node.queried.push_back(name);
}

std::string got(const Param& p) {
  std::string s = with_article(p.kind);
  if (p.kind == ValueKind::Object && p.object) s += " (" + short_name(*p.object) + ")";
  return s;
}

[[noreturn]] void wrong_kind(const SceneNode& node, const Param& p, const std::string& expected) {
  throw InputError(p.where, "parameter '" + p.name + "' of " + short_name(node) + " must be " +
                                expected + ", got " + got(p));
}

}  // namespace

std::string SceneNode::describe() const {
  std::string s = short_name(*this);
  if (!id.empty()) s += " id='" + id + "'";
  if (where.known()) {
    SourceLocation line_only = where;
    line_only.column = 0;
    s += " (" + line_only.str() + ")";
  }
  return s;
}

bool SceneNode::has(const std::string& name) const {
  note_query(*this, name);
  return std::any_of(params.begin(), params.end(),
                     [&](const Param& p) { return p.name == name; });
}

const Param* SceneNode::find(const std::string& name) const {
  note_query(*this, name);
  for (const Param& p : params) {
    if (p.name == name) {
      p.used = true;
      return &p;
    }
  }
  return nullptr;
}

double SceneNode::get_float(const std::string& name) const {
  const Param* p = find(name);
  if (!p) fail("missing parameter '" + name + "'; expected <float name=\"" + name +
               "\" value=\"...\"/>");
  return get_float(name, 0.0);
}

double SceneNode::get_float(const std::string& name, double def) const {
  const Param* p = find(name);
  if (!p) return def;
  if (p->kind == ValueKind::Float) return p->f;
  if (p->kind == ValueKind::Integer) return static_cast<double>(p->i);
  wrong_kind(*this, *p, "a float");
}

long long SceneNode::get_integer(const std::string& name, long long def) const {
  const Param* p = find(name);
  if (!p) return def;
  if (p->kind != ValueKind::Integer) wrong_kind(*this, *p, "an integer");
  return p->i;
}

bool SceneNode::get_boolean(const std::string& name, bool def) const {
  const Param* p = find(name);
  if (!p) return def;
  if (p->kind != ValueKind::Boolean) wrong_kind(*this, *p, "a boolean");
  return p->b;
}

std::string SceneNode::get_string(const std::string& name, const std::string& def) const {
  const Param* p = find(name);
  if (!p) return def;
  if (p->kind != ValueKind::String) wrong_kind(*this, *p, "a string");
  return p->s;
}

std::string SceneNode::get_string(const std::string& name) const {
  if (!find(name))
    fail("missing parameter '" + name + "'; expected <string name=\"" + name +
         "\" value=\"...\"/>");
  return get_string(name, std::string());
}

Vec3 SceneNode::get_rgb(const std::string& name, const Vec3& def) const {
  const Param* p = find(name);
  if (!p) return def;
  if (p->kind == ValueKind::Rgb) return p->v;
  if (p->kind == ValueKind::Float) return Vec3::Constant(p->f);
  if (p->kind == ValueKind::Integer) return Vec3::Constant(static_cast<double>(p->i));
  wrong_kind(*this, *p, "an rgb or a float");
}

// Mitsuba 3 stores <point> and <vector> alike; either satisfies both getters.
Vec3 SceneNode::get_point(const std::string& name, const Vec3& def) const {
  const Param* p = find(name);
  if (!p) return def;
  if (p->kind != ValueKind::Point && p->kind != ValueKind::Vector) wrong_kind(*this, *p, "a point");
  return p->v;
}

Vec3 SceneNode::get_vector(const std::string& name, const Vec3& def) const {
  const Param* p = find(name);
  if (!p) return def;
  if (p->kind != ValueKind::Point && p->kind != ValueKind::Vector)
    wrong_kind(*this, *p, "a vector");
  return p->v;
}

Mat4 SceneNode::get_transform(const std::string& name, const Mat4& def) const {
  const Param* p = find(name);
  if (!p) return def;
  if (p->kind != ValueKind::Transform) wrong_kind(*this, *p, "a transform");
  return p->m;
}

std::string SceneNode::get_filename(const std::string& name) const {
  const Param* p = find(name);
  if (!p)
    fail("missing parameter '" + name + "'; expected <string name=\"" + name +
         "\" value=\"path\"/>");
  if (p->kind != ValueKind::String) wrong_kind(*this, *p, "a string (a file name)");
  // The loader resolves and checks parameters named "filename"; others are
  // checked here, relative to the working directory.
  std::error_code ec;
  if (!std::filesystem::is_regular_file(p->s, ec))
    fail(*p, "file not found: '" + p->s + "'");
  return p->s;
}

std::vector<std::pair<NodePtr, SourceLocation>> SceneNode::entries_of(const std::string& category) const {
  note_query(*this, "<" + category + ">");
  child_used.resize(children.size(), false);
  std::vector<std::pair<NodePtr, SourceLocation>> out;
  for (size_t k = 0; k < children.size(); ++k) {
    if (children[k]->category == category) {
      child_used[k] = true;
      out.emplace_back(children[k], child_location(k));
    }
  }
  // Mitsuba finds nested BSDFs, emitters, films, samplers and filters by
  // their type, whatever name they carry (<ref name="bsdf" id="..."/> in its
  // own scenes); textures are looked up by name as parameters.
  if (category != "texture")
    for (const Param& p : params)
      if (p.kind == ValueKind::Object && p.object && p.object->category == category) {
        p.used = true;
        out.emplace_back(p.object, p.where);
      }
  return out;
}

std::vector<NodePtr> SceneNode::children_of(const std::string& category) const {
  std::vector<NodePtr> out;
  for (auto& [node, where] : entries_of(category)) out.push_back(std::move(node));
  return out;
}

SourceLocation SceneNode::child_location(std::size_t k) const {
  return k < child_where.size() ? child_where[k] : children.at(k)->where;
}

NodePtr SceneNode::child_of(const std::string& category) const {
  const auto all = entries_of(category);
  if (all.size() > 1) {
    throw InputError(all[1].second, describe() + " has more than one " + category + " (" +
                                        all[0].first->describe() + " and " + all[1].first->describe() +
                                        "); expected at most one");
  }
  return all.empty() ? nullptr : all[0].first;
}

void SceneNode::check_all_used() const {
  std::string reads;
  for (const std::string& q : queried) reads += (reads.empty() ? "" : ", ") + q;
  const std::string known =
      reads.empty() ? "this plugin reads no parameters" : "this plugin reads: " + reads;
  for (const Param& p : params) {
    if (!p.used)
      throw InputError(p.where, "unused parameter '" + p.name + "' of " + short_name(*this) +
                                    "; " + known);
  }
  child_used.resize(children.size(), false);
  for (size_t k = 0; k < children.size(); ++k) {
    if (!child_used[k])
      throw InputError(child_location(k), "unused " + short_name(*children[k]) + " inside " +
                                               short_name(*this) + "; " + known);
  }
}

void SceneNode::fail(const std::string& message) const {
  // The location leads the message already; name the node without repeating it.
  std::string name = short_name(*this);
  if (!id.empty()) name += " id='" + id + "'";
  throw InputError(where, name + ": " + message);
}

void SceneNode::fail(const Param& param, const std::string& message) const {
  throw InputError(param.where,
                   "parameter '" + param.name + "' of " + short_name(*this) + ": " + message);
}

}  // namespace lfsim::scenes
