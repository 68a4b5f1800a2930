// Printed calibration boards besides tag grids: OpenCV's ChArUco board and
// a plain checkerboard (docs/scene-format.md "The charuco and checkerboard
// shapes"). Geometry only: the renderer prints it (render/src/shapes),
// simulate projects its corners into truth.json, calibrate builds OpenCV's
// detector board from it.
//
// Board frame (OpenCV's, as cv::aruco::CharucoBoard numbers its points):
// origin at the outer top-left corner of the top-left square as printed, x to
// the right along a row of squares, y down the printed page, z = x cross y
// into the board (the printed face looks along -z). Square (row i from the
// top, column j) spans [j s, (j + 1) s] x [i s, (i + 1) s], s = square.
//
// Inner corner k = r * (squares_x - 1) + c (r, c from 0) lies at
// ((c + 1) s, (r + 1) s, 0): OpenCV's ChArUco corner id (chessboardCorners
// order). findChessboardCornersSB (patternSize (squares_x - 1, squares_y - 1))
// reported them in the reverse order on an upright 9 x 6 board (its corner i
// = inner corner N - 1 - i, N = inner_corner_count(): it starts beside the
// white bottom-right square; tests/sim/charuco_board_test.cpp): match by
// geometry, not by index, for other boards.
//
// Square (i, j) is black when i + j is even: the top-left square is black.
// With `legacy` and an even number of rows, squares with i + j odd are black
// instead (OpenCV's setLegacyPattern: boards printed before OpenCV 4.6).
// ChArUco: each white square holds one marker of side `marker`, centred;
// markers are numbered 0, 1, ... over the white squares row by row from the
// top, left to right; marker corner q (OpenCV's order) is its top-left,
// top-right, bottom-right, bottom-left as printed: (x0, y0), (x0 + m, y0),
// (x0 + m, y0 + m), (x0, y0 + m) in the board frame. A marker is drawn as
// OpenCV's drawMarker draws it: a 1-bit black border around the dictionary's
// bits, bit (row, col) of the marker image at
// [x0 + (col + 1) m / (n + 2), ...] for n bits across.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "lfsim/core/transform.h"

namespace lfsim {

struct BoardLayout {
  std::string type = "charuco";  // "charuco" or "checkerboard"
  int squares_x = 0;             // squares along x (columns)
  int squares_y = 0;             // squares along y (rows)
  double square = 0;             // side of a square, metres
  double marker = 0;             // charuco: side of a marker, metres (< square)
  std::string dictionary;        // charuco: OpenCV's predefined name, e.g. "DICT_4X4_50", "DICT_APRILTAG_36h11"
  bool legacy = false;           // charuco: OpenCV's legacy pattern

  // Throws InputError naming the bad value: type "charuco" or
  // "checkerboard"; squares_x, squares_y in 2..1000 for a checkerboard,
  // 3..1000 for ChArUco; square > 0; ChArUco: 0 < marker < square and a known
  // dictionary with at least marker_count() markers. A checkerboard ignores
  // marker, dictionary and legacy.
  void Check() const;
  bool is_charuco() const { return type == "charuco"; }
  int inner_corner_count() const { return (squares_x - 1) * (squares_y - 1); }
  // Inner corner k in the board frame (z = 0).
  Vec3 inner_corner(int k) const;
  bool black_square(int i, int j) const;  // row i from the top, column j
  int marker_count() const;               // 0 for a checkerboard
  // Marker m's square (row, column) and corners in the board frame (OpenCV's order).
  std::array<int, 2> marker_square(int m) const;
  std::array<Vec3, 4> marker_corners(int m) const;
};

// OpenCV's predefined ArUco dictionaries by name: markers' bits, row-major,
// 1 = white, bits x bits each (from OpenCV's own tables). Throws InputError
// for an unknown name, listing the known ones.
struct ArucoDictionary {
  std::string name;
  int bits = 0;        // data bits across a marker (4, 5, 6, 7; 6 for APRILTAG_36h11)
  int count = 0;       // markers in the dictionary
  int max_correction = 0;
  // Marker id's bit (row, col), row-major, 1 = white, without the black
  // border. Throws InputError for an id outside 0..count-1.
  std::vector<std::uint8_t> marker_bits(int id) const;
  // Every marker's bits, marker after marker (count * bits * bits), as
  // cv::aruco::Dictionary::getBitsFromByteList decodes OpenCV's table.
  std::vector<std::uint8_t> table;
};
// Loaded once, thread-safe; the reference stays valid.
const ArucoDictionary& aruco_dictionary(const std::string& name);
std::vector<std::string> aruco_dictionary_names();

}  // namespace lfsim
