// charuco, checkerboard: OpenCV's ChArUco board and a plain checkerboard
// (lfsim extensions), one flat sheet of paper whose printed pattern is
// evaluated exactly at the hit point or averaged exactly over the pixel
// footprint; a ChArUco board's markers are markers of the ground truth, and
// simulate projects every inner corner into truth.json.
static const char* kCharucoDoc = R"(charuco  (shape, lfsim extension)
  squares_x   integer    squares along x (OpenCV's squaresX)                   required
  squares_y   integer    squares along y (squaresY)                            required
  square      float      side of a square, m (squareLength)                    required
  marker      float      side of a marker, m, < square (markerLength)          required
  dictionary  string     OpenCV's predefined dictionary: DICT_4X4_50 ... DICT_7X7_1000,
                         DICT_ARUCO_ORIGINAL, DICT_APRILTAG_16h5/25h9/36h10/36h11
                                                                               default DICT_6X6_250
  legacy      boolean    OpenCV's legacy pattern (setLegacyPattern, boards printed before
                         OpenCV 4.6): with an even squares_y the top-left square is white
                                                                               default false
  margin      float      white paper beyond the squares, m                     default square
  black       float      diffuse reflectance of black                          default 0.04
  white       float      diffuse reflectance of the paper                      default 0.8
  to_world    transform  T_world_board, rigid. Board frame = OpenCV's: origin at the outer
                         top-left corner of the top-left square as printed, x along a row
                         (to the right), y down the page, z = x cross y into the board:
                         the printed face looks along -z of the board frame  default identity
Square (row i, column j) spans [j square, (j+1) square] x [i square, (i+1) square] and is
black when i + j is even (legacy with even squares_y: odd). Each white square holds one
marker, centred, numbered 0, 1, ... row by row from the top; inner corner k =
r (squares_x - 1) + c lies at ((c+1) square, (r+1) square): OpenCV's ChArUco corner id.
Markers are listed in truth.json as tags: family tag36h11 for DICT_APRILTAG_36h11
(OpenCV's marker k is AprilTag's code k turned by 180 deg; the tag's frame is turned
with it), else the dictionary's name.
Example: <shape type="charuco"><integer name="squares_x" value="7"/>
  <integer name="squares_y" value="5"/><float name="square" value="0.04"/>
  <float name="marker" value="0.03"/></shape>)";


#include "board_shape.h"
#include "common.h"

#include "lfsim/core/error.h"
#include "lfsim/render/base/texture.h"
#include "lfsim/scenes/board.h"
#include "bsdfs/bsdfs.h"

namespace lfsim::render {
namespace {

class BoardTexture final : public Texture {
 public:
  explicit BoardTexture(scenes::PrintedBoard board)
      : board_(std::move(board)), T_board_world_(board_.T_world_board.inverse()) {}
  Color eval(const SurfaceInteraction& si) const override {
    if (si.footprint)
      if (const auto poly = footprint_on_plane(si, T_board_world_)) return Color::Constant(board_.average_reflectance(*poly));
    const Vec3 q = T_board_world_ * si.p;
    return Color::Constant(board_.reflectance(q.x(), q.y()));
  }
  Color mean() const override { return Color::Constant(0.5 * (board_.black + board_.white)); }

 private:
  scenes::PrintedBoard board_;
  Rigid3 T_board_world_;
};

int positive_int(const scenes::SceneNode& n, const char* key) {
  if (!n.has(key)) n.fail(std::string("missing integer parameter '") + key + "' (squares along the board)");
  const long long v = n.get_integer(key, 0);
  if (v < 2 || v > 1000) n.fail(*n.find(key), std::string(key) + " must lie in 2..1000, got " + std::to_string(v));
  return static_cast<int>(v);
}

}  // namespace

std::shared_ptr<Shape> board_shape(const scenes::SceneNode& n, const std::string& type) {
  scenes::PrintedBoard board;
  board.layout.type = type;
  board.layout.squares_x = positive_int(n, "squares_x");
  board.layout.squares_y = positive_int(n, "squares_y");
  if (!n.has("square")) n.fail("missing float parameter 'square' (side of a square, metres)");
  board.layout.square = n.get_float("square");
  if (type == "charuco") {
    if (!n.has("marker")) n.fail("missing float parameter 'marker' (side of a marker, metres, < square)");
    board.layout.marker = n.get_float("marker");
    board.layout.dictionary = n.get_string("dictionary", "DICT_6X6_250");
    board.layout.legacy = n.get_boolean("legacy", false);
  }
  board.margin = n.get_float("margin", -1.0);
  board.black = n.get_float("black", 0.04);
  board.white = n.get_float("white", 0.8);
  const Mat4 m = n.get_transform("to_world", Mat4::Identity());
  if (!to_rigid(m, &board.T_world_board, 1e-6))
    n.fail(*n.find("to_world"), "a " + type + "'s to_world must be rigid (T_world_board): no scale or shear");
  try {
    board.Check();
  } catch (const InputError& e) {
    n.fail(e.detail());
  }
  const Vec2 lo = board.lo(), hi = board.hi();
  MeshData mesh;
  mesh.positions = {Vec3(lo.x(), lo.y(), 0), Vec3(hi.x(), lo.y(), 0), Vec3(hi.x(), hi.y(), 0), Vec3(lo.x(), hi.y(), 0)};
  mesh.uvs = {Vec2(0, 0), Vec2(1, 0), Vec2(1, 1), Vec2(0, 1)};
  // Wound so that the front side faces -z (the printed face looks along -z).
  mesh.triangles = {{0, 2, 1}, {0, 3, 2}};
  auto shape = std::make_shared<TriangleMesh>(std::move(mesh), board.T_world_board.matrix(), false, true);
  shape->tag_family = board.tag_family();
  for (const scenes::TagMarker& t : board.tags()) shape->board_tags.push_back(std::make_shared<const scenes::TagMarker>(t));
  shape->board = std::make_shared<const scenes::PrintedBoard>(board);
  shape->bsdf = make_diffuse(std::make_shared<BoardTexture>(board));
  return shape;
}

LFSIM_EXPORT_PLUGIN(Shape, "shape", "charuco", kCharucoDoc,
                    [](const scenes::SceneNode& n, Builder&) { return board_shape(n, "charuco"); });

}  // namespace lfsim::render
