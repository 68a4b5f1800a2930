// Mitsuba 3 XML scene loader (the subset in docs/scene-format.md).
#pragma once

#include <filesystem>
#include <map>
#include <string>

#include "lfsim/scenes/scene_desc.h"

namespace lfsim::scenes {

// At most this many objects (shape, bsdf, texture, ...) nest inside one
// another, counting the outermost one below <scene> and through includes:
// deeper nesting is an InputError at the first object too deep (every later
// stage walks the tree recursively).
constexpr int kMaxObjectDepth = 64;

struct LoadOptions {
  // -D name=value: gives $name everywhere in the scene, with or without a
  // <default> for it, and wins over the <default>'s value (Mitsuba 3's -D).
  // A name that no $name of the scene uses is an InputError, as in Mitsuba 3.
  std::map<std::string, std::string> defines;
};

// Parses `path` into a tree rooted at a node of category "scene". Files of
// Mitsuba 0.4-0.6 (version 0.x.y) are upgraded to the Mitsuba 3 spelling and
// 2.x.y is read as 3 (docs/scene-format.md, "Older scene versions"). Throws
// InputError naming file, line and column and what was expected for: XML
// syntax errors, unknown tags, missing/unknown attributes, malformed numbers,
// undefined $names, unused defines, unknown ref ids (a <ref> may precede the
// object it names), reference cycles, duplicate ids, include cycles, missing
// files, objects nested deeper than kMaxObjectDepth.
NodePtr load_scene_file(const std::filesystem::path& path, const LoadOptions& options = {});
NodePtr load_scene_string(const std::string& xml, const std::filesystem::path& base_dir,
                          const LoadOptions& options = {});

// Built-in scenes (scenes/data): "tagroom" -> its file path; an empty path when unknown.
std::filesystem::path builtin_scene_path(const std::string& name);
std::vector<std::string> builtin_scene_names();
// A scene argument is a file path or the name of a built-in scene.
std::filesystem::path resolve_scene_argument(const std::string& argument);

}  // namespace lfsim::scenes
