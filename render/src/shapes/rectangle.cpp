// rectangle: the square [-1, 1]^2 in the z = 0 plane, front side +z.
static const char* kDoc = R"(rectangle  (shape)
  to_world      transform   placement (may scale)                 default identity
  flip_normals  boolean     front side -z instead of +z           default false
  (nested)      bsdf, emitter (area)
uv: (0, 0) at (-1, -1), (1, 1) at (1, 1).
Example: <shape type="rectangle"><transform name="to_world"><scale value="2"/></transform><bsdf type="diffuse"/></shape>)";

#include "common.h"

namespace lfsim::render {

LFSIM_EXPORT_PLUGIN(Shape, "shape", "rectangle", kDoc, [](const scenes::SceneNode& n, Builder& b) {
  MeshData m;
  m.positions = {Vec3(-1, -1, 0), Vec3(1, -1, 0), Vec3(1, 1, 0), Vec3(-1, 1, 0)};
  m.uvs = {Vec2(0, 0), Vec2(1, 0), Vec2(1, 1), Vec2(0, 1)};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  auto shape = std::make_shared<TriangleMesh>(std::move(m), n.get_transform("to_world", Mat4::Identity()),
                                              n.get_boolean("flip_normals", false), true);
  finish_shape(n, b, *shape);
  return shape;
});

}  // namespace lfsim::render
