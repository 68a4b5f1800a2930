// Sensors thinlens and orthographic and the hdrfilm crop window and pixel
// formats, against truths derived here:
//  - thinlens with aperture 0 renders exactly what perspective renders;
//  - a point on the focus plane: every lens sample's ray passes through it
//    (the point is built from the test's own lookat frame and pinhole);
//  - an off-focus point is seen by a disk of pixels whose radius follows
//    from similar triangles, f * A * |1/z - 1/F|, and is uniform over the disk;
//  - orthographic: parallel rays from the documented region ([-1, 1] x
//    [-H/W, H/W] times to_world's scale), and a unit square imaged on the
//    number of pixels its area predicts;
//  - a crop window equals that window of the full render bit for bit, and
//    pixel formats are the stated functions of the rgb render (luminance,
//    XYZ through the inverse of the sRGB standard's XYZ -> RGB matrix), with
//    alpha 1, 0 and 1/2 where a pixel is covered, empty and cut in half.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "lfsim/core/error.h"
#include "lfsim/core/transform.h"
#include "lfsim/render/image_io.h"
#include "lfsim/render/integrators.h"
#include "lfsim/render/renderer.h"
#include "lfsim/render/scene.h"
#include "lfsim/scenes/loader.h"
#include "lookat_frame.h"

#include "scratch_dir.h"
#include "xml_number.h"

namespace lfsim::render {
namespace {

using test::num;

std::unique_ptr<Scene> scene_from_xml(const std::string& xml) {
  const scenes::NodePtr root = scenes::load_scene_string(xml, LFSIM_TEST_DATA);
  return build_scene(*root, SceneOptions{});
}

ImageBuffer render_image(const Scene& scene, const Integrator* integrator = nullptr) {
  RenderOptions opts;
  opts.threads = 2;
  opts.progress = false;
  opts.quiet = true;
  return render_with(scene, integrator ? *integrator : *scene.integrator, opts).image;
}

using test::lookat_frame;

const Vec3 kOrigin(0.3, 1.1, 4.0), kTarget(0.0, 0.2, 0.0), kUp(0, 1, 0);
constexpr int kW = 48, kH = 36;
constexpr double kFov = 42;

// A small textured scene lit by a point light and a constant environment.
std::string scene_xml(const std::string& sensor_type, const std::string& sensor_params,
                      const std::string& film_params = "", const std::string& integrator = "direct") {
  return R"(<scene version="3.0.0">
  <integrator type=")" + integrator + R"("/>
  <sensor type=")" + sensor_type + R"(">
    <float name="fov" value=")" + num(kFov) + R"("/>
    )" + sensor_params + R"(
    <transform name="to_world"><lookat origin="0.3, 1.1, 4" target="0, 0.2, 0" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="4"/></sampler>
    <film type="hdrfilm"><integer name="width" value=")" + std::to_string(kW) +
         R"("/><integer name="height" value=")" + std::to_string(kH) + R"("/>)" + film_params + R"(</film>
  </sensor>
  <emitter type="constant"><rgb name="radiance" value="0.2, 0.3, 0.4"/></emitter>
  <emitter type="point"><point name="position" x="1" y="3" z="2"/><rgb name="intensity" value="8, 6, 4"/></emitter>
  <shape type="rectangle">
    <transform name="to_world"><scale value="2"/><rotate x="1" angle="-90"/></transform>
    <bsdf type="diffuse"><texture type="checkerboard" name="reflectance">
      <rgb name="color0" value="0.8, 0.6, 0.2"/><rgb name="color1" value="0.1, 0.3, 0.7"/>
      <transform name="to_uv"><scale value="6"/></transform></texture></bsdf>
  </shape>
  <shape type="sphere"><point name="center" x="-0.3" y="0.5" z="0.4"/><float name="radius" value="0.5"/>
    <bsdf type="diffuse"><rgb name="reflectance" value="0.7, 0.2, 0.3"/></bsdf></shape>
</scene>)";
}

void expect_same_pixels(const ImageBuffer& a, const ImageBuffer& b) {
  ASSERT_EQ(a.width, b.width);
  ASSERT_EQ(a.height, b.height);
  ASSERT_EQ(a.channels, b.channels);
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.data.size(); ++i) differ += a.data[i] != b.data[i];
  EXPECT_EQ(differ, 0u) << "of " << a.data.size() << " values";
}

// The pinhole of a Mitsuba perspective camera in OpenCV axes (docs/design.md):
// T_world_cam = lookat * diag(-1, -1, 1), cx = W/2 - 0.5, f from the x fov.
struct Pinhole {
  Rigid3 T_world_cam;
  double f, cx, cy;
  Vec3 dir_cam(const Vec2& p) const { return Vec3((p.x() - cx) / f, (p.y() - cy) / f, 1.0); }
  Vec2 project(const Vec3& p_world) const {
    const Vec3 q = T_world_cam.inverse() * p_world;
    return Vec2(cx + f * q.x() / q.z(), cy + f * q.y() / q.z());
  }
};
Pinhole pinhole() {
  Pinhole p;
  p.T_world_cam = lookat_frame(kOrigin, kTarget, kUp);
  p.T_world_cam.linear().col(0) *= -1;
  p.T_world_cam.linear().col(1) *= -1;
  p.f = 0.5 * kW / std::tan(0.5 * kFov * kPi / 180);
  p.cx = 0.5 * kW - 0.5;
  p.cy = 0.5 * kH - 0.5;
  return p;
}

double distance_to_line(const Vec3& p, const Ray& r) { return (p - r.o).cross(r.d).norm(); }

// ---------------------------------------------------------------------------
// thinlens
// ---------------------------------------------------------------------------

// ---------------------------------------------------------------------------
// perspective: focal_length (35 mm equivalent) and its 50mm default
// ---------------------------------------------------------------------------

// A 35 mm equivalent focal length maps the 36 x 24 mm frame's diagonal onto
// the image diagonal: f in pixels = f_mm * hypot(W, H) / hypot(36, 24).
TEST(Perspective, FocalLengthIsThe35mmEquivalentOfTheImageDiagonal) {
  const auto focal_px = [](const std::string& sensor_params) {
    const std::string xml = R"(<scene version="3.0.0"><sensor type="perspective">)" + sensor_params +
                            R"(<film type="hdrfilm"><integer name="width" value="48"/><integer name="height" value="36"/></film>
      </sensor><shape type="sphere"/><emitter type="constant"/></scene>)";
    const auto scene = scene_from_xml(xml);
    const CameraModel* cm = scene->sensor().camera_model();
    EXPECT_NE(cm, nullptr);
    EXPECT_EQ(cm->fx, cm->fy);
    return cm->fx;
  };
  const double diag_px = std::hypot(48.0, 36.0), diag_mm = std::hypot(36.0, 24.0);
  EXPECT_NEAR(focal_px(R"(<string name="focal_length" value="35mm"/>)"), 35 * diag_px / diag_mm, 1e-9);
  EXPECT_NEAR(focal_px(R"(<string name="focal_length" value="85"/>)"), 85 * diag_px / diag_mm, 1e-9);
  EXPECT_NEAR(focal_px(""), 50 * diag_px / diag_mm, 1e-9) << "Mitsuba 3's default is a 50mm lens";
  // focus_distance is accepted by the pinhole and changes nothing.
  EXPECT_EQ(focal_px(R"(<float name="fov" value="40"/><float name="focus_distance" value="3"/>)"),
            focal_px(R"(<float name="fov" value="40"/>)"));
  for (const char* bad : {R"(<string name="focal_length" value="-5mm"/>)", R"(<string name="focal_length" value="wide"/>)",
                          R"(<float name="fov" value="40"/><string name="focal_length" value="50mm"/>)"})
    EXPECT_THROW(focal_px(bad), InputError) << bad;
}

// The test scene through a thin lens of aperture radius A focused at F.
std::unique_ptr<Scene> thinlens_scene(double A, double F) {
  return scene_from_xml(scene_xml("thinlens", R"(<float name="aperture_radius" value=")" + num(A) +
                                                  R"("/><float name="focus_distance" value=")" + num(F) + R"("/>)"));
}

TEST(ThinLens, ApertureZeroRendersExactlyAsPerspective) {
  const auto persp = scene_from_xml(scene_xml("perspective", ""));
  const auto thin = scene_from_xml(scene_xml("thinlens", R"(<float name="aperture_radius" value="0"/>
    <float name="focus_distance" value="3"/>)"));
  EXPECT_FALSE(thin->sensor().needs_lens_sample());
  expect_same_pixels(render_image(*persp), render_image(*thin));
  ASSERT_NE(thin->sensor().camera_model(), nullptr);
}

TEST(ThinLens, EveryLensRayMeetsAtItsFocusPlanePoint) {
  const double F = 3.2, A = 0.15;
  const auto s = thinlens_scene(A, F);
  const Sensor& sensor = s->sensor();
  ASSERT_TRUE(sensor.needs_lens_sample());
  const Pinhole cam = pinhole();
  const Vec3 centre = cam.T_world_cam.translation(), axis = cam.T_world_cam.linear().col(2);
  double worst = 0, widest = 0, off_plane = 0;
  for (const Vec2& p : {Vec2(0, 0), Vec2(kW - 1, 0), Vec2(23.3, 17.8), Vec2(5.5, kH - 1), Vec2(-0.5, -0.5)}) {
    // The focus plane is z = F in the camera frame.
    const Vec3 P = cam.T_world_cam * (cam.dir_cam(p) * F);
    for (int i = 0; i < 16; ++i)
      for (int j = 0; j < 16; ++j) {
        const auto r = sensor.ray_for_sample(p, Vec2((i + 0.5) / 16, (j + 0.5) / 16));
        ASSERT_TRUE(r);
        worst = std::max(worst, distance_to_line(P, *r));
        widest = std::max(widest, (r->o - centre).norm());
        off_plane = std::max(off_plane, std::abs((r->o - centre).dot(axis)));
      }
  }
  std::printf("thinlens focus plane: worst miss %.3g m, widest origin %.6f m of %.3f\n", worst, widest, A);
  EXPECT_LT(worst, 1e-12 * F) << "a lens ray misses its focus-plane point";
  EXPECT_LE(widest, A * (1 + 1e-12));
  EXPECT_GT(widest, 0.9 * A) << "lens samples should reach the aperture's rim";
  EXPECT_LT(off_plane, 1e-12) << "ray origins must lie in the lens plane";
  // Marker footprints would be wrong with an aperture: they are off.
  PixelFootprint fp;
  EXPECT_FALSE(sensor.pixel_footprint(3, 4, &fp));
}

// A point Q at depth z != F. Through lens point a, the rays of the pixel
// converge at the pixel's focus point; at depth z they pass at a (1 - z/F)
// + z u, u the pixel's normalised coordinates. So Q is seen from pixel
// offset -a (1/z - 1/F) f: a disk of radius R = f A |1/z - 1/F| with a
// uniform lens, mean squared radius R^2 / 2.
TEST(ThinLens, CircleOfConfusionFollowsTheThinLensFormula) {
  const double F = 2.0, A = 0.08;
  const auto s = thinlens_scene(A, F);
  const Sensor& sensor = s->sensor();
  const Pinhole cam = pinhole();
  for (const double z : {1.2, 3.5, 7.0}) {
    const Vec3 Q = cam.T_world_cam * (Vec3(0.2, -0.1, 1.0) * z);
    const Vec2 q = cam.project(Q);
    const double R = cam.f * A * std::abs(1 / z - 1 / F);
    double max_r = 0, mean_r2 = 0;
    const int n = 64;
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) {
        const auto r = sensor.ray_for_sample(q, Vec2((i + 0.5) / n, (j + 0.5) / n));
        ASSERT_TRUE(r);
        // Where the ray from pixel q crosses the plane of Q (camera z = z).
        const Rigid3 T_cam_world = cam.T_world_cam.inverse();
        const Vec3 o = T_cam_world * r->o, d = T_cam_world.linear() * r->d;
        const Vec3 hit = o + d * ((z - o.z()) / d.z());
        const Vec3 miss = hit - T_cam_world * Q;
        // Moving the pixel by delta moves the crossing by z delta / f.
        const double rad = miss.head<2>().norm() * cam.f / z;
        max_r = std::max(max_r, rad);
        mean_r2 += rad * rad / (n * n);
      }
    std::printf("thinlens z = %.1f: blur radius %.4f px (formula %.4f), mean r^2 %.4f (R^2/2 = %.4f)\n", z, max_r,
                R, mean_r2, 0.5 * R * R);
    EXPECT_NEAR(max_r, R, 0.02 * R) << "z = " << z;
    EXPECT_NEAR(mean_r2, 0.5 * R * R, 0.01 * R * R) << "z = " << z;
    EXPECT_GT(R, 1.0) << "the test should use a visible blur";
  }
}

// The same blur end to end: a small emitting sphere on the axis at depth z,
// rendered through the lens. Pixel values weighted by their squared distance
// to the sphere's pinhole image give the image's second moment: the blur
// disk's R^2 / 2 plus what the pinhole render has (the sphere's own disk and
// the box filter), so the difference to the pinhole render is R^2 / 2.
TEST(ThinLens, RenderedBlurHasTheCircleOfConfusionsSecondMoment) {
  const int W = 64;
  const double fov = 30, z = 3, F = 1, A = 0.1;
  const auto render_blur = [&](double aperture) {
    const std::string xml = R"(<scene version="3.0.0">
  <integrator type="direct"/>
  <sensor type="thinlens">
    <float name="fov" value=")" + num(fov) + R"("/>
    <float name="aperture_radius" value=")" + num(aperture) + R"("/><float name="focus_distance" value=")" + num(F) + R"("/>
    <transform name="to_world"><lookat origin="0, 0, 0" target="0, 0, -1" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="1024"/></sampler>
    <film type="hdrfilm"><integer name="width" value=")" + std::to_string(W) + R"("/><integer name="height" value=")" +
                            std::to_string(W) + R"("/><rfilter type="box"/></film>
  </sensor>
  <shape type="sphere"><point name="center" x="0" y="0" z=")" + num(-z) + R"("/><float name="radius" value="0.04"/>
    <emitter type="area"><rgb name="radiance" value="1"/></emitter></shape>
</scene>)";
    const ImageBuffer im = render_image(*scene_from_xml(xml));
    const double c = 0.5 * W - 0.5;  // the axis' pinhole image
    double sum = 0, m2 = 0;
    for (int y = 0; y < W; ++y)
      for (int x = 0; x < W; ++x) {
        const double v = im.at(1, x, y);
        sum += v;
        m2 += v * ((x - c) * (x - c) + (y - c) * (y - c));
      }
    return m2 / sum;
  };
  const double f = 0.5 * W / std::tan(0.5 * fov * kPi / 180);
  const double R = f * A * std::abs(1 / z - 1 / F);
  ASSERT_LT(R, 0.4 * W) << "the blur disk must fit in the image";
  const double pinhole_m2 = render_blur(0), lens_m2 = render_blur(A);
  std::printf("thinlens render: second moment %.4f (lens) - %.4f (pinhole) = %.4f px^2, R^2/2 = %.4f (R = %.3f px)\n",
              lens_m2, pinhole_m2, lens_m2 - pinhole_m2, 0.5 * R * R, R);
  EXPECT_NEAR(lens_m2 - pinhole_m2, 0.5 * R * R, 0.03 * 0.5 * R * R)
      << "R = " << R << " px; second moments " << lens_m2 << " (lens), " << pinhole_m2 << " (pinhole)";
}

// ---------------------------------------------------------------------------
// orthographic
// ---------------------------------------------------------------------------

constexpr int kOW = 60, kOH = 40;
constexpr double kScale = 1.5;

std::string ortho_xml(const std::string& square_shift, const std::string& film_params,
                      const std::string& integrator) {
  return R"(<scene version="3.0.0">
  <integrator type=")" + integrator + R"("/>
  <sensor type="orthographic">
    <transform name="to_world"><scale x=")" + num(kScale) + R"(" y=")" + num(kScale) + R"("/>
      <lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="64"/></sampler>
    <film type="hdrfilm"><integer name="width" value=")" + std::to_string(kOW) +
         R"("/><integer name="height" value=")" + std::to_string(kOH) + R"("/>)" + film_params + R"(
      <rfilter type="box"/></film>
  </sensor>
  <emitter type="constant"><rgb name="radiance" value="0.5"/></emitter>
  <shape type="rectangle">
    <transform name="to_world"><scale value="0.5"/><translate x=")" + square_shift + R"("/></transform>
  </shape>
</scene>)";
}

TEST(Orthographic, ParallelRaysFromTheDocumentedRegion) {
  const auto s = scene_from_xml(ortho_xml("0", "", "direct"));
  const Sensor& sensor = s->sensor();
  EXPECT_EQ(sensor.camera_model(), nullptr);
  EXPECT_FALSE(sensor.needs_lens_sample());
  // Looking down -z with y up: image right is world +x. The film's outer
  // corners are at x = -+kScale, y = +-kScale H/W, on the plane z = 5 - near.
  const double near = 0.01, hy = kScale * kOH / kOW;
  const struct {
    Vec2 pixel;
    Vec3 origin;
  } corners[] = {{Vec2(-0.5, -0.5), Vec3(-kScale, hy, 5 - near)},
                 {Vec2(kOW - 0.5, -0.5), Vec3(kScale, hy, 5 - near)},
                 {Vec2(kOW - 0.5, kOH - 0.5), Vec3(kScale, -hy, 5 - near)},
                 {Vec2(-0.5, kOH - 0.5), Vec3(-kScale, -hy, 5 - near)}};
  for (const auto& c : corners) {
    const auto r = sensor.ray_for_pixel(c.pixel);
    ASSERT_TRUE(r);
    EXPECT_LT((r->o - c.origin).norm(), 1e-12) << c.pixel.transpose() << ": " << r->o.transpose();
  }
  double worst_dir = 0, worst_pitch = 0;
  const double pitch = 2 * kScale / kOW;
  for (int y = 0; y < kOH; ++y)
    for (int x = 0; x < kOW; ++x) {
      const auto r = sensor.ray_for_pixel(Vec2(x, y));
      ASSERT_TRUE(r);
      worst_dir = std::max(worst_dir, (r->d - Vec3(0, 0, -1)).norm());
      const Vec3 expect(-kScale + (x + 0.5) * pitch, hy - (y + 0.5) * pitch, 5 - near);
      worst_pitch = std::max(worst_pitch, (r->o - expect).norm());
    }
  EXPECT_LT(worst_dir, 1e-15);
  EXPECT_LT(worst_pitch, 1e-12);
}

TEST(Orthographic, UnitSquareCoversItsAreaInPixels) {
  // Square pixels of pitch p = 2 kScale / W = 0.05 m: the unit square, its
  // edges on pixel boundaries, covers 1 / p^2 = 400 pixel centres.
  const auto s = scene_from_xml(ortho_xml("0", "", "direct"));
  const ImageBuffer aov = render_image(*s, make_aov().get());
  const int id = aov.channel("shape_id");
  int covered = 0;
  for (int y = 0; y < aov.height; ++y)
    for (int x = 0; x < aov.width; ++x) covered += aov.at(id, x, y) >= 0;
  const double pitch = 2 * kScale / kOW;
  std::printf("orthographic: unit square covers %d pixels (1 / pitch^2 = %.4f)\n", covered, 1.0 / (pitch * pitch));
  EXPECT_EQ(covered, static_cast<int>(std::lround(1.0 / (pitch * pitch))));
  // Depth is the distance from the sensor plane through to_world's origin.
  const int depth = aov.channel("depth");
  EXPECT_NEAR(aov.at(depth, kOW / 2, kOH / 2), 5.0, 1e-9);
}

TEST(PixelFormat, AlphaIsCoverageOnHitMissAndCutPixels) {
  // Shifted by half a pixel, the square's left and right edges halve a
  // column each: 19 x 20 pixels covered, 2 x 20 half covered, the rest empty.
  const double pitch = 2 * kScale / kOW;
  const auto s = scene_from_xml(ortho_xml(num(0.5 * pitch), R"(<string name="pixel_format" value="rgba"/>)", "direct"));
  const ImageBuffer im = render_image(*s);
  ASSERT_EQ(im.channels, (std::vector<std::string>{"R", "G", "B", "A"}));
  int full = 0, half = 0, empty = 0, other = 0;
  double total = 0;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) {
      const double a = im.at(3, x, y);
      total += a;
      if (a == 1) ++full;
      else if (a == 0) ++empty;
      else if (std::abs(a - 0.5) <= 1.0 / 64) ++half;
      else ++other;
    }
  std::printf("alpha: %d full, %d half, %d empty, %d other; sum %.4f (area / pitch^2 = %.4f)\n", full, half, empty,
              other, total, 1.0 / (pitch * pitch));
  EXPECT_EQ(full, 19 * 20);
  EXPECT_EQ(half, 2 * 20);
  EXPECT_EQ(empty, kOW * kOH - 21 * 20);
  EXPECT_EQ(other, 0);
  EXPECT_NEAR(total, 1.0 / (pitch * pitch), 20.0 / 64);
  // The colour channels are those of the rgb render, bit for bit.
  const auto rgb = scene_from_xml(ortho_xml(num(0.5 * pitch), "", "direct"));
  const ImageBuffer ref = render_image(*rgb);
  std::size_t differ = 0;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x)
      for (int c = 0; c < 3; ++c) differ += im.at(c, x, y) != ref.at(c, x, y);
  EXPECT_EQ(differ, 0u);
}

// ---------------------------------------------------------------------------
// hdrfilm: crop window and pixel formats
// ---------------------------------------------------------------------------

void expect_crop_is_window(const std::string& type, const std::string& params, const std::string& integrator) {
  const int ox = 7, oy = 5, cw = 20, ch = 13;
  const auto full = scene_from_xml(scene_xml(type, params, "", integrator));
  const auto crop = scene_from_xml(scene_xml(
      type, params,
      R"(<integer name="crop_offset_x" value=")" + std::to_string(ox) + R"("/><integer name="crop_offset_y" value=")" +
          std::to_string(oy) + R"("/><integer name="crop_width" value=")" + std::to_string(cw) +
          R"("/><integer name="crop_height" value=")" + std::to_string(ch) + R"("/>)",
      integrator));
  const ImageBuffer a = render_image(*full), b = render_image(*crop);
  ASSERT_EQ(b.width, cw);
  ASSERT_EQ(b.height, ch);
  ASSERT_EQ(a.channels, b.channels);
  std::size_t differ = 0;
  for (int y = 0; y < ch; ++y)
    for (int x = 0; x < cw; ++x)
      for (std::size_t c = 0; c < a.channels.size(); ++c)
        differ += a.at(static_cast<int>(c), x + ox, y + oy) != b.at(static_cast<int>(c), x, y);
  EXPECT_EQ(differ, 0u) << type << " " << integrator;
}

TEST(FilmCrop, CroppedRenderIsTheWindowOfTheFullRender) {
  expect_crop_is_window("perspective", "", "direct");
  expect_crop_is_window("perspective", "", "aov");
  expect_crop_is_window("thinlens", R"(<float name="aperture_radius" value="0.05"/>
    <float name="focus_distance" value="4"/>)", "path");
}

// Alpha is whether the camera ray hit, which the integrator's own first ray
// already knows: an rgba render traces no ray more than the rgb one and has
// the same colours.
TEST(PixelFormat, AlphaCostsNoExtraRay) {
  std::vector<ImageBuffer> alphas;
  for (const std::string integrator : {"direct", "path"}) {
    RenderOptions opts;
    opts.threads = 2;
    opts.progress = false;
    opts.quiet = true;
    const auto rgb_scene = scene_from_xml(scene_xml("perspective", "", "", integrator));
    const auto rgba_scene =
        scene_from_xml(scene_xml("perspective", "", R"(<string name="pixel_format" value="rgba"/>)", integrator));
    const RenderResult rgb = render_with(*rgb_scene, *rgb_scene->integrator, opts);
    const RenderResult rgba = render_with(*rgba_scene, *rgba_scene->integrator, opts);
    EXPECT_EQ(rgba.rays, rgb.rays) << integrator;
    ASSERT_EQ(rgba.image.channels.size(), 4u);
    std::size_t differ = 0, partial = 0;
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x) {
        for (int c = 0; c < 3; ++c) differ += rgba.image.at(c, x, y) != rgb.image.at(c, x, y);
        const double a = rgba.image.at(3, x, y);
        EXPECT_TRUE(a >= 0 && a <= 1) << a;
        partial += a > 0 && a < 1;
      }
    EXPECT_EQ(differ, 0u) << integrator;
    EXPECT_GT(partial, 0u) << integrator << ": the plane's edge leaves some pixels partly covered";
    alphas.push_back(rgba.image);
  }
  // Both integrators draw the same camera rays: alpha from any later bounce
  // than the camera ray's would tell them apart.
  std::size_t alpha_differ = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) alpha_differ += alphas[0].at(3, x, y) != alphas[1].at(3, x, y);
  EXPECT_EQ(alpha_differ, 0u);
}

TEST(PixelFormat, LuminanceAndXyzAreFunctionsOfTheRgbRender) {
  const auto render_as = [](const std::string& pf) {
    return render_image(*scene_from_xml(scene_xml("perspective", "", R"(<string name="pixel_format" value=")" + pf + R"("/>)")));
  };
  const ImageBuffer rgb = render_as("rgb"), Y = render_as("luminance"), YA = render_as("luminance_alpha"),
                    xyz = render_as("xyz"), xyza = render_as("xyza"), rgba = render_as("rgba");
  ASSERT_EQ(Y.channels, std::vector<std::string>{"Y"});
  ASSERT_EQ(YA.channels, (std::vector<std::string>{"Y", "A"}));
  ASSERT_EQ(xyz.channels, (std::vector<std::string>{"X", "Y", "Z"}));
  ASSERT_EQ(xyza.channels, (std::vector<std::string>{"X", "Y", "Z", "A"}));
  // IEC 61966-2-1: linear sRGB from XYZ (D65).
  const Mat3 xyz_to_rgb = (Mat3() << 3.2406, -1.5372, -0.4986, -0.9689, 1.8758, 0.0415, 0.0557, -0.2040, 1.0570).finished();
  double worst_y = 0, worst_rgb = 0, peak = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const Vec3 c(rgb.at(0, x, y), rgb.at(1, x, y), rgb.at(2, x, y));
      peak = std::max(peak, c.maxCoeff());
      const double lum = 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
      worst_y = std::max({worst_y, std::abs(Y.at(0, x, y) - lum), std::abs(YA.at(0, x, y) - lum),
                          std::abs(xyz.at(1, x, y) - lum)});
      const Vec3 back = xyz_to_rgb * Vec3(xyz.at(0, x, y), xyz.at(1, x, y), xyz.at(2, x, y));
      worst_rgb = std::max(worst_rgb, (back - c).cwiseAbs().maxCoeff());
      for (int k = 0; k < 3; ++k) EXPECT_EQ(xyza.at(k, x, y), xyz.at(k, x, y));
      EXPECT_EQ(YA.at(1, x, y), rgba.at(3, x, y));
      EXPECT_EQ(xyza.at(3, x, y), rgba.at(3, x, y));
    }
  std::printf("pixel formats: worst |Y - luminance| %.3g, worst |M^-1 XYZ - RGB| %.3g (peak %.3f)\n", worst_y,
              worst_rgb, peak);
  EXPECT_GT(peak, 0.05);
  EXPECT_LT(worst_y, 1e-15 * std::max(1.0, peak));
  // The two matrices are the standard's 4-digit roundings of each other's inverse.
  EXPECT_LT(worst_rgb, 1e-3 * peak);
}

// PNG holds Y (gray) or R, G, B, each with alpha; colour sRGB-encoded, alpha
// linear (8 bit); X, Y, Z only fit EXR.
TEST(PixelFormat, PngHoldsLuminanceAndAlpha) {
  const test::ScratchDir scratch("png_ya");
  const std::filesystem::path& dir = scratch.path();
  ImageBuffer ya;
  ya.resize(2, 1, {"Y", "A"});
  ya.at(0, 0, 0) = 0.2, ya.at(1, 0, 0) = 1.0;
  ya.at(0, 1, 0) = 1.0, ya.at(1, 1, 0) = 0.5;
  const std::filesystem::path png = dir / "ya.png";
  write_image(png, ya);
  const ImageBuffer back = read_image(png, true /* raw */);
  ASSERT_EQ(back.channels.size(), 2u);
  EXPECT_NEAR(back.at(0, 0, 0), std::round(255 * linear_to_srgb(0.2)) / 255, 1e-6);
  EXPECT_NEAR(back.at(1, 0, 0), 1.0, 1e-6);
  EXPECT_NEAR(back.at(1, 1, 0), 128.0 / 255, 1e-6);  // round(0.5 * 255): alpha is not encoded
  ImageBuffer xyz;
  xyz.resize(1, 1, {"X", "Y", "Z"});
  EXPECT_THROW(write_image(dir / "xyz.png", xyz), InputError);
}

// component_format float16: EXR samples are half floats (10 mantissa bits),
// finite values clamped to half's largest, 65504. 1/3 lies in [1/4, 1/2),
// where halves are 2^-12 apart: it is stored as round(4096 / 3) / 4096.
TEST(PixelFormat, Float16ExrHoldsHalfFloatsClampedToTheirRange) {
  EXPECT_TRUE(scene_from_xml(scene_xml("perspective", "", R"(<string name="component_format" value="float16"/>)"))
                  ->sensor()
                  .film.exr_half);
  EXPECT_FALSE(scene_from_xml(scene_xml("perspective", ""))->sensor().film.exr_half);
  ImageBuffer im;
  im.resize(4, 1, {"R", "G", "B"});
  const double values[4] = {1.0 / 3.0, 0.5, 1e6, -2e5};
  for (int x = 0; x < 4; ++x)
    for (int c = 0; c < 3; ++c) im.at(c, x, 0) = values[x];
  const test::ScratchDir scratch("exr_half");
  const std::filesystem::path exr = scratch.path() / "half.exr";
  write_image(exr, im, true);
  const ImageBuffer half = read_image(exr);
  write_image(exr, im, false);
  const ImageBuffer full = read_image(exr);
  EXPECT_EQ(half.at(0, 0, 0), std::round(4096.0 / 3.0) / 4096.0);
  EXPECT_EQ(half.at(1, 1, 0), 0.5);
  EXPECT_EQ(half.at(2, 2, 0), 65504.0);
  EXPECT_EQ(half.at(0, 3, 0), -65504.0);
  EXPECT_EQ(full.at(0, 0, 0), static_cast<double>(static_cast<float>(1.0 / 3.0)));
  EXPECT_EQ(full.at(2, 2, 0), 1e6);
}

TEST(FilmCrop, RefusesAWindowOutsideTheFilm) {
  const std::string xml = scene_xml("perspective", "", R"(<integer name="crop_offset_x" value="40"/><integer name="crop_width" value="9"/>)");
  try {
    scene_from_xml(xml);
    FAIL() << "expected an InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("crop_width"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace lfsim::render
