// cylinder: an analytic open cylinder (the lateral surface only, no caps).
static const char* kDoc = R"(cylinder  (shape)
  p0            point       start of the axis, metres (object space)              default 0, 0, 0
  p1            point       end of the axis, metres (object space)                default 0, 0, 1
  radius        float       radius, metres (object space)                         default 1
  to_world      transform   rotation, uniform scale, translation (and a scale     default identity
                            along the axis); it must keep the cross-section circular
  flip_normals  boolean     inward normals                                        default false
  (nested)      bsdf, emitter (area)
Open tube without end caps; normals point away from the axis. uv = (phi / 2 pi, distance
along the axis / length), phi measured in the frame Mitsuba 3 builds around p1 - p0.
Intersected exactly in double precision (an Embree user geometry).
Example: <shape type="cylinder"><point name="p0" x="0" y="0" z="0"/><point name="p1" x="0" y="1" z="0"/><float name="radius" value="0.2"/></shape>)";

#include <algorithm>
#include <cmath>
#include <limits>

#include "common.h"

namespace lfsim::render {
namespace {

class CylinderShape : public Shape {
 public:
  // c0, c1: world axis end points; e1, e2: unit vectors spanning the
  // cross-section (phi = 0 along e1, pi/2 along e2).
  CylinderShape(const Vec3& c0, const Vec3& c1, double radius, const Vec3& e1, const Vec3& e2, bool flip)
      : c0_(c0), c1_(c1), axis_((c1 - c0).normalized()), e1_(e1), e2_(e2), length_((c1 - c0).norm()),
        radius_(radius), flip_(flip) {}

  void attach_embree(RTCDevice device, RTCScene scene, unsigned geom_id) const override {
    RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_USER);
    rtcSetGeometryUserPrimitiveCount(g, 1);
    rtcSetGeometryUserData(g, const_cast<CylinderShape*>(this));
    rtcSetGeometryBoundsFunction(g, &CylinderShape::bounds_cb, nullptr);
    rtcSetGeometryIntersectFunction(g, &CylinderShape::intersect_cb);
    rtcSetGeometryOccludedFunction(g, &CylinderShape::occluded_cb);
    rtcCommitGeometry(g);
    rtcAttachGeometryByID(scene, g, geom_id);
    rtcReleaseGeometry(g);
  }

  bool interaction(const Ray& ray, unsigned, double t_hint, SurfaceInteraction* si) const override {
    // Both roots in double; the one nearest Embree's t (found from the
    // float ray) is the hit.
    double t[2];
    const int n = roots(ray.o, ray.d, t);
    if (n == 0) return false;
    const double th = n == 2 && std::abs(t[1] - t_hint) < std::abs(t[0] - t_hint) ? t[1] : t[0];
    const Vec3 p = ray.o + th * ray.d;
    const double z = (p - c0_).dot(axis_);
    const Vec3 radial = p - c0_ - z * axis_;
    const double rlen = radial.norm();
    if (!(rlen > 0) || !std::isfinite(th)) return false;
    const Vec3 out = radial / rlen;
    si->t = th;
    si->p = c0_ + z * axis_ + radius_ * out;  // back onto the surface
    const Vec3 nrm = flip_ ? Vec3(-out) : out;
    si->ng = nrm;
    si->sh = Frame(nrm);
    double phi = std::atan2(out.dot(e2_), out.dot(e1_));
    if (phi < 0) phi += 2 * kPi;
    si->uv = Vec2(phi / (2 * kPi), z / length_);
    si->prim_index = 0;
    return true;
  }

  double area() const override { return 2 * kPi * radius_ * length_; }

  AreaSample sample_area(const Vec2& u) const override {
    const double phi = 2 * kPi * u.y();
    const Vec3 out = std::cos(phi) * e1_ + std::sin(phi) * e2_;
    AreaSample s;
    s.p = c0_ + u.x() * length_ * axis_ + radius_ * out;
    s.n = flip_ ? Vec3(-out) : out;
    s.pdf = 1.0 / area();
    return s;
  }

  // The box of the two end circles: a circle of radius r with unit normal a
  // extends r * sqrt(1 - a_i^2) along axis i.
  Vec3 extent() const {
    Vec3 e;
    for (int i = 0; i < 3; ++i) e[i] = radius_ * std::sqrt(std::max(0.0, 1 - axis_[i] * axis_[i]));
    return e;
  }
  Vec3 bbox_min() const override { return c0_.cwiseMin(c1_) - extent(); }
  Vec3 bbox_max() const override { return c0_.cwiseMax(c1_) + extent(); }

 private:
  // Roots of |(o + t d - c0) - ((o + t d - c0).a) a|^2 = r^2 whose point lies
  // between the end planes, ascending. A ray parallel to the axis has none.
  int roots(const Vec3& o, const Vec3& d, double t[2]) const {
    const Vec3 oc = o - c0_;
    const double oz = oc.dot(axis_), dz = d.dot(axis_);
    const Vec3 op = oc - oz * axis_, dp = d - dz * axis_;
    const double a = dp.squaredNorm();
    if (!(a > 0)) return 0;
    const double b = op.dot(dp);
    const double c = op.squaredNorm() - radius_ * radius_;
    const double disc = b * b - a * c;
    if (disc < 0) return 0;
    // Numerically stable pair: q = -(b + sign(b) sqrt(disc)); roots q/a, c/q.
    const double q = -(b + std::copysign(std::sqrt(disc), b));
    double r0 = q / a, r1 = q != 0 ? c / q : r0;
    if (r0 > r1) std::swap(r0, r1);
    int n = 0;
    for (double r : {r0, r1}) {
      const double z = oz + r * dz;
      if (z >= 0 && z <= length_ && std::isfinite(r)) t[n++] = r;
    }
    if (n == 2 && t[0] == t[1]) n = 1;
    return n;
  }

  // The nearest root in [tnear, tfar], if any.
  bool nearest(const Vec3& o, const Vec3& d, double tnear, double tfar, double* t_hit) const {
    double t[2];
    const int n = roots(o, d, t);
    for (int k = 0; k < n; ++k)
      if (t[k] >= tnear && t[k] <= tfar) {
        *t_hit = t[k];
        return true;
      }
    return false;
  }

  static void bounds_cb(const RTCBoundsFunctionArguments* args) {
    const auto* self = static_cast<const CylinderShape*>(args->geometryUserPtr);
    const Vec3 lo = self->bbox_min(), hi = self->bbox_max();
    // Rounded outward, so that the float box contains the double surface.
    const double pad = 1e-6 * (1 + std::max(lo.cwiseAbs().maxCoeff(), hi.cwiseAbs().maxCoeff()));
    RTCBounds* b = args->bounds_o;
    b->lower_x = static_cast<float>(lo.x() - pad);
    b->lower_y = static_cast<float>(lo.y() - pad);
    b->lower_z = static_cast<float>(lo.z() - pad);
    b->upper_x = static_cast<float>(hi.x() + pad);
    b->upper_y = static_cast<float>(hi.y() + pad);
    b->upper_z = static_cast<float>(hi.z() + pad);
  }

  static void intersect_cb(const RTCIntersectFunctionNArguments* args) {
    const auto* self = static_cast<const CylinderShape*>(args->geometryUserPtr);
    const unsigned N = args->N;
    RTCRayN* ray = RTCRayHitN_RayN(args->rayhit, N);
    RTCHitN* hit = RTCRayHitN_HitN(args->rayhit, N);
    for (unsigned i = 0; i < N; ++i) {
      if (args->valid[i] != -1) continue;
      const Vec3 o(RTCRayN_org_x(ray, N, i), RTCRayN_org_y(ray, N, i), RTCRayN_org_z(ray, N, i));
      const Vec3 d(RTCRayN_dir_x(ray, N, i), RTCRayN_dir_y(ray, N, i), RTCRayN_dir_z(ray, N, i));
      double t = 0;
      if (!self->nearest(o, d, RTCRayN_tnear(ray, N, i), RTCRayN_tfar(ray, N, i), &t)) continue;
      const float tf = static_cast<float>(t);
      if (!(tf <= RTCRayN_tfar(ray, N, i))) continue;
      const Vec3 p = o + t * d;
      const Vec3 radial = (p - self->c0_) - (p - self->c0_).dot(self->axis_) * self->axis_;
      RTCRayN_tfar(ray, N, i) = tf;
      RTCHitN_Ng_x(hit, N, i) = static_cast<float>(radial.x());
      RTCHitN_Ng_y(hit, N, i) = static_cast<float>(radial.y());
      RTCHitN_Ng_z(hit, N, i) = static_cast<float>(radial.z());
      RTCHitN_u(hit, N, i) = 0;
      RTCHitN_v(hit, N, i) = 0;
      RTCHitN_primID(hit, N, i) = args->primID;
      RTCHitN_geomID(hit, N, i) = args->geomID;
      RTCHitN_instID(hit, N, i, 0) = args->context->instID[0];
    }
  }

  static void occluded_cb(const RTCOccludedFunctionNArguments* args) {
    const auto* self = static_cast<const CylinderShape*>(args->geometryUserPtr);
    const unsigned N = args->N;
    RTCRayN* ray = args->ray;
    for (unsigned i = 0; i < N; ++i) {
      if (args->valid[i] != -1) continue;
      const Vec3 o(RTCRayN_org_x(ray, N, i), RTCRayN_org_y(ray, N, i), RTCRayN_org_z(ray, N, i));
      const Vec3 d(RTCRayN_dir_x(ray, N, i), RTCRayN_dir_y(ray, N, i), RTCRayN_dir_z(ray, N, i));
      double t = 0;
      if (self->nearest(o, d, RTCRayN_tnear(ray, N, i), RTCRayN_tfar(ray, N, i), &t))
        RTCRayN_tfar(ray, N, i) = -std::numeric_limits<float>::infinity();
    }
  }

  Vec3 c0_, c1_, axis_, e1_, e2_;
  double length_, radius_;
  bool flip_;
};

}  // namespace

LFSIM_EXPORT_PLUGIN(Shape, "shape", "cylinder", kDoc, [](const scenes::SceneNode& n, Builder& b) {
  const Vec3 p0 = n.get_point("p0", Vec3::Zero());
  const Vec3 p1 = n.get_point("p1", Vec3(0, 0, 1));
  const double r = n.get_float("radius", 1.0);
  if (!(r > 0)) n.fail(*n.find("radius"), "radius must be positive (flip_normals gives inward normals)");
  if (!((p1 - p0).squaredNorm() > 0)) {
    const scenes::Param* where = n.has("p1") ? n.find("p1") : n.find("p0");
    if (where) n.fail(*where, "p0 and p1 coincide: the cylinder has no axis; expected two distinct points");
    n.fail("p0 and p1 coincide: the cylinder has no axis");
  }
  const Mat4 m = n.get_transform("to_world", Mat4::Identity());
  const Mat3 lin = m.topLeftCorner<3, 3>();
  const Vec3 tr = m.topRightCorner<3, 1>();
  // Object frame around the axis, as Mitsuba 3 builds it (to_frame of
  // p1 - p0, the same orthonormal basis as Frame); the map must keep its
  // cross-section a circle: images of the three directions orthogonal and
  // the two cross-section ones equally long.
  const Frame f((p1 - p0).normalized());
  const Vec3 ws = lin * f.s, wt = lin * f.t, wa = lin * f.n;
  const double ls = ws.norm(), lt = wt.norm(), la = wa.norm();
  const double tol = 1e-9;
  if (!(ls > 0 && lt > 0 && la > 0) || std::abs(ls - lt) > tol * ls || std::abs(ws.dot(wt)) > tol * ls * lt ||
      std::abs(ws.dot(wa)) > tol * ls * la || std::abs(wt.dot(wa)) > tol * lt * la) {
    const scenes::Param* where = n.find("to_world");
    const std::string msg = "a cylinder's to_world must keep it circular: a rotation, a uniform scale and a "
                            "translation (a scale along the axis is allowed too), no shear";
    if (where) n.fail(*where, msg);
    n.fail(msg);
  }
  const Vec3 c0 = lin * p0 + tr, c1 = lin * p1 + tr;
  auto shape = std::make_shared<CylinderShape>(c0, c1, r * ls, ws / ls, wt / lt, n.get_boolean("flip_normals", false));
  finish_shape(n, b, *shape);
  return shape;
});

}  // namespace lfsim::render
