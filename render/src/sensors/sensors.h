#pragma once

#include <memory>

#include "lfsim/render/base/sensor.h"
#include "lfsim/render/filter.h"
#include "lfsim/render/registry.h"

namespace lfsim::render {
// The film and sampler children every sensor plugin carries (Mitsuba layout).
void read_film_and_sampler(const scenes::SceneNode& n, Builder& b, Sensor& sensor);
// Mitsuba's default reconstruction filter (gaussian, stddev 0.5).
std::shared_ptr<const Filter> default_filter();
}  // namespace lfsim::render
