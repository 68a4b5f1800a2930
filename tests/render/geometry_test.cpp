// Geometry of the renderer against independent truths (docs/design.md "Pixels",
// "Camera model", "Mitsuba sensors", "Mirror facets", "AOVs"):
//  - every aov hit projects back onto its own pixel centre through
//    cv::projectPoints (OpenCV's implementation, not lfsim's camera model),
//    with the pose built here from the scene's lookat, not the sensor's;
//  - Mitsuba's perspective sensor: principal point at (W/2 - 0.5, H/2 - 0.5),
//    x left / y up in Mitsuba's camera frame (no mirrored image), focal length
//    from the fov along fov_axis, analytically per pixel;
//  - a flat mirror: the unfolded hit seen through it projects through the
//    reflected camera T_cam_world * M onto the pixel centre.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "lfsim/core/transform.h"
#include "lfsim/render/integrators.h"
#include "lfsim/render/renderer.h"
#include "lfsim/render/scene.h"
#include "lfsim/scenes/loader.h"
#include "lookat_frame.h"

#include "xml_number.h"

namespace lfsim::render {
namespace {

// ---------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------

using test::num;
std::string vec(const Vec3& v) { return num(v.x()) + ", " + num(v.y()) + ", " + num(v.z()); }

std::unique_ptr<Scene> scene_from_xml(const std::string& xml) {
  const scenes::NodePtr root = scenes::load_scene_string(xml, LFSIM_TEST_DATA);
  return build_scene(*root, SceneOptions{});
}

ImageBuffer render_aov(const Scene& scene) {
  RenderOptions opts;
  opts.threads = 2;
  opts.progress = false;
  opts.quiet = true;
  return render_with(scene, *make_aov(), opts).image;
}

using test::lookat_frame;

struct Stats {
  double max = 0, median = 0;
  std::size_t n = 0;
};
Stats stats_of(std::vector<double> e) {
  Stats s;
  s.n = e.size();
  if (e.empty()) return s;
  s.max = *std::max_element(e.begin(), e.end());
  std::nth_element(e.begin(), e.begin() + e.size() / 2, e.end());
  s.median = e[e.size() / 2];
  return s;
}

// Projects world points with cv::projectPoints for the pose T_cam_world.
std::vector<cv::Point2d> cv_project(const std::vector<Vec3>& X_world, const Rigid3& T_cam_world,
                                    const cv::Matx33d& K, const std::vector<double>& dist) {
  std::vector<cv::Point3d> obj;
  obj.reserve(X_world.size());
  for (const Vec3& X : X_world) obj.emplace_back(X.x(), X.y(), X.z());
  cv::Matx33d R;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R(r, c) = T_cam_world.linear()(r, c);
  cv::Vec3d rvec;
  cv::Rodrigues(R, rvec);
  const Vec3 t = T_cam_world.translation();
  const cv::Vec3d tvec(t.x(), t.y(), t.z());
  std::vector<cv::Point2d> img;
  if (!obj.empty()) cv::projectPoints(obj, rvec, tvec, K, dist, img);
  return img;
}

// Every pixel with a hit: its world position reprojected onto its centre.
// Returns the per-pixel errors in pixels.
std::vector<double> reprojection_errors(const ImageBuffer& aov, const Rigid3& T_cam_world,
                                        const cv::Matx33d& K, const std::vector<double>& dist,
                                        std::size_t* n_pixels_hit) {
  const int cs = aov.channel("shape_id"), cx = aov.channel("position.X");
  std::vector<Vec3> X;
  std::vector<cv::Point2d> px;
  for (int i = 0; i < aov.height; ++i)
    for (int j = 0; j < aov.width; ++j) {
      if (aov.at(cs, j, i) < 0) continue;
      X.emplace_back(aov.at(cx, j, i), aov.at(cx + 1, j, i), aov.at(cx + 2, j, i));
      px.emplace_back(j, i);
    }
  *n_pixels_hit = X.size();
  const auto proj = cv_project(X, T_cam_world, K, dist);
  std::vector<double> err(X.size());
  for (std::size_t k = 0; k < X.size(); ++k) err[k] = std::hypot(proj[k].x - px[k].x, proj[k].y - px[k].y);
  return err;
}

// A closed room around the camera (every pixel hits something) with a
// tilted panel and a sphere a few metres away. `sensor` is the sensor XML.
std::string room_scene(const std::string& sensor, const std::string& extra_shapes = "") {
  return R"(<scene version="3.0.0">
  <integrator type="aov"/>
)" + sensor + R"(
  <shape type="rectangle" id="floor">
    <transform name="to_world"><scale x="3" y="4"/><rotate x="1" angle="-90"/><translate z="1"/></transform>
  </shape>
  <shape type="rectangle" id="ceiling">
    <transform name="to_world"><scale x="3" y="4"/><rotate x="1" angle="90"/><translate y="3" z="1"/></transform>
  </shape>
  <shape type="rectangle" id="back">
    <transform name="to_world"><scale x="3" y="1.5"/><translate y="1.5" z="-3"/></transform>
  </shape>
  <shape type="rectangle" id="front">
    <transform name="to_world"><scale x="3" y="1.5"/><rotate y="1" angle="180"/><translate y="1.5" z="5"/></transform>
  </shape>
  <shape type="rectangle" id="left">
    <transform name="to_world"><scale x="4" y="1.5"/><rotate y="1" angle="90"/><translate x="-3" y="1.5" z="1"/></transform>
  </shape>
  <shape type="rectangle" id="right">
    <transform name="to_world"><scale x="4" y="1.5"/><rotate y="1" angle="-90"/><translate x="3" y="1.5" z="1"/></transform>
  </shape>
  <shape type="rectangle" id="panel">
    <transform name="to_world"><scale x="0.6" y="0.4"/><rotate x="1" angle="25"/><rotate y="1" angle="-35"/>
      <translate x="-0.9" y="1.2" z="-1.2"/></transform>
  </shape>
  <shape type="sphere" id="ball">
    <point name="center" x="0.5" y="0.8" z="-0.6"/>
    <float name="radius" value="0.45"/>
  </shape>
)" + extra_shapes + "</scene>\n";
}

// ---------------------------------------------------------------------------
// 1. Projection exactness against cv::projectPoints (OpenCV sensor)
// ---------------------------------------------------------------------------

struct OpencvCase {
  const char* name;
  std::array<double, 5> dist;  // k1, k2, p1, p2, k3
};

class GeometryOpencvProjection : public ::testing::TestWithParam<OpencvCase> {};

TEST_P(GeometryOpencvProjection, EveryHitProjectsOntoItsPixelCentre) {
  const OpencvCase& c = GetParam();
  const int W = 320, H = 240;
  const double fx = 300, fy = 306, cx = 161.3, cy = 118.2;
  const Vec3 origin(0.4, 1.3, 3.2), target(0.1, 0.95, 0), up(0, -1, 0);  // up = the camera's "down"
  std::string sensor = R"(  <sensor type="opencv">
    <float name="fx" value=")" + num(fx) + R"("/><float name="fy" value=")" + num(fy) + R"("/>
    <float name="cx" value=")" + num(cx) + R"("/><float name="cy" value=")" + num(cy) + R"("/>
)";
  const char* names[5] = {"k1", "k2", "p1", "p2", "k3"};
  for (int k = 0; k < 5; ++k)
    sensor += std::string("    <float name=\"") + names[k] + "\" value=\"" + num(c.dist[k]) + "\"/>\n";
  sensor += R"(    <transform name="to_world"><lookat origin=")" + vec(origin) + R"(" target=")" + vec(target) +
            R"(" up=")" + vec(up) + R"("/></transform>
    <film type="hdrfilm"><integer name="width" value=")" + std::to_string(W) +
            R"("/><integer name="height" value=")" + std::to_string(H) + R"("/></film>
  </sensor>)";
  auto scene = scene_from_xml(room_scene(sensor));

  // The OpenCV sensor's to_world is T_world_cam in OpenCV axes (docs/design.md).
  const Rigid3 T_world_cam = lookat_frame(origin, target, up);
  const double pose_diff = (scene->sensor().T_world_cam().matrix() - T_world_cam.matrix()).cwiseAbs().maxCoeff();
  EXPECT_LT(pose_diff, 1e-12) << "sensor pose differs from the lookat built in the test";

  const ImageBuffer aov = render_aov(*scene);
  const cv::Matx33d K(fx, 0, cx, 0, fy, cy, 0, 0, 1);
  const std::vector<double> dist(c.dist.begin(), c.dist.end());
  std::size_t hit = 0;
  const Stats s = stats_of(reprojection_errors(aov, T_world_cam.inverse(), K, dist, &hit));

  // The sphere must be there too (not only planes), or the test proves less.
  const int cs = aov.channel("shape_id");
  std::size_t sphere_px = 0;
  for (int i = 0; i < H; ++i)
    for (int j = 0; j < W; ++j) sphere_px += aov.at(cs, j, i) == 7;
  std::printf("[Geometry opencv %s] %zu of %d pixels hit (%zu on the sphere); reprojection error vs "
              "cv::projectPoints: max %.3g px, median %.3g px\n",
              c.name, hit, W * H, sphere_px, s.max, s.median);
  EXPECT_EQ(hit, static_cast<std::size_t>(W * H)) << "the closed room should cover every pixel";
  EXPECT_GT(sphere_px, 2000u);
  EXPECT_LT(s.max, 1e-3);
}

INSTANTIATE_TEST_SUITE_P(GeometryDistortion, GeometryOpencvProjection,
                         ::testing::Values(OpencvCase{"with_distortion", {-0.2, 0.05, 0.001, -0.0005, 0.01}},
                                           OpencvCase{"pinhole", {0, 0, 0, 0, 0}}),
                         [](const auto& info) { return std::string(info.param.name); });

TEST(GeometryTagroom, EveryHitProjectsOntoItsPixelCentre) {
  auto scene = load_scene("tagroom");
  const CameraModel* cam = scene->sensor().camera_model();
  ASSERT_NE(cam, nullptr);
  ASSERT_EQ(cam->width, 1280);
  ASSERT_EQ(cam->height, 960);
  ASSERT_TRUE(cam->has_distortion()) << "the built-in tagroom is meant to exercise distortion";
  const ImageBuffer aov = render_aov(*scene);
  const cv::Matx33d K(cam->fx, 0, cam->cx, 0, cam->fy, cam->cy, 0, 0, 1);
  const std::vector<double> dist(cam->dist.begin(), cam->dist.end());
  std::size_t hit = 0;
  const Stats s = stats_of(reprojection_errors(aov, scene->sensor().T_world_cam().inverse(), K, dist, &hit));
  std::size_t tag_px = 0;
  const int ct = aov.channel("tag_id");
  for (int i = 0; i < aov.height; ++i)
    for (int j = 0; j < aov.width; ++j) tag_px += aov.at(ct, j, i) >= 0;
  std::printf("[Geometry tagroom 1280x960] %zu pixels hit (%zu on tags); reprojection error vs "
              "cv::projectPoints: max %.3g px, median %.3g px\n",
              hit, tag_px, s.max, s.median);
  EXPECT_EQ(hit, static_cast<std::size_t>(1280 * 960));
  EXPECT_GT(tag_px, 10000u);
  EXPECT_LT(s.max, 1e-3);
}

// ---------------------------------------------------------------------------
// 2. Mitsuba's perspective sensor
// ---------------------------------------------------------------------------
//
// Mitsuba's camera frame: x left, y up, z forward; pixel centres at +0.5. A
// point p (Mitsuba camera frame) lands at the continuous Mitsuba film position
// (W/2 - f p.x/p.z, H/2 - f p.y/p.z), i.e. at OpenCV pixel
//   (W/2 - 0.5 - f p.x/p.z, H/2 - 0.5 - f p.y/p.z),
// with f = (W/2) / tan(fov/2) for fov_axis x and (H/2) / tan(fov/2) for y.

struct PerspectiveCase {
  int W, H;
  const char* fov_axis;
};

class GeometryPerspective : public ::testing::TestWithParam<PerspectiveCase> {};

TEST_P(GeometryPerspective, PrincipalPointOrientationAndFocalLength) {
  const PerspectiveCase& c = GetParam();
  const double fov_deg = 50;
  const Vec3 origin(0.2, 1.1, 3.0), target(-0.1, 0.9, 0), up(0, 1, 0);
  const Rigid3 T_world_mitsuba = lookat_frame(origin, target, up);
  const double half = std::string(c.fov_axis) == "x" ? 0.5 * c.W : 0.5 * c.H;
  const double f = half / std::tan(0.5 * fov_deg * M_PI / 180);
  const Vec2 centre(0.5 * c.W - 0.5, 0.5 * c.H - 0.5);
  const auto to_pixel = [&](const Vec3& p_m) {
    return Vec2(centre.x() - f * p_m.x() / p_m.z(), centre.y() - f * p_m.y() / p_m.z());
  };

  // Marker spheres, placed in Mitsuba's camera frame: on the axis, to the
  // camera's right (Mitsuba -x) and above it (+y).
  const double z = 2.2, r = 0.05;
  const Vec3 p_axis(0, 0, z), p_right(-0.45, 0, z), p_up(0, 0.35, z);
  std::string spheres;
  for (const Vec3& p : {p_axis, p_right, p_up})
    spheres += R"(  <shape type="sphere"><point name="center" value=")" + vec(T_world_mitsuba * p) +
               R"("/><float name="radius" value=")" + num(r) + R"("/></shape>
)";
  const std::string sensor = R"(  <sensor type="perspective">
    <float name="fov" value=")" + num(fov_deg) + R"("/>
    <string name="fov_axis" value=")" + c.fov_axis + R"("/>
    <transform name="to_world"><lookat origin=")" + vec(origin) + R"(" target=")" + vec(target) +
                             R"(" up=")" + vec(up) + R"("/></transform>
    <film type="hdrfilm"><integer name="width" value=")" + std::to_string(c.W) +
                             R"("/><integer name="height" value=")" + std::to_string(c.H) + R"("/></film>
  </sensor>)";
  auto scene = scene_from_xml(room_scene(sensor, spheres));
  const ImageBuffer aov = render_aov(*scene);
  const int cs = aov.channel("shape_id"), cp = aov.channel("position.X");
  const Rigid3 T_mitsuba_world = T_world_mitsuba.inverse();

  // Per pixel: the analytic Mitsuba projection of the hit is the pixel centre.
  std::vector<double> err;
  std::vector<Vec2> sum(3, Vec2::Zero());
  std::vector<int> count(3, 0);
  std::vector<Vec2> lo(3, Vec2::Constant(1e9)), hi(3, Vec2::Constant(-1e9));
  for (int i = 0; i < c.H; ++i)
    for (int j = 0; j < c.W; ++j) {
      const int id = static_cast<int>(aov.at(cs, j, i));
      if (id < 0) continue;
      const Vec3 X(aov.at(cp, j, i), aov.at(cp + 1, j, i), aov.at(cp + 2, j, i));
      err.push_back((to_pixel(T_mitsuba_world * X) - Vec2(j, i)).norm());
      const int m = id - 8;  // the marker spheres follow the 8 room shapes
      if (m >= 0 && m < 3) {
        sum[m] += Vec2(j, i);
        ++count[m];
        lo[m] = lo[m].cwiseMin(Vec2(j, i));
        hi[m] = hi[m].cwiseMax(Vec2(j, i));
      }
    }
  const Stats s = stats_of(err);
  std::vector<Vec2> centroid(3);
  for (int m = 0; m < 3; ++m) centroid[m] = count[m] ? Vec2(sum[m] / count[m]) : Vec2(-1, -1);
  std::printf("[Geometry perspective %dx%d fov_axis=%s] f = %.6f px; analytic per-pixel error: max %.3g px, "
              "median %.3g px over %zu px\n  on-axis sphere centroid (%.9f, %.9f), expected (%.1f, %.1f); "
              "right sphere centroid (%.3f, %.3f), expected centre (%.3f, %.3f); upper sphere centroid "
              "(%.3f, %.3f), expected centre (%.3f, %.3f)\n",
              c.W, c.H, c.fov_axis, f, s.max, s.median, s.n, centroid[0].x(), centroid[0].y(), centre.x(),
              centre.y(), centroid[1].x(), centroid[1].y(), to_pixel(p_right).x(), to_pixel(p_right).y(),
              centroid[2].x(), centroid[2].y(), to_pixel(p_up).x(), to_pixel(p_up).y());
  const CameraModel* cam = scene->sensor().camera_model();
  ASSERT_NE(cam, nullptr);
  EXPECT_NEAR(cam->fx, f, 1e-9);
  EXPECT_NEAR(cam->fy, f, 1e-9);
  EXPECT_NEAR(cam->cx, centre.x(), 1e-12);
  EXPECT_NEAR(cam->cy, centre.y(), 1e-12);

  EXPECT_EQ(s.n, static_cast<std::size_t>(c.W) * c.H);
  EXPECT_LT(s.max, 1e-6);
  for (int m = 0; m < 3; ++m) ASSERT_GT(count[m], 50) << "marker sphere " << m << " is (almost) not visible";

  // The on-axis sphere's image is a disc centred on the principal point, and
  // the pixel grid is symmetric about it: the centroid is exact.
  EXPECT_NEAR(centroid[0].x(), centre.x(), 1e-9);
  EXPECT_NEAR(centroid[0].y(), centre.y(), 1e-9);
  if (c.W % 2 == 1 && c.H % 2 == 1) {
    // Odd sizes: the middle pixel's ray is the optical axis itself.
    const int j = c.W / 2, i = c.H / 2;
    const Vec3 X(aov.at(cp, j, i), aov.at(cp + 1, j, i), aov.at(cp + 2, j, i));
    const Vec3 p_m = T_mitsuba_world * X;
    EXPECT_LT(std::hypot(p_m.x(), p_m.y()) / p_m.z(), 1e-12) << "middle pixel ray is off the optical axis";
  }
  // Not mirrored: right is right and up is up.
  EXPECT_GT(centroid[1].x(), 0.5 * c.W) << "a point to the camera's right must be in the image's right half";
  EXPECT_NEAR(centroid[1].y(), centre.y(), 0.5);
  EXPECT_LT(centroid[2].y(), 0.5 * c.H) << "a point above the camera must be in the image's top half";
  EXPECT_NEAR(centroid[2].x(), centre.x(), 0.5);
  // The off-axis images are (slightly elongated) ellipses around the projected
  // centres: within half a pixel for spheres this small.
  EXPECT_LT((centroid[1] - to_pixel(p_right)).norm(), 0.5);
  EXPECT_LT((centroid[2] - to_pixel(p_up)).norm(), 0.5);
}

INSTANTIATE_TEST_SUITE_P(GeometrySizes, GeometryPerspective,
                         ::testing::Values(PerspectiveCase{320, 240, "x"}, PerspectiveCase{321, 241, "x"},
                                           PerspectiveCase{320, 240, "y"}, PerspectiveCase{321, 241, "y"},
                                           PerspectiveCase{241, 320, "x"}, PerspectiveCase{240, 321, "y"}),
                         [](const auto& info) {
                           return std::to_string(info.param.W) + "x" + std::to_string(info.param.H) +
                                  "_fov_axis_" + info.param.fov_axis;
                         });

// ---------------------------------------------------------------------------
// 3. A perfect flat mirror
// ---------------------------------------------------------------------------
//
// Mirror plane n.x = d with n = (0, 0, 1), d = -2 (the rectangle at z = -2,
// front side +z). A world point X seen through it lies at
// project(K, T_cam_world * M * X), M = [I - 2nn^T, 2dn; 0, 1] (docs/design.md). The
// tag hangs beside the camera, facing the mirror, outside the direct view.

TEST(GeometryMirror, UnfoldedHitsProjectThroughTheReflectedCamera) {
  const int W = 640, H = 480;
  const double fx = 600, fy = 600, cx = 319.5, cy = 239.5;
  const std::vector<double> dist = {-0.05, 0.01, 0.0003, -0.0002, 0};
  const Vec3 origin(0.6, 0, 0), target(0, 0, -2), up(0, -1, 0);
  const Vec3 n(0, 0, 1);
  const double d = -2;
  const int tag_id = 7;
  const double tag_size = 0.3;
  const Vec3 tag_centre(-0.51, 0, -0.3);
  const std::string xml = R"(<scene version="3.0.0">
  <integrator type="aov"/>
  <sensor type="opencv">
    <float name="fx" value=")" + num(fx) + R"("/><float name="fy" value=")" + num(fy) + R"("/>
    <float name="k1" value=")" + num(dist[0]) + R"("/><float name="k2" value=")" + num(dist[1]) + R"("/>
    <float name="p1" value=")" + num(dist[2]) + R"("/><float name="p2" value=")" + num(dist[3]) + R"("/>
    <transform name="to_world"><lookat origin=")" + vec(origin) + R"(" target=")" + vec(target) +
                          R"(" up=")" + vec(up) + R"("/></transform>
    <film type="hdrfilm"><integer name="width" value="640"/><integer name="height" value="480"/></film>
  </sensor>
  <shape type="rectangle" id="mirror">
    <transform name="to_world"><scale x="1.2" y="0.9"/><translate z=")" + num(d) + R"("/></transform>
    <bsdf type="conductor"/>
  </shape>
  <shape type="apriltag" id="tag">
    <integer name="id" value=")" + std::to_string(tag_id) + R"("/>
    <float name="size" value=")" + num(tag_size) + R"("/>
    <transform name="to_world"><lookat origin=")" + vec(tag_centre) + R"(" target=")" +
                          vec(tag_centre + Vec3(0, 0, 1)) + R"(" up="0, -1, 0"/></transform>
  </shape>
  <shape type="rectangle" id="wall_behind_camera">
    <transform name="to_world"><scale value="4"/><rotate y="1" angle="180"/><translate z="1"/></transform>
  </shape>
  <shape type="rectangle" id="floor">
    <transform name="to_world"><scale value="4"/><rotate x="1" angle="-90"/><translate y="-1"/></transform>
  </shape>
</scene>
)";
  auto scene = scene_from_xml(xml);
  const ImageBuffer aov = render_aov(*scene);
  const int c_mirror = aov.channel("mirror_id"), c_shape = aov.channel("shape_id"),
            c_tag = aov.channel("tag_id"), c_tp = aov.channel("through.position.X"),
            c_tshape = aov.channel("through.shape_id"), c_ttag = aov.channel("through.tag_id");
  const int kMirror = 0, kTag = 1;

  Mat4 M = Mat4::Identity();
  M.topLeftCorner<3, 3>() = Mat3::Identity() - 2 * n * n.transpose();
  M.topRightCorner<3, 1>() = 2 * d * n;
  const Rigid3 T_cam_world = lookat_frame(origin, target, up).inverse();
  const cv::Matx33d K(fx, 0, cx, 0, fy, cy, 0, 0, 1);

  std::vector<Vec3> X_virtual;
  std::vector<Vec2> px;
  std::size_t n_mirror = 0, n_tag = 0, tag_id_wrong = 0, tag_direct = 0, first_tag_id_set = 0;
  for (int i = 0; i < H; ++i)
    for (int j = 0; j < W; ++j) {
      if (aov.at(c_shape, j, i) == kTag) ++tag_direct;
      if (aov.at(c_mirror, j, i) != kMirror) continue;
      ++n_mirror;
      EXPECT_EQ(aov.at(c_shape, j, i), kMirror);
      if (aov.at(c_tshape, j, i) < 0) continue;  // escaped after the mirror
      const Vec3 X(aov.at(c_tp, j, i), aov.at(c_tp + 1, j, i), aov.at(c_tp + 2, j, i));
      X_virtual.push_back((M * X.homogeneous()).head<3>());
      px.emplace_back(j, i);
      if (aov.at(c_tshape, j, i) == kTag) {
        ++n_tag;
        tag_id_wrong += aov.at(c_ttag, j, i) != tag_id;
        first_tag_id_set += aov.at(c_tag, j, i) != -1;
      }
    }
  const auto proj = cv_project(X_virtual, T_cam_world, K, dist);
  std::vector<double> err(proj.size());
  for (std::size_t k = 0; k < proj.size(); ++k) err[k] = std::hypot(proj[k].x - px[k].x(), proj[k].y - px[k].y());
  const Stats s = stats_of(err);

  // Expected tag area in the image: the printed square (10/8 of the quad for
  // tag36h11), reflected, projected as a finely sampled polygon.
  const double h = 0.5 * tag_size * 10 / 8;
  std::vector<Vec3> outline;
  const Vec3 corners[4] = {tag_centre + Vec3(-h, -h, 0), tag_centre + Vec3(h, -h, 0), tag_centre + Vec3(h, h, 0),
                           tag_centre + Vec3(-h, h, 0)};
  for (int e = 0; e < 4; ++e)
    for (int k = 0; k < 64; ++k) {
      const Vec3 X = corners[e] + (corners[(e + 1) % 4] - corners[e]) * (k / 64.0);
      outline.push_back((M * X.homogeneous()).head<3>());
    }
  const auto poly = cv_project(outline, T_cam_world, K, dist);
  double area = 0;
  for (std::size_t k = 0; k < poly.size(); ++k) {
    const auto& a = poly[k];
    const auto& b = poly[(k + 1) % poly.size()];
    area += a.x * b.y - b.x * a.y;
  }
  // A reflection reverses orientation: the signed area flips sign relative to
  // the same outline seen directly by a camera in front of the tag.
  area = std::abs(0.5 * area);

  std::printf("[Geometry mirror] %zu pixels see the mirror, %zu of them the tag through it (expected area "
              "%.1f px); unfolded reprojection error through T_cam_world*M: max %.3g px, median %.3g px\n",
              n_mirror, n_tag, area, s.max, s.median);
  EXPECT_EQ(tag_direct, 0u) << "the tag must be visible only through the mirror";
  EXPECT_GT(n_mirror, 50000u);
  EXPECT_GT(s.n, 50000u);
  EXPECT_LT(s.max, 0.01);
  EXPECT_GT(n_tag, 1000u);
  EXPECT_NEAR(static_cast<double>(n_tag), area, 0.03 * area);
  EXPECT_EQ(tag_id_wrong, 0u) << "through.tag_id must be the tag's id where the tag is seen in the mirror";
  EXPECT_EQ(first_tag_id_set, 0u) << "tag_id is the first hit's (the mirror's): -1";
}

}  // namespace
}  // namespace lfsim::render
