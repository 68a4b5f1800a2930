// What every shape plugin reads besides its geometry: its BSDF, its area
// emitter, flip_normals. Shared so that each plugin's Create() stays the one
// place its own parameters are read.
#pragma once

#include <cmath>
#include <memory>
#include <optional>
#include <vector>

#include "lfsim/core/limits.h"
#include "lfsim/render/base/emitter.h"
#include "lfsim/render/registry.h"
#include "lfsim/render/shapes.h"

namespace lfsim::render {

// Attaches the shape's bsdf child (or the default diffuse) and its emitter
// child (one that emits from a shape: area, lightfield), if any.
void finish_shape(const scenes::SceneNode& node, Builder& builder, Shape& shape);

// A triangle mesh read from a file (obj, ply, serialized): to_world,
// flip_normals and face_normals (or `flat`, the file's own flag) from
// `node`, then finish_shape.
std::shared_ptr<Shape> file_mesh_shape(const scenes::SceneNode& node, Builder& builder, MeshData mesh,
                                       bool flat = false);

// A mesh file named by the node's filename is a regular file within
// kMaxMeshFileBytes (core/limits.h): refused at the filename's line before
// it is read.
inline void check_mesh_file(const scenes::SceneNode& node, const std::string& file, const std::string& what) {
  const scenes::Param* p = node.find("filename");
  check_input_file(file, what, kMaxMeshFileBytes, p ? p->where : node.where);
}


// A pixel footprint's corner rays met with the plane of `si` (its geometric
// normal through its point), in the plane's own x, y (T_plane_world): the
// polygon a marker texture averages over. nullopt when a corner ray misses
// the plane (parallel or behind).
inline std::optional<std::vector<Vec2>> footprint_on_plane(const SurfaceInteraction& si, const Rigid3& T_plane_world) {
  std::vector<Vec2> poly(4);
  for (int k = 0; k < 4; ++k) {
    const double denom = si.footprint->d[k].dot(si.ng);
    const double t = std::abs(denom) > 1e-12 ? (si.p - si.footprint->o[k]).dot(si.ng) / denom : -1;
    if (!(t > 0)) return std::nullopt;
    const Vec3 q = T_plane_world * (si.footprint->o[k] + t * si.footprint->d[k]);
    poly[k] = Vec2(q.x(), q.y());
  }
  return poly;
}

}  // namespace lfsim::render
