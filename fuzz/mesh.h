// What the mesh harnesses do with a mesh the reader accepted: what the shape
// plugins do next (TriangleMesh: transform, normals, area table).
#pragma once

#include "lfsim/render/shapes.h"

namespace lfsim::fuzz {

inline void build_mesh(render::MeshData mesh) {
  render::TriangleMesh shape(std::move(mesh), Mat4::Identity(), false /* flip_normals */, false /* face_normals */);
  (void)shape.area();
}

}  // namespace lfsim::fuzz
