#include "truth.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "lfsim/sim/rolling_shutter.h"

namespace lfsim::sim {

namespace {

// Distance agreement for "the ray reached this point": relative to the
// distance, far above the double-precision hit error (~1e-12 m here).
bool reaches(const render::SurfaceInteraction& si, double dist, int shape) {
  return si.shape_index == shape && std::abs(si.t - dist) <= 1e-7 * std::max(1.0, dist);
}

bool inside_image(const CameraModel& cam, const Vec2& q) {
  return q.x() >= -0.5 && q.y() >= -0.5 && q.x() <= cam.width - 0.5 && q.y() <= cam.height - 0.5;
}

struct TagShape {
  int shape_index;
  const scenes::TagMarker* marker;
};

}  // namespace

void check_camera_positions(const TruthContext& ctx) {
  // 26 directions: the cube's faces, edges and corners.
  std::vector<Vec3> dirs;
  for (int x = -1; x <= 1; ++x)
    for (int y = -1; y <= 1; ++y)
      for (int z = -1; z <= 1; ++z)
        if (x || y || z) dirs.push_back(Vec3(x, y, z).normalized());
  for (const View& v : ctx.rig->views) {
    const Vec3 c = v.T_world_cam.translation();
    int back = 0;
    std::string name;
    for (const Vec3& d : dirs) {
      render::Ray ray;
      ray.o = c;
      ray.d = d;
      render::SurfaceInteraction si;
      if (ctx.scene->intersect(ray, &si) && si.ng.dot(d) > 0) {
        ++back;
        name = si.shape->name;
      }
    }
    if (back > 13) {
      char buf[160];
      std::snprintf(buf, sizeof buf, "view %s: the camera at (%.4g, %.4g, %.4g) is inside or behind an object",
                    v.name.c_str(), c.x(), c.y(), c.z());
      throw InputError(SourceLocation{ctx.rig->file.string(), 0, 0},
                       std::string(buf) + " (" + std::to_string(back) + " of 26 rays from it first hit the back of a surface, e.g. '" +
                           name + "'); move it into free space");
    }
  }
}

formats::Truth compute_truth(const TruthContext& ctx) {
  const Rig& rig = *ctx.rig;
  const CameraModel& cam = ctx.camera;
  const render::Scene& scene = *ctx.scene;
  formats::Truth truth;
  truth.camera = cam;
  formats::TruthCapture capture{rig.capture, rig.path_type, std::nullopt};
  if (rig.grid)
    capture.grid = formats::TruthGrid{rig.grid->rows, rig.grid->columns, rig.grid->spacing_x, rig.grid->spacing_y,
                                      rig.grid->parallel};
  truth.capture = capture;
  for (const View& v : rig.views) {
    formats::TruthView tv{v.name, v.T_world_cam, v.time_s, std::nullopt, std::nullopt};
    if (v.grid_row >= 0) tv.grid = std::array<int, 2>{v.grid_row, v.grid_column};
    if (rig.line_delay_s > 0) tv.rolling_shutter = formats::RollingShutter{v.time_s, rig.line_delay_s};
    truth.views.push_back(tv);
  }

  std::vector<TagShape> tags;
  for (std::size_t s = 0; s < scene.shapes().size(); ++s) {
    const render::Shape& shape = *scene.shapes()[s];
    if (shape.marker) tags.push_back({static_cast<int>(s), shape.marker.get()});
    for (const auto& t : shape.board_tags) tags.push_back({static_cast<int>(s), t.get()});  // a board's tags
  }
  std::sort(tags.begin(), tags.end(), [](const TagShape& a, const TagShape& b) {
    return a.marker->id != b.marker->id ? a.marker->id < b.marker->id : a.shape_index < b.shape_index;
  });
  for (const TagShape& t : tags) {
    std::array<Vec3, 4> corners;
    for (int k = 0; k < 4; ++k) corners[k] = t.marker->corner_world(k);
    truth.tags.push_back({t.marker->id, t.marker->family, t.marker->size, t.marker->T_world_tag, corners});
  }

  const std::vector<Facet>* facets = rig.mirrors ? &rig.mirrors->facets : nullptr;
  if (facets)
    for (const Facet& f : *facets) {
      formats::TruthFacet tf;
      tf.id = f.id;
      tf.plane = formats::Plane{f.n, f.d()};
      for (int k = 0; k < 4; ++k) tf.corners_world[k] = f.corner(k);
      tf.size = Vec2(f.width, f.height);
      truth.facets.push_back(tf);
    }

  // Observations: one per (view, tag, facet or direct) with a visible corner.
  const auto pose_at = [&rig](double t) { return pose_at_time(rig.views, t); };
  for (const View& v : rig.views) {
    const Rigid3 T_cam_world = v.T_world_cam.inverse();
    // The pixel of a (possibly mirrored) corner and the camera pose that
    // sees it: the view's, or with a rolling shutter the pose of the row
    // the corner lands on (rolling_shutter.h; no fixed point: no pixel).
    const auto locate = [&](const Vec3& Xp, Rigid3* T) -> std::optional<Vec2> {
      if (rig.line_delay_s == 0) {
        *T = v.T_world_cam;
        return cam.project(T_cam_world * Xp);
      }
      const RollingProjection r = rolling_projection(cam, pose_at, v.time_s, rig.line_delay_s, Xp);
      *T = r.T_world_cam;
      return r.converged ? r.px : std::nullopt;
    };
    for (const TagShape& t : tags) {
      const Vec3 z_tag = t.marker->T_world_tag.linear().col(2);
      const int n_facets = facets ? static_cast<int>(facets->size()) : 0;
      for (int fi = -1; fi < n_facets; ++fi) {
        std::array<std::optional<Vec2>, 4> px;
        std::array<bool, 4> vis{false, false, false, false};
        for (int k = 0; k < 4; ++k) {
          const Vec3 X = t.marker->corner_world(k);
          Rigid3 T_world_cam;
          if (fi < 0) {
            px[k] = locate(X, &T_world_cam);
            if (!px[k] || !inside_image(cam, *px[k])) continue;
            const Vec3 c = T_world_cam.translation();
            if ((c - X).dot(z_tag) >= 0) continue;  // the printed face looks along -z
            const double dist = (X - c).norm();
            render::Ray ray;
            ray.o = c;
            ray.d = (X - c) / dist;
            render::SurfaceInteraction si;
            vis[k] = scene.intersect(ray, &si) && reaches(si, dist, t.shape_index);
          } else {
            const Facet& f = (*facets)[fi];
            const Mat4 M = f.reflection();
            const Vec3 Xm = (M * X.homogeneous()).head<3>();
            px[k] = locate(Xm, &T_world_cam);
            if (!px[k] || !inside_image(cam, *px[k])) continue;
            const Vec3 c = T_world_cam.translation();
            const double dc = f.n.dot(c) - f.d(), dx = f.n.dot(X) - f.d();
            if (dc <= 0 || dx <= 0) continue;  // both in front of the reflecting side
            // Where the line camera -> mirrored point crosses the facet plane.
            const Vec3 P = c + (dc / (dc + dx)) * (Xm - c);
            const Vec3 local = P - f.centre;
            if (std::abs(local.dot(f.right)) > 0.5 * f.width || std::abs(local.dot(f.up)) > 0.5 * f.height) continue;
            if ((P - X).dot(z_tag) >= 0) continue;
            render::Ray r1;
            r1.o = c;
            const double d1 = (P - c).norm();
            r1.d = (P - c) / d1;
            render::SurfaceInteraction s1;
            if (!scene.intersect(r1, &s1) || !reaches(s1, d1, ctx.facet_shape[fi])) continue;
            render::Ray r2;
            r2.o = P;
            const double d2 = (X - P).norm();
            r2.d = (X - P) / d2;
            // Leave the facet: Embree's float hit can report it again at t ~ 1e-7.
            r2.tmin = 1e-6;
            render::SurfaceInteraction s2;
            vis[k] = scene.intersect(r2, &s2) && reaches(s2, d2, t.shape_index);
          }
        }
        if (!(vis[0] || vis[1] || vis[2] || vis[3])) continue;
        formats::TruthObservation o;
        o.view = v.name;
        o.tag = t.marker->id;
        o.facet = fi < 0 ? -1 : (*facets)[fi].id;
        o.corners_px = px;
        o.visible = vis;
        if (px[0] && px[1] && px[2] && px[3]) {
          double side = 1e300;
          for (int k = 0; k < 4; ++k) side = std::min(side, (*px[k] - *px[(k + 1) % 4]).norm());
          o.shortest_side_px = side;
        }
        truth.observations.push_back(o);
      }
    }
  }
  truth.simulation = formats::TruthSimulation{rig.name, rig.fingerprint};
  return truth;
}

}  // namespace lfsim::sim
