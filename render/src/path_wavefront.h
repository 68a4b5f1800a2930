// The path tracer's batched core. A tile's camera samples are traced as a
// wavefront: all paths of a batch of pixels advance one bounce at a time,
// their state in arrays of single-precision floats (one array per
// quantity), so that the shading of a bounce runs over many paths at once in
// SIMD (path_wavefront_kernels.cpp: Highway, the widest vector unit the CPU has,
// chosen at run time). Surfaces the kernels do not shade (anything but a
// flat triangle mesh with a constant diffuse BSDF) are shaded per path by
// the scalar path tracer's own vertex (path_vertex), in double precision.
//
// The direct integrator runs on the same core: its camera paths follow
// delta surfaces (mirrors, glass) per path through its scalar vertex
// (direct_vertex, in double, so that pixel footprints reflected in mirrors
// stay exact), and at the first non-delta surface the kernels shade one
// bounce (light sample and BSDF sample, MIS) whose continuation ray only
// collects the emission it reaches.
//
// Every random number comes from (seed, pixel, sample, dimension) in the
// scalar path tracer's dimension order, so the two converge to the same
// image; the float arithmetic changes the noise, not the mean.
#pragma once

#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>

#include "lfsim/render/base/integrator.h"
#include "lfsim/render/integrators.h"
#include "lfsim/render/sampler.h"
#include "lfsim/render/scene.h"

namespace lfsim::render {

// What a path carries from vertex to vertex.
struct PathState {
  Color L = Color::Zero(), beta = Color::Ones();
  bool specular = true;  // the camera "vertex" counts as specular: no MIS
  double prev_pdf = 0;
  Vec3 prev_p = Vec3::Zero();
};

// path.cpp: one vertex of the scalar path tracer (see there).
std::optional<Ray> path_vertex(const PathParams& p, const Scene& scene, const Ray& ray,
                               const SurfaceInteraction& si, int depth, PathState& st, Sampler& sampler,
                               std::uint64_t& rays, PixelFootprint* reflected);

// direct.cpp: one vertex of the direct integrator's camera path (see there).
std::optional<Ray> direct_vertex(const DirectParams& p, const Scene& scene, const Ray& ray,
                                 const SurfaceInteraction& si, int depth, Color& beta, Color& L, Sampler& sampler,
                                 std::uint64_t& rays, PixelFootprint* reflected);

namespace wavefront {
struct SceneTables;
}

// The batched core's tables of a scene (shape and light lookups, light
// CDFs): built by the first tile that asks, shared by the others
// (thread-safe), rebuilt when asked for another scene. The path and direct
// integrators each hold one.
class WavefrontCache {
 public:
  WavefrontCache();
  ~WavefrontCache();
  std::shared_ptr<const wavefront::SceneTables> tables(const Scene& scene) const;

 private:
  mutable std::mutex mutex_;
  mutable std::shared_ptr<const wavefront::SceneTables> tables_;
};

// path_wavefront.cpp: renders the tile and returns true when the batched core
// serves the scene (no delta BSDFs, no environment, only area lights on flat
// meshes of at most kMaxLightTriangles triangles and point lights); false
// (nothing rendered) otherwise.
bool render_tile_wavefront(const PathParams& p, const Scene& scene, const Tile& tile, ImageBuffer& out,
                           RenderStats& stats, const WavefrontCache& cache);
// The same for the direct integrator (direct_is_batched): delta surfaces
// are allowed, and followed per path by direct_vertex in double precision.
bool render_tile_wavefront_direct(const DirectParams& p, const Scene& scene, const Tile& tile, ImageBuffer& out,
                                  RenderStats& stats, const WavefrontCache& cache);

namespace wavefront {

inline constexpr int kMaxLightTriangles = 16;
inline constexpr int kPad = 16;  // array lengths are multiples of this (the widest vector: 16 floats)

// Emitters as the kernels sample them: emitter k of Scene::emitters(); an
// area light's triangles are tri_first .. tri_first + tri_count - 1 of the
// triangle arrays.
struct Lights {
  int count = 0, max_tris = 0;
  // per emitter (padded)
  const std::int32_t *kind, *tri_first, *tri_count;  // kind 0: area, 1: point
  const float *vr, *vg, *vb;                            // radiance (area) or intensity (point)
  const float *px, *py, *pz;                            // point light position
  const float* total_area;
  // per triangle
  const float *p0x, *p0y, *p0z, *e1x, *e1y, *e1z, *e2x, *e2y, *e2z, *nx, *ny, *nz;
  const float* cdf;  // cumulative area within its emitter
};

// Lane flags (Bounce::flags).
enum : std::int32_t {
  kShade = 1,      // a diffuse hit the kernel shades (else the lane is left alone)
  kContinue = 2,   // light sampling and a new direction (max_depth allows more segments)
  kEmission = 4,   // emission seen at this hit counts (max_depth, hide_emitters)
  kRoulette = 8,   // Russian roulette after this bounce
  kSpecular = 16,  // the previous vertex was specular (the camera): no MIS for emission
};

// One bounce of n lanes (n a multiple of kPad). Inputs at the hit, state
// updated in place for lanes with kShade, outputs for those lanes.
struct Bounce {
  int n = 0;
  float sel = 1;  // 1 / number of emitters
  const Lights* lights = nullptr;
  const std::int32_t* flags;
  const float *dx, *dy, *dz;                    // incoming ray direction (unit)
  const float *px, *py, *pz;                    // hit point
  const float *nx, *ny, *nz;                    // front-side unit normal (geometric = shading)
  const float *sx, *sy, *sz, *tx, *ty, *tz;     // shading frame tangents
  const float *kr, *kg, *kb;                    // diffuse reflectance
  const float *ler, *leg, *leb, *le_inv_area;   // emission at the hit (0: none), 1 / the emitter's area
  const float *u_pick, *u_lx, *u_ly, *u_bx, *u_by, *u_rr;  // the bounce's random numbers
  // state (in / out)
  float *br, *bg, *bb, *Lr, *Lg, *Lb, *prev_pdf, *ppx, *ppy, *ppz;
  // out: the continuation ray (alive != 0; ox.. and ndx.. may be the
  // arrays of the incoming ray, read before they are written) and the shadow ray (its
  // contribution, already times beta, 0 when there is none)
  std::int32_t* alive;
  float *ox, *oy, *oz, *ndx, *ndy, *ndz;
  float *sox, *soy, *soz, *sdx, *sdy, *sdz, *stmax, *scr, *scg, *scb;
};

// The sampler's scramble of one draw, vectorised: for power-of-two sample
// counts, lane i gets the value Sampler::get1d / get2d would give for a
// dimension hash h (idx_hash = low 32 bits, seed = bits 32..63, seed2 =
// (h >> 16) ^ 0x68bc21eb) at sample index sample[i], truncated to 24 bits.
struct Draws {
  int n = 0;
  std::uint32_t mask = 0;  // sample count - 1
  const std::uint32_t* sample;
  const std::uint32_t *idx_hash, *seed, *seed2;
  float *u, *v;  // v may be null (a 1-D draw)
};

// The hits the kernels shade, completed from the triangle they lie on:
// lane i with tri[i] >= 0 gets the point o + t d (in float, from Embree's
// distance) moved onto the triangle's plane, and triangle tri[i]'s normal,
// shading frame and material. Other lanes get arbitrary values (the kernels
// read them only where kShade is set).
struct Hits {
  int n = 0;  // a multiple of kPad
  const std::int32_t* tri;  // per lane: triangle index into the tables below, or -1
  const float* t;           // per lane: Embree's hit distance
  const float *ox, *oy, *oz, *dx, *dy, *dz;
  // per triangle
  const float *tnx, *tny, *tnz, *tpd, *tsx, *tsy, *tsz, *ttx, *tty, *ttz;  // tpd: n . p0, the plane
  const std::int32_t* tshape;  // the shape's index into the per-shape arrays
  // per shape
  const float *skr, *skg, *skb, *sler, *sleg, *sleb, *sinv_area;
  // out, per lane
  float *px, *py, *pz, *nx, *ny, *nz, *sx, *sy, *sz, *tx, *ty, *tz;
  float *kr, *kg, *kb, *ler, *leg, *leb, *le_inv_area;
};

void shade(const Bounce& b);
void draw(const Draws& d);
void complete(const Hits& h);

}  // namespace wavefront
}  // namespace lfsim::render
