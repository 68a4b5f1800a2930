// obj: a Wavefront OBJ triangle/polygon mesh.
static const char* kDoc = R"(obj  (shape)
  filename         string     .obj file (v, vt, vn, f; polygons are fan-triangulated)   required
  to_world         transform  placement                                                default identity
  face_normals     boolean    flat shading: ignore the file's vertex normals           default false
  flip_normals     boolean    swap front and back (geometric and shading normals)      default false
  flip_tex_coords  boolean    v -> 1 - v (Mitsuba's default)                           default true
  (nested)         bsdf, emitter (area)
Without face_normals, a file without vn (or with vn on only some corners) gets smooth
vertex normals computed as Mitsuba 3 does (angle-weighted average of the faces around
each vertex; corners with one v/vt/vn triple share a vertex).
Example: <shape type="obj"><string name="filename" value="bunny.obj"/></shape>)";

#include <charconv>
#include <cmath>
#include <map>
#include <fstream>
#include <sstream>

#include "common.h"
#include "lfsim/render/internal/mesh_readers.h"

#include "lfsim/core/error.h"

namespace lfsim::render {

MeshData parse_obj(const std::string& path, std::istream& in, bool flip_tex) {
  std::vector<Vec3> v, vn;
  std::vector<Vec2> vt;
  MeshData m;
  std::map<std::array<int, 3>, int> vertex_ids;
  bool any_vt = false, any_vn = false;
  std::string line;
  int lineno = 0;
  auto fail = [&](const std::string& what) -> void {
    throw InputError(SourceLocation{path, lineno, 0}, what);
  };
  auto number = [&](std::istringstream& ss, const char* what) {
    std::string tok;
    if (!(ss >> tok)) fail(std::string("expected ") + what);
    double x = 0;
    auto [ptr, ec] = std::from_chars(tok.data(), tok.data() + tok.size(), x);
    if (ec != std::errc() || ptr != tok.data() + tok.size() || !std::isfinite(x))
      fail("malformed number '" + tok + "'; expected " + what);
    return x;
  };
  std::vector<std::array<int, 3>> corners;
  while (std::getline(in, line)) {
    ++lineno;
    std::istringstream ss(line);
    std::string key;
    if (!(ss >> key) || key[0] == '#') continue;
    if (key == "v") {
      const double x = number(ss, "a vertex x"), y = number(ss, "a vertex y"), z = number(ss, "a vertex z");
      v.emplace_back(x, y, z);
    } else if (key == "vt") {
      const double a = number(ss, "a texture u"), b = number(ss, "a texture v");
      vt.emplace_back(a, flip_tex ? 1 - b : b);
    } else if (key == "vn") {
      const double x = number(ss, "a normal x"), y = number(ss, "a normal y"), z = number(ss, "a normal z");
      vn.emplace_back(x, y, z);
    } else if (key == "f") {
      corners.clear();
      std::string tok;
      while (ss >> tok) {
        std::array<int, 3> c{0, 0, 0};
        std::size_t start = 0;
        for (int part = 0; part < 3 && start <= tok.size(); ++part) {
          const std::size_t slash = tok.find('/', start);
          const std::string s = tok.substr(start, slash == std::string::npos ? std::string::npos : slash - start);
          if (!s.empty()) {
            int idx = 0;
            auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), idx);
            if (ec != std::errc() || ptr != s.data() + s.size() || idx == 0)
              fail("malformed face index '" + tok + "'; expected v, v/vt, v//vn or v/vt/vn");
            const int count = part == 0 ? static_cast<int>(v.size())
                              : part == 1 ? static_cast<int>(vt.size())
                                          : static_cast<int>(vn.size());
            const int resolved = idx < 0 ? count + idx + 1 : idx;
            if (resolved < 1 || resolved > count)
              fail("face index " + std::to_string(idx) + " refers to an element not defined yet");
            c[part] = resolved;
          } else if (part == 0) {
            fail("face corner '" + tok + "' has no vertex index");
          }
          if (slash == std::string::npos) break;
          start = slash + 1;
        }
        corners.push_back(c);
      }
      if (corners.size() < 3) fail("a face needs at least 3 vertices");
      std::vector<int> ids;
      for (const auto& c : corners) {
        auto it = vertex_ids.find(c);
        if (it == vertex_ids.end()) {
          const int id = static_cast<int>(m.positions.size());
          m.positions.push_back(v[c[0] - 1]);
          m.uvs.push_back(c[1] ? vt[c[1] - 1] : Vec2::Zero());
          m.normals.push_back(c[2] ? vn[c[2] - 1] : Vec3::Zero());
          any_vt |= c[1] != 0;
          any_vn |= c[2] != 0;
          it = vertex_ids.emplace(c, id).first;
        }
        ids.push_back(it->second);
      }
      for (std::size_t k = 1; k + 1 < ids.size(); ++k) m.triangles.push_back({ids[0], ids[k], ids[k + 1]});
    }
    // Other statements (o, g, s, usemtl, mtllib, l, p) carry nothing a shape uses.
  }
  if (m.triangles.empty()) throw InputError(SourceLocation{path, 0, 0}, "OBJ file has no faces");
  if (!any_vt) m.uvs.clear();
  if (!any_vn) m.normals.clear();
  for (const Vec3& n : m.normals)
    if (n.squaredNorm() == 0) {
      m.normals.clear();  // partial normals: computed normals throughout (or flat)
      break;
    }
  return m;
}

LFSIM_EXPORT_PLUGIN(Shape, "shape", "obj", kDoc, [](const scenes::SceneNode& n, Builder& b) {
  const std::string file = n.get_filename("filename");
  check_mesh_file(n, file, "OBJ file");
  std::ifstream in(file);
  if (!in) throw InputError(SourceLocation{file, 0, 0}, "cannot open OBJ file");
  return file_mesh_shape(n, b, parse_obj(file, in, n.get_boolean("flip_tex_coords", true)));
});

}  // namespace lfsim::render
