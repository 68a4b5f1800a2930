// Ground truth of a rig in its scene: tags, facets, views and every tag
// corner that is really visible (ray-traced), with its exact pixel position.
#pragma once

#include <vector>

#include "lfsim/core/json.h"
#include "lfsim/formats/truth.h"
#include "lfsim/render/scene.h"
#include "lfsim/sim/rig.h"

namespace lfsim::sim {

struct TruthContext {
  const render::Scene* scene = nullptr;
  CameraModel camera;
  const Rig* rig = nullptr;
  std::vector<int> facet_shape;  // shape index of each facet (rig.mirrors order)
};

// The whole truth.json document (written by formats::write_truth).
formats::Truth compute_truth(const TruthContext& ctx);

// Throws InputError when a view's camera sits inside an object or behind a
// surface (most rays from it hit back faces first).
void check_camera_positions(const TruthContext& ctx);

}  // namespace lfsim::sim
