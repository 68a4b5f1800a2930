// Stanford PLY meshes (render::parse_ply, the ply shape's reader), then the
// triangle mesh the shape builds from them.
#include "harness.h"
#include "lfsim/render/internal/mesh_readers.h"
#include "mesh.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace lfsim;
  const std::string bytes = fuzz::text(data, size);
  render::MeshData m;
  if (!fuzz::refused([&] { m = render::parse_ply("mesh.ply", bytes, false /* flip_tex */); })) fuzz::build_mesh(std::move(m));
  return 0;
}
