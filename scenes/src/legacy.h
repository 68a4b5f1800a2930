// Scene versions and the upgrade of Mitsuba 0.4-0.6 files to the Mitsuba 3
// spelling (docs/scene-format.md, "Older scene versions").
//
// As Mitsuba 3 does when it reads an old file, the upgrade rewrites the parsed
// XML tree in place before anything else reads it: camelCase parameter names
// become snake_case, <lookAt> becomes <lookat>, and so on. lfsim goes further
// where Mitsuba 3 would change what the scene means or stop: <srgb> values,
// uoffset/uscale with Mitsuba 0.5's order, 0.5's conductor default, plugin
// names of 0.5 that lfsim implements under another name. Parameters that
// Mitsuba 3 dropped are ignored only where they change nothing; otherwise the
// upgrade stops with an error at the element.
#pragma once

#include <functional>
#include <optional>
#include <string>
#include <string_view>

#include <pugixml.hpp>

#include "lfsim/core/error.h"

namespace lfsim::scenes::legacy {

// How the loader reads a file.
enum class Dialect {
  Mitsuba3,   // 3.x.y, and 2.x.y (Mitsuba 3 reads Mitsuba 2 scenes unchanged)
  Mitsuba05,  // 0.4.x to 0.6.x: upgraded by upgrade_tree()
};

// The dialect of a version attribute's value, or std::nullopt with the
// reason in *why ("unsupported scene version '4.0.0'; ...").
std::optional<Dialect> dialect_of(std::string_view version, std::string* why);

// The loader's view of where nodes are: the upgrade renames and creates
// nodes, and every message must still name the original element's line.
struct Locations {
  std::function<SourceLocation(pugi::xml_node)> node;
  std::function<SourceLocation(pugi::xml_node, pugi::xml_attribute)> attribute;
  // `created` and its attributes (call it once they are set) are reported
  // where `original` is.
  std::function<void(pugi::xml_node created, pugi::xml_node original)> same_place;
};

// Rewrites the tree under a Mitsuba 0.4-0.6 <scene> root in place. Throws
// InputError at the original element for what cannot be upgraded.
void upgrade_tree(pugi::xml_node root, const Locations& where);

// Mitsuba 3's rule: an underscore before each lower-to-upper case step and the
// upper-case run lowered ("toWorld" -> "to_world", "intIOR" -> "int_ior").
std::string snake_case(std::string_view name);

// For a name that is not valid in a version 3 file because it is a Mitsuba 0.5
// spelling: "'toWorld' is the Mitsuba 0.5 spelling of 'to_world'"; else "".
std::string name_hint(std::string_view name);
// The same for tags (<lookAt>, <srgb>); "" when the tag is no 0.5 spelling.
std::string tag_hint(std::string_view tag);

// sRGB transfer function, encoded value -> linear (IEC 61966-2-1), as
// Mitsuba 0.5's <srgb>.
double srgb_to_linear(double encoded);

}  // namespace lfsim::scenes::legacy
