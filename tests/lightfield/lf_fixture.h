// Light slabs synthesised without a renderer, for the novel-view tests: a
// scene of textured planes (analytic, band-limited textures), views on a
// grid (or anywhere) looking along +z, each pixel the colour of the first
// plane its ray meets at the pixel centre (point sampled, like the slab's
// own lookups), depth blocks the hit's z in the view. A novel view's truth is
// the same function evaluated through the novel camera.
#pragma once

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <vector>

#include <tbb/parallel_for.h>

#include "lfsim/formats/slab.h"
#include "lfsim/lightfield/lightfield.h"
#include "lfsim/lightfield/render.h"

namespace lfsim::test {

// A textured plane: points p0 + a u + b v (u, v orthonormal), limited to
// |a| <= half_u, |b| <= half_v (infinite when those are infinite).
struct TexPlane {
  Vec3 p0 = Vec3::Zero(), u = Vec3::UnitX(), v = Vec3::UnitY();
  double half_u = std::numeric_limits<double>::infinity(), half_v = std::numeric_limits<double>::infinity();
  Vec3 base = Vec3(0.4, 0.4, 0.4);
  // Sinusoids: wave vector (cycles per metre along u, v), amplitude per channel.
  struct Wave {
    double ku, kv, phase;
    Vec3 amp;
  };
  std::vector<Wave> waves;

  Vec3 normal() const { return u.cross(v); }
  Vec3 colour(double a, double b) const {
    Vec3 c = base;
    for (const Wave& w : waves) c += w.amp * std::sin(2 * M_PI * (w.ku * a + w.kv * b) + w.phase);
    return c.cwiseMax(0.0).cwiseMin(1.0);
  }
};

// A textured plane facing the cameras at depth z; texture periods between
// `min_px` and about 3.5 times that in pixels of a camera of focal length fx
// at that depth, so bilinear resampling stays accurate.
inline TexPlane fronto_plane(double z, double fx, double min_px, int seed) {
  TexPlane p;
  p.p0 = Vec3(0, 0, z);
  const double px_m = z / fx;
  const double periods[4] = {1.0, 1.47, 2.13, 3.4};
  const double angles[4] = {0.3, 1.9, 3.0, 4.4};
  p.base = Vec3(0.35 + 0.05 * (seed % 3), 0.4, 0.45 - 0.05 * (seed % 2));
  for (int i = 0; i < 4; ++i) {
    const double lambda = min_px * periods[i] * px_m;
    const double ang = angles[i] + 0.7 * seed;
    TexPlane::Wave w{std::cos(ang) / lambda, std::sin(ang) / lambda, 0.5 * seed + i,
                     Vec3(0.08 + 0.02 * ((i + seed) % 3), 0.07 + 0.03 * (i % 2), 0.09 - 0.02 * (i % 3))};
    p.waves.push_back(w);
  }
  return p;
}

struct Scene {
  std::vector<TexPlane> planes;
  // The first hit of the ray o + t d (t > 0): linear colour and t; false: none.
  bool trace(const Vec3& o, const Vec3& d, Vec3* colour, double* t_hit) const {
    double best = std::numeric_limits<double>::infinity();
    for (const TexPlane& p : planes) {
      const Vec3 n = p.normal();
      const double dn = d.dot(n);
      if (std::abs(dn) < 1e-12) continue;
      const double t = (p.p0 - o).dot(n) / dn;
      if (!(t > 1e-9) || t >= best) continue;
      const Vec3 x = o + t * d - p.p0;
      const double a = x.dot(p.u), b = x.dot(p.v);
      if (std::abs(a) > p.half_u || std::abs(b) > p.half_v) continue;
      best = t;
      *colour = p.colour(a, b);
    }
    if (!std::isfinite(best)) return false;
    *t_hit = best;
    return true;
  }
};

struct Image8 {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgb;  // sRGB
  std::vector<float> z;           // z in the camera, 0 = no hit
};

// The scene through a camera: sRGB code values at each pixel centre.
inline Image8 render_truth(const Scene& scene, const CameraModel& cam, const Rigid3& T_world_cam) {
  Image8 im;
  im.width = cam.width;
  im.height = cam.height;
  im.rgb.assign(std::size_t(cam.width) * cam.height * 3, 0);
  im.z.assign(std::size_t(cam.width) * cam.height, 0.f);
  tbb::parallel_for(0, cam.height, [&](int y) {
    for (int x = 0; x < cam.width; ++x) {
      const std::optional<Vec3> dc = cam.unproject(Vec2(x, y));
      if (!dc) continue;
      Vec3 c;
      double t;
      if (!scene.trace(T_world_cam.translation(), T_world_cam.linear() * *dc, &c, &t)) continue;
      const std::size_t i = std::size_t(y) * cam.width + x;
      for (int k = 0; k < 3; ++k) im.rgb[i * 3 + k] = lightfield::srgb_encode(static_cast<float>(c[k]));
      im.z[i] = static_cast<float>(t * dc->z());
    }
  });
  return im;
}

struct SynthView {
  CameraModel camera;
  Rigid3 T_world_cam = Rigid3::Identity();
};

// Views at (x, y, 0) on a rows x columns grid of `spacing`, centred on the
// origin, looking along +z.
inline std::vector<SynthView> grid_views(int rows, int columns, double spacing, const CameraModel& cam) {
  std::vector<SynthView> v;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < columns; ++c) {
      SynthView s;
      s.camera = cam;
      s.T_world_cam.translation() = Vec3((c - (columns - 1) / 2.0) * spacing, (r - (rows - 1) / 2.0) * spacing, 0);
      v.push_back(s);
    }
  return v;
}

// A slab of the views (camera plane z = 0, axes x and y, normal +z), with
// the grid recorded when `rows` x `columns` describes them, depth blocks
// when asked.
inline void write_synth_slab(const std::filesystem::path& path, const Scene& scene, const std::vector<SynthView>& views,
                             double focal_depth, std::array<double, 2> depth_range, bool with_depth, int rows = 0,
                             int columns = 0) {
  formats::SlabHeader h;
  h.planes.focal_depth = focal_depth;
  h.planes.focal_depth_source = "option";
  h.planes.depth_range = depth_range;
  for (std::size_t i = 0; i < views.size(); ++i) {
    formats::SlabView sv;
    sv.name = "view_" + std::to_string(i);
    sv.camera = views[i].camera;
    sv.T_world_cam = views[i].T_world_cam;
    sv.st = views[i].T_world_cam.translation().head<2>();
    sv.off_plane_m = views[i].T_world_cam.translation().z();
    h.views.push_back(sv);
  }
  if (rows > 0) {
    formats::SlabGrid g;
    g.rows = rows;
    g.columns = columns;
    for (int c = 0; c < columns; ++c) g.s.push_back(h.views[c].st.x());
    for (int r = 0; r < rows; ++r) g.t.push_back(h.views[std::size_t(r) * columns].st.y());
    for (int i = 0; i < rows * columns; ++i) g.index.push_back(i);
    h.grid = g;
  }
  h.provenance.input = "synthetic";
  h.provenance.input_type = "lfsim-dataset";
  h.provenance.poses = "truth";
  formats::write_slab(path, h, std::vector<bool>(views.size(), with_depth), [&](std::size_t i, std::uint8_t* rgba, float* depth) {
    const Image8 im = render_truth(scene, views[i].camera, views[i].T_world_cam);
    const std::size_t n = std::size_t(im.width) * im.height;
    for (std::size_t p = 0; p < n; ++p) {
      for (int k = 0; k < 3; ++k) rgba[p * 4 + k] = im.rgb[p * 3 + k];
      rgba[p * 4 + 3] = 255;
      if (depth) depth[p] = im.z[p];
    }
  });
}

// PSNR (8-bit sRGB) of a novel view against the truth over the pixels where
// mask (optional) is true.
inline double psnr(const lightfield::NovelView& v, const Image8& truth, const std::vector<bool>* mask = nullptr) {
  double se = 0;
  std::size_t n = 0;
  for (std::size_t p = 0; p < std::size_t(v.width) * v.height; ++p) {
    if (mask && !(*mask)[p]) continue;
    for (int k = 0; k < 3; ++k) {
      const double e = double(lightfield::srgb_encode(v.rgb[p * 3 + k])) - truth.rgb[p * 3 + k];
      se += e * e;
    }
    n += 3;
  }
  if (n == 0) return 0;
  const double mse = se / n;
  return mse == 0 ? 99.0 : 10 * std::log10(255.0 * 255.0 / mse);
}

// The central part of an image (a border of `frac` of each side left out).
inline std::vector<bool> central(int width, int height, double frac) {
  std::vector<bool> m(std::size_t(width) * height, false);
  for (int y = int(height * frac); y < int(height * (1 - frac)); ++y)
    for (int x = int(width * frac); x < int(width * (1 - frac)); ++x) m[std::size_t(y) * width + x] = true;
  return m;
}

}  // namespace lfsim::test
