// The AprilTag marker shape's printed pattern (docs/design.md "Markers"),
// evaluated exactly at a point of the tag plane: edges are exact at any
// magnification, anti-aliasing comes only from pixel sampling.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "lfsim/core/apriltag.h"
#include "lfsim/core/transform.h"

namespace lfsim::scenes {

struct TagMarker {
  std::string family = "tag36h11";
  int id = 0;
  double size = 0.1;     // side of the detected quad, metres
  double border = 0.0;   // extra white margin around the printed pattern, metres
  double black = 0.04;   // diffuse reflectance of black cells
  double white = 0.8;    // ... of white cells and the margin
  Rigid3 T_world_tag = Rigid3::Identity();

  // Throws InputError for an unknown family, an id out of range, a
  // non-positive size, a negative border or reflectances outside [0, 1].
  void Check() const;
  // Half side of the whole marker (pattern plus margin).
  double half_extent() const;
  // Reflectance at tag-frame (x, y) (z = 0 plane, x right, y down).
  double reflectance(double x, double y) const;
  // Exact mean reflectance over a convex polygon of the tag plane (tag-frame
  // x, y): the area of its intersection with every cell, so a pixel's
  // footprint is filtered exactly (box pixel filter), at any magnification.
  // Outside the printed pattern the margin (and beyond) counts as white.
  double average_reflectance(const std::vector<Vec2>& polygon) const;
  // Corner k of the detected quad in world coordinates (docs/design.md order).
  Vec3 corner_world(int k) const;

 private:
  mutable const std::vector<std::uint8_t>* pattern_ = nullptr;
  mutable int cells_ = 0;
  mutable double printed_ = 0;
  void load() const;
};

}  // namespace lfsim::scenes
