// Mitsuba 3 XML scene loader: the subset described in docs/scene-format.md.
// A file of Mitsuba 0.4-0.6 is upgraded to the Mitsuba 3 spelling first
// (legacy.h), as Mitsuba 3 does; <path> adds folders to the file search.
//
// One pass over the document in order, as Mitsuba's own parser: <default>
// declarations take effect where they appear, so a $name must come after its
// <default> unless a define (-D) gives it. A <ref> may name an object defined
// anywhere in the scene, before or after it (as in Mitsuba 3): a ref to an
// object not yet read is resolved once the whole scene is read, and a
// reference cycle is refused then. Every error names the file, line and
// column of the element or attribute at fault and says what was expected.
#include "lfsim/scenes/loader.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <numbers>
#include <optional>
#include <sstream>
#include <string_view>
#include <unordered_map>
#include <unordered_set>

#include <Eigen/SVD>
#include <pugixml.hpp>

#include "legacy.h"
#include "lfsim/core/limits.h"
#include "lfsim/scenes/spectrum.h"
#include "text.h"

namespace lfsim::scenes {
namespace {

namespace fs = std::filesystem;

using text::kCategories;
using text::NumberStatus;
using text::parse_double;
using text::trim;
constexpr double kFloatMax = std::numeric_limits<float>::max();
constexpr std::array<std::string_view, 7> kValueTags = {"float", "integer", "boolean", "string",
                                                       "rgb",   "point",   "vector"};
constexpr std::array<std::string_view, 5> kTransformOps = {"translate", "rotate", "scale",
                                                           "matrix", "lookat"};

template <size_t N>
bool contains(const std::array<std::string_view, N>& list, std::string_view s) {
  return std::find(list.begin(), list.end(), s) != list.end();
}

template <typename List>
std::string join(const List& list) {
  std::string s;
  for (const auto& item : list) {
    if (!s.empty()) s += ", ";
    s += item;
  }
  return s;
}

bool is_identifier_start(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || c == '_';
}
bool is_identifier_char(char c) { return is_identifier_start(c) || (c >= '0' && c <= '9'); }

bool is_identifier(std::string_view s) {
  if (s.empty() || !is_identifier_start(s[0])) return false;
  return std::all_of(s.begin(), s.end(), is_identifier_char);
}

// ---- Messages --------------------------------------------------------------
// A value echoed in a message is cut to its first 200 characters: a 100 MB
// attribute must not end up whole on stderr.
std::string clip(std::string_view s) {
  constexpr std::size_t kMax = 200;
  if (s.size() <= kMax) return std::string(s);
  std::size_t cut = kMax;
  while (cut > 0 && (static_cast<unsigned char>(s[cut]) & 0xC0) == 0x80) --cut;  // not inside a UTF-8 character
  return std::string(s.substr(0, cut)) + "\u2026 (" + std::to_string(s.size()) + " characters)";
}

// ---- Numbers ---------------------------------------------------------------
// parse_double (text.h): the whole (trimmed) text must be one finite number.

// Numbers in a list are separated by commas ("1, 2, 3") or, without commas,
// by white space ("1 2 3"). Empty fields ("1,,2") are kept so that they fail.
std::vector<std::string> split_list(std::string_view text) {
  std::vector<std::string> out;
  const std::string_view s = trim(text);
  if (s.empty()) return out;
  if (s.find(',') != std::string_view::npos) {
    size_t start = 0;
    while (true) {
      const size_t comma = s.find(',', start);
      out.emplace_back(trim(s.substr(start, comma - start)));
      if (comma == std::string_view::npos) break;
      start = comma + 1;
    }
  } else {
    std::istringstream is{std::string(s)};
    std::string token;
    while (is >> token) out.push_back(token);
  }
  return out;
}

// ---- One source file -------------------------------------------------------

struct Source {
  std::string file;   // as shown in messages
  int serial = 0;     // tells two inclusions of one file apart
  fs::path dir;       // relative paths inside this file resolve against it
  std::string text;          // as read, for locating text nodes
  std::vector<char> buffer;  // parsed in place: attribute pointers locate attributes
  std::vector<size_t> line_starts;
  pugi::xml_document doc;
  // Offsets of the nodes and attributes of an upgraded file (legacy.h), taken
  // before the upgrade renamed or created them: pugixml forgets the offset of
  // a renamed node, and a created one has none.
  std::unordered_map<const void*, ptrdiff_t> kept_offsets;

  SourceLocation at_offset(ptrdiff_t offset) const {
    if (offset < 0) return SourceLocation{file, 0, 0};
    const auto it = std::upper_bound(line_starts.begin(), line_starts.end(),
                                     static_cast<size_t>(offset));
    const size_t line = static_cast<size_t>(it - line_starts.begin());  // 1-based
    const size_t column = static_cast<size_t>(offset) - line_starts[line - 1] + 1;
    return SourceLocation{file, static_cast<int>(line), static_cast<int>(column)};
  }
  // An element is located at its '<' (offset_debug() gives its name), text
  // at its first non-blank character.
  SourceLocation at(const pugi::xml_node& node) const { return at_offset(offset(node)); }
  ptrdiff_t offset(const pugi::xml_node& node) const {
    if (!kept_offsets.empty()) {
      const auto it = kept_offsets.find(node.internal_object());
      if (it != kept_offsets.end()) return it->second;
    }
    ptrdiff_t offset = node.offset_debug();
    if (node.type() == pugi::node_element && offset > 0 &&
        text[static_cast<size_t>(offset - 1)] == '<')
      --offset;
    if (node.type() == pugi::node_pcdata && offset >= 0) {
      const size_t first = text.find_first_not_of(" \t\r\n", static_cast<size_t>(offset));
      if (first != std::string::npos) offset = static_cast<ptrdiff_t>(first);
    }
    return offset;
  }
  SourceLocation at(const pugi::xml_node& node, const pugi::xml_attribute& attr) const {
    if (!kept_offsets.empty()) {
      const auto it = kept_offsets.find(attr.internal_object());
      if (it != kept_offsets.end()) return at_offset(it->second);
    }
    const char* name = attr.name();
    if (name >= buffer.data() && name < buffer.data() + buffer.size())
      return at_offset(name - buffer.data());
    return at(node);
  }
};

std::unique_ptr<Source> parse_source(const std::string& text, const std::string& file,
                                     const fs::path& dir) {
  auto src = std::make_unique<Source>();
  src->file = file;
  src->dir = dir;
  src->text = text;
  src->buffer.assign(text.begin(), text.end());
  src->line_starts.push_back(0);
  for (size_t k = 0; k < text.size(); ++k)
    if (text[k] == '\n') src->line_starts.push_back(k + 1);
  const pugi::xml_parse_result result = src->doc.load_buffer_inplace(
      src->buffer.data(), src->buffer.size(), pugi::parse_default, pugi::encoding_utf8);
  // An empty document is reported by scene_root(), which knows whether it was included.
  if (!result && result.status != pugi::status_no_document_element) {
    throw InputError(src->at_offset(result.offset),
                     std::string("XML syntax error: ") + result.description() +
                         "; expected a well-formed XML document");
  }
  return src;
}

// Records where every element and attribute under `root` is, before an
// upgrade changes the tree.
void keep_offsets(Source& src, pugi::xml_node root) {
  std::vector<pugi::xml_node> stack{root};
  while (!stack.empty()) {
    const pugi::xml_node node = stack.back();
    stack.pop_back();
    src.kept_offsets.emplace(node.internal_object(), src.offset(node));
    for (pugi::xml_attribute a : node.attributes()) {
      const char* name = a.name();
      if (name >= src.buffer.data() && name < src.buffer.data() + src.buffer.size())
        src.kept_offsets.emplace(a.internal_object(), name - src.buffer.data());
    }
    for (pugi::xml_node child : node.children())
      if (child.type() == pugi::node_element) stack.push_back(child);
  }
}

// Every file the loader reads: a regular file within the size limit
// (core/limits.h), never a device such as /dev/zero.
std::string read_file(const fs::path& path, const std::string& what, const SourceLocation& where) {
  return read_input_file(path, what, kMaxTextFileBytes, where);
}

// $name substitution (docs/scene-format.md, Limits): a chain of defaults, each
// naming the one before several times, grows exponentially. Every value is
// bounded after substitution, and so is all substituted text of one load.
constexpr std::size_t kMaxSubstitutedValueBytes = std::size_t{1} << 20;
constexpr std::size_t kMaxSubstitutedTotalBytes = std::size_t{64} << 20;
// All XML read by one load, the main file and every inclusion of a file.
constexpr std::uintmax_t kMaxSceneTotalBytes = kMaxTextFileBytes;

// ---- Parser ----------------------------------------------------------------

struct DefaultDecl {
  std::string value;
  SourceLocation where;
  int serial = 0;  // of the declaring Source
};

struct IdEntry {
  NodePtr node;  // null while the object is still being parsed
  SourceLocation where;
};

// A <ref> to an object not read yet: `placeholder` stands in `parent` (as a
// child or an object parameter) until the scene is read.
struct PendingRef {
  SceneNode* parent;
  bool named;         // placeholder is parent->params[slot].object, else parent->children[slot]
  std::size_t slot;
  NodePtr placeholder;  // its id is the ref's id
  SourceLocation where;  // of the ref's id attribute
};

class Parser;

// An element with its attributes checked against what the tag allows.
class Element {
 public:
  Element(const Parser& parser, const Source& src, pugi::xml_node node,
          std::initializer_list<std::string_view> allowed);

  const std::string& tag() const { return tag_; }
  SourceLocation where() const { return src_.at(node_); }
  SourceLocation where(const char* attr) const {
    const pugi::xml_attribute a = node_.attribute(attr);
    return a ? src_.at(node_, a) : where();
  }
  bool present(const char* attr) const { return bool(node_.attribute(attr)); }
  // The attribute's value after $name substitution.
  std::optional<std::string> get(const char* attr) const;
  std::string require(const char* attr) const;
  std::string require_nonempty(const char* attr) const;
  // "<float name="fov">" (or "<float>") for messages.
  std::string label() const;
  // Value elements and transform operations hold no elements and no text.
  void expect_empty() const;
  [[noreturn]] void fail(const std::string& message) const { throw InputError(where(), message); }
  [[noreturn]] void fail(const char* attr, const std::string& message) const {
    throw InputError(where(attr), message);
  }

  double number(const char* attr) const;
  std::vector<double> numbers(const char* attr, std::initializer_list<size_t> counts,
                              const std::string& expected) const;
  // value="x, y, z" (one number broadcasts) or x/y/z attributes, missing ones = def.
  Vec3 vec3(double def) const;

 private:
  double number_from(const char* attr, const std::string& text, const std::string& what) const;

  const Parser& parser_;
  const Source& src_;
  pugi::xml_node node_;
  std::string tag_;
};

class Parser {
 public:
  explicit Parser(const LoadOptions& options) : options_(options) {}

  NodePtr parse(std::unique_ptr<Source> src, const fs::path& canonical) {
    if (!canonical.empty()) include_stack_.push_back(canonical);
    if (!canonical.empty()) add_file(canonical);
    main_dir_ = src->dir;
    src->serial = ++serial_;
    count_bytes(src->text.size(), src->at_offset(0));
    const pugi::xml_node root = scene_root(*src, std::nullopt);
    auto scene = std::make_shared<SceneNode>();
    scene->category = "scene";
    scene->where = src->at(root);
    scene->version = root.attribute("version").value();
    root_ = scene.get();
    parse_children(*src, root, *scene);
    resolve_refs();
    check_defines();
    scene->files = files_;
    return scene;
  }

  std::string substitute(const std::string& raw, const SourceLocation& where,
                         const std::string& attr) const {
    if (raw.find('$') == std::string::npos) return raw;
    std::string out;
    for (size_t k = 0; k < raw.size();) {
      if (raw[k] != '$' || k + 1 >= raw.size() || !is_identifier_start(raw[k + 1])) {
        out += raw[k++];
        continue;
      }
      size_t end = k + 1;
      while (end < raw.size() && is_identifier_char(raw[end])) ++end;
      const std::string name = raw.substr(k + 1, end - k - 1);
      // As Mitsuba 3: a define (-D name=value) gives $name everywhere, with or
      // without a <default>, and wins over one; otherwise the <default>
      // declared before this line gives it.
      const auto define = options_.defines.find(name);
      const auto it = defaults_.find(name);
      if (define == options_.defines.end() && it == defaults_.end()) {
        throw InputError(where, "attribute '" + attr + "' uses undefined $" + clip(name) +
                                    "; expected a <default name=\"" + clip(name) +
                                    "\" value=\"...\"/> before this line or a define -D " + clip(name) +
                                    "=VALUE (declared so far: " + declared_list() + "; defined: " +
                                    defined_list() + ")");
      }
      if (used_set_.insert(name).second) used_names_.push_back(name);
      const std::string& value = define != options_.defines.end() ? define->second : it->second.value;
      if (out.size() + value.size() > kMaxSubstitutedValueBytes)
        throw InputError(where, "attribute '" + attr + "' grows beyond " +
                                    byte_size_text(static_cast<double>(kMaxSubstitutedValueBytes)) +
                                    " by $name substitution (" + byte_size_text(static_cast<double>(out.size())) +
                                    " so far, then $" + clip(name) + " of " +
                                    byte_size_text(static_cast<double>(value.size())) +
                                    "); expected values of at most " +
                                    byte_size_text(static_cast<double>(kMaxSubstitutedValueBytes)) +
                                    " after substitution (defaults that name each other many times?)");
      out += value;
      k = end;
    }
    substituted_bytes_ += out.size();
    if (substituted_bytes_ > kMaxSubstitutedTotalBytes)
      throw InputError(where, "$name substitution has produced " +
                                  byte_size_text(static_cast<double>(substituted_bytes_)) +
                                  " of attribute text by attribute '" + attr + "'; expected at most " +
                                  byte_size_text(static_cast<double>(kMaxSubstitutedTotalBytes)) +
                                  " in one scene (docs/scene-format.md, Limits)");
    return out;
  }

  // All XML of one load, the main file and every inclusion, is bounded too:
  // a file included twice by a file included twice ... grows exponentially.
  void count_bytes(std::size_t bytes, const SourceLocation& where) {
    scene_bytes_ += bytes;
    if (scene_bytes_ > kMaxSceneTotalBytes)
      throw InputError(where, "the scene and its inclusions hold " +
                                  byte_size_text(static_cast<double>(scene_bytes_)) + " of XML; expected at most " +
                                  byte_size_text(static_cast<double>(kMaxSceneTotalBytes)) +
                                  " in all (docs/scene-format.md, Limits)");
  }

 private:
  std::string declared_list() const {
    return default_order_.empty() ? "none" : join(default_order_);
  }
  std::string defined_list() const {
    std::vector<std::string> names;
    for (const auto& [name, value] : options_.defines) names.push_back("-D " + clip(name));
    return names.empty() ? "none" : join(names);
  }

  // The <scene version="..."> root of a file (the main file or an include),
  // upgraded to the Mitsuba 3 spelling when the version is older (legacy.h).
  pugi::xml_node scene_root(Source& src, const std::optional<SourceLocation>& included_at) {
    pugi::xml_node root;
    for (pugi::xml_node node : src.doc.children()) {
      if (node.type() == pugi::node_pcdata || node.type() == pugi::node_cdata)
        throw InputError(src.at(node), "text outside the root element; expected only <scene>");
      if (node.type() != pugi::node_element) continue;
      if (root)
        throw InputError(src.at(node), "second root element <" + std::string(node.name()) +
                                           ">; a scene file has exactly one root, <scene>");
      root = node;
    }
    const std::string where_from = included_at ? " (included from " + included_at->str() + ")"
                                               : std::string();
    if (!root)
      throw InputError(SourceLocation{src.file, 1, 1},
                       "empty document" + where_from + "; expected a <scene version=\"3.0.0\">");
    if (std::string_view(root.name()) != "scene")
      throw InputError(src.at(root), "root element is <" + std::string(root.name()) + ">" +
                                         where_from + "; expected <scene version=\"3.0.0\">");
    Element e(*this, src, root, {"version"});
    if (!e.present("version"))
      e.fail("<scene> has no version attribute; expected <scene version=\"3.0.0\">");
    const std::string version = *e.get("version");
    std::string why;
    const std::optional<legacy::Dialect> dialect = legacy::dialect_of(version, &why);
    if (!dialect) e.fail("version", why);
    if (*dialect == legacy::Dialect::Mitsuba05) {
      keep_offsets(src, root);
      const legacy::Locations where{
          [&src](pugi::xml_node n) { return src.at(n); },
          [&src](pugi::xml_node n, pugi::xml_attribute a) { return src.at(n, a); },
          [&src](pugi::xml_node created, pugi::xml_node original) {
            // Also its attributes: memory freed by the upgrade may be reused.
            const ptrdiff_t offset = src.offset(original);
            src.kept_offsets[created.internal_object()] = offset;
            for (pugi::xml_attribute a : created.attributes()) src.kept_offsets[a.internal_object()] = offset;
          }};
      legacy::upgrade_tree(root, where);
    }
    return root;
  }

  void parse_children(const Source& src, pugi::xml_node xml, SceneNode& parent) {
    const bool in_object = parent.category != "scene";
    for (pugi::xml_node child : xml.children()) {
      if (child.type() == pugi::node_pcdata || child.type() == pugi::node_cdata) {
        std::string text(trim(child.value()));
        if (text.size() > 20) text = text.substr(0, 20) + "...";
        throw InputError(src.at(child), "unexpected text '" + clip(text) + "' inside <" +
                                            std::string(xml.name()) + ">; expected only elements");
      }
      if (child.type() != pugi::node_element) continue;  // comments, declarations
      const std::string tag = child.name();
      if (contains(kCategories, tag)) {
        parse_object(src, child, parent);
      } else if (tag == "ref") {
        parse_ref(src, child, parent);
      } else if (tag == "default") {
        parse_default(src, child);
      } else if (tag == "include") {
        parse_include(src, child, parent);
      } else if (tag == "path") {
        // As in Mitsuba, only at the top of a file.
        if (xml.parent().type() != pugi::node_document)
          throw InputError(src.at(child), "<path> inside <" + std::string(xml.name()) +
                                              ">; a <path> goes directly inside <scene>");
        parse_path(src, child);
      } else if (contains(kValueTags, tag) || tag == "transform") {
        if (!in_object) {
          throw InputError(src.at(child), "<" + tag +
                                              "> directly inside <scene>; values belong inside "
                                              "an object (" + join(kCategories) + ")");
        }
        if (tag == "transform")
          parse_transform(src, child, parent);
        else
          parse_value(src, child, parent);
      } else if (tag == "spectrum" || tag == "blackbody") {
        if (!in_object)
          throw InputError(src.at(child), "<" + tag +
                                              "> directly inside <scene>; values belong inside "
                                              "an object (" + join(kCategories) + ")");
        parse_spectrum(src, child, parent);
      } else {
        std::string allowed = join(kCategories) + ", default, include";
        if (!in_object) allowed += ", path";
        if (in_object) allowed += ", ref, " + join(kValueTags) + ", transform, spectrum, blackbody";
        std::string hint;
        if (contains(kTransformOps, tag)) hint = " (transform operations go inside <transform>)";
        if (const std::string old = legacy::tag_hint(tag); !old.empty())
          hint = " (" + old + "; a Mitsuba 0.5 or 0.6 scene is upgraded when its version says so, "
                 "e.g. <scene version=\"0.5.0\">)";
        throw InputError(src.at(child), "unknown tag <" + clip(tag) + "> inside <" +
                                            std::string(xml.name()) + ">" + hint +
                                            "; expected one of: " + allowed);
      }
    }
  }

  void add_param(SceneNode& node, Param param) {
    for (const Param& p : node.params) {
      if (p.name == param.name) {
        throw InputError(param.where, "duplicate parameter '" + param.name + "' in " +
                                          node.describe() + "; first given at " + p.where.str());
      }
    }
    node.params.push_back(std::move(param));
  }

  void add_child(SceneNode& node, NodePtr child, const SourceLocation& where) {
    node.children.push_back(std::move(child));
    node.child_used.push_back(false);
    node.child_where.push_back(where);
  }

  // Adds `object` to `parent`: named (a parameter) or unnamed (a child).
  void attach(const Element& e, SceneNode& parent, NodePtr object) {
    if (!e.present("name")) {
      add_child(parent, std::move(object), e.where());
      return;
    }
    if (parent.category == "scene")
      e.fail("name", "a top-level <" + e.tag() +
                         "> cannot have a name; names are for objects nested in another object");
    Param p;
    p.name = e.require_nonempty("name");
    p.kind = ValueKind::Object;
    p.object = std::move(object);
    p.where = e.where();
    add_param(parent, std::move(p));
  }

  void parse_object(const Source& src, pugi::xml_node xml, SceneNode& parent) {
    const Element e(*this, src, xml, {"type", "id", "name"});
    auto node = std::make_shared<SceneNode>();
    node->category = e.tag();
    if (!e.present("type"))
      e.fail("<" + e.tag() + "> has no type attribute; expected <" + e.tag() +
             " type=\"plugin name\">");
    node->type = e.require_nonempty("type");
    node->where = e.where();
    if (depth_ >= kMaxObjectDepth)
      e.fail("<" + e.tag() + " type=\"" + node->type + "\"> is nested " + std::to_string(depth_ + 1) +
             " objects deep; expected at most " + std::to_string(kMaxObjectDepth) + " nested objects");
    if (e.present("id")) {
      node->id = e.require_nonempty("id");
      const auto it = ids_.find(node->id);
      if (it != ids_.end())
        e.fail("id", "duplicate id '" + node->id + "'; first defined at " + it->second.where.str() +
                         "; expected every id to be unique");
      ids_.emplace(node->id, IdEntry{nullptr, e.where()});
    }
    ++depth_;
    parse_children(src, xml, *node);
    --depth_;
    if (!node->id.empty()) {
      ids_[node->id].node = node;
      id_order_.push_back(node->id);
    }
    attach(e, parent, std::move(node));
  }

  void parse_ref(const Source& src, pugi::xml_node xml, SceneNode& parent) {
    const Element e(*this, src, xml, {"id", "name"});
    e.expect_empty();
    if (parent.category == "scene")
      e.fail("<ref> directly inside <scene>; a ref is used inside an object, e.g. "
             "<shape ...><ref id=\"...\"/></shape>");
    if (!e.present("id")) e.fail("<ref> has no id attribute; expected <ref id=\"...\"/>");
    const std::string id = e.require_nonempty("id");
    const auto it = ids_.find(id);
    if (it != ids_.end() && it->second.node) {
      attach(e, parent, it->second.node);
      return;
    }
    // Not read yet (defined further down, or an object still open around
    // this ref): a placeholder, replaced by resolve_refs() once the whole
    // scene is read.
    auto placeholder = std::make_shared<SceneNode>();
    placeholder->category = "ref";
    placeholder->id = id;
    placeholder->where = e.where();
    const bool named = e.present("name");
    const SourceLocation where = e.where("id");
    attach(e, parent, placeholder);
    const std::size_t slot = (named ? parent.params.size() : parent.children.size()) - 1;
    pending_.push_back(PendingRef{&parent, named, slot, std::move(placeholder), where});
  }

  // Replaces every placeholder of parse_ref() by the object its id names,
  // then refuses a reference cycle (which only a ref to an object not yet
  // read can close: an object read before the ref cannot contain it).
  void resolve_refs() {
    const auto slot_of = [](const PendingRef& ref) -> NodePtr& {
      return ref.named ? ref.parent->params[ref.slot].object : ref.parent->children[ref.slot];
    };
    std::size_t resolved = 0;
    try {
      for (; resolved < pending_.size(); ++resolved) {
        const PendingRef& ref = pending_[resolved];
        const std::string& id = ref.placeholder->id;
        const auto it = ids_.find(id);
        if (it == ids_.end())
          throw InputError(ref.where, "unknown id '" + clip(id) + "' in <ref>; expected one of the ids defined in the scene: " +
                                          (id_order_.empty() ? std::string("none") : join(id_order_)));
        LFSIM_CHECK(it->second.node);  // every object is closed once the scene is read
        NodePtr& slot = slot_of(ref);
        LFSIM_CHECK(slot == ref.placeholder);
        slot = it->second.node;
      }
      if (!pending_.empty()) check_no_cycle();
    } catch (...) {
      // The placeholders back in their slots: a resolved ref may close a
      // cycle of shared pointers, which would never be freed.
      for (std::size_t i = 0; i < resolved; ++i) slot_of(pending_[i]) = pending_[i].placeholder;
      throw;
    }
  }

  // Depth-first over children and object parameters, without recursion (a
  // chain of refs may be as long as the scene). A node met again while it is
  // still on the path closes a cycle.
  void check_no_cycle() const {
    struct Frame {
      const SceneNode* node;
      std::size_t next = 0;  // edges [0, children) then params
    };
    enum class Mark { OnPath, Done };
    std::unordered_map<const SceneNode*, Mark> mark;
    std::vector<Frame> path{{root_, 0}};
    mark[root_] = Mark::OnPath;
    while (!path.empty()) {
      Frame& f = path.back();
      const SceneNode& n = *f.node;
      if (f.next >= n.children.size() + n.params.size()) {
        mark[f.node] = Mark::Done;
        path.pop_back();
        continue;
      }
      const std::size_t k = f.next++;
      const bool is_child = k < n.children.size();
      const SceneNode* next = is_child ? n.children[k].get() : n.params[k - n.children.size()].object.get();
      if (!next) continue;
      const auto m = mark.find(next);
      if (m == mark.end()) {
        mark[next] = Mark::OnPath;
        path.push_back({next, 0});
        continue;
      }
      if (m->second == Mark::Done) continue;
      // The cycle: from `next` on the path down to `n`, and back to `next`.
      std::string cycle;
      bool in = false;
      for (const Frame& g : path) {
        in = in || g.node == next;
        if (in) cycle += cycle_label(*g.node) + " -> ";
      }
      cycle += cycle_label(*next);
      const SourceLocation where = is_child ? n.child_where[k] : n.params[k - n.children.size()].where;
      throw InputError(where, "reference cycle: " + cycle +
                                  "; expected objects that do not contain themselves through <ref>");
    }
  }

  static std::string cycle_label(const SceneNode& n) {
    return n.id.empty() ? n.describe() : "'" + clip(n.id) + "' (" + n.where.str() + ")";
  }

  void parse_default(const Source& src, pugi::xml_node xml) {
    const Element e(*this, src, xml, {"name", "value"});
    e.expect_empty();
    const std::string name = e.require_nonempty("name");
    if (!is_identifier(name))
      e.fail("name", "default name '" + name +
                         "' cannot be used as $name; expected letters, digits and _ "
                         "(not starting with a digit)");
    const std::string value = e.require("value");
    const auto it = defaults_.find(name);
    if (it != defaults_.end()) {
      // As in Mitsuba the first declaration wins, so that an included file can
      // carry a fallback; twice in one file is a mistake.
      if (it->second.serial == src.serial)
        e.fail("name", "default '" + clip(name) + "' declared twice; first at " +
                           it->second.where.str());
      return;
    }
    defaults_.emplace(name, DefaultDecl{value, e.where(), src.serial});
    default_order_.push_back(name);
  }

  void parse_include(const Source& src, pugi::xml_node xml, SceneNode& parent) {
    const Element e(*this, src, xml, {"filename"});
    e.expect_empty();
    const std::string filename = e.require_nonempty("filename");
    const std::optional<fs::path> found = find_file(src, filename);
    if (!found) e.fail("filename", "included file not found: " + searched(src, filename));
    const fs::path& path = *found;
    std::error_code ec;
    const fs::path canonical = fs::weakly_canonical(path, ec);
    if (std::find(include_stack_.begin(), include_stack_.end(), canonical) !=
        include_stack_.end()) {
      std::string chain;
      for (const fs::path& p : include_stack_) chain += p.filename().string() + " -> ";
      e.fail("filename", "include cycle: " + chain + canonical.filename().string() +
                             "; expected files that do not include themselves");
    }
    const std::string text = read_file(path, "included scene file", e.where("filename"));
    count_bytes(text.size(), e.where("filename"));
    const std::unique_ptr<Source> inc = parse_source(text, path.string(), path.parent_path());
    inc->serial = ++serial_;
    const pugi::xml_node root = scene_root(*inc, e.where());
    include_stack_.push_back(canonical);
    add_file(path);
    parse_children(*inc, root, parent);
    include_stack_.pop_back();
  }

  void parse_value(const Source& src, pugi::xml_node xml, SceneNode& parent) {
    const std::string tag = xml.name();
    const bool is_vec = tag == "point" || tag == "vector";
    const Element e = is_vec ? Element(*this, src, xml, {"name", "value", "x", "y", "z"})
                             : Element(*this, src, xml, {"name", "value"});
    e.expect_empty();
    Param p;
    p.name = e.require_nonempty("name");
    p.where = e.where();
    if (tag == "float") {
      p.kind = ValueKind::Float;
      p.f = e.number("value");
    } else if (tag == "integer") {
      p.kind = ValueKind::Integer;
      const std::string text = e.require("value");
      const std::string_view s = trim(text);
      const char* first = s.data() + (!s.empty() && s[0] == '+' ? 1 : 0);
      const auto [end, ec] = std::from_chars(first, s.data() + s.size(), p.i);
      if (s.empty() || ec == std::errc::invalid_argument || end != s.data() + s.size())
        e.fail("value", "attribute 'value' of " + e.label() + ": expected an integer, got '" +
                            text + "'");
      if (ec == std::errc::result_out_of_range)
        e.fail("value", "attribute 'value' of " + e.label() +
                            ": expected an integer within 64 bits, got '" + clip(text) + "'");
      p.f = static_cast<double>(p.i);
    } else if (tag == "boolean") {
      p.kind = ValueKind::Boolean;
      const std::string text = e.require("value");
      if (text != "true" && text != "false")
        e.fail("value", "attribute 'value' of " + e.label() +
                            ": expected true or false, got '" + clip(text) + "'");
      p.b = text == "true";
    } else if (tag == "string") {
      p.kind = ValueKind::String;
      p.s = e.require("value");
      if (p.name == "filename") {
        // A light-field emitter's light field may be a folder (a dataset).
        const bool folder = parent.category == "emitter" && parent.type == "lightfield";
        p.s = resolve_filename(src, e, p.s, folder);
      }
    } else if (tag == "rgb") {
      p.kind = ValueKind::Rgb;
      const std::vector<double> v =
          e.numbers("value", {1, 3}, "three numbers \"r, g, b\" or one gray value");
      p.v = v.size() == 1 ? Vec3::Constant(v[0]) : Vec3(v[0], v[1], v[2]);
    } else {
      p.kind = tag == "point" ? ValueKind::Point : ValueKind::Vector;
      p.v = e.vec3(0.0);
    }
    add_param(parent, std::move(p));
  }

  // ---- Spectra (spectrum.h) ------------------------------------------------
  // <spectrum name value="400:0.1, 500:0.5"/> (wavelength:value pairs, nm),
  // <spectrum name value="0.5"/> (constant), <spectrum name filename="x.spd"/>,
  // Mitsuba 3's <spectrum type="blackbody" name><float name="temperature"/>
  // </spectrum> and Mitsuba 0.5's <blackbody name temperature="5000[K]"
  // scale/>. Each becomes an rgb parameter in linear sRGB, converted as
  // Mitsuba 3's RGB variants do: inside an <emitter> as emission, elsewhere
  // as a reflectance (D65-relative, clamped to [0, 1]) except the unbounded
  // conductor parameters eta and k.
  void parse_spectrum(const Source& src, pugi::xml_node xml, SceneNode& parent) {
    const std::string tag = xml.name();
    const bool emission = parent.category == "emitter";
    if (tag == "blackbody" || xml.attribute("type")) {
      parse_blackbody(src, xml, parent);
      return;
    }
    Param p;
    p.kind = ValueKind::Rgb;
    const Element e(*this, src, xml, {"name", "value", "filename"});
    e.expect_empty();
    p.name = e.require_nonempty("name");
    p.where = e.where();
    const SpectrumUse use = emission ? SpectrumUse::Emission
                            : (p.name == "eta" || p.name == "k") ? SpectrumUse::Unbounded
                                                                 : SpectrumUse::Reflectance;
    if (e.present("value") == e.present("filename"))
      e.fail(e.label() + (e.present("value") ? " has both value and filename" : " has no value") +
             "; expected value=\"400:0.1, 500:0.5, ...\" (wavelength:value pairs in nm), "
             "value=\"0.5\" (a constant) or filename=\"file.spd\"");
    std::vector<double> wl, val;
    if (e.present("value")) {
      const std::string text = *e.get("value");
      const std::vector<std::string> tokens = split_list(text);
      if (tokens.size() == 1 && tokens[0].find(':') == std::string::npos) {
        const double c = spectrum_number(e, "value", tokens[0], "a number or wavelength:value pairs");
        if (c < 0) e.fail("value", "attribute 'value' of " + e.label() + ": expected a non-negative value, got '" + tokens[0] + "'");
        p.v = constant_spectrum_to_rgb(c, use);
        add_param(parent, std::move(p));
        return;
      }
      const std::string expected = "wavelength:value pairs in nm such as \"400:0.1, 500:0.5\"";
      for (const std::string& t : tokens) {
        const size_t colon = t.find(':');
        if (colon == std::string::npos || t.find(':', colon + 1) != std::string::npos)
          e.fail("value", "attribute 'value' of " + e.label() + ": expected " + expected + ", got '" + clip(t) + "' in '" + clip(text) + "'");
        double l = 0, v = 0;
        if (parse_double(t.substr(0, colon), &l) != NumberStatus::Ok || parse_double(t.substr(colon + 1), &v) != NumberStatus::Ok)
          e.fail("value", "attribute 'value' of " + e.label() + ": expected " + expected +
                              " (finite numbers), got '" + clip(t) + "' in '" + clip(text) + "'");
        check_sample(e.where("value"), e.label() + " attribute 'value'", wl, l, v, "'" + clip(t) + "'");
        wl.push_back(l);
        val.push_back(v);
      }
    } else {
      read_spd_file(src, e, wl, val);
    }
    if (wl.size() < 2)
      e.fail(e.present("value") ? "value" : "filename",
             e.label() + ": a spectrum needs at least two wavelength:value pairs, got " + std::to_string(wl.size()));
    p.v = spectrum_to_rgb(wl, val, use);
    add_param(parent, std::move(p));
  }

  // <blackbody name temperature scale/> (0.5) or <spectrum type="blackbody">
  // with a <float name="temperature"/> inside (3): an emission only.
  void parse_blackbody(const Source& src, pugi::xml_node xml, SceneNode& parent) {
    const std::string tag = xml.name();
    const bool emission = parent.category == "emitter";
    Param p;
    p.kind = ValueKind::Rgb;
    const Element e = tag == "blackbody" ? Element(*this, src, xml, {"name", "temperature", "scale"})
                                         : Element(*this, src, xml, {"name", "type"});
    p.name = e.require_nonempty("name");
    p.where = e.where();
    double kelvin = 0, scale = 1;
    if (tag == "blackbody") {
      e.expect_empty();
      std::string t = e.require("temperature");
      const std::string_view tt = trim(t);
      const std::string number(!tt.empty() && tt.back() == 'K' ? tt.substr(0, tt.size() - 1) : tt);
      if (parse_double(number, &kelvin) != NumberStatus::Ok)
        e.fail("temperature", "attribute 'temperature' of " + e.label() +
                                  ": expected a temperature in kelvin such as \"5000\" or \"5000K\", got '" + clip(t) + "'");
      if (e.present("scale")) scale = spectrum_number(e, "scale", *e.get("scale"), "a number");
    } else {
      const std::string type = e.require_nonempty("type");
      if (type != "blackbody")
        e.fail("type", "unsupported spectrum type '" + type + "' in " + e.label() +
                           "; expected type=\"blackbody\", or no type with value=\"...\" or filename=\"...\"");
      bool have = false;
      for (pugi::xml_node child : xml.children()) {
        if (child.type() == pugi::node_pcdata || child.type() == pugi::node_cdata)
          throw InputError(src.at(child), "unexpected text inside " + e.label() + "; expected <float name=\"temperature\" value=\"...\"/>");
        if (child.type() != pugi::node_element) continue;
        const Element c(*this, src, child, {"name", "value"});
        if (c.tag() != "float" || !c.present("name") || *c.get("name") != "temperature" || have)
          c.fail("unexpected " + c.label() + " inside " + e.label() +
                 "; a blackbody spectrum takes exactly one <float name=\"temperature\" value=\"kelvin\"/>");
        c.expect_empty();
        kelvin = spectrum_number(c, "value", c.require("value"), "a temperature in kelvin");
        have = true;
      }
      if (!have) e.fail(e.label() + " has no temperature; expected <float name=\"temperature\" value=\"kelvin\"/> inside it");
    }
    if (!(kelvin > 0) || kelvin > 1e6)
      e.fail(tag == "blackbody" ? "temperature" : "type",
             e.label() + ": the temperature must be above 0 and at most 1e6 K, got " + std::to_string(kelvin));
    if (scale < 0) e.fail("scale", "attribute 'scale' of " + e.label() + ": expected a non-negative number");
    if (!emission)
      e.fail(e.label() + " is a blackbody inside a " + parent.category +
             "; a blackbody is an emission spectrum, expected it inside an <emitter>");
    p.v = scale * blackbody_rgb(kelvin);
    add_param(parent, std::move(p));
  }

  // A spectrum file named by filename="...": Mitsuba's .spd, one
  // "wavelength value" pair a line; '#' starts a comment.
  void read_spd_file(const Source& src, const Element& e, std::vector<double>& wl, std::vector<double>& val) {
    const std::string name = *e.get("filename");
    if (trim(name).empty()) e.fail("filename", "empty filename in " + e.label() + "; expected the path of an existing .spd file");
    const std::optional<fs::path> found = find_file(src, name);
    if (!found) e.fail("filename", "spectrum file not found: " + searched(src, name));
    const fs::path path = fs::absolute(*found).lexically_normal();
    std::istringstream in(read_file(path, "spectrum file", e.where("filename")));
    add_file(path);
    std::string line;
    for (int n = 1; std::getline(in, line); ++n) {
      const std::string body(trim(line.substr(0, line.find('#'))));
      if (body.empty()) continue;
      const SourceLocation at{path.string(), n, 1};
      std::istringstream is(body);
      std::string a, b, extra;
      double l = 0, v = 0;
      if (!(is >> a >> b) || (is >> extra) || parse_double(a, &l) != NumberStatus::Ok ||
          parse_double(b, &v) != NumberStatus::Ok)
        throw InputError(at, "spectrum file line '" + clip(body) + "' (read for " + e.label() + " at " + e.where().str() +
                                 "): expected two finite numbers, \"wavelength_nm value\"");
      check_sample(at, "spectrum file (read for " + e.label() + ")", wl, l, v, "line '" + clip(body) + "'");
      wl.push_back(l);
      val.push_back(v);
    }
  }

  static double spectrum_number(const Element& e, const char* attr, const std::string& text, const std::string& what) {
    double v = 0;
    if (parse_double(text, &v) != NumberStatus::Ok)
      e.fail(attr, "attribute '" + std::string(attr) + "' of " + e.label() + ": expected " + what + " (finite), got '" + clip(text) + "'");
    return v;
  }

  // One wavelength:value sample: wavelengths positive and increasing,
  // values non-negative.
  static void check_sample(const SourceLocation& at, const std::string& what, const std::vector<double>& wl,
                           double l, double v, const std::string& item) {
    if (!(l > 0))
      throw InputError(at, what + ": wavelength " + item + " must be positive (nm)");
    if (!wl.empty() && !(l > wl.back()))
      throw InputError(at, what + ": wavelengths must increase; " + item + " follows wavelength " +
                               std::to_string(wl.back()) + "; expected wavelength:value pairs sorted by wavelength");
    if (v < 0)
      throw InputError(at, what + ": value " + item + " is negative; expected non-negative spectral values");
  }

  // ---- File names ----------------------------------------------------------
  // Mitsuba's file resolver: the folders of the <path> declarations read so
  // far, the latest first, then the folder of the file that names the file,
  // then (for a name in an included file) the main scene file's folder, where
  // Mitsuba looks: its own scenes name meshes relative to the main file from
  // fragments in subfolders.

  // `folders`: a folder is found as well as a file.
  std::optional<fs::path> find_file(const Source& src, const std::string& name, bool folders = false) const {
    std::error_code ec;
    const auto found = [&](const fs::path& p) { return fs::is_regular_file(p, ec) || (folders && fs::is_directory(p, ec)); };
    const fs::path given(name);
    if (given.is_absolute()) {
      const fs::path path = given.lexically_normal();
      return found(path) ? std::optional<fs::path>(path) : std::nullopt;
    }
    for (const SearchPath& sp : search_paths_) {
      const fs::path path = (sp.dir / given).lexically_normal();
      if (found(path)) return path;
    }
    const fs::path path = (src.dir / given).lexically_normal();
    if (found(path)) return path;
    if (main_dir_ != src.dir) {
      const fs::path in_main = (main_dir_ / given).lexically_normal();
      if (found(in_main)) return in_main;
    }
    return std::nullopt;
  }

  // Where find_file() looked, for messages.
  std::string searched(const Source& src, const std::string& name) const {
    if (fs::path(name).is_absolute()) return "'" + clip(name) + "'";
    const bool main_too = main_dir_ != src.dir;
    if (search_paths_.empty() && !main_too)
      return "'" + fs::absolute(src.dir / name).lexically_normal().string() + "' ('" + name +
             "' relative to '" + src.dir.string() + "')";
    std::string s = "'" + clip(name) + "' in any of the folders searched, in order: ";
    for (const SearchPath& sp : search_paths_)
      s += "'" + sp.dir.string() + "' (<path> at " + sp.where.str() + "), ";
    s += "'" + src.dir.string() + "' (the folder of this file)";
    if (main_too) s += ", '" + main_dir_.string() + "' (the folder of the main scene file)";
    return s;
  }

  // `folders` (a light-field emitter's filename): a folder is found too, and
  // an absolute name that does not exist is looked for relative to the
  // scene's folders as well: the 2016 study's scenes name their light field
  // "/Lightfield", a folder beside the scene in its own set-up.
  std::string resolve_filename(const Source& src, const Element& e, const std::string& value, bool folders = false) {
    if (value.empty()) e.fail("value", "empty filename; expected the path of an existing file");
    std::optional<fs::path> path = find_file(src, value, folders);
    const fs::path relative = fs::path(value).relative_path();
    if (!path && folders && fs::path(value).is_absolute() && !relative.empty()) path = find_file(src, relative.string(), true);
    if (!path)
      e.fail("value", std::string(folders ? "file or folder" : "file") + " not found: " + searched(src, value) +
                          (folders && fs::path(value).is_absolute() && !relative.empty() ? ", nor " + searched(src, relative.string()) : ""));
    const fs::path resolved = fs::absolute(*path).lexically_normal();
    add_file(resolved);
    return resolved.string();
  }

  void add_file(const fs::path& path) {
    const fs::path p = fs::absolute(path).lexically_normal();
    if (std::find(files_.begin(), files_.end(), p) == files_.end()) files_.push_back(p);
  }

  // <path value="folder"/>: a folder for find_file(), relative to the file
  // that declares it (or, as Mitsuba, found through the folders before it).
  void parse_path(const Source& src, pugi::xml_node xml) {
    const Element e(*this, src, xml, {"value"});
    e.expect_empty();
    const std::string value = e.require_nonempty("value");
    std::error_code ec;
    fs::path dir = fs::absolute(src.dir / value).lexically_normal();
    if (!fs::is_directory(dir, ec) && fs::path(value).is_relative()) {
      for (const SearchPath& sp : search_paths_) {
        const fs::path candidate = (sp.dir / value).lexically_normal();
        if (fs::is_directory(candidate, ec)) {
          dir = candidate;
          break;
        }
      }
    }
    if (!fs::is_directory(dir, ec))
      e.fail("value", "<path> folder not found: '" + dir.string() + "' ('" + clip(value) + "' relative to '" +
                          src.dir.string() + "'); expected an existing folder");
    search_paths_.insert(search_paths_.begin(), SearchPath{dir, e.where()});
  }

  void parse_transform(const Source& src, pugi::xml_node xml, SceneNode& parent) {
    const Element e(*this, src, xml, {"name"});
    Param p;
    p.name = e.require_nonempty("name");
    p.kind = ValueKind::Transform;
    p.where = e.where();
    // Mitsuba composes in document order, each operation applied after the
    // ones before it: M = op_n ... op_2 op_1.
    Mat4 m = Mat4::Identity();
    for (pugi::xml_node child : xml.children()) {
      if (child.type() == pugi::node_pcdata || child.type() == pugi::node_cdata)
        throw InputError(src.at(child), "unexpected text inside " + e.label() +
                                            "; expected only transform operations");
      if (child.type() != pugi::node_element) continue;
      m = transform_op(src, child, e) * m;
    }
    // The renderer (Embree) works in float: an entry beyond its range would
    // make the object vanish without a word (and one that overflowed to
    // infinity or NaN would pass for a singular matrix below).
    if (!(m.array().abs() <= kFloatMax).all()) {
      std::ostringstream os;
      os << e.label() << ": the composed transform has an entry of ";
      if (m.allFinite()) os << m.cwiseAbs().maxCoeff();
      else os << "infinite magnitude (the operations' product overflows)";
      os << ", beyond the renderer's float range; expected entries within +-3.4e38";
      e.fail(os.str());
    }
    // A singular to_world flattens its object (or a camera's rays) into a
    // plane, a line or a point: nothing a scene means, so refused.
    if (p.name == "to_world") {
      const Eigen::Vector3d sv = Eigen::JacobiSVD<Mat3>(m.topLeftCorner<3, 3>()).singularValues();
      const int rank = static_cast<int>((sv.array() > 1e-12 * sv[0]).count());
      if (rank < 3) {
        std::ostringstream os;
        os << e.label() << ": the 3x3 part of the composed transform has rank " << rank
           << " (singular values " << sv[0] << ", " << sv[1] << ", " << sv[2]
           << "); expected an invertible transform (a scale of 0 or a degenerate <matrix>?)";
        e.fail(os.str());
      }
    }
    p.m = m;
    add_param(parent, std::move(p));
  }

  Mat4 transform_op(const Source& src, pugi::xml_node xml, const Element& parent) {
    const std::string tag = xml.name();
    Mat4 op = Mat4::Identity();
    if (tag == "translate") {
      const Element e(*this, src, xml, {"x", "y", "z", "value"});
      e.expect_empty();
      op.block<3, 1>(0, 3) = e.vec3(0.0);
    } else if (tag == "rotate") {
      const Element e(*this, src, xml, {"x", "y", "z", "value", "angle"});
      e.expect_empty();
      const Vec3 axis = e.vec3(0.0);
      if (!e.present("angle")) e.fail("<rotate> has no angle; expected angle=\"degrees\"");
      const double angle_deg = e.number("angle");
      if (axis.norm() == 0.0)
        e.fail("<rotate> axis is zero; expected a nonzero axis, e.g. x=\"1\" or value=\"0, 0, 1\"");
      op.topLeftCorner<3, 3>() =
          Eigen::AngleAxisd(angle_deg * std::numbers::pi / 180.0, axis.normalized())
              .toRotationMatrix();
    } else if (tag == "scale") {
      const Element e(*this, src, xml, {"x", "y", "z", "value"});
      e.expect_empty();
      op.topLeftCorner<3, 3>() = e.vec3(1.0).asDiagonal();
    } else if (tag == "matrix") {
      const Element e(*this, src, xml, {"value"});
      e.expect_empty();
      const std::vector<double> v =
          e.numbers("value", {16, 9}, "16 numbers (4x4, row-major) or 9 (3x3)");
      const int n = v.size() == 16 ? 4 : 3;
      for (int r = 0; r < n; ++r)
        for (int c = 0; c < n; ++c) op(r, c) = v[static_cast<size_t>(r * n + c)];
      if (std::all_of(v.begin(), v.end(), [](double x) { return x == 0.0; }))
        e.fail("value", "attribute 'value' of <matrix> in " + parent.label() +
                            " is all zero; expected an affine transform, e.g. the identity \"1 0 0 0  0 1 0 0  0 0 1 0  0 0 0 1\"");
      if (n == 4 && op.row(3) != Eigen::RowVector4d(0, 0, 0, 1)) {
        std::ostringstream os;
        os << "attribute 'value' of <matrix> in " << parent.label() << ": the last row is " << op(3, 0) << " "
           << op(3, 1) << " " << op(3, 2) << " " << op(3, 3)
           << "; expected 0 0 0 1 (an affine transform; projective matrices are not supported)";
        e.fail("value", os.str());
      }
    } else if (tag == "lookat") {
      const Element e(*this, src, xml, {"origin", "target", "up"});
      e.expect_empty();
      const auto vec = [&](const char* attr) {
        if (!e.present(attr))
          e.fail("<lookat> has no " + std::string(attr) + " attribute; expected origin, target "
                 "and up, each \"x, y, z\"");
        const std::vector<double> v = e.numbers(attr, {3}, "three numbers \"x, y, z\"");
        return Vec3(v[0], v[1], v[2]);
      };
      const Vec3 origin = vec("origin");
      const Vec3 target = vec("target");
      const Vec3 up = vec("up");
      // The renderer works in float: a point beyond its range would vanish.
      for (const char* attr : {"origin", "target"})
        if (const Vec3 p = attr[0] == 'o' ? origin : target; p.cwiseAbs().maxCoeff() > kFloatMax)
          e.fail(attr, "<lookat> " + std::string(attr) + " beyond the renderer's float range; expected |x|, |y|, |z| < 3.4e38");
      const Vec3 dir = target - origin;
      if (dir.stableNorm() <= 1e-12 * std::max(1.0, origin.stableNorm()))
        e.fail("target", "<lookat> target equals origin; expected a target away from the origin");
      if (up.norm() == 0.0 || up.normalized().cross(dir.normalized()).norm() < 1e-9)
        e.fail("up", "<lookat> up is zero or parallel to the viewing direction; expected an up "
                     "vector not parallel to target - origin");
      op = look_at(origin, target, up);
    } else {
      std::string hint;
      if (const std::string old = legacy::tag_hint(tag); !old.empty())
        hint = " (" + old + "; a Mitsuba 0.5 or 0.6 scene is upgraded when its version says so, "
               "e.g. <scene version=\"0.5.0\">)";
      throw InputError(src.at(xml), "unknown transform operation <" + tag + "> in " +
                                        parent.label() + hint + "; expected one of: " +
                                        join(kTransformOps));
    }
    return op;
  }

  // As Mitsuba 3 (since 3.7; its ParserConfig::unused_parameters is an error
  // by default): a define that no $name of the scene uses changes nothing, so
  // it is a mistake (a misspelled name, or the wrong scene).
  void check_defines() const {
    for (const auto& [name, value] : options_.defines) {
      if (used_set_.count(name)) continue;
      std::vector<std::string> uses;
      for (const std::string& n : used_names_) uses.push_back("$" + n);
      throw InputError("-D " + clip(name) + "=" + clip(value) + ": the scene never uses $" + clip(name) +
                       "; expected a name the scene uses as $name (it uses: " +
                       (uses.empty() ? std::string("none") : join(uses)) + "; it declares defaults: " +
                       declared_list() + ")");
    }
  }

  const LoadOptions& options_;
  std::map<std::string, DefaultDecl> defaults_;
  mutable std::size_t substituted_bytes_ = 0;  // by substitute(), which Element calls through a const Parser
  std::uintmax_t scene_bytes_ = 0;
  std::vector<std::string> default_order_;
  // Every $name substituted (by substitute(), const like substituted_bytes_), in the order first met.
  mutable std::vector<std::string> used_names_;
  mutable std::unordered_set<std::string> used_set_;
  std::map<std::string, IdEntry> ids_;
  std::vector<PendingRef> pending_;  // refs to objects not read yet, in document order
  const SceneNode* root_ = nullptr;
  std::vector<std::string> id_order_;
  std::vector<fs::path> include_stack_;
  int depth_ = 0;  // objects open around the one being parsed
  struct SearchPath {
    fs::path dir;  // absolute
    SourceLocation where;
  };
  std::vector<SearchPath> search_paths_;  // the latest <path> first
  fs::path main_dir_;                     // the main scene file's folder
  std::vector<fs::path> files_;           // SceneNode::files of the scene
  int serial_ = 0;
};

// ---- Element ---------------------------------------------------------------

Element::Element(const Parser& parser, const Source& src, pugi::xml_node node,
                 std::initializer_list<std::string_view> allowed)
    : parser_(parser), src_(src), node_(node), tag_(node.name()) {
  std::vector<std::string_view> seen;
  for (pugi::xml_attribute a : node.attributes()) {
    const std::string_view name = a.name();
    if (std::find(allowed.begin(), allowed.end(), name) == allowed.end()) {
      throw InputError(src.at(node, a), "unknown attribute '" + clip(std::string(name)) + "' on <" +
                                            tag_ + ">; expected " +
                                            (allowed.size() ? "one of: " + join(allowed)
                                                            : std::string("no attributes")));
    }
    if (std::find(seen.begin(), seen.end(), name) != seen.end())
      throw InputError(src.at(node, a), "attribute '" + std::string(name) + "' given twice on <" +
                                            tag_ + ">");
    seen.push_back(name);
  }
  // Names are snake_case (an upgraded file has no camelCase left), so a
  // camelCase name is a Mitsuba 0.5 scene that does not say so.
  if (tag_ != "default")
    if (const pugi::xml_attribute name = node.attribute("name"))
      if (const std::string hint = legacy::name_hint(name.value()); !hint.empty())
        throw InputError(src.at(node, name),
                         "parameter name " + hint + "; a Mitsuba 3 scene spells names in "
                         "snake_case, and a Mitsuba 0.5 or 0.6 scene is upgraded when its version "
                         "says so, e.g. <scene version=\"0.5.0\">");
}

std::optional<std::string> Element::get(const char* attr) const {
  const pugi::xml_attribute a = node_.attribute(attr);
  if (!a) return std::nullopt;
  return parser_.substitute(a.value(), src_.at(node_, a), attr);
}

std::string Element::require(const char* attr) const {
  std::optional<std::string> v = get(attr);
  if (!v) fail(label() + " has no " + attr + " attribute; expected " + attr + "=\"...\"");
  return *v;
}

std::string Element::require_nonempty(const char* attr) const {
  const std::string v = require(attr);
  if (trim(v).empty()) fail(attr, "attribute '" + std::string(attr) + "' of <" + tag_ +
                                      "> is empty; expected a non-empty value");
  return v;
}

std::string Element::label() const {
  const pugi::xml_attribute name = node_.attribute("name");
  if (!name) return "<" + clip(tag_) + ">";
  return "<" + clip(tag_) + " name=\"" + clip(name.value()) + "\">";
}

void Element::expect_empty() const {
  for (pugi::xml_node child : node_.children()) {
    if (child.type() == pugi::node_element)
      throw InputError(src_.at(child), "<" + std::string(child.name()) + "> inside " + label() +
                                           "; expected " + label() + " to have no children");
    if (child.type() == pugi::node_pcdata || child.type() == pugi::node_cdata)
      throw InputError(src_.at(child), "unexpected text inside " + label() +
                                           "; values go in attributes");
  }
}

double Element::number_from(const char* attr, const std::string& text,
                            const std::string& what) const {
  double v = 0;
  switch (parse_double(text, &v)) {
    case NumberStatus::Ok: return v;
    case NumberStatus::NotANumber:
      fail(attr, "attribute '" + std::string(attr) + "' of " + label() + ": expected " + what +
                     ", got '" + clip(text) + "'");
    case NumberStatus::NotFinite:
      fail(attr, "attribute '" + std::string(attr) + "' of " + label() + ": expected a finite " +
                     what.substr(what.find(' ') + 1) + ", got '" + clip(text) + "'");
  }
  return v;
}

double Element::number(const char* attr) const {
  return number_from(attr, require(attr), "a number");
}

std::vector<double> Element::numbers(const char* attr, std::initializer_list<size_t> counts,
                                     const std::string& expected) const {
  const std::string text = require(attr);
  const std::vector<std::string> tokens = split_list(text);
  if (std::find(counts.begin(), counts.end(), tokens.size()) == counts.end())
    fail(attr, "attribute '" + std::string(attr) + "' of " + label() + ": expected " + expected +
                   ", got " + std::to_string(tokens.size()) + " value(s) in '" + clip(text) + "'");
  std::vector<double> out;
  for (const std::string& t : tokens) {
    double v = 0;
    switch (parse_double(t, &v)) {
      case NumberStatus::Ok: out.push_back(v); break;
      case NumberStatus::NotANumber:
        fail(attr, "attribute '" + std::string(attr) + "' of " + label() + ": expected " +
                       expected + ", got '" + clip(t) + "' in '" + clip(text) + "'");
      case NumberStatus::NotFinite:
        fail(attr, "attribute '" + std::string(attr) + "' of " + label() +
                       ": expected finite numbers, got '" + clip(t) + "' in '" + clip(text) + "'");
    }
  }
  return out;
}

Vec3 Element::vec3(double def) const {
  const bool any_xyz = present("x") || present("y") || present("z");
  if (present("value")) {
    if (any_xyz)
      fail(present("x") ? "x" : present("y") ? "y" : "z",
           label() + " has both value and x/y/z; expected one or the other");
    const std::vector<double> v =
        numbers("value", {1, 3}, "three numbers \"x, y, z\" or one for all three");
    return v.size() == 1 ? Vec3::Constant(v[0]) : Vec3(v[0], v[1], v[2]);
  }
  if (!any_xyz) fail(label() + " has no value; expected value=\"x, y, z\" or x, y, z attributes");
  Vec3 out = Vec3::Constant(def);
  const char* names[3] = {"x", "y", "z"};
  for (int k = 0; k < 3; ++k)
    if (present(names[k])) out[k] = number_from(names[k], *get(names[k]), "a number");
  return out;
}

}  // namespace

// ---- Public interface ------------------------------------------------------

NodePtr load_scene_file(const fs::path& path, const LoadOptions& options) {
  std::error_code ec;
  if (!fs::is_regular_file(path, ec))
    throw InputError("scene file not found: '" + path.string() + "'");
  const std::string text = read_file(path, "scene file", SourceLocation{});
  Parser parser(options);
  return parser.parse(parse_source(text, path.string(), path.parent_path()),
                      fs::weakly_canonical(path, ec));
}

NodePtr load_scene_string(const std::string& xml, const fs::path& base_dir,
                          const LoadOptions& options) {
  Parser parser(options);
  return parser.parse(parse_source(xml, "<string>", base_dir), fs::path());
}

std::filesystem::path builtin_scene_path(const std::string& name) {
  if (name.empty() || name.find('/') != std::string::npos) return {};
  const fs::path path = fs::path(LFSIM_SCENE_DIR) / (name + ".xml");
  std::error_code ec;
  return fs::is_regular_file(path, ec) ? path : fs::path();
}

std::vector<std::string> builtin_scene_names() {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(LFSIM_SCENE_DIR, ec)) {
    if (entry.is_regular_file(ec) && entry.path().extension() == ".xml")
      names.push_back(entry.path().stem().string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

std::filesystem::path resolve_scene_argument(const std::string& argument) {
  std::error_code ec;
  if (fs::is_regular_file(argument, ec)) return argument;
  if (fs::path p = builtin_scene_path(argument); !p.empty()) return p;
  const std::vector<std::string> names = builtin_scene_names();
  throw InputError("scene '" + argument + "' is neither a file nor a built-in scene (built-in: " +
                   (names.empty() ? std::string("none") : join(names)) + ")");
}

}  // namespace lfsim::scenes
