// AprilTag marker geometry (docs/design.md "Markers"): family layouts from the
// AprilTag 3 library, the printed cell pattern of a code, and corner
// positions in the tag frame (origin at the centre, x right, y down, z into
// the tag; the printed face looks along -z).
//
// `size` is the side of the quad AprilTag detects, where its black and white
// borders meet: width_at_border cells (8 of 10 for tag36h11, 5 of 9 for
// tagStandard41h12). The printed pattern spans size * total_width /
// width_at_border.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "lfsim/core/transform.h"

struct apriltag_family;  // the AprilTag 3 library's apriltag_family_t

namespace lfsim {

struct TagFamilyInfo {
  std::string name;
  int width_at_border = 0;  // cells across the detected quad
  int total_width = 0;      // cells across the printed pattern
  int ncodes = 0;
  bool reversed_border = false;
};

// Names accepted by tag_family(): tag36h11, tag36h11b2 (tag36h11 with the
// 2-bit black border of Kalibr's AprilGrid: quad 10 of 12 cells), tag25h9, tag16h5, tagStandard41h12,
// tagStandard52h13, tagCircle21h7, tagCircle49h12, tagCustom48h12.
std::vector<std::string> tag_family_names();
// Also takes OpenCV's ArUco dictionary names (core/board.h's
// aruco_dictionary_names(), e.g. DICT_4X4_50: ChArUco markers), which
// tag_family_names() does not list: width_at_border = total_width = bits + 2
// (the quad is the marker's outer edge), tag_pattern their 1-cell black border
// around the dictionary's bits. make_apriltag_family refuses them (the
// AprilTag library does not decode ArUco codes).
// Throws InputError for unknown names (listing the known ones).
const TagFamilyInfo& tag_family(const std::string& name);

// A new library family struct, owned: released with that family's own
// destroy function. For a detector, which keeps a pointer to it (destroy the
// detector first). Throws InputError for unknown names, as tag_family().
std::shared_ptr<apriltag_family> make_apriltag_family(const std::string& name);

// The printed pattern of code `id`: total_width x total_width cells, row-major,
// row 0 at the top (-y), 1 = white, 0 = black. Cached, thread-safe.
// Throws InputError when id >= ncodes.
const std::vector<std::uint8_t>& tag_pattern(const std::string& family, int id);

// Corner k (0..3) of the detected quad in the tag frame, in the order of
// apriltag_detection_t.p[k] and SOLVEPNP_IPPE_SQUARE:
// (-s/2, +s/2, 0), (+s/2, +s/2, 0), (+s/2, -s/2, 0), (-s/2, -s/2, 0).
std::array<Vec3, 4> tag_corners(double size);

// Side of the printed pattern (without any extra white border).
double tag_printed_side(const TagFamilyInfo& family, double size);

}  // namespace lfsim
