// aov: ground-truth layers from the ray through each pixel centre,
// unfiltered (docs/design.md "AOVs"). Primary rays are traced as 16-ray packets.
static const char* kDoc = R"(aov  (integrator)
  (no parameters)
Channels (EXR): depth (z in the camera frame of the first hit; 0 on a miss), normal.X/Y/Z (world),
  position.X/Y/Z (world), shape_id (scene order, -1 on a miss), tag_id (AprilTag id or -1),
  mirror_id (shape id of the mirror of the first specular bounce, -1 if the first hit is not a mirror),
  through.position.X/Y/Z, through.shape_id, through.tag_id (the first non-specular hit after
  following mirrors and refraction through glass: the unfolded point), emitter.coverage (at that
  hit, a lightfield emitter's coverage of the ray: 1 covered by captured rays, 0 given its
  fallback; -1 for anything else).
Example: <integrator type="aov"/>)";

#include <algorithm>
#include <array>
#include <cstddef>
#include <cmath>
#include <cstdint>
#include <limits>
#include <typeinfo>
#include <vector>

#include <embree3/rtcore.h>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "aov_kernels.h"
#include "lfsim/core/error.h"
#include "lfsim/render/internal/embree_ray.h"
#include "lfsim/render/base/bsdf.h"
#include "lfsim/render/integrators.h"
#include "lfsim/render/registry.h"
#include "lfsim/render/scene.h"
#include "lfsim/render/shapes.h"

namespace lfsim::render {

const std::vector<std::string>& aov_channels() {
  static const std::vector<std::string> names = {
      "depth",      "normal.X",   "normal.Y",         "normal.Z",         "position.X",
      "position.Y", "position.Z", "shape_id",         "tag_id",           "mirror_id",
      "through.position.X", "through.position.Y", "through.position.Z", "through.shape_id",
      "through.tag_id", "emitter.coverage"};
  return names;
}

namespace {

enum Channel { kDepth, kNx, kNy, kNz, kPx, kPy, kPz, kShape, kTag, kMirror, kTPx, kTPy, kTPz, kTShape, kTTag, kCoverage, kChannels };
constexpr int kMaxSpecular = 16;

void write_through(double* px, const SurfaceInteraction& cur) {
  for (int k = 0; k < 3; ++k) px[kTPx + k] = cur.p[k];
  px[kTShape] = cur.shape_index;
  px[kTTag] = cur.shape->tag_id;
  px[kCoverage] = cur.shape->emitter ? cur.shape->emitter->coverage(cur) : -1;
}

// Unfold specular chains: mirrors reflect; glass refracts unless the light
// is totally reflected (u1 just below 1 selects refraction). The chain ends
// where the lobe sampled is not a delta (e.g. the painted back of a twosided
// mirror).
void follow_specular_chain(const Scene& scene, double* px, const SurfaceInteraction& si, std::uint64_t& rays) {
  SurfaceInteraction cur = si;
  for (int bounce = 0; bounce < kMaxSpecular; ++bounce) {
    const Bsdf* b = cur.shape->bsdf.get();
    const auto bs = b && b->has_delta() ? b->sample(cur, 1.0 - 1e-12, Vec2(0.5, 0.5)) : std::nullopt;
    if (!b || !b->has_delta() || (bs && !bs->delta)) {
      write_through(px, cur);
      return;
    }
    if (!bs) break;
    const Ray r{cur.spawn_origin(bs->wo), bs->wo, 0.0, kInf};
    ++rays;
    SurfaceInteraction next;
    if (!scene.intersect(r, &next)) break;
    // Ground truth must not depend on spawn_origin's margins (near grazing
    // it pushes the origin off the ray's line along the normal, by up to
    // 2e-5 (1 + |p|) m: 0.01 px at 4 m): Embree's hit names the primitive,
    // the point is recomputed on the exact ray from cur.p.
    const Ray exact{cur.p, bs->wo, 0.0, kInf};
    SurfaceInteraction refined;
    if (scene.finish_hit(exact, static_cast<unsigned>(next.shape_index), static_cast<unsigned>(next.prim_index),
                         static_cast<float>(next.t), &refined))
      next = refined;
    cur = next;
  }
  // The chain ended nowhere (escaped, a dead end, or too many bounces).
  for (int k = 0; k < 3; ++k) px[kTPx + k] = 0;
  px[kTShape] = px[kTTag] = px[kCoverage] = -1;
}

void write_hit(const Scene& scene, double* px, const SurfaceInteraction& si, const Rigid3& T_cam_world,
               std::uint64_t& rays) {
  px[kDepth] = (T_cam_world * si.p).z();
  for (int k = 0; k < 3; ++k) {
    px[kNx + k] = si.ng[k];
    px[kPx + k] = si.p[k];
  }
  px[kShape] = si.shape_index;
  px[kTag] = si.shape->tag_id;
  const Bsdf* bsdf = si.shape->bsdf.get();
  px[kMirror] = bsdf && bsdf->is_mirror_at(si) && si.sh.n.dot(si.wi) > 0 ? si.shape_index : -1;
  // A surface without a delta lobe ends the chain where it starts.
  if (!bsdf || !bsdf->has_delta()) write_through(px, si);
  else follow_specular_chain(scene, px, si, rays);
}

// Pixels are stored two channels at a time from registers (a pixel's 16
// doubles are 8 SSE2 stores; SSE2 is the x86-64 baseline, no dispatch),
// never through a copy on the stack that a 16-byte load would read back
// from two 8-byte stores.
struct PixelOut {
  double* dst;
  bool stream;
  template <bool Stream>
  void pair(int c, double a, double b) const {
#if defined(__SSE2__)
    const __m128d v = _mm_set_pd(b, a);
    if constexpr (Stream) _mm_stream_pd(dst + c, v);
    else _mm_storeu_pd(dst + c, v);
#else
    dst[c] = a;
    dst[c + 1] = b;
#endif
  }
  // f(pair) with the kind of store chosen once for the pixel.
  template <class F>
  void store(const F& f) const {
    // Through a copy of dst: a vector store may alias the PixelOut itself.
    const PixelOut px = *this;
    if (stream) f([&px](int c, double a, double b) { px.pair<true>(c, a, b); });
    else f([&px](int c, double a, double b) { px.pair<false>(c, a, b); });
  }
  void all(const double* v) const {
    store([&](auto pair) {
      for (int c = 0; c < kChannels; c += 2) pair(c, v[c], v[c + 1]);
    });
  }
  void miss() const {
    store([](auto pair) {
      pair(kDepth, 0, 0);
      pair(kNy, 0, 0);
      pair(kPx, 0, 0);
      pair(kPz, 0, -1);
      pair(kTag, -1, -1);
      pair(kTPx, 0, 0);
      pair(kTPz, 0, -1);
      pair(kTTag, -1, -1);
    });
  }
  // A hit whose layers need only the exact point and the geometric normal:
  // on a triangle mesh without delta lobes (so no mirror either: a mirror
  // side is a delta lobe, bsdf.h) and without an emitter, the specular chain
  // ends where it starts. interaction()'s own hit_point gives the same bits.
  void plain_hit(const Vec3& p, const Vec3& ng, double shape_index, double tag_id, double depth) const {
    store([&](auto pair) {
      pair(kDepth, depth, ng.x());
      pair(kNy, ng.y(), ng.z());
      pair(kPx, p.x(), p.y());
      pair(kPz, p.z(), shape_index);
      pair(kTag, tag_id, -1);
      pair(kTPx, p.x(), p.y());
      pair(kTPz, p.z(), shape_index);
      pair(kTTag, tag_id, -1);
    });
  }
};
static_assert(kDepth == 0 && kNy == 2 && kPx == 4 && kPz == 6 && kTag == 8 && kTPx == 10 && kTPz == 12 &&
              kTTag == 14 && kChannels == 16);

// What a tile's pass shares: the scene, the sensor, where pixels go, and
// which shapes take the plain path (decided on their first hit).
struct TilePass {
  const Scene& scene;
  const Sensor& sensor;
  ImageBuffer& out;
  Rigid3 T_cam_world;
  double depth_row[4];  // depth = (T_cam_world * p).z() = depth_row . (p, 1)
  int ox, oy;  // tiles are in film pixels, the image is the crop window
  std::uint64_t rays = 0, no_preimage = 0;
  bool use_packets = true;
  std::vector<const TriangleMesh*> plain_mesh;
  std::vector<char> classified;

  TilePass(const Scene& s, ImageBuffer& o)
      : scene(s), sensor(s.sensor()), out(o), T_cam_world(sensor.T_world_cam().inverse()),
        ox(sensor.film.crop_x), oy(sensor.film.crop_y), plain_mesh(s.shapes().size(), nullptr),
        classified(s.shapes().size(), 0) {
    LFSIM_CHECK_EQ(out.channels.size(), static_cast<std::size_t>(kChannels));
    for (int k = 0; k < 4; ++k) depth_row[k] = T_cam_world.matrix()(2, k);
  }
  // Streaming needs 16-byte aligned pixels (a pixel is 128 bytes).
  const bool stream = reinterpret_cast<std::uintptr_t>(out.data.data()) % 16 == 0;
  PixelOut pixel(int x, int y) {
    return {out.data.data() + (static_cast<std::size_t>(y - oy) * out.width + (x - ox)) * kChannels, stream};
  }
  // Makes the streamed pixels visible to whoever reads them after the tile.
  void done() const {
#if defined(__SSE2__)
    if (stream) _mm_sfence();
#endif
  }
  const TriangleMesh* plain(unsigned geom_id) {
    LFSIM_CHECK_LT(geom_id, classified.size());
    if (!classified[geom_id]) {
      classified[geom_id] = 1;
      const Shape& sh = *scene.shapes()[geom_id];
      // Exactly a TriangleMesh: a subclass might compute its hits otherwise.
      if (typeid(sh) == typeid(TriangleMesh) && !sh.emitter && (!sh.bsdf || !sh.bsdf->has_delta()))
        plain_mesh[geom_id] = static_cast<const TriangleMesh*>(&sh);
    }
    return plain_mesh[geom_id];
  }
  // Embree's hit (or miss: geom_id invalid) of the exact ray, completed.
  void finish(const PixelOut& px, const Ray& ray, unsigned inst_id, unsigned geom_id, unsigned prim_id, float tfar) {
    if (geom_id == RTC_INVALID_GEOMETRY_ID) {
      px.miss();
      return;
    }
    if (inst_id == RTC_INVALID_GEOMETRY_ID)
      if (const TriangleMesh* mesh = plain(geom_id)) {
        double t;
        Vec3 p;
        mesh->hit_point(ray, prim_id, tfar, &t, &p);
        if (!std::isfinite(t)) px.miss();
        else px.plain_hit(p, mesh->unit_normal(prim_id), static_cast<int>(geom_id), mesh->tag_id, (T_cam_world * p).z());
        return;
      }
    SurfaceInteraction si;
    if (!scene.finish_hit(ray, inst_id, geom_id, prim_id, tfar, &si)) {
      px.miss();
      return;
    }
    double v[kChannels];
    write_hit(scene, v, si, T_cam_world, rays);
    px.all(v);
  }

  // Packets of up to 16 pixel-centre rays: the tile's pixels in 4x4 blocks
  // (the most coherent 16-ray packets), scanned in tile order, block by
  // block and row by row inside a block, cut into runs of 16. A packet
  // keeps its rays in double precision for the exact hit points. Traced
  // with rtcIntersect16, or one ray at a time with rtcIntersect1 (the ray as
  // Scene::intersect passes it) when use_packets is false.
  struct Packet {
    RTCRayHit16 rh;
    alignas(64) int valid[16];
    aov_kernels::PacketRays ray;
    aov_kernels::PlanePoints pp;
    PixelOut px[16];
    const TriangleMesh* mesh[16];  // the plain mesh hit by each lane, if any
    int count = 0;
    Packet() {
      // What Embree never writes is set once.
      for (int k = 0; k < 16; ++k) {
        rh.ray.time[k] = 0;
        rh.ray.mask[k] = 0xFFFFFFFFu;
        rh.ray.id[k] = k;
        rh.ray.flags[k] = 0;
      }
    }
    Ray lane(int k) const {
      Ray r;
      r.o = Vec3(ray.ox[k], ray.oy[k], ray.oz[k]);
      r.d = Vec3(ray.dx[k], ray.dy[k], ray.dz[k]);
      r.tmin = ray.tmin[k];
      r.tmax = ray.tmax[k];
      return r;
    }
  };
  // The rays of a band of 4 rows, kChunk columns at a time (a multiple of
  // 4: no block straddles two chunks).
  static constexpr int kChunk = 64;
  struct Band {
    alignas(64) double ox[4][kChunk], oy[4][kChunk], oz[4][kChunk], dx[4][kChunk], dy[4][kChunk], dz[4][kChunk],
        tmin[4][kChunk], tmax[4][kChunk];
    char ok[4][kChunk];
    RayArrays row(int r) { return {ox[r], oy[r], oz[r], dx[r], dy[r], dz[r], tmin[r], tmax[r], ok[r]}; }
  };
  // Lanes k .. k + n - 1 of p from the band's row r, columns c .. c + n - 1
  // (a whole block row, n == 4, is copied a vector at a time).
  void put(Packet& p, int k, const Band& b, int r, int c, int n) {
    const auto copy = [&](double* dst, const double(&src)[4][kChunk]) {
      if (n == 4) std::copy_n(&src[r][c], 4, dst + k);
      else std::copy_n(&src[r][c], n, dst + k);
    };
    copy(p.ray.ox, b.ox), copy(p.ray.oy, b.oy), copy(p.ray.oz, b.oz);
    copy(p.ray.dx, b.dx), copy(p.ray.dy, b.dy), copy(p.ray.dz, b.dz);
    copy(p.ray.tmin, b.tmin), copy(p.ray.tmax, b.tmax);
    for (int i = 0; i < n; ++i) {
      p.ray.ok[k + i] = b.ok[r][c + i];
      no_preimage += !b.ok[r][c + i];
    }
  }
  // Traces p, as one packet or ray by ray, and gathers the first vertex and
  // normal of each plain mesh hit.
  void trace(Packet& p) {
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    if (use_packets) {
      rtcIntersect16(p.valid, scene.embree_scene(), &ctx, &p.rh);
      rays += p.count;
    } else
      for (int k = 0; k < p.count; ++k)
        if (p.valid[k]) {
          ++rays;
          RTCRayHit rh;
          set_embree_ray(rh, p.rh.ray, k);
          rtcIntersect1(scene.embree_scene(), &ctx, &rh);
          p.rh.ray.tfar[k] = rh.ray.tfar;
          p.rh.hit.geomID[k] = rh.hit.geomID;
          p.rh.hit.primID[k] = rh.hit.primID;
          p.rh.hit.instID[0][k] = rh.hit.instID[0];
        }
    // Neighbouring lanes mostly hit the same shape: its arrays are looked up once.
    unsigned last_id = RTC_INVALID_GEOMETRY_ID;
    const TriangleMesh* mesh = nullptr;
    const Vec3* positions = nullptr;
    const std::array<int, 3>* triangles = nullptr;
    for (int k = 0; k < p.count; ++k) {
      p.mesh[k] = nullptr;
      const unsigned geom_id = p.rh.hit.geomID[k];
      if (!p.valid[k] || geom_id == RTC_INVALID_GEOMETRY_ID || p.rh.hit.instID[0][k] != RTC_INVALID_GEOMETRY_ID)
        continue;
      if (geom_id != last_id) {
        last_id = geom_id;
        mesh = plain(geom_id);
        if (mesh) positions = mesh->data().positions.data(), triangles = mesh->data().triangles.data();
      }
      if (!mesh) continue;
      const unsigned prim = p.rh.hit.primID[k];
      const Vec3& p0 = positions[triangles[prim][0]];
      const Vec3& n = mesh->unit_normal(prim);
      p.pp.p0x[k] = p0.x(), p.pp.p0y[k] = p0.y(), p.pp.p0z[k] = p0.z();
      p.pp.nx[k] = n.x(), p.pp.ny[k] = n.y(), p.pp.nz[k] = n.z();
      p.mesh[k] = mesh;
    }
  }
  // The pixels of a traced packet's lanes k0 .. k1 - 1, once plane_points
  // has computed the exact points of all its plain hits at once; every other
  // hit is completed on its own.
  void finish(Packet& p, int k0, int k1) {
    for (int k = k0; k < k1; ++k) {
      const PixelOut& px = p.px[k];
      if (const TriangleMesh* mesh = p.mesh[k]) {
        if (!std::isfinite(p.pp.t[k])) px.miss();
        else
          px.plain_hit(Vec3(p.pp.px[k], p.pp.py[k], p.pp.pz[k]), Vec3(p.pp.nx[k], p.pp.ny[k], p.pp.nz[k]),
                       static_cast<int>(p.rh.hit.geomID[k]), mesh->tag_id, p.pp.depth[k]);
      } else if (p.valid[k])
        finish(px, p.lane(k), p.rh.hit.instID[0][k], p.rh.hit.geomID[k], p.rh.hit.primID[k], p.rh.ray.tfar[k]);
      else
        px.miss();
    }
  }
  void plane_points(Packet& p) {
    if (std::any_of(p.mesh, p.mesh + p.count, [](const TriangleMesh* m) { return m != nullptr; }))
      aov_kernels::plane_points(p.ray, p.rh.ray.tfar, depth_row, p.pp);
  }
  // All of a traced packet's pixels.
  void finish(Packet& p) {
    plane_points(p);
    finish(p, 0, p.count);
    p.count = 0;
  }
  // Three packets in flight, each a step behind the other: the one being
  // filled, the one filled (its lanes written as Embree reads them) and the
  // one traced. Embree loads each lane array as one vector, and so does
  // plane_points the gathered vertices: only stores made well before reach
  // the cache in time (as with set_embree_ray). The order of tracing is
  // unchanged.
  void run(const Tile& tile) {
    Packet pk[3];
    int step = 0;  // pk[step % 3] is being filled
    const auto at = [&](int s) -> Packet& { return pk[(s + 3) % 3]; };
    const auto advance = [&] {
      Packet& p = at(step);
      aov_kernels::to_embree(p.ray, p.count, p.rh, p.valid);
      // The pixels of the traced packet are stored half before and half
      // after tracing the next one: a whole packet's streaming stores at
      // once would fill the store buffer and wait for memory.
      Packet& done = at(step - 2);
      const int half = done.count / 2;
      if (done.count > 0) {
        plane_points(done);
        finish(done, 0, half);
      }
      if (at(step - 1).count > 0) trace(at(step - 1));
      if (done.count > 0) {
        finish(done, half, done.count);
        done.count = 0;
      }
      step = (step + 1) % 3;
    };
    Band band;
    for (int by = tile.y0; by < tile.y1; by += 4) {
      const int ye = std::min(by + 4, tile.y1);
      for (int xs = tile.x0; xs < tile.x1; xs += kChunk) {
        const int xce = std::min(xs + kChunk, tile.x1);
        for (int y = by; y < ye; ++y) sensor.centre_ray_arrays(y, xs, xce, band.row(y - by));
        for (int bx = xs; bx < xce; bx += 4) {
          const int xe = std::min(bx + 4, xce);
          for (int y = by; y < ye; ++y)
            for (int x = bx; x < xe;) {
              Packet& p = at(step);
              const int n = std::min(xe - x, 16 - p.count);
              put(p, p.count, band, y - by, x - xs, n);
              const PixelOut first = pixel(x, y);
              for (int i = 0; i < n; ++i) p.px[p.count + i] = {first.dst + i * kChannels, first.stream};
              p.count += n;
              x += n;
              if (p.count == 16) advance();
            }
        }
      }
    }
    // Drain: the last, partly filled packet (if any) and the two before it.
    if (at(step).count > 0) advance();
    for (int i = 0; i < 2; ++i) {
      Packet& done = at(step - 2);
      if (done.count > 0) finish(done);
      Packet& traced = at(step - 1);
      if (traced.count > 0) trace(traced);
      step = (step + 1) % 3;
    }
  }
};

class AovIntegrator final : public Integrator {
 public:
  explicit AovIntegrator(bool packets) : packets_(packets) {}
  std::string name() const override { return "aov"; }
  std::vector<std::string> channels() const override { return aov_channels(); }

  void render_tile(const Scene& scene, const Tile& tile, ImageBuffer& out, RenderStats& stats) const override {
    TilePass pass(scene, out);
    pass.use_packets = packets_;
    pass.run(tile);
    pass.done();
    stats.rays += pass.rays;
    stats.samples += static_cast<std::uint64_t>(tile.x1 - tile.x0) * (tile.y1 - tile.y0);
    stats.no_preimage += pass.no_preimage;
  }

 private:
  bool packets_;
};

}  // namespace

std::shared_ptr<Integrator> make_aov(bool packets) { return std::make_shared<AovIntegrator>(packets); }

LFSIM_EXPORT_PLUGIN(Integrator, "integrator", "aov", kDoc,
                    [](const scenes::SceneNode&, Builder&) { return make_aov(true); });

}  // namespace lfsim::render
