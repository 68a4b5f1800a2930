// Mesh and analytic shapes against exact geometry (issue 5: ply, serialized,
// cylinder, face_normals, flip_normals). Every mesh file is written here, by
// writers that follow the published formats independently of the loaders:
//  - a cube [-1, 1]^3 in PLY (ASCII, binary little and big endian, with
//    extra properties and elements to read past, quads to fan-triangulate):
//    rays hit the points chosen on its faces at the distances they were
//    placed; the geometric normal is the face's outward normal. Its eight
//    corners are shared, so the smooth normals computed for a file without
//    normals are (+-1, +-1, +-1)/sqrt(3) by symmetry whatever the
//    triangulation (angle weighting), and interpolating them linearly gives
//    the normal at (x, y, 1) as (x, y, 1)/|(x, y, 1)|;
//  - face_normals gives the flat normal, flip_normals reverses both;
//  - Mitsuba .serialized files built with zlib here (versions 3 and 4,
//    several meshes, single and double precision, normals, uvs, colours);
//  - the cylinder: hits at distances solved by hand, normals away from the
//    axis, a ray along the axis misses, hits from inside and through an
//    open end, and every pixel of a packet-traced AOV lies on the surface.
#include <gtest/gtest.h>

#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <tuple>
#include <vector>

#include <unistd.h>

#include "lfsim/core/error.h"
#include "lfsim/render/integrators.h"
#include "lfsim/render/renderer.h"
#include "lfsim/render/scene.h"
#include "lfsim/render/shapes.h"
#include "lfsim/scenes/loader.h"
#include "scratch_dir.h"

#include "xml_number.h"

namespace lfsim::render {
namespace {

namespace fs = std::filesystem;

// ---------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------

using test::ScratchDir;

const char* kSensor = R"(<sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="4"/><integer name="height" value="4"/></film>
  </sensor>)";

std::unique_ptr<Scene> scene_with(const std::string& shapes, const fs::path& dir) {
  const std::string xml = std::string("<scene version=\"3.0.0\">\n  ") + kSensor + "\n" + shapes + "\n</scene>\n";
  return build_scene(*scenes::load_scene_string(xml, dir), SceneOptions{});
}

using test::num;

// A ray that reaches `target` after travelling `dist` from outside along -out.
Ray ray_to(const Vec3& target, const Vec3& out, double dist) {
  Ray r;
  r.d = -out.normalized();
  r.o = target - dist * r.d;
  return r;
}

// Little/big endian byte writer.
struct Bytes {
  std::string s;
  bool big = false;
  template <typename T>
  void put(T v) {
    unsigned char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    const std::uint16_t one = 1;
    unsigned char first;
    std::memcpy(&first, &one, 1);
    const bool host_little = first == 1;
    if (big == host_little)
      for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
    s.append(reinterpret_cast<const char*>(b), sizeof(T));
  }
};

// ---------------------------------------------------------------------------
// The cube [-1, 1]^3: 8 shared corners, 6 quads counter-clockwise seen from
// outside.
// ---------------------------------------------------------------------------

const double kCorner[8][3] = {{-1, -1, -1}, {1, -1, -1}, {1, 1, -1}, {-1, 1, -1},
                              {-1, -1, 1},  {1, -1, 1},  {1, 1, 1},  {-1, 1, 1}};
const int kQuad[6][4] = {{4, 5, 6, 7}, {0, 3, 2, 1}, {1, 2, 6, 5}, {0, 4, 7, 3}, {3, 7, 6, 2}, {0, 1, 5, 4}};

std::string cube_ascii() {
  std::string s =
      "ply\r\nformat ascii 1.0\r\ncomment the cube [-1, 1]^3, CRLF line ends\r\n"
      "element vertex 8\r\nproperty float x\r\nproperty float y\r\nproperty float z\r\n"
      "property uchar red\r\nelement face 6\r\nproperty list uchar int vertex_indices\r\nend_header\r\n";
  for (const auto& c : kCorner) s += num(c[0]) + " " + num(c[1]) + " " + num(c[2]) + " 200\r\n";
  for (const auto& q : kQuad) s += "4 " + std::to_string(q[0]) + " " + std::to_string(q[1]) + " " +
                                   std::to_string(q[2]) + " " + std::to_string(q[3]) + "\r\n";
  return s;
}

// Little endian: float positions, uvs (u = (x+1)/2, v = (y+1)/2), a list
// property on the vertices, a skipped element between vertices and faces,
// and the face list named vertex_index.
std::string cube_binary_le() {
  Bytes b;
  b.s = "ply\nformat binary_little_endian 1.0\nelement vertex 8\nproperty float x\nproperty float y\n"
        "property float z\nproperty float u\nproperty float v\nproperty list uchar short junk\n"
        "element material 2\nproperty double shininess\nproperty list ushort uchar name\n"
        "element face 6\nproperty list uchar uint vertex_index\nend_header\n";
  for (const auto& c : kCorner) {
    for (double x : c) b.put(static_cast<float>(x));
    b.put(static_cast<float>((c[0] + 1) / 2));
    b.put(static_cast<float>((c[1] + 1) / 2));
    b.put(static_cast<std::uint8_t>(2));
    b.put(static_cast<std::int16_t>(-7));
    b.put(static_cast<std::int16_t>(300));
  }
  for (int m = 0; m < 2; ++m) {
    b.put(0.5 * m);
    b.put(static_cast<std::uint16_t>(3));
    for (char ch : {'a', 'b', 'c'}) b.put(static_cast<std::uint8_t>(ch));
  }
  for (const auto& q : kQuad) {
    b.put(static_cast<std::uint8_t>(4));
    for (int i : q) b.put(static_cast<std::uint32_t>(i));
  }
  return b.s;
}

// Big endian: double positions, int list counts, an extra face property.
std::string cube_binary_be() {
  Bytes b;
  b.big = true;
  b.s = "ply\nformat binary_big_endian 1.0\ncomment doubles\nelement vertex 8\nproperty double x\n"
        "property double y\nproperty double z\nelement face 6\nproperty uchar flags\n"
        "property list int int vertex_indices\nproperty float area\nend_header\n";
  for (const auto& c : kCorner)
    for (double x : c) b.put(x);
  for (const auto& q : kQuad) {
    b.put(static_cast<std::uint8_t>(9));
    b.put(static_cast<std::int32_t>(4));
    for (int i : q) b.put(static_cast<std::int32_t>(i));
    b.put(4.0f);
  }
  return b.s;
}

struct CubeProbe {
  Vec3 target, out, face_normal;
};
// Points on five faces reached from outside at oblique angles.
std::vector<CubeProbe> cube_probes() {
  return {{Vec3(0.3, -0.2, 1), Vec3(0.2, 0.1, 1), Vec3(0, 0, 1)},
          {Vec3(1, 0.1, 0.4), Vec3(1, -0.3, 0.2), Vec3(1, 0, 0)},
          {Vec3(-0.6, 0.7, -1), Vec3(0.1, 0.4, -1), Vec3(0, 0, -1)},
          {Vec3(0.2, 1, -0.5), Vec3(0.3, 0.8, 0.5), Vec3(0, 1, 0)},
          {Vec3(-1, -0.45, 0.8), Vec3(-0.7, 0.2, -0.3), Vec3(-1, 0, 0)}};
}

// The smooth normal of the shared-corner cube at a point p of a face:
// interpolating corner normals c/sqrt(3) linearly gives p/sqrt(3).
Vec3 cube_smooth_normal(const Vec3& p) { return p.normalized(); }

void expect_cube_hits(const Scene& scene, const char* what, bool face_normals, bool flip, double tol) {
  double max_dp = 0, max_dn = 0;
  for (const CubeProbe& c : cube_probes()) {
    const double dist = 2.5;
    SurfaceInteraction si;
    ASSERT_TRUE(scene.intersect(ray_to(c.target, c.out, dist), &si)) << what << " target " << c.target.transpose();
    const double sign = flip ? -1 : 1;
    const Vec3 shading = face_normals ? c.face_normal : cube_smooth_normal(c.target);
    max_dp = std::max({max_dp, (si.p - c.target).norm(), std::abs(si.t - dist)});
    max_dn = std::max({max_dn, (si.ng - sign * c.face_normal).norm(), (si.sh.n - sign * shading).norm()});
    EXPECT_NEAR(si.t, dist, tol) << what;
    EXPECT_LT((si.p - c.target).norm(), tol) << what;
    EXPECT_LT((si.ng - sign * c.face_normal).norm(), 1e-12) << what << " geometric normal " << si.ng.transpose();
    EXPECT_LT((si.sh.n - sign * shading).norm(), 1e-6)
        << what << " shading normal " << si.sh.n.transpose() << " expected " << (sign * shading).transpose();
  }
  std::printf("[%s] 5 rays: max position/distance error %.3g m, max normal error %.3g\n", what, max_dp, max_dn);
}

const TriangleMesh& mesh_of(const Scene& scene, std::size_t k = 0) {
  const auto* m = dynamic_cast<const TriangleMesh*>(scene.shapes().at(k).get());
  if (!m) throw std::runtime_error("not a triangle mesh");
  return *m;
}

// ---------------------------------------------------------------------------
// PLY
// ---------------------------------------------------------------------------

struct PlyCase {
  const char* name;
  std::string (*make)();
  double tol;  // float files: positions exact, intersections in double
};

class PlyCube : public ::testing::TestWithParam<PlyCase> {};

TEST_P(PlyCube, HitsAnalyticPointsWithSmoothFlatAndFlippedNormals) {
  ScratchDir dir;
  dir.write("cube.ply", GetParam().make());
  const std::string base = R"(<shape type="ply"><string name="filename" value="cube.ply"/>)";
  {
    auto scene = scene_with(base + "</shape>", dir.path());
    EXPECT_EQ(mesh_of(*scene).data().triangles.size(), 12u) << "6 quads fan-triangulated";
    EXPECT_EQ(mesh_of(*scene).data().positions.size(), 8u);
    expect_cube_hits(*scene, (std::string(GetParam().name) + " smooth").c_str(), false, false, GetParam().tol);
  }
  {
    auto scene = scene_with(base + R"(<boolean name="face_normals" value="true"/></shape>)", dir.path());
    expect_cube_hits(*scene, (std::string(GetParam().name) + " face_normals").c_str(), true, false, GetParam().tol);
  }
  {
    auto scene = scene_with(base + R"(<boolean name="flip_normals" value="true"/></shape>)", dir.path());
    expect_cube_hits(*scene, (std::string(GetParam().name) + " flip_normals").c_str(), false, true, GetParam().tol);
  }
  {
    auto scene = scene_with(base + R"(<boolean name="face_normals" value="true"/><boolean name="flip_normals" value="true"/></shape>)",
                            dir.path());
    expect_cube_hits(*scene, (std::string(GetParam().name) + " face+flip").c_str(), true, true, GetParam().tol);
  }
}

INSTANTIATE_TEST_SUITE_P(PlyEncodings, PlyCube,
                         ::testing::Values(PlyCase{"ascii", &cube_ascii, 1e-12},
                                           PlyCase{"binary_little_endian", &cube_binary_le, 1e-12},
                                           PlyCase{"binary_big_endian", &cube_binary_be, 1e-12}),
                         [](const auto& info) { return std::string(info.param.name); });

TEST(PlyShape, TexCoordsInterpolateAndFlip) {
  ScratchDir dir;
  dir.write("cube.ply", cube_binary_le());
  for (bool flip : {false, true}) {
    auto scene = scene_with(std::string(R"(<shape type="ply"><string name="filename" value="cube.ply"/>)") +
                                "<boolean name=\"flip_tex_coords\" value=\"" + (flip ? "true" : "false") + "\"/></shape>",
                            dir.path());
    // On the face z = 1, u = (x+1)/2 and v = (y+1)/2 are linear, so the
    // interpolation is exact.
    const Vec3 target(0.3, -0.2, 1);
    SurfaceInteraction si;
    ASSERT_TRUE(scene->intersect(ray_to(target, Vec3(0.1, 0.2, 1), 2), &si));
    const Vec2 expect(0.65, flip ? 1 - 0.4 : 0.4);
    std::printf("[PlyShape uv flip_tex_coords=%d] uv (%.9f, %.9f), expected (%.9f, %.9f)\n", flip, si.uv.x(),
                si.uv.y(), expect.x(), expect.y());
    EXPECT_LT((si.uv - expect).norm(), 1e-6);
  }
}

TEST(PlyShape, FileNormalsUsedUnlessFaceNormalsAndTransformedByToWorld) {
  // A unit square in z = 0 whose four vertex normals all lean to +x: the
  // shading normal is that normal everywhere, unless face_normals.
  ScratchDir dir;
  const Vec3 lean = Vec3(1, 0, 1).normalized();
  std::string s = "ply\nformat ascii 1.0\nelement vertex 4\nproperty double x\nproperty double y\nproperty double z\n"
                  "property float nx\nproperty float ny\nproperty float nz\nelement face 1\n"
                  "property list uchar uint vertex_indices\nend_header\n";
  for (const auto& p : {Vec3(0, 0, 0), Vec3(1, 0, 0), Vec3(1, 1, 0), Vec3(0, 1, 0)})
    s += num(p.x()) + " " + num(p.y()) + " " + num(p.z()) + " 1 0 1\n";
  s += "4 0 1 2 3\n";
  dir.write("square.ply", s);
  const std::string base = R"(<shape type="ply"><string name="filename" value="square.ply"/>)";
  SurfaceInteraction si;
  const Vec3 target(0.25, 0.6, 0);
  {
    auto scene = scene_with(base + "</shape>", dir.path());
    ASSERT_TRUE(scene->intersect(ray_to(target, Vec3(0.2, -0.3, 1), 1.5), &si));
    EXPECT_LT((si.sh.n - lean).norm(), 1e-6) << si.sh.n.transpose();
    EXPECT_LT((si.ng - Vec3(0, 0, 1)).norm(), 1e-12);
  }
  {
    auto scene = scene_with(base + R"(<boolean name="face_normals" value="true"/></shape>)", dir.path());
    ASSERT_TRUE(scene->intersect(ray_to(target, Vec3(0.2, -0.3, 1), 1.5), &si));
    EXPECT_LT((si.sh.n - Vec3(0, 0, 1)).norm(), 1e-12) << si.sh.n.transpose();
  }
  {
    auto scene = scene_with(base + R"(<boolean name="flip_normals" value="true"/></shape>)", dir.path());
    ASSERT_TRUE(scene->intersect(ray_to(target, Vec3(0.2, -0.3, 1), 1.5), &si));
    EXPECT_LT((si.sh.n + lean).norm(), 1e-6) << si.sh.n.transpose();
    EXPECT_LT((si.ng + Vec3(0, 0, 1)).norm(), 1e-12);
  }
  {
    // to_world: scale x by 2, then translate. Normals map by the inverse
    // transpose: (1, 0, 1) -> (1/2, 0, 1).
    auto scene = scene_with(base + R"(<transform name="to_world"><scale x="2"/><translate x="1" y="2" z="3"/></transform></shape>)",
                            dir.path());
    const Vec3 world(1 + 2 * 0.25, 2.6, 3);
    ASSERT_TRUE(scene->intersect(ray_to(world, Vec3(0.1, 0.1, 1), 2), &si));
    EXPECT_LT((si.p - world).norm(), 1e-12);
    EXPECT_NEAR(si.t, 2, 1e-12);
    EXPECT_LT((si.sh.n - Vec3(0.5, 0, 1).normalized()).norm(), 1e-6) << si.sh.n.transpose();
  }
}

TEST(PlyShape, TransformedCubeHitsMappedPoints) {
  ScratchDir dir;
  dir.write("cube.ply", cube_ascii());
  auto scene = scene_with(R"(<shape type="ply"><string name="filename" value="cube.ply"/>
    <boolean name="face_normals" value="true"/>
    <transform name="to_world"><scale value="0.5"/><rotate z="1" angle="90"/><translate x="1" y="2" z="3"/></transform></shape>)",
                          dir.path());
  // Rotating by 90 degrees about z maps the face x = +1 to y = +1: the point
  // (1, 0.1, 0.4) of the cube lands at (1, 2, 3) + 0.5 (-0.1, 1, 0.4).
  const Vec3 world = Vec3(1, 2, 3) + 0.5 * Vec3(-0.1, 1, 0.4);
  SurfaceInteraction si;
  ASSERT_TRUE(scene->intersect(ray_to(world, Vec3(0.3, 1, -0.2), 3), &si));
  EXPECT_LT((si.p - world).norm(), 1e-12);
  EXPECT_NEAR(si.t, 3, 1e-12);
  EXPECT_LT((si.ng - Vec3(0, 1, 0)).norm(), 1e-12) << si.ng.transpose();
}

TEST(PlyShape, ErrorsNameTheFileAndLine) {
  ScratchDir dir;
  auto expect_error = [&](const std::string& name, const std::string& bytes, int line, const std::string& needle) {
    dir.write(name, bytes);
    try {
      scene_with("<shape type=\"ply\"><string name=\"filename\" value=\"" + name + "\"/></shape>", dir.path());
      ADD_FAILURE() << name << ": no error";
    } catch (const InputError& e) {
      std::printf("[PlyShape error %s] %s\n", name.c_str(), e.what());
      EXPECT_EQ(e.where().line, line) << e.what();
      EXPECT_NE(e.where().file.find(name), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
    }
  };
  const std::string head = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                           "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  // 3 vertices of 12 bytes and a face of 13 bytes; cut inside the face.
  Bytes b;
  b.s = head;
  for (int i = 0; i < 9; ++i) b.put(static_cast<float>(i == 3 || i == 7));
  b.put(static_cast<std::uint8_t>(3));
  b.put(static_cast<std::int32_t>(0));
  b.put(static_cast<std::int32_t>(1));
  expect_error("cut_face.ply", b.s, 7, "ends inside");
  // A vertex count the file cannot hold: refused before allocating.
  std::string huge = head;
  huge.replace(huge.find("vertex 3"), 8, "vertex 4000000000000");
  expect_error("huge_count.ply", huge + std::string(40, '\0'), 3, "declares 4000000000000");
  expect_error("bad_index.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\n"
                                "element face 2\nproperty list uchar int vertex_indices\nend_header\n0 0 0\n1 0 0\n0 1 0\n"
                                "3 0 1 2\n3 0 1 3\n",
               14, "refers to vertex 3");
  expect_error("not_ply.ply", "PLY\nformat ascii 1.0\n", 1, "not a PLY file");
  expect_error("format.ply", "ply\nformat binary_middle_endian 1.0\nend_header\n", 2, "unknown PLY format");
  expect_error("type.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n", 4,
               "unknown property type");
  expect_error("number.ply", "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\n"
                             "element face 0\nproperty list uchar int vertex_indices\nend_header\n0 0x1 0\n",
               10, "malformed number");
}

// Fuzz-ish: every proper prefix of a binary PLY is refused with an
// InputError, and overwriting any single byte with 0xFF either still loads
// or is an InputError: never a crash, never another exception.
TEST(PlyShape, EveryTruncationAndByteCorruptionIsAnInputErrorOrLoads) {
  ScratchDir dir;
  const std::string good = cube_binary_le();
  const std::string shape = R"(<shape type="ply"><string name="filename" value="f.ply"/></shape>)";
  int refused = 0, loaded = 0;
  for (std::size_t len = 0; len < good.size(); ++len) {
    dir.write("f.ply", good.substr(0, len));
    EXPECT_THROW(scene_with(shape, dir.path()), InputError) << "prefix of " << len << " bytes";
  }
  const std::size_t body = good.find("end_header\n") + 11;
  for (std::size_t i = body; i < good.size(); ++i) {
    std::string bad = good;
    bad[i] = '\xFF';
    dir.write("f.ply", bad);
    try {
      scene_with(shape, dir.path());
      ++loaded;
    } catch (const InputError&) {
      ++refused;
    }
  }
  std::printf("[PlyShape fuzz] %zu prefixes refused; %zu single-byte corruptions: %d refused, %d still load\n",
              good.size(), good.size() - body, refused, loaded);
  EXPECT_GT(refused, 0);
  EXPECT_GT(loaded, 0);
}

// OBJ shares the mesh code: without vn it gets the computed smooth normals,
// face_normals gives the flat ones.
TEST(ShapesObj, ComputedSmoothNormalsFaceNormalsAndFlip) {
  ScratchDir dir;
  std::string obj = "# the cube [-1, 1]^3 without normals\n";
  for (const auto& c : kCorner) obj += "v " + num(c[0]) + " " + num(c[1]) + " " + num(c[2]) + "\n";
  for (const auto& q : kQuad)
    obj += "f " + std::to_string(q[0] + 1) + " " + std::to_string(q[1] + 1) + " " + std::to_string(q[2] + 1) + " " +
           std::to_string(q[3] + 1) + "\n";
  dir.write("cube.obj", obj);
  const std::string base = R"(<shape type="obj"><string name="filename" value="cube.obj"/>)";
  expect_cube_hits(*scene_with(base + "</shape>", dir.path()), "obj smooth", false, false, 1e-12);
  expect_cube_hits(*scene_with(base + R"(<boolean name="face_normals" value="true"/></shape>)", dir.path()),
                   "obj face_normals", true, false, 1e-12);
  expect_cube_hits(*scene_with(base + R"(<boolean name="flip_normals" value="true"/></shape>)", dir.path()),
                   "obj flip_normals", false, true, 1e-12);
}

// ---------------------------------------------------------------------------
// Serialized
// ---------------------------------------------------------------------------

struct SMesh {
  std::uint32_t flags = 0;
  std::string name;
  std::vector<double> positions, normals, uvs, colors;  // flat
  std::vector<std::uint32_t> indices;
};

// One mesh: the uncompressed header, then the zlib stream of the body.
std::string serialize_mesh(const SMesh& m, int version) {
  Bytes body;
  body.put(m.flags);
  if (version == 4) body.s += m.name + std::string(1, '\0');
  body.put(static_cast<std::uint64_t>(m.positions.size() / 3));
  body.put(static_cast<std::uint64_t>(m.indices.size() / 3));
  const bool dbl = (m.flags & 0x2000) != 0;
  for (const auto* arr : {&m.positions, &m.normals, &m.uvs, &m.colors})
    for (double x : *arr) dbl ? body.put(x) : body.put(static_cast<float>(x));
  for (std::uint32_t i : m.indices) body.put(i);
  uLongf len = compressBound(body.s.size());
  std::string z(len, '\0');
  if (compress2(reinterpret_cast<Bytef*>(&z[0]), &len, reinterpret_cast<const Bytef*>(body.s.data()), body.s.size(),
                Z_BEST_COMPRESSION) != Z_OK)
    throw std::runtime_error("zlib compress failed");
  z.resize(len);
  Bytes out;
  out.put(static_cast<std::uint16_t>(0x041C));
  out.put(static_cast<std::uint16_t>(version));
  return out.s + z;
}

std::string serialize_file(const std::vector<SMesh>& meshes, int version) {
  std::string file;
  std::vector<std::uint64_t> offsets;
  for (const SMesh& m : meshes) {
    offsets.push_back(file.size());
    file += serialize_mesh(m, version);
  }
  Bytes dict;
  for (std::uint64_t o : offsets) version == 4 ? dict.put(o) : dict.put(static_cast<std::uint32_t>(o));
  dict.put(static_cast<std::uint32_t>(meshes.size()));
  return file + dict.s;
}

const double kThird = 1.0 / 3.0;

// Mesh 0: single precision square at z = 1/3 (rounded to float), vertex
// normals leaning to +x, uvs = (x, y).
SMesh square_single() {
  SMesh m;
  m.flags = 0x0001 | 0x0002 | 0x1000;
  m.name = "square";
  for (const auto& p : {Vec3(0, 0, kThird), Vec3(1, 0, kThird), Vec3(1, 1, kThird), Vec3(0, 1, kThird)}) {
    m.positions.insert(m.positions.end(), {p.x(), p.y(), p.z()});
    m.normals.insert(m.normals.end(), {1, 0, 1});
    m.uvs.insert(m.uvs.end(), {p.x(), p.y()});
  }
  m.indices = {0, 1, 2, 0, 2, 3};
  return m;
}

// Mesh 1: the cube in double precision, scaled by 1/3 (not exact in float),
// no normals (computed), with vertex colours to read past.
SMesh cube_double() {
  SMesh m;
  m.flags = 0x0008 | 0x2000;
  m.name = "cube";
  for (const auto& c : kCorner) {
    for (double x : c) m.positions.push_back(x * kThird);
    m.colors.insert(m.colors.end(), {0.1, 0.2, 0.3});
  }
  for (const auto& q : kQuad)
    m.indices.insert(m.indices.end(), {static_cast<std::uint32_t>(q[0]), static_cast<std::uint32_t>(q[1]),
                                       static_cast<std::uint32_t>(q[2]), static_cast<std::uint32_t>(q[0]),
                                       static_cast<std::uint32_t>(q[2]), static_cast<std::uint32_t>(q[3])});
  return m;
}

// Mesh 2: the same square in double precision at z = 1/3 with the file's
// face-normal flag (0x10): its normals must be ignored.
SMesh square_double_face_normals() {
  SMesh m = square_single();
  m.flags = 0x0001 | 0x0010 | 0x2000;
  m.name = "flat";
  m.uvs.clear();
  return m;
}

class SerializedVersions : public ::testing::TestWithParam<int> {};

TEST_P(SerializedVersions, EveryMeshOfAFileLoadsByShapeIndex) {
  const int version = GetParam();
  ScratchDir dir;
  dir.write("meshes.serialized", serialize_file({square_single(), cube_double(), square_double_face_normals()}, version));
  auto load = [&](int index, const std::string& extra = "") {
    return scene_with("<shape type=\"serialized\"><string name=\"filename\" value=\"meshes.serialized\"/>"
                      "<integer name=\"shape_index\" value=\"" + std::to_string(index) + "\"/>" + extra + "</shape>",
                      dir.path());
  };
  const Vec3 lean = Vec3(1, 0, 1).normalized();
  SurfaceInteraction si;
  {
    // Single precision: the plane is at float(1/3), not 1/3.
    auto scene = load(0);
    EXPECT_EQ(mesh_of(*scene).data().triangles.size(), 2u);
    const double zf = static_cast<float>(kThird);
    const Vec3 target(0.25, 0.7, zf);
    ASSERT_TRUE(scene->intersect(ray_to(target, Vec3(0.2, 0.1, 1), 2), &si));
    std::printf("[Serialized v%d mesh 0, float] hit z - float(1/3) = %.3g, z - 1/3 = %.3g; uv (%.6f, %.6f)\n", version,
                si.p.z() - zf, si.p.z() - kThird, si.uv.x(), si.uv.y());
    EXPECT_NEAR(si.p.z(), zf, 1e-14);
    EXPECT_GT(std::abs(si.p.z() - kThird), 1e-9) << "the float file should not hold 1/3 exactly";
    EXPECT_LT((si.sh.n - lean).norm(), 1e-6) << "the file's normals";
    EXPECT_LT((si.uv - Vec2(0.25, 0.7)).norm(), 1e-6) << "uvs as stored (serialized has no flip)";
  }
  {
    auto scene = load(1);
    EXPECT_EQ(mesh_of(*scene).data().triangles.size(), 12u);
    const Vec3 target = kThird * Vec3(0.3, -0.2, 1);
    ASSERT_TRUE(scene->intersect(ray_to(target, Vec3(0.2, 0.1, 1), 2), &si));
    std::printf("[Serialized v%d mesh 1, double] hit z - 1/3 = %.3g\n", version, si.p.z() - kThird);
    EXPECT_NEAR(si.p.z(), kThird, 1e-14);
    EXPECT_NEAR(si.t, 2, 1e-12);
    EXPECT_LT((si.ng - Vec3(0, 0, 1)).norm(), 1e-12);
    EXPECT_LT((si.sh.n - cube_smooth_normal(target)).norm(), 1e-6) << "computed smooth normals";
    auto flat = load(1, R"(<boolean name="face_normals" value="true"/><boolean name="flip_normals" value="true"/>)");
    ASSERT_TRUE(flat->intersect(ray_to(target, Vec3(0.2, 0.1, 1), 2), &si));
    EXPECT_LT((si.sh.n - Vec3(0, 0, -1)).norm(), 1e-12) << si.sh.n.transpose();
    EXPECT_LT((si.ng - Vec3(0, 0, -1)).norm(), 1e-12);
  }
  {
    auto scene = load(2);
    ASSERT_TRUE(scene->intersect(ray_to(Vec3(0.6, 0.3, kThird), Vec3(0, 0.3, 1), 1), &si));
    EXPECT_NEAR(si.p.z(), kThird, 1e-14);
    EXPECT_LT((si.sh.n - Vec3(0, 0, 1)).norm(), 1e-12) << "the file's face-normal flag";
  }
  // Out of range and negative indices: errors at the shape_index parameter.
  for (int bad : {3, 7, -1}) {
    try {
      load(bad);
      ADD_FAILURE() << "shape_index " << bad << " accepted";
    } catch (const InputError& e) {
      std::printf("[Serialized v%d shape_index %d] %s\n", version, bad, e.what());
      EXPECT_NE(std::string(e.what()).find("meshes.serialized"), std::string::npos);
      EXPECT_NE(std::string(e.what()).find(bad < 0 ? "negative" : "out of range"), std::string::npos);
      EXPECT_EQ(e.where().line, 5) << "the line of the shape (and its shape_index) in the generated XML";
    }
  }
}

INSTANTIATE_TEST_SUITE_P(SerializedShape, SerializedVersions, ::testing::Values(3, 4),
                         [](const auto& info) { return "v" + std::to_string(info.param); });

TEST(SerializedShape, BrokenFilesAreClearErrors) {
  ScratchDir dir;
  const std::string good = serialize_file({square_single(), cube_double()}, 4);
  auto expect_error = [&](const std::string& bytes, const std::string& needle, int index = 0) {
    dir.write("bad.serialized", bytes);
    try {
      scene_with("<shape type=\"serialized\"><string name=\"filename\" value=\"bad.serialized\"/>"
                 "<integer name=\"shape_index\" value=\"" + std::to_string(index) + "\"/></shape>",
                 dir.path());
      ADD_FAILURE() << needle << ": no error";
    } catch (const InputError& e) {
      std::printf("[SerializedShape error] %s\n", e.what());
      EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("bad.serialized"), std::string::npos) << e.what();
    }
  };
  std::string bad_magic = good;
  bad_magic[0] = 0x1D;
  expect_error(bad_magic, "file format identifier 0x041D");
  std::string bad_version = good;
  bad_version[2] = 5;
  expect_error(bad_version, "file version 5");
  expect_error(good.substr(0, 3), "too few");
  // Cut inside the first mesh's compressed stream.
  expect_error(good.substr(0, 30), "ends");
  // Compressed garbage.
  std::string garbage = good.substr(0, 4) + std::string(64, '\x55');
  expect_error(garbage, "corrupt compressed data");
  // A dictionary that declares a billion meshes.
  std::string dict = good;
  dict.replace(dict.size() - 4, 4, std::string("\x00\xCA\x9A\x3B", 4));
  expect_error(dict, "more offsets than the file can hold", 1);
  // A vertex count far beyond what the compressed bytes can hold: refused
  // before anything is allocated for it.
  SMesh liar = square_single();
  std::string huge = serialize_mesh(liar, 4);
  {
    Bytes body;
    body.put(liar.flags);
    body.s += std::string("x") + '\0';
    body.put(static_cast<std::uint64_t>(1) << 40);
    body.put(static_cast<std::uint64_t>(2));
    uLongf len = compressBound(body.s.size());
    std::string z(len, '\0');
    ASSERT_EQ(compress2(reinterpret_cast<Bytef*>(&z[0]), &len, reinterpret_cast<const Bytef*>(body.s.data()),
                        body.s.size(), 9), Z_OK);
    z.resize(len);
    huge = huge.substr(0, 4) + z;
  }
  expect_error(huge, "2^31 - 1");
}

// Fuzz-ish: prefixes and single corrupted bytes of a two-mesh file, read at
// both indices, load or give an InputError; nothing else.
TEST(SerializedShape, EveryTruncationAndByteCorruptionIsAnInputErrorOrLoads) {
  ScratchDir dir;
  const std::string good = serialize_file({square_single(), cube_double()}, 4);
  int refused = 0, loaded = 0;
  auto attempt = [&](const std::string& bytes, int index) {
    dir.write("f.serialized", bytes);
    try {
      scene_with("<shape type=\"serialized\"><string name=\"filename\" value=\"f.serialized\"/>"
                 "<integer name=\"shape_index\" value=\"" + std::to_string(index) + "\"/></shape>",
                 dir.path());
      ++loaded;
    } catch (const InputError&) {
      ++refused;
    }
  };
  for (int index : {0, 1}) {
    for (std::size_t len = 0; len < good.size(); ++len) attempt(good.substr(0, len), index);
    for (std::size_t i = 0; i < good.size(); ++i) {
      std::string bad = good;
      bad[i] = static_cast<char>(bad[i] ^ 0x5A);
      attempt(bad, index);
    }
  }
  std::printf("[SerializedShape fuzz] %zu-byte file, %d variants refused, %d load\n", good.size(), refused, loaded);
  EXPECT_GT(refused, static_cast<int>(good.size()));
}

// ---------------------------------------------------------------------------
// Cylinder
// ---------------------------------------------------------------------------

// Axis from (1, 2, 3) to (1, 2, 5), radius 0.5.
const char* kCylinder = R"(<shape type="cylinder">
    <point name="p0" x="1" y="2" z="3"/><point name="p1" x="1" y="2" z="5"/><float name="radius" value="0.5"/>)";

TEST(CylinderShape, HitsAtAnalyticDistancesWithRadialNormals) {
  ScratchDir dir;
  for (bool flip : {false, true}) {
    auto scene = scene_with(std::string(kCylinder) + "<boolean name=\"flip_normals\" value=\"" + (flip ? "true" : "false") +
                                "\"/></shape>",
                            dir.path());
    const double sign = flip ? -1 : 1;
    const Vec3 c0(1, 2, 3);
    double max_err = 0;
    SurfaceInteraction si;
    // Straight in along -x: enters at x = 1.5 after 2.5 m.
    Ray r;
    r.o = Vec3(4, 2, 4);
    r.d = Vec3(-1, 0, 0);
    ASSERT_TRUE(scene->intersect(r, &si));
    EXPECT_NEAR(si.t, 2.5, 1e-12);
    EXPECT_LT((si.ng - sign * Vec3(1, 0, 0)).norm(), 1e-12);
    EXPECT_LT((si.sh.n - sign * Vec3(1, 0, 0)).norm(), 1e-12);
    EXPECT_NEAR(si.uv.y(), 0.5, 1e-12);
    // Oblique entries at chosen points (phi, z): the entry point of a ray
    // coming from outside (d . n < 0) is its first hit on the convex tube.
    for (const auto& [phi, z, out] : {std::tuple<double, double, Vec3>{0.7, 0.6, Vec3(0.9, 0.8, 0.3)},
                                      {2.9, 1.7, Vec3(-1, 0.1, -0.4)},
                                      {4.4, 0.05, Vec3(-0.4, -1, 0.7)}}) {
      const Vec3 n(std::cos(phi), std::sin(phi), 0);
      ASSERT_GT(out.normalized().dot(n), 0.2);
      const Vec3 target = c0 + 0.5 * n + Vec3(0, 0, z);
      ASSERT_TRUE(scene->intersect(ray_to(target, out, 1.75), &si)) << phi;
      max_err = std::max({max_err, (si.p - target).norm(), std::abs(si.t - 1.75), (si.ng - sign * n).norm()});
      EXPECT_NEAR(si.t, 1.75, 1e-12);
      EXPECT_LT((si.p - target).norm(), 1e-12);
      EXPECT_LT((si.ng - sign * n).norm(), 1e-12);
      EXPECT_NEAR(si.uv.y(), z / 2, 1e-12);
    }
    // From the axis outward: the inside of the wall, 0.5 m away.
    r.o = Vec3(1, 2, 4);
    r.d = Vec3(0, 1, 0);
    ASSERT_TRUE(scene->intersect(r, &si));
    EXPECT_NEAR(si.t, 0.5, 1e-12);
    EXPECT_LT((si.p - Vec3(1, 2.5, 4)).norm(), 1e-12);
    EXPECT_LT((si.ng - sign * Vec3(0, 1, 0)).norm(), 1e-12) << "normals point away from the axis even seen from inside";
    // In through the open top end, onto the inner wall: d = (0, 0.2, -1)
    // reaches y = 2.5 after 2.5 units of z, at z = 4.5.
    r.o = Vec3(1, 2, 7);
    r.d = Vec3(0, 0.2, -1).normalized();
    ASSERT_TRUE(scene->intersect(r, &si));
    EXPECT_LT((si.p - Vec3(1, 2.5, 4.5)).norm(), 1e-12);
    EXPECT_NEAR(si.t, 2.5 * std::sqrt(1.04), 1e-12);
    // Misses: along the axis (no caps), parallel to it outside, past the ends.
    r.o = Vec3(1, 2, 0);
    r.d = Vec3(0, 0, 1);
    EXPECT_FALSE(scene->intersect(r, &si)) << "a ray along the axis passes through the open tube";
    r.o = Vec3(1.6, 2, 0);
    EXPECT_FALSE(scene->intersect(r, &si));
    r.o = Vec3(4, 2, 5.01);
    r.d = Vec3(-1, 0, 0);
    EXPECT_FALSE(scene->intersect(r, &si)) << "above the top end";
    r.o = Vec3(4, 2, 2.99);
    EXPECT_FALSE(scene->intersect(r, &si)) << "below the bottom end";
    r.o = Vec3(4, 2.51, 4);
    EXPECT_FALSE(scene->intersect(r, &si)) << "beside the tube";
    // Occlusion agrees.
    Ray seg;
    seg.o = Vec3(4, 2, 4);
    seg.d = Vec3(-1, 0, 0);
    seg.tmax = 2.4;
    EXPECT_FALSE(scene->occluded(seg));
    seg.tmax = 2.6;
    EXPECT_TRUE(scene->occluded(seg));
    std::printf("[CylinderShape flip=%d] oblique hits: max error %.3g\n", flip, max_err);
    const Shape& s = *scene->shapes()[0];
    EXPECT_NEAR(s.area(), 2 * kPi * 0.5 * 2, 1e-12);
    for (const Vec2& u : {Vec2(0.1, 0.2), Vec2(0.9, 0.75), Vec2(0.5, 0.0)}) {
      const AreaSample a = s.sample_area(u);
      const Vec3 radial = a.p - Vec3(1, 2, a.p.z());
      EXPECT_NEAR(radial.norm(), 0.5, 1e-12);
      EXPECT_NEAR(a.p.z(), 3 + 2 * u.x(), 1e-12);
      EXPECT_LT((a.n - sign * radial.normalized()).norm(), 1e-12);
      EXPECT_NEAR(a.pdf, 1 / s.area(), 1e-15);
    }
  }
}

TEST(CylinderShape, ToWorldMovesItAndMustKeepItCircular) {
  ScratchDir dir;
  // Default axis (0,0,0)-(0,0,1), radius 1; scale 0.5, rotate +90 deg about x
  // (z -> -y), translate y by 1: axis (0,1,0)-(0,0.5,0), radius 0.5.
  auto scene = scene_with(R"(<shape type="cylinder"><transform name="to_world"><scale value="0.5"/>
      <rotate x="1" angle="90"/><translate y="1"/></transform></shape>)",
                          dir.path());
  Ray r;
  r.o = Vec3(2, 0.75, 0);
  r.d = Vec3(-1, 0, 0);
  SurfaceInteraction si;
  ASSERT_TRUE(scene->intersect(r, &si));
  EXPECT_NEAR(si.t, 1.5, 1e-12);
  EXPECT_LT((si.ng - Vec3(1, 0, 0)).norm(), 1e-12);
  EXPECT_NEAR(si.uv.y(), 0.5, 1e-12);
  r.o = Vec3(2, 1.05, 0);
  EXPECT_FALSE(scene->intersect(r, &si)) << "beyond the end at y = 1";
  // A scale along the axis stretches it: length 3.
  auto tall = scene_with(R"(<shape type="cylinder"><transform name="to_world"><scale z="3"/></transform></shape>)", dir.path());
  r.o = Vec3(2, 0, 2.5);
  ASSERT_TRUE(tall->intersect(r, &si));
  EXPECT_NEAR(si.t, 1, 1e-12);
  EXPECT_NEAR(si.uv.y(), 2.5 / 3, 1e-12);
  // A scale across it would make it elliptic.
  EXPECT_THROW(scene_with(R"(<shape type="cylinder"><transform name="to_world"><scale x="2"/></transform></shape>)", dir.path()),
               InputError);
  EXPECT_THROW(scene_with(R"(<shape type="cylinder"><float name="radius" value="0"/></shape>)", dir.path()), InputError);
  EXPECT_THROW(scene_with(R"(<shape type="cylinder"><point name="p1" x="0" y="0" z="0"/></shape>)", dir.path()), InputError);
}

// Packets (the aov integrator traces 16-ray packets through Embree's user
// geometry callback): every pixel that hits lies on the tube.
TEST(CylinderShape, PacketTracedAovHitsLieOnTheSurface) {
  const std::string xml = R"(<scene version="3.0.0">
  <integrator type="aov"/>
  <sensor type="perspective">
    <float name="fov" value="50"/>
    <transform name="to_world"><lookat origin="2.5, 1.2, 3.7" target="1, 2, 4" up="0, 0, 1"/></transform>
    <film type="hdrfilm"><integer name="width" value="96"/><integer name="height" value="72"/></film>
  </sensor>
  )" + std::string(kCylinder) + "</shape>\n</scene>\n";
  auto scene = build_scene(*scenes::load_scene_string(xml, "."), SceneOptions{});
  RenderOptions opts;
  opts.threads = 2;
  opts.progress = false;
  opts.quiet = true;
  const ImageBuffer aov = render_with(*scene, *make_aov(true), opts).image;
  const int cs = aov.channel("shape_id"), cx = aov.channel("position.X");
  ASSERT_GE(cs, 0);
  ASSERT_GE(cx, 0);
  std::size_t hits = 0;
  double max_err = 0;
  for (int i = 0; i < aov.height; ++i)
    for (int j = 0; j < aov.width; ++j) {
      if (aov.at(cs, j, i) < 0) continue;
      ++hits;
      const Vec3 p(aov.at(cx, j, i), aov.at(cx + 1, j, i), aov.at(cx + 2, j, i));
      max_err = std::max(max_err, std::abs(std::hypot(p.x() - 1, p.y() - 2) - 0.5));
      EXPECT_GE(p.z(), 3 - 1e-12);
      EXPECT_LE(p.z(), 5 + 1e-12);
    }
  std::printf("[CylinderShape aov] %zu of %d pixels hit; max |distance to axis - r| = %.3g m\n", hits,
              aov.width * aov.height, max_err);
  EXPECT_GT(hits, 500u);
  EXPECT_LT(hits, static_cast<std::size_t>(aov.width * aov.height));
  EXPECT_LT(max_err, 1e-12);
}

}  // namespace
}  // namespace lfsim::render
