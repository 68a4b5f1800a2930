// aprilgrid: Kalibr's AprilGrid calibration target (lfsim extension), one flat
// board whose printed pattern (tags and corner squares) is evaluated exactly
// at the hit point; each tag is a marker of the ground truth.
static const char* kDoc = R"(aprilgrid  (shape, lfsim extension)
  filename  string     Kalibr target YAML (target_type 'aprilgrid', tagCols, tagRows,
                       tagSize, tagSpacing, optional codeOffset); or give those four
                       below instead                                          optional
  rows      integer    tagRows: tags along y                                  default 6
  cols      integer    tagCols: tags along x                                  default 6
  size      float      tagSize: side of a tag's black square, m              required without filename
  spacing   float      tagSpacing: gap between tags / size, in (0, 1]         default 0.3
  first_id  integer    id of tag (0, 0) (Kalibr's codeOffset)                 default 0
  family    string     tag36h11b2 (Kalibr's print: tag36h11 with a 2-bit black border)
                       or a family with all data bits inside the quad         default tag36h11b2
  margin    float      white board beyond the outermost corner squares, m    default size / 2
  black     float      diffuse reflectance of black                           default 0.04
  white     float      diffuse reflectance of the board                      default 0.8
  to_world  transform  T_world_grid, rigid. Grid frame = Kalibr's target frame: origin at
                       the lower-left corner of tag 0, x along a row (tag id + 1), y to
                       the next row (id + cols), z = x cross y: the printed face looks
                       along +z                                               default identity
Tag (r, c) has id first_id + r cols + c and its black square spans
[c p, c p + size] x [r p, r p + size], p = (1 + spacing) size; black squares of side
spacing * size fill every crossing of the gaps, as kalibr_create_target_pdf prints them.
Example: <shape type="aprilgrid"><string name="filename" value="april_6x6.yaml"/></shape>)";

#include "common.h"

#include "lfsim/core/error.h"
#include "lfsim/render/base/texture.h"
#include "lfsim/scenes/aprilgrid.h"
#include "bsdfs/bsdfs.h"

namespace lfsim::render {
namespace {

class GridTexture final : public Texture {
 public:
  explicit GridTexture(scenes::AprilGrid grid) : grid_(std::move(grid)), T_grid_world_(grid_.T_world_grid.inverse()) {}
  Color eval(const SurfaceInteraction& si) const override {
    if (si.footprint)
      if (const auto poly = footprint_on_plane(si, T_grid_world_)) return Color::Constant(grid_.average_reflectance(*poly));
    const Vec3 q = T_grid_world_ * si.p;
    return Color::Constant(grid_.reflectance(q.x(), q.y()));
  }
  Color mean() const override { return Color::Constant(0.5 * (grid_.black + grid_.white)); }

 private:
  scenes::AprilGrid grid_;
  Rigid3 T_grid_world_;
};

}  // namespace

LFSIM_EXPORT_PLUGIN(Shape, "shape", "aprilgrid", kDoc, [](const scenes::SceneNode& n, Builder& b) {
  scenes::AprilGrid grid;
  if (n.has("filename")) {
    for (const char* key : {"rows", "cols", "size", "spacing", "first_id"})
      if (n.has(key))
        n.fail(*n.find(key), std::string("'") + key + "' and 'filename' both set; the Kalibr target file gives the layout");
    scenes::read_kalibr_aprilgrid(n.get_filename("filename"), grid);
  } else {
    if (!n.has("size")) n.fail("missing float parameter 'size' (tagSize, metres), or a Kalibr target 'filename'");
    grid.rows = static_cast<int>(n.get_integer("rows", 6));
    grid.cols = static_cast<int>(n.get_integer("cols", 6));
    grid.size = n.get_float("size");
    grid.spacing = n.get_float("spacing", 0.3);
    grid.first_id = static_cast<int>(n.get_integer("first_id", 0));
  }
  grid.family = n.get_string("family", "tag36h11b2");
  grid.margin = n.get_float("margin", -1.0);
  grid.black = n.get_float("black", 0.04);
  grid.white = n.get_float("white", 0.8);
  const Mat4 m = n.get_transform("to_world", Mat4::Identity());
  if (!to_rigid(m, &grid.T_world_grid, 1e-6))
    n.fail(*n.find("to_world"), "an aprilgrid's to_world must be rigid (T_world_grid): no scale or shear");
  try {
    grid.Check();
  } catch (const InputError& e) {
    n.fail(e.detail());
  }
  const Vec2 lo = grid.lo(), hi = grid.hi();
  MeshData mesh;
  mesh.positions = {Vec3(lo.x(), lo.y(), 0), Vec3(hi.x(), lo.y(), 0), Vec3(hi.x(), hi.y(), 0), Vec3(lo.x(), hi.y(), 0)};
  mesh.uvs = {Vec2(0, 0), Vec2(1, 0), Vec2(1, 1), Vec2(0, 1)};
  // Wound so that the front side faces +z (the printed face looks along +z).
  mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  auto shape = std::make_shared<TriangleMesh>(std::move(mesh), grid.T_world_grid.matrix(), false, true);
  shape->tag_family = grid.family;
  for (const scenes::TagMarker& t : grid.tags()) shape->board_tags.push_back(std::make_shared<const scenes::TagMarker>(t));
  shape->bsdf = make_diffuse(std::make_shared<GridTexture>(grid));
  return shape;
});

}  // namespace lfsim::render
