// Plugin registry: maps (category, type) to a factory that reads its own
// parameters from the scene tree. Built-in plugins are registered on first
// use; other modules (the light-field emitter, later) add theirs with add()
// before loading a scene, without render/ knowing them.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "lfsim/render/types.h"
#include "lfsim/scenes/scene_desc.h"

namespace lfsim::render {

class Bsdf;
class Texture;
class Builder;

struct PluginInfo {
  std::string category;  // shape, bsdf, texture, emitter, sensor, film, rfilter, sampler, integrator
  std::string name;
  std::string doc;       // parameter table: name, unit, default; printed by --list-plugins
  std::function<std::shared_ptr<void>(const scenes::SceneNode&, Builder&)> create;
};

class Registry {
 public:
  static Registry& instance();
  void add(PluginInfo info);
  // Adds without triggering the built-in registration (used by it).
  static void add_raw(PluginInfo info);
  const PluginInfo* find(const std::string& category, const std::string& name) const;
  std::vector<const PluginInfo*> all() const;
  std::vector<std::string> names(const std::string& category) const;

 private:
  std::map<std::pair<std::string, std::string>, PluginInfo> plugins_;
};

// Registers a typed factory.
template <typename T>
void register_plugin(const std::string& category, const std::string& name, const std::string& doc,
                     std::function<std::shared_ptr<T>(const scenes::SceneNode&, Builder&)> make) {
  Registry::add_raw(PluginInfo{
      category, name, doc,
      [make](const scenes::SceneNode& node, Builder& b) -> std::shared_ptr<void> {
        return make(node, b);
      }});
}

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
  // The one unnamed bsdf child of a shape, or a default diffuse BSDF.
  std::shared_ptr<const Bsdf> bsdf_child(const scenes::SceneNode& owner);

 private:
  std::map<const scenes::SceneNode*, std::shared_ptr<void>> cache_;
};

// Called once by Registry::instance().
void register_builtin_plugins();

}  // namespace lfsim::render
