// Board detection (calib/boards.h) on images made here: the board drawn from
// its layout at high resolution, warped by a known homography
// (cv::warpPerspective at 4x the target resolution) and area-downsampled;
// the corners against the homography's analytic image of the layout's
// inner corners. OpenCV's own CharucoBoard equals ours for non-legacy layouts.
#include <cmath>
#include <cstdio>

#include <gtest/gtest.h>

#include <opencv2/aruco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "boardcalib_images.h"
#include "lfsim/calib/boards.h"
#include "lfsim/calib/internal/opencv_board.h"
#include "lfsim/core/board.h"
#include "lfsim/core/error.h"

namespace lfsim::calib {
namespace {

using test::charuco;
using test::checkerboard;
using test::render;

// Board metres -> target pixels: a camera (f = 600 px, 640 x 480) 0.45 m
// from the board's centre, tilted by `tilt` about the image x axis, the
// board turned by `quarter` quarter turns (plus 7 deg) about its normal.
cv::Matx33d board_to_image(const BoardLayout& b, int quarter, double tilt_deg = 25) {
  const double a = quarter * M_PI / 2 + 7 * M_PI / 180, t = tilt_deg * M_PI / 180;
  const cv::Matx33d Rz(std::cos(a), -std::sin(a), 0, std::sin(a), std::cos(a), 0, 0, 0, 1);
  const cv::Matx33d Rx(1, 0, 0, 0, std::cos(t), -std::sin(t), 0, std::sin(t), std::cos(t));
  const cv::Matx33d R = Rx * Rz;  // board -> camera
  const cv::Vec3d centre(b.squares_x * b.square / 2, b.squares_y * b.square / 2, 0);
  const cv::Vec3d T = cv::Vec3d(0, 0, 0.45) - R * centre;
  const cv::Matx33d K(600, 0, 319.5, 0, 600, 239.5, 0, 0, 1);
  const cv::Matx33d Rt(R(0, 0), R(0, 1), T[0], R(1, 0), R(1, 1), T[1], R(2, 0), R(2, 1), T[2]);
  return K * Rt;
}

Vec2 expected(const BoardLayout& b, const cv::Matx33d& H, int id) {
  const Vec3 X = b.inner_corner(id);
  const cv::Vec3d p = H * cv::Vec3d(X.x(), X.y(), 1);
  return Vec2(p[0] / p[2], p[1] / p[2]);
}

// The detected corners against the homography's: largest and RMS distance,
// and the mean error vector (a bias would show there).
struct Errors {
  double worst = 0, rms = 0;
  Vec2 mean = Vec2::Zero();
};
Errors errors(const BoardLayout& b, const cv::Matx33d& H, const BoardDetection& d) {
  Errors e;
  for (std::size_t i = 0; i < d.ids.size(); ++i) {
    const Vec2 r = d.corners[i] - expected(b, H, d.ids[i]);
    e.worst = std::max(e.worst, r.norm());
    e.rms += r.squaredNorm() / d.ids.size();
    e.mean += r / d.ids.size();
  }
  e.rms = std::sqrt(e.rms);
  return e;
}

// About 0.1 px: OpenCV's saddle refinement (cornerSubPix) on these 8-bit
// images; no bias.
void expect_accurate(const Errors& e, const std::string& what) {
  std::printf("%s: worst %.3f px, rms %.3f px, mean (%.3f, %.3f) px\n", what.c_str(), e.worst, e.rms, e.mean.x(),
              e.mean.y());
  EXPECT_LT(e.worst, 0.2) << what;
  EXPECT_LT(e.rms, 0.1) << what;
  EXPECT_LT(e.mean.norm(), 0.03) << what;
}

TEST(BoardDetect, OurCharucoBoardEqualsOpenCvsCreate) {
  for (const auto& [sx, sy] : {std::pair{5, 4}, std::pair{7, 5}, std::pair{8, 6}, std::pair{3, 3}}) {
    const BoardLayout b = charuco(sx, sy);
    const auto ours = opencv_charuco_board(b);
    const auto cv_board = cv::aruco::CharucoBoard::create(sx, sy, 0.04f, 0.03f, ours->dictionary);
    EXPECT_EQ(ours->ids, cv_board->ids);
    ASSERT_EQ(ours->objPoints.size(), cv_board->objPoints.size());
    for (std::size_t m = 0; m < ours->objPoints.size(); ++m)
      for (int k = 0; k < 4; ++k) EXPECT_LT(cv::norm(ours->objPoints[m][k] - cv_board->objPoints[m][k]), 1e-7);
    ASSERT_EQ(ours->chessboardCorners.size(), cv_board->chessboardCorners.size());
    for (std::size_t k = 0; k < ours->chessboardCorners.size(); ++k)
      EXPECT_EQ(ours->chessboardCorners[k], cv_board->chessboardCorners[k]);
    EXPECT_EQ(ours->nearestMarkerIdx, cv_board->nearestMarkerIdx) << sx << "x" << sy;
    EXPECT_EQ(ours->nearestMarkerCorners, cv_board->nearestMarkerCorners) << sx << "x" << sy;
  }
}

TEST(BoardDetect, CharucoCornersAndIdsAtEveryRotation) {
  const BoardLayout b = charuco(7, 5);
  for (int q = 0; q < 4; ++q) {
    const cv::Matx33d H = board_to_image(b, q);
    const BoardDetection d = detect_board(render(b, H), b);
    EXPECT_TRUE(d.note.empty()) << d.note;
    EXPECT_EQ(d.ids.size(), 24u) << "quarter turns " << q;
    expect_accurate(errors(b, H, d), "charuco 7x5, " + std::to_string(q) + " quarter turn(s), " +
                                         std::to_string(d.markers) + " markers");
  }
}

TEST(BoardDetect, CharucoThroughAKnownCamera) {
  const BoardLayout b = charuco(7, 5);
  const cv::Matx33d H = board_to_image(b, 1, 35);
  CameraModel cam = CameraModel::pinhole(640, 480, 600, 600);
  BoardDetectorOptions opt;
  opt.camera = &cam;
  const BoardDetection d = detect_board(render(b, H), b, opt);
  EXPECT_EQ(d.ids.size(), 24u);
  expect_accurate(errors(b, H, d), "charuco 7x5 through the camera");
}

// A legacy board (even rows: the top-left square white) is found with its
// own layout and refused with the other, whose markers sit elsewhere.
TEST(BoardDetect, LegacyBoardNeedsTheLegacyLayout) {
  const BoardLayout legacy = charuco(5, 4, true), modern = charuco(5, 4, false);
  ASSERT_FALSE(legacy.black_square(0, 0));
  const cv::Matx33d H = board_to_image(legacy, 0);
  const cv::Mat img = render(legacy, H);
  const BoardDetection d = detect_board(img, legacy);
  EXPECT_TRUE(d.usable()) << d.note;
  EXPECT_EQ(d.ids.size(), 12u);
  expect_accurate(errors(legacy, H, d), "legacy charuco 5x4");
  const BoardDetection wrong = detect_board(img, modern);
  std::printf("legacy board with the other layout: %zu corners, note: %s\n", wrong.ids.size(), wrong.note.c_str());
  EXPECT_FALSE(wrong.usable());
  EXPECT_NE(wrong.note.find("legacy"), std::string::npos) << wrong.note;
}

TEST(BoardDetect, CheckerboardIdsAtEveryRotation) {
  const BoardLayout b = checkerboard(7, 6);  // 7 + 6 odd: no symmetry
  ASSERT_EQ(checkerboard_symmetries(b), std::vector<int>{0});
  for (int q = 0; q < 4; ++q) {
    const cv::Matx33d H = board_to_image(b, q);
    const BoardDetection d = detect_board(render(b, H), b);
    ASSERT_TRUE(d.usable()) << "quarter turns " << q << ": " << d.note;
    EXPECT_EQ(d.ids.size(), 30u);
    expect_accurate(errors(b, H, d), "checkerboard 7x6, " + std::to_string(q) + " quarter turn(s)");
  }
}

// Symmetric boards: found, numbered one way, left out with the reason.
TEST(BoardDetect, SymmetricCheckerboardsAreLeftOutWithAReason) {
  EXPECT_EQ(checkerboard_symmetries(checkerboard(8, 6)), (std::vector<int>{0, 2}));
  EXPECT_EQ(checkerboard_symmetries(checkerboard(6, 6)), (std::vector<int>{0, 2}));
  EXPECT_EQ(checkerboard_symmetries(checkerboard(5, 5)), (std::vector<int>{0, 1, 2, 3}));
  for (const BoardLayout& b : {checkerboard(8, 6), checkerboard(5, 5)}) {
    const BoardDetection d = detect_board(render(b, board_to_image(b, 2)), b);
    EXPECT_EQ(static_cast<int>(d.ids.size()), b.inner_corner_count());
    EXPECT_FALSE(d.usable());
    EXPECT_NE(d.note.find("cannot be decided"), std::string::npos) << d.note;
  }
}

TEST(BoardDetect, NothingSeenIsEmpty) {
  const cv::Mat blank(480, 640, CV_8UC1, cv::Scalar(128));
  const std::vector<BoardDetection> all = detect_boards(blank, {charuco(7, 5), checkerboard(7, 6)});
  EXPECT_TRUE(all.empty());
  BoardLayout bad = charuco(7, 5);
  bad.dictionary = "DICT_NONE";
  EXPECT_THROW(opencv_charuco_board(bad), InputError);
}

}  // namespace
}  // namespace lfsim::calib
