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

namespace {

// One view's projections: a world point's pixel (direct or through a facet)
// and whether it is really seen there.
class ViewProjector {
 public:
  ViewProjector(const TruthContext& ctx, const View& v) : ctx_(ctx), v_(v), T_cam_world_(v.T_world_cam.inverse()) {}

  struct Seen {
    std::optional<Vec2> px;
    bool visible = false;
  };

  // Point X of shape `shape` whose printed face looks along -z_face, seen
  // directly (fi < 0) or in facet fi: its pixel when it projects into the
  // image (and converges with a rolling shutter), visible when also the
  // printed face is toward the camera and nothing occludes it.
  Seen see(const Vec3& X, const Vec3& z_face, int shape, int fi) const {
    const render::Scene& scene = *ctx_.scene;
    Seen out;
    Rigid3 T_world_cam;
    if (fi < 0) {
      out.px = locate(X, &T_world_cam);
      if (!out.px || !inside_image(ctx_.camera, *out.px)) return out;
      const Vec3 c = T_world_cam.translation();
      if ((c - X).dot(z_face) >= 0) return out;  // the printed face looks along -z
      const double dist = (X - c).norm();
      render::Ray ray;
      ray.o = c;
      ray.d = (X - c) / dist;
      render::SurfaceInteraction si;
      out.visible = scene.intersect(ray, &si) && reaches(si, dist, shape);
      return out;
    }
    const Facet& f = ctx_.rig->mirrors->facets[fi];
    const Mat4 M = f.reflection();
    const Vec3 Xm = (M * X.homogeneous()).head<3>();
    out.px = locate(Xm, &T_world_cam);
    if (!out.px || !inside_image(ctx_.camera, *out.px)) return out;
    const Vec3 c = T_world_cam.translation();
    const double dc = f.n.dot(c) - f.d(), dx = f.n.dot(X) - f.d();
    if (dc <= 0 || dx <= 0) return out;  // both in front of the reflecting side
    // Where the line camera -> mirrored point crosses the facet plane.
    const Vec3 P = c + (dc / (dc + dx)) * (Xm - c);
    const Vec3 local = P - f.centre;
    if (std::abs(local.dot(f.right)) > 0.5 * f.width || std::abs(local.dot(f.up)) > 0.5 * f.height) return out;
    if ((P - X).dot(z_face) >= 0) return out;
    render::Ray r1;
    r1.o = c;
    const double d1 = (P - c).norm();
    r1.d = (P - c) / d1;
    render::SurfaceInteraction s1;
    if (!scene.intersect(r1, &s1) || !reaches(s1, d1, ctx_.facet_shape[fi])) return out;
    render::Ray r2;
    r2.o = P;
    const double d2 = (X - P).norm();
    r2.d = (X - P) / d2;
    // Leave the facet: Embree's float hit can report it again at t ~ 1e-7.
    r2.tmin = 1e-6;
    render::SurfaceInteraction s2;
    out.visible = scene.intersect(r2, &s2) && reaches(s2, d2, shape);
    return out;
  }

 private:
  // The pixel of a (possibly mirrored) point and the camera pose that sees
  // it: the view's, or with a rolling shutter the pose of the row the point
  // lands on (rolling_shutter.h; no fixed point: no pixel).
  std::optional<Vec2> locate(const Vec3& Xp, Rigid3* T) const {
    const Rig& rig = *ctx_.rig;
    if (rig.line_delay_s == 0) {
      *T = v_.T_world_cam;
      return ctx_.camera.project(T_cam_world_ * Xp);
    }
    const auto pose_at = [&rig](double t) { return pose_at_time(rig.views, t); };
    const RollingProjection r = rolling_projection(ctx_.camera, pose_at, v_.time_s, rig.line_delay_s, Xp);
    *T = r.T_world_cam;
    return r.converged ? r.px : std::nullopt;
  }

  const TruthContext& ctx_;
  const View& v_;
  Rigid3 T_cam_world_;
};

struct BoardShape {
  int shape_index;
  const render::Shape* shape;
};

int facet_count(const Rig& rig) { return rig.mirrors ? static_cast<int>(rig.mirrors->facets.size()) : 0; }

// Observations: one per (view, tag, facet or direct) with a visible corner.
void tag_observations(const TruthContext& ctx, const std::vector<TagShape>& tags, formats::Truth* truth) {
  const Rig& rig = *ctx.rig;
  for (const View& v : rig.views) {
    const ViewProjector proj(ctx, v);
    for (const TagShape& t : tags) {
      const Vec3 z_tag = t.marker->T_world_tag.linear().col(2);
      for (int fi = -1; fi < facet_count(rig); ++fi) {
        std::array<std::optional<Vec2>, 4> px;
        std::array<bool, 4> vis{false, false, false, false};
        for (int k = 0; k < 4; ++k) {
          const ViewProjector::Seen s = proj.see(t.marker->corner_world(k), z_tag, t.shape_index, fi);
          px[k] = s.px;
          vis[k] = s.visible;
        }
        if (!(vis[0] || vis[1] || vis[2] || vis[3])) continue;
        formats::TruthObservation o;
        o.view = v.name;
        o.tag = t.marker->id;
        o.facet = fi < 0 ? -1 : rig.mirrors->facets[fi].id;
        o.corners_px = px;
        o.visible = vis;
        if (px[0] && px[1] && px[2] && px[3]) {
          double side = 1e300;
          for (int k = 0; k < 4; ++k) side = std::min(side, (*px[k] - *px[(k + 1) % 4]).norm());
          o.shortest_side_px = side;
        }
        truth->observations.push_back(o);
      }
    }
  }
}

// Boards: one observation per (view, board, facet or direct) with a visible
// inner corner, every inner corner in id order.
void board_observations(const TruthContext& ctx, const std::vector<BoardShape>& boards, formats::Truth* truth) {
  const Rig& rig = *ctx.rig;
  for (const View& v : rig.views) {
    const ViewProjector proj(ctx, v);
    for (std::size_t b = 0; b < boards.size(); ++b) {
      const scenes::PrintedBoard& board = *boards[b].shape->board;
      const Vec3 z_board = board.T_world_board.linear().col(2);
      for (int fi = -1; fi < facet_count(rig); ++fi) {
        formats::TruthBoardObservation o;
        o.view = v.name;
        o.board = static_cast<int>(b);
        o.facet = fi < 0 ? -1 : rig.mirrors->facets[fi].id;
        bool any = false;
        for (int k = 0; k < board.layout.inner_corner_count(); ++k) {
          const ViewProjector::Seen s = proj.see(board.inner_corner_world(k), z_board, boards[b].shape_index, fi);
          o.corners_px.push_back(s.px);
          o.visible.push_back(s.visible);
          any = any || s.visible;
        }
        if (any) truth->board_observations.push_back(std::move(o));
      }
    }
  }
}

}  // namespace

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
  std::vector<BoardShape> boards;
  for (std::size_t s = 0; s < scene.shapes().size(); ++s) {
    const render::Shape& shape = *scene.shapes()[s];
    if (shape.marker) tags.push_back({static_cast<int>(s), shape.marker.get()});
    for (const auto& t : shape.board_tags) tags.push_back({static_cast<int>(s), t.get()});  // a board's tags
    if (shape.board) boards.push_back({static_cast<int>(s), &shape});
  }
  std::sort(tags.begin(), tags.end(), [](const TagShape& a, const TagShape& b) {
    return a.marker->id != b.marker->id ? a.marker->id < b.marker->id : a.shape_index < b.shape_index;
  });
  for (const TagShape& t : tags) {
    std::array<Vec3, 4> corners;
    for (int k = 0; k < 4; ++k) corners[k] = t.marker->corner_world(k);
    truth.tags.push_back({t.marker->id, t.marker->family, t.marker->size, t.marker->T_world_tag, corners});
  }
  for (const BoardShape& b : boards)
    truth.boards.push_back({b.shape->name, b.shape->board->layout, b.shape->board->T_world_board});

  if (rig.mirrors)
    for (const Facet& f : rig.mirrors->facets) {
      formats::TruthFacet tf;
      tf.id = f.id;
      tf.plane = formats::Plane{f.n, f.d()};
      for (int k = 0; k < 4; ++k) tf.corners_world[k] = f.corner(k);
      tf.size = Vec2(f.width, f.height);
      truth.facets.push_back(tf);
    }

  tag_observations(ctx, tags, &truth);
  board_observations(ctx, boards, &truth);
  truth.simulation = formats::TruthSimulation{rig.name, rig.fingerprint};
  return truth;
}

}  // namespace lfsim::sim
