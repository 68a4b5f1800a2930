// disk: the unit disk in the z = 0 plane, front side +z.
static const char* kDoc = R"(disk  (shape)
  to_world      transform   placement (may scale)                 default identity
  flip_normals  boolean     front side -z                         default false
  (nested)      bsdf, emitter (area)
Tessellated into 512 triangles (area within 0.003 % of pi r^2); uv = (r, phi / 2 pi).
Example: <shape type="disk"><transform name="to_world"><scale value="0.3"/></transform></shape>)";

#include <cmath>

#include "common.h"

namespace lfsim::render {

LFSIM_EXPORT_PLUGIN(Shape, "shape", "disk", kDoc, [](const scenes::SceneNode& n, Builder& b) {
  constexpr int kSegments = 512;
  MeshData m;
  m.positions.emplace_back(0, 0, 0);
  m.uvs.emplace_back(0, 0);
  for (int k = 0; k <= kSegments; ++k) {
    const double phi = 2 * kPi * k / kSegments;
    m.positions.emplace_back(std::cos(phi), std::sin(phi), 0);
    m.uvs.emplace_back(1, static_cast<double>(k) / kSegments);
  }
  for (int k = 0; k < kSegments; ++k) m.triangles.push_back({0, k + 1, k + 2});
  auto shape = std::make_shared<TriangleMesh>(std::move(m), n.get_transform("to_world", Mat4::Identity()),
                                              n.get_boolean("flip_normals", false), true);
  finish_shape(n, b, *shape);
  return shape;
});

}  // namespace lfsim::render
