// What every shape plugin reads besides its geometry: its BSDF, its area
// emitter, flip_normals. Shared so that each plugin's Create() stays the one
// place its own parameters are read.
#pragma once

#include <memory>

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

}  // namespace lfsim::render
