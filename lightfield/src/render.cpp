// Novel views: ray generation, the per-pixel methods and the fill of
// uncovered pixels (render.h).
#include "lfsim/lightfield/render.h"

#include <algorithm>
#include <cmath>

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "lfsim/core/error.h"
#include "render_methods.h"

namespace lfsim::lightfield {

namespace {

struct MethodName {
  Method m;
  const char* name;
};
constexpr MethodName kMethods[] = {{Method::kNearest, "nearest"},   {Method::kNearestKdtree, "nearest-kdtree"},
                                   {Method::kQuadrilinear, "quadrilinear"}, {Method::kBlend, "blend"},
                                   {Method::kDepth, "depth"},       {Method::kRefocus, "refocus"}};

}  // namespace

const char* method_name(Method m) {
  for (const MethodName& k : kMethods)
    if (k.m == m) return k.name;
  return "?";
}

std::optional<Method> method_from_name(const std::string& name) {
  for (const MethodName& k : kMethods)
    if (name == k.name) return k.m;
  return std::nullopt;
}

const std::vector<Method>& all_methods() {
  static const std::vector<Method> all = [] {
    std::vector<Method> v;
    for (const MethodName& k : kMethods) v.push_back(k.m);
    return v;
  }();
  return all;
}

namespace detail {

OutputRays::OutputRays(const CameraModel& camera, const Rigid3& T_world_cam)
    : camera_(camera), R_(T_world_cam.linear()), origin_(T_world_cam.translation()), distorted_(camera.has_distortion()) {
  camera_.Check();
}

bool OutputRays::ray(int x, int y, Vec3* direction) const {
  Vec3 d;
  if (!distorted_) {
    d = Vec3((x - camera_.cx) / camera_.fx, (y - camera_.cy) / camera_.fy, 1.0);
  } else {
    const std::optional<Vec3> u = camera_.unproject(Vec2(x, y));
    if (!u) return false;
    d = *u;
  }
  *direction = R_ * d;
  return true;
}

bool fill_from_nearest(const LightField& lf, const Vec2& st, const Vec3& point, float rgb[3]) {
  // The views in order of distance on the camera plane; the first one that
  // sees the point with data, else the nearest view's closest pixel.
  const std::vector<ViewData>& views = lf.views();
  const std::vector<int> order = lf.nearest_views(st, static_cast<int>(views.size()));
  for (int v : order) {
    const std::optional<Vec2> q = views[v].project(point);
    if (q && views[v].bilinear(*q, rgb)) return true;
  }
  for (int v : order) {
    const ViewData& view = views[v];
    std::optional<Vec2> q = view.project(point);
    if (!q) continue;
    const Vec2 c(std::clamp(q->x(), 0.0, view.camera.width - 1.0), std::clamp(q->y(), 0.0, view.camera.height - 1.0));
    if (view.nearest(c, rgb)) return true;
  }
  rgb[0] = rgb[1] = rgb[2] = 0;
  return false;
}

}  // namespace detail

namespace {

using detail::OutputRays;

// One pixel of nearest or quadrilinear; returns whether captured rays cover it.
template <bool kNearest>
bool shade(const LightField& lf, const Vec3& origin, const Vec3& dir, double depth, float rgb[3]) {
  Vec2 st;
  Vec3 point;
  if (!lf.cross(origin, dir, depth, &st, &point)) {
    // Parallel to the planes or looking away from the focal plane: no
    // captured ray is near; the nearest view in the ray's direction.
    detail::fill_from_nearest(lf, Vec2((origin - lf.planes().origin).dot(lf.planes().s_axis),
                                       (origin - lf.planes().origin).dot(lf.planes().t_axis)),
                              origin + dir * depth, rgb);
    return false;
  }
  const std::vector<ViewData>& views = lf.views();
  if constexpr (kNearest) {
    const int v = lf.nearest_view(st);
    const std::optional<Vec2> q = views[v].project(point);
    if (q && views[v].nearest(*q, rgb)) return true;
    detail::fill_from_nearest(lf, st, point, rgb);
    return false;
  } else {
    const CameraWeights w = lf.interpolation_weights(st);
    float acc[3] = {0, 0, 0}, wsum = 0;
    for (int k = 0; k < w.count; ++k) {
      if (w.weight[k] <= 0) continue;
      const ViewData& view = views[w.view[k]];
      const std::optional<Vec2> q = view.project(point);
      float c[3];
      if (!q || !view.bilinear(*q, c)) continue;
      acc[0] += w.weight[k] * c[0];
      acc[1] += w.weight[k] * c[1];
      acc[2] += w.weight[k] * c[2];
      wsum += w.weight[k];
    }
    if (wsum > 0) {
      for (int c = 0; c < 3; ++c) rgb[c] = acc[c] / wsum;
      return w.inside;
    }
    detail::fill_from_nearest(lf, st, point, rgb);
    return false;
  }
}

}  // namespace

NovelView render_view(const LightField& lf, const CameraModel& camera, const Rigid3& T_world_cam,
                      const RenderOptions& o) {
  const OutputRays rays(camera, T_world_cam);
  const double depth = o.focal_depth.value_or(lf.planes().focal_depth);
  if (!(depth > 0) || !std::isfinite(depth))
    throw InputError("--focal-depth " + std::to_string(depth) + ": expected a positive depth in metres");
  NovelView out;
  out.width = camera.width;
  out.height = camera.height;
  const std::size_t npix = std::size_t(camera.width) * camera.height;
  out.rgb.assign(npix * 3, 0.f);
  out.coverage.assign(npix, 0);

  switch (o.method) {
    case Method::kNearest:
    case Method::kQuadrilinear: {
      const bool nearest = o.method == Method::kNearest;
      const Vec3 origin = T_world_cam.translation();
      auto body = [&](const tbb::blocked_range<int>& rows) {
        for (int y = rows.begin(); y < rows.end(); ++y)
          for (int x = 0; x < camera.width; ++x) {
            const std::size_t i = std::size_t(y) * camera.width + x;
            Vec3 dir;
            if (!rays.ray(x, y, &dir)) continue;  // no preimage: black, uncovered
            float* rgb = &out.rgb[i * 3];
            const bool covered = nearest ? shade<true>(lf, origin, dir, depth, rgb) : shade<false>(lf, origin, dir, depth, rgb);
            out.coverage[i] = covered ? 255 : 0;
          }
      };
      tbb::task_arena arena(o.threads > 0 ? o.threads : tbb::task_arena::automatic);
      arena.execute([&] { tbb::parallel_for(tbb::blocked_range<int>(0, camera.height, 8), body); });
      break;
    }
    default:
      detail::render_other(lf, rays, T_world_cam, depth, o, out);
      break;
  }
  out.uncovered = static_cast<std::uint64_t>(std::count(out.coverage.begin(), out.coverage.end(), 0));
  return out;
}

}  // namespace lfsim::lightfield
