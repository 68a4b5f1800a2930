// Microfacet distributions shared by the rough BSDFs (roughconductor,
// roughdielectric, roughplastic), as Mitsuba 3 defines them.
//
// An internal interface of lfsim_render (internal/): its BSDF plugins and
// its own tests (tests/render/bsdf_microfacet_test.cpp) use it; other
// modules reach BSDFs through the registry and base/bsdf.h only.
//
// Everything here lives in the local shading frame: z is the shading normal,
// x and y the frame's s and t (alpha_u runs along s, alpha_v along t).
// Directions point away from the surface. m is a microfacet normal, always in
// the upper hemisphere (m.z > 0).
//
//   D(m)        normal distribution, normalised so that  ∫ D(m) m.z dm = 1
//               (the projected microfacet area equals the macro surface).
//   Lambda(w)   Smith's auxiliary function (exact for both distributions;
//               Beckmann's uses erf, not Walter's rational fit).
//   G1(w, m)    1 / (1 + Lambda(w)), and 0 when w sees the back of m
//               ((w·m) · w.z <= 0): this holds for w on either side.
//   G(wi,wo,m)  separable masking-shadowing G1(wi, m) · G1(wo, m), as Mitsuba 3.
//   sample(wi,u) a microfacet normal m. With sample_visible (Mitsuba 3's
//               default) from the distribution of normals visible from wi,
//               D_wi(m) = G1(wi, m) max(0, wi·m) D(m) / wi.z: Heitz 2018 for
//               GGX, Heitz & d'Eon 2014 slope sampling for Beckmann (its
//               1-D slope CDF inverted by safeguarded Newton in erf space,
//               the idea of Jakob 2014). Otherwise from D(m) m.z.
//   pdf(wi, m)  the solid-angle density of m that sample() draws.
//
// wi below the surface (wi.z < 0) is mirrored to the upper hemisphere by
// sample() and pdf() (the distribution is symmetric, so the microfacets a
// ray from inside sees are those of -wi); wi.z == 0 gives pdf 0.
//
// Roughness below kMinAlpha is clamped to it (the formulas divide by alpha;
// at 1e-4 the lobe is narrower than anything a double-precision renderer
// resolves). Use the smooth plugins for true mirrors and glass.
#pragma once

#include <string>

#include "lfsim/render/types.h"
#include "lfsim/scenes/scene_desc.h"

namespace lfsim::render {

struct Microfacet {
  enum class Type { Beckmann, GGX };
  static constexpr double kMinAlpha = 1e-4;

  Type type = Type::Beckmann;
  double ax = 0.1, ay = 0.1;  // roughness along the frame's s (x) and t (y)
  bool sample_visible = true;

  Microfacet() = default;
  // Clamps ax, ay to [kMinAlpha, inf).
  Microfacet(Type type, double alpha_u, double alpha_v, bool sample_visible = true);

  bool isotropic() const { return ax == ay; }
  double D(const Vec3& m) const;
  double Lambda(const Vec3& w) const;
  double G1(const Vec3& w, const Vec3& m) const;
  double G(const Vec3& wi, const Vec3& wo, const Vec3& m) const { return G1(wi, m) * G1(wo, m); }
  Vec3 sample(const Vec3& wi, const Vec2& u) const;
  double pdf(const Vec3& wi, const Vec3& m) const;
  // "ggx, alpha 0.1" / "beckmann, alpha_u 0.1, alpha_v 0.3" (messages, docs).
  std::string describe() const;
};

// Reads `distribution` (beckmann | ggx, default beckmann as Mitsuba 3),
// `alpha` (default 0.1) or `alpha_u` and `alpha_v` (both, not with alpha),
// and `sample_visible` (default true). Roughness must be a number >= 0
// (n.fail names the key otherwise); values below kMinAlpha are clamped.
// Textured roughness is not supported.
Microfacet parse_microfacet(const scenes::SceneNode& n);

// Parameter-table lines for the keys parse_microfacet reads (for kDoc).
#define LFSIM_MICROFACET_DOC                                                                      \
  "  distribution         string      beckmann | ggx                               default beckmann\n" \
  "  alpha                float       roughness (rms slope for beckmann), >= 0      default 0.1\n"      \
  "  alpha_u, alpha_v     float       anisotropic roughness along s and t (instead of alpha)\n"      \
  "  sample_visible       bool        sample visible normals (else D cos)           default true\n"

// ---- Conductor materials ----------------------------------------------------
// Complex IOR eta + i k of a named conductor in linear sRGB (see
// render/src/microfacet.cpp for the source). Returns false for an unknown name.
// "none" is not in the table: it means a perfect reflector (F = 1).
bool conductor_material(const std::string& name, Color* eta, Color* k);
#define LFSIM_CONDUCTOR_MATERIALS_DOC                                                           \
  "  material names: none, a-C, Ag, Al, AlAs, Au, Be, Cr, CsI, Cu, Cu2O, CuO, d-C, Hg, HgTe, Ir,\n" \
  "    K, Li, MgO, Mo, Na_palik, Nb, Ni_palik, Rh, Se, SiC, SnTe, Ta, Te, ThF4, TiC, TiN, TiO2,\n"   \
  "    VC, VN, V_palik, W (RGB fits of Mitsuba's spectral data)\n"
// "Ag, Al, Au, ..." for error messages and docs.
std::string conductor_material_names();

// Reads `material`, `eta`, `k` of conductor / roughconductor (Mitsuba 3
// semantics): material "none" (the default) or eta and k absent means a
// perfect reflector (*perfect = true). eta and k come together; material
// and eta/k are exclusive.
void parse_conductor_ior(const scenes::SceneNode& n, bool* perfect, Color* eta, Color* k);

}  // namespace lfsim::render
