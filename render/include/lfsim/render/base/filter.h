// Pixel reconstruction filters. Filters are importance-sampled (each sample's
// offset from the pixel centre is drawn from the filter), so every sample
// belongs to one pixel and tiles never share pixels: output is independent of
// thread count and tile order.
#pragma once

#include <string>

#include "lfsim/render/types.h"

namespace lfsim::render {

class Filter {
 public:
  virtual ~Filter() = default;
  virtual std::string name() const = 0;
  virtual double radius() const = 0;
  // Offset (pixels) from the pixel centre, distributed as the filter.
  virtual Vec2 sample(const Vec2& u) const = 0;
};

}  // namespace lfsim::render
