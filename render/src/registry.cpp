#include "lfsim/render/registry.h"

#include "lfsim/core/error.h"
#include "lfsim/render/base/bsdf.h"
#include "lfsim/render/base/filter.h"
#include "lfsim/render/base/texture.h"

namespace lfsim::render {

Registry& Registry::instance() {
  static Registry registry;
  return registry;
}

void Registry::add(PluginInfo info) {
  auto plugin = std::make_shared<const PluginInfo>(std::move(info));
  std::vector<std::string> names = plugin->aliases;
  names.insert(names.begin(), plugin->name);
  for (const std::string& name : names) {
    auto it = plugins_.find({plugin->category, name});
    if (it != plugins_.end())
      throw InternalError(plugin->category + " plugin '" + name + "' is registered twice: by " + it->second->file +
                          " and by " + plugin->file);
  }
  for (const std::string& name : names) plugins_.emplace(std::make_pair(plugin->category, name), plugin);
}

const PluginInfo* Registry::find(const std::string& category, const std::string& name) const {
  auto it = plugins_.find({category, name});
  return it == plugins_.end() ? nullptr : it->second.get();
}

std::vector<const PluginInfo*> Registry::all() const {
  std::vector<const PluginInfo*> out;
  for (const auto& [key, info] : plugins_) out.push_back(info.get());
  return out;
}

std::vector<std::string> Registry::names(const std::string& category) const {
  std::vector<std::string> out;
  for (const auto& [key, info] : plugins_)
    if (key.first == category) out.push_back(key.second);
  return out;
}

std::shared_ptr<void> Builder::create_any(const scenes::NodePtr& node) {
  auto it = cache_.find(node.get());
  if (it != cache_.end()) return it->second;
  const PluginInfo* info = Registry::instance().find(node->category, node->type);
  if (!info) {
    std::string known;
    for (const auto& n : Registry::instance().names(node->category))
      known += (known.empty() ? "" : ", ") + n;
    node->fail("unknown " + node->category + " plugin '" + node->type +
               "'; expected one of: " + known);
  }
  std::shared_ptr<void> object;
  try {
    object = info->create(*node, *this);
  } catch (const InputError& e) {
    if (e.where().known()) throw;
    node->fail(e.detail());  // give location-less errors the node's location
  }
  node->check_all_used();
  cache_[node.get()] = object;
  return object;
}

std::shared_ptr<const Texture> Builder::texture(const scenes::SceneNode& owner,
                                                const std::string& name, const Color& def) {
  const scenes::Param* p = owner.find(name);
  if (!p) return std::make_shared<ConstantTexture>(def);
  if (p->kind == scenes::ValueKind::Object) {
    if (p->object->category != "texture")
      owner.fail(*p, "parameter '" + name + "' must be an rgb value, a float or a texture, got a " +
                         p->object->category);
    return create<Texture>(p->object);
  }
  return std::make_shared<ConstantTexture>(owner.get_rgb(name, def));
}

std::shared_ptr<void> Builder::create_default(const std::string& category, const std::string& type) {
  const PluginInfo* info = Registry::instance().find(category, type);
  LFSIM_CHECK(info != nullptr);
  scenes::SceneNode node;
  node.category = category;
  node.type = type;
  return info->create(node, *this);
}

std::shared_ptr<const Bsdf> Builder::bsdf_child(const scenes::SceneNode& owner) {
  if (auto node = owner.child_of("bsdf")) return create<Bsdf>(node);
  static const auto fallback = std::static_pointer_cast<const Bsdf>(create_default("bsdf", "diffuse"));
  return fallback;
}

std::shared_ptr<const Filter> Builder::default_filter() {
  return std::static_pointer_cast<const Filter>(create_default("rfilter", "gaussian"));
}

}  // namespace lfsim::render
