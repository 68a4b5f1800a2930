// The parsed scene: a tree of plugin nodes with typed, located parameters.
//
// The loader (loader.h) turns a Mitsuba 3 XML file into this tree: defaults
// and $name substitution, include, ref/id, transforms and typed values are all
// resolved here. It knows nothing about what a plugin means; each plugin's
// Create() (render/) reads its own parameters through the accessors below,
// which mark them used. After a plugin is created, check_all_used() rejects
// every parameter or child object nobody read (STYLE.md: reject what nobody
// read), naming its file and line.
#pragma once

#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "lfsim/core/error.h"
#include "lfsim/core/transform.h"

namespace lfsim::scenes {

struct SceneNode;
using NodePtr = std::shared_ptr<SceneNode>;

enum class ValueKind { Float, Integer, Boolean, String, Rgb, Point, Vector, Transform, Object };
const char* to_string(ValueKind kind);

struct Param {
  std::string name;
  ValueKind kind = ValueKind::Float;
  double f = 0;          // Float (also set for Integer)
  long long i = 0;       // Integer
  bool b = false;        // Boolean
  std::string s;         // String; for parameters named "filename" an absolute,
                         // existing path resolved against the including file's folder
  Vec3 v = Vec3::Zero(); // Rgb, Point, Vector
  Mat4 m = Mat4::Identity();  // Transform
  NodePtr object;        // Object (nested or referenced by <ref name=.. id=..>)
  SourceLocation where;
  mutable bool used = false;
};

struct SceneNode {
  std::string category;  // scene, shape, bsdf, texture, emitter, sensor, film,
                         // rfilter, sampler, integrator
  std::string type;      // plugin name (the type attribute); empty for scene
  std::string id;        // the id attribute, if any
  std::string version;   // the scene's version attribute (category scene only)
  // Category scene only: every file the loader read or resolved for the scene
  // (the scene file, its includes, spectrum files, every `filename`
  // parameter), absolute, in the order met: the scene's inputs, which no
  // output may overwrite.
  std::vector<std::filesystem::path> files;
  SourceLocation where;
  std::vector<Param> params;       // named values and named objects, document order
  std::vector<NodePtr> children;   // unnamed nested or referenced objects, document order
  mutable std::vector<bool> child_used;  // parallel to children
  // Parallel to children: where each appears in this node, which for a
  // <ref> is the ref itself, not the referenced object's definition.
  std::vector<SourceLocation> child_where;
  mutable std::vector<std::string> queried;  // every name a plugin asked for

  // "shape 'rectangle' (scene.xml:12)"
  std::string describe() const;
  // Where children[k] appears in this node: its <ref>, or (written inline)
  // its own element; equal to children[k]->where exactly when inline.
  SourceLocation child_location(std::size_t k) const;

  // ---- Accessors used by plugin Create() functions -------------------------
  // Each marks the parameter used and records the name as known. A parameter
  // of the wrong kind is an InputError at the parameter's location naming the
  // expected kind. Absent parameters return the default (or throw for get_*
  // without default, naming the node and the missing name).
  bool has(const std::string& name) const;
  const Param* find(const std::string& name) const;  // marks used; nullptr when absent
  double get_float(const std::string& name) const;
  double get_float(const std::string& name, double def) const;
  long long get_integer(const std::string& name, long long def) const;
  bool get_boolean(const std::string& name, bool def) const;
  std::string get_string(const std::string& name, const std::string& def) const;
  std::string get_string(const std::string& name) const;
  Vec3 get_rgb(const std::string& name, const Vec3& def) const;   // rgb, or float broadcast
  Vec3 get_point(const std::string& name, const Vec3& def) const;
  Vec3 get_vector(const std::string& name, const Vec3& def) const;
  Mat4 get_transform(const std::string& name, const Mat4& def) const;
  // An existing file (resolved); InputError when absent.
  std::string get_filename(const std::string& name) const;
  // Children of a category, marked used: the unnamed ones in document order,
  // then (except for textures, which are named parameters) named objects of
  // that category, as Mitsuba finds nested objects by type.
  std::vector<NodePtr> children_of(const std::string& category) const;
  // The same, each with where it appears in this node (child_location, or
  // the parameter's place for a named object).
  std::vector<std::pair<NodePtr, SourceLocation>> entries_of(const std::string& category) const;
  // Exactly zero or one child of a category (as children_of); two is an InputError.
  NodePtr child_of(const std::string& category) const;
  // Throws InputError at the first parameter or child nobody read, listing
  // the names this plugin understands.
  void check_all_used() const;
  // Throws InputError at `where` of this node: "<describe()>: message".
  [[noreturn]] void fail(const std::string& message) const;
  [[noreturn]] void fail(const Param& param, const std::string& message) const;
};

}  // namespace lfsim::scenes
