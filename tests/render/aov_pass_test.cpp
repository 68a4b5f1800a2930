// The aov pass's fast paths against the plain per-pixel computation they
// replace (docs/design.md "AOVs"):
//  - single rays and 16-ray packets write the same bits, whatever the tile
//    size (tiles that are not a multiple of 4 leave packets open across
//    blocks and rows) and thread count;
//  - every pixel equals what Scene::intersect (the full interaction of the
//    hit shape) gives on the ray of Sensor::ray_for_pixel_centre: depth,
//    normal, position and ids, bit for bit, and on surfaces without a delta
//    lobe the unfolded point is the hit itself;
//  - a row of pixel-centre rays is the rays of its pixels one by one, and the
//    centre directions (shared by sensors with the same intrinsics) are the
//    pose's rotation of the camera model's unprojection, bit for bit.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "lfsim/core/camera.h"
#include "lfsim/core/transform.h"
#include "lfsim/render/base/bsdf.h"
#include "lfsim/render/base/sensor.h"
#include "lfsim/render/integrators.h"
#include "lfsim/render/renderer.h"
#include "lfsim/render/scene.h"

namespace lfsim::render {
namespace {

ImageBuffer render_aov(const Scene& scene, bool packets, int tile_size, int threads) {
  RenderOptions opts;
  opts.threads = threads;
  opts.tile_size = tile_size;
  opts.progress = false;
  opts.quiet = true;
  return render_with(scene, *make_aov(packets), opts).image;
}

bool same_bits(const ImageBuffer& a, const ImageBuffer& b) {
  return a.width == b.width && a.height == b.height && a.channels == b.channels &&
         a.data.size() == b.data.size() &&
         std::memcmp(a.data.data(), b.data.data(), a.data.size() * sizeof(double)) == 0;
}

// Bit equality of doubles (0 == -0 would hide a sign the file keeps).
bool same(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

TEST(AovPass, SingleRaysAndPacketsWriteTheSameBits) {
  // tagroom: a distorted OpenCV camera (centre table), an area light; balls-tags:
  // a perspective sensor (near/far clip) and analytic spheres.
  for (const char* name : {"tagroom", "balls-tags"}) {
    const auto scene = load_scene(name);
    const ImageBuffer ref = render_aov(*scene, true, 32, 2);
    EXPECT_TRUE(same_bits(ref, render_aov(*scene, false, 32, 1))) << name;
    EXPECT_TRUE(same_bits(ref, render_aov(*scene, true, 13, 1))) << name << ", tiles of 13";
    EXPECT_TRUE(same_bits(ref, render_aov(*scene, false, 13, 2))) << name << ", tiles of 13";
  }
}

TEST(AovPass, EveryPixelIsTheFullInteractionOfItsCentreRay) {
  for (const char* name : {"tagroom", "balls-tags", "mybox-tags"}) {
    const auto scene = load_scene(name);
    const ImageBuffer img = render_aov(*scene, true, 32, 2);
    const Sensor& sensor = scene->sensor();
    const Rigid3 T_cam_world = sensor.T_world_cam().inverse();
    const int c_depth = img.channel("depth"), c_px = img.channel("position.X"), c_nx = img.channel("normal.X"),
              c_shape = img.channel("shape_id"), c_tag = img.channel("tag_id"),
              c_mirror = img.channel("mirror_id"), c_tpx = img.channel("through.position.X"),
              c_tshape = img.channel("through.shape_id"), c_cov = img.channel("emitter.coverage");
    ASSERT_GE(std::min({c_depth, c_px, c_nx, c_shape, c_tag, c_mirror, c_tpx, c_tshape, c_cov}), 0);
    int hits = 0, plain = 0, checked = 0;
    for (int y = 0; y < img.height; y += 7)
      for (int x = (y / 7) % 5; x < img.width; x += 5) {
        ++checked;
        const auto ray = sensor.ray_for_pixel_centre(x, y);
        SurfaceInteraction si;
        if (!ray || !scene->intersect(*ray, &si)) {
          EXPECT_EQ(img.at(c_shape, x, y), -1) << name << " " << x << ", " << y;
          EXPECT_EQ(img.at(c_depth, x, y), 0) << name << " " << x << ", " << y;
          continue;
        }
        ++hits;
        const std::string where = std::string(name) + " pixel " + std::to_string(x) + ", " + std::to_string(y);
        ASSERT_TRUE(same(img.at(c_depth, x, y), (T_cam_world * si.p).z())) << where;
        for (int k = 0; k < 3; ++k) {
          ASSERT_TRUE(same(img.at(c_px + k, x, y), si.p[k])) << where;
          ASSERT_TRUE(same(img.at(c_nx + k, x, y), si.ng[k])) << where;
        }
        ASSERT_EQ(img.at(c_shape, x, y), si.shape_index) << where;
        ASSERT_EQ(img.at(c_tag, x, y), si.shape->tag_id) << where;
        const Bsdf* bsdf = si.shape->bsdf.get();
        if ((!bsdf || !bsdf->has_delta()) && !si.shape->emitter) {
          ++plain;
          EXPECT_EQ(img.at(c_mirror, x, y), -1) << where;
          for (int k = 0; k < 3; ++k) ASSERT_TRUE(same(img.at(c_tpx + k, x, y), si.p[k])) << where;
          EXPECT_EQ(img.at(c_tshape, x, y), si.shape_index) << where;
          EXPECT_EQ(img.at(c_cov, x, y), -1) << where;
        }
      }
    EXPECT_GT(hits, checked / 2) << name;
    EXPECT_GT(plain, hits / 4) << name;
  }
}

TEST(AovPass, RowsOfCentreRaysAreTheRaysOfTheirPixels) {
  CameraModel cam = CameraModel::pinhole(64, 48, 70, 72);
  cam.cx = 31.2;
  cam.cy = 24.1;
  cam.dist[0] = -0.2;
  cam.dist[1] = 0.05;
  cam.dist[2] = 0.001;
  const Rigid3 T1 = Rigid3(Eigen::AngleAxisd(0.3, Vec3(1, 2, 3).normalized())) * Eigen::Translation3d(0.5, -1, 2);
  const Rigid3 T2 = Rigid3(Eigen::AngleAxisd(-1.1, Vec3(0, 1, 0.2).normalized()));
  CameraModel pin = cam;
  pin.dist = {};
  for (const CameraModel& m : {cam, pin})
    for (const Rigid3& T : {T1, T2}) {
      const CameraSensor s(m, T);
      std::vector<Ray> rays(m.width);
      std::unique_ptr<bool[]> ok(new bool[m.width]);
      for (int y = 0; y < m.height; ++y) {
        s.rays_for_pixel_centres(y, 0, m.width, rays.data(), ok.get());
        for (int x = 0; x < m.width; ++x) {
          const auto r = s.ray_for_pixel_centre(x, y);
          ASSERT_EQ(ok[x], r.has_value()) << x << ", " << y;
          if (!r) continue;
          for (int k = 0; k < 3; ++k) {
            ASSERT_TRUE(same(rays[x].o[k], r->o[k]));
            ASSERT_TRUE(same(rays[x].d[k], r->d[k])) << x << ", " << y;
          }
          EXPECT_EQ(rays[x].tmin, r->tmin);
          EXPECT_EQ(rays[x].tmax, r->tmax);
          if (!m.has_distortion()) continue;
          // The table's definition: the rotated unprojection, not renormalised.
          const auto d = m.unproject(Vec2(x, y));
          ASSERT_TRUE(d.has_value());
          const Vec3 expect = T.linear() * *d;
          for (int k = 0; k < 3; ++k) ASSERT_TRUE(same(r->d[k], expect[k])) << x << ", " << y;
        }
      }
    }
}

}  // namespace
}  // namespace lfsim::render
