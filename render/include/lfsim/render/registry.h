// Plugin registry: maps (category, type) to a factory that reads its own
// parameters from the scene tree.
//
// A plugin registers itself in its own source file with one macro at the
// end of the file (as Mitsuba's MI_EXPORT_PLUGIN), so adding a plugin
// touches that file alone:
//
//   LFSIM_EXPORT_PLUGIN(Bsdf, "bsdf", "diffuse", kDoc, [](const scenes::SceneNode& n, Builder& b) {
//     ...read the parameters, return std::shared_ptr<Diffuse>...
//   });
//
// The macro defines a static object whose constructor adds the plugin to
// Registry::instance() before main() runs. Nothing refers to that object,
// so a static archive holding it must be linked whole, or the linker drops
// the file: render/CMakeLists.txt links lfsim_render so, and a module that
// adds plugins of its own (the light-field emitter, later) must do the same.
// The plugin in foo.cpp is named foo (tests/render/plugin_registration_test.cpp
// checks every plugin file against the registry).
#pragma once

#include <functional>
#include <iterator>
#include <map>
#include <memory>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "lfsim/render/types.h"
#include "lfsim/scenes/scene_desc.h"

namespace lfsim::render {

class Bsdf;
class Filter;
class Texture;
class Builder;

struct PluginInfo {
  std::string category;  // shape, bsdf, texture, emitter, sensor, film, rfilter, sampler, integrator
  std::string name;
  std::vector<std::string> aliases;  // other names of the same plugin (Mitsuba's sampler names)
  std::string doc;       // parameter table: name, unit, default; printed by --list-plugins
  std::string file;      // the source file that registered it (__FILE__)
  std::function<std::shared_ptr<void>(const scenes::SceneNode&, Builder&)> create;
};

class Registry {
 public:
  static Registry& instance();
  // Adds a plugin under its name and each alias. A name that a category
  // already holds is an internal error naming both source files.
  void add(PluginInfo info);
  const PluginInfo* find(const std::string& category, const std::string& name) const;
  // Ordered by category, then name; a plugin appears once per name (its
  // aliases repeat it).
  std::vector<const PluginInfo*> all() const;
  std::vector<std::string> names(const std::string& category) const;

 private:
  std::map<std::pair<std::string, std::string>, std::shared_ptr<const PluginInfo>> plugins_;
};

// What LFSIM_EXPORT_PLUGIN defines: registers a factory returning (a
// shared_ptr convertible to) std::shared_ptr<Interface>.
class PluginRegistrar {
 public:
  template <typename Interface, typename Factory>
  PluginRegistrar(std::type_identity<Interface>, const char* category, const char* name,
                  std::vector<std::string> aliases, const char* doc, const char* file, Factory make) {
    Registry::instance().add(PluginInfo{
        category, name, std::move(aliases), doc, file,
        [make](const scenes::SceneNode& node, Builder& b) -> std::shared_ptr<void> {
          // Through Interface, so that the void pointer is the Interface
          // subobject Builder::create casts back to.
          std::shared_ptr<Interface> object = make(node, b);
          return object;
        }});
  }
};

// One per plugin file (a second one in the same file does not compile).
#define LFSIM_EXPORT_PLUGIN(Interface, category, name, doc, ...)                                      \
  namespace {                                                                                        \
  const ::lfsim::render::PluginRegistrar lfsim_plugin_registrar_(                                    \
      std::type_identity<Interface>{}, category, name, {}, doc, __FILE__, __VA_ARGS__);              \
  }                                                                                                  \
  static_assert(true, "")

// The same with other names for the plugin: `aliases` is an array of C
// strings defined in the file.
#define LFSIM_EXPORT_PLUGIN_ALIASES(Interface, category, name, aliases, doc, ...)                     \
  namespace {                                                                                        \
  const ::lfsim::render::PluginRegistrar lfsim_plugin_registrar_(                                    \
      std::type_identity<Interface>{}, category, name,                                               \
      std::vector<std::string>(std::begin(aliases), std::end(aliases)), doc, __FILE__, __VA_ARGS__); \
  }                                                                                                  \
  static_assert(true, "")

// Instantiates nodes through the registry, caching by node so that an
// object referenced twice is created once, and checking that every
// parameter was read.
class Builder {
 public:
  template <typename T>
  std::shared_ptr<T> create(const scenes::NodePtr& node) {
    return std::static_pointer_cast<T>(create_any(node));
  }
  std::shared_ptr<void> create_any(const scenes::NodePtr& node);
  // A texture-valued parameter: an rgb/float value, or a nested/referenced
  // texture object; `def` when absent.
  std::shared_ptr<const Texture> texture(const scenes::SceneNode& owner, const std::string& name,
                                         const Color& def);
  // The one unnamed bsdf child of a shape, or Mitsuba's default: the
  // diffuse plugin with its defaults (reflectance 0.5), one object shared
  // by every shape without a BSDF.
  std::shared_ptr<const Bsdf> bsdf_child(const scenes::SceneNode& owner);
  // Mitsuba's default reconstruction filter: the gaussian plugin with its
  // defaults (stddev 0.5).
  std::shared_ptr<const Filter> default_filter();

 private:
  // The registered plugin `type` of `category` with every parameter at its default.
  std::shared_ptr<void> create_default(const std::string& category, const std::string& type);
  std::map<const scenes::SceneNode*, std::shared_ptr<void>> cache_;
};

}  // namespace lfsim::render
