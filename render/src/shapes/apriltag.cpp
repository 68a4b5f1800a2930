// apriltag: an AprilTag 3 marker (lfsim extension), a flat printed square
// whose texture comes from the family's code bits at the exact hit point.
static const char* kDoc = R"(apriltag  (shape, lfsim extension)
  family    string     AprilTag 3 family                                     default tag36h11
  id        integer    code index in the family                              required
  size      float      side of the detected quad (black/white border), m    required
  border    float      extra white margin around the printed pattern, m     default 0
  black     float      diffuse reflectance of black cells                   default 0.04
  white     float      diffuse reflectance of white cells and margin        default 0.8
  to_world  transform  T_world_tag, rigid (tag frame: x right, y down, z into the tag;
                       the printed face looks along -z)                      default identity
  texture   string     exact | nearest | bilinear: how the printed pattern is looked up.
                       exact: at the hit point (with the box pixel filter, averaged
                       exactly over the pixel's footprint); nearest, bilinear: as an
                       image texture of texels_per_cell texels per cell (texel centres
                       at (i + 1/2) / texels, outside the pattern white), the way a
                       tag image is sampled in other renderers                default exact
  texels_per_cell integer  texels per cell for nearest and bilinear            default 4
The printed pattern spans size * total_width / width_at_border (10/8 for tag36h11).
Example: <shape type="apriltag"><integer name="id" value="3"/><float name="size" value="0.12"/>
           <transform name="to_world"><lookat origin="0,0,0" target="0,0,1" up="0,-1,0"/></transform></shape>)";

#include "common.h"

#include <cmath>

#include "lfsim/core/apriltag.h"
#include "lfsim/core/error.h"
#include "lfsim/render/base/texture.h"
#include "lfsim/scenes/apriltag_marker.h"
#include "bsdfs/bsdfs.h"

namespace lfsim::render {
namespace {

enum class TagLookup { kExact, kNearest, kBilinear };

class TagTexture final : public Texture {
 public:
  TagTexture(scenes::TagMarker tag, TagLookup lookup, int texels_per_cell)
      : tag_(std::move(tag)), T_tag_world_(tag_.T_world_tag.inverse()), lookup_(lookup) {
    const TagFamilyInfo& f = tag_family(tag_.family);
    texels_ = f.total_width * texels_per_cell;
    printed_ = tag_printed_side(f, tag_.size);
  }
  Color eval(const SurfaceInteraction& si) const override {
    if (lookup_ != TagLookup::kExact) {
      const Vec3 p_tag = T_tag_world_ * si.p;
      return Color::Constant(texture_lookup(p_tag.x(), p_tag.y()));
    }
    if (si.footprint)
      if (const auto poly = footprint_on_plane(si, T_tag_world_)) return Color::Constant(tag_.average_reflectance(*poly));
    const Vec3 p_tag = T_tag_world_ * si.p;
    return Color::Constant(tag_.reflectance(p_tag.x(), p_tag.y()));
  }
  Color mean() const override { return Color::Constant(0.5 * (tag_.black + tag_.white)); }

 private:
  // Texel (i, j)'s value: the pattern at its centre (texels nest in cells).
  double texel(int i, int j) const {
    const double h = 0.5 * printed_, t = printed_ / texels_;
    if (i < 0 || j < 0 || i >= texels_ || j >= texels_) return tag_.white;
    return tag_.reflectance(-h + (i + 0.5) * t, -h + (j + 0.5) * t);
  }
  // The pattern as an image texture of texels_ x texels_ texels over the
  // printed side, looked up at tag-frame (x, y).
  double texture_lookup(double x, double y) const {
    const double h = 0.5 * printed_;
    const double s = (x + h) / printed_ * texels_, r = (y + h) / printed_ * texels_;
    if (lookup_ == TagLookup::kNearest)
      return texel(static_cast<int>(std::floor(s)), static_cast<int>(std::floor(r)));
    const double fs = s - 0.5 - std::floor(s - 0.5), fr = r - 0.5 - std::floor(r - 0.5);
    const int i = static_cast<int>(std::floor(s - 0.5)), j = static_cast<int>(std::floor(r - 0.5));
    return (1 - fr) * ((1 - fs) * texel(i, j) + fs * texel(i + 1, j)) +
           fr * ((1 - fs) * texel(i, j + 1) + fs * texel(i + 1, j + 1));
  }

  scenes::TagMarker tag_;
  Rigid3 T_tag_world_;
  TagLookup lookup_;
  int texels_ = 0;
  double printed_ = 0;
};

}  // namespace

LFSIM_EXPORT_PLUGIN(Shape, "shape", "apriltag", kDoc, [](const scenes::SceneNode& n, Builder& b) {
  scenes::TagMarker tag;
  tag.family = n.get_string("family", "tag36h11");
  const scenes::Param* id = n.find("id");
  if (!id) n.fail("missing integer parameter 'id' (the tag's code index)");
  tag.id = static_cast<int>(n.get_integer("id", 0));
  if (!n.has("size")) n.fail("missing float parameter 'size' (side of the detected quad, metres)");
  tag.size = n.get_float("size");
  tag.border = n.get_float("border", 0.0);
  tag.black = n.get_float("black", 0.04);
  tag.white = n.get_float("white", 0.8);
  const Mat4 m = n.get_transform("to_world", Mat4::Identity());
  if (!to_rigid(m, &tag.T_world_tag, 1e-6))
    n.fail(*n.find("to_world"), "an apriltag's to_world must be rigid (T_world_tag): no scale or shear");
  tag.Check();
  const std::string texture = n.get_string("texture", "exact");
  TagLookup lookup = TagLookup::kExact;
  if (texture == "nearest") lookup = TagLookup::kNearest;
  else if (texture == "bilinear") lookup = TagLookup::kBilinear;
  else if (texture != "exact") n.fail(*n.find("texture"), "texture must be exact, nearest or bilinear, got '" + texture + "'");
  const long long texels = n.get_integer("texels_per_cell", 4);
  if (texels < 1 || texels > 64) n.fail(*n.find("texels_per_cell"), "texels_per_cell must lie in 1..64");
  const double h = tag.half_extent();
  MeshData mesh;
  mesh.positions = {Vec3(-h, -h, 0), Vec3(h, -h, 0), Vec3(h, h, 0), Vec3(-h, h, 0)};
  mesh.uvs = {Vec2(0, 0), Vec2(1, 0), Vec2(1, 1), Vec2(0, 1)};
  // Wound so that the front side faces -z (the printed face looks along -z).
  mesh.triangles = {{0, 2, 1}, {0, 3, 2}};
  auto shape = std::make_shared<TriangleMesh>(std::move(mesh), tag.T_world_tag.matrix(), false, true);
  shape->tag_id = tag.id;
  shape->tag_family = tag.family;
  shape->marker = std::make_shared<const scenes::TagMarker>(tag);
  shape->bsdf = make_diffuse(std::make_shared<TagTexture>(tag, lookup, static_cast<int>(texels)));
  return shape;
});

}  // namespace lfsim::render
