// checkerboard: a plain checkerboard (lfsim extension); the shape is built
// by charuco.cpp's board_shape, as the charuco shape is.
static const char* kCheckerboardDoc = R"(checkerboard  (shape, lfsim extension)
  squares_x   integer    squares along x (inner corners: squares_x - 1)        required
  squares_y   integer    squares along y                                       required
  square      float      side of a square, m                                   required
  margin      float      white paper beyond the squares, m                     default square
  black       float      diffuse reflectance of black                          default 0.04
  white       float      diffuse reflectance of the paper                      default 0.8
  to_world    transform  T_world_board, rigid; the board frame of charuco: origin at the
                         outer top-left corner of the top-left (black) square, x right, y
                         down the page, the printed face looks along -z       default identity
Square (i, j) is black when i + j is even. Inner corner k = r (squares_x - 1) + c lies at
((c+1) square, (r+1) square): the order findChessboardCornersSB reports with patternSize
(squares_x - 1, squares_y - 1) on an upright board.
Example: <shape type="checkerboard"><integer name="squares_x" value="9"/>
  <integer name="squares_y" value="6"/><float name="square" value="0.025"/></shape>)";

#include "board_shape.h"

namespace lfsim::render {

LFSIM_EXPORT_PLUGIN(Shape, "shape", "checkerboard", kCheckerboardDoc,
                    [](const scenes::SceneNode& n, Builder&) { return board_shape(n, "checkerboard"); });

}  // namespace lfsim::render
