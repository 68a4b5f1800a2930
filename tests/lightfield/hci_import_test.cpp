// HCI 4D light-field benchmark folders as captures
// (lightfield/src/hci_import.cpp). Independent truths: the simulator's
// truth.json against the import of our own HCI export (poses and
// intrinsics to 1e-9, camera numbering from the truth's grid cells); the
// captured image against the slab's novel view at its pose; for a focused
// grid (focus_distance_m > 0, which our export never writes), the
// benchmark's definitions checked by projection: zero disparity at the
// focus distance, disparity between neighbours 1/z = d / (b f) + 1 / D
// (evaluation-toolkit base_scene.py disp2depth), and the Blender rotation
// built here from elementary rotations.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "colmap_hci_helpers.h"
#include "lfsim/core/error.h"
#include "lfsim/core/json.h"
#include "lfsim/formats/slab.h"
#include "lfsim/formats/truth.h"
#include "lfsim/lightfield/capture.h"
#include "lfsim/lightfield/evaluate.h"
#include "run_lfsim.h"
#include "scratch_dir.h"

namespace lfsim::lightfield {
namespace {

namespace fs = std::filesystem;
using test::expect_build_refused;
using test::run_lfsim;
using test::ScratchDir;
using test::write_test_png;
using test::write_text;

// PSNR (dB) of two 8-bit image files (lightfield::psnr, tested against
// hand-derived values in evaluate_test.cpp); +inf when identical.
double psnr(const fs::path& a, const fs::path& b) {
  return lightfield::psnr(lightfield::read_srgb8(a, "srgb"), lightfield::read_srgb8(b, "srgb"));
}

std::string cam_name(int index) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "input_Cam%03d", index);
  return buf;
}

TEST(HciImport, OwnExportGivesTheTruthAndReproducesTheImages) {
  const ScratchDir dir("hci_export");
  // A 3 x 3 parallel grid looking down and to the side with the image rolled
  // (up tilted): all three Euler angles are non-zero.
  const fs::path ds = test::simulate_rig(
      dir.path(),
      "scene: tagroom\nrender: {spp: 1, integrator: direct, seed: 4}\n"
      "camera: {width: 96, height: 72, fx: 90, fy: 90}\n"
      "path: {type: grid, rows: 3, columns: 3, spacing: 0.03, centre: [0.1, 1.45, 1.3], target: [0.5, 0.9, -0.6],"
      " up: [0.3, 1, 0], aim: parallel}\n"
      "exports: [hci]\n");
  const fs::path hci = ds / "export" / "hci";
  const Capture cap = capture_from_folder(hci);
  EXPECT_EQ(cap.input_type, "hci");
  EXPECT_EQ(cap.poses, "hci");
  const std::optional<formats::Truth> truth = formats::read_truth(ds);
  ASSERT_TRUE(truth);
  ASSERT_EQ(cap.views.size(), 9u);
  std::map<std::string, const formats::TruthView*> by_cell;
  for (const formats::TruthView& v : truth->views) {
    ASSERT_TRUE(v.grid);
    by_cell[cam_name((*v.grid)[0] * 3 + (*v.grid)[1])] = &v;
  }
  const CameraModel& tc = truth->camera;
  double pose_err = 0, cam_err = 0;
  for (const PosedView& v : cap.views) {
    ASSERT_TRUE(by_cell.count(v.name)) << v.name;
    pose_err = std::max(pose_err, (v.T_world_cam.matrix() - by_cell[v.name]->T_world_cam.matrix()).cwiseAbs().maxCoeff());
    const CameraModel& c = v.camera;
    EXPECT_EQ(c.width, tc.width);
    EXPECT_EQ(c.height, tc.height);
    cam_err = std::max({cam_err, std::abs(c.fx - tc.fx), std::abs(c.fy - tc.fy), std::abs(c.cx - tc.cx),
                        std::abs(c.cy - tc.cy)});
    for (int k = 0; k < 5; ++k) EXPECT_EQ(c.dist[k], 0.0);
  }
  std::printf("HCI import vs truth: pose %.3g, intrinsics %.3g px\n", pose_err, cam_err);
  EXPECT_LT(pose_err, 1e-9);
  EXPECT_LT(cam_err, 1e-9);
  // The depth range of [meta] encloses every tag corner in front of the centre view.
  ASSERT_TRUE(cap.depth_range);
  const Rigid3 T_centre_world = by_cell.at(cam_name(4))->T_world_cam.inverse();
  int corners = 0;
  for (const formats::TruthTag& t : truth->tags) {
    if (!t.corners_world) continue;
    for (const Vec3& X : *t.corners_world) {
      const double z = (T_centre_world * X).z();
      if (z <= 0) continue;
      EXPECT_GE(z, (*cap.depth_range)[0]);
      EXPECT_LE(z, (*cap.depth_range)[1]);
      ++corners;
    }
  }
  EXPECT_GT(corners, 0);

  // The slab's novel view at a captured pose reproduces that image:
  // bit-exact by the nearest ray, >= 50 dB by quadrilinear interpolation.
  const fs::path slab = dir.path() / "h.slab";
  test::LfsimRun r = run_lfsim({"lightfield", "build", hci.string(), "-o", slab.string(), "-q"}, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (int index : {4, 1}) {
    // The pose and camera of the truth, not of the import.
    const PosedView& v = cap.views[index];
    const fs::path cam_file = dir.path() / (v.name + ".json");
    formats::write_novel_cameras(cam_file, {false, {{"", tc, by_cell.at(v.name)->T_world_cam}}});
    for (const std::string method : {"nearest", "quadrilinear"}) {
      const fs::path out = dir.path() / (v.name + "_" + method + ".png");
      r = run_lfsim({"lightfield", "render", slab.string(), "-o", out.string(), "--camera", cam_file.string(),
                     "--method", method, "-q"},
                    dir.path());
      ASSERT_EQ(r.exit_code, 0) << r.err;
      const double db = psnr(out, v.image);
      std::printf("%s at its captured pose, %s: %.2f dB\n", v.name.c_str(), method.c_str(), db);
      if (method == "nearest")
        EXPECT_EQ(db, INFINITY) << v.name;
      else
        EXPECT_GE(db, 50.0) << v.name;
    }
  }

  // Views absent from the folder are left out with a note; the rest builds.
  fs::remove(hci / "input_Cam001.png");
  fs::remove(hci / "input_Cam005.png");
  const Capture holes = capture_from_folder(hci);
  ASSERT_EQ(holes.views.size(), 7u);
  for (const PosedView& v : holes.views) {
    EXPECT_NE(v.name, cam_name(1));
    EXPECT_LT((v.T_world_cam.matrix() - by_cell.at(v.name)->T_world_cam.matrix()).cwiseAbs().maxCoeff(), 1e-9);
  }
  bool noted = false;
  for (const std::string& n : holes.notes)
    noted |= n.find("2 of the 9") != std::string::npos && n.find("input_Cam005.png") != std::string::npos;
  EXPECT_TRUE(noted);
  r = run_lfsim({"lightfield", "build", hci.string(), "-o", (dir.path() / "holes.slab").string(), "-q"}, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(formats::MappedSlab::open(dir.path() / "holes.slab")->header().views.size(), 7u);
}

// ---- a focused grid (the benchmark's own scenes) ------------------------------------

constexpr int kW = 8, kH = 6;

// A 3 x 3 grid, f_px = 50 / 36 * 8, baseline 50 mm.
std::string hci_config(const std::string& focus_m = "2", const std::string& meta = "disp_min = -0.2\ndisp_max = 2\n") {
  return "[intrinsics]\nfocal_length_mm = 50\nimage_resolution_x_px = 8\nimage_resolution_y_px = 6\n"
         "sensor_size_mm = 36\nfstop = 100\n\n"
         "[extrinsics]\nnum_cams_x = 3\nnum_cams_y = 3\nbaseline_mm = 50\nfocus_distance_m = " + focus_m + "\n"
         "center_cam_x_m = 0.5\ncenter_cam_y_m = -1\ncenter_cam_z_m = 2\n"
         "center_cam_rx_rad = 0.3\ncenter_cam_ry_rad = -0.2\ncenter_cam_rz_rad = 0.1\n\n"
         "[meta]\n" + meta + "depth_map_scale = 1\n";
}

void write_scene(const fs::path& folder, const std::string& config, int views = 9) {
  fs::create_directories(folder);
  write_text(folder / "parameters.cfg", config);
  for (int i = 0; i < views; ++i) write_test_png(folder / (cam_name(i) + ".png"), kW, kH, i);
}

Mat3 rot(int axis, double a) {
  const double c = std::cos(a), s = std::sin(a);
  Mat3 R = Mat3::Identity();
  const int i = (axis + 1) % 3, j = (axis + 2) % 3;
  R(i, i) = c, R(i, j) = -s, R(j, i) = s, R(j, j) = c;
  return R;
}

TEST(HciImport, FocusedGridFollowsTheBenchmarkDefinitions) {
  const ScratchDir dir("hci_focused");
  const fs::path scene = dir.path() / "scene";
  write_scene(scene, hci_config());
  const Capture cap = capture_from_folder(scene);
  ASSERT_EQ(cap.views.size(), 9u);
  const double f = 50.0 / 36.0 * 8, b = 0.05, D = 2;
  // Blender's XYZ Euler rotation of the grid; its cameras look along -z, up +y.
  const Mat3 R_blender = rot(2, 0.1) * rot(1, -0.2) * rot(0, 0.3);
  const Vec3 centre(0.5, -1, 2);
  for (const PosedView& v : cap.views) {
    EXPECT_LT((v.T_world_cam.linear().col(2) + R_blender.col(2)).norm(), 1e-12) << v.name;
    EXPECT_LT((v.T_world_cam.linear().col(1) + R_blender.col(1)).norm(), 1e-12) << v.name;
    EXPECT_DOUBLE_EQ(v.camera.fx, f);
    EXPECT_DOUBLE_EQ(v.camera.fy, f);
  }
  // Camera numbering: row-major, row 0 at the top, column 0 at the left as
  // the camera sees it (Blender: x right, y up).
  const Vec3 x_right = R_blender.col(0), y_up = R_blender.col(1);
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) {
      const Vec3 c = cap.views[i * 3 + j].T_world_cam.translation();
      EXPECT_EQ(cap.views[i * 3 + j].name, cam_name(i * 3 + j));
      EXPECT_NEAR((c - centre).dot(x_right), (j - 1) * b, 1e-12);
      EXPECT_NEAR((c - centre).dot(y_up), (1 - i) * b, 1e-12);
    }
  // Disparity between neighbours d (left minus right, top minus bottom):
  // zero at the focus distance, 1/z = d / (b f) + 1/D elsewhere; the depth
  // range holds the disparities disp_max (near) and disp_min (far).
  ASSERT_TRUE(cap.depth_range);
  const Rigid3 T_world_centre = cap.views[4].T_world_cam;
  const auto disparities = [&](double z, const Vec2& xy) {
    const Vec3 X = T_world_centre * Vec3(xy.x() * z, xy.y() * z, z);
    const auto px = [&](int k) { return *cap.views[k].camera.project(cap.views[k].T_world_cam.inverse() * X); };
    return std::array<double, 2>{px(3).x() - px(4).x(), px(1).y() - px(4).y()};
  };
  for (const Vec2& xy : {Vec2(0, 0), Vec2(0.2, -0.1), Vec2(-0.3, 0.25)}) {
    for (double z : {D, 0.7, 5.0, (*cap.depth_range)[0], (*cap.depth_range)[1]}) {
      const double expected = b * f * (1 / z - 1 / D);
      const std::array<double, 2> d = disparities(z, xy);
      EXPECT_NEAR(d[0], expected, 1e-9) << "z = " << z;
      EXPECT_NEAR(d[1], expected, 1e-9) << "z = " << z;
    }
    EXPECT_NEAR(disparities((*cap.depth_range)[0], xy)[0], 2.0, 1e-9);
    EXPECT_NEAR(disparities((*cap.depth_range)[1], xy)[0], -0.2, 1e-9);
  }
  // A disp_min beyond infinity (1/z < 0): the far depth is capped, with a note.
  write_scene(scene, hci_config("2", "disp_min = -1\ndisp_max = 2\n"));
  const Capture capped = capture_from_folder(scene);
  ASSERT_TRUE(capped.depth_range);
  EXPECT_DOUBLE_EQ((*capped.depth_range)[0], (*cap.depth_range)[0]);
  EXPECT_DOUBLE_EQ((*capped.depth_range)[1], 1000 * (*cap.depth_range)[0]);
  ASSERT_FALSE(capped.notes.empty());
  EXPECT_NE(capped.notes.back().find("disp_min reaches infinity"), std::string::npos);
  // Focused at infinity (focus_distance_m = 0): no sensor shift, the
  // principal point is the image centre in every view.
  write_scene(scene, hci_config("0"));
  for (const PosedView& v : capture_from_folder(scene).views) {
    EXPECT_EQ(v.camera.cx, kW / 2.0 - 0.5);
    EXPECT_EQ(v.camera.cy, kH / 2.0 - 0.5);
  }
  // Without [meta] disparities the depth range is unknown.
  write_scene(scene, hci_config("2", ""));
  EXPECT_FALSE(capture_from_folder(scene).depth_range);
}

// ---- malformed scenes -------------------------------------------------------------

struct Malformed {
  std::string label;
  std::string find, replace;  // in the valid parameters.cfg
  std::string line;           // ":N" when stderr must name the line
  std::string what;
  int views = 9;
};

TEST(HciImport, MalformedScenesAreRefused) {
  const ScratchDir dir("hci_malformed");
  const std::vector<Malformed> cases = {
      {"missing key", "focal_length_mm = 50\n", "", "", "[intrinsics] focal_length_mm: missing"},
      {"missing section", "[extrinsics]\n", "[other]\n", "", "the file has no [extrinsics] section"},
      {"non-numeric value", "baseline_mm = 50", "baseline_mm = fifty", ":11", "'fifty' is not a number"},
      {"zero baseline", "baseline_mm = 50", "baseline_mm = 0", ":11", "expected a positive baseline"},
      {"no cameras across", "num_cams_x = 3", "num_cams_x = 0", ":9", "expected a whole number from 1"},
      {"fractional camera count", "num_cams_y = 3", "num_cams_y = 2.5", ":10", "'2.5' is not a whole number"},
      {"negative focus distance", "focus_distance_m = 2", "focus_distance_m = -2", ":12", "focus distance >= 0"},
      {"zero sensor size", "sensor_size_mm = 36", "sensor_size_mm = 0", ":5", "positive sensor size"},
      {"negative resolution", "image_resolution_y_px = 6", "image_resolution_y_px = -6", ":4",
       "expected a whole number from 1"},
      {"key twice", "fstop = 100\n", "fstop = 100\nfocal_length_mm = 35\n", ":7", "focal_length_mm is given twice"},
      {"not a key", "fstop = 100\n", "fstop = 100\njust words\n", ":7", "expected [section] or key = value"},
      {"key before any section", "[intrinsics]\n", "scale = 2\n[intrinsics]\n", ":1", "outside any [section]"},
      {"unterminated section", "[meta]\n", "[meta\n", ":20", "expected a section header"},
      {"disparities reversed", "disp_min = -0.2\ndisp_max = 2", "disp_min = 2\ndisp_max = -1", ":22",
       "expected disp_min < disp_max"},
      {"half a disparity range", "disp_max = 2\n", "", "", "[meta] disp_max: missing"},
      {"nearest point beyond infinity", "disp_min = -0.2\ndisp_max = 2", "disp_min = -1\ndisp_max = -0.5", ":22",
       "beyond infinity"},
      {"no images at all", "", "", "", "no views: none of input_Cam000.png to input_Cam008.png", 0},
      {"a view beyond the grid", "", "", "", "input_Cam009.png lies beyond the 3 x 3 grid", 10},
  };
  int k = 0;
  for (const Malformed& c : cases) {
    SCOPED_TRACE(c.label);
    std::string cfg = hci_config();
    if (!c.find.empty()) {
      const std::size_t at = cfg.find(c.find);
      ASSERT_NE(at, std::string::npos) << c.find;
      cfg.replace(at, c.find.size(), c.replace);
    }
    const fs::path scene = dir.path() / ("s" + std::to_string(k));
    write_scene(scene, cfg, c.views);
    const std::string names = c.views == 9 ? (scene / "parameters.cfg").string() + c.line : scene.string();
    expect_build_refused(scene, dir.path() / ("out" + std::to_string(k)), names, c.what);
    ++k;
  }
  EXPECT_GE(k, 12);
  // --images is for COLMAP models; a folder that is no capture at all.
  const fs::path scene = dir.path() / "valid";
  write_scene(scene, hci_config());
  expect_build_refused(scene, dir.path() / "out_images", "--images", "only for COLMAP models",
                       {"--images", scene.string()});
  const fs::path empty = dir.path() / "empty";
  fs::create_directories(empty);
  expect_build_refused(empty, dir.path() / "out_empty", empty.string(), "no parameters.cfg (HCI scene)");
}

}  // namespace
}  // namespace lfsim::lightfield
