#include "lfsim/render/registry.h"

#include <mutex>

#include "lfsim/core/error.h"
#include "lfsim/render/base/bsdf.h"
#include "lfsim/render/base/texture.h"

namespace lfsim::render {

namespace {
Registry& raw_registry() {
  static Registry registry;
  return registry;
}
}  // namespace

Registry& Registry::instance() {
  static std::once_flag once;
  std::call_once(once, [] { register_builtin_plugins(); });
  return raw_registry();
}

void Registry::add_raw(PluginInfo info) { raw_registry().add(std::move(info)); }

void Registry::add(PluginInfo info) {
  auto key = std::make_pair(info.category, info.name);
  plugins_[key] = std::move(info);
}

const PluginInfo* Registry::find(const std::string& category, const std::string& name) const {
  auto it = plugins_.find({category, name});
  return it == plugins_.end() ? nullptr : &it->second;
}

std::vector<const PluginInfo*> Registry::all() const {
  std::vector<const PluginInfo*> out;
  for (const auto& [key, info] : plugins_) out.push_back(&info);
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

}  // namespace lfsim::render
