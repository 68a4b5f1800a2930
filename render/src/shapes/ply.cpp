// ply: a Stanford PLY triangle/polygon mesh (ASCII, binary little or big endian).
static const char* kDoc = R"(ply  (shape)
  filename         string     .ply file                                                required
  to_world         transform  placement                                                default identity
  face_normals     boolean    flat shading: ignore the file's vertex normals           default false
  flip_normals     boolean    swap front and back (geometric and shading normals)      default false
  flip_tex_coords  boolean    v -> 1 - v                                               default false
  (nested)         bsdf, emitter (area)
Reads element vertex (x y z; optional nx ny nz; optional u v, texture_u texture_v or s t)
and element face (list vertex_indices or vertex_index; polygons are fan-triangulated).
Types char/int8 uchar/uint8 short/int16 ushort/uint16 int/int32 uint/uint32 float/float32
double/float64; other properties and elements are read past. Without normals in the file
(or with a zero normal) and without face_normals, smooth normals are computed as Mitsuba 3
does (angle-weighted).
Example: <shape type="ply"><string name="filename" value="bunny.ply"/></shape>)";

#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>
#include <string>
#include <vector>

#include "common.h"
#include "lfsim/render/internal/mesh_readers.h"

#include "lfsim/core/error.h"

namespace lfsim::render {
namespace {

enum class PlyType { I8, U8, I16, U16, I32, U32, F32, F64 };

bool parse_type(const std::string& s, PlyType* t) {
  static const std::pair<const char*, PlyType> kNames[] = {
      {"char", PlyType::I8},    {"int8", PlyType::I8},     {"uchar", PlyType::U8},   {"uint8", PlyType::U8},
      {"short", PlyType::I16},  {"int16", PlyType::I16},   {"ushort", PlyType::U16}, {"uint16", PlyType::U16},
      {"int", PlyType::I32},    {"int32", PlyType::I32},   {"uint", PlyType::U32},   {"uint32", PlyType::U32},
      {"float", PlyType::F32},  {"float32", PlyType::F32}, {"double", PlyType::F64}, {"float64", PlyType::F64}};
  for (const auto& [name, type] : kNames)
    if (s == name) {
      *t = type;
      return true;
    }
  return false;
}

std::size_t size_of(PlyType t) {
  switch (t) {
    case PlyType::I8: case PlyType::U8: return 1;
    case PlyType::I16: case PlyType::U16: return 2;
    case PlyType::I32: case PlyType::U32: case PlyType::F32: return 4;
    case PlyType::F64: return 8;
  }
  return 1;
}

bool is_integer(PlyType t) { return t != PlyType::F32 && t != PlyType::F64; }

std::string number(double x);  // %.17g

// The range of an integer type (what a binary value of it can hold).
std::pair<double, double> integer_range(PlyType t) {
  switch (t) {
    case PlyType::I8: return {-128, 127};
    case PlyType::U8: return {0, 255};
    case PlyType::I16: return {-32768, 32767};
    case PlyType::U16: return {0, 65535};
    case PlyType::I32: return {-2147483648.0, 2147483647.0};
    default: return {0, 4294967295.0};
  }
}

struct PlyProperty {
  std::string name;
  PlyType type = PlyType::F32;  // the item type for lists
  bool list = false;
  PlyType count_type = PlyType::U8;
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  int line = 0;  // header line that declares it
  std::vector<PlyProperty> props;
  int find(const std::string& n) const {
    for (std::size_t i = 0; i < props.size(); ++i)
      if (props[i].name == n) return static_cast<int>(i);
    return -1;
  }
};

enum class PlyFormat { Ascii, BinaryLittle, BinaryBig };

// Reads the body of a PLY file one value at a time, in either encoding, and
// knows where it is (line for ASCII, byte offset for binary) for errors.
class PlyBody {
 public:
  PlyBody(const std::string& path, const std::string& data, std::size_t start, int first_line, PlyFormat fmt)
      : path_(path), data_(data), pos_(start), line_(first_line), fmt_(fmt) {}

  std::size_t remaining() const { return data_.size() - pos_; }
  std::size_t pos() const { return pos_; }
  int line() const { return line_; }
  bool ascii() const { return fmt_ == PlyFormat::Ascii; }

  // Where the current value is: the ASCII line, or the element's header line
  // and the byte offset for binary data.
  [[noreturn]] void fail(const PlyElement& el, const std::string& what) const {
    if (ascii()) throw InputError(SourceLocation{path_, line_, 0}, what);
    throw InputError(SourceLocation{path_, el.line, 0},
                     what + " (binary data of element '" + el.name + "', byte " + std::to_string(pos_) + ")");
  }

  // One value of type t. `what` names it for errors ("vertex 3, property x").
  double value(PlyType t, const PlyElement& el, const std::string& what) {
    return ascii() ? ascii_value(t, el, what) : binary_value(t, el, what);
  }

  // True when only white space is left (ASCII).
  bool at_end_ascii() {
    skip_space();
    return pos_ >= data_.size();
  }

 private:
  void skip_space() {
    while (pos_ < data_.size()) {
      const char c = data_[pos_];
      if (c == '\n') ++line_;
      else if (c != ' ' && c != '\t' && c != '\r' && c != '\f' && c != '\v') break;
      ++pos_;
    }
  }

  double ascii_value(PlyType t, const PlyElement& el, const std::string& what) {
    skip_space();
    if (pos_ >= data_.size())
      fail(el, "the file ends before " + what + "; the header declares " + std::to_string(el.count) +
                   " entries of element '" + el.name + "'");
    const std::size_t b = pos_;
    while (pos_ < data_.size() && !std::isspace(static_cast<unsigned char>(data_[pos_]))) ++pos_;
    const char* first = data_.data() + b;
    const char* last = data_.data() + pos_;
    double x = 0;
    auto [ptr, ec] = std::from_chars(first, last, x);
    if (ec != std::errc() || ptr != last || !std::isfinite(x))
      fail(el, "malformed number '" + std::string(first, last) + "' for " + what);
    if (is_integer(t) && x != std::floor(x))
      fail(el, "'" + std::string(first, last) + "' for " + what + " is not an integer, as its type requires");
    if (is_integer(t) && (x < integer_range(t).first || x > integer_range(t).second))
      fail(el, "'" + std::string(first, last) + "' for " + what + " is outside the range of its type (" +
                   number(integer_range(t).first) + " to " + number(integer_range(t).second) + ")");
    return x;
  }

  double binary_value(PlyType t, const PlyElement& el, const std::string& what) {
    const std::size_t n = size_of(t);
    if (remaining() < n)
      fail(el, "the binary data ends inside " + what + "; the header declares " + std::to_string(el.count) +
                   " entries of element '" + el.name + "'");
    unsigned char b[8];
    std::memcpy(b, data_.data() + pos_, n);
    pos_ += n;
    const bool host_little = [] {
      const std::uint16_t one = 1;
      unsigned char c;
      std::memcpy(&c, &one, 1);
      return c == 1;
    }();
    if ((fmt_ == PlyFormat::BinaryLittle) != host_little)
      for (std::size_t i = 0; i < n / 2; ++i) std::swap(b[i], b[n - 1 - i]);
    switch (t) {
      case PlyType::I8: { std::int8_t v; std::memcpy(&v, b, 1); return v; }
      case PlyType::U8: return b[0];
      case PlyType::I16: { std::int16_t v; std::memcpy(&v, b, 2); return v; }
      case PlyType::U16: { std::uint16_t v; std::memcpy(&v, b, 2); return v; }
      case PlyType::I32: { std::int32_t v; std::memcpy(&v, b, 4); return v; }
      case PlyType::U32: { std::uint32_t v; std::memcpy(&v, b, 4); return v; }
      case PlyType::F32: { float v; std::memcpy(&v, b, 4); return v; }
      case PlyType::F64: { double v; std::memcpy(&v, b, 8); return v; }
    }
    return 0;
  }

  const std::string& path_;
  const std::string& data_;
  std::size_t pos_;
  int line_;
  PlyFormat fmt_;
};

std::string number(double x) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}

std::vector<std::string> split(const std::string& line) {
  std::istringstream ss(line);
  std::vector<std::string> out;
  std::string tok;
  while (ss >> tok) out.push_back(tok);
  return out;
}

[[noreturn]] void fail_at(const std::string& path, int line, const std::string& what) {
  throw InputError(SourceLocation{path, line, 0}, what);
}

std::string read_file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(SourceLocation{path, 0, 0}, "cannot open PLY file");
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// ---- Header: text lines up to end_header.

struct PlyHeader {
  PlyFormat format = PlyFormat::Ascii;
  std::vector<PlyElement> elements;
  std::size_t body_start = 0;  // byte offset just past the end_header line
  int last_line = 0;           // the end_header line (or the file's last line)
};

// `format <ascii|binary_little_endian|binary_big_endian> 1.0`
PlyFormat parse_format_line(const std::string& path, int line_no, const std::vector<std::string>& tok) {
  if (tok.size() != 3) fail_at(path, line_no, "expected 'format <ascii|binary_little_endian|binary_big_endian> 1.0'");
  PlyFormat fmt = PlyFormat::Ascii;
  if (tok[1] == "ascii") fmt = PlyFormat::Ascii;
  else if (tok[1] == "binary_little_endian") fmt = PlyFormat::BinaryLittle;
  else if (tok[1] == "binary_big_endian") fmt = PlyFormat::BinaryBig;
  else fail_at(path, line_no, "unknown PLY format '" + tok[1] + "'; expected ascii, binary_little_endian or binary_big_endian");
  if (tok[2] != "1.0") fail_at(path, line_no, "PLY version '" + tok[2] + "'; expected 1.0");
  return fmt;
}

// `element <name> <count>`
PlyElement parse_element_line(const std::string& path, int line_no, const std::vector<std::string>& tok) {
  if (tok.size() != 3) fail_at(path, line_no, "expected 'element <name> <count>'");
  PlyElement el;
  el.name = tok[1];
  el.line = line_no;
  std::uint64_t count = 0;
  auto [ptr, ec] = std::from_chars(tok[2].data(), tok[2].data() + tok[2].size(), count);
  if (ec != std::errc() || ptr != tok[2].data() + tok[2].size())
    fail_at(path, line_no, "element count '" + tok[2] + "' is not a non-negative integer");
  el.count = count;
  return el;
}

// `property <type> <name>` or `property list <count type> <item type> <name>`
PlyProperty parse_property_line(const std::string& path, int line_no, const std::vector<std::string>& tok) {
  PlyProperty p;
  if (tok.size() >= 2 && tok[1] == "list") {
    if (tok.size() != 5) fail_at(path, line_no, "expected 'property list <count type> <item type> <name>'");
    if (!parse_type(tok[2], &p.count_type) || !is_integer(p.count_type))
      fail_at(path, line_no, "list count type '" + tok[2] + "'; expected an integer type (uchar, ushort, uint, ...)");
    if (!parse_type(tok[3], &p.type))
      fail_at(path, line_no, "unknown property type '" + tok[3] + "'; expected char, uchar, short, ushort, int, uint, float or double");
    p.list = true;
    p.name = tok[4];
  } else {
    if (tok.size() != 3) fail_at(path, line_no, "expected 'property <type> <name>'");
    if (!parse_type(tok[1], &p.type))
      fail_at(path, line_no, "unknown property type '" + tok[1] + "'; expected char, uchar, short, ushort, int, uint, float or double");
    p.name = tok[2];
  }
  return p;
}

PlyHeader parse_header(const std::string& path, const std::string& data) {
  PlyHeader h;
  bool have_format = false, have_end = false;
  std::size_t pos = 0;
  int line_no = 0;
  while (pos < data.size()) {
    const std::size_t nl = data.find('\n', pos);
    const std::size_t end = nl == std::string::npos ? data.size() : nl;
    std::string line = data.substr(pos, end - pos);
    if (!line.empty() && line.back() == '\r') line.pop_back();
    pos = nl == std::string::npos ? data.size() : nl + 1;
    ++line_no;
    if (line_no == 1) {
      if (line != "ply") fail_at(path, 1, "not a PLY file: expected 'ply' on the first line");
      continue;
    }
    const std::vector<std::string> tok = split(line);
    if (tok.empty()) continue;
    const std::string& key = tok[0];
    if (key == "comment" || key == "obj_info") continue;
    if (key == "format") {
      if (have_format) fail_at(path, line_no, "a second format line");
      h.format = parse_format_line(path, line_no, tok);
      have_format = true;
    } else if (key == "element") {
      if (!have_format) fail_at(path, line_no, "an element before the format line");
      h.elements.push_back(parse_element_line(path, line_no, tok));
    } else if (key == "property") {
      if (h.elements.empty()) fail_at(path, line_no, "a property before any element");
      h.elements.back().props.push_back(parse_property_line(path, line_no, tok));
    } else if (key == "end_header") {
      have_end = true;
      break;
    } else {
      fail_at(path, line_no, "unknown header keyword '" + key + "'; expected format, comment, element, property or end_header");
    }
  }
  if (!have_end) fail_at(path, line_no, "the header has no end_header line");
  if (!have_format) fail_at(path, line_no, "the header has no format line");
  h.body_start = pos;
  h.last_line = line_no;
  return h;
}

// ---- Element layout: which properties the mesh takes from each element.

// The file's size bounds every count in the header before anything is
// allocated: an entry takes at least its fixed-size properties and list
// counts (binary), or one token per property and a separator (ASCII).
void check_element_fits(const std::string& path, const PlyElement& el, const PlyBody& body) {
  std::uint64_t min_bytes = 0;
  for (const PlyProperty& p : el.props)
    min_bytes += body.ascii() ? 2 : size_of(p.list ? p.count_type : p.type);
  const std::uint64_t capacity = (body.remaining() + 1) / min_bytes;
  if (el.count > capacity)
    fail_at(path, el.line, "element '" + el.name + "' declares " + std::to_string(el.count) + " entries of at least " +
                               std::to_string(min_bytes) + " bytes each, but only " + std::to_string(body.remaining()) +
                               " bytes follow (room for at most " + std::to_string(capacity) + "): the file is truncated or its header is wrong");
}

// Property indices of one element; -1 where the element has no such property.
struct ElementLayout {
  bool is_vertex = false;
  int x = -1, y = -1, z = -1, nx = -1, ny = -1, nz = -1, u = -1, v = -1;  // vertex
  int indices = -1;                                                      // face
};

ElementLayout vertex_layout(const std::string& path, const PlyElement& el) {
  ElementLayout l;
  l.is_vertex = true;
  l.x = el.find("x"), l.y = el.find("y"), l.z = el.find("z");
  if (l.x < 0 || l.y < 0 || l.z < 0) fail_at(path, el.line, "element vertex lacks x, y or z; expected properties x, y, z");
  l.nx = el.find("nx"), l.ny = el.find("ny"), l.nz = el.find("nz");
  if (l.nx < 0 || l.ny < 0 || l.nz < 0) l.nx = l.ny = l.nz = -1;
  for (const auto& [a, b] : {std::pair<const char*, const char*>{"u", "v"}, {"texture_u", "texture_v"}, {"s", "t"}}) {
    l.u = el.find(a), l.v = el.find(b);
    if (l.u >= 0 && l.v >= 0) break;
    l.u = l.v = -1;
  }
  for (int i : {l.x, l.y, l.z, l.nx, l.ny, l.nz, l.u, l.v})
    if (i >= 0 && el.props[i].list) fail_at(path, el.line, "vertex property '" + el.props[i].name + "' is a list; expected a scalar");
  if (el.count > static_cast<std::uint64_t>(std::numeric_limits<int>::max()))
    fail_at(path, el.line, "more vertices than lfsim supports in one mesh (2^31 - 1)");
  return l;
}

ElementLayout face_layout(const std::string& path, const PlyElement& el) {
  ElementLayout l;
  l.indices = el.find("vertex_indices");
  if (l.indices < 0) l.indices = el.find("vertex_index");
  if (l.indices < 0 || !el.props[l.indices].list)
    fail_at(path, el.line, "element face has no list property vertex_indices (or vertex_index)");
  return l;
}

// ---- Body: entries of one element, ASCII or binary alike (PlyBody).

// The mesh as the elements fill it in.
struct MeshAssembly {
  MeshData mesh;
  bool have_vertices = false, have_faces = false;
  std::uint64_t vertex_count = 0;
  bool normals_ok = true;  // every normal in the file finite and non-zero
};

// One face's index list, fan-triangulated into the mesh. Indices are checked
// against the vertex count when the vertex element came first.
void read_face(PlyBody& body, const PlyElement& el, const PlyProperty& p, std::uint64_t e, std::uint64_t len,
               const std::string& what, MeshAssembly& out, std::vector<std::int64_t>& poly) {
  if (len < 3) body.fail(el, "face " + std::to_string(e) + " has " + std::to_string(len) + " vertices; a face needs at least 3");
  poly.clear();
  for (std::uint64_t j = 0; j < len; ++j) {
    const double idx = body.value(p.type, el, what);
    if (idx != std::floor(idx) || idx < 0 || (out.have_vertices && idx >= static_cast<double>(out.vertex_count)))
      body.fail(el, "face " + std::to_string(e) + " refers to vertex " + number(idx) + ", but the file has " +
                        std::to_string(out.vertex_count) + " vertices (indices 0.." +
                        std::to_string(static_cast<long long>(out.vertex_count) - 1) + ")");
    // Faces before the vertex element are checked at the end, as int indices.
    if (idx > std::numeric_limits<int>::max())
      body.fail(el, "face " + std::to_string(e) + " refers to vertex " + number(idx) +
                        "; lfsim supports at most 2^31 - 1 vertices in one mesh");
    poly.push_back(static_cast<std::int64_t>(idx));
  }
  for (std::size_t j = 1; j + 1 < poly.size(); ++j)
    out.mesh.triangles.push_back({static_cast<int>(poly[0]), static_cast<int>(poly[j]), static_cast<int>(poly[j + 1])});
}

void append_vertex(PlyBody& body, const PlyElement& el, const ElementLayout& l, std::uint64_t e,
                   const std::vector<double>& vals, bool flip_tex, MeshAssembly& out) {
  const Vec3 p(vals[l.x], vals[l.y], vals[l.z]);
  if (!p.allFinite()) body.fail(el, "vertex " + std::to_string(e) + " has a position that is not finite");
  out.mesh.positions.push_back(p);
  if (l.nx >= 0) {
    const Vec3 n(vals[l.nx], vals[l.ny], vals[l.nz]);
    out.normals_ok = out.normals_ok && n.allFinite() && n.squaredNorm() > 0;
    out.mesh.normals.push_back(n);
  }
  if (l.u >= 0) out.mesh.uvs.emplace_back(vals[l.u], flip_tex ? 1 - vals[l.v] : vals[l.v]);
}

// Reads every entry of `el`; properties the layout does not name are read past.
void read_element(PlyBody& body, const PlyElement& el, const ElementLayout& l, bool flip_tex, MeshAssembly& out) {
  std::vector<double> vals(el.props.size());
  std::vector<std::int64_t> poly;
  for (std::uint64_t e = 0; e < el.count; ++e) {
    for (std::size_t k = 0; k < el.props.size(); ++k) {
      const PlyProperty& p = el.props[k];
      auto what = [&] { return el.name + " " + std::to_string(e) + ", property " + p.name; };
      if (!p.list) {
        vals[k] = body.value(p.type, el, what());
        continue;
      }
      const double n = body.value(p.count_type, el, what() + " (list length)");
      // Compared as a double first: an ASCII length such as 4e114 has no uint64 value.
      if (n < 0) body.fail(el, "negative list length " + number(n) + " in " + what());
      if (n != std::floor(n)) body.fail(el, "list length " + number(n) + " in " + what() + " is not an integer");
      if (n > static_cast<double>(body.remaining()))
        body.fail(el, "list length " + number(n) + " in " + what() + " exceeds the rest of the file");
      const std::uint64_t len = static_cast<std::uint64_t>(n);
      if (static_cast<int>(k) == l.indices) {
        read_face(body, el, p, e, len, what(), out, poly);
      } else {
        for (std::uint64_t j = 0; j < len; ++j) body.value(p.type, el, what());
      }
    }
    if (l.is_vertex) append_vertex(body, el, l, e, vals, flip_tex, out);
  }
}

// ---- Assembly: the checks that need the whole file.

MeshData finish_mesh(const std::string& path, PlyBody& body, int header_end_line, MeshAssembly& a) {
  if (body.ascii() && !body.at_end_ascii())
    fail_at(path, body.line(), "data after the last element the header declares");
  if (!a.have_vertices) fail_at(path, header_end_line, "the PLY file has no vertex element");
  if (a.mesh.triangles.empty()) fail_at(path, header_end_line, "the PLY file has no faces");
  // A face element before the vertex element: indices checked now.
  for (std::size_t t = 0; t < a.mesh.triangles.size(); ++t)
    for (int i : a.mesh.triangles[t])
      if (i < 0 || static_cast<std::uint64_t>(i) >= a.vertex_count)
        fail_at(path, header_end_line, "triangle " + std::to_string(t) + " refers to vertex " + std::to_string(i) +
                                           ", but the file has " + std::to_string(a.vertex_count) + " vertices");
  if (!a.normals_ok) a.mesh.normals.clear();
  return std::move(a.mesh);
}

}  // namespace

MeshData parse_ply(const std::string& path, const std::string& data, bool flip_tex) {
  const PlyHeader header = parse_header(path, data);
  PlyBody body(path, data, header.body_start, header.last_line + 1, header.format);  // the body starts on the line after end_header
  MeshAssembly a;
  for (const PlyElement& el : header.elements) {
    if (el.props.empty() || el.count == 0) continue;
    check_element_fits(path, el, body);
    ElementLayout layout;
    if (el.name == "vertex") {
      if (a.have_vertices) fail_at(path, el.line, "a second vertex element");
      layout = vertex_layout(path, el);
      a.have_vertices = true;
      a.vertex_count = el.count;
      a.mesh.positions.reserve(el.count);
      if (layout.nx >= 0) a.mesh.normals.reserve(el.count);
      if (layout.u >= 0) a.mesh.uvs.reserve(el.count);
    } else if (el.name == "face") {
      if (a.have_faces) fail_at(path, el.line, "a second face element");
      layout = face_layout(path, el);
      a.have_faces = true;
    }
    read_element(body, el, layout, flip_tex, a);
  }
  return finish_mesh(path, body, header.last_line, a);
}

LFSIM_EXPORT_PLUGIN(Shape, "shape", "ply", kDoc, [](const scenes::SceneNode& n, Builder& b) {
  const std::string file = n.get_filename("filename");
  check_mesh_file(n, file, "PLY file");
  return file_mesh_shape(n, b, parse_ply(file, read_file_bytes(file), n.get_boolean("flip_tex_coords", false)));
});

}  // namespace lfsim::render
