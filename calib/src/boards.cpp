// Board detection with OpenCV's detectors (calib/include/lfsim/calib/boards.h).
#include "lfsim/calib/boards.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>

#include <opencv2/aruco.hpp>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "lfsim/calib/internal/opencv_board.h"
#include "lfsim/core/error.h"
#include "lfsim/core/opencv_dictionary.h"

namespace lfsim::calib {

namespace {

#if CV_VERSION_MAJOR == 4 && ((CV_VERSION_MINOR == 5 && CV_VERSION_REVISION >= 4) || (CV_VERSION_MINOR > 5 && CV_VERSION_MINOR <= 12))
constexpr float kInterpolateShiftPx = 0.5f;
#else
constexpr float kInterpolateShiftPx = 0.0f;
#endif

cv::Point3f to_cv(const Vec3& p) {
  return cv::Point3f(static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z()));
}

// CharucoBoard::_getNearestMarkerCorners of OpenCV 4.6, on the public fields
// (float arithmetic as there): per corner the markers whose centres are
// nearest (ties within 1 % of a square), and each one's nearest corner.
void nearest_marker_corners(cv::aruco::CharucoBoard& b, float square) {
  const std::size_t n_corners = b.chessboardCorners.size(), n_markers = b.ids.size();
  b.nearestMarkerIdx.assign(n_corners, {});
  b.nearestMarkerCorners.assign(n_corners, {});
  for (std::size_t i = 0; i < n_corners; ++i) {
    double min_dist = -1;
    const cv::Point3f corner = b.chessboardCorners[i];
    for (std::size_t j = 0; j < n_markers; ++j) {
      cv::Point3f centre(0, 0, 0);
      for (int k = 0; k < 4; ++k) centre += b.objPoints[j][k];
      centre /= 4.;
      const cv::Point3f d = corner - centre;
      const double sq = d.x * d.x + d.y * d.y;
      if (j == 0 || std::fabs(sq - min_dist) < cv::pow(0.01 * square, 2)) {
        b.nearestMarkerIdx[i].push_back(static_cast<int>(j));
        min_dist = sq;
      } else if (sq < min_dist) {
        b.nearestMarkerIdx[i].clear();
        b.nearestMarkerIdx[i].push_back(static_cast<int>(j));
        min_dist = sq;
      }
    }
    b.nearestMarkerCorners[i].resize(b.nearestMarkerIdx[i].size());
    for (std::size_t j = 0; j < b.nearestMarkerIdx[i].size(); ++j) {
      double min_corner = -1;
      for (int k = 0; k < 4; ++k) {
        const cv::Point3f d = corner - b.objPoints[b.nearestMarkerIdx[i][j]][k];
        const double sq = d.x * d.x + d.y * d.y;
        if (k == 0 || sq < min_corner) {
          min_corner = sq;
          b.nearestMarkerCorners[i][j] = k;
        }
      }
    }
  }
}

cv::Mat camera_matrix(const CameraModel& c) {
  return (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
}
cv::Mat dist_coeffs(const CameraModel& c) {
  return (cv::Mat_<double>(1, 5) << c.dist[0], c.dist[1], c.dist[2], c.dist[3], c.dist[4]);
}

// Points in the image plane where one homography holds: undistorted pixels
// through a known camera (re-projected with its fx, fy, cx, cy), else as detected.
std::vector<cv::Point2f> planar_image_points(const std::vector<cv::Point2f>& px, const CameraModel* camera) {
  if (!camera || !camera->has_distortion()) return px;
  std::vector<cv::Point2f> out;
  cv::undistortPoints(px, out, camera_matrix(*camera), dist_coeffs(*camera), cv::noArray(), camera_matrix(*camera));
  return out;
}

// The detected markers against the layout: one homography from the board
// plane to the (undistorted, with a known camera) image, fitted by RANSAC
// with a quarter of the mean marker side as the threshold, must carry at
// least 70 % of their corners, and leave no marker a whole side or more
// off. A board detected with the wrong layout (another size, the legacy
// flag the other way) fails this; lens distortion with the camera unknown
// leaves most corners in and none that far (measured on charuco-handheld,
// k1 = -0.28: 88-97 %).
std::string check_markers(const BoardLayout& layout, const std::vector<std::vector<cv::Point2f>>& corners,
                          const std::vector<int>& ids, const CameraModel* camera) {
  if (ids.size() < 3) return "";  // too few to disagree; the corners' count decides
  std::vector<cv::Point2f> board_pts, image_pts;
  double side = 0;
  for (std::size_t m = 0; m < ids.size(); ++m) {
    const std::array<Vec3, 4> X = layout.marker_corners(ids[m]);
    for (int k = 0; k < 4; ++k) {
      board_pts.emplace_back(static_cast<float>(X[k].x()), static_cast<float>(X[k].y()));
      image_pts.push_back(corners[m][k]);
      side += cv::norm(corners[m][k] - corners[m][(k + 1) % 4]) / (4.0 * ids.size());
    }
  }
  image_pts = planar_image_points(image_pts, camera);
  std::vector<unsigned char> inlier;
  const cv::Mat H = cv::findHomography(board_pts, image_pts, cv::RANSAC, 0.25 * side, inlier, 2000, 0.999);
  const double fraction =
      H.empty() ? 0.0 : static_cast<double>(std::count(inlier.begin(), inlier.end(), 1)) / inlier.size();
  // A marker in another square is a whole side or more off (the legacy flag
  // the other way shifts most markers by one square, which one homography
  // absorbs, and moves the others across the board).
  double worst_marker = 0;
  if (!H.empty()) {
    std::vector<cv::Point2f> predicted;
    cv::perspectiveTransform(board_pts, predicted, H);
    for (std::size_t m = 0; m < ids.size(); ++m) {
      double e = 0;
      for (int k = 0; k < 4; ++k) e += cv::norm(predicted[4 * m + k] - image_pts[4 * m + k]) / 4;
      worst_marker = std::max(worst_marker, e / side);
    }
  }
  if (fraction >= 0.7 && worst_marker < 1.0) return "";
  char buf[360];
  std::snprintf(buf, sizeof buf,
                "the %zu markers found do not lie where the layout puts them (one homography carries %.0f %% of "
                "their corners to within a quarter of a marker side, 70 %% needed; the worst marker is %.1f sides "
                "off it, under 1 needed): another board, or the legacy flag the other way",
                ids.size(), 100 * fraction, worst_marker);
  return buf;
}

// interpolateCornersCharuco's cornerSubPix stops at the detector
// parameters' default accuracy, 0.1 px (measured: corners up to 0.25 px
// off on synthetic boards, 0.1 px with a homography start): cornerSubPix
// again from its corners to 0.001 px, with OpenCV's window (the distance to
// the nearest marker corner less 2 px, 1 to 10 px).
void refine_charuco_corners(const cv::Mat& grey, const std::vector<std::vector<cv::Point2f>>& markers,
                            std::vector<cv::Point2f>& corners) {
  for (cv::Point2f& p : corners) {
    double nearest = 1e9;
    for (const std::vector<cv::Point2f>& m : markers)
      for (const cv::Point2f& q : m) nearest = std::min(nearest, cv::norm(q - p));
    const int half = std::clamp(static_cast<int>(nearest - 2), 1, 10);
    std::vector<cv::Point2f> one = {p};
    cv::cornerSubPix(grey, one, cv::Size(half, half), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::MAX_ITER | cv::TermCriteria::EPS, 50, 0.001));
    if (cv::norm(one[0] - p) < 0.5 * half) p = one[0];
  }
}

BoardDetection detect_charuco(const cv::Mat& grey, const BoardLayout& layout, const BoardDetectorOptions& opt) {
  BoardDetection out;
  const cv::Ptr<cv::aruco::CharucoBoard> board = opencv_charuco_board(layout);
  cv::Ptr<cv::aruco::DetectorParameters> params = cv::aruco::DetectorParameters::create();
  params->cornerRefinementMethod = cv::aruco::CORNER_REFINE_SUBPIX;
  std::vector<std::vector<cv::Point2f>> corners, rejected;
  std::vector<int> ids;
  cv::aruco::detectMarkers(grey, board->dictionary, corners, ids, params, rejected);
  // Ids beyond the board's markers belong to something else.
  std::vector<std::vector<cv::Point2f>> kept;
  std::vector<int> kept_ids;
  for (std::size_t m = 0; m < ids.size(); ++m)
    if (ids[m] >= 0 && ids[m] < layout.marker_count()) kept.push_back(corners[m]), kept_ids.push_back(ids[m]);
  cv::Mat K, D;
  if (opt.camera) K = camera_matrix(*opt.camera), D = dist_coeffs(*opt.camera);
  if (opt.refine_markers && !kept_ids.empty())
    cv::aruco::refineDetectedMarkers(grey, board, kept, kept_ids, rejected, K, D, 10.f, 3.f, true, cv::noArray(),
                                     params);
  out.markers = static_cast<int>(kept_ids.size());
  if (kept_ids.empty()) return out;
  out.note = check_markers(layout, kept, kept_ids, opt.camera);
  if (!out.note.empty()) return out;
  std::vector<cv::Point2f> cc;
  std::vector<int> cids;
  cv::aruco::interpolateCornersCharuco(kept, kept_ids, grey, board, cc, cids, K, D, 2);
  // OpenCV 4.5.4 to 4.12 return these corners 0.5 px right of and below the
  // saddle cornerSubPix found (opencv_contrib#3024 shifted the start by
  // -0.5 px and the result back by +0.5 px; opencv#28380 removed it): the
  // shift is undone here, so that the corners are in OpenCV's own pixel
  // convention (measured on synthetic boards: +0.50 px in x and y without this).
  for (cv::Point2f& p : cc) p -= cv::Point2f(kInterpolateShiftPx, kInterpolateShiftPx);
  refine_charuco_corners(grey, kept, cc);
  std::vector<int> order(cids.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) { return cids[a] < cids[b]; });
  for (int i : order) {
    out.ids.push_back(cids[i]);
    out.corners.emplace_back(cc[i].x, cc[i].y);
  }
  return out;
}

// A grid symmetry: board corner (R, C) -> detected corner (r, c), for the
// detector's W x H grid (W = squares_x - 1 = H for a square board when
// transposed). quarter: rotation in quarter turns, mirror: then x flipped.
struct GridMap {
  int quarter = 0;
  bool mirror = false;
};

int detected_index(const GridMap& g, int R, int C, int W, int H) {
  // Board grid W x H (C < W, R < H); the detected grid has the same size
  // except for odd quarter turns of a square grid.
  if (g.mirror) C = W - 1 - C;
  int r = R, c = C;
  switch (g.quarter) {
    case 1: r = C, c = H - 1 - R; break;  // W == H
    case 2: r = H - 1 - R, c = W - 1 - C; break;
    case 3: r = W - 1 - C, c = R; break;  // W == H
    default: break;
  }
  return r * W + c;
}

// Mean of the image over a small cross around a board-plane point (bilinear; NaN outside).
double sample(const cv::Mat& grey, const cv::Mat& H, double x, double y, double step) {
  double sum = 0;
  int n = 0;
  const double offs[5][2] = {{0, 0}, {step, 0}, {-step, 0}, {0, step}, {0, -step}};
  std::vector<cv::Point2f> src, dst;
  for (const auto& o : offs) src.emplace_back(static_cast<float>(x + o[0]), static_cast<float>(y + o[1]));
  cv::perspectiveTransform(src, dst, H);
  for (const cv::Point2f& p : dst) {
    if (!(p.x >= 0 && p.y >= 0 && p.x <= grey.cols - 2 && p.y <= grey.rows - 2)) continue;
    cv::Mat patch;
    cv::getRectSubPix(grey, cv::Size(1, 1), p, patch, CV_32F);
    sum += patch.at<float>(0, 0);
    ++n;
  }
  return n ? sum / n : std::nan("");
}

// How well the squares' colours in the image match the layout's under one
// numbering of the detected corners: mean white minus mean black (grey levels).
double colour_score(const cv::Mat& grey, const BoardLayout& layout, const std::vector<cv::Point2f>& by_id) {
  std::vector<cv::Point2f> board_pts;
  for (int k = 0; k < layout.inner_corner_count(); ++k) {
    const Vec3 X = layout.inner_corner(k);
    board_pts.emplace_back(static_cast<float>(X.x()), static_cast<float>(X.y()));
  }
  const cv::Mat H = cv::findHomography(board_pts, by_id, 0);
  if (H.empty()) return std::nan("");
  double white = 0, black = 0;
  int nw = 0, nb = 0;
  for (int i = 0; i < layout.squares_y; ++i)
    for (int j = 0; j < layout.squares_x; ++j) {
      const double v = sample(grey, H, (j + 0.5) * layout.square, (i + 0.5) * layout.square, 0.2 * layout.square);
      if (!std::isfinite(v)) continue;
      if (layout.black_square(i, j))
        black += v, ++nb;
      else
        white += v, ++nw;
    }
  return nw && nb ? white / nw - black / nb : std::nan("");
}

// Signed area of the numbered grid in the image: positive when the board's
// x and y axes appear as the image's (a direct view of the printed face).
double orientation(const std::vector<cv::Point2f>& by_id, int W, int H) {
  double s = 0;
  for (int R = 0; R + 1 < H; ++R)
    for (int C = 0; C + 1 < W; ++C) {
      const cv::Point2f p = by_id[R * W + C], dx = by_id[R * W + C + 1] - p, dy = by_id[(R + 1) * W + C] - p;
      s += dx.x * dy.y - dx.y * dy.x;
    }
  return s;
}

// cv::cornerSubPix on the corners findChessboardCornersSB found (its
// corners were measured 0.1-0.16 px off on synthetic boards, the saddle
// refinement's within 0.02 px): a window a quarter of the distance to the
// nearest neighbour in the grid, 2 to 10 px.
void refine_saddles(const cv::Mat& grey, int W, int H, std::vector<cv::Point2f>& pts) {
  for (int r = 0; r < H; ++r)
    for (int c = 0; c < W; ++c) {
      double nearest = 1e9;
      const cv::Point2f p = pts[r * W + c];
      const int nb[4][2] = {{r, c - 1}, {r, c + 1}, {r - 1, c}, {r + 1, c}};
      for (const auto& n : nb)
        if (n[0] >= 0 && n[0] < H && n[1] >= 0 && n[1] < W) nearest = std::min(nearest, cv::norm(pts[n[0] * W + n[1]] - p));
      const int half = std::clamp(static_cast<int>(0.25 * nearest), 2, 10);
      std::vector<cv::Point2f> one = {p};
      cv::cornerSubPix(grey, one, cv::Size(half, half), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::MAX_ITER | cv::TermCriteria::EPS, 40, 0.001));
      if (cv::norm(one[0] - p) < 0.5 * half) pts[r * W + c] = one[0];
    }
}

BoardDetection detect_checkerboard(const cv::Mat& grey, const BoardLayout& layout) {
  BoardDetection out;
  const int W = layout.squares_x - 1, H = layout.squares_y - 1;
  std::vector<cv::Point2f> found;
  const int flags = cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_ACCURACY;
  if (!cv::findChessboardCornersSB(grey, cv::Size(W, H), found, flags) ||
      static_cast<int>(found.size()) != W * H)
    return out;
  refine_saddles(grey, W, H, found);
  // The numberings of the found grid that view the printed face directly,
  // scored by the colours of the squares.
  struct Candidate {
    GridMap map;
    std::vector<cv::Point2f> by_id;
    double score;
  };
  std::vector<Candidate> cands;
  for (int q = 0; q < 4; ++q)
    for (bool mirror : {false, true}) {
      if (q % 2 == 1 && W != H) continue;
      Candidate c{{q, mirror}, std::vector<cv::Point2f>(W * H), 0};
      for (int R = 0; R < H; ++R)
        for (int C = 0; C < W; ++C) c.by_id[R * W + C] = found[detected_index(c.map, R, C, W, H)];
      if (orientation(c.by_id, W, H) <= 0) continue;
      c.score = colour_score(grey, layout, c.by_id);
      cands.push_back(std::move(c));
    }
  if (cands.empty()) {
    out.note = "the corners found form a degenerate grid";
    return out;
  }
  std::sort(cands.begin(), cands.end(), [](const Candidate& a, const Candidate& b) { return a.score > b.score; });
  const Candidate& best = cands[0];
  out.ids.resize(W * H);
  std::iota(out.ids.begin(), out.ids.end(), 0);
  for (const cv::Point2f& p : best.by_id) out.corners.emplace_back(p.x, p.y);
  char buf[300];
  const std::vector<int> sym = checkerboard_symmetries(layout);
  if (sym.size() > 1) {
    std::snprintf(buf, sizeof buf,
                  "a checkerboard of %d x %d squares looks the same turned by %s: which corner is which cannot be "
                  "decided from the image (print one with an odd and an even number of squares)",
                  layout.squares_x, layout.squares_y, sym.size() == 2 ? "a half turn" : "a quarter turn");
    out.note = buf;
  } else if (!(best.score > 20 && (cands.size() < 2 || best.score - cands[1].score > 0.5 * best.score))) {
    std::snprintf(buf, sizeof buf,
                  "the squares' colours do not decide the board's rotation (contrast %.1f against %.1f grey levels)",
                  best.score, cands.size() > 1 ? cands[1].score : 0.0);
    out.note = buf;
  }
  return out;
}

}  // namespace

cv::Ptr<cv::aruco::CharucoBoard> opencv_charuco_board(const BoardLayout& layout) {
  layout.Check();
  if (!layout.is_charuco()) throw InputError("board: an OpenCV ChArUco board needs a charuco layout, got " + layout.type);
  const int dict = opencv_dictionary_id(layout.dictionary);
  const float square = static_cast<float>(layout.square);
  cv::Ptr<cv::aruco::CharucoBoard> b = cv::aruco::CharucoBoard::create(
      layout.squares_x, layout.squares_y, square, static_cast<float>(layout.marker),
      cv::aruco::getPredefinedDictionary(cv::aruco::PREDEFINED_DICTIONARY_NAME(dict)));
  b->objPoints.clear();
  b->ids.clear();
  for (int m = 0; m < layout.marker_count(); ++m) {
    std::vector<cv::Point3f> c;
    for (const Vec3& p : layout.marker_corners(m)) c.push_back(to_cv(p));
    b->objPoints.push_back(c);
    b->ids.push_back(m);
  }
  b->chessboardCorners.clear();
  // As CharucoBoard::create computes them, in float: ((c + 1) s, (r + 1) s).
  for (int k = 0; k < layout.inner_corner_count(); ++k)
    b->chessboardCorners.emplace_back(static_cast<float>(k % (layout.squares_x - 1) + 1) * square,
                                      static_cast<float>(k / (layout.squares_x - 1) + 1) * square, 0.f);
  nearest_marker_corners(*b, square);
  return b;
}

std::vector<int> checkerboard_symmetries(const BoardLayout& layout) {
  std::vector<int> out = {0};
  const bool square = layout.squares_x == layout.squares_y;
  if (square && layout.squares_x % 2 == 1) out.push_back(1);
  if ((layout.squares_x + layout.squares_y) % 2 == 0) out.push_back(2);
  if (square && layout.squares_x % 2 == 1) out.push_back(3);
  return out;
}

BoardDetection detect_board(const cv::Mat& grey8, const BoardLayout& layout, const BoardDetectorOptions& options) {
  LFSIM_CHECK(grey8.type() == CV_8UC1);
  BoardDetection out = layout.is_charuco() ? detect_charuco(grey8, layout, options) : detect_checkerboard(grey8, layout);
  if (out.note.empty() && !out.ids.empty() && static_cast<int>(out.ids.size()) < options.min_corners)
    out.note = std::to_string(out.ids.size()) + " inner corner(s) found, fewer than the " +
               std::to_string(options.min_corners) + " a pose needs";
  out.rejected.assign(out.ids.size(), false);
  return out;
}

std::vector<BoardDetection> detect_boards(const cv::Mat& grey8, const std::vector<BoardLayout>& layouts,
                                          const BoardDetectorOptions& options) {
  std::vector<BoardDetection> out;
  for (std::size_t b = 0; b < layouts.size(); ++b) {
    BoardDetection d = detect_board(grey8, layouts[b], options);
    if (d.ids.empty() && d.note.empty()) continue;
    d.board = static_cast<int>(b);
    out.push_back(std::move(d));
  }
  return out;
}

}  // namespace lfsim::calib
