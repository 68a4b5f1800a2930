#include "truth.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace lfsim::sim {

namespace {

Json vec_json(const Vec3& v) { return Json::array({v.x(), v.y(), v.z()}); }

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

Json compute_truth(const TruthContext& ctx) {
  const Rig& rig = *ctx.rig;
  const CameraModel& cam = ctx.camera;
  const render::Scene& scene = *ctx.scene;
  Json truth;
  truth["format"] = "lfsim-truth";
  truth["version"] = 1;
  truth["camera"] = to_json(cam);
  Json capture;
  capture["type"] = rig.capture;
  capture["path"] = rig.path_type;
  if (rig.grid) {
    capture["grid"] = {{"rows", rig.grid->rows},
                       {"columns", rig.grid->columns},
                       {"spacing", Json::array({rig.grid->spacing_x, rig.grid->spacing_y})},
                       {"parallel", rig.grid->parallel}};
  }
  truth["capture"] = capture;
  Json views = Json::array();
  for (const View& v : rig.views) {
    Json jv{{"name", v.name}, {"T_world_cam", to_json(v.T_world_cam.matrix())}, {"time_s", v.time_s}};
    if (v.grid_row >= 0) jv["grid"] = Json::array({v.grid_row, v.grid_column});
    views.push_back(jv);
  }
  truth["views"] = views;

  std::vector<TagShape> tags;
  for (std::size_t s = 0; s < scene.shapes().size(); ++s)
    if (scene.shapes()[s]->marker) tags.push_back({static_cast<int>(s), scene.shapes()[s]->marker.get()});
  std::sort(tags.begin(), tags.end(), [](const TagShape& a, const TagShape& b) {
    return a.marker->id != b.marker->id ? a.marker->id < b.marker->id : a.shape_index < b.shape_index;
  });
  Json jtags = Json::array();
  for (const TagShape& t : tags) {
    Json corners = Json::array();
    for (int k = 0; k < 4; ++k) corners.push_back(vec_json(t.marker->corner_world(k)));
    jtags.push_back({{"id", t.marker->id},
                     {"family", t.marker->family},
                     {"size", t.marker->size},
                     {"T_world_tag", to_json(t.marker->T_world_tag.matrix())},
                     {"corners_world", corners}});
  }
  truth["tags"] = jtags;

  const std::vector<Facet>* facets = rig.mirrors ? &rig.mirrors->facets : nullptr;
  Json jfacets = Json::array();
  if (facets)
    for (const Facet& f : *facets) {
      Json corners = Json::array();
      for (int k = 0; k < 4; ++k) corners.push_back(vec_json(f.corner(k)));
      jfacets.push_back({{"id", f.id},
                         {"n", vec_json(f.n)},
                         {"d", f.d()},
                         {"corners_world", corners},
                         {"size", Json::array({f.width, f.height})}});
    }
  truth["facets"] = jfacets;

  // Observations: one per (view, tag, facet or direct) with a visible corner.
  Json obs = Json::array();
  for (const View& v : rig.views) {
    const Rigid3 T_cam_world = v.T_world_cam.inverse();
    const Vec3 c = v.T_world_cam.translation();
    for (const TagShape& t : tags) {
      const Vec3 z_tag = t.marker->T_world_tag.linear().col(2);
      const int n_facets = facets ? static_cast<int>(facets->size()) : 0;
      for (int fi = -1; fi < n_facets; ++fi) {
        std::array<std::optional<Vec2>, 4> px;
        std::array<bool, 4> vis{false, false, false, false};
        for (int k = 0; k < 4; ++k) {
          const Vec3 X = t.marker->corner_world(k);
          if (fi < 0) {
            px[k] = cam.project(T_cam_world * X);
            if (!px[k] || !inside_image(cam, *px[k])) continue;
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
            px[k] = cam.project(T_cam_world * Xm);
            if (!px[k] || !inside_image(cam, *px[k])) continue;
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
        Json corners = Json::array(), visible = Json::array();
        for (int k = 0; k < 4; ++k) {
          corners.push_back(px[k] ? Json::array({px[k]->x(), px[k]->y()}) : Json());
          visible.push_back(vis[k]);
        }
        Json o{{"view", v.name},
               {"tag", t.marker->id},
               {"facet", fi < 0 ? Json() : Json((*facets)[fi].id)},
               {"corners_px", corners},
               {"visible", visible}};
        if (px[0] && px[1] && px[2] && px[3]) {
          double side = 1e300;
          for (int k = 0; k < 4; ++k) side = std::min(side, (*px[k] - *px[(k + 1) % 4]).norm());
          o["shortest_side_px"] = side;
        } else {
          o["shortest_side_px"] = Json();
        }
        obs.push_back(o);
      }
    }
  }
  truth["observations"] = obs;
  truth["simulation"] = {{"rig", rig.name}, {"fingerprint", rig.fingerprint}};
  return truth;
}

}  // namespace lfsim::sim
