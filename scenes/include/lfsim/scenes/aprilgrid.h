// Kalibr's AprilGrid calibration target (docs/scene-format.md "The aprilgrid
// shape"): tagRows x tagCols AprilTags with black squares between their
// corners, laid out exactly as kalibr_create_target_pdf prints it and as
// Kalibr's GridCalibrationTargetAprilgrid numbers its points.
//
// Grid frame = Kalibr's target frame: origin at the lower-left corner of tag
// 0's black square as printed, x along a row of tags (increasing column), y
// along increasing rows (up the printed page), z = x cross y, so the printed
// face looks along +z. Tag (r, c) has id first_id + r * cols + c and its
// black square spans [c p, c p + size] x [r p, r p + size] with pitch
// p = (1 + spacing) size. A black square of side spacing * size sits at every
// crossing of the gaps (also around the outside), touching four tag corners.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "lfsim/core/transform.h"
#include "lfsim/scenes/apriltag_marker.h"

namespace lfsim::scenes {

struct AprilGrid {
  // tag36h11b2: tag36h11 with the 2-bit black border Kalibr prints; any
  // family whose data bits lie inside the quad (not reversed-border) works.
  std::string family = "tag36h11b2";
  int rows = 6;           // tagRows
  int cols = 6;           // tagCols
  double size = 0.088;    // tagSize: side of a tag's black square, metres
  double spacing = 0.3;   // tagSpacing: gap between tags / tagSize
  int first_id = 0;       // Kalibr's codeOffset
  double margin = 0.0;    // white board beyond the outermost squares, metres (< 0: size / 2)
  double black = 0.04;    // diffuse reflectance of black
  double white = 0.8;     // ... of the paper
  Rigid3 T_world_grid = Rigid3::Identity();

  // Throws InputError naming the bad value.
  void Check() const;
  double pitch() const { return (1 + spacing) * size; }
  // The board's corners in the grid frame (x, y): [lo, hi].
  Vec2 lo() const;
  Vec2 hi() const;
  // Tag (r, c) as a marker: its pose T_world_tag (the tag frame of
  // docs/conventions.md "AprilTag markers"), id, size and family; so that its
  // corner k is Kalibr's point k of the tag (lower-left, lower-right,
  // upper-right, upper-left in the grid frame).
  TagMarker tag(int r, int c) const;
  // All tags, in id order.
  std::vector<TagMarker> tags() const;
  // Reflectance at grid-frame (x, y), and the exact mean over a convex
  // polygon of the grid plane (a pixel's footprint), as TagMarker's.
  double reflectance(double x, double y) const;
  double average_reflectance(const std::vector<Vec2>& polygon) const;
};

// Kalibr's target YAML: target_type 'aprilgrid', tagCols, tagRows, tagSize,
// tagSpacing and the optional codeOffset. Fills those fields of `grid`.
// Throws InputError naming the file, the key and its line.
void read_kalibr_aprilgrid(const std::filesystem::path& file, AprilGrid& grid);

}  // namespace lfsim::scenes
