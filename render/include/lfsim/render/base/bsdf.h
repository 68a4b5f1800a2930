// BSDF interface. Directions are world-space unit vectors pointing away from
// the surface: si.wi toward where the light goes (the camera side), wo toward
// where it comes from (the sampled / light direction). eval() returns
// f(wi, wo) * |cos theta_o| (the cosine-weighted BSDF, as Mitsuba does).
#pragma once

#include <optional>

#include "lfsim/render/types.h"

namespace lfsim::render {

struct BsdfSample {
  Vec3 wo = Vec3::Zero();
  Color weight = Color::Zero();  // eval(wo) / pdf, or the delta lobe's weight
  double pdf = 0.0;              // solid-angle pdf; for delta lobes the discrete probability
  bool delta = false;
  bool transmission = false;
};

class Bsdf {
 public:
  virtual ~Bsdf() = default;
  // u2: a 2-D sample, u1: a 1-D sample for lobe selection.
  virtual std::optional<BsdfSample> sample(const SurfaceInteraction& si, double u1,
                                           const Vec2& u2) const = 0;
  virtual Color eval(const SurfaceInteraction& si, const Vec3& wo) const = 0;
  virtual double pdf(const SurfaceInteraction& si, const Vec3& wo) const = 0;
  // True when every lobe is a Dirac delta (mirrors, smooth glass): light
  // sampling cannot help there.
  virtual bool is_delta() const = 0;
  // True when some lobe (on some side) is a Dirac delta: light arriving
  // through it needs specular chains (path), and direct cannot render it.
  virtual bool has_delta() const { return is_delta(); }
  // True for a perfect reflector without transmission (a mirror facet).
  virtual bool is_mirror() const { return false; }
  // Whether the side of the surface that si.wi looks at is a mirror.
  virtual bool is_mirror_at(const SurfaceInteraction& si) const { return is_mirror(); }
  // Average albedo (heuristics only).
  virtual Color albedo_estimate() const = 0;
  // True when the surface reflects and transmits nothing anywhere (a
  // constant zero reflectance: a display that only emits): integrators
  // stop there instead of sampling lights and directions that carry nothing.
  virtual bool reflects_nothing() const { return false; }
  // How many BSDFs one eval() or pdf() call of this one reaches, itself
  // included: 1 for a leaf; a blend adds both children's, twosided the
  // larger side's. Composites refuse a cost that would make shading
  // exponential in the nesting (a blend of a blend shared by reference).
  virtual double eval_cost() const { return 1; }
  // True for a one-sided Lambertian reflector of constant, non-black
  // reflectance (set in *reflectance): the batched path tracer
  // (render/src/path_wavefront.h) shades it itself, every other BSDF through
  // sample() / eval() / pdf().
  virtual bool constant_diffuse(Color* reflectance) const { return false; }
};

}  // namespace lfsim::render
