// Synthetic images of printed boards for the board tests: the board drawn
// from its layout at high resolution, warped by a homography (board metres
// -> target pixels) with cv::warpPerspective at 4x the target resolution,
// then area-downsampled (every target pixel the mean of its 4 x 4).
#pragma once

#include <cmath>

#include <opencv2/aruco.hpp>
#include <opencv2/imgproc.hpp>

#include "lfsim/calib/boards.h"
#include "lfsim/core/board.h"
#include "lfsim/core/opencv_dictionary.h"

namespace lfsim::calib::test {

// Drawing: pixels per square, about the 4x target's (no aliasing in the warp),
// markers (0.75 of a square, 6 cells of DICT_4X4) on whole pixels.
inline constexpr int kPx = 192;

inline BoardLayout charuco(int sx, int sy, bool legacy = false) {
  BoardLayout b;
  b.type = "charuco";
  b.squares_x = sx, b.squares_y = sy;
  b.square = 0.04, b.marker = 0.03;
  b.dictionary = "DICT_4X4_50";
  b.legacy = legacy;
  return b;
}

inline BoardLayout checkerboard(int sx, int sy) {
  BoardLayout b;
  b.type = "checkerboard";
  b.squares_x = sx, b.squares_y = sy;
  b.square = 0.04;
  return b;
}

// The printed board, kPx pixels per square (pixel centres at (j + 0.5) / kPx
// squares), squares by black_square, markers by cv::aruco::drawMarker at
// the layout's marker corners (integer pixels for square 0.04, marker 0.03).
inline cv::Mat draw_board(const BoardLayout& b) {
  cv::Mat img(b.squares_y * kPx, b.squares_x * kPx, CV_8UC1, cv::Scalar(255));
  for (int i = 0; i < b.squares_y; ++i)
    for (int j = 0; j < b.squares_x; ++j)
      if (b.black_square(i, j)) img(cv::Rect(j * kPx, i * kPx, kPx, kPx)).setTo(0);
  if (!b.is_charuco()) return img;
  const cv::Ptr<cv::aruco::Dictionary> dict =
      cv::aruco::getPredefinedDictionary(cv::aruco::PREDEFINED_DICTIONARY_NAME(opencv_dictionary_id(b.dictionary)));
  const double ppm = kPx / b.square;
  const int side = static_cast<int>(std::lround(b.marker * ppm));
  for (int m = 0; m < b.marker_count(); ++m) {
    const Vec3 tl = b.marker_corners(m)[0];
    cv::Mat marker;
    cv::aruco::drawMarker(dict, m, side, marker, 1);
    marker.copyTo(img(cv::Rect(static_cast<int>(std::lround(tl.x() * ppm)), static_cast<int>(std::lround(tl.y() * ppm)),
                               side, side)));
  }
  return img;
}

// A W x H image (4x supersampled) of board b under the homography H.
inline cv::Mat render(const BoardLayout& b, const cv::Matx33d& H, int W = 640, int Hh = 480) {
  constexpr int kF = 4;
  const double ppm = kPx / b.square;
  // Drawing pixel -> board metres, then target -> high-resolution pixels.
  const cv::Matx33d draw_to_board(1 / ppm, 0, 0.5 / ppm, 0, 1 / ppm, 0.5 / ppm, 0, 0, 1);
  const cv::Matx33d up(kF, 0, (kF - 1) / 2.0, 0, kF, (kF - 1) / 2.0, 0, 0, 1);
  cv::Mat hi, out;
  cv::warpPerspective(draw_board(b), hi, up * H * draw_to_board, cv::Size(W * kF, Hh * kF), cv::INTER_LINEAR,
                      cv::BORDER_CONSTANT, cv::Scalar(255));
  cv::resize(hi, out, cv::Size(W, Hh), 0, 0, cv::INTER_AREA);
  // A little contrast off the rails: paper is not white, ink not black.
  out.convertTo(out, CV_8U, 0.8, 25);
  return out;
}

}  // namespace lfsim::calib::test
