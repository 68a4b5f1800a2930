// serialized: one mesh of a Mitsuba .serialized file (zlib-compressed triangle meshes).
static const char* kDoc = R"(serialized  (shape)
  filename      string     .serialized file                                       required
  shape_index   integer    which mesh of the file (0 = the first)                  default 0
  to_world      transform  placement                                              default identity
  face_normals  boolean    flat shading: ignore the file's vertex normals         default false
  flip_normals  boolean    swap front and back (geometric and shading normals)    default false
  (nested)      bsdf, emitter (area)
Format (little endian): per mesh an uncompressed uint16 0x041C and uint16 version (3 or 4),
then a zlib stream: uint32 flags (0x1 normals, 0x2 uvs, 0x8 colours (read past), 0x10 face
normals, 0x1000 single / 0x2000 double precision), a NUL-terminated name (version 4 only),
uint64 vertex and triangle counts, positions, normals, uvs, colours, uint32 indices. The file
ends with the offsets of its meshes (uint64 each in version 4, uint32 in version 3) and their
uint32 count, read for shape_index > 0. Without normals (and without face normals), smooth
normals are computed as Mitsuba 3 does (angle-weighted).
Example: <shape type="serialized"><string name="filename" value="scene.serialized"/><integer name="shape_index" value="2"/></shape>)";

#include <zlib.h>

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include "common.h"
#include "lfsim/render/internal/mesh_readers.h"

#include "lfsim/core/error.h"

namespace lfsim::render {
namespace {

constexpr std::uint16_t kFormat = 0x041C;
constexpr std::uint32_t kHasNormals = 0x0001, kHasUvs = 0x0002, kHasTangents = 0x0004, kHasColors = 0x0008,
                        kFaceNormals = 0x0010, kSingle = 0x1000, kDouble = 0x2000;

// A problem with the file's contents; the plugin adds the file and the
// parameter it came from.
struct SerializedError {
  std::string what;
  bool shape_index = false;  // the error is the shape_index parameter's
};
[[noreturn]] void fail(const std::string& what, bool shape_index = false) { throw SerializedError{what, shape_index}; }

std::string hex(unsigned v) {
  char buf[16];
  std::snprintf(buf, sizeof buf, "0x%04X", v);
  return buf;
}

template <typename T>
T load_le(const unsigned char* p) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, p, sizeof(T));
  const std::uint16_t one = 1;
  unsigned char first;
  std::memcpy(&first, &one, 1);
  if (first != 1) std::reverse(b, b + sizeof(T));
  T v;
  std::memcpy(&v, b, sizeof(T));
  return v;
}

// RAII zlib inflate over one mesh's compressed stream, read on demand: the
// stream's length is not stored, only what it holds.
class Inflater {
 public:
  Inflater(const unsigned char* data, std::size_t size) {
    std::memset(&z_, 0, sizeof z_);
    if (inflateInit(&z_) != Z_OK) fail("zlib cannot be initialised");
    z_.next_in = const_cast<unsigned char*>(data);
    z_.avail_in = static_cast<uInt>(std::min<std::size_t>(size, std::numeric_limits<uInt>::max()));
    rest_ = size - z_.avail_in;
  }
  ~Inflater() { inflateEnd(&z_); }
  Inflater(const Inflater&) = delete;
  Inflater& operator=(const Inflater&) = delete;

  std::uint64_t produced() const { return z_.total_out; }

  void read(void* dst, std::size_t n, const std::string& what) {
    auto* out = static_cast<unsigned char*>(dst);
    while (n > 0) {
      if (z_.avail_in == 0 && rest_ > 0) {
        const std::size_t take = std::min<std::size_t>(rest_, std::numeric_limits<uInt>::max());
        z_.avail_in = static_cast<uInt>(take);
        rest_ -= take;
      }
      z_.next_out = out;
      z_.avail_out = static_cast<uInt>(std::min<std::size_t>(n, 1u << 30));
      const uInt asked = z_.avail_out;
      const int rc = inflate(&z_, Z_NO_FLUSH);
      const std::size_t got = asked - z_.avail_out;
      out += got;
      n -= got;
      if (n == 0) break;
      if (rc == Z_STREAM_END)
        fail("the compressed data of the mesh ends (after " + std::to_string(z_.total_out) +
             " uncompressed bytes) before " + what);
      if (rc == Z_DATA_ERROR || rc == Z_NEED_DICT)
        fail("corrupt compressed data while reading " + what + " (zlib: " + (z_.msg ? z_.msg : "data error") + ")");
      if (rc == Z_MEM_ERROR) fail("zlib ran out of memory");
      if (rc == Z_BUF_ERROR && z_.avail_in == 0 && rest_ == 0)
        fail("the file ends inside the compressed data of the mesh, before " + what);
      if (rc != Z_OK && got == 0) fail("the compressed data of the mesh stops before " + what);
    }
  }
  template <typename T>
  T get(const std::string& what) {
    unsigned char b[sizeof(T)];
    read(b, sizeof(T), what);
    return load_le<T>(b);
  }

 private:
  z_stream z_;
  std::size_t rest_ = 0;
};

// Reads `count` values (float or double in the file) in chunks, so that a
// huge count in a broken file fails when the data run out rather than
// allocating for it first.
template <typename Out>
void read_reals(Inflater& z, bool dbl, std::uint64_t count, const std::string& what, Out out) {
  constexpr std::size_t kChunk = 1 << 14;
  std::vector<unsigned char> buf;
  const std::size_t sz = dbl ? 8 : 4;
  for (std::uint64_t done = 0; done < count;) {
    const std::size_t k = static_cast<std::size_t>(std::min<std::uint64_t>(kChunk, count - done));
    buf.resize(k * sz);
    z.read(buf.data(), buf.size(), what);
    for (std::size_t i = 0; i < k; ++i)
      out(done + i, dbl ? load_le<double>(&buf[i * 8]) : static_cast<double>(load_le<float>(&buf[i * 4])));
    done += k;
  }
}

MeshData read_serialized(const std::string& bytes, long long shape_index, bool* file_face_normals) {
  const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
  const std::size_t size = bytes.size();
  if (size < 4) fail("the file has " + std::to_string(size) + " bytes, too few for the 4-byte header");
  const std::uint16_t format = load_le<std::uint16_t>(data), version = load_le<std::uint16_t>(data + 2);
  if (format != kFormat)
    fail("byte 0: file format identifier " + hex(format) + "; expected " + hex(kFormat) + " (a Mitsuba .serialized file)");
  if (version != 3 && version != 4)
    fail("byte 2: file version " + std::to_string(version) + "; expected 3 or 4");
  if (shape_index < 0) fail("shape_index " + std::to_string(shape_index) + " is negative", true);

  std::uint64_t offset = 0;
  if (shape_index > 0) {
    // End-of-file dictionary: one offset per mesh, then their count.
    if (size < 8) fail("the file is too short for the end-of-file dictionary that shape_index > 0 needs");
    const std::uint32_t count = load_le<std::uint32_t>(data + size - 4);
    const std::size_t entry = version == 4 ? 8 : 4;
    if (static_cast<std::uint64_t>(count) * entry > size - 8)
      fail("the end-of-file dictionary declares " + std::to_string(count) +
           " meshes, more offsets than the file can hold (is this a complete .serialized file?)");
    if (static_cast<std::uint64_t>(shape_index) >= count)
      fail("shape_index " + std::to_string(shape_index) + " is out of range: the file holds " + std::to_string(count) +
               " meshes (indices 0.." + std::to_string(static_cast<long long>(count) - 1) + ")",
           true);
    const unsigned char* e = data + size - 4 - entry * (count - static_cast<std::uint64_t>(shape_index));
    offset = version == 4 ? load_le<std::uint64_t>(e) : load_le<std::uint32_t>(e);
    if (offset > size - 4 || load_le<std::uint16_t>(data + offset) != kFormat ||
        load_le<std::uint16_t>(data + offset + 2) != version)
      fail("the end-of-file dictionary puts mesh " + std::to_string(shape_index) + " at byte " + std::to_string(offset) +
           ", where there is no mesh header (" + hex(kFormat) + ", version " + std::to_string(version) + ")");
  }

  const std::size_t compressed = size - static_cast<std::size_t>(offset) - 4;
  Inflater z(data + offset + 4, compressed);
  const std::uint32_t flags = z.get<std::uint32_t>("the mesh flags");
  const std::uint32_t known = kHasNormals | kHasUvs | kHasTangents | kHasColors | kFaceNormals | kSingle | kDouble;
  if (flags & ~known)
    fail("mesh flags " + hex(flags) + " have unknown bits " + hex(flags & ~known) +
         "; expected a combination of 0x0001, 0x0002, 0x0008, 0x0010, 0x1000, 0x2000");
  if ((flags & kSingle) && (flags & kDouble)) fail("mesh flags " + hex(flags) + " ask for both single and double precision");
  const bool dbl = (flags & kDouble) != 0;
  if (version == 4) {
    std::size_t len = 0;
    for (char c = 1; c != 0; ++len) {
      if (len > (1u << 20)) fail("the mesh name is not terminated within 1 MiB");
      c = static_cast<char>(z.get<std::uint8_t>("the end of the mesh name"));
    }
  }
  const std::uint64_t nv = z.get<std::uint64_t>("the vertex count");
  const std::uint64_t nt = z.get<std::uint64_t>("the triangle count");
  if (nv > static_cast<std::uint64_t>(std::numeric_limits<int>::max()) ||
      nt > static_cast<std::uint64_t>(std::numeric_limits<int>::max()))
    fail("the mesh declares " + std::to_string(nv) + " vertices and " + std::to_string(nt) +
         " triangles; lfsim supports at most 2^31 - 1 of each in one mesh");
  // Deflate compresses at most about 1032:1, which bounds what the file can hold.
  const int per_vertex = 3 + ((flags & kHasNormals) ? 3 : 0) + ((flags & kHasUvs) ? 2 : 0) + ((flags & kHasColors) ? 3 : 0);
  const double need = static_cast<double>(nv) * per_vertex * (dbl ? 8 : 4) + static_cast<double>(nt) * 12;
  if (need > 1100.0 * static_cast<double>(compressed) + 4096)
    fail("the mesh declares " + std::to_string(nv) + " vertices and " + std::to_string(nt) + " triangles (" +
         std::to_string(static_cast<unsigned long long>(need)) + " bytes uncompressed), more than the " +
         std::to_string(compressed) + " compressed bytes that follow can hold");

  MeshData m;
  auto grow3 = [](std::vector<Vec3>& v) {
    return [&v](std::uint64_t i, double x) {
      if (i % 3 == 0) v.emplace_back(0, 0, 0);
      v.back()[static_cast<int>(i % 3)] = x;
    };
  };
  read_reals(z, dbl, nv * 3, "the vertex positions", grow3(m.positions));
  if (flags & kHasNormals) read_reals(z, dbl, nv * 3, "the vertex normals", grow3(m.normals));
  if (flags & kHasUvs)
    read_reals(z, dbl, nv * 2, "the texture coordinates", [&](std::uint64_t i, double x) {
      if (i % 2 == 0) m.uvs.emplace_back(0, 0);
      m.uvs.back()[static_cast<int>(i % 2)] = x;
    });
  if (flags & kHasColors) read_reals(z, dbl, nv * 3, "the vertex colours", [](std::uint64_t, double) {});
  constexpr std::size_t kChunk = 1 << 14;
  std::vector<unsigned char> buf;
  for (std::uint64_t done = 0; done < nt;) {
    const std::size_t k = static_cast<std::size_t>(std::min<std::uint64_t>(kChunk, nt - done));
    buf.resize(k * 12);
    z.read(buf.data(), buf.size(), "the triangle indices");
    for (std::size_t i = 0; i < k; ++i) {
      std::array<int, 3> t{};
      for (int c = 0; c < 3; ++c) {
        const std::uint32_t idx = load_le<std::uint32_t>(&buf[12 * i + 4 * c]);
        if (idx >= nv)
          fail("triangle " + std::to_string(done + i) + " refers to vertex " + std::to_string(idx) +
               ", but the mesh has " + std::to_string(nv) + " vertices");
        t[c] = static_cast<int>(idx);
      }
      m.triangles.push_back(t);
    }
    done += k;
  }
  if (m.triangles.empty()) fail("the mesh has no triangles");
  for (const Vec3& p : m.positions)
    if (!p.allFinite()) fail("the mesh has a vertex position that is not finite");
  for (const Vec3& n : m.normals)
    if (!n.allFinite() || n.squaredNorm() == 0) {
      m.normals.clear();  // a zero normal: computed normals throughout
      break;
    }
  *file_face_normals = (flags & kFaceNormals) != 0;
  return m;
}

std::string file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) fail("cannot open the file");
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

}  // namespace

MeshData parse_serialized(const std::string& path, const std::string& bytes, long long shape_index,
                          bool* file_face_normals) {
  try {
    return read_serialized(bytes, shape_index, file_face_normals);
  } catch (const SerializedError& e) {
    throw InputError(SourceLocation{path, 0, 0}, "serialized file: " + e.what);
  }
}

LFSIM_EXPORT_PLUGIN(Shape, "shape", "serialized", kDoc, [](const scenes::SceneNode& n, Builder& b) {
  const std::string file = n.get_filename("filename");
  const long long index = n.get_integer("shape_index", 0);
  check_mesh_file(n, file, "serialized file");
  bool file_face_normals = false;
  MeshData m;
  try {
    m = read_serialized(file_bytes(file), index, &file_face_normals);
  } catch (const SerializedError& e) {
    const scenes::Param* p = n.find(e.shape_index ? "shape_index" : "filename");
    const std::string msg = "serialized file '" + file + "': " + e.what;
    if (p) n.fail(*p, msg);
    n.fail(msg);
  }
  return file_mesh_shape(n, b, std::move(m), file_face_normals);
});

}  // namespace lfsim::render
