// ChArUco boards and checkerboards in simulated captures (scene charuco, rig
// charuco-handheld; a checkerboard scene written here): OpenCV's own
// detectors (cv::aruco::detectMarkers + interpolateCornersCharuco with the
// board from CharucoBoard::create, cv::findChessboardCornersSB) find the
// inner corners where truth.json's board_observations put them; lfsim
// calibrate + verify run on the ChArUco board's markers (DICT_APRILTAG_36h11:
// tag36h11 codes) as on any known tag layout.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <string>
#include <vector>

#include <opencv2/aruco.hpp>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "lfsim/core/json.h"
#include "lfsim/render/image_io.h"
#include "run_lfsim.h"
#include "scratch_dir.h"
#include "shared_folder.h"

namespace lfsim::sim {
namespace {

namespace fs = std::filesystem;
using test::run_lfsim;
using test::ScratchDir;

// Three views of the built-in rig charuco-handheld (its views 2, 15, 23):
// near and overfilling, far and tilted by 40 deg, far and rolled.
std::string charuco_rig_text() {
  std::ifstream in(std::string(LFSIM_TEST_DATA) + "/../../sim/rigs/charuco-handheld.yaml");
  std::vector<std::string> poses;
  for (std::string line; std::getline(in, line);)
    if (line.rfind("    - {position:", 0) == 0) poses.push_back(line);
  EXPECT_EQ(poses.size(), 30u);
  std::string text = "scene: charuco\nrender: {spp: 4, integrator: direct, seed: 3}\npath:\n  type: poses\n  poses:\n";
  for (int i : {2, 15, 23}) text += poses.at(i) + "\n";
  return text;
}

bool simulate_into(const fs::path& dir, const std::string& rig, const std::string& extra_file = "",
                   const std::string& extra_text = "") {
  fs::create_directories(dir);
  std::ofstream(dir / "rig.yaml") << rig;
  if (!extra_file.empty()) std::ofstream(dir / extra_file) << extra_text;
  const auto r = run_lfsim({"simulate", (dir / "rig.yaml").string(), "-o", (dir / "ds").string(), "-q"}, dir);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return r.exit_code == 0;
}

fs::path charuco_dataset() {
  static const fs::path folder = test::shared_folder("charuco_rig", charuco_rig_text(), [](const fs::path& dir) {
    return simulate_into(dir, charuco_rig_text());
  });
  return folder / "ds";
}

cv::Mat grey(const fs::path& png) {
  const render::ImageBuffer img = render::read_image(png, /*raw=*/true);
  cv::Mat g(img.height, img.width, CV_8UC1);
  const bool one = img.channels.size() == 1;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      double v = 0;
      for (int c = 0; c < 3; ++c) v += (c == 1 ? 0.587 : c == 0 ? 0.299 : 0.114) * img.at(one ? 0 : c, x, y);
      g.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(std::lround(255 * v));
    }
  return g;
}

// truth.json's direct board observation of (view, board 0): corner id -> pixel, visible ones.
std::map<int, Vec2> truth_corners(const Json& truth, const std::string& view) {
  std::map<int, Vec2> out;
  for (const Json& o : truth.at("board_observations")) {
    if (o.at("view") != view || o.at("board").get<int>() != 0 || !o.at("facet").is_null()) continue;
    for (std::size_t k = 0; k < o.at("corners_px").size(); ++k)
      if (o.at("visible")[k].get<bool>())
        out[static_cast<int>(k)] = Vec2(o.at("corners_px")[k][0].get<double>(), o.at("corners_px")[k][1].get<double>());
  }
  return out;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? NAN : v[v.size() / 2];
}

TEST(CharucoBoard, OpenCvCornersMatchTruth) {
  const fs::path ds = charuco_dataset();
  const Json dataset = read_json_file(ds / "dataset.json");
  const Json truth = read_json_file(ds / "truth.json");
  // The board and its 17 markers (tag36h11 codes 0..16) in both files.
  ASSERT_EQ(truth.at("boards").size(), 1u);
  EXPECT_EQ(truth.at("boards")[0].at("layout").at("dictionary"), "DICT_APRILTAG_36h11");
  ASSERT_EQ(dataset.at("boards").size(), 1u);
  EXPECT_TRUE(dataset.at("boards")[0].contains("T_world_board"));
  ASSERT_EQ(truth.at("tags").size(), 17u);
  EXPECT_EQ(dataset.at("markers").at("family"), "tag36h11");
  const auto dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_APRILTAG_36h11);
  const auto board = cv::aruco::CharucoBoard::create(7, 5, 0.08f, 0.06f, dict);
  auto params = cv::aruco::DetectorParameters::create();
  params->cornerRefinementMethod = cv::aruco::CORNER_REFINE_SUBPIX;
  std::vector<double> corner_err, opencv_err, marker_err;
  const Json& cam = truth.at("camera");
  const cv::Matx33d K(cam.at("fx").get<double>(), 0, cam.at("cx").get<double>(), 0, cam.at("fy").get<double>(),
                      cam.at("cy").get<double>(), 0, 0, 1);
  std::vector<double> dist;
  Vec2 opencv_offset = Vec2::Zero();  // summed (OpenCV - truth)
  for (const Json& d : cam.at("dist")) dist.push_back(d.get<double>());
  int found = 0, visible = 0;
  for (const Json& v : dataset.at("views")) {
    const std::string name = v.at("name").get<std::string>();
    const cv::Mat g = grey(ds / v.at("image").get<std::string>());
    std::vector<std::vector<cv::Point2f>> corners;
    std::vector<int> ids;
    cv::aruco::detectMarkers(g, dict, corners, ids, params);
    // Marker corners: OpenCV's corner q is the truth tag's corner (5 - q) % 4
    // (tag36h11 tag frames are turned half a turn, scenes/board.h).
    for (std::size_t m = 0; m < ids.size(); ++m)
      for (const Json& o : truth.at("observations")) {
        if (o.at("view") != name || o.at("tag").get<int>() != ids[m] || !o.at("facet").is_null()) continue;
        for (int q = 0; q < 4; ++q) {
          const Json& c = o.at("corners_px")[(5 - q) % 4];
          if (c.is_null()) continue;
          marker_err.push_back((Vec2(corners[m][q].x, corners[m][q].y) - Vec2(c[0].get<double>(), c[1].get<double>())).norm());
        }
      }
    std::vector<cv::Point2f> cc;
    std::vector<int> cids;
    // With the exact intrinsics (truth.json) OpenCV predicts the corners
    // from the markers' pose instead of a homography that ignores distortion.
    if (!ids.empty()) cv::aruco::interpolateCornersCharuco(corners, ids, g, board, cc, cids, K, dist);
    // OpenCV 4.6 refines the interpolated corners with cornerSubPix in a
    // window that reaches the markers' edges; the same corners refined again
    // in a 7 x 7 window (inside the white gap between square and marker).
    std::vector<cv::Point2f> refined = cc;
    if (!refined.empty())
      cv::cornerSubPix(g, refined, cv::Size(3, 3), cv::Size(-1, -1),
                       cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 100, 1e-4));
    const std::map<int, Vec2> want = truth_corners(truth, name);
    visible += static_cast<int>(want.size());
    int in_view = 0;
    for (std::size_t i = 0; i < cids.size(); ++i) {
      const auto it = want.find(cids[i]);
      ASSERT_NE(it, want.end()) << name << ": OpenCV found corner " << cids[i] << ", not visible in truth.json";
      const double e = (Vec2(refined[i].x, refined[i].y) - it->second).norm();
      EXPECT_LT(e, 0.3) << name << " corner " << cids[i];  // measured max 0.25 px
      EXPECT_LT((Vec2(cc[i].x, cc[i].y) - it->second).norm(), 1.0) << name << " corner " << cids[i];
      corner_err.push_back(e);
      opencv_err.push_back((Vec2(cc[i].x, cc[i].y) - it->second).norm());
      opencv_offset += Vec2(cc[i].x, cc[i].y) - it->second;
      ++in_view;
    }
    found += in_view;
    std::printf("[charuco] %s: %zu markers, %d of %zu visible inner corners found\n", name.c_str(), ids.size(), in_view,
                want.size());
  }
  std::printf("[charuco] inner corners: %d of %d visible found; error as interpolateCornersCharuco gives them median "
              "%.4f px, max %.4f px; refined in a 7 x 7 window median %.4f px, max %.4f px; marker corners: median %.4f px\n",
              found, visible, median(opencv_err), opencv_err.empty() ? NAN : *std::max_element(opencv_err.begin(), opencv_err.end()),
              median(corner_err), corner_err.empty() ? NAN : *std::max_element(corner_err.begin(), corner_err.end()),
              median(marker_err));
  opencv_offset /= std::max<std::size_t>(1, opencv_err.size());
  std::printf("[charuco] interpolateCornersCharuco minus truth, mean: (%.4f, %.4f) px\n", opencv_offset.x(), opencv_offset.y());
  // Measured (3 views, 4 spp): 62 of 72 visible corners found; refined
  // median 0.080 px, max 0.25 px. The corners as interpolateCornersCharuco
  // (OpenCV 4.6) returns them lie (+0.43, +0.43) px off on average (median
  // 0.69 px), where cornerSubPix and findChessboardCornersSB on the same
  // images agree with truth.json to < 0.1 px: an offset of OpenCV's
  // interpolation, not of the truth (not investigated further).
  EXPECT_LT(median(corner_err), 0.1);
  EXPECT_GE(found, visible * 8 / 10);
  EXPECT_GE(marker_err.size(), 30u);
  // OpenCV's subpixel marker corners sit at the outer corner of a black
  // border (an L, not a saddle), which cornerSubPix pulls inwards: measured
  // median 0.84 px; a sanity bound only.
  EXPECT_LT(median(marker_err), 1.5);
}

// The board's markers are tag36h11 codes in the dataset's marker map:
// calibrate detects them with the AprilTag library and verify judges it.
TEST(CharucoBoard, CalibrateVerifiesOnMarkers) {
  const fs::path ds = charuco_dataset();
  const ScratchDir dir("charuco_calibrate");
  fs::copy(ds, dir.path() / "ds", fs::copy_options::recursive);
  const fs::path logs = dir.path() / "logs";
  auto r = run_lfsim({"calibrate", (dir.path() / "ds").string(), "-q", "--no-overlays"}, logs);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = run_lfsim({"verify", (dir.path() / "ds").string()}, logs);
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  const Json ver = read_json_file(dir.path() / "ds" / "verification.json");
  std::printf("[charuco] calibrate + verify, 3 views: rotation max %.4f deg, translation max %.3f mm\n",
              ver["poses"]["rotation_deg"]["max"].get<double>(), ver["poses"]["translation_mm"]["max"].get<double>());
}

// A 9 x 6 checkerboard (8 x 5 inner corners; top-left square black, the
// bottom-right one white), seen upright and tilted: OpenCV's
// findChessboardCornersSB finds every corner where truth.json puts it, in
// the reverse of truth's id order (measured: its corner 0 is truth's 39).
TEST(CheckerboardScene, FindChessboardCornersSBMatchesTruth) {
  const ScratchDir dir("checkerboard_scene");
  const std::string scene = R"(<scene version="3.0.0">
  <integrator type="direct"/>
  <sensor type="perspective">
    <float name="fov" value="60"/>
    <sampler type="independent"><integer name="sample_count" value="4"/></sampler>
    <film type="hdrfilm"><integer name="width" value="480"/><integer name="height" value="360"/>
      <rfilter type="box"/></film>
  </sensor>
  <emitter type="constant"><rgb name="radiance" value="1"/></emitter>
  <shape type="checkerboard" id="cb">
    <integer name="squares_x" value="9"/>
    <integer name="squares_y" value="6"/>
    <float name="square" value="0.03"/>
    <transform name="to_world">
      <matrix value="1 0 0 0  0 -1 0 0.18  0 0 -1 0  0 0 0 1"/>
    </transform>
  </shape>
</scene>
)";
  // The board spans [0, 0.27] x [0, 0.18] m in z = 0, its face toward +z.
  const std::string rig = R"(scene: cb.xml
render: {spp: 4, integrator: direct, seed: 2}
camera: {width: 480, height: 360, fx: 420, fy: 420}
path:
  type: poses
  poses:
    - {position: [0.135, -0.10, 0.30], target: [0.135, 0.09, 0], roll_deg: 0}
    - {position: [0.40, 0.09, 0.28], target: [0.135, 0.09, 0], roll_deg: 6}
)";
  ASSERT_TRUE(simulate_into(dir.path(), rig, "cb.xml", scene));
  const fs::path ds = dir.path() / "ds";
  const Json dataset = read_json_file(ds / "dataset.json");
  const Json truth = read_json_file(ds / "truth.json");
  ASSERT_EQ(truth.at("boards").size(), 1u);
  EXPECT_EQ(truth.at("boards")[0].at("layout").at("type"), "checkerboard");
  EXPECT_TRUE(truth.at("tags").empty());
  std::vector<double> err;
  for (const Json& v : dataset.at("views")) {
    const std::string name = v.at("name").get<std::string>();
    const cv::Mat g = grey(ds / v.at("image").get<std::string>());
    std::vector<cv::Point2f> found;
    ASSERT_TRUE(cv::findChessboardCornersSB(g, cv::Size(8, 5), found, cv::CALIB_CB_ACCURACY)) << name;
    const std::map<int, Vec2> want = truth_corners(truth, name);
    ASSERT_EQ(want.size(), 40u) << name;
    ASSERT_EQ(found.size(), 40u);
    // SB's first corner is the one beside the white corner square (the
    // bottom-right one of this board): its corner i is truth's 39 - i.
    for (int k = 0; k < 40; ++k) {
      const double e = (Vec2(found[39 - k].x, found[39 - k].y) - want.at(k)).norm();
      EXPECT_LT(e, 0.25) << name << " corner " << k;  // measured max 0.18 px (median 0.05)
      err.push_back(e);
    }
  }
  std::printf("[checkerboard] findChessboardCornersSB, 2 views: error median %.4f px, max %.4f px\n", median(err),
              *std::max_element(err.begin(), err.end()));
  EXPECT_LT(median(err), 0.1);
}

}  // namespace
}  // namespace lfsim::sim
