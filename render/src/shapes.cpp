// The concrete shapes of lfsim/render/shapes.h that several shape plugins
// build (triangle meshes and spheres), and what every shape plugin reads
// besides its geometry (shapes/common.h).
#include <algorithm>
#include <cmath>

#include "lfsim/core/error.h"
#include "lfsim/render/base/emitter.h"
#include "lfsim/render/registry.h"
#include "lfsim/render/shapes.h"
#include "lfsim/render/warp.h"
#include "shapes/common.h"

namespace lfsim::render {

namespace {

// Mitsuba 3 gives a mesh without vertex normals smooth ones unless
// face_normals is set: each vertex the average of its triangles' normals
// weighted by the triangle's angle at that vertex (Thuermer and Wuethrich,
// "Computing vertex normals from polygonal facets", JGT 1998), which does not
// depend on how a face was split into triangles. A vertex whose weighted sum
// vanishes (a sliver, or two faces back to back) takes the normal of its
// first triangle.
std::vector<Vec3> angle_weighted_normals(const MeshData& m) {
  const std::size_t nv = m.positions.size();
  std::vector<Vec3> sum(nv, Vec3::Zero()), fallback(nv, Vec3::Zero());
  for (const auto& t : m.triangles) {
    const Vec3 n = (m.positions[t[1]] - m.positions[t[0]])
                       .cross(m.positions[t[2]] - m.positions[t[0]]);
    const double len = n.norm();
    if (!(len > 0)) continue;
    const Vec3 un = n / len;
    for (int k = 0; k < 3; ++k) {
      const Vec3& p = m.positions[t[k]];
      const Vec3 a = m.positions[t[(k + 1) % 3]] - p, b = m.positions[t[(k + 2) % 3]] - p;
      const double angle = std::atan2(a.cross(b).norm(), a.dot(b));
      sum[t[k]] += angle * un;
      if (fallback[t[k]].squaredNorm() == 0) fallback[t[k]] = un;
    }
  }
  std::vector<Vec3> normals(nv);
  for (std::size_t i = 0; i < nv; ++i) {
    const double len = sum[i].norm();
    normals[i] = len > 1e-12 ? Vec3(sum[i] / len) : fallback[i].squaredNorm() > 0 ? fallback[i] : Vec3(Vec3::UnitZ());
  }
  return normals;
}

}  // namespace

TriangleMesh::TriangleMesh(MeshData data, const Mat4& to_world, bool flip_normals,
                           bool face_normals)
    : data_(std::move(data)), flip_(flip_normals) {
  const Mat3 lin = to_world.topLeftCorner<3, 3>();
  const Vec3 tr = to_world.topRightCorner<3, 1>();
  const Mat3 normal_map = lin.inverse().transpose();
  for (Vec3& p : data_.positions) p = lin * p + tr;
  if (face_normals) data_.normals.clear();
  for (Vec3& n : data_.normals) n = (normal_map * n).normalized();
  // A mirroring to_world (negative determinant) reverses the winding; keep
  // the front side where the untransformed mesh had it.
  if (lin.determinant() < 0)
    for (auto& t : data_.triangles) std::swap(t[1], t[2]);
  if (!face_normals && data_.normals.empty()) data_.normals = angle_weighted_normals(data_);
  cdf_.reserve(data_.triangles.size());
  unit_normal_.reserve(data_.triangles.size());
  bary_normal_.reserve(data_.triangles.size());
  for (const auto& t : data_.triangles) {
    const Vec3& a = data_.positions[t[0]];
    const Vec3 n = (data_.positions[t[1]] - a).cross(data_.positions[t[2]] - a);
    const double len2 = n.squaredNorm();
    total_area_ += 0.5 * std::sqrt(len2);
    cdf_.push_back(total_area_);
    unit_normal_.push_back(len2 > 0 ? Vec3((flip_ ? -1.0 : 1.0) * n / std::sqrt(len2)) : Vec3(Vec3::UnitZ()));
    bary_normal_.push_back(len2 > 0 ? Vec3(n / len2) : Vec3(Vec3::Zero()));
    if (data_.normals.empty()) face_frame_.emplace_back(unit_normal_.back());
  }
}

void TriangleMesh::attach_embree(RTCDevice device, RTCScene scene, unsigned geom_id) const {
  RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
  auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0,
                                                        RTC_FORMAT_FLOAT3, 3 * sizeof(float),
                                                        data_.positions.size()));
  for (std::size_t i = 0; i < data_.positions.size(); ++i)
    for (int k = 0; k < 3; ++k) v[3 * i + k] = static_cast<float>(data_.positions[i][k]);
  auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0,
                                                             RTC_FORMAT_UINT3, 3 * sizeof(unsigned),
                                                             data_.triangles.size()));
  for (std::size_t i = 0; i < data_.triangles.size(); ++i)
    for (int k = 0; k < 3; ++k) idx[3 * i + k] = static_cast<unsigned>(data_.triangles[i][k]);
  rtcCommitGeometry(g);
  rtcAttachGeometryByID(scene, g, geom_id);
  rtcReleaseGeometry(g);
}

bool TriangleMesh::interaction(const Ray& ray, unsigned prim, double t_hint,
                               SurfaceInteraction* si) const {
  const auto& tri = data_.triangles[prim];
  const Vec3& p0 = data_.positions[tri[0]];
  const Vec3& p1 = data_.positions[tri[1]];
  const Vec3& p2 = data_.positions[tri[2]];
  const Vec3 e1 = p1 - p0, e2 = p2 - p0;
  const Vec3& n = unit_normal_[prim];
  const Vec3& nb = bary_normal_[prim];
  // Exact (double) intersection with the triangle's plane; barycentrics of
  // that point. Embree already decided that the primitive is hit; a ray in
  // the plane itself keeps Embree's distance.
  double t;
  Vec3 p;
  hit_point(ray, prim, t_hint, &t, &p);
  const Vec3 q = p - p0;
  const double b1 = q.cross(e2).dot(nb);
  const double b2 = e1.cross(q).dot(nb);
  const double b0 = 1 - b1 - b2;
  si->t = t;
  si->p = p;
  si->ng = n;
  if (!data_.normals.empty()) {
    Vec3 ns = (b0 * data_.normals[tri[0]] + b1 * data_.normals[tri[1]] + b2 * data_.normals[tri[2]])
                  .normalized();
    if (flip_) ns = -ns;
    si->sh = Frame(ns);
  } else {
    si->sh = face_frame_[prim];
  }
  if (!data_.uvs.empty())
    si->uv = b0 * data_.uvs[tri[0]] + b1 * data_.uvs[tri[1]] + b2 * data_.uvs[tri[2]];
  else
    si->uv = Vec2(b1, b2);
  si->prim_index = static_cast<int>(prim);
  return std::isfinite(t);
}

AreaSample TriangleMesh::sample_area(const Vec2& u) const {
  // Pick a triangle by area (reusing u.x), then a uniform point on it.
  const double target = u.x() * total_area_;
  auto it = std::upper_bound(cdf_.begin(), cdf_.end(), target);
  std::size_t k = std::min<std::size_t>(it - cdf_.begin(), cdf_.size() - 1);
  const double lo = k == 0 ? 0.0 : cdf_[k - 1];
  const double width = cdf_[k] - lo;
  const double ux = width > 0 ? std::clamp((target - lo) / width, 0.0, 1.0 - 1e-16) : 0.5;
  const auto& tri = data_.triangles[k];
  const Vec3& p0 = data_.positions[tri[0]];
  const Vec3& p1 = data_.positions[tri[1]];
  const Vec3& p2 = data_.positions[tri[2]];
  const Vec2 b = square_to_triangle(Vec2(ux, u.y()));
  AreaSample s;
  s.p = (1 - b.x() - b.y()) * p0 + b.x() * p1 + b.y() * p2;
  s.n = unit_normal_[k];
  s.pdf = 1.0 / total_area_;
  return s;
}

Vec3 TriangleMesh::bbox_min() const {
  Vec3 m = Vec3::Constant(kInf);
  for (const Vec3& p : data_.positions) m = m.cwiseMin(p);
  return m;
}
Vec3 TriangleMesh::bbox_max() const {
  Vec3 m = Vec3::Constant(-kInf);
  for (const Vec3& p : data_.positions) m = m.cwiseMax(p);
  return m;
}

SphereShape::SphereShape(const Vec3& center, double radius, bool flip_normals)
    : center_(center), radius_(radius), flip_(flip_normals) {}

void SphereShape::attach_embree(RTCDevice device, RTCScene scene, unsigned geom_id) const {
  RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_SPHERE_POINT);
  auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0,
                                                        RTC_FORMAT_FLOAT4, 4 * sizeof(float), 1));
  v[0] = static_cast<float>(center_.x());
  v[1] = static_cast<float>(center_.y());
  v[2] = static_cast<float>(center_.z());
  v[3] = static_cast<float>(radius_);
  rtcCommitGeometry(g);
  rtcAttachGeometryByID(scene, g, geom_id);
  rtcReleaseGeometry(g);
}

bool SphereShape::interaction(const Ray& ray, unsigned, double t_hint,
                              SurfaceInteraction* si) const {
  // |o + t d - c|^2 = r^2 in double; the root nearest to Embree's t.
  const Vec3 oc = ray.o - center_;
  const double b = oc.dot(ray.d);
  const double c = oc.squaredNorm() - radius_ * radius_;
  const double disc = b * b - c;
  double t = t_hint;
  if (disc >= 0) {
    const double sq = std::sqrt(disc);
    // Numerically stable pair of roots.
    const double q = b > 0 ? -b - sq : -b + sq;
    const double ta = q, tb = q != 0 ? c / q : q;
    t = std::abs(ta - t_hint) < std::abs(tb - t_hint) ? ta : tb;
  }
  const Vec3 p = ray.o + t * ray.d;
  Vec3 n = (p - center_).normalized();
  si->t = t;
  si->p = center_ + radius_ * n;  // project back onto the surface
  if (flip_) n = -n;
  si->ng = n;
  si->sh = Frame(n);
  const Vec3 l = (p - center_) / radius_;
  double phi = std::atan2(l.y(), l.x());
  if (phi < 0) phi += 2 * kPi;
  si->uv = Vec2(phi / (2 * kPi), std::acos(std::clamp(l.z(), -1.0, 1.0)) / kPi);
  si->prim_index = 0;
  return std::isfinite(t);
}

AreaSample SphereShape::sample_area(const Vec2& u) const {
  AreaSample s;
  const Vec3 d = square_to_uniform_sphere(u);
  s.p = center_ + radius_ * d;
  s.n = flip_ ? -d : d;
  s.pdf = 1.0 / area();
  return s;
}

std::shared_ptr<Shape> file_mesh_shape(const scenes::SceneNode& node, Builder& builder, MeshData mesh, bool flat) {
  auto shape = std::make_shared<TriangleMesh>(std::move(mesh), node.get_transform("to_world", Mat4::Identity()),
                                              node.get_boolean("flip_normals", false),
                                              node.get_boolean("face_normals", false) || flat);
  finish_shape(node, builder, *shape);
  return shape;
}

void finish_shape(const scenes::SceneNode& node, Builder& builder, Shape& shape) {
  shape.bsdf = builder.bsdf_child(node);
  if (auto e = node.child_of("emitter")) {
    shape.emitter = builder.create<Emitter>(e);
    if (!shape.emitter->on_shape())
      e->fail("a '" + e->type + "' emitter does not emit from a shape; a shape carries an area or lightfield emitter");
  }
}

}  // namespace lfsim::render
