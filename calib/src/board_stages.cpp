// Boards in the calibration pipeline (internal/board_stages.h).
#include "lfsim/calib/internal/board_stages.h"

#include <algorithm>
#include <cmath>

#include <opencv2/calib3d.hpp>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>

#include "lfsim/core/error.h"

namespace lfsim::calib {

namespace {

cv::Mat camera_matrix(const CameraModel& c) {
  return (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
}
cv::Mat dist_coeffs(const CameraModel& c) {
  return (cv::Mat_<double>(1, 5) << c.dist[0], c.dist[1], c.dist[2], c.dist[3], c.dist[4]);
}

void board_points(const BoardLayout& layout, const BoardDetection& d, std::vector<cv::Point3f>* obj,
                  std::vector<cv::Point2f>* img) {
  for (std::size_t i = 0; i < d.ids.size(); ++i) {
    const Vec3 X = layout.inner_corner(d.ids[i]);
    obj->emplace_back(static_cast<float>(X.x()), static_cast<float>(X.y()), 0.f);
    img->emplace_back(static_cast<float>(d.corners[i].x()), static_cast<float>(d.corners[i].y()));
  }
}

Rigid3 rigid_of(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  Rigid3 T = Rigid3::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = R.at<double>(r, c);
    T.translation()(r) = tvec.at<double>(r);
  }
  return T;
}

// The usable detection of board b in view v with the most corners, or null.
const BoardDetection* detection_of(const BoardDetections& boards, std::size_t v, int b) {
  const BoardDetection* best = nullptr;
  for (const BoardDetection& d : boards.views[v])
    if (d.board == b && d.usable() && (!best || d.ids.size() > best->ids.size())) best = &d;
  return best;
}

}  // namespace

BoardDetections detect_view_boards(const Dataset& ds, ViewImages& images, const CameraModel* camera, int threads) {
  BoardDetections out;
  out.views.resize(ds.views.size());
  if (ds.boards.empty()) return out;
  std::vector<BoardLayout> layouts;
  for (const formats::BoardInfo& b : ds.boards) layouts.push_back(b.layout);
  BoardDetectorOptions opt;
  opt.camera = camera;
  tbb::task_arena arena(threads > 0 ? threads : tbb::task_arena::automatic);
  arena.execute([&] {
    tbb::parallel_for(std::size_t{0}, ds.views.size(), [&](std::size_t v) {
      const GreyImage g = grey_image(images.get(v), ds.images, ds.views[v].image);
      const cv::Mat grey(g.height, g.width, CV_8UC1, const_cast<std::uint8_t*>(g.encoded.data()));
      out.views[v] = detect_boards(grey, layouts, opt);
    });
  });
  for (const std::vector<BoardDetection>& v : out.views)
    for (const BoardDetection& d : v) ++out.found, out.usable += d.usable();
  return out;
}

IntrinsicsInit board_intrinsics(const Dataset& ds, int width, int height, const BoardDetections& boards) {
  IntrinsicsInit out;
  std::vector<std::vector<cv::Point3f>> obj;
  std::vector<std::vector<cv::Point2f>> img;
  constexpr std::size_t kMaxViews = 20;
  for (std::size_t v = 0; v < boards.views.size() && obj.size() < kMaxViews; ++v)
    for (const BoardDetection& d : boards.views[v])
      if (d.usable() && d.ids.size() >= 6 && obj.size() < kMaxViews) {
        obj.emplace_back(), img.emplace_back();
        board_points(ds.boards[d.board].layout, d, &obj.back(), &img.back());
      }
  if (obj.empty()) {
    out.note = "no board view with 6 or more corners to initialise the intrinsics from";
    return out;
  }
  const cv::Size size(width, height);
  cv::Mat K = cv::initCameraMatrix2D(obj, img, size, 0);
  cv::Mat D = cv::Mat::zeros(1, 5, CV_64F);
  std::vector<cv::Mat> rv, tv;
  const int flags = cv::CALIB_USE_INTRINSIC_GUESS | cv::CALIB_ZERO_TANGENT_DIST | cv::CALIB_FIX_K1 |
                    cv::CALIB_FIX_K2 | cv::CALIB_FIX_K3;
  out.rms_px = cv::calibrateCamera(obj, img, size, K, D, rv, tv, flags);
  out.camera = CameraModel::pinhole(width, height, K.at<double>(0, 0), K.at<double>(1, 1));
  out.camera.cx = K.at<double>(0, 2);
  out.camera.cy = K.at<double>(1, 2);
  out.status = std::isfinite(out.rms_px) && out.camera.fx > 0 ? Status::kOk : Status::kInsufficient;
  char buf[200];
  std::snprintf(buf, sizeof buf,
                "initialised from %zu board view(s) (cv::initCameraMatrix2D, then cv::calibrateCamera without "
                "distortion: rms %.3g px)",
                obj.size(), out.rms_px);
  out.note = buf;
  return out;
}

std::optional<Rigid3> board_pose_in_camera(const CameraModel& camera, const BoardLayout& layout,
                                           const BoardDetection& d, double* rms_px) {
  std::vector<cv::Point3f> obj;
  std::vector<cv::Point2f> img;
  board_points(layout, d, &obj, &img);
  if (obj.size() < 4) return std::nullopt;
  const cv::Mat K = camera_matrix(camera), D = dist_coeffs(camera);
  cv::Mat rvec, tvec;
  try {
    if (!cv::solvePnP(obj, img, K, D, rvec, tvec, false, cv::SOLVEPNP_IPPE)) return std::nullopt;
    cv::solvePnPRefineLM(obj, img, K, D, rvec, tvec);
  } catch (const cv::Exception&) {
    return std::nullopt;
  }
  const Rigid3 T_cam_board = rigid_of(rvec, tvec);
  if (!T_cam_board.matrix().allFinite()) return std::nullopt;
  if (rms_px) {
    double sq = 0;
    for (std::size_t i = 0; i < obj.size(); ++i)
      sq += (camera.project_unchecked(T_cam_board * layout.inner_corner(d.ids[i])) - d.corners[i]).squaredNorm();
    *rms_px = std::sqrt(sq / obj.size());
  }
  return T_cam_board;
}

BoardPoses initial_board_poses(const Dataset& ds, const CameraModel& camera, const BoardDetections& boards,
                               bool tags_fix_frame, std::vector<ViewPose>& poses) {
  const int nb = static_cast<int>(ds.boards.size());
  BoardPoses out;
  out.T_world_board.assign(nb, std::nullopt);
  out.held.assign(nb, false);
  out.notes.assign(nb, "");
  if (nb == 0) return out;
  bool any_view_posed = false;
  for (const ViewPose& p : poses) any_view_posed = any_view_posed || p.status != Status::kInsufficient;
  for (int b = 0; b < nb; ++b) {
    if (!ds.boards[b].T_world_board) continue;
    if (tags_fix_frame) {
      out.notes[b] = "pose given by dataset.json, but an estimated tag layout's gauge tag fixes the world frame: "
                     "the board's pose is estimated";
      continue;
    }
    out.T_world_board[b] = ds.boards[b].T_world_board;
    out.held[b] = true;
    out.notes[b] = "pose given by dataset.json, held";
  }
  const bool any_board_known = std::any_of(out.held.begin(), out.held.end(), [](bool h) { return h; });
  if (!any_view_posed && !any_board_known) {
    for (std::size_t v = 0; v < boards.views.size() && out.gauge < 0; ++v)
      for (const BoardDetection& d : boards.views[v])
        if (d.usable() && (out.gauge < 0 || d.board < out.gauge)) out.gauge = d.board;
    if (out.gauge >= 0) {
      out.T_world_board[out.gauge] = Rigid3::Identity();
      out.notes[out.gauge] = "gauge: its frame is the world frame";
    }
  }
  // Alternate: pose views from placed boards, place boards from posed views.
  for (bool changed = true; changed;) {
    changed = false;
    for (std::size_t v = 0; v < poses.size(); ++v) {
      if (poses[v].status != Status::kInsufficient) continue;
      for (int b = 0; b < nb; ++b) {
        const BoardDetection* d = detection_of(boards, v, b);
        if (!d || !out.T_world_board[b]) continue;
        double rms = 0;
        const std::optional<Rigid3> T_cam_board = board_pose_in_camera(camera, ds.boards[b].layout, *d, &rms);
        if (!T_cam_board) continue;
        poses[v].status = Status::kOk;
        poses[v].T_world_cam = *out.T_world_board[b] * T_cam_board->inverse();
        poses[v].rms_px = rms;
        poses[v].points = static_cast<int>(d->ids.size());
        poses[v].note = "posed from board " + ds.boards[b].name;
        ++out.views_posed;
        changed = true;
        break;
      }
    }
    for (int b = 0; b < nb; ++b) {
      if (out.T_world_board[b]) continue;
      for (std::size_t v = 0; v < poses.size() && !out.T_world_board[b]; ++v) {
        const BoardDetection* d = detection_of(boards, v, b);
        if (!d || poses[v].status == Status::kInsufficient) continue;
        if (const std::optional<Rigid3> T_cam_board = board_pose_in_camera(camera, ds.boards[b].layout, *d)) {
          out.T_world_board[b] = poses[v].T_world_cam * *T_cam_board;
          changed = true;
        }
      }
    }
  }
  for (int b = 0; b < nb; ++b)
    if (!out.T_world_board[b]) out.notes[b] = "never detected in a view with a pose";
  return out;
}

}  // namespace lfsim::calib
