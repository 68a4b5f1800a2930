// Scene versions and the upgrade of Mitsuba 0.4-0.6 scenes (legacy.h).
//
// Mitsuba 3 upgrades a file older than 2.0.0 in memory, before it parses it:
// parameter names from camelCase to snake_case (except <default> names),
// <lookAt> to <lookat>, diffuse's diffuse_reflectance to reflectance, and a
// texture's uoffset/voffset/uscale/vscale to a to_uv transform. lfsim does the
// same and covers what Mitsuba 3 leaves out, so that the scenes of Mitsuba 0.5
// and 0.6 mean what they meant there:
//  - <srgb> (sRGB-encoded colours, "#rrggbb" or numbers) and hexadecimal <rgb>
//    values become linear <rgb>; <rgb intent="..."> loses the intent, which
//    changes nothing in an RGB renderer.
//  - to_uv applies 0.5's order, uv' = scale * uv + offset (Mitsuba 3's
//    upgrade scales after translating, which differs when both are given),
//    and 0.5's uvscale (both scales at once) is understood.
//  - A conductor or roughconductor that names no material, eta or k was copper
//    in 0.5 (Mitsuba 3's default is a perfect mirror): it gets material Cu.
//  - Plugin names of 0.5 that lfsim implements under another name.
//  - Parameters Mitsuba 3 dropped are removed where they change nothing and
//    refused where they would.
// Decisions read the file's literal text: a $name in a type or in a value the
// upgrade must interpret is left alone (and then fails where it is read).
#include "legacy.h"

#include <algorithm>
#include <array>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <vector>

#include "text.h"

namespace lfsim::scenes::legacy {
namespace {

using text::is_category;

bool has_dollar(std::string_view s) { return s.find('$') != std::string_view::npos; }

std::string lower(std::string_view s) {
  std::string out(s);
  for (char& c : out) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return out;
}

// A complete, finite number ("1", "-2.5", "+3e-4"), as the loader reads them.
std::optional<double> parse_number(std::string_view text) {
  double v = 0;
  if (text::parse_double(text, &v) != text::NumberStatus::Ok) return std::nullopt;
  return v;
}

// Mitsuba 0.5 splits colour values at commas and blanks alike.
std::vector<std::string> tokens(std::string_view text) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : text) {
    if (c == ',' || std::isspace(static_cast<unsigned char>(c))) {
      if (!cur.empty()) out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  if (!cur.empty()) out.push_back(cur);
  return out;
}

std::string number_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

std::string label(pugi::xml_node node) {
  const pugi::xml_attribute name = node.attribute("name");
  return name ? "<" + std::string(node.name()) + " name=\"" + name.value() + "\">"
              : "<" + std::string(node.name()) + ">";
}

class Upgrade {
 public:
  explicit Upgrade(const Locations& where) : where_(where) {}

  void run(pugi::xml_node root) {
    std::vector<pugi::xml_node> elements;
    collect(root, elements);
    for (pugi::xml_node e : elements) rename_parameter(e);
    for (pugi::xml_node e : elements) upgrade_tag(e);
    for (pugi::xml_node e : elements)
      if (is_category(e.name())) upgrade_object(e);
  }

 private:
  // Every element below `root` in document order, without recursion (a file
  // may nest elements arbitrarily deep before the loader limits it).
  static void collect(pugi::xml_node root, std::vector<pugi::xml_node>& out) {
    pugi::xml_node n = root.first_child();
    while (n && n != root) {
      if (n.type() == pugi::node_element) out.push_back(n);
      if (n.first_child()) {
        n = n.first_child();
        continue;
      }
      while (n != root && !n.next_sibling()) n = n.parent();
      if (n != root) n = n.next_sibling();
    }
  }

  [[noreturn]] void fail(pugi::xml_node node, const char* attr, const std::string& message) const {
    const pugi::xml_attribute a = attr ? node.attribute(attr) : pugi::xml_attribute();
    throw InputError(a ? where_.attribute(node, a) : where_.node(node), message);
  }

  // ---- Names and tags ------------------------------------------------------

  static void rename_parameter(pugi::xml_node e) {
    if (std::string_view(e.name()) == "default") return;  // $names keep their spelling
    pugi::xml_attribute name = e.attribute("name");
    if (!name || has_dollar(name.value())) return;
    const std::string snake = snake_case(name.value());
    if (snake != name.value()) name.set_value(snake.c_str());
  }

  void upgrade_tag(pugi::xml_node e) {
    const std::string_view tag = e.name();
    if (tag == "lookAt") {
      e.set_name("lookat");
    } else if (tag == "srgb") {
      for (pugi::xml_attribute a : e.attributes()) {
        const std::string_view n = a.name();
        if (n != "name" && n != "value")
          throw InputError(where_.attribute(e, a), "unknown attribute '" + std::string(n) +
                                                       "' on <srgb>; expected name and value");
      }
      convert_color(e, true);
      e.set_name("rgb");
    } else if (tag == "rgb") {
      if (pugi::xml_attribute intent = e.attribute("intent")) {
        const std::string v = lower(intent.value());
        if (v != "reflectance" && v != "illuminant")
          fail(e, "intent", "attribute 'intent' of " + label(e) + ": expected reflectance or illuminant, got '" +
                                intent.value() + "'");
        e.remove_attribute(intent);  // an RGB renderer reads both intents alike
      }
      const pugi::xml_attribute value = e.attribute("value");
      if (value && !has_dollar(value.value()) && std::string_view(value.value()).find('#') != std::string_view::npos)
        convert_color(e, false);
    }
  }

  // Mitsuba 0.5's colours: "#rrggbb" (bytes / 255), one number (gray) or
  // three. <srgb> decodes them with the sRGB transfer function.
  void convert_color(pugi::xml_node e, bool srgb) {
    pugi::xml_attribute value = e.attribute("value");
    if (!value) return;  // the loader reports the missing value
    const std::string text = value.value();
    const std::string what = "attribute 'value' of " + label(e);
    if (has_dollar(text))
      fail(e, "value", what + ": a $name cannot be used in an <srgb> value (the upgrade converts it "
                              "before defaults are substituted); expected the numbers themselves or a linear <rgb>");
    const std::string expected = "expected \"#rrggbb\" (six hexadecimal digits), one number or three";
    const std::vector<std::string> t = tokens(text);
    std::array<double, 3> c{};
    if (t.size() == 1 && !t[0].empty() && t[0][0] == '#') {
      if (t[0].size() != 7 || !std::all_of(t[0].begin() + 1, t[0].end(),
                                           [](char ch) { return std::isxdigit(static_cast<unsigned char>(ch)); }))
        fail(e, "value", what + ": " + expected + ", got '" + text + "'");
      for (int k = 0; k < 3; ++k)
        c[static_cast<size_t>(k)] = std::stoi(t[0].substr(static_cast<size_t>(1 + 2 * k), 2), nullptr, 16) / 255.0;
    } else if (t.size() == 1 || t.size() == 3) {
      for (size_t k = 0; k < t.size(); ++k) {
        const std::optional<double> v = parse_number(t[k]);
        if (!v) fail(e, "value", what + ": " + expected + " (finite), got '" + t[k] + "' in '" + text + "'");
        c[k] = *v;
      }
      if (t.size() == 1) c[1] = c[2] = c[0];
    } else {
      fail(e, "value", what + ": " + expected + ", got " + std::to_string(t.size()) + " values in '" + text + "'");
    }
    if (srgb)
      for (double& x : c) x = srgb_to_linear(x);
    value.set_value((number_text(c[0]) + ", " + number_text(c[1]) + ", " + number_text(c[2])).c_str());
  }

  // ---- Objects -------------------------------------------------------------

  // The parameter child of `obj` called `name` (a value, transform, named
  // object or ref).
  static pugi::xml_node param(pugi::xml_node obj, std::string_view name) {
    for (pugi::xml_node c : obj.children())
      if (c.type() == pugi::node_element && std::string_view(c.name()) != "default" &&
          name == c.attribute("name").value())
        return c;
    return {};
  }

  // Removes a parameter that changes nothing. A named object under such a
  // name stays (its plugin then reports it as unread).
  static void drop(pugi::xml_node obj, pugi::xml_node p) {
    if (!is_category(p.name())) obj.remove_child(p);
  }

  static std::optional<double> literal(pugi::xml_node value) {
    const char* text = value.attribute("value").value();
    if (has_dollar(text)) return std::nullopt;
    return parse_number(text);
  }

  pugi::xml_node add_value(pugi::xml_node obj, const char* tag, const char* name, const std::string& value,
                           pugi::xml_node original) {
    pugi::xml_node v = obj.append_child(tag);
    v.append_attribute("name") = name;
    v.append_attribute("value") = value.c_str();
    where_.same_place(v, original);
    return v;
  }

  void upgrade_object(pugi::xml_node obj) {
    const std::string category = obj.name();
    pugi::xml_attribute type_attr = obj.attribute("type");
    if (!type_attr) return;  // the loader reports it
    // Rules for one plugin need its literal name; the others apply to any.
    std::string type = has_dollar(type_attr.value()) ? "" : type_attr.value();
    const auto retype = [&](const char* to) {
      type_attr.set_value(to);
      type = to;
    };

    if (category == "bsdf") {
      if (type == "diffuse")
        if (pugi::xml_node p = param(obj, "diffuse_reflectance")) p.attribute("name").set_value("reflectance");
      if ((type == "conductor" || type == "roughconductor") && !param(obj, "material") && !param(obj, "eta") &&
          !param(obj, "k"))
        add_value(obj, "string", "material", "Cu", obj);  // 0.5's default: copper
    } else if (category == "integrator") {
      if (type == "volpath" || type == "volpath_simple") retype("path");  // lfsim has no media
      if (pugi::xml_node p = param(obj, "strict_normals")) {
        const std::string v = p.attribute("value").value();
        if (v == "false")
          drop(obj, p);
        else if (!has_dollar(v))
          fail(p, "value", "integrator parameter strict_normals (Mitsuba 0.5's strictNormals) = " + v +
                               " has no counterpart in Mitsuba 3 or lfsim; expected it absent or false");
      }
      if (type == "direct")
        if (pugi::xml_node p = param(obj, "shading_samples")) {
          // 0.5: the default of both emitter_samples and bsdf_samples.
          for (const char* name : {"emitter_samples", "bsdf_samples"})
            if (!param(obj, name)) add_value(obj, p.name(), name, p.attribute("value").value(), p);
          drop(obj, p);
        }
    } else if (category == "film") {
      if (type == "tiledhdrfilm") retype("hdrfilm");  // tiled storage only
      if (type == "ldrfilm")
        fail(obj, "type", "film 'ldrfilm' (Mitsuba 0.5's tone-mapped 8-bit film) is not supported; expected "
                          "hdrfilm (lfsim writes PNG or EXR as the output file name says)");
      if (type == "hdrfilm") {
        for (const char* name : {"banner", "high_quality_edges", "attach_log"})
          if (pugi::xml_node p = param(obj, name)) drop(obj, p);  // no effect on the pixels lfsim writes
        // 0.5 spells the format values in camelCase too (luminanceAlpha).
        if (pugi::xml_node p = param(obj, "pixel_format"))
          if (!has_dollar(p.attribute("value").value()))
            p.attribute("value").set_value(snake_case(p.attribute("value").value()).c_str());
      }
    } else if (category == "sampler") {
      if (type == "halton" || type == "hammersley" || type == "sobol") retype("ldsampler");
      if (type == "ldsampler")
        if (pugi::xml_node p = param(obj, "dimension")) drop(obj, p);  // lfsim pads every dimension pair
    } else if (category == "emitter") {
      if (pugi::xml_node p = param(obj, "sampling_weight")) {
        const std::optional<double> w = literal(p);
        if (w && *w == 1.0)
          drop(obj, p);
        else if (!has_dollar(p.attribute("value").value()))
          fail(p, "value", "emitter parameter sampling_weight (Mitsuba 0.5's samplingWeight) has no "
                           "counterpart in Mitsuba 3 or lfsim; expected it absent or 1");
      }
      if (type == "envmap")
        if (pugi::xml_node p = param(obj, "cache")) drop(obj, p);  // a MIP-map cache file
    } else if (category == "sensor") {
      if (type == "perspective")
        if (pugi::xml_node p = param(obj, "focus_distance")) drop(obj, p);  // a pinhole has no focus
    } else if (category == "texture") {
      upgrade_uv(obj);
      if (type == "bitmap") {
        upgrade_wrap_modes(obj);
        if (pugi::xml_node p = param(obj, "cache")) drop(obj, p);
      }
    }
  }

  // uoffset, voffset, uscale, vscale, uvscale -> <transform name="to_uv">.
  // Mitsuba 0.5 evaluates a texture at (uscale u + uoffset, vscale v + voffset),
  // uvscale being the default of both scales: scale first, then translate.
  void upgrade_uv(pugi::xml_node tex) {
    pugi::xml_node nodes[5];
    const char* names[5] = {"uoffset", "voffset", "uscale", "vscale", "uvscale"};
    pugi::xml_node first;
    for (int k = 0; k < 5; ++k) {
      nodes[k] = param(tex, names[k]);
      if (!nodes[k]) continue;
      const std::string_view tag = nodes[k].name();
      if (tag != "float" && tag != "integer")
        fail(nodes[k], nullptr, label(nodes[k]) + " in a texture: expected a <float> (Mitsuba 0.5's texture coordinate "
                                                  "offset or scale)");
      const char* text = nodes[k].attribute("value").value();
      if (!has_dollar(text) && !parse_number(text))
        fail(nodes[k], "value", "attribute 'value' of " + label(nodes[k]) + ": expected a finite number, got '" +
                                    std::string(text) + "'");
      if (!first) first = nodes[k];
    }
    if (!first) return;
    if (pugi::xml_node t = param(tex, "to_uv"))
      fail(first, nullptr, label(first) + " and a to_uv transform (" + where_.node(t).str() +
                               ") in one texture; expected one of the two");
    const auto raw = [&](int k, const char* def) {
      return nodes[k] ? std::string(nodes[k].attribute("value").value()) : std::string(def);
    };
    const std::string uvscale = raw(4, "1");
    pugi::xml_node transform = tex.append_child("transform");
    transform.append_attribute("name") = "to_uv";
    where_.same_place(transform, first);
    if (nodes[2] || nodes[3] || nodes[4]) {
      pugi::xml_node s = transform.append_child("scale");
      s.append_attribute("x") = (nodes[2] ? raw(2, "1") : uvscale).c_str();
      s.append_attribute("y") = (nodes[3] ? raw(3, "1") : uvscale).c_str();
      where_.same_place(s, nodes[2] ? nodes[2] : nodes[3] ? nodes[3] : nodes[4]);
    }
    if (nodes[0] || nodes[1]) {
      pugi::xml_node t = transform.append_child("translate");
      t.append_attribute("x") = raw(0, "0").c_str();
      t.append_attribute("y") = raw(1, "0").c_str();
      where_.same_place(t, nodes[0] ? nodes[0] : nodes[1]);
    }
    for (pugi::xml_node n : nodes)
      if (n) drop(tex, n);
  }

  // 0.5's bitmap: wrap_mode_u defaults to wrap_mode, wrap_mode_v to
  // wrap_mode_u. Mitsuba 3 and lfsim have one mode for both.
  void upgrade_wrap_modes(pugi::xml_node tex) {
    pugi::xml_node both = param(tex, "wrap_mode"), u = param(tex, "wrap_mode_u"), v = param(tex, "wrap_mode_v");
    if (!u && !v) return;
    const auto text = [](pugi::xml_node n) { return std::string(n.attribute("value").value()); };
    const std::string mode_u = u ? text(u) : both ? text(both) : "repeat";
    const std::string mode_v = v ? text(v) : mode_u;
    if (mode_u != mode_v)
      fail(v ? v : u, "value", "wrap modes '" + mode_u + "' in u and '" + mode_v + "' in v (Mitsuba 0.5's "
                               "wrapModeU and wrapModeV) are not supported; expected one wrap_mode for both");
    if (both)
      both.attribute("value").set_value(mode_u.c_str());
    else
      add_value(tex, "string", "wrap_mode", mode_u, u ? u : v);
    if (u) drop(tex, u);
    if (v) drop(tex, v);
  }

  const Locations& where_;
};

// Three non-negative integers "a.b.c".
std::optional<std::array<int, 3>> parse_version(std::string_view text) {
  std::array<int, 3> out{};
  for (int k = 0; k < 3; ++k) {
    const size_t dot = k < 2 ? text.find('.') : text.size();
    if (dot == std::string_view::npos) return std::nullopt;
    const std::string_view part = text.substr(0, dot);
    if (part.empty() || part.size() > 6 ||
        !std::all_of(part.begin(), part.end(), [](char c) { return c >= '0' && c <= '9'; }))
      return std::nullopt;
    std::from_chars(part.data(), part.data() + part.size(), out[static_cast<size_t>(k)]);
    text.remove_prefix(k < 2 ? dot + 1 : dot);
  }
  return out;
}

}  // namespace

std::optional<Dialect> dialect_of(std::string_view version, std::string* why) {
  const std::string head = "unsupported scene version '" + std::string(version) + "'";
  const std::string accepted =
      "expected \"3.x.y\" (Mitsuba 3), \"2.x.y\" (Mitsuba 2, read as 3) or \"0.4.0\" to \"0.6.x\" (Mitsuba 0.4-0.6, "
      "upgraded when read)";
  const std::optional<std::array<int, 3>> v = parse_version(version);
  if (!v) {
    *why = head + ": a version is three numbers such as \"3.0.0\"; " + accepted;
    return std::nullopt;
  }
  const auto [major, minor, patch] = *v;
  (void)patch;
  if (major == 3 || major == 2) return Dialect::Mitsuba3;
  if (major == 0 && minor >= 4 && minor <= 6) return Dialect::Mitsuba05;
  if (major == 0 && minor < 4)
    *why = head + ": files older than Mitsuba 0.4.0 use another format (<camera>, <luminaire>); upgrade them "
                  "with Mitsuba 0.5 or 0.6 first; " + accepted;
  else if (major > 3)
    *why = head + ": newer than the Mitsuba 3 format lfsim reads; " + accepted;
  else
    *why = head + ": no Mitsuba release has this version; " + accepted;
  return std::nullopt;
}

void upgrade_tree(pugi::xml_node root, const Locations& where) { Upgrade(where).run(root); }

std::string snake_case(std::string_view name) {
  const auto is_lower = [](char c) { return c >= 'a' && c <= 'z'; };
  const auto is_upper = [](char c) { return c >= 'A' && c <= 'Z'; };
  std::string out;
  for (size_t i = 0; i < name.size(); ++i) {
    out += name[i];
    if (is_lower(name[i]) && i + 1 < name.size() && is_upper(name[i + 1])) {
      out += '_';
      while (i + 1 < name.size() && is_upper(name[i + 1])) out += static_cast<char>(name[++i] - 'A' + 'a');
    }
  }
  return out;
}

std::string name_hint(std::string_view name) {
  if (has_dollar(name)) return {};
  const std::string snake = snake_case(name);
  if (snake == name) return {};
  return "'" + std::string(name) + "' is the Mitsuba 0.5 spelling of '" + snake + "'";
}

std::string tag_hint(std::string_view tag) {
  if (tag == "lookAt") return "<lookAt> is the Mitsuba 0.5 spelling of <lookat>";
  if (tag == "srgb")
    return "<srgb> is Mitsuba 0.5's sRGB-encoded colour; Mitsuba 3 takes linear <rgb> values";
  return {};
}

double srgb_to_linear(double encoded) {
  return encoded <= 0.04045 ? encoded / 12.92 : std::pow((encoded + 0.055) / 1.055, 2.4);
}

}  // namespace lfsim::scenes::legacy
