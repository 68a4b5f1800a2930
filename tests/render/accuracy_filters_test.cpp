// The blackmanharris pixel filter (render/src/filters/blackmanharris.cpp):
// its samples follow the analytic 4-term Blackman-Harris window on
// [-radius, radius], a constant scene renders the constant, and a rendered
// step edge has the window's integral as its profile. And the apriltag
// shape's texture lookups (exact, nearest, bilinear).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "lfsim/core/error.h"
#include "lfsim/render/base/filter.h"
#include "lfsim/render/renderer.h"
#include "lfsim/render/scene.h"
#include "lfsim/scenes/loader.h"

#include "xml_number.h"

namespace lfsim::render {
namespace {

using test::num;

constexpr double kPi = 3.14159265358979323846;

// The window as published (Harris 1978, 4-term, -92 dB), on [-r, r].
double window(double x, double r) {
  if (std::abs(x) > r) return 0;
  const double t = 2 * kPi * (x / (2 * r) + 0.5);
  return 0.35875 - 0.48829 * std::cos(t) + 0.14128 * std::cos(2 * t) - 0.01168 * std::cos(3 * t);
}

// Its integral from -r to x by composite Simpson (independent of the
// plugin's closed-form CDF), normalised by the integral over [-r, r].
double window_cdf(double x, double r) {
  const auto integral = [r](double b) {
    const int n = 1000;
    const double a = -r, h = (b - a) / n;
    double s = window(a, r) + window(b, r);
    for (int i = 1; i < n; ++i) s += (i % 2 ? 4 : 2) * window(a + i * h, r);
    return s * h / 3;
  };
  if (x <= -r) return 0;
  if (x >= r) return 1;
  return integral(x) / integral(r);
}

std::unique_ptr<Scene> scene_from_xml(const std::string& xml) {
  const scenes::NodePtr root = scenes::load_scene_string(xml, LFSIM_TEST_DATA);
  return build_scene(*root, SceneOptions{});
}

ImageBuffer render_image(const Scene& scene) {
  RenderOptions opts;
  opts.threads = 2;
  opts.progress = false;
  opts.quiet = true;
  return render_with(scene, *scene.integrator, opts).image;
}

// An orthographic W x H film of pitch p = 2 scale / W looking down -z at a
// constant environment of radiance 1; with `edge_x`, a black half-plane
// x > edge_x at z = 0 covers the right part of the view.
std::string scene_xml(const std::string& rfilter, int spp, int W, int H, double scale, const double* edge_x) {
  std::string xml = R"(<scene version="3.0.0">
  <integrator type="direct"/>
  <sensor type="orthographic">
    <transform name="to_world"><scale x=")" + num(scale) + R"(" y=")" + num(scale) + R"("/>
      <lookat origin="0, 0, 5" target="0, 0, 0" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value=")" + std::to_string(spp) + R"("/></sampler>
    <film type="hdrfilm"><integer name="width" value=")" + std::to_string(W) + R"("/><integer name="height" value=")" +
                    std::to_string(H) + R"("/>)" + rfilter + R"(</film>
  </sensor>
  <emitter type="constant"><rgb name="radiance" value="1"/></emitter>
)";
  if (edge_x)
    xml += R"(  <shape type="rectangle">
    <transform name="to_world"><scale x="10" y="10"/><translate x=")" + num(*edge_x + 10) + R"("/></transform>
    <bsdf type="diffuse"><rgb name="reflectance" value="0"/></bsdf>
  </shape>
)";
  return xml + "</scene>";
}

TEST(BlackmanHarrisFilter, SamplesFollowTheAnalyticWindow) {
  for (const double r : {1.5, 0.75, 2.5}) {
    const std::string rf = R"(<rfilter type="blackmanharris"><float name="radius" value=")" + num(r) + R"("/></rfilter>)";
    const auto s = scene_from_xml(scene_xml(rf, 1, 4, 4, 1.0, nullptr));
    const Filter& f = *s->sensor().film.filter;
    EXPECT_EQ(f.name(), "blackmanharris");
    EXPECT_EQ(f.radius(), r);
    // sample() is the inverse CDF of the window: the analytic CDF at the
    // sample returns u, and the support is [-r, r], symmetric.
    double worst = 0;
    for (int i = 0; i <= 1000; ++i) {
      const double u = (i + 0.5) / 1001.5;
      const Vec2 x = f.sample(Vec2(u, 1 - u));
      ASSERT_LE(std::abs(x.x()), r);
      EXPECT_NEAR(x.y(), -x.x(), 1e-12) << "u = " << u;
      worst = std::max(worst, std::abs(window_cdf(x.x(), r) - u));
    }
    std::printf("blackmanharris r = %.2f: worst |CDF(sample(u)) - u| = %.2e\n", r, worst);
    EXPECT_LT(worst, 1e-9);
  }
  // The default radius is Cycles' default filter width.
  const auto s = scene_from_xml(scene_xml(R"(<rfilter type="blackmanharris"/>)", 1, 4, 4, 1.0, nullptr));
  EXPECT_EQ(s->sensor().film.filter->radius(), 1.5);
  // The window's area is 2 r a0 (the cosine terms integrate to zero).
  double area = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) area += window(-1.5 + (i + 0.5) * 3.0 / n, 1.5) * 3.0 / n;
  EXPECT_NEAR(area, 3.0 * 0.35875, 1e-9);
}

TEST(BlackmanHarrisFilter, ConstantSceneRendersTheConstant) {
  const auto s = scene_from_xml(scene_xml(R"(<rfilter type="blackmanharris"/>)", 16, 24, 16, 1.0, nullptr));
  const ImageBuffer im = render_image(*s);
  double lo = 1e300, hi = -1e300;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x)
      for (int c = 0; c < 3; ++c) lo = std::min(lo, im.at(c, x, y)), hi = std::max(hi, im.at(c, x, y));
  std::printf("blackmanharris, constant radiance 1: pixels in [%.9f, %.9f]\n", lo, hi);
  EXPECT_NEAR(lo, 1.0, 1e-6);
  EXPECT_NEAR(hi, 1.0, 1e-6);
}

TEST(BlackmanHarrisFilter, StepEdgeProfileIsTheWindowIntegral) {
  // Pixel j's centre is at x = -scale + (j + 1/2) p; a sample offset by dx
  // pixels sees the black half-plane when it lands beyond edge_x, so the
  // pixel's value is P(dx < (edge_x - x_j) / p) = CDF(d_j).
  const int W = 24, H = 4;
  const double scale = 1.2, p = 2 * scale / W;
  const double edge_x = 0.3 * p;  // off both pixel centres and boundaries
  const std::string rf = R"(<rfilter type="blackmanharris"/>)";
  const ImageBuffer im = render_image(*scene_from_xml(scene_xml(rf, 1024, W, H, scale, &edge_x)));
  double worst = 0, worst_half = 0;
  int transition = 0;
  for (int j = 0; j < W; ++j) {
    const double d = (edge_x - (-scale + (j + 0.5) * p)) / p;
    double v = 0;
    for (int y = 0; y < H; ++y) v += im.at(1, j, y) / H;
    const double expect = window_cdf(d, 1.5);
    if (expect > 0 && expect < 1) ++transition;
    worst = std::max(worst, std::abs(v - expect));
    // Reading the radius as Cycles' full width (a window on [-0.75, 0.75])
    // gives a visibly different profile.
    worst_half = std::max(worst_half, std::abs(v - window_cdf(d, 0.75)));
  }
  std::printf("blackmanharris step edge: %d pixels in the transition, worst |value - CDF| = %.4f "
              "(against the window on [-0.75, 0.75]: %.4f)\n",
              transition, worst, worst_half);
  EXPECT_EQ(transition, 3);
  EXPECT_LT(worst, 0.01);
  EXPECT_GT(worst_half, 0.05);
}

TEST(BlackmanHarrisFilter, RadiusOutOfRangeIsRefused) {
  for (const char* r : {"0", "-1", "9"}) {
    const std::string rf = std::string(R"(<rfilter type="blackmanharris"><float name="radius" value=")") + r +
                           R"("/></rfilter>)";
    EXPECT_THROW(scene_from_xml(scene_xml(rf, 1, 4, 4, 1.0, nullptr)), InputError) << r;
  }
}

// One tag36h11 tag filling most of a 40 x 40 orthographic view, lit by a
// constant environment, gaussian pixel filter (point lookups, no footprints).
std::string tag_xml(const std::string& texture_params) {
  return R"(<scene version="3.0.0">
  <integrator type="direct"/>
  <sensor type="orthographic">
    <transform name="to_world"><scale x="0.07" y="0.07"/><lookat origin="0, 0, -1" target="0, 0, 0" up="0, -1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="4"/></sampler>
    <film type="hdrfilm"><integer name="width" value="40"/><integer name="height" value="40"/><rfilter type="gaussian"/></film>
  </sensor>
  <emitter type="constant"><rgb name="radiance" value="1"/></emitter>
  <shape type="apriltag"><integer name="id" value="3"/><float name="size" value="0.1"/>)" +
         texture_params + R"(</shape>
</scene>)";
}

TEST(AprilTagTexture, NearestTexelsEqualTheExactPatternAndBilinearBlursIt) {
  const ImageBuffer exact = render_image(*scene_from_xml(tag_xml("")));
  // Texels nest in cells: a nearest lookup returns the cell's value at every point.
  const ImageBuffer nearest =
      render_image(*scene_from_xml(tag_xml(R"(<string name="texture" value="nearest"/><integer name="texels_per_cell" value="3"/>)")));
  const ImageBuffer bilinear = render_image(*scene_from_xml(tag_xml(R"(<string name="texture" value="bilinear"/>)")));
  double diff_nearest = 0, diff_bilinear = 0, lo = 1e300, hi = -1e300;
  for (int y = 0; y < 40; ++y)
    for (int x = 0; x < 40; ++x) {
      diff_nearest = std::max(diff_nearest, std::abs(nearest.at(1, x, y) - exact.at(1, x, y)));
      diff_bilinear = std::max(diff_bilinear, std::abs(bilinear.at(1, x, y) - exact.at(1, x, y)));
      lo = std::min(lo, bilinear.at(1, x, y)), hi = std::max(hi, bilinear.at(1, x, y));
    }
  std::printf("tag texture: nearest - exact %.3g, bilinear - exact up to %.3f, bilinear in [%.3f, %.3f]\n",
              diff_nearest, diff_bilinear, lo, hi);
  EXPECT_EQ(diff_nearest, 0.0);
  EXPECT_GT(diff_bilinear, 0.005);  // the blur of a quarter cell shows at the edges
}

TEST(AprilTagTexture, UnknownLookupOrTexelCountIsRefused) {
  EXPECT_THROW(scene_from_xml(tag_xml(R"(<string name="texture" value="cubic"/>)")), InputError);
  EXPECT_THROW(scene_from_xml(tag_xml(R"(<integer name="texels_per_cell" value="0"/>)")), InputError);
  EXPECT_THROW(scene_from_xml(tag_xml(R"(<integer name="texels_per_cell" value="65"/>)")), InputError);
}

}  // namespace
}  // namespace lfsim::render
