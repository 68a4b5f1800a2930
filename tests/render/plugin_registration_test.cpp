// Plugins register themselves in their own files (render/include/lfsim/render/registry.h).
// The truth here is the source tree: every .cpp file in a plugin folder of
// render/src registers exactly one plugin, named after the file, of the
// folder's category; no other file registers any; and the registry holds
// exactly those plugins. A registrar the linker dropped, a file without a
// registration or with two, a plugin named unlike its file, and a plugin
// registered from outside the plugin folders all fail.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <regex>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "lfsim/core/error.h"
#include "lfsim/render/registry.h"

namespace lfsim::render {
namespace {

namespace fs = std::filesystem;

// LFSIM_TEST_DATA is <source>/tests/data.
const fs::path kRenderSrc = fs::path(LFSIM_TEST_DATA).parent_path().parent_path() / "render" / "src";

// The plugin folders (docs/design.md "Where things are") and the categories
// their plugins belong to.
const std::map<std::string, std::set<std::string>> kPluginFolders = {
    {"bsdfs", {"bsdf"}},          {"emitters", {"emitter"}}, {"filters", {"rfilter"}},
    {"integrators", {"integrator"}}, {"samplers", {"sampler"}}, {"sensors", {"sensor", "film"}},
    {"shapes", {"shape"}},        {"textures", {"texture"}}};

std::string read_text(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

int registrations_in(const fs::path& p) {
  static const std::regex kMacro(R"(\bLFSIM_EXPORT_PLUGIN(_ALIASES)?\s*\()");
  const std::string text = read_text(p);
  return static_cast<int>(std::distance(std::sregex_iterator(text.begin(), text.end(), kMacro), std::sregex_iterator()));
}

// "bsdfs/diffuse.cpp": the last two components, however the build spelled
// the path in __FILE__ (absolute, or relative to the build folder).
std::string folder_and_file(const fs::path& p) {
  return (p.parent_path().filename() / p.filename()).generic_string();
}

// Each plugin once, by the file that registered it.
std::map<std::string, std::vector<const PluginInfo*>> registered_by_file() {
  std::set<const PluginInfo*> seen;
  std::map<std::string, std::vector<const PluginInfo*>> out;
  for (const PluginInfo* p : Registry::instance().all())
    if (seen.insert(p).second) out[folder_and_file(p->file)].push_back(p);
  return out;
}

TEST(PluginRegistration, EveryPluginFileRegistersExactlyOnePluginNamedAfterIt) {
  ASSERT_TRUE(fs::is_directory(kRenderSrc)) << kRenderSrc;
  const auto registered = registered_by_file();
  std::set<std::string> plugin_files;
  for (const auto& [folder, categories] : kPluginFolders) {
    ASSERT_TRUE(fs::is_directory(kRenderSrc / folder)) << folder;
    for (const auto& entry : fs::directory_iterator(kRenderSrc / folder)) {
      if (entry.path().extension() != ".cpp") continue;
      const std::string file = folder_and_file(entry.path());
      plugin_files.insert(file);
      EXPECT_EQ(registrations_in(entry.path()), 1) << file << " must register exactly one plugin";
      auto it = registered.find(file);
      if (it == registered.end()) {
        ADD_FAILURE() << file << " registered nothing at run time (is its registrar linked?)";
        continue;
      }
      ASSERT_EQ(it->second.size(), 1u) << file;
      const PluginInfo& p = *it->second[0];
      EXPECT_EQ(p.name, entry.path().stem().string()) << file;
      EXPECT_EQ(categories.count(p.category), 1u) << file << " registers a " << p.category;
      EXPECT_FALSE(p.doc.empty()) << file;
    }
  }
  EXPECT_GE(plugin_files.size(), 40u);  // the scan found the plugins, not an empty folder
  // Nothing registered from anywhere else.
  for (const auto& [file, plugins] : registered)
    EXPECT_EQ(plugin_files.count(file), 1u) << plugins[0]->category << " '" << plugins[0]->name
                                            << "' is registered by " << file << ", outside the plugin folders";
}

TEST(PluginRegistration, NoFileOutsideThePluginFoldersRegistersAPlugin) {
  int scanned = 0;
  for (const auto& entry : fs::recursive_directory_iterator(kRenderSrc)) {
    if (entry.path().extension() != ".cpp") continue;
    const fs::path folder = fs::relative(entry.path(), kRenderSrc).parent_path();
    if (kPluginFolders.count(folder.generic_string())) continue;
    ++scanned;
    EXPECT_EQ(registrations_in(entry.path()), 0) << entry.path();
  }
  EXPECT_GE(scanned, 5);  // registry.cpp, scene.cpp, ...
  // Every folder of render/src is a plugin folder (a new one is scanned
  // only once it is listed above).
  for (const auto& entry : fs::directory_iterator(kRenderSrc)) {
    if (!entry.is_directory()) continue;
    EXPECT_EQ(kPluginFolders.count(entry.path().filename().string()), 1u) << entry.path();
  }
}

TEST(PluginRegistration, AliasesNameTheSamePlugin) {
  const Registry& r = Registry::instance();
  const PluginInfo* independent = r.find("sampler", "independent");
  ASSERT_NE(independent, nullptr);
  for (const char* alias : {"stratified", "multijitter", "orthogonal", "ldsampler", "low_discrepancy"})
    EXPECT_EQ(r.find("sampler", alias), independent) << alias;
  EXPECT_EQ(r.names("sampler"), (std::vector<std::string>{"independent", "ldsampler", "low_discrepancy",
                                                          "multijitter", "orthogonal", "stratified"}));
}

TEST(Registry, ANameRegisteredTwiceIsAnInternalErrorNamingBothFiles) {
  Registry r;
  auto info = [](const std::string& name, std::vector<std::string> aliases, const std::string& file) {
    return PluginInfo{"bsdf", name, std::move(aliases), "doc", file, nullptr};
  };
  r.add(info("first", {"other"}, "bsdfs/first.cpp"));
  try {
    r.add(info("second", {"other"}, "bsdfs/second.cpp"));  // an alias taken
    FAIL() << "no error";
  } catch (const InternalError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("bsdf plugin 'other'"), std::string::npos) << what;
    EXPECT_NE(what.find("bsdfs/first.cpp"), std::string::npos) << what;
    EXPECT_NE(what.find("bsdfs/second.cpp"), std::string::npos) << what;
  }
  EXPECT_THROW(r.add(info("first", {}, "bsdfs/third.cpp")), InternalError);
  EXPECT_NE(r.find("bsdf", "first"), nullptr);
  EXPECT_EQ(r.find("bsdf", "first")->file, "bsdfs/first.cpp");
}

}  // namespace
}  // namespace lfsim::render
