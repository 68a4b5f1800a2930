// Light slab files and novel-view camera files (slab.h; docs/lightfield.md).
#include "lfsim/formats/slab.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

#include <tbb/parallel_for.h>

#include "json_reader.h"
#include "lfsim/core/error.h"

namespace lfsim::formats {
namespace {

namespace fs = std::filesystem;
using detail::JsonReader;

constexpr const char* kFormat = "lfsim-slab";
constexpr int kVersion = 1;
constexpr std::size_t kPrefix = 16;  // magic + header length

std::uint64_t align_up(std::uint64_t x) { return (x + kSlabAlignment - 1) / kSlabAlignment * kSlabAlignment; }

Json block_json(const SlabBlock& b) { return Json{{"offset", b.offset}, {"bytes", b.bytes}}; }

SlabBlock read_block(const JsonReader& r, const Json& j, const std::string& path) {
  r.object(j, path);
  SlabBlock b;
  for (const char* key : {"offset", "bytes"}) {
    const Json& v = r.at(j, path, key);
    if (!v.is_number_unsigned() && !(v.is_number_integer() && v.get<long long>() >= 0))
      r.fail(JsonReader::at_key(path, key), "a non-negative integer (bytes)");
    (std::strcmp(key, "offset") == 0 ? b.offset : b.bytes) = v.get<std::uint64_t>();
  }
  return b;
}

Vec3 unit(const JsonReader& r, const Json& j, const std::string& path, const std::string& key) {
  const Vec3 v = r.vec3(r.at(j, path, key), JsonReader::at_key(path, key));
  if (std::abs(v.norm() - 1) > 1e-9) r.fail(JsonReader::at_key(path, key), "a unit vector");
  return v;
}

}  // namespace

Json to_json(const SlabHeader& h) {
  using detail::to_json;
  Json planes{{"origin", to_json(h.planes.origin)},
              {"s_axis", to_json(h.planes.s_axis)},
              {"t_axis", to_json(h.planes.t_axis)},
              {"normal", to_json(h.planes.normal)},
              {"focal_depth", h.planes.focal_depth},
              {"focal_depth_source", h.planes.focal_depth_source},
              {"depth_range", h.planes.depth_range
                                  ? Json::array({(*h.planes.depth_range)[0], (*h.planes.depth_range)[1]})
                                  : Json(nullptr)}};
  Json views = Json::array();
  for (const SlabView& v : h.views) {
    views.push_back(Json{{"name", v.name},
                         {"camera", lfsim::to_json(v.camera)},
                         {"T_world_cam", lfsim::to_json(Mat4(v.T_world_cam.matrix()))},
                         {"st", to_json(v.st)},
                         {"off_plane_m", v.off_plane_m},
                         {"flipped", v.flipped},
                         {"facet", v.facet},
                         {"pixels", block_json(v.pixels)},
                         {"depth", v.depth ? block_json(*v.depth) : Json(nullptr)}});
  }
  Json grid = nullptr;
  if (h.grid) grid = Json{{"rows", h.grid->rows}, {"columns", h.grid->columns}, {"s", h.grid->s}, {"t", h.grid->t},
                          {"index", h.grid->index}};
  const SlabProvenance& p = h.provenance;
  Json build{{"input", p.input},     {"input_type", p.input_type}, {"poses", p.poses},
             {"gate", p.gate.is_null() ? Json::object() : p.gate},       {"forced", p.forced},
             {"notes", p.notes},     {"lfsim_version", p.lfsim_version}};
  return Json{{"format", kFormat}, {"version", kVersion}, {"planes", planes},
              {"grid", grid},      {"build", build},      {"views", views}};
}

SlabHeader slab_header_from_json(const Json& j, const std::string& file) {
  const JsonReader r(file);
  r.header(j, kFormat, kVersion);
  SlabHeader h;
  const Json& pl = r.at(j, "", "planes");
  r.object(pl, "planes");
  h.planes.origin = r.vec3(r.at(pl, "planes", "origin"), "planes.origin");
  h.planes.s_axis = unit(r, pl, "planes", "s_axis");
  h.planes.t_axis = unit(r, pl, "planes", "t_axis");
  h.planes.normal = unit(r, pl, "planes", "normal");
  if (std::abs(h.planes.s_axis.dot(h.planes.t_axis)) > 1e-9 ||
      (h.planes.s_axis.cross(h.planes.t_axis) - h.planes.normal).norm() > 1e-9)
    r.fail("planes", "s_axis, t_axis orthogonal and normal = s_axis x t_axis");
  h.planes.focal_depth = r.number_at(pl, "planes", "focal_depth");
  if (!(h.planes.focal_depth > 0)) r.fail("planes.focal_depth", "a positive depth (metres)");
  h.planes.focal_depth_source = r.string_at(pl, "planes", "focal_depth_source");
  if (const Json* dr = r.find_value(pl, "planes", "depth_range")) {
    const Vec2 d = r.vec2(*dr, "planes.depth_range");
    if (!(d[0] > 0 && d[1] > d[0])) r.fail("planes.depth_range", "[near, far] with 0 < near < far");
    h.planes.depth_range = std::array<double, 2>{d[0], d[1]};
  }
  const Json& vs = r.array(r.at(j, "", "views"), "views");
  if (vs.empty()) r.fail("views", "at least one view");
  for (std::size_t i = 0; i < vs.size(); ++i) {
    const std::string p = JsonReader::at_index("views", i);
    const Json& v = vs[i];
    r.object(v, p);
    SlabView sv;
    sv.name = r.string_at(v, p, "name");
    sv.camera = r.camera(r.at(v, p, "camera"), JsonReader::at_key(p, "camera"));
    sv.T_world_cam = r.pose(r.at(v, p, "T_world_cam"), JsonReader::at_key(p, "T_world_cam"));
    sv.st = r.vec2(r.at(v, p, "st"), JsonReader::at_key(p, "st"));
    sv.off_plane_m = r.number_at(v, p, "off_plane_m");
    sv.flipped = r.boolean_at(v, p, "flipped");
    sv.facet = r.integer_at(v, p, "facet", -1, 1 << 20);
    sv.pixels = read_block(r, r.at(v, p, "pixels"), JsonReader::at_key(p, "pixels"));
    const std::uint64_t expected = std::uint64_t(sv.camera.width) * sv.camera.height * 4;
    if (sv.pixels.bytes != expected)
      r.fail(JsonReader::at_key(p, "pixels.bytes"), std::to_string(expected) + " (width * height * 4)");
    if (const Json* d = r.find_value(v, p, "depth")) {
      sv.depth = read_block(r, *d, JsonReader::at_key(p, "depth"));
      if (sv.depth->bytes != expected)
        r.fail(JsonReader::at_key(p, "depth.bytes"), std::to_string(expected) + " (width * height * 4)");
    }
    h.views.push_back(std::move(sv));
  }
  if (const Json* g = r.find_value(j, "", "grid")) {
    SlabGrid grid;
    grid.rows = r.integer_at(*g, "grid", "rows", 1, 1 << 16);
    grid.columns = r.integer_at(*g, "grid", "columns", 1, 1 << 16);
    auto numbers = [&](const char* key, int n) {
      const std::string p = JsonReader::at_key("grid", key);
      const Json& a = r.array(r.at(*g, "grid", key), p);
      if (static_cast<int>(a.size()) != n) r.fail(p, std::to_string(n) + " numbers");
      std::vector<double> out;
      for (std::size_t k = 0; k < a.size(); ++k) {
        out.push_back(r.number(a[k], JsonReader::at_index(p, k)));
        if (k > 0 && !(out[k] > out[k - 1])) r.fail(JsonReader::at_index(p, k), "increasing values");
      }
      return out;
    };
    grid.s = numbers("s", grid.columns);
    grid.t = numbers("t", grid.rows);
    const Json& idx = r.array(r.at(*g, "grid", "index"), "grid.index");
    if (idx.size() != std::size_t(grid.rows) * grid.columns)
      r.fail("grid.index", std::to_string(grid.rows * grid.columns) + " view indices (rows * columns)");
    std::vector<bool> seen(h.views.size(), false);
    std::size_t placed = 0;
    for (std::size_t k = 0; k < idx.size(); ++k) {
      const int v = r.integer(idx[k], JsonReader::at_index("grid.index", k), -1, long(h.views.size()) - 1);
      grid.index.push_back(v);
      if (v < 0) continue;  // a hole: no view at this lattice point
      if (seen[v]) r.fail(JsonReader::at_index("grid.index", k), "each view at most once");
      seen[v] = true;
      ++placed;
    }
    if (placed != h.views.size()) r.fail("grid.index", "every view at one lattice point (-1 for a hole)");
    h.grid = std::move(grid);
  }
  const Json& b = r.at(j, "", "build");
  r.object(b, "build");
  h.provenance.input = r.string_at(b, "build", "input");
  h.provenance.input_type = r.string_at(b, "build", "input_type");
  h.provenance.poses = r.string_at(b, "build", "poses");
  h.provenance.gate = r.at(b, "build", "gate");
  r.object(h.provenance.gate, "build.gate");
  h.provenance.forced = r.boolean_at(b, "build", "forced");
  const Json& notes = r.array(r.at(b, "build", "notes"), "build.notes");
  for (std::size_t k = 0; k < notes.size(); ++k)
    h.provenance.notes.push_back(r.string(notes[k], JsonReader::at_index("build.notes", k)));
  h.provenance.lfsim_version = r.string_at(b, "build", "lfsim_version");
  return h;
}

std::uint64_t layout_slab(SlabHeader& h, const std::vector<bool>& has_depth) {
  LFSIM_CHECK_EQ(has_depth.size(), h.views.size());
  for (std::size_t i = 0; i < h.views.size(); ++i) {
    h.views[i].pixels = {0, 0};
    h.views[i].depth = has_depth[i] ? std::optional<SlabBlock>(SlabBlock{0, 0}) : std::nullopt;
  }
  // Offsets take at most 20 digits each: reserve room for them all.
  // The planes and provenance may change in finish(): 4 KiB of slack.
  const std::uint64_t reserve = to_json(h).dump().size() + 2 * 2 * 21 * h.views.size() + 4096;
  std::uint64_t at = align_up(kPrefix + reserve), end = at;
  for (std::size_t i = 0; i < h.views.size(); ++i) {
    const std::uint64_t bytes = std::uint64_t(h.views[i].camera.width) * h.views[i].camera.height * 4;
    h.views[i].pixels = {at, bytes};
    end = at + bytes;
    at = align_up(end);
    if (has_depth[i]) {
      h.views[i].depth = SlabBlock{at, bytes};
      end = at + bytes;
      at = align_up(end);
    }
  }
  return end;  // no padding after the last block: a shortened file is detected
}

void write_slab(const fs::path& path, SlabHeader h, const std::vector<bool>& has_depth, const SlabFill& fill,
                const SlabFinish& finish) {
  const std::uint64_t total = layout_slab(h, has_depth);
  const std::uint64_t header_room = h.views.front().pixels.offset - kPrefix;

  const fs::path tmp = path.string() + ".partial";
  const int fd = ::open(tmp.c_str(), O_RDWR | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) throw InputError(path.string() + ": cannot write (" + std::strerror(errno) + ")");
  struct Cleanup {
    int fd;
    fs::path tmp;
    void* map = MAP_FAILED;
    std::uint64_t size = 0;
    bool done = false;
    ~Cleanup() {
      if (map != MAP_FAILED) ::munmap(map, size);
      if (fd >= 0) ::close(fd);
      if (!done) {
        std::error_code ec;
        fs::remove(tmp, ec);
      }
    }
  } guard{fd, tmp};
  // Reserve the blocks on disk first: a full disk is an error here, not a
  // SIGBUS while the pixels are written through the mapping.
  if (const int e = ::posix_fallocate(fd, 0, static_cast<off_t>(total)); e != 0)
    throw InputError(path.string() + ": cannot reserve " + std::to_string(total) + " bytes (" + std::strerror(e) + ")");
  void* map = ::mmap(nullptr, total, PROT_READ | PROT_WRITE, MAP_SHARED, fd, 0);
  if (map == MAP_FAILED) throw InputError(path.string() + ": cannot map for writing (" + std::strerror(errno) + ")");
  guard.map = map;
  guard.size = total;
  auto* base = static_cast<std::uint8_t*>(map);
  tbb::parallel_for(std::size_t(0), h.views.size(), [&](std::size_t i) {
    const SlabView& v = h.views[i];
    fill(i, base + v.pixels.offset, v.depth ? reinterpret_cast<float*>(base + v.depth->offset) : nullptr);
  });
  if (finish) {
    const std::vector<SlabView> views = h.views;
    finish(h, base);
    LFSIM_CHECK_EQ(h.views.size(), views.size());
    h.views = views;
  }
  std::string text = to_json(h).dump();
  if (text.size() > header_room)
    throw InternalError(path.string() + ": the slab header grew past its reserved room");
  text.resize(header_room, ' ');  // JSON allows trailing whitespace
  std::memcpy(base, kSlabMagic, 8);
  const std::uint64_t n = text.size();
  for (int k = 0; k < 8; ++k) base[8 + k] = static_cast<std::uint8_t>(n >> (8 * k));
  std::memcpy(base + kPrefix, text.data(), text.size());
  if (::msync(map, total, MS_SYNC) != 0)
    throw InputError(path.string() + ": cannot write (" + std::strerror(errno) + ")");
  ::munmap(map, total);
  guard.map = MAP_FAILED;
  ::close(fd);
  guard.fd = -1;
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw InputError(path.string() + ": cannot write (" + ec.message() + ")");
  guard.done = true;
}

std::shared_ptr<const MappedSlab> MappedSlab::open(const fs::path& path) {
  const std::string file = path.string();
  std::error_code ec;
  if (fs::is_directory(path, ec)) throw InputError(file + ": is a folder, expected a light slab file (lfsim lightfield build -o)");
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) throw InputError(file + ": cannot open (" + std::strerror(errno) + ")");
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    ::close(fd);
    throw InputError(file + ": cannot read (" + std::strerror(errno) + ")");
  }
  const std::uint64_t size = static_cast<std::uint64_t>(st.st_size);
  if (size < kPrefix) {
    ::close(fd);
    throw InputError(file + ": not a light slab (" + std::to_string(size) + " bytes, shorter than the 16-byte prefix)");
  }
  void* map = ::mmap(nullptr, size, PROT_READ, MAP_SHARED, fd, 0);
  ::close(fd);
  if (map == MAP_FAILED) throw InputError(file + ": cannot map (" + std::strerror(errno) + ")");
  std::shared_ptr<MappedSlab> s(new MappedSlab());
  s->path_ = path;
  s->base_ = static_cast<const std::uint8_t*>(map);
  s->size_ = size;
  if (std::memcmp(s->base_, kSlabMagic, 8) != 0)
    throw InputError(file + ": not a light slab (the file does not start with the magic \"LFSLAB\\r\\n\")");
  std::uint64_t n = 0;
  for (int k = 0; k < 8; ++k) n |= std::uint64_t(s->base_[8 + k]) << (8 * k);
  if (n > size - kPrefix)
    throw InputError(file + ": header length " + std::to_string(n) + " runs past the end of the file (" +
                     std::to_string(size) + " bytes): truncated?");
  Json j;
  try {
    j = Json::parse(reinterpret_cast<const char*>(s->base_ + kPrefix),
                    reinterpret_cast<const char*>(s->base_ + kPrefix + n));
  } catch (const Json::exception& e) {
    throw InputError(file + ": header: not valid JSON (" + e.what() + ")");
  }
  s->header_ = slab_header_from_json(j, file);
  const JsonReader r(file);
  for (std::size_t i = 0; i < s->header_.views.size(); ++i) {
    const SlabView& v = s->header_.views[i];
    auto check = [&](const SlabBlock& b, const char* what) {
      const std::string p = JsonReader::at_key(JsonReader::at_index("views", i), what);
      if (b.offset % kSlabAlignment != 0 || b.offset < kPrefix + n)
        r.fail(p + ".offset", "a 64-byte aligned offset after the header");
      if (b.offset > size || b.bytes > size - b.offset)
        r.fail(p, "a block inside the file (it ends at byte " + std::to_string(b.offset + b.bytes) +
                      ", the file has " + std::to_string(size) + "): truncated?");
    };
    check(v.pixels, "pixels");
    if (v.depth) check(*v.depth, "depth");
  }
  return s;
}

MappedSlab::~MappedSlab() {
  if (base_) ::munmap(const_cast<std::uint8_t*>(base_), size_);
}

const std::uint8_t* MappedSlab::pixels(std::size_t view) const { return base_ + header_.views.at(view).pixels.offset; }

const float* MappedSlab::depth(std::size_t view) const {
  const SlabView& v = header_.views.at(view);
  return v.depth ? reinterpret_cast<const float*>(base_ + v.depth->offset) : nullptr;
}

NovelCameras read_novel_cameras(const fs::path& path) {
  const std::string file = path.string();
  const Json j = read_json_file(path);
  const JsonReader r(file);
  r.header(j, "lfsim-camera", 1);
  NovelCameras out;
  if (const Json* views = r.find(j, "", "views")) {
    if (r.find(j, "", "camera") || r.find(j, "", "T_world_cam"))
      r.fail("", "either \"camera\" and \"T_world_cam\" (one view) or \"views\" (a list), not both");
    out.list = true;
    const Json& a = r.array(*views, "views");
    if (a.empty()) r.fail("views", "at least one view");
    for (std::size_t i = 0; i < a.size(); ++i) {
      const std::string p = JsonReader::at_index("views", i);
      r.object(a[i], p);
      NovelCamera c;
      c.name = r.string_at(a[i], p, "name");
      if (c.name.empty() || c.name.find_first_of("/\\") != std::string::npos || c.name == "." || c.name == "..")
        r.fail(JsonReader::at_key(p, "name"), "a file name without folders");
      for (const NovelCamera& o : out.views)
        if (o.name == c.name) r.fail(JsonReader::at_key(p, "name"), "a name no other view has (\"" + c.name + "\" repeats)");
      c.camera = r.camera(r.at(a[i], p, "camera"), JsonReader::at_key(p, "camera"));
      c.T_world_cam = r.pose(r.at(a[i], p, "T_world_cam"), JsonReader::at_key(p, "T_world_cam"));
      out.views.push_back(std::move(c));
    }
  } else {
    NovelCamera c;
    c.camera = r.camera(r.at(j, "", "camera"), "camera");
    c.T_world_cam = r.pose(r.at(j, "", "T_world_cam"), "T_world_cam");
    out.views.push_back(std::move(c));
  }
  return out;
}

Json to_json(const NovelCameras& cams) {
  auto one = [](const NovelCamera& c) {
    return Json{{"camera", lfsim::to_json(c.camera)}, {"T_world_cam", lfsim::to_json(Mat4(c.T_world_cam.matrix()))}};
  };
  Json j{{"format", "lfsim-camera"}, {"version", 1}};
  if (!cams.list) {
    LFSIM_CHECK_EQ(cams.views.size(), 1u);
    j.update(one(cams.views[0]));
    return j;
  }
  Json views = Json::array();
  for (const NovelCamera& c : cams.views) {
    Json v = one(c);
    v["name"] = c.name;
    views.push_back(v);
  }
  j["views"] = views;
  return j;
}

void write_novel_cameras(const fs::path& path, const NovelCameras& cams) { write_json_file_atomic(path, to_json(cams)); }

}  // namespace lfsim::formats
