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

#include <cmath>

#include <embree3/rtcore.h>

#include "lfsim/core/error.h"
#include "lfsim/render/base/bsdf.h"
#include "lfsim/render/integrators.h"
#include "lfsim/render/registry.h"
#include "lfsim/render/scene.h"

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

enum Channel { kDepth, kNx, kNy, kNz, kPx, kPy, kPz, kShape, kTag, kMirror, kTPx, kTPy, kTPz, kTShape, kTTag, kCoverage };
constexpr int kMaxSpecular = 16;

class AovIntegrator final : public Integrator {
 public:
  explicit AovIntegrator(bool packets) : packets_(packets) {}
  std::string name() const override { return "aov"; }
  std::vector<std::string> channels() const override { return aov_channels(); }

  void render_tile(const Scene& scene, const Tile& tile, ImageBuffer& out, RenderStats& stats) const override {
    const Sensor& sensor = scene.sensor();
    const Rigid3 T_cam_world = sensor.T_world_cam().inverse();
    const int ox = sensor.film.crop_x, oy = sensor.film.crop_y;  // tiles in film pixels, image = crop window
    std::uint64_t rays = 0, no_preimage = 0;
    if (!packets_) {
      for (int y = tile.y0; y < tile.y1; ++y)
        for (int x = tile.x0; x < tile.x1; ++x) {
          const auto r = sensor.ray_for_pixel_centre(x, y);
          if (!r) {
            ++no_preimage;
            write_miss(out, x - ox, y - oy);
            continue;
          }
          ++rays;
          SurfaceInteraction si;
          if (scene.intersect(*r, &si)) write_hit(scene, out, x - ox, y - oy, si, T_cam_world, rays);
          else write_miss(out, x - ox, y - oy);
        }
      stats.rays += rays;
      stats.samples += static_cast<std::uint64_t>(tile.x1 - tile.x0) * (tile.y1 - tile.y0);
      stats.no_preimage += no_preimage;
      return;
    }
    RTCIntersectContext ctx;
    // Packets of up to 16 pixel-centre rays, scanned in tile order.
    // 4x4 pixel blocks: the most coherent 16-ray packets.
    std::vector<std::pair<int, int>> pix;
    pix.reserve(static_cast<std::size_t>(tile.x1 - tile.x0) * (tile.y1 - tile.y0));
    for (int by = tile.y0; by < tile.y1; by += 4)
      for (int bx = tile.x0; bx < tile.x1; bx += 4)
        for (int y = by; y < std::min(by + 4, tile.y1); ++y)
          for (int x = bx; x < std::min(bx + 4, tile.x1); ++x) pix.emplace_back(x, y);
    for (std::size_t start = 0; start < pix.size(); start += 16) {
      const std::size_t count = std::min<std::size_t>(16, pix.size() - start);
      RTCRayHit16 packet;
      alignas(64) int valid[16];
      Ray rays_d[16];
      for (int k = 0; k < 16; ++k) {
        valid[k] = 0;
        packet.ray.org_x[k] = packet.ray.org_y[k] = packet.ray.org_z[k] = 0;
        packet.ray.dir_x[k] = packet.ray.dir_y[k] = 0;
        packet.ray.dir_z[k] = 1;
        packet.ray.tnear[k] = 0;
        packet.ray.tfar[k] = -1;
        packet.ray.time[k] = 0;
        packet.ray.mask[k] = 0xFFFFFFFFu;
        packet.ray.id[k] = k;
        packet.ray.flags[k] = 0;
        packet.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
        packet.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
        if (static_cast<std::size_t>(k) >= count) continue;
        const auto [x, y] = pix[start + k];
        const auto r = sensor.ray_for_pixel_centre(x, y);
        if (!r) {
          ++no_preimage;
          continue;
        }
        rays_d[k] = *r;
        valid[k] = -1;
        packet.ray.org_x[k] = static_cast<float>(r->o.x());
        packet.ray.org_y[k] = static_cast<float>(r->o.y());
        packet.ray.org_z[k] = static_cast<float>(r->o.z());
        packet.ray.dir_x[k] = static_cast<float>(r->d.x());
        packet.ray.dir_y[k] = static_cast<float>(r->d.y());
        packet.ray.dir_z[k] = static_cast<float>(r->d.z());
        packet.ray.tnear[k] = static_cast<float>(r->tmin);
        packet.ray.tfar[k] = std::isinf(r->tmax) ? std::numeric_limits<float>::infinity()
                                                 : static_cast<float>(r->tmax);
      }
      rtcInitIntersectContext(&ctx);
      rtcIntersect16(valid, scene.embree_scene(), &ctx, &packet);
      rays += count;
      for (std::size_t k = 0; k < count; ++k) {
        const auto [x, y] = pix[start + k];
        SurfaceInteraction si;
        if (valid[k] && packet.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID &&
            scene.finish_hit(rays_d[k], packet.hit.instID[0][k], packet.hit.geomID[k], packet.hit.primID[k], packet.ray.tfar[k], &si))
          write_hit(scene, out, x - ox, y - oy, si, T_cam_world, rays);
        else
          write_miss(out, x - ox, y - oy);
      }
    }
    stats.rays += rays;
    stats.samples += static_cast<std::uint64_t>(tile.x1 - tile.x0) * (tile.y1 - tile.y0);
    stats.no_preimage += no_preimage;
  }

 private:
  bool packets_;

  static void write_miss(ImageBuffer& out, int x, int y) {
    for (int c = 0; c < static_cast<int>(out.channels.size()); ++c) out.at(c, x, y) = 0;
    out.at(kShape, x, y) = out.at(kTag, x, y) = out.at(kMirror, x, y) = -1;
    out.at(kTShape, x, y) = out.at(kTTag, x, y) = out.at(kCoverage, x, y) = -1;
  }

  static void write_hit(const Scene& scene, ImageBuffer& out, int x, int y, const SurfaceInteraction& si,
                        const Rigid3& T_cam_world, std::uint64_t& rays) {
    out.at(kDepth, x, y) = (T_cam_world * si.p).z();
    for (int k = 0; k < 3; ++k) {
      out.at(kNx + k, x, y) = si.ng[k];
      out.at(kPx + k, x, y) = si.p[k];
    }
    out.at(kShape, x, y) = si.shape_index;
    out.at(kTag, x, y) = si.shape->tag_id;
    const Bsdf* bsdf = si.shape->bsdf.get();
    out.at(kMirror, x, y) = bsdf && bsdf->is_mirror_at(si) && si.sh.n.dot(si.wi) > 0 ? si.shape_index : -1;
    // Unfold specular chains: mirrors reflect; glass refracts unless the
    // light is totally reflected (u1 just below 1 selects refraction). The
    // chain ends where the lobe sampled is not a delta (e.g. the painted back
    // of a twosided mirror).
    SurfaceInteraction cur = si;
    for (int bounce = 0; bounce < kMaxSpecular; ++bounce) {
      const Bsdf* b = cur.shape->bsdf.get();
      const auto bs = b && b->has_delta() ? b->sample(cur, 1.0 - 1e-12, Vec2(0.5, 0.5)) : std::nullopt;
      if (!b || !b->has_delta() || (bs && !bs->delta)) {
        for (int k = 0; k < 3; ++k) out.at(kTPx + k, x, y) = cur.p[k];
        out.at(kTShape, x, y) = cur.shape_index;
        out.at(kTTag, x, y) = cur.shape->tag_id;
        out.at(kCoverage, x, y) = cur.shape->emitter ? cur.shape->emitter->coverage(cur) : -1;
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
    for (int k = 0; k < 3; ++k) out.at(kTPx + k, x, y) = 0;
    out.at(kTShape, x, y) = out.at(kTTag, x, y) = out.at(kCoverage, x, y) = -1;
  }
};

}  // namespace

std::shared_ptr<Integrator> make_aov(bool packets) { return std::make_shared<AovIntegrator>(packets); }

LFSIM_EXPORT_PLUGIN(Integrator, "integrator", "aov", kDoc,
                    [](const scenes::SceneNode&, Builder&) { return make_aov(true); });

}  // namespace lfsim::render
