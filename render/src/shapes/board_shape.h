// The charuco and checkerboard shapes' common builder (charuco.cpp).
#pragma once

#include <memory>
#include <string>

#include "lfsim/render/registry.h"
#include "lfsim/render/shapes.h"

namespace lfsim::render {

// A flat sheet printed with the board of `type` ("charuco" or
// "checkerboard"), its parameters read from `n` (docs/scene-format.md "The
// charuco and checkerboard shapes").
std::shared_ptr<Shape> board_shape(const scenes::SceneNode& n, const std::string& type);

}  // namespace lfsim::render
