// What BSDF plugin files share: the Fresnel terms and IOR parameters
// (render/src/bsdfs.cpp), and constructors and parameter readers of the
// plugins others build on (make_diffuse in diffuse.cpp, read_coating in
// plastic.cpp, whose parameter tables they implement).
#pragma once

#include <memory>

#include "lfsim/render/base/bsdf.h"
#include "lfsim/render/base/texture.h"
#include "lfsim/render/registry.h"
#include "lfsim/scenes/scene_desc.h"

namespace lfsim::render {

// The largest Bsdf::eval_cost() a composite BSDF accepts (docs/scene-format.md).
constexpr double kMaxBsdfEvalCost = 4096;

std::shared_ptr<const Bsdf> make_diffuse(std::shared_ptr<const Texture> reflectance);

// Unpolarised Fresnel reflectance of a conductor with complex IOR eta + i k.
double fresnel_conductor(double cos_i, double eta, double k);
// Fresnel reflectance of a dielectric interface, eta = n_inside / n_outside,
// cos_i signed (negative: from inside). Returns 1 for total internal reflection.
double fresnel_dielectric(double cos_i, double eta, double* cos_t = nullptr);

// An index-of-refraction parameter: a positive number or a name from
// Mitsuba's IOR table ("bk7", "polypropylene", ...; render/src/bsdfs.cpp); `def`
// when absent. Anything else is a scene error naming the key.
double read_ior(const scenes::SceneNode& n, const std::string& name, double def);

// The coating parameters plastic and roughplastic share, with Mitsuba 3's
// names and defaults: eta = int_ior / ext_ior (polypropylene over air),
// diffuse_reflectance in [0, 1], specular_reflectance >= 0, nonlinear.
struct CoatingParams {
  double int_ior = 1.49, ext_ior = 1.000277;
  std::shared_ptr<const Texture> diffuse, specular;
  bool nonlinear = false;
  double eta() const { return int_ior / ext_ior; }
};
CoatingParams read_coating(const scenes::SceneNode& n, Builder& b);

}  // namespace lfsim::render
