// Concrete shapes shared beyond their plugin file. Triangle meshes back
// rectangle, cube, disk, obj, ply, serialized and the AprilTag marker;
// spheres are analytic (cylinder.cpp keeps its own analytic shape). A
// shape group holds shapes declared once; instances place them with any
// affine to_world (Embree instancing: the group's geometry exists once
// however often it is placed).
#pragma once

#include <array>
#include <cmath>
#include <memory>
#include <vector>

#include <embree3/rtcore.h>

#include "lfsim/render/base/shape.h"
#include "lfsim/render/types.h"

namespace lfsim::render {

// Triangle mesh in world space (to_world already applied).
struct MeshData {
  std::vector<Vec3> positions;
  std::vector<Vec3> normals;    // per vertex, optional (empty: TriangleMesh computes angle-weighted ones, or shades flat with face_normals)
  std::vector<Vec2> uvs;        // per vertex, optional
  std::vector<std::array<int, 3>> triangles;
};

class TriangleMesh : public Shape {
 public:
  // Applies to_world (normals by the inverse transpose), flips when asked.
  TriangleMesh(MeshData data, const Mat4& to_world, bool flip_normals, bool face_normals);
  void attach_embree(RTCDevice device, RTCScene scene, unsigned geom_id) const override;
  bool interaction(const Ray& ray, unsigned prim, double t_hint,
                   SurfaceInteraction* si) const override;
  double area() const override { return total_area_; }
  AreaSample sample_area(const Vec2& u) const override;
  Vec3 bbox_min() const override;
  Vec3 bbox_max() const override;
  unsigned primitive_count() const override { return static_cast<unsigned>(data_.triangles.size()); }
  const MeshData& data() const { return data_; }
  // Flat shading (no vertex normals): the shading frame is face_frame(prim),
  // around the front-side unit normal.
  bool flat() const { return data_.normals.empty(); }
  // The unit front-side normal of triangle prim (SurfaceInteraction::ng).
  const Vec3& unit_normal(unsigned prim) const { return unit_normal_[prim]; }
  const Frame& face_frame(unsigned prim) const { return face_frame_[prim]; }
  // Cumulative triangle areas (sample_area picks a triangle by them).
  const std::vector<double>& area_cdf() const { return cdf_; }
  // The first half of interaction(): the exact (double) distance t to the
  // plane of triangle prim and the point p there (Embree's distance for a
  // ray in the plane itself). interaction() computes its hit with this very
  // function, so a caller that needs only the point and the geometric
  // normal (the aov pass) gets the same bits.
  void hit_point(const Ray& ray, unsigned prim, double t_hint, double* t, Vec3* p) const {
    const Vec3& p0 = data_.positions[data_.triangles[prim][0]];
    const Vec3& n = unit_normal_[prim];
    const double denom = ray.d.dot(n);
    const double t_plane = (p0 - ray.o).dot(n) / denom;
    *t = denom != 0 && std::isfinite(t_plane) ? t_plane : t_hint;
    *p = ray.o + *t * ray.d;
  }

 private:
  MeshData data_;
  bool flip_ = false;
  std::vector<double> cdf_;  // triangle area CDF
  // Per triangle: the unit front-side normal, and e1 x e2 / |e1 x e2|^2
  // (barycentrics are dot products with it).
  std::vector<Vec3> unit_normal_, bary_normal_;
  std::vector<Frame> face_frame_;  // shading frames of flat-shaded meshes (no vertex normals)
  double total_area_ = 0;
};

class SphereShape : public Shape {
 public:
  SphereShape(const Vec3& center, double radius, bool flip_normals);
  void attach_embree(RTCDevice device, RTCScene scene, unsigned geom_id) const override;
  bool interaction(const Ray& ray, unsigned prim, double t_hint,
                   SurfaceInteraction* si) const override;
  double area() const override { return 4 * kPi * radius_ * radius_; }
  AreaSample sample_area(const Vec2& u) const override;
  Vec3 bbox_min() const override { return center_ - Vec3::Constant(radius_); }
  Vec3 bbox_max() const override { return center_ + Vec3::Constant(radius_); }

 private:
  Vec3 center_;
  double radius_;
  bool flip_;
};

// shapegroup: shapes that are not rendered by themselves, only through
// instances. Their primitives are numbered consecutively, member by member,
// so that one index names a member and its own primitive.
class ShapeGroup final : public Shape {
 public:
  explicit ShapeGroup(std::vector<std::shared_ptr<Shape>> members);
  // The scene builds one Embree scene per group (Scene::commit).
  void attach_embree(RTCDevice device, RTCScene scene, unsigned geom_id) const override;
  // prim: the group's primitive index. Sets si->shape to the member hit.
  bool interaction(const Ray& ray, unsigned prim, double t_hint,
                   SurfaceInteraction* si) const override;
  double area() const override;
  AreaSample sample_area(const Vec2& u) const override;  // never called: groups do not emit
  Vec3 bbox_min() const override { return bmin_; }
  Vec3 bbox_max() const override { return bmax_; }
  unsigned primitive_count() const override { return offsets_.back(); }

  const std::vector<std::shared_ptr<Shape>>& members() const { return members_; }
  // The group's index of member k's first primitive.
  unsigned prim_offset(std::size_t k) const { return offsets_[k]; }

 private:
  std::vector<std::shared_ptr<Shape>> members_;
  std::vector<unsigned> offsets_;  // members_.size() + 1 prefix sums of primitive counts
  Vec3 bmin_, bmax_;
};

// instance: a shape group placed by an affine to_world (scale and shear
// included). The hit is recomputed by the member in the group's frame and
// mapped to the world: points by to_world, geometric and shading normals by
// its inverse transpose (then a shading frame around the shading normal, as
// Mitsuba 3 does), t rescaled to the world ray, uv unchanged. The member's
// BSDF shades it; SurfaceInteraction::shape is the member,
// prim_index the group's primitive index, shape_index the instance's.
// Its own `bsdf` is a member's (a delta one if any member has one), so that
// scans over Scene::shapes() for mirrors and glass see the group's.
class InstanceShape final : public Shape {
 public:
  InstanceShape(std::shared_ptr<const ShapeGroup> group, const Mat4& to_world);
  // The scene attaches instances once their group's Embree scene exists (Scene::commit).
  void attach_embree(RTCDevice device, RTCScene scene, unsigned geom_id) const override;
  bool interaction(const Ray& ray, unsigned prim, double t_hint,
                   SurfaceInteraction* si) const override;
  double area() const override;  // not defined for a general affine map; instances do not emit
  AreaSample sample_area(const Vec2& u) const override;
  Vec3 bbox_min() const override { return bmin_; }
  Vec3 bbox_max() const override { return bmax_; }
  unsigned primitive_count() const override { return group_->primitive_count(); }

  const std::shared_ptr<const ShapeGroup>& group() const { return group_; }
  const Mat4& to_world() const { return to_world_; }

 private:
  std::shared_ptr<const ShapeGroup> group_;
  Mat4 to_world_;
  Mat3 lin_, inv_lin_, normal_map_;  // linear part, its inverse, inverse transpose
  Vec3 translation_;
  Vec3 bmin_, bmax_;
};

}  // namespace lfsim::render
