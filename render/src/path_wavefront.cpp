// The path tracer's batched core (path_wavefront.h): per tile, batches of whole
// pixels whose paths advance bounce by bounce. A bounce traces every live
// path's ray, completes the hits (flat triangle meshes with a constant
// diffuse BSDF in float, for the SIMD kernels; any other surface through
// the scalar path_vertex, in double), runs the shading kernel, traces the
// shadow rays and drops the paths that ended. Pixels are summed in sample
// order once all their paths have ended, so the image does not depend on
// the batch, the tile or the thread.
#include "path_wavefront.h"

#include <algorithm>
#include <atomic>
#include <climits>
#include <cmath>
#include <limits>
#include <vector>

#include "lfsim/render/base/bsdf.h"
#include "lfsim/render/base/emitter.h"
#include "lfsim/render/base/filter.h"
#include "lfsim/render/shapes.h"
#include "integrators/light_sampling.h"

namespace lfsim::render {
namespace {

using wavefront::kPad;

constexpr int kBatchPaths = 1024;  // paths per batch (whole packet groups, at least one)
// Pixels whose lanes share packets: groups of kGroup pixels of a row, at
// film x = kGroup * g .. kGroup * g + kGroup - 1 (the last cut by the film's
// edge). A tile traces the whole groups its pixels lie in, so a packet holds
// the same rays whatever the tiles, the batches or the crop window.
constexpr int kGroup = 4;
constexpr int kCachedDims = 64;    // dimension hashes kept per pixel

std::atomic<std::uint64_t> g_kernel_lanes{0};  // batched_kernel_lanes()

// What a hit on top-level shape i needs.
struct ShapeInfo {
  const TriangleMesh* mesh = nullptr;  // non-null: the kernels shade it
  std::int32_t tri_first = -1;         // its first triangle in the tables' per-triangle arrays
  float ler = 0, leg = 0, leb = 0;     // area emission (0: none)
};

}  // namespace

// The scene as the kernels see it, built once per scene (WavefrontCache):
// linear in the shapes and the light triangles. It holds the scene's shapes
// and emitters, so that their addresses identify the scene it was built for.
struct wavefront::SceneTables {
  const Scene* scene = nullptr;
  std::vector<std::shared_ptr<Shape>> scene_shapes;
  std::vector<std::shared_ptr<Emitter>> scene_emitters;
  bool served = false;  // the batched core renders this scene
  std::vector<ShapeInfo> shapes;
  std::vector<std::int32_t> kind, tri_first, tri_count;
  std::vector<float> vr, vg, vb, px, py, pz, total_area;
  std::vector<float> p0x, p0y, p0z, e1x, e1y, e1z, e2x, e2y, e2z, nx, ny, nz, cdf;
  wavefront::Lights lights;
  // The triangles of the shapes the kernels shade (wavefront::Hits): the
  // unit normal, the plane offset and the shading frame per triangle, the
  // material per shape.
  std::vector<float> tnx, tny, tnz, tpd, tsx, tsy, tsz, ttx, tty, ttz;
  std::vector<std::int32_t> tshape;
  std::vector<float> skr, skg, skb, sler, sleg, sleb, sinv_area;
};

namespace {

using Tables = wavefront::SceneTables;

template <typename T>
void pad(std::vector<T>& v) {
  v.resize(std::max<std::size_t>(kPad, (v.size() + kPad - 1) / kPad * kPad), T{});
}

// The mesh of an area light the kernels sample (at most kMaxLightTriangles
// triangles), or nullptr.
const TriangleMesh* light_mesh(const Emitter& e) {
  const auto* se = dynamic_cast<const ShapeEmitter*>(&e);
  const auto* mesh = se ? dynamic_cast<const TriangleMesh*>(se->shape()) : nullptr;
  if (!mesh || mesh->primitive_count() == 0 || mesh->primitive_count() > wavefront::kMaxLightTriangles) return nullptr;
  return mesh;
}

// What build_tables accepts, without building anything.
// The lights and environment the batched core needs (delta surfaces are
// path's refusal, not the core's: direct follows them per path).
bool serves_lights(const Scene& scene) {
  if (scene.environment() || scene.emitters().empty()) return false;
  for (const auto& e : scene.emitters()) {
    const EmitterParams::Kind kind = e->batch_params().kind;
    if (kind != EmitterParams::Kind::kPoint && !(kind == EmitterParams::Kind::kArea && light_mesh(*e))) return false;
  }
  return true;
}

bool add_light(const Emitter& e, Tables& t) {
  const EmitterParams ep = e.batch_params();
  int first = static_cast<int>(t.cdf.size()), count = 1;
  double total = 0;
  if (ep.kind == EmitterParams::Kind::kArea) {
    const TriangleMesh* mesh = light_mesh(e);
    if (!mesh) return false;
    const MeshData& m = mesh->data();
    count = static_cast<int>(mesh->primitive_count());
    total = mesh->area();
    for (unsigned k = 0; k < mesh->primitive_count(); ++k) {
      const auto& tri = m.triangles[k];
      const Vec3 &a = m.positions[tri[0]], e1 = m.positions[tri[1]] - a, e2 = m.positions[tri[2]] - a;
      const Vec3& n = mesh->unit_normal(k);
      t.p0x.push_back(float(a.x())), t.p0y.push_back(float(a.y())), t.p0z.push_back(float(a.z()));
      t.e1x.push_back(float(e1.x())), t.e1y.push_back(float(e1.y())), t.e1z.push_back(float(e1.z()));
      t.e2x.push_back(float(e2.x())), t.e2y.push_back(float(e2.y())), t.e2z.push_back(float(e2.z()));
      t.nx.push_back(float(n.x())), t.ny.push_back(float(n.y())), t.nz.push_back(float(n.z()));
      t.cdf.push_back(float(mesh->area_cdf()[k]));
    }
  } else if (ep.kind == EmitterParams::Kind::kPoint) {
    first = 0;
  } else {
    return false;
  }
  t.kind.push_back(ep.kind == EmitterParams::Kind::kPoint ? 1 : 0);
  t.tri_first.push_back(first), t.tri_count.push_back(count);
  t.vr.push_back(float(ep.value[0])), t.vg.push_back(float(ep.value[1])), t.vb.push_back(float(ep.value[2]));
  t.px.push_back(float(ep.position.x())), t.py.push_back(float(ep.position.y())), t.pz.push_back(float(ep.position.z()));
  t.total_area.push_back(float(total));
  t.lights.max_tris = std::max(t.lights.max_tris, count);
  return true;
}

// Delta BSDFs are not in the tables (their shapes get no ShapeInfo::mesh):
// path refuses scenes with them, direct follows them per path.
bool build_tables(const Scene& scene, Tables& t) {
  if (!serves_lights(scene)) return false;
  for (const auto& e : scene.emitters())
    if (!add_light(*e, t)) return false;
  t.lights.count = static_cast<int>(scene.emitters().size());
  for (auto* v : {&t.kind, &t.tri_first, &t.tri_count}) pad(*v);
  for (auto* v : {&t.vr, &t.vg, &t.vb, &t.px, &t.py, &t.pz, &t.total_area, &t.p0x, &t.p0y, &t.p0z, &t.e1x, &t.e1y,
                  &t.e1z, &t.e2x, &t.e2y, &t.e2z, &t.nx, &t.ny, &t.nz, &t.cdf})
    pad(*v);
  wavefront::Lights& l = t.lights;
  l.kind = t.kind.data(), l.tri_first = t.tri_first.data(), l.tri_count = t.tri_count.data();
  l.vr = t.vr.data(), l.vg = t.vg.data(), l.vb = t.vb.data();
  l.px = t.px.data(), l.py = t.py.data(), l.pz = t.pz.data(), l.total_area = t.total_area.data();
  l.p0x = t.p0x.data(), l.p0y = t.p0y.data(), l.p0z = t.p0z.data();
  l.e1x = t.e1x.data(), l.e1y = t.e1y.data(), l.e1z = t.e1z.data();
  l.e2x = t.e2x.data(), l.e2y = t.e2y.data(), l.e2z = t.e2z.data();
  l.nx = t.nx.data(), l.ny = t.ny.data(), l.nz = t.nz.data(), l.cdf = t.cdf.data();
  t.shapes.resize(scene.shapes().size());
  for (std::size_t i = 0; i < scene.shapes().size(); ++i) {
    const Shape& s = *scene.shapes()[i];
    const auto* mesh = dynamic_cast<const TriangleMesh*>(&s);
    Color kd;
    if (!mesh || !mesh->flat() || !s.bsdf || !s.bsdf->constant_diffuse(&kd)) continue;
    // (Triangle and shape indices are int32: a shape past them is shaded per path.)
    if (t.tnx.size() + mesh->primitive_count() > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max() - 1))
      continue;
    ShapeInfo& info = t.shapes[i];
    if (s.emitter) {
      const EmitterParams ep = s.emitter->batch_params();
      if (ep.kind != EmitterParams::Kind::kArea) continue;
      info.ler = float(ep.value[0]), info.leg = float(ep.value[1]), info.leb = float(ep.value[2]);
    }
    info.mesh = mesh;
    info.tri_first = static_cast<std::int32_t>(t.tnx.size());
    const auto shape = static_cast<std::int32_t>(t.skr.size());
    for (unsigned k = 0; k < mesh->primitive_count(); ++k) {
      const Vec3& n = mesh->unit_normal(k);
      const Frame& fr = mesh->face_frame(k);
      t.tnx.push_back(float(n.x())), t.tny.push_back(float(n.y())), t.tnz.push_back(float(n.z()));
      t.tpd.push_back(float(n.dot(mesh->data().positions[mesh->data().triangles[k][0]])));
      t.tsx.push_back(float(fr.s.x())), t.tsy.push_back(float(fr.s.y())), t.tsz.push_back(float(fr.s.z()));
      t.ttx.push_back(float(fr.t.x())), t.tty.push_back(float(fr.t.y())), t.ttz.push_back(float(fr.t.z()));
      t.tshape.push_back(shape);
    }
    t.skr.push_back(float(kd[0])), t.skg.push_back(float(kd[1])), t.skb.push_back(float(kd[2]));
    t.sler.push_back(info.ler), t.sleg.push_back(info.leg), t.sleb.push_back(info.leb);
    t.sinv_area.push_back(s.emitter ? float(1.0 / mesh->area()) : 0.0f);
  }
  for (auto* v : {&t.tnx, &t.tny, &t.tnz, &t.tpd, &t.tsx, &t.tsy, &t.tsz, &t.ttx, &t.tty, &t.ttz, &t.skr, &t.skg, &t.skb,
                  &t.sler, &t.sleg, &t.sleb, &t.sinv_area})
    pad(*v);
  pad(t.tshape);
  return true;
}

// The dimension hashes of one pixel (Sampler::dimension_hash), computed as
// its paths first ask for them.
struct PixelHashes {
  std::uint64_t pixel_hash = 0;
  int count = 0;
  std::uint64_t h[kCachedDims];
  std::uint64_t get(int dim) {
    if (dim >= kCachedDims) return mix_hash(pixel_hash, static_cast<std::uint64_t>(dim));
    for (; count <= dim; ++count) h[count] = mix_hash(pixel_hash, static_cast<std::uint64_t>(count));
    return h[dim];
  }
};

// Sampler::get1d / get2d for any sample count, truncated to 24 bits as the
// SIMD draws are.
void scalar_draw(std::uint64_t h, std::uint32_t sample, std::uint32_t spp, float* u, float* v) {
  using namespace sampler_detail;
  const auto hi = static_cast<std::uint32_t>(h);
  const std::uint32_t idx = (spp & (spp - 1)) == 0 ? reverse_bits(laine_karras(reverse_bits(sample), hi)) & (spp - 1)
                                                   : permute(sample, spp, hi);
  *u = float(reverse_bits(laine_karras(idx, static_cast<std::uint32_t>(h >> 32))) >> 8) * 0x1p-24f;
  if (v)
    *v = float(reverse_bits(laine_karras(sobol1_reversed(idx), static_cast<std::uint32_t>(h >> 16) ^ 0x68bc21ebu)) >> 8) *
         0x1p-24f;
}

// Per-lane arrays of a batch. State columns move when paths are dropped;
// the others hold one bounce's values.
struct Lanes {
  enum F {
    // state
    ox, oy, oz, dx, dy, dz, br, bg, bb, Lr, Lg, Lb, prev_pdf, ppx, ppy, ppz,
    kStateF,
    // bounce
    px = kStateF, py, pz, nx, ny, nz, sx, sy, sz, tx, ty, tz, kr, kg, kb, ler, leg, leb, le_inv_area, thit,
    u_pick, u_lx, u_ly, u_bx, u_by, u_rr,
    sox, soy, soz, sdx, sdy, sdz, stmax, scr, scg, scb, kNumF
  };
  enum I { path, slot, sample, dim, depth, specular, kStateI, flags = kStateI, alive, tri, kNumI };
  enum U { h_pick, s_pick, h_l, s_l, s2_l, h_b, s_b, s2_b, h_rr, s_rr, usample, kNumU };
  std::vector<float> f;
  std::vector<std::int32_t> i;
  std::vector<std::uint32_t> u;
  // Each column's start, kept as pointers rather than base + c * stride: a
  // store through an int column could change an int stride, so the compiler
  // would read the stride again after every store.
  float* fp[kNumF] = {};
  std::int32_t* ip[kNumI] = {};
  std::uint32_t* up[kNumU] = {};
  Lanes() = default;
  Lanes(const Lanes&) = delete;  // the pointers are into this one's vectors
  Lanes& operator=(const Lanes&) = delete;
  void reserve(int n) {
    // Column stride: one cache line more than the lanes, so that columns do
    // not all fall into the same cache sets.
    const std::size_t cap = static_cast<std::size_t>(n) + kPad;
    f.assign(kNumF * cap, 0.0f);
    i.assign(kNumI * cap, 0);
    u.assign(kNumU * cap, 0u);
    for (int c = 0; c < kNumF; ++c) fp[c] = f.data() + c * cap;
    for (int c = 0; c < kNumI; ++c) ip[c] = i.data() + c * cap;
    for (int c = 0; c < kNumU; ++c) up[c] = u.data() + c * cap;
  }
  float* fcol(int c) const { return fp[c]; }
  std::int32_t* icol(int c) const { return ip[c]; }
  std::uint32_t* ucol(int c) const { return up[c]; }
};

struct TileRenderer {
  const PathParams& p;
  const Scene& scene;
  const Tables& tables;
  const DirectParams* direct = nullptr;  // non-null: the direct integrator (render_tile_wavefront_direct)
  std::uint64_t rays = 0, kernel_lanes = 0;
  int spp;
  bool pow2;
  Lanes lanes;
  // per path of the batch
  std::vector<Ray> camera;  // the camera ray in double (a scalar lane's first hit;
                            // direct: the chain's current ray)
  std::vector<PixelFootprint> chain_fp;  // direct: 2 per path, footprints reflected in mirrors
  std::vector<Color> chain_L, chain_beta;  // direct: per path, what direct_vertex added and its weight (double)
  std::vector<float> L;     // 3 per path
  std::vector<char> has_ray, camera_hit;
  // per pixel of the batch
  std::vector<PixelHashes> hashes;
  std::vector<PixelFootprint> footprints;
  std::vector<char> have_fp;
  std::vector<std::uint64_t> pixel_index;
  std::vector<int> pixel_start, keep;  // index_pixels, compact
  // per sample of one pixel (start_paths)
  std::vector<Vec2> offsets;
  std::vector<std::optional<Ray>> pixel_rays;
  std::vector<int> dims;
  Sampler scalar_sampler;

  TileRenderer(const PathParams& p_, const Scene& s, const Tables& t)
      : p(p_), scene(s), tables(t), spp(s.sensor().sampler.sample_count),
        pow2((spp & (spp - 1)) == 0), offsets(spp), pixel_rays(spp), dims(spp),
        scalar_sampler(s.sensor().sampler.seed, spp) {}

  void render(const Tile& tile, ImageBuffer& out, std::uint64_t& nonfinite, std::uint64_t& no_preimage);
  int start_paths(int x0, int y, int npix);
  void index_pixels(int n, int npix);
  template <typename Want, typename Fn>
  void packets(int npix, Want want, Fn fn);
  void trace_bounce(int n, int npix);
  void complete_hits(int n);
  wavefront::Hits hits;  // complete_hits' columns and tables (set by render)
  void complete_hit(int k, const RTCRayHit& rh);
  // complete_hit's flags but kSpecular, which depend on the depth alone;
  // trace_bounce sets bounce_flags to those of its lanes' depth (every live
  // lane of a batch is at the same depth: start_paths starts them at 0,
  // compact adds 1 to all).
  std::int32_t flags_at(int depth) const;
  std::int32_t bounce_flags = 0;
  // complete_hit's last dimension hashes, of pixel slot at dimension dim
  // (reset by trace_bounce: the slots are the batch's).
  struct {
    int slot = -1, dim = -1;
    std::uint64_t h[4] = {};
  } memo;
  void scalar_vertex(int k, const RTCRayHit& rh);
  void direct_hit(int k, const RTCRayHit& rh);
  void direct_scalar_vertex(int k, const RTCRayHit& rh);
  void draw_numbers(int n);
  void shadow_rays(int n, int npix);
  int compact(int n);
};

// Camera rays of npix pixels from (x0, y): the batch's lanes, in pixel and
// sample order. Returns the number of lanes.
int TileRenderer::start_paths(int x0, int y, int npix) {
  const Sensor& sensor = scene.sensor();
  const Filter& filter = *sensor.film.filter;
  const bool lens = sensor.needs_lens_sample();
  const bool fps = scene.has_markers() && filter.name() == "box" && filter.radius() == 0.5;
  const std::size_t paths = static_cast<std::size_t>(npix) * spp;
  camera.assign(paths, Ray{});
  if (direct) chain_L.assign(paths, Color::Zero()), chain_beta.assign(paths, Color::Ones());
  L.assign(3 * paths, 0.0f);
  has_ray.assign(paths, 0);
  camera_hit.assign(paths, 0);
  hashes.assign(npix, PixelHashes{});
  footprints.resize(npix);
  have_fp.assign(npix, 0);
  pixel_index.assign(npix, 0);
  int n = 0;
  Sampler sampler(sensor.sampler.seed, spp);
  for (int j = 0; j < npix; ++j) {
    const int x = x0 + j;
    const std::uint64_t pixel = static_cast<std::uint64_t>(y) * sensor.film.width + x;
    hashes[j].pixel_hash = mix_hash(sensor.sampler.seed, pixel);
    pixel_index[j] = pixel;
    if (fps) have_fp[j] = sensor.pixel_footprint(x, y, &footprints[j]);
    for (int s = 0; s < spp; ++s) {
      sampler.start(pixel, s);
      offsets[s] = filter.sample(sampler.get2d());
      if (lens) pixel_rays[s] = sensor.ray_for_sample(Vec2(x, y) + offsets[s], sampler.get2d());
      dims[s] = sampler.dimension();
    }
    if (!lens) sensor.rays_for_pixel_samples(x, y, offsets.data(), spp, pixel_rays.data());
    for (int s = 0; s < spp; ++s) {
      const std::optional<Ray>& ray = pixel_rays[s];
      if (!ray) continue;
      const int path = j * spp + s;
      camera[path] = *ray;
      if (have_fp[j]) camera[path].footprint = &footprints[j];
      has_ray[path] = 1;
      float* const o[6] = {lanes.fcol(Lanes::ox), lanes.fcol(Lanes::oy), lanes.fcol(Lanes::oz),
                           lanes.fcol(Lanes::dx), lanes.fcol(Lanes::dy), lanes.fcol(Lanes::dz)};
      for (int c = 0; c < 3; ++c) o[c][n] = float(ray->o[c]), o[3 + c][n] = float(ray->d[c]);
      for (int c : {Lanes::br, Lanes::bg, Lanes::bb}) lanes.fcol(c)[n] = 1.0f;
      for (int c : {Lanes::Lr, Lanes::Lg, Lanes::Lb, Lanes::prev_pdf, Lanes::ppx, Lanes::ppy, Lanes::ppz})
        lanes.fcol(c)[n] = 0.0f;
      lanes.icol(Lanes::path)[n] = path;
      lanes.icol(Lanes::slot)[n] = j;
      lanes.icol(Lanes::sample)[n] = s;
      lanes.icol(Lanes::dim)[n] = dims[s];
      lanes.icol(Lanes::depth)[n] = 0;
      lanes.icol(Lanes::specular)[n] = 1;
      ++n;
    }
  }
  return n;
}

// A hit the kernels shade: its triangle and distance (wavefront::complete
// makes the point, the face frame and the material of them), the flags,
// the random numbers' hashes.
void TileRenderer::complete_hit(int k, const RTCRayHit& rh) {
  lanes.icol(Lanes::tri)[k] = tables.shapes[rh.hit.geomID].tri_first + static_cast<std::int32_t>(rh.hit.primID);
  lanes.fcol(Lanes::thit)[k] = rh.ray.tfar;
  const std::int32_t fl = bounce_flags | (lanes.icol(Lanes::specular)[k] ? wavefront::kSpecular : 0);
  lanes.icol(Lanes::flags)[k] = fl;
  if (!(fl & wavefront::kContinue)) return;
  // Dimensions in path_vertex's order: light pick, light 2-D, BSDF 1-D
  // (unused by diffuse), BSDF 2-D, roulette. A pixel's samples mostly ask
  // for the same ones one after another.
  const int slot = lanes.icol(Lanes::slot)[k], dim = lanes.icol(Lanes::dim)[k];
  if (slot != memo.slot || dim != memo.dim) {
    PixelHashes& ph = hashes[slot];
    memo.h[0] = ph.get(dim), memo.h[1] = ph.get(dim + 1), memo.h[2] = ph.get(dim + 4);
    memo.h[3] = (fl & wavefront::kRoulette) ? ph.get(dim + 6) : 0;
    memo.slot = slot, memo.dim = dim;
  }
  const std::uint64_t* h = memo.h;
  const int cols[4][3] = {{Lanes::h_pick, Lanes::s_pick, -1}, {Lanes::h_l, Lanes::s_l, Lanes::s2_l},
                          {Lanes::h_b, Lanes::s_b, Lanes::s2_b}, {Lanes::h_rr, Lanes::s_rr, -1}};
  for (int q = 0; q < 4; ++q) {
    lanes.ucol(cols[q][0])[k] = static_cast<std::uint32_t>(h[q]);
    lanes.ucol(cols[q][1])[k] = static_cast<std::uint32_t>(h[q] >> 32);
    if (cols[q][2] >= 0) lanes.ucol(cols[q][2])[k] = static_cast<std::uint32_t>(h[q] >> 16) ^ 0x68bc21ebu;
  }
  lanes.ucol(Lanes::usample)[k] = static_cast<std::uint32_t>(lanes.icol(Lanes::sample)[k]);
  if (!pow2) {
    const auto s = static_cast<std::uint32_t>(lanes.icol(Lanes::sample)[k]), n_ = static_cast<std::uint32_t>(spp);
    scalar_draw(h[0], s, n_, &lanes.fcol(Lanes::u_pick)[k], nullptr);
    scalar_draw(h[1], s, n_, &lanes.fcol(Lanes::u_lx)[k], &lanes.fcol(Lanes::u_ly)[k]);
    scalar_draw(h[2], s, n_, &lanes.fcol(Lanes::u_bx)[k], &lanes.fcol(Lanes::u_by)[k]);
    if (fl & wavefront::kRoulette) scalar_draw(h[3], s, n_, &lanes.fcol(Lanes::u_rr)[k], nullptr);
  }
}

// path_vertex's decisions at depth that depend on the depth alone.
std::int32_t TileRenderer::flags_at(int depth) const {
  std::int32_t fl = wavefront::kShade;
  const bool emission_allowed = p.max_depth < 0 || depth < p.max_depth;
  if (emission_allowed && !(depth == 0 && p.hide_emitters)) fl |= wavefront::kEmission;
  if (!(p.max_depth >= 0 && depth + 2 > p.max_depth)) {
    fl |= wavefront::kContinue;
    if (depth + 1 >= p.rr_depth) fl |= wavefront::kRoulette;
  }
  return fl;
}

// Any other surface: path_vertex in double, shadow ray and all.
void TileRenderer::scalar_vertex(int k, const RTCRayHit& rh) {
  const int path = lanes.icol(Lanes::path)[k], depth = lanes.icol(Lanes::depth)[k];
  Ray ray;
  if (depth == 0) {
    ray = camera[path];
  } else {
    ray.o = Vec3(lanes.fcol(Lanes::ox)[k], lanes.fcol(Lanes::oy)[k], lanes.fcol(Lanes::oz)[k]);
    ray.d = Vec3(lanes.fcol(Lanes::dx)[k], lanes.fcol(Lanes::dy)[k], lanes.fcol(Lanes::dz)[k]);
  }
  SurfaceInteraction si;
  if (!scene.finish_hit(ray, rh.hit.instID[0], rh.hit.geomID, rh.hit.primID, rh.ray.tfar, &si)) return;
  si.footprint = ray.footprint;
  if (depth == 0) camera_hit[path] = 1;
  PathState st;
  st.L = Color(lanes.fcol(Lanes::Lr)[k], lanes.fcol(Lanes::Lg)[k], lanes.fcol(Lanes::Lb)[k]);
  st.beta = Color(lanes.fcol(Lanes::br)[k], lanes.fcol(Lanes::bg)[k], lanes.fcol(Lanes::bb)[k]);
  st.specular = lanes.icol(Lanes::specular)[k] != 0;
  st.prev_pdf = lanes.fcol(Lanes::prev_pdf)[k];
  st.prev_p = Vec3(lanes.fcol(Lanes::ppx)[k], lanes.fcol(Lanes::ppy)[k], lanes.fcol(Lanes::ppz)[k]);
  scalar_sampler.start(pixel_index[lanes.icol(Lanes::slot)[k]], lanes.icol(Lanes::sample)[k]);
  scalar_sampler.set_dimension(lanes.icol(Lanes::dim)[k]);
  PixelFootprint reflected;
  const auto next = path_vertex(p, scene, ray, si, depth, st, scalar_sampler, rays, &reflected);
  float* const Lc[3] = {lanes.fcol(Lanes::Lr), lanes.fcol(Lanes::Lg), lanes.fcol(Lanes::Lb)};
  float* const Bc[3] = {lanes.fcol(Lanes::br), lanes.fcol(Lanes::bg), lanes.fcol(Lanes::bb)};
  for (int c = 0; c < 3; ++c) Lc[c][k] = float(st.L[c]), Bc[c][k] = float(st.beta[c]);
  if (!next) return;
  lanes.icol(Lanes::alive)[k] = 1;
  lanes.icol(Lanes::specular)[k] = st.specular;
  lanes.icol(Lanes::dim)[k] = scalar_sampler.dimension();
  lanes.fcol(Lanes::prev_pdf)[k] = float(st.prev_pdf);
  float* const P[3] = {lanes.fcol(Lanes::ppx), lanes.fcol(Lanes::ppy), lanes.fcol(Lanes::ppz)};
  float* const O[3] = {lanes.fcol(Lanes::ox), lanes.fcol(Lanes::oy), lanes.fcol(Lanes::oz)};
  float* const D[3] = {lanes.fcol(Lanes::dx), lanes.fcol(Lanes::dy), lanes.fcol(Lanes::dz)};
  for (int c = 0; c < 3; ++c) P[c][k] = float(st.prev_p[c]), O[c][k] = float(next->o[c]), D[c][k] = float(next->d[c]);
}

// ---- direct ----------------------------------------------------------------
// A direct camera path is in its chain (Lanes::specular set: the camera and
// delta surfaces so far) until its first non-delta surface, which gets the
// light sample and the BSDF sample; the BSDF sample's ray then only
// collects the emission it reaches (MIS against the light sample), exactly
// path's last segment with max_depth. DirectIntegrator::Li's dimension
// order is path_vertex's without roulette, so complete_hit's draws serve.
// What the scalar vertex adds is kept per path in double (chain_L, with the
// chain's weight chain_beta), so that a path the kernels never shade (an
// emitter or a tag seen through mirrors) is summed as the scalar loop sums
// it: the closed-form mirror tests hold to 1e-12.

// Where a hit is shaded. In the chain: on the kernels' surfaces by the
// kernels (complete_hit's flags, with no roulette: PathParams of
// render_tile_wavefront_direct), but emitters, which go to the scalar
// vertex (their emission at weight 1, in double), as every other surface
// does. After the first non-delta surface: only an emitter's surface
// matters (the kernels' emission, or the scalar vertex's), and the path ends.
void TileRenderer::direct_hit(int k, const RTCRayHit& rh) {
  const bool top = rh.hit.instID[0] == RTC_INVALID_GEOMETRY_ID;
  const ShapeInfo* info = top ? &tables.shapes[rh.hit.geomID] : nullptr;
  const bool kernel = info && info->mesh;
  if (lanes.icol(Lanes::specular)[k]) {
    if (!kernel || info->ler != 0 || info->leg != 0 || info->leb != 0) return direct_scalar_vertex(k, rh);
    complete_hit(k, rh);
    ++kernel_lanes;
    if (lanes.icol(Lanes::depth)[k] == 0) camera_hit[lanes.icol(Lanes::path)[k]] = 1;
    return;
  }
  if (top && !scene.shapes()[rh.hit.geomID]->emitter) return;  // no light reached
  if (!kernel) return direct_scalar_vertex(k, rh);
  complete_hit(k, rh);
  ++kernel_lanes;
  lanes.icol(Lanes::flags)[k] &= ~wavefront::kContinue;
}

// Any other surface: in the chain, direct_vertex in double on the chain's
// exact ray (mirrors, glass, AprilTags, emitters and every surface the
// kernels do not shade, whose direct light it traces itself); after the
// kernels' BSDF sample, the emission reached, MIS-weighted as path_vertex
// weighs it.
void TileRenderer::direct_scalar_vertex(int k, const RTCRayHit& rh) {
  const int path = lanes.icol(Lanes::path)[k], depth = lanes.icol(Lanes::depth)[k];
  Color& L = chain_L[path];
  SurfaceInteraction si;
  if (!lanes.icol(Lanes::specular)[k]) {
    const Ray ray{Vec3(lanes.fcol(Lanes::ox)[k], lanes.fcol(Lanes::oy)[k], lanes.fcol(Lanes::oz)[k]),
                  Vec3(lanes.fcol(Lanes::dx)[k], lanes.fcol(Lanes::dy)[k], lanes.fcol(Lanes::dz)[k]), 0.0, kInf};
    if (!scene.finish_hit(ray, rh.hit.instID[0], rh.hit.geomID, rh.hit.primID, rh.ray.tfar, &si)) return;
    if (!si.shape->emitter) return;
    const Color Le = si.shape->emitter->eval_surface(si);
    if (is_black(Le)) return;
    const Vec3 prev_p(lanes.fcol(Lanes::ppx)[k], lanes.fcol(Lanes::ppy)[k], lanes.fcol(Lanes::ppz)[k]);
    const Color beta(lanes.fcol(Lanes::br)[k], lanes.fcol(Lanes::bg)[k], lanes.fcol(Lanes::bb)[k]);
    L += beta * Le * mis_power(lanes.fcol(Lanes::prev_pdf)[k], light_pdf_area(scene, prev_p, si));
    return;
  }
  const Ray& ray = camera[path];
  if (!scene.finish_hit(ray, rh.hit.instID[0], rh.hit.geomID, rh.hit.primID, rh.ray.tfar, &si)) return;
  si.footprint = ray.footprint;
  if (depth == 0) camera_hit[path] = 1;
  scalar_sampler.start(pixel_index[lanes.icol(Lanes::slot)[k]], lanes.icol(Lanes::sample)[k]);
  scalar_sampler.set_dimension(lanes.icol(Lanes::dim)[k]);
  Color& beta = chain_beta[path];
  const auto next = direct_vertex(*direct, scene, ray, si, depth, beta, L, scalar_sampler, rays,
                                  &chain_fp[2 * static_cast<std::size_t>(path) + (depth & 1)]);
  if (!next) return;
  lanes.icol(Lanes::alive)[k] = 1;
  lanes.icol(Lanes::dim)[k] = scalar_sampler.dimension();
  camera[path] = *next;
  float* const B[3] = {lanes.fcol(Lanes::br), lanes.fcol(Lanes::bg), lanes.fcol(Lanes::bb)};
  float* const O[3] = {lanes.fcol(Lanes::ox), lanes.fcol(Lanes::oy), lanes.fcol(Lanes::oz)};
  float* const D[3] = {lanes.fcol(Lanes::dx), lanes.fcol(Lanes::dy), lanes.fcol(Lanes::dz)};
  for (int c = 0; c < 3; ++c) B[c][k] = float(beta[c]), O[c][k] = float(next->o[c]), D[c][k] = float(next->d[c]);
}

// The live lanes are in path order (pixel, then sample): start_paths makes
// them so and compact keeps it. Lanes pixel_start[j] .. pixel_start[j + 1]
// - 1 are pixel j's.
void TileRenderer::index_pixels(int n, int npix) {
  const std::int32_t* slot = lanes.icol(Lanes::slot);
  pixel_start.resize(npix + 1);
  int k = 0;
  for (int j = 0; j < npix; ++j) {
    pixel_start[j] = k;
    while (k < n && slot[k] == j) ++k;
  }
  pixel_start[npix] = n;
}

// Calls fn(lanes, count) for packets of at most 16 lanes among those with
// want(k), each of one packet group's lanes in pixel and sample order (the
// batch starts at a group's first pixel): a packet holds the same rays
// however the pixels are tiled and batched, so Embree (which may trace a
// packet's rays together or one by one, by how many are active) gives the
// same hits whatever the tile size or crop.
template <typename Want, typename Fn>
void TileRenderer::packets(int npix, Want want, Fn fn) {
  int lanes_of[16];
  for (int j0 = 0; j0 < npix; j0 += kGroup) {
    int m = 0;
    for (int k = pixel_start[j0]; k < pixel_start[std::min(j0 + kGroup, npix)]; ++k) {
      if (!want(k)) continue;
      lanes_of[m++] = k;
      if (m == 16) fn(lanes_of, m), m = 0;
    }
    if (m) fn(lanes_of, m);
  }
}

// Traces every lane's ray and completes its hit: kernel lanes get their
// triangle and flags (complete_hits fills in the rest), the others are
// shaded here.
void TileRenderer::trace_bounce(int n, int npix) {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  const float* O[6] = {lanes.fcol(Lanes::ox), lanes.fcol(Lanes::oy), lanes.fcol(Lanes::oz),
                       lanes.fcol(Lanes::dx), lanes.fcol(Lanes::dy), lanes.fcol(Lanes::dz)};
  std::int32_t* flags = lanes.icol(Lanes::flags);
  std::int32_t* alive = lanes.icol(Lanes::alive);
  const int npad = (n + kPad - 1) / kPad * kPad;
  std::fill(flags, flags + npad, 0);
  std::fill(alive, alive + npad, 0);
  std::fill(lanes.icol(Lanes::tri), lanes.icol(Lanes::tri) + npad, -1);
  index_pixels(n, npix);
  const int depth = lanes.icol(Lanes::depth)[0];  // every lane's (bounce_flags)
  bounce_flags = flags_at(depth);
  memo.slot = -1;
  // Every lane traces, so packets() would make each packet a run of
  // consecutive lanes: the rays are copied a run at a time. Lanes past the
  // run's end are inactive copies of its first ray, as packets() has them.
  alignas(64) RTCRayHit16 packet;
  alignas(64) int valid[16];
  std::fill_n(packet.ray.tnear, 16, 0.0f);
  std::fill_n(packet.ray.mask, 16, 0xFFFFFFFFu);
  std::fill_n(packet.ray.flags, 16, 0u);
  std::fill_n(packet.ray.time, 16, 0.0f);
  float* const dst[6] = {packet.ray.org_x, packet.ray.org_y, packet.ray.org_z,
                         packet.ray.dir_x, packet.ray.dir_y, packet.ray.dir_z};
  const std::int32_t* path = lanes.icol(Lanes::path);
  for (int j0 = 0; j0 < npix; j0 += kGroup) {
    const int end = pixel_start[std::min(j0 + kGroup, npix)];
    for (int k0 = pixel_start[j0]; k0 < end; k0 += 16) {
      const int m = std::min(16, end - k0);
      // Reads up to 15 lanes past the live ones: the columns have kPad spare.
      for (int c = 0; c < 6; ++c) {
        std::copy_n(O[c] + k0, 16, dst[c]);
        std::fill(dst[c] + m, dst[c] + 16, O[c][k0]);
      }
      for (int q = 0; q < 16; ++q) valid[q] = q < m ? -1 : 0;
      std::fill_n(packet.ray.tfar, 16, std::numeric_limits<float>::infinity());
      std::fill_n(packet.hit.geomID, 16, RTC_INVALID_GEOMETRY_ID);
      std::fill_n(packet.hit.instID[0], 16, RTC_INVALID_GEOMETRY_ID);
      rtcIntersect16(valid, scene.embree_scene(), &ctx, &packet);
      rays += m;
      for (int q = 0; q < m; ++q) {
        const int k = k0 + q;
        RTCRayHit rh;
        rh.ray.tfar = packet.ray.tfar[q];
        rh.hit.geomID = packet.hit.geomID[q];
        rh.hit.primID = packet.hit.primID[q];
        rh.hit.instID[0] = packet.hit.instID[0][q];
        if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) continue;  // no environment: the path ends
        if (direct) {
          direct_hit(k, rh);
        } else if (rh.hit.instID[0] == RTC_INVALID_GEOMETRY_ID && tables.shapes[rh.hit.geomID].mesh) {
          complete_hit(k, rh);
          ++kernel_lanes;
          if (depth == 0) camera_hit[path[k]] = 1;
        } else {
          scalar_vertex(k, rh);
        }
      }
    }
  }
}

// The kernel lanes' points, frames and materials.
void TileRenderer::complete_hits(int n) {
  hits.n = (n + kPad - 1) / kPad * kPad;
  wavefront::complete(hits);
}

void TileRenderer::draw_numbers(int n) {
  if (!pow2) return;  // drawn per lane (complete_hit)
  const int npad = (n + kPad - 1) / kPad * kPad;
  wavefront::Draws d;
  d.n = npad;
  d.mask = static_cast<std::uint32_t>(spp - 1);
  d.sample = lanes.ucol(Lanes::usample);
  const int cols[4][5] = {{Lanes::h_pick, Lanes::s_pick, Lanes::s_pick, Lanes::u_pick, -1},
                          {Lanes::h_l, Lanes::s_l, Lanes::s2_l, Lanes::u_lx, Lanes::u_ly},
                          {Lanes::h_b, Lanes::s_b, Lanes::s2_b, Lanes::u_bx, Lanes::u_by},
                          {Lanes::h_rr, Lanes::s_rr, Lanes::s_rr, Lanes::u_rr, -1}};
  // Roulette's number only at depths that play it (the kernels read it
  // under kRoulette alone).
  const int sets = (bounce_flags & wavefront::kRoulette) ? 4 : 3;
  for (int q = 0; q < sets; ++q) {
    const int* c = cols[q];
    d.idx_hash = lanes.ucol(c[0]), d.seed = lanes.ucol(c[1]), d.seed2 = lanes.ucol(c[2]);
    d.u = lanes.fcol(c[3]);
    d.v = c[4] >= 0 ? lanes.fcol(c[4]) : nullptr;
    wavefront::draw(d);
  }
}

// Shadow rays of the kernel lanes; the light they carry when unblocked.
void TileRenderer::shadow_rays(int n, int npix) {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  const std::int32_t* flags = lanes.icol(Lanes::flags);
  const float* tmax = lanes.fcol(Lanes::stmax);
  for (int k = 0; k < n; ++k) {
    if (!(flags[k] & wavefront::kShade) || !lanes.icol(Lanes::alive)[k]) continue;
    lanes.icol(Lanes::dim)[k] += (flags[k] & wavefront::kRoulette) ? 7 : 6;
    lanes.icol(Lanes::specular)[k] = 0;
  }
  const float* S[6] = {lanes.fcol(Lanes::sox), lanes.fcol(Lanes::soy), lanes.fcol(Lanes::soz),
                       lanes.fcol(Lanes::sdx), lanes.fcol(Lanes::sdy), lanes.fcol(Lanes::sdz)};
  const auto want = [&](int k) { return (flags[k] & wavefront::kShade) && tmax[k] > 0; };
  packets(npix, want, [&](const int* ks, int m) {
    alignas(64) RTCRay16 packet;
    alignas(64) int valid[16];
    for (int q = 0; q < 16; ++q) {
      const int k = ks[q < m ? q : 0];
      valid[q] = q < m ? -1 : 0;
      packet.org_x[q] = S[0][k], packet.org_y[q] = S[1][k], packet.org_z[q] = S[2][k];
      packet.dir_x[q] = S[3][k], packet.dir_y[q] = S[4][k], packet.dir_z[q] = S[5][k];
      packet.tnear[q] = 0.0f;
      packet.tfar[q] = tmax[k];
      packet.mask[q] = 0xFFFFFFFFu;
      packet.flags[q] = 0;
      packet.time[q] = 0;
    }
    rtcOccluded16(valid, scene.embree_scene(), &ctx, &packet);
    rays += m;
    for (int q = 0; q < m; ++q) {
      if (packet.tfar[q] < 0) continue;  // blocked
      const int k = ks[q];
      lanes.fcol(Lanes::Lr)[k] += lanes.fcol(Lanes::scr)[k];
      lanes.fcol(Lanes::Lg)[k] += lanes.fcol(Lanes::scg)[k];
      lanes.fcol(Lanes::Lb)[k] += lanes.fcol(Lanes::scb)[k];
    }
  });
}

// Records the radiance of the paths that ended and moves the live lanes
// down over them, in order (index_pixels relies on it). Returns the number
// of live lanes.
int TileRenderer::compact(int n) {
  const std::int32_t* alive = lanes.icol(Lanes::alive);
  const std::int32_t* path = lanes.icol(Lanes::path);
  keep.resize(n);
  int m = 0;
  for (int k = 0; k < n; ++k) {
    if (alive[k]) {
      keep[m++] = k;
      continue;
    }
    float* const out = &L[3 * static_cast<std::size_t>(path[k])];
    out[0] = lanes.fcol(Lanes::Lr)[k], out[1] = lanes.fcol(Lanes::Lg)[k], out[2] = lanes.fcol(Lanes::Lb)[k];
  }
  if (m < n) {
    // keep[i] >= i: copying upwards in place reads each lane before it is overwritten.
    for (int c = 0; c < Lanes::kStateF; ++c) {
      float* col = lanes.fcol(c);
      for (int i = 0; i < m; ++i) col[i] = col[keep[i]];
    }
    for (int c = 0; c < Lanes::kStateI; ++c) {
      std::int32_t* col = lanes.icol(c);
      for (int i = 0; i < m; ++i) col[i] = col[keep[i]];
    }
  }
  std::int32_t* depth = lanes.icol(Lanes::depth);
  for (int i = 0; i < m; ++i) ++depth[i];
  return m;
}

void TileRenderer::render(const Tile& tile, ImageBuffer& out, std::uint64_t& nonfinite, std::uint64_t& no_preimage) {
  const Sensor& sensor = scene.sensor();
  const int ox = sensor.film.crop_x, oy = sensor.film.crop_y;
  const bool alpha = out.channels.size() == 4;
  // The whole packet groups of the tile's pixels (film x), in batches of whole groups.
  const int gx0 = tile.x0 / kGroup * kGroup;
  const int gx1 = std::min((tile.x1 + kGroup - 1) / kGroup * kGroup, sensor.film.width);
  const int batch_pixels =
      kGroup * std::max(1, std::min((gx1 - gx0 + kGroup - 1) / kGroup, kBatchPaths / std::max(1, spp * kGroup)));
  lanes.reserve((batch_pixels * spp + kPad - 1) / kPad * kPad);
  wavefront::Bounce b;
  b.sel = float(1.0 / static_cast<double>(scene.emitters().size()));
  b.lights = &tables.lights;
  b.flags = lanes.icol(Lanes::flags);
  b.alive = lanes.icol(Lanes::alive);
  // The hit's columns: complete_hits writes them, the shading kernel reads them.
  const auto hit_columns = [this](auto& x) {
    x.px = lanes.fcol(Lanes::px), x.py = lanes.fcol(Lanes::py), x.pz = lanes.fcol(Lanes::pz);
    x.nx = lanes.fcol(Lanes::nx), x.ny = lanes.fcol(Lanes::ny), x.nz = lanes.fcol(Lanes::nz);
    x.sx = lanes.fcol(Lanes::sx), x.sy = lanes.fcol(Lanes::sy), x.sz = lanes.fcol(Lanes::sz);
    x.tx = lanes.fcol(Lanes::tx), x.ty = lanes.fcol(Lanes::ty), x.tz = lanes.fcol(Lanes::tz);
    x.kr = lanes.fcol(Lanes::kr), x.kg = lanes.fcol(Lanes::kg), x.kb = lanes.fcol(Lanes::kb);
    x.ler = lanes.fcol(Lanes::ler), x.leg = lanes.fcol(Lanes::leg), x.leb = lanes.fcol(Lanes::leb);
    x.le_inv_area = lanes.fcol(Lanes::le_inv_area);
  };
  hit_columns(hits);
  hits.tri = lanes.icol(Lanes::tri), hits.t = lanes.fcol(Lanes::thit);
  hits.ox = lanes.fcol(Lanes::ox), hits.oy = lanes.fcol(Lanes::oy), hits.oz = lanes.fcol(Lanes::oz);
  hits.dx = lanes.fcol(Lanes::dx), hits.dy = lanes.fcol(Lanes::dy), hits.dz = lanes.fcol(Lanes::dz);
  const Tables& t = tables;
  hits.tnx = t.tnx.data(), hits.tny = t.tny.data(), hits.tnz = t.tnz.data(), hits.tpd = t.tpd.data();
  hits.tsx = t.tsx.data(), hits.tsy = t.tsy.data(), hits.tsz = t.tsz.data();
  hits.ttx = t.ttx.data(), hits.tty = t.tty.data(), hits.ttz = t.ttz.data();
  hits.tshape = t.tshape.data();
  hits.skr = t.skr.data(), hits.skg = t.skg.data(), hits.skb = t.skb.data();
  hits.sler = t.sler.data(), hits.sleg = t.sleg.data(), hits.sleb = t.sleb.data(), hits.sinv_area = t.sinv_area.data();
  hit_columns(b);
  b.dx = lanes.fcol(Lanes::dx), b.dy = lanes.fcol(Lanes::dy), b.dz = lanes.fcol(Lanes::dz);
  b.u_pick = lanes.fcol(Lanes::u_pick), b.u_lx = lanes.fcol(Lanes::u_lx), b.u_ly = lanes.fcol(Lanes::u_ly);
  b.u_bx = lanes.fcol(Lanes::u_bx), b.u_by = lanes.fcol(Lanes::u_by), b.u_rr = lanes.fcol(Lanes::u_rr);
  b.br = lanes.fcol(Lanes::br), b.bg = lanes.fcol(Lanes::bg), b.bb = lanes.fcol(Lanes::bb);
  b.Lr = lanes.fcol(Lanes::Lr), b.Lg = lanes.fcol(Lanes::Lg), b.Lb = lanes.fcol(Lanes::Lb);
  b.prev_pdf = lanes.fcol(Lanes::prev_pdf);
  b.ppx = lanes.fcol(Lanes::ppx), b.ppy = lanes.fcol(Lanes::ppy), b.ppz = lanes.fcol(Lanes::ppz);
  // The continuation ray replaces the lane's ray in place.
  b.ox = lanes.fcol(Lanes::ox), b.oy = lanes.fcol(Lanes::oy), b.oz = lanes.fcol(Lanes::oz);
  b.ndx = lanes.fcol(Lanes::dx), b.ndy = lanes.fcol(Lanes::dy), b.ndz = lanes.fcol(Lanes::dz);
  b.sox = lanes.fcol(Lanes::sox), b.soy = lanes.fcol(Lanes::soy), b.soz = lanes.fcol(Lanes::soz);
  b.sdx = lanes.fcol(Lanes::sdx), b.sdy = lanes.fcol(Lanes::sdy), b.sdz = lanes.fcol(Lanes::sdz);
  b.stmax = lanes.fcol(Lanes::stmax);
  b.scr = lanes.fcol(Lanes::scr), b.scg = lanes.fcol(Lanes::scg), b.scb = lanes.fcol(Lanes::scb);
  for (int y = tile.y0; y < tile.y1; ++y) {
    for (int x0 = gx0; x0 < gx1; x0 += batch_pixels) {
      const int npix = std::min(batch_pixels, gx1 - x0);
      for (int n = start_paths(x0, y, npix); n > 0; n = compact(n)) {
        trace_bounce(n, npix);
        complete_hits(n);
        draw_numbers(n);
        b.n = (n + kPad - 1) / kPad * kPad;
        wavefront::shade(b);
        shadow_rays(n, npix);
      }
      for (int j = std::max(0, tile.x0 - x0); j < std::min(npix, tile.x1 - x0); ++j) {  // the tile's own pixels
        Color sum = Color::Zero();
        int missing = 0, hits = 0;
        for (int s = 0; s < spp; ++s) {
          const int path = j * spp + s;
          if (!has_ray[path]) {
            ++missing;
            continue;
          }
          hits += camera_hit[path];
          Color v(L[3 * path], L[3 * path + 1], L[3 * path + 2]);
          if (direct) v += chain_L[path];
          if (!v.isFinite().all()) {
            ++nonfinite;
            continue;
          }
          sum += v;
        }
        if (missing == spp) ++no_preimage;
        const Color v = missing < spp ? Color(sum / (spp - missing)) : Color(Color::Zero());
        const int x = x0 + j;
        for (int c = 0; c < 3; ++c) out.at(c, x - ox, y - oy) = v[c];
        if (alpha) out.at(3, x - ox, y - oy) = missing < spp ? double(hits) / (spp - missing) : 0.0;
      }
    }
  }
}

void run_tile(TileRenderer& r, const Tile& tile, ImageBuffer& out, RenderStats& stats) {
  std::uint64_t nonfinite = 0, no_preimage = 0;
  r.render(tile, out, nonfinite, no_preimage);
  stats.rays += r.rays;
  stats.samples += static_cast<std::uint64_t>(r.spp) * (tile.x1 - tile.x0) * (tile.y1 - tile.y0);
  stats.nonfinite += nonfinite;
  stats.no_preimage += no_preimage;
  g_kernel_lanes += r.kernel_lanes;
}

bool direct_served(const Scene& scene, const DirectParams& p) {
  return p.emitter_samples == 1 && p.bsdf_samples == 1 && serves_lights(scene);
}

}  // namespace

bool path_is_batched(const Scene& scene) { return !scene.has_delta_bsdf() && serves_lights(scene); }

bool direct_is_batched(const Scene& scene, const DirectParams& p) { return direct_served(scene, p); }

std::uint64_t batched_kernel_lanes() { return g_kernel_lanes.load(); }

WavefrontCache::WavefrontCache() = default;
WavefrontCache::~WavefrontCache() = default;

std::shared_ptr<const wavefront::SceneTables> WavefrontCache::tables(const Scene& scene) const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (tables_ && tables_->scene == &scene && tables_->scene_shapes == scene.shapes() &&
      tables_->scene_emitters == scene.emitters())
    return tables_;
  auto t = std::make_shared<wavefront::SceneTables>();
  t->scene = &scene;
  t->scene_shapes = scene.shapes();
  t->scene_emitters = scene.emitters();
  t->served = build_tables(scene, *t);
  tables_ = t;
  return t;
}

bool render_tile_wavefront(const PathParams& p, const Scene& scene, const Tile& tile, ImageBuffer& out,
                           RenderStats& stats, const WavefrontCache& cache) {
  if (scene.has_delta_bsdf()) return false;
  const std::shared_ptr<const wavefront::SceneTables> tables = cache.tables(scene);
  if (!tables->served) return false;
  TileRenderer r(p, scene, *tables);
  run_tile(r, tile, out, stats);
  return true;
}

// direct as path's core sees it: every emitter seen (but the camera's with
// hide_emitters), no roulette; direct_hit ends paths after their
// first non-delta surface.
bool render_tile_wavefront_direct(const DirectParams& p, const Scene& scene, const Tile& tile, ImageBuffer& out,
                                  RenderStats& stats, const WavefrontCache& cache) {
  if (p.emitter_samples != 1 || p.bsdf_samples != 1) return false;
  const std::shared_ptr<const wavefront::SceneTables> tables = cache.tables(scene);
  if (!tables->served) return false;
  PathParams pp;
  pp.max_depth = -1;
  pp.rr_depth = INT_MAX;
  pp.hide_emitters = p.hide_emitters;
  TileRenderer r(pp, scene, *tables);
  r.direct = &p;
  // A batch holds at most max(kGroup * spp, kBatchPaths) paths (TileRenderer::render).
  r.chain_fp.resize(2 * static_cast<std::size_t>(std::max(kGroup * r.spp, kBatchPaths)));
  run_tile(r, tile, out, stats);
  return true;
}

}  // namespace lfsim::render
