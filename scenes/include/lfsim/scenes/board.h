// OpenCV's ChArUco board and a plain checkerboard as printed (docs/scene-format.md
// "The charuco and checkerboard shapes"): the layout of core/board.h on white
// paper, evaluated exactly at a point of the board plane and averaged exactly
// over a pixel footprint polygon, so edges are exact at any magnification.
//
// Board frame (core/board.h, OpenCV's): origin at the outer top-left corner of
// the top-left square as printed, x to the right, y down the page, z into the
// board: the printed face looks along -z.
#pragma once

#include <string>
#include <vector>

#include "lfsim/core/board.h"
#include "lfsim/core/transform.h"
#include "lfsim/scenes/apriltag_marker.h"

namespace lfsim::scenes {

struct PrintedBoard {
  BoardLayout layout;
  double margin = -1;    // white paper beyond the squares, metres (< 0: one square)
  double black = 0.04;   // diffuse reflectance of black squares and marker cells
  double white = 0.8;    // ... of the paper
  Rigid3 T_world_board = Rigid3::Identity();

  // Throws InputError naming the bad value (layout.Check() and the above).
  void Check() const;
  // The paper's corners in the board frame (x, y): [lo, hi].
  Vec2 lo() const;
  Vec2 hi() const;
  // The family a ChArUco marker is listed with in the ground truth:
  // "tag36h11" for DICT_APRILTAG_36h11 (OpenCV's marker k is AprilTag's
  // tag36h11 code k turned by 180 degrees), else the dictionary's name (a
  // family core's tag_family knows, quad = whole marker).
  std::string tag_family() const;
  // Every ChArUco marker as a tag of the ground truth (its quad = the
  // marker's outer edge), in id order; empty for a checkerboard. The tag
  // frame's axes are the board frame's, so OpenCV's marker corner q is the
  // TagMarker's corner 3 - q (TagMarker corners run bottom-left,
  // bottom-right, top-right, top-left as printed); for tag36h11 the tag
  // frame is turned half a turn about z (the AprilTag code upright in it),
  // and OpenCV's corner q is the TagMarker's corner (5 - q) % 4.
  std::vector<TagMarker> tags() const;
  // Inner corner k in the world.
  Vec3 inner_corner_world(int k) const { return T_world_board * layout.inner_corner(k); }
  // Reflectance at board-frame (x, y); exact mean over a convex polygon of
  // the board plane (board-frame x, y).
  double reflectance(double x, double y) const;
  double average_reflectance(const std::vector<Vec2>& polygon) const;

 private:
  mutable const ArucoDictionary* dict_ = nullptr;  // resolved by Check() (before rendering threads start)
  const ArucoDictionary* dict() const;
};

}  // namespace lfsim::scenes
