// Mitsuba .serialized meshes (render::parse_serialized, the serialized
// shape's reader): the first mesh, and the second through the end-of-file
// dictionary; then the triangle mesh the shape builds from each.
#include "harness.h"
#include "lfsim/render/internal/mesh_readers.h"
#include "mesh.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace lfsim;
  const std::string bytes = fuzz::text(data, size);
  for (long long shape_index : {0, 1}) {
    render::MeshData m;
    bool face_normals = false;
    if (!fuzz::refused([&] { m = render::parse_serialized("mesh.serialized", bytes, shape_index, &face_normals); }))
      fuzz::build_mesh(std::move(m));
  }
  return 0;
}
