// sphere: an analytic sphere.
static const char* kDoc = R"(sphere  (shape)
  center        point       centre, metres                        default 0, 0, 0
  radius        float       radius, metres                        default 1
  to_world      transform   rotation, uniform scale, translation  default identity
  flip_normals  boolean     inward normals                        default false
  (nested)      bsdf, emitter (area)
Example: <shape type="sphere"><point name="center" x="0" y="1" z="0"/><float name="radius" value="0.5"/></shape>)";

#include <cmath>

#include "common.h"

namespace lfsim::render {

LFSIM_EXPORT_PLUGIN(Shape, "shape", "sphere", kDoc, [](const scenes::SceneNode& n, Builder& b) {
  const Vec3 c = n.get_point("center", Vec3::Zero());
  const double r = n.get_float("radius", 1.0);
  if (!(r > 0)) n.fail(*n.find("radius"), "radius must be positive");
  const Mat4 m = n.get_transform("to_world", Mat4::Identity());
  const Mat3 lin = m.topLeftCorner<3, 3>();
  const double s = std::cbrt(std::abs(lin.determinant()));
  if (!(s > 0) || (lin.transpose() * lin - s * s * Mat3::Identity()).cwiseAbs().maxCoeff() > 1e-9 * s * s)
    n.fail(*n.find("to_world"), "a sphere's to_world must be a rotation, uniform scale and translation");
  const Vec3 center = lin * c + m.topRightCorner<3, 1>();
  auto shape = std::make_shared<SphereShape>(center, r * s, n.get_boolean("flip_normals", false));
  finish_shape(n, b, *shape);
  return shape;
});

}  // namespace lfsim::render
