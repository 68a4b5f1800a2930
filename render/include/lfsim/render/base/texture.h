// Texture interface: a spatially varying RGB value (reflectance etc.).
#pragma once

#include "lfsim/render/types.h"

namespace lfsim::render {

class Texture {
 public:
  virtual ~Texture() = default;
  virtual Color eval(const SurfaceInteraction& si) const = 0;
  // Average value over the texture's domain (for heuristics such as auto's
  // integrator choice and the white-furnace check).
  virtual Color mean() const = 0;
  virtual bool is_constant() const { return false; }
};

// A texture holding one value (what a plain <rgb>/<float> parameter becomes).
class ConstantTexture final : public Texture {
 public:
  explicit ConstantTexture(const Color& value) : value_(value) {}
  Color eval(const SurfaceInteraction&) const override { return value_; }
  Color mean() const override { return value_; }
  bool is_constant() const override { return true; }

 private:
  Color value_;
};

}  // namespace lfsim::render
