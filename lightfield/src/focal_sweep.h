// Internal: the scene's depth range and the default focal depth.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "lfsim/formats/slab.h"
#include "lfsim/lightfield/capture.h"

namespace lfsim::lightfield::detail {

// Along the planes' normal from the camera plane: the capture's own range,
// else the span of its scene points in front of the plane; nullopt when the
// input knows neither.
std::optional<std::array<double, 2>> depth_range(const Capture& capture, const formats::SlabPlanes& planes);

// The depth range of the points that the views' depth blocks see (a
// simulated dataset's AOV depth), along the normal, from a sample of pixels:
// the 0.5th to 99.5th percentile; nullopt without depth blocks.
std::optional<std::array<double, 2>> depth_range_from_depth(const formats::SlabHeader& header, const std::uint8_t* base);

// Candidate depths for a sweep, uniform in inverse depth: over the depth
// range, or (none known) from zero disparity (infinity, taken as 1e3 times
// the nearest depth) to the depth at which neighbouring views stop
// overlapping (a disparity of the image width), `steps` of them, nearest first.
std::vector<double> sweep_depths(const formats::SlabHeader& header, int steps);

// The depth at which the central view and its (up to four) nearest
// neighbours agree best: for each candidate depth, the mean colour variance
// over a lattice of the central view's pixels, robustly truncated. With one
// view, the middle of the range in inverse depth (or 1 m).
double sweep_focal_depth(const formats::SlabHeader& header, const std::uint8_t* base);

}  // namespace lfsim::lightfield::detail
