// Building a light slab from a posed capture (docs/lightfield.md): the two
// planes, the grid when the views form one, the memory check, the pixels.
#pragma once

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "lfsim/formats/slab.h"
#include "lfsim/lightfield/capture.h"

namespace lfsim::lightfield {

// The camera plane fitted to the centres by least squares (total least
// squares: the plane minimising the summed squared orthogonal distances).
// With fewer than three centres or collinear ones the plane is the one that
// contains them and is closest to perpendicular to the mean viewing
// direction. The normal points along the mean viewing direction; s_axis is
// the mean camera x axis projected into the plane. focal_depth is left at 1.
formats::SlabPlanes fit_planes(const std::vector<Rigid3>& T_world_cam);

// The views' st positions as a regular grid (rows along t, columns along s,
// any spacing per row and column) when they form one within `tolerance` of
// the smallest spacing; nullopt otherwise. A grid of at least 2x2 may have
// holes (index -1) when at least half of its lattice points hold a view.
std::optional<formats::SlabGrid> find_grid(const std::vector<Vec2>& st, double tolerance = 0.05);

struct BuildOptions {
  std::optional<double> focal_depth;  // metres along the normal; default: the plane sweep
  std::uint64_t max_memory = 0;       // bytes; 0: half of physical memory
  int threads = 0;                    // 0: all cores
  bool quiet = false;                 // no progress on stderr
};

struct BuildReport {
  formats::SlabHeader header;
  std::uint64_t bytes = 0;        // the slab file
  std::uint64_t peak_bytes = 0;   // what the build needed (computed before allocating)
  double seconds = 0;
};

// Bytes the build will need: the slab file (mapped while written) plus one
// decoded image per worker thread.
std::uint64_t build_memory(const Capture& capture, int threads);
std::uint64_t physical_memory();

// Writes the slab. InputError (before anything is allocated or written) when
// the memory needed exceeds max_memory, naming both; when an image is
// missing, unreadable or of another size than its camera. The file appears
// complete or not at all.
BuildReport build_slab(const Capture& capture, const std::filesystem::path& output, const BuildOptions& options);

}  // namespace lfsim::lightfield
