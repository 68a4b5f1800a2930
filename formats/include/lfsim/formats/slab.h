// Light slab files (format "lfsim-slab", version 1; docs/lightfield.md) and
// the novel-view camera files of `lfsim lightfield render` (format
// "lfsim-camera"). One reader, one writer each.
//
// A slab file is:
//   bytes 0..7    magic "LFSLAB\r\n" (catches text-mode and truncated copies)
//   bytes 8..15   header length H, unsigned 64-bit little-endian
//   bytes 16..    H bytes of JSON (the header below)
//   then blocks, each at an offset the header gives, 64-byte aligned: per view
//   its pixels (RGBA 8 bit, row-major, sRGB-encoded colour, alpha 255 where
//   the view has data and 0 where it is masked) and optionally its depth
//   (float32 little-endian, z in the view's camera frame, 0 = unknown).
// The reader memory-maps the file: opening it costs the header's parse, not
// the pixels' size. Every offset and size is checked against the file.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "lfsim/core/camera.h"
#include "lfsim/core/json.h"
#include "lfsim/core/transform.h"

namespace lfsim::formats {

// The two planes of the slab. The camera plane (st) passes through `origin`
// with orthonormal in-plane axes s_axis, t_axis and normal = s_axis x t_axis,
// pointing towards the scene; the focal plane (uv) is the parallel plane at
// origin + focal_depth * normal, with the same axes.
struct SlabPlanes {
  Vec3 origin = Vec3::Zero();
  Vec3 s_axis = Vec3::UnitX(), t_axis = Vec3::UnitY(), normal = Vec3::UnitZ();
  double focal_depth = 1;
  std::string focal_depth_source;  // "option", "sweep", "input"
  // Scene depth range along the normal from the camera plane (metres), as
  // the input knew it; nullopt when it knew none.
  std::optional<std::array<double, 2>> depth_range;
};

struct SlabBlock {
  std::uint64_t offset = 0, bytes = 0;
};

struct SlabView {
  std::string name;
  CameraModel camera;                  // the view's full model, distortion included
  Rigid3 T_world_cam = Rigid3::Identity();
  Vec2 st = Vec2::Zero();              // the centre's orthogonal projection on the camera plane
  double off_plane_m = 0;              // the centre's signed distance from the camera plane
  bool flipped = false;                // a mirror facet's virtual view: its image is the photo flipped left-right
  int facet = -1;                      // the facet of a mirror-array view, else -1
  SlabBlock pixels;                    // width * height * 4 bytes
  std::optional<SlabBlock> depth;      // width * height * 4 bytes
};

// A regular grid of the views' st positions (rows along t, columns along s):
// index[r * columns + c] is the view at row r and column c, -1 where the
// lattice has a hole (a view absent or held out).
struct SlabGrid {
  int rows = 0, columns = 0;
  std::vector<double> s, t;  // the columns' s and the rows' t, increasing
  std::vector<int> index;
};

// How the slab was made (`lfsim lightfield info`).
struct SlabProvenance {
  std::string input;       // the input folder as given
  std::string input_type;  // "lfsim-dataset", "lfsim-mirror-dataset", "colmap", "hci"
  std::string poses;       // "calibration", "truth", "colmap", "hci"
  Json gate;               // what the gate checked and decided (an object)
  bool forced = false;     // built with --force despite a failed gate
  std::vector<std::string> notes;
  std::string lfsim_version;
};

struct SlabHeader {
  SlabPlanes planes;
  std::vector<SlabView> views;
  std::optional<SlabGrid> grid;
  SlabProvenance provenance;
};

inline constexpr std::size_t kSlabAlignment = 64;
inline constexpr char kSlabMagic[8] = {'L', 'F', 'S', 'L', 'A', 'B', '\r', '\n'};

Json to_json(const SlabHeader& header);
// Throws InputError naming `file` and the key path.
SlabHeader slab_header_from_json(const Json& j, const std::string& file);

// Assigns every view's block offsets (pixels, and depth where has_depth[i]),
// 64-byte aligned after the header, and returns the file's total size. The
// header's JSON length depends on the offsets, so they are laid out after a
// header of fixed, padded length.
std::uint64_t layout_slab(SlabHeader& header, const std::vector<bool>& has_depth);

// Writes a slab: the header, then fill(view, pixels, depth) for each view with
// pointers into the mapped output (depth null when the view has none). The
// file is written under a temporary name and renamed when complete: a failed
// or interrupted build leaves nothing behind.
// fill may run concurrently for different views. finish (optional) runs
// after every view is filled and may change the planes and the provenance
// (not the views) before the header is written, e.g. to set a focal depth
// found from the pixels; it gets the mapped file's start.
using SlabFill = std::function<void(std::size_t view, std::uint8_t* rgba, float* depth)>;
using SlabFinish = std::function<void(SlabHeader& header, const std::uint8_t* base)>;
void write_slab(const std::filesystem::path& path, SlabHeader header, const std::vector<bool>& has_depth,
                const SlabFill& fill, const SlabFinish& finish = nullptr);

// A slab opened read-only through mmap.
class MappedSlab {
 public:
  // Throws InputError naming the file and what is wrong (magic, header,
  // keys, blocks outside the file or of the wrong size).
  static std::shared_ptr<const MappedSlab> open(const std::filesystem::path& path);
  ~MappedSlab();
  MappedSlab(const MappedSlab&) = delete;
  MappedSlab& operator=(const MappedSlab&) = delete;

  const SlabHeader& header() const { return header_; }
  const std::filesystem::path& path() const { return path_; }
  std::uint64_t file_bytes() const { return size_; }
  const std::uint8_t* pixels(std::size_t view) const;
  const float* depth(std::size_t view) const;  // nullptr without depth

 private:
  MappedSlab() = default;
  std::filesystem::path path_;
  SlabHeader header_;
  const std::uint8_t* base_ = nullptr;
  std::uint64_t size_ = 0;
};

// A novel-view camera file: {"format": "lfsim-camera", "version": 1,
// "camera": {dataset.json camera form}, "T_world_cam": 4x4} for one view, or
// {"format": "lfsim-camera", "version": 1, "views": [{"name", "camera",
// "T_world_cam"}, ...]} for several (written one image each into a folder).
struct NovelCamera {
  std::string name;  // "" for the single form
  CameraModel camera;
  Rigid3 T_world_cam = Rigid3::Identity();
};
struct NovelCameras {
  bool list = false;  // the "views" form
  std::vector<NovelCamera> views;
};
NovelCameras read_novel_cameras(const std::filesystem::path& path);
Json to_json(const NovelCameras& cameras);
void write_novel_cameras(const std::filesystem::path& path, const NovelCameras& cameras);

}  // namespace lfsim::formats
