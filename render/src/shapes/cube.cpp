// cube: the cube [-1, 1]^3 with outward normals.
static const char* kDoc = R"(cube  (shape)
  to_world      transform   placement (may scale)                 default identity
  flip_normals  boolean     inward normals                        default false
  (nested)      bsdf, emitter (area)
Example: <shape type="cube"><transform name="to_world"><scale x="2" y="0.1" z="1"/></transform></shape>)";

#include "common.h"

namespace lfsim::render {

LFSIM_EXPORT_PLUGIN(Shape, "shape", "cube", kDoc, [](const scenes::SceneNode& n, Builder& b) {
  MeshData m;
  // Six faces, four vertices each (own uvs), counter-clockwise seen from outside.
  for (int axis = 0; axis < 3; ++axis) {
    for (int sign = -1; sign <= 1; sign += 2) {
      const int a1 = (axis + 1) % 3, a2 = (axis + 2) % 3;
      const int base = static_cast<int>(m.positions.size());
      const double uvs[4][2] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
      for (int k = 0; k < 4; ++k) {
        Vec3 p;
        p[axis] = sign;
        p[a1] = 2 * uvs[k][0] - 1;
        p[a2] = 2 * uvs[k][1] - 1;
        m.positions.push_back(p);
        m.uvs.emplace_back(uvs[k][0], uvs[k][1]);
      }
      // (a1, a2, axis) is right-handed, so this winding faces +axis.
      if (sign > 0)
        m.triangles.push_back({base, base + 1, base + 2}), m.triangles.push_back({base, base + 2, base + 3});
      else
        m.triangles.push_back({base, base + 2, base + 1}), m.triangles.push_back({base, base + 3, base + 2});
    }
  }
  auto shape = std::make_shared<TriangleMesh>(std::move(m), n.get_transform("to_world", Mat4::Identity()),
                                              n.get_boolean("flip_normals", false), true);
  finish_shape(n, b, *shape);
  return shape;
});

}  // namespace lfsim::render
