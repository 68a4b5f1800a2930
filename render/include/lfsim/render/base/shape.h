// Shape interface. Embree finds the primitive; the hit is then recomputed
// in double precision by the shape. The concrete shapes the scene and tests
// name are in lfsim/render/shapes.h.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include <embree3/rtcore.h>

#include "lfsim/render/types.h"
#include "lfsim/scenes/apriltag_marker.h"
#include "lfsim/scenes/board.h"

namespace lfsim::render {

class Bsdf;
class Emitter;
class Texture;

struct AreaSample {
  Vec3 p, n;        // point and front-side normal
  double pdf = 0;   // per unit area
};

class Shape {
 public:
  virtual ~Shape() = default;
  // Adds the shape to an Embree scene with the given geometry id.
  virtual void attach_embree(RTCDevice device, RTCScene scene, unsigned geom_id) const = 0;
  // Fills p, ng, sh, uv, t from Embree's hit (primitive, float t) in double.
  // Returns false when the double-precision recomputation misses (grazing).
  virtual bool interaction(const Ray& ray, unsigned prim, double t_hint,
                           SurfaceInteraction* si) const = 0;
  virtual double area() const = 0;
  virtual AreaSample sample_area(const Vec2& u) const = 0;
  virtual Vec3 bbox_min() const = 0;
  virtual Vec3 bbox_max() const = 0;
  // Primitives Embree numbers in this shape: a mesh's triangles, 1 for an
  // analytic shape.
  virtual unsigned primitive_count() const { return 1; }

  std::string name;                 // the id attribute, or "<type>#<index>"
  std::string type;                 // plugin name
  std::shared_ptr<const Bsdf> bsdf;
  std::shared_ptr<Emitter> emitter;  // area emitter, or null
  int tag_id = -1;                   // AprilTag id for marker shapes
  std::string tag_family;
  std::shared_ptr<const scenes::TagMarker> marker;  // marker shapes: the printed tag (ground truth)
  // A marker board (aprilgrid): every tag printed on it, in id order (ground truth).
  std::vector<std::shared_ptr<const scenes::TagMarker>> board_tags;
  // A printed board (charuco, checkerboard): its layout and pose, whose inner
  // corners simulate projects into truth.json (ChArUco markers are also in board_tags).
  std::shared_ptr<const scenes::PrintedBoard> board;
  bool has_markers() const { return marker != nullptr || !board_tags.empty() || board != nullptr; }
};

}  // namespace lfsim::render
