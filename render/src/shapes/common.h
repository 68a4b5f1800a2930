// What every shape plugin reads besides its geometry: its BSDF, its area
// emitter, flip_normals. Shared so that each plugin's Create() stays the one
// place its own parameters are read.
#pragma once

#include <memory>

#include "lfsim/render/base/emitter.h"
#include "lfsim/render/registry.h"
#include "lfsim/render/shape.h"

namespace lfsim::render {

// Attaches the shape's bsdf child (or the default diffuse) and its area
// emitter child, if any.
void finish_shape(const scenes::SceneNode& node, Builder& builder, Shape& shape);

// Area emitters are created before their shape exists; this binds them.
void bind_area_emitter(Emitter& emitter, const Shape* shape);

}  // namespace lfsim::render
