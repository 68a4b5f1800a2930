// Wavefront OBJ meshes (render::parse_obj, the obj shape's reader), then the
// triangle mesh the shape builds from them.
#include <sstream>

#include "harness.h"
#include "lfsim/render/internal/mesh_readers.h"
#include "mesh.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace lfsim;
  std::istringstream in(fuzz::text(data, size));
  render::MeshData m;
  if (!fuzz::refused([&] { m = render::parse_obj("mesh.obj", in, true /* flip_tex */); })) fuzz::build_mesh(std::move(m));
  return 0;
}
