// COLMAP text models as captures (lightfield/src/colmap_import.cpp).
// Independent truths: the simulator's truth.json against the import of our
// own COLMAP export (the same rays, to 1e-9 px, through a distorted
// FULL_OPENCV camera); COLMAP's projection formulas (sensor/models.h, pixel
// centres at +0.5) written out here against the imported lfsim camera; poses
// built here from axis-angle against the quaternions written to images.txt.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "colmap_hci_helpers.h"
#include "lfsim/core/error.h"
#include "lfsim/formats/slab.h"
#include "lfsim/formats/truth.h"
#include "lfsim/lightfield/capture.h"
#include "run_lfsim.h"
#include "scratch_dir.h"

namespace lfsim::lightfield {
namespace {

namespace fs = std::filesystem;
using test::expect_build_refused;
using test::ScratchDir;
using test::write_test_png;
using test::write_text;

std::string num(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

// The unprojected ray of `pixel` through the imported camera and pose,
// sampled at several depths and projected by the truth: how far (px) the
// two rays disagree.
double ray_error_px(const PosedView& imported, const CameraModel& truth_cam, const Rigid3& truth_T_world_cam,
                    const Vec2& pixel) {
  const std::optional<Vec3> d = imported.camera.unproject(pixel);
  if (!d) return INFINITY;
  double worst = 0;
  for (double depth : {0.3, 1.0, 2.5, 10.0}) {
    const Vec3 X_world = imported.T_world_cam * (*d * (depth / d->z()));
    const std::optional<Vec2> q = truth_cam.project(truth_T_world_cam.inverse() * X_world);
    if (!q) return INFINITY;
    worst = std::max(worst, (*q - pixel).norm());
  }
  return worst;
}

TEST(ColmapImport, OwnExportGivesTheTruthRays) {
  const ScratchDir dir("colmap_rays");
  // Distortion with k3 (exported as FULL_OPENCV), tangential terms, an
  // off-centre principal point, fx != fy; views aimed at a target (each
  // rotated differently).
  const fs::path ds = test::simulate_rig(
      dir.path(),
      "scene: tagroom\nrender: {spp: 1, integrator: direct, seed: 3}\n"
      "camera: {width: 160, height: 120, fx: 150, fy: 152, cx: 80.3, cy: 58.9,"
      " dist: [-0.12, 0.03, 0.0012, -0.0007, 0.015]}\n"
      "path: {type: grid, rows: 2, columns: 3, spacing: 0.05, centre: [0, 1.4, 1.2], target: [0.2, 1.0, -1.5],"
      " aim: target}\n"
      "exports: [colmap]\n");
  const fs::path model = ds / "export" / "colmap";
  ASSERT_NE(test::read_text(model / "cameras.txt").find("FULL_OPENCV"), std::string::npos);

  // No --images: the export's own layout (<dataset>/export/colmap) finds <dataset>/images.
  const Capture cap = capture_from_folder(model);
  EXPECT_EQ(cap.input_type, "colmap");
  EXPECT_EQ(cap.poses, "colmap");
  const std::optional<formats::Truth> truth = formats::read_truth(ds);
  ASSERT_TRUE(truth);
  ASSERT_EQ(cap.views.size(), truth->views.size());
  std::map<std::string, const formats::TruthView*> by_name;
  for (const formats::TruthView& v : truth->views) by_name[v.name] = &v;
  double worst = 0;
  int rays = 0;
  for (const PosedView& v : cap.views) {
    ASSERT_TRUE(by_name.count(v.name)) << v.name;
    EXPECT_TRUE(fs::is_regular_file(v.image)) << v.image;
    EXPECT_EQ(fs::canonical(v.image).parent_path(), fs::canonical(ds / "images"));
    const formats::TruthView& tv = *by_name[v.name];
    for (int i = 0; i <= 8; ++i)
      for (int j = 0; j <= 10; ++j) {
        const Vec2 px(-0.5 + j * 160.0 / 10, -0.5 + i * 120.0 / 8);  // the image's corners included
        worst = std::max(worst, ray_error_px(v, truth->camera, tv.T_world_cam, px));
        ++rays;
      }
  }
  std::printf("COLMAP import vs truth: %d rays, worst %.3g px\n", rays, worst);
  EXPECT_LT(worst, 1e-9);

  // And through the command line: the slab holds the same poses.
  const fs::path slab = dir.path() / "c.slab";
  const test::LfsimRun r = test::run_lfsim({"lightfield", "build", model.string(), "-o", slab.string(), "-q"}, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto s = formats::MappedSlab::open(slab);
  ASSERT_EQ(s->header().views.size(), cap.views.size());
  EXPECT_EQ(s->header().provenance.input_type, "colmap");
  for (const formats::SlabView& v : s->header().views) {
    const Rigid3& T = by_name.at(v.name)->T_world_cam;
    EXPECT_LT((v.T_world_cam.matrix() - T.matrix()).cwiseAbs().maxCoeff(), 1e-12) << v.name;
  }
}

// ---- synthetic models ----------------------------------------------------------

// COLMAP's projection (sensor/models.h) of a camera-frame point, in COLMAP's
// pixels (centres at +0.5).
Vec2 colmap_project(const std::string& model, const std::vector<double>& p, const Vec3& X) {
  const double u = X.x() / X.z(), v = X.y() / X.z();
  double fx, fy, cx, cy, k1 = 0, k2 = 0, p1 = 0, p2 = 0, k3 = 0, k4 = 0, k5 = 0, k6 = 0;
  if (model == "SIMPLE_PINHOLE" || model == "SIMPLE_RADIAL" || model == "RADIAL") {
    fx = fy = p[0];
    cx = p[1];
    cy = p[2];
    if (model != "SIMPLE_PINHOLE") k1 = p[3];
    if (model == "RADIAL") k2 = p[4];
  } else {
    fx = p[0], fy = p[1], cx = p[2], cy = p[3];
    if (model != "PINHOLE") k1 = p[4], k2 = p[5], p1 = p[6], p2 = p[7];
    if (model == "FULL_OPENCV") k3 = p[8], k4 = p[9], k5 = p[10], k6 = p[11];
  }
  const double r2 = u * u + v * v, uv = u * v;
  const double radial = (1 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2) / (1 + k4 * r2 + k5 * r2 * r2 + k6 * r2 * r2 * r2);
  const double du = u * radial + 2 * p1 * uv + p2 * (r2 + 2 * u * u);
  const double dv = v * radial + 2 * p2 * uv + p1 * (r2 + 2 * v * v);
  return {fx * du + cx, fy * dv + cy};
}

struct SyntheticImage {
  std::string name;
  Mat3 R_cam_world;
  Vec3 t_cam_world;
};

std::string quaternion_text(const Mat3& R, double scale = 1.0) {
  Eigen::Quaterniond q(R);
  return num(scale * q.w()) + " " + num(scale * q.x()) + " " + num(scale * q.y()) + " " + num(scale * q.z());
}

std::vector<SyntheticImage> synthetic_images() {
  return {{"a.png", Eigen::AngleAxisd(0.3, Vec3(1, 2, 3).normalized()).toRotationMatrix(), Vec3(0.1, -0.2, 0.5)},
          {"sub/b.png", Eigen::AngleAxisd(-1.1, Vec3(-2, 1, 0.5).normalized()).toRotationMatrix(), Vec3(-0.3, 0.05, 1.5)}};
}

// cameras.txt with `camera_line`, images.txt with the synthetic images (the
// second with its quaternion scaled by `q_scale`), images in `image_dir`.
void write_model(const fs::path& model, const fs::path& image_dir, const std::string& camera_line,
                 double q_scale = 1.0) {
  fs::create_directories(model);
  write_text(model / "cameras.txt",
             "# Camera list with one line of data per camera:\n#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
             "# Number of cameras: 1\n" + camera_line + "\n");
  std::string imgs = "# Image list with two lines of data per image:\n#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
                     "#   POINTS2D[] as (X, Y, POINT3D_ID)\n# Number of images: 2, mean observations per image: 1\n";
  int id = 1;
  for (const SyntheticImage& im : synthetic_images()) {
    const Vec3& t = im.t_cam_world;
    imgs += std::to_string(id) + " " + quaternion_text(im.R_cam_world, id == 2 ? q_scale : 1.0) + " " + num(t.x()) +
            " " + num(t.y()) + " " + num(t.z()) + " 1 " + im.name + "\n";
    imgs += id == 1 ? "3.5 2.5 1 1.25 0.75 -1\n" : "\n";
    ++id;
  }
  write_text(model / "images.txt", imgs);
  write_text(model / "points3D.txt",
             "# 3D point list with one line of data per point:\n"
             "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n"
             "# Number of points: 2, mean track length: 1\n"
             "1 0.5 -0.25 3 255 0 0 0.5 1 0\n2 -1 1 7.5 0 255 0 0.25 2 0 1 1\n");
  if (!image_dir.empty())
    for (const SyntheticImage& im : synthetic_images()) write_test_png(image_dir / im.name, 8, 6, 1);
}

TEST(ColmapImport, EveryMappedModelProjectsAsColmapDoes) {
  const ScratchDir dir("colmap_models");
  const std::map<std::string, std::vector<double>> models = {
      {"SIMPLE_PINHOLE", {9.5, 4.25, 2.75}},
      {"PINHOLE", {9.5, 10.25, 4.1, 3.2}},
      {"SIMPLE_RADIAL", {9.5, 4.25, 2.75, -0.2}},
      {"RADIAL", {9.5, 4.25, 2.75, -0.2, 0.05}},
      {"OPENCV", {9.5, 10.25, 4.1, 3.2, -0.2, 0.05, 0.003, -0.002}},
      {"FULL_OPENCV", {9.5, 10.25, 4.1, 3.2, -0.2, 0.05, 0.003, -0.002, 0.01, 0, 0, 0}},
  };
  for (const auto& [name, params] : models) {
    SCOPED_TRACE(name);
    std::string line = "1 " + name + " 8 6";
    for (double p : params) line += " " + num(p);
    const fs::path model = dir.path() / name;
    write_model(model, model / "images", line);
    const Capture cap = capture_from_folder(model);
    ASSERT_EQ(cap.views.size(), 2u);
    const CameraModel& c = cap.views[0].camera;
    EXPECT_EQ(c.width, 8);
    EXPECT_EQ(c.height, 6);
    double worst = 0;
    for (const Vec3& X : {Vec3(0.1, -0.2, 1.0), Vec3(-0.3, 0.25, 1.2), Vec3(0.02, 0.01, 0.9), Vec3(0.35, 0.3, 1.1)}) {
      const Vec2 colmap_px = colmap_project(name, params, X);
      const std::optional<Vec2> ours = c.project(X);
      ASSERT_TRUE(ours);
      worst = std::max(worst, (*ours - (colmap_px - Vec2(0.5, 0.5))).norm());
    }
    EXPECT_LT(worst, 1e-12);
  }
}

TEST(ColmapImport, PosesScenePointsAndNames) {
  const ScratchDir dir("colmap_poses");
  const fs::path model = dir.path() / "m";
  // The second quaternion 1e-4 off unit length (text rounding): normalised.
  write_model(model, model / "images", "1 PINHOLE 8 6 10 10 4 3", 1.0001);
  const Capture cap = capture_from_folder(model);
  ASSERT_EQ(cap.views.size(), 2u);
  const std::vector<SyntheticImage> ims = synthetic_images();
  for (std::size_t i = 0; i < 2; ++i) {
    // cam_from_world (R, t): the centre is -R^T t, the axes are R's rows.
    const Vec3 centre = -ims[i].R_cam_world.transpose() * ims[i].t_cam_world;
    EXPECT_LT((cap.views[i].T_world_cam.translation() - centre).norm(), 1e-12) << i;
    EXPECT_LT((cap.views[i].T_world_cam.linear() - ims[i].R_cam_world.transpose()).cwiseAbs().maxCoeff(), 1e-12) << i;
  }
  EXPECT_EQ(cap.views[0].name, "a");
  EXPECT_EQ(cap.views[1].name, "sub/b");
  ASSERT_EQ(cap.scene_points.size(), 2u);
  EXPECT_EQ(cap.scene_points[1], Vec3(-1, 1, 7.5));
  EXPECT_FALSE(cap.depth_range);
}

TEST(ColmapImport, ProjectLayoutAndImagesOption) {
  const ScratchDir dir("colmap_layout");
  const std::string cam = "1 SIMPLE_PINHOLE 8 6 10 4 3";
  const auto folder_of = [](const Capture& c) { return fs::canonical(c.views[0].image.parent_path()); };
  // project/sparse/0 beside project/images.
  const fs::path p1 = dir.path() / "p1";
  write_model(p1 / "sparse" / "0", p1 / "images", cam);
  EXPECT_EQ(folder_of(capture_from_folder(p1 / "sparse" / "0")), fs::canonical(p1 / "images"));
  // project/sparse beside project/images.
  const fs::path p2 = dir.path() / "p2";
  write_model(p2 / "sparse", p2 / "images", cam);
  EXPECT_EQ(folder_of(capture_from_folder(p2 / "sparse")), fs::canonical(p2 / "images"));
  // INPUT/images comes before the project's images/.
  write_model(p2 / "sparse", p2 / "sparse" / "images", cam);
  EXPECT_EQ(folder_of(capture_from_folder(p2 / "sparse")), fs::canonical(p2 / "sparse" / "images"));
  // --images comes before both.
  const fs::path elsewhere = dir.path() / "elsewhere";
  for (const SyntheticImage& im : synthetic_images()) write_test_png(elsewhere / im.name, 8, 6, 2);
  EXPECT_EQ(folder_of(capture_from_folder(p2 / "sparse", elsewhere)), fs::canonical(elsewhere));
  // The command line: a project's model builds, a wrong --images is refused.
  const test::LfsimRun r = test::run_lfsim(
      {"lightfield", "build", (p1 / "sparse" / "0").string(), "-o", (dir.path() / "p1.slab").string(), "-q"}, dir.path());
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::is_regular_file(dir.path() / "p1.slab"));
  const test::LfsimRun r2 = test::run_lfsim({"lightfield", "build", (p2 / "sparse").string(), "-o",
                                             (dir.path() / "p2.slab").string(), "-q", "--images", elsewhere.string()},
                                            dir.path());
  EXPECT_EQ(r2.exit_code, 0) << r2.err;
  EXPECT_TRUE(fs::is_regular_file(dir.path() / "p2.slab"));
  expect_build_refused(p1 / "sparse" / "0", dir.path() / "out_images", "--images", "not a folder",
                       {"--images", (dir.path() / "nowhere").string()});
  // A model without any images folder names where it looked.
  const fs::path bare = dir.path() / "bare";
  write_model(bare, {}, cam);
  try {
    capture_from_folder(bare);
    ADD_FAILURE() << "a model without images was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("give --images DIR"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find((bare / "images").string()), std::string::npos) << e.what();
  }
}

// ---- malformed models ------------------------------------------------------------

struct Malformed {
  std::string label;
  std::string file;  // cameras.txt, images.txt or points3D.txt: replaced by `text`
  std::string text;
  std::string names;  // what stderr must name (file and line)
  std::string what;   // and say
};

TEST(ColmapImport, MalformedModelsAreRefused) {
  const ScratchDir dir("colmap_malformed");
  const std::string head = "# c\n";
  const std::string img1 = "1 1 0 0 0 0 0 0 1 a.png\n\n";
  const std::string img2 = "2 1 0 0 0 0.1 0 0 1 sub/b.png\n\n";
  const std::vector<Malformed> cases = {
      {"fisheye model", "cameras.txt", head + "1 OPENCV_FISHEYE 8 6 10 10 4 3 0 0 0 0\n", "cameras.txt:2",
       "OPENCV_FISHEYE is a fisheye"},
      {"thin prism model", "cameras.txt", head + "1 THIN_PRISM_FISHEYE 8 6 10 10 4 3 0 0 0 0 0 0 0 0\n",
       "cameras.txt:2", "THIN_PRISM_FISHEYE"},
      {"no such model", "cameras.txt", head + "1 FANCY 8 6 10 10 4 3\n", "cameras.txt:2",
       "'FANCY' is not a COLMAP camera model"},
      {"rational FULL_OPENCV", "cameras.txt", head + "1 FULL_OPENCV 8 6 10 10 4 3 0.1 0 0 0 0 0.02 0 0\n",
       "cameras.txt:2", "k4, k5, k6 = 0.02, 0, 0"},
      {"too few parameters", "cameras.txt", head + "1 PINHOLE 8 6 10 10 4\n", "cameras.txt:2", "4 parameters"},
      {"non-numeric parameter", "cameras.txt", head + "1 PINHOLE 8 6 10 ten 4 3\n", "cameras.txt:2",
       "'ten' is not a number"},
      {"non-finite parameter", "cameras.txt", head + "1 PINHOLE 8 6 10 nan 4 3\n", "cameras.txt:2",
       "not a finite number"},
      {"zero focal length", "cameras.txt", head + "1 SIMPLE_PINHOLE 8 6 0 4 3\n", "cameras.txt:2",
       "fx must be a positive"},
      {"zero width", "cameras.txt", head + "1 PINHOLE 0 6 10 10 4 3\n", "cameras.txt:2", "positive WIDTH"},
      {"camera defined twice", "cameras.txt", "1 PINHOLE 8 6 10 10 4 3\n1 PINHOLE 8 6 10 10 4 3\n",
       "cameras.txt:2", "defined twice"},
      {"no cameras", "cameras.txt", head, "cameras.txt", "no cameras"},
      {"image line missing a field", "images.txt", head + "1 1 0 0 0 0 0 0 1\n\n" + img2, "images.txt:2",
       "10 fields), found 9"},
      {"zero quaternion", "images.txt", head + "1 0 0 0 0 0 0 0 1 a.png\n\n" + img2, "images.txt:2", "has norm 0"},
      {"non-unit quaternion", "images.txt", head + "1 2 0 0 0 0 0 0 1 a.png\n\n" + img2, "images.txt:2",
       "expected a unit quaternion"},
      {"unknown camera id", "images.txt", head + img1 + "2 1 0 0 0 0.1 0 0 7 sub/b.png\n\n", "images.txt:4",
       "CAMERA_ID 7 is not in"},
      {"missing image file", "images.txt", head + img1 + "2 1 0 0 0 0.1 0 0 1 c.png\n\n", "images.txt:4",
       "file 'c.png' not found"},
      {"2-D points line left out", "images.txt", head + "1 1 0 0 0 0 0 0 1 a.png\n" + img2, "images.txt:3",
       "X Y POINT3D_ID triples"},
      {"image id twice", "images.txt", head + img1 + "1 1 0 0 0 0.1 0 0 1 sub/b.png\n\n", "images.txt:4",
       "IMAGE_ID 1 appears twice"},
      {"no images", "images.txt", head + "\n", "images.txt", "no images"},
      {"short 3-D point", "points3D.txt", head + "1 0.5 -0.25 3 255 0 0\n", "points3D.txt:2",
       "POINT3D_ID X Y Z R G B ERROR"},
      {"non-numeric 3-D point", "points3D.txt", head + "1 0.5 x 3 255 0 0 0.5\n", "points3D.txt:2",
       "point 1 Y: 'x' is not a number"},
  };
  int k = 0;
  for (const Malformed& c : cases) {
    SCOPED_TRACE(c.label);
    const fs::path model = dir.path() / ("m" + std::to_string(k));
    write_model(model, model / "images", "1 PINHOLE 8 6 10 10 4 3");
    write_text(model / c.file, c.text);
    expect_build_refused(model, dir.path() / ("out" + std::to_string(k)), (model / c.names).string(), c.what);
    ++k;
  }
  // A model folder without images.txt, and a binary model.
  const fs::path half = dir.path() / "half";
  write_model(half, half / "images", "1 PINHOLE 8 6 10 10 4 3");
  fs::remove(half / "images.txt");
  expect_build_refused(half, dir.path() / "out_half", (half / "images.txt").string(), "not found");
  const fs::path binary = dir.path() / "binary";
  fs::create_directories(binary);
  write_text(binary / "cameras.bin", "x");
  write_text(binary / "images.bin", "x");
  expect_build_refused(binary, dir.path() / "out_binary", binary.string(), "colmap model_converter");
  EXPECT_GE(k, 12);
}

}  // namespace
}  // namespace lfsim::lightfield
