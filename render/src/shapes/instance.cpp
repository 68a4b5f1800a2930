// instance: a shapegroup placed in the scene (Mitsuba 3 semantics).
static const char* kDoc = R"(instance  (shape)
  (nested)      shapegroup, exactly one: <ref id="..."/> to a shapegroup (or one written inline)
  to_world      transform   any invertible affine map (rotation, scale, shear,     default identity
                            translation)
Places a copy of the group without copying its geometry (an Embree instance). Each shape
keeps the bsdf given in the group: as in Mitsuba 3 an instance takes no bsdf or emitter of its
own. Hits are recomputed in double precision in the group's frame and mapped to the world
(normals by the inverse transpose). Smooth shading normals are interpolated in the group's frame:
under a non-uniform scale they differ (slightly) from a mesh placed directly with the same
to_world, whose vertex normals are transformed before interpolation.
In AOVs, shape_id of a hit is the instance's index in the scene.
Example: <shape type="instance"><ref id="chair"/>
           <transform name="to_world"><rotate y="1" angle="30"/><scale x="1.2" y="1" z="1.2"/><translate x="2"/></transform></shape>)";

#include <cmath>

#include <Eigen/SVD>

#include "common.h"

#include "lfsim/core/error.h"
#include "lfsim/render/base/bsdf.h"

namespace lfsim::render {

InstanceShape::InstanceShape(std::shared_ptr<const ShapeGroup> group, const Mat4& to_world)
    : group_(std::move(group)), to_world_(to_world) {
  lin_ = to_world.topLeftCorner<3, 3>();
  translation_ = to_world.topRightCorner<3, 1>();
  inv_lin_ = lin_.inverse();
  normal_map_ = inv_lin_.transpose();
  // The box of the group's box's eight corners.
  bmin_ = Vec3::Constant(kInf);
  bmax_ = Vec3::Constant(-kInf);
  const Vec3 lo = group_->bbox_min(), hi = group_->bbox_max();
  for (int c = 0; c < 8; ++c) {
    const Vec3 corner((c & 1) ? hi.x() : lo.x(), (c & 2) ? hi.y() : lo.y(), (c & 4) ? hi.z() : lo.z());
    const Vec3 w = lin_ * corner + translation_;
    bmin_ = bmin_.cwiseMin(w);
    bmax_ = bmax_.cwiseMax(w);
  }
  for (const auto& m : group_->members())
    if (m->bsdf && (!bsdf || (m->bsdf->has_delta() && !bsdf->has_delta()))) bsdf = m->bsdf;
}

void InstanceShape::attach_embree(RTCDevice, RTCScene, unsigned) const {
  throw InternalError("instances are attached by Scene::commit, after their group's Embree scene is built");
}

bool InstanceShape::interaction(const Ray& ray, unsigned prim, double t_hint, SurfaceInteraction* si) const {
  // The world ray in the group's frame, with a unit direction (the analytic
  // shapes assume one): local t = world t * |inv_lin d|.
  const Vec3 d_local = inv_lin_ * ray.d;
  const double s = d_local.norm();
  if (!(s > 0) || !std::isfinite(s)) return false;
  Ray local;
  local.o = inv_lin_ * (ray.o - translation_);
  local.d = d_local / s;
  local.tmin = ray.tmin * s;
  local.tmax = ray.tmax * s;
  SurfaceInteraction l;
  if (!group_->interaction(local, prim, t_hint * s, &l)) return false;
  si->t = l.t / s;
  si->p = lin_ * l.p + translation_;
  si->ng = (normal_map_ * l.ng).normalized();
  si->sh = Frame((normal_map_ * l.sh.n).normalized());
  si->uv = l.uv;
  si->prim_index = l.prim_index;
  si->shape = l.shape;
  return std::isfinite(si->t);
}

double InstanceShape::area() const {
  throw InternalError("the area of an instance is not used: instances do not emit");
}

AreaSample InstanceShape::sample_area(const Vec2&) const {
  throw InternalError("an instance is never sampled: instances do not emit");
}

LFSIM_EXPORT_PLUGIN(Shape, "shape", "instance", kDoc, [](const scenes::SceneNode& n, Builder& b) {
  scenes::NodePtr group_node;
  const auto take = [&](const scenes::NodePtr& obj, const SourceLocation& where) {
    if (obj->category != "shape" || obj->type != "shapegroup")
      throw InputError(where, "shape 'instance': an instance refers to a shapegroup only (as in Mitsuba 3: no bsdf, "
                              "emitter or other shape of its own); got " + obj->describe() +
                                  "; expected <ref id=\"...\"/> to a <shape type=\"shapegroup\">");
    if (group_node)
      throw InputError(where, "shape 'instance': a second shapegroup (" + obj->describe() + "; the first is " +
                                  group_node->describe() + "); an instance places exactly one");
    group_node = obj;
  };
  // Errors name the child where the instance holds it: its <ref>, or its
  // own line when written inline.
  n.children_of("shape");  // every child is looked at below (and refused unless a group)
  for (std::size_t k = 0; k < n.children.size(); ++k) {
    n.child_used[k] = true;
    const auto& c = n.children[k];
    take(c, n.child_location(k));
  }
  for (const auto& p : n.params)
    if (p.kind == scenes::ValueKind::Object) take(n.find(p.name)->object, p.where);
  if (!group_node)
    n.fail("an instance without a shapegroup; expected <ref id=\"...\"/> to a <shape type=\"shapegroup\">");
  const Mat4 m = n.get_transform("to_world", Mat4::Identity());
  const scenes::Param* where = n.find("to_world");
  if (where) {
    if ((m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 0)
      n.fail(*where, "an instance's to_world must be affine (last row 0, 0, 0, 1)");
    // Singular by its singular values (as the scene loader judges a to_world):
    // a determinant against the largest entry cubed calls diag(1e5, 1e-5, 1),
    // of determinant 1, singular.
    const Eigen::Vector3d sv = Eigen::JacobiSVD<Mat3>(m.topLeftCorner<3, 3>()).singularValues();
    if (!(sv[2] > 1e-12 * sv[0]))
      n.fail(*where, "an instance's to_world must be invertible (its linear part is singular)");
  }
  auto group = std::dynamic_pointer_cast<const ShapeGroup>(b.create<Shape>(group_node));
  LFSIM_CHECK(group != nullptr);
  return std::make_shared<InstanceShape>(std::move(group), m);
});

}  // namespace lfsim::render
