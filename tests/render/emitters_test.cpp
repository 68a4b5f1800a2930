// The spot, directional and envmap emitters: closed-form irradiance on
// diffuse planes, Mitsuba 3's spot falloff and envmap mapping (written here
// from Mitsuba's documented formulas, not taken from the plugin), and the
// envmap's sampling density (normalisation, proportionality to luminance,
// chi-square of its samples).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <random>
#include <string>
#include <vector>


#include "lfsim/core/error.h"
#include "lfsim/render/image_io.h"
#include "lfsim/render/integrators.h"
#include "lfsim/render/renderer.h"
#include "lfsim/render/scene.h"
#include "lfsim/scenes/loader.h"

#include "scratch_dir.h"
#include "xml_number.h"

namespace lfsim::render {
namespace {

namespace fs = std::filesystem;

std::unique_ptr<Scene> make_scene(const std::string& xml) {
  return build_scene(*scenes::load_scene_string(xml, fs::temp_directory_path()), SceneOptions{});
}

RenderOptions quiet() {
  RenderOptions o;
  o.progress = false;
  o.quiet = true;
  return o;
}

using test::num;

std::string matrix_xml(const Mat4& m) {
  std::string s = "<matrix value=\"";
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) s += num(m(r, c)) + (r == 3 && c == 3 ? "" : " ");
  return s + "\"/>";
}

// Any right-handed frame (t1, t2, n).
Mat3 frame(const Vec3& n) {
  const Vec3 a = std::abs(n.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY();
  const Vec3 t1 = a.cross(n).normalized(), t2 = n.cross(t1);
  Mat3 m;
  m << t1, t2, n;
  return m;
}

// A diffuse square (reflectance rho, 2 x 2 m) through the origin facing n,
// seen head-on by a narrow OpenCV camera 1 m in front of it.
std::string plane_and_camera(const Vec3& n, double rho, int w, int h, int spp) {
  Mat4 plane = Mat4::Identity();
  plane.topLeftCorner<3, 3>() = frame(n);
  Mat4 cam = Mat4::Identity();  // OpenCV axes: z looks along -n
  const Mat3 f = frame(-n);
  cam.topLeftCorner<3, 3>() = f;
  cam.topRightCorner<3, 1>() = n;
  return "<sensor type=\"opencv\"><float name=\"fx\" value=\"40\"/><float name=\"fy\" value=\"40\"/>"
         "<transform name=\"to_world\">" + matrix_xml(cam) + "</transform>"
         "<sampler type=\"independent\"><integer name=\"sample_count\" value=\"" + std::to_string(spp) +
         "\"/></sampler><film type=\"hdrfilm\"><integer name=\"width\" value=\"" + std::to_string(w) +
         "\"/><integer name=\"height\" value=\"" + std::to_string(h) + "\"/><rfilter type=\"box\"/></film></sensor>"
         "<shape type=\"rectangle\"><transform name=\"to_world\">" + matrix_xml(plane) + "</transform>"
         "<bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"" + num(rho) + "\"/></bsdf></shape>";
}

struct Stats {
  double mean = 0, stderr_mean = 0, max_abs_dev = 0;
};
Stats stats(const ImageBuffer& img) {
  std::vector<double> v;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) v.push_back((img.at(0, x, y) + img.at(1, x, y) + img.at(2, x, y)) / 3);
  Stats s;
  for (double x : v) s.mean += x;
  s.mean /= v.size();
  double ss = 0;
  for (double x : v) ss += (x - s.mean) * (x - s.mean), s.max_abs_dev = std::max(s.max_abs_dev, std::abs(x - s.mean));
  s.stderr_mean = std::sqrt(ss / (v.size() - 1) / v.size());
  return s;
}

// Mean within 4 standard errors and within tol of expected; the standard
// error must resolve tol.
void expect_mean(const std::string& what, const Stats& s, double expected, double tol) {
  std::printf("[emitters] %-46s mean %.6f expected %.6f (%+.2e, stderr %.1e)\n", what.c_str(), s.mean, expected,
              s.mean - expected, s.stderr_mean);
  EXPECT_LE(std::abs(s.mean - expected), 4 * s.stderr_mean + 1e-12) << what;
  EXPECT_LE(std::abs(s.mean - expected), tol) << what << ": " << num(s.mean) << " vs " << num(expected);
  EXPECT_LE(4 * s.stderr_mean, tol) << what << ": too noisy for the tolerance";
}

// ---------------------------------------------------------------------------
// directional: radiance rho / pi * E * cos(theta), exactly (no sampling noise
// from a delta light; BSDF-sampled rays escape to nothing).

TEST(EmittersDirectional, DiffusePlaneHasLambertRadiance) {
  constexpr double kE = 2.0, kRho = 0.6, kTheta = 35 * kPi / 180;
  const Vec3 travel(std::sin(kTheta), 0.2, -std::cos(kTheta));  // y component: not in a symmetry plane
  const double cos_theta = -travel.normalized().z();
  const std::string light = "<emitter type=\"directional\"><vector name=\"direction\" x=\"" + num(travel.x()) +
                            "\" y=\"" + num(travel.y()) + "\" z=\"" + num(travel.z()) +
                            "\"/><rgb name=\"irradiance\" value=\"" + num(kE) + "\"/></emitter>";
  auto scene = make_scene("<scene version=\"3.0.0\">" + plane_and_camera(Vec3::UnitZ(), kRho, 6, 6, 4) + light +
                          "</scene>");
  const double expected = kRho / kPi * kE * cos_theta;
  for (const auto& integrator : {make_direct(DirectParams{}), make_path(PathParams{})}) {
    const Stats s = stats(render_with(*scene, *integrator, quiet()).image);
    std::printf("[emitters] directional %-6s %.9f vs rho/pi E cos = %.9f\n", integrator->name().c_str(), s.mean,
                expected);
    EXPECT_NEAR(s.mean, expected, 1e-9 * expected) << integrator->name();
    EXPECT_LE(s.max_abs_dev, 1e-9) << integrator->name();
  }
  // Light arriving from behind the plane leaves its front black; to_world's
  // +z is the direction of travel.
  auto behind = make_scene("<scene version=\"3.0.0\">" + plane_and_camera(Vec3::UnitZ(), kRho, 4, 4, 4) +
                           "<emitter type=\"directional\"><transform name=\"to_world\"><rotate x=\"1\" angle=\"-20\"/>"
                           "</transform></emitter></scene>");
  EXPECT_EQ(stats(render_with(*behind, *make_direct(DirectParams{}), quiet()).image).mean, 0.0);
  auto front = make_scene("<scene version=\"3.0.0\">" + plane_and_camera(Vec3::UnitZ(), kRho, 4, 4, 4) +
                          "<emitter type=\"directional\"><transform name=\"to_world\"><rotate x=\"1\" angle=\"160\"/>"
                          "</transform></emitter></scene>");
  EXPECT_NEAR(stats(render_with(*front, *make_direct(DirectParams{}), quiet()).image).mean,
              kRho / kPi * std::cos(20 * kPi / 180), 1e-9);
}

// ---------------------------------------------------------------------------
// spot: Mitsuba 3's falloff, 1 within beam_width, (cutoff - theta) /
// (cutoff - beam_width) up to cutoff_angle, 0 beyond; intensity / d^2.

TEST(EmittersSpot, FalloffMatchesMitsuba) {
  constexpr double kI = 8, kDist = 2;
  const std::string floor = "<shape type=\"rectangle\"/>";
  const std::string cam =
      "<sensor type=\"perspective\"><film type=\"hdrfilm\"><integer name=\"width\" value=\"2\"/>"
      "<integer name=\"height\" value=\"2\"/></film></sensor>";
  // Light at (0, 2, 0) shining down -y.
  const auto spot = [&](const std::string& angles) {
    return make_scene("<scene version=\"3.0.0\">" + cam + floor + "<emitter type=\"spot\"><rgb name=\"intensity\" value=\"" +
                      num(kI) + "\"/>" + angles +
                      "<transform name=\"to_world\"><lookat origin=\"0, 2, 0\" target=\"0, 0, 0\" up=\"0, 0, 1\"/>"
                      "</transform></emitter></scene>");
  };
  struct Case {
    std::string angles;
    double theta_deg, falloff;
  };
  const std::vector<Case> cases = {
      {"<float name=\"cutoff_angle\" value=\"30\"/><float name=\"beam_width\" value=\"20\"/>", 0, 1.0},
      {"<float name=\"cutoff_angle\" value=\"30\"/><float name=\"beam_width\" value=\"20\"/>", 12, 1.0},
      {"<float name=\"cutoff_angle\" value=\"30\"/><float name=\"beam_width\" value=\"20\"/>", 25, 0.5},
      {"<float name=\"cutoff_angle\" value=\"30\"/><float name=\"beam_width\" value=\"20\"/>", 29, 0.1},
      {"<float name=\"cutoff_angle\" value=\"30\"/><float name=\"beam_width\" value=\"20\"/>", 31, 0.0},
      {"<float name=\"cutoff_angle\" value=\"30\"/><float name=\"beam_width\" value=\"20\"/>", 120, 0.0},
      {"", 14, 1.0},   // defaults: cutoff 20, beam 15
      {"", 16, 0.8},   // (20 - 16) / 5
      {"", 20.5, 0.0},
  };
  for (const Case& c : cases) {
    auto scene = spot(c.angles);
    const Emitter& e = *scene->emitters().at(0);
    for (double azimuth : {0.0, 1.0, 2.5}) {
      const double t = c.theta_deg * kPi / 180;
      const Vec3 offset(std::sin(t) * std::cos(azimuth), -std::cos(t), std::sin(t) * std::sin(azimuth));
      const Vec3 ref = Vec3(0, 2, 0) + kDist * offset;
      const auto s = e.sample(ref, Vec2(0.3, 0.7));
      const double expected = kI * c.falloff / (kDist * kDist);
      const double got = s ? s->radiance[0] : 0.0;
      EXPECT_NEAR(got, expected, 1e-9) << "theta " << c.theta_deg << " azimuth " << azimuth;
      if (s) {
        EXPECT_TRUE(s->delta);
        EXPECT_NEAR((s->wo + offset).norm(), 0.0, 1e-12);
        EXPECT_NEAR(s->dist, kDist, 1e-12);
      }
    }
  }
}

// A projected texture (Mitsuba 3's spot 'texture'): the intensity times the
// texture at uv = 0.5 + 0.5 (x, y) / (z tan cutoff) of the local direction.
// The checkerboard is stretched and shifted by to_uv (u, v) -> (4 u + 0.1,
// 2 v), so its cells are uneven in the cone: swapped axes, flipped signs or
// the tangent of another angle each send one of the probes below to the
// other colour. Its colour is color0 where frac(u') > 0.5 equals
// frac(v') > 0.5, worked out per probe. beam_width = cutoff_angle: every
// probe inside the cone has full intensity.
TEST(EmittersSpot, ProjectedTextureIsLookedUpByTheConesUv) {
  constexpr double kI = 8, kDist = 2, kCutoffDeg = 30;
  const Color c0(0.9, 0.2, 0.1), c1(0.1, 0.3, 0.8);
  auto scene = make_scene(
      "<scene version=\"3.0.0\"><sensor type=\"perspective\"><film type=\"hdrfilm\"><integer name=\"width\" value=\"2\"/>"
      "<integer name=\"height\" value=\"2\"/></film></sensor><shape type=\"rectangle\"/>"
      "<emitter type=\"spot\"><rgb name=\"intensity\" value=\"" + num(kI) + "\"/><float name=\"cutoff_angle\" value=\"" +
      num(kCutoffDeg) + "\"/><float name=\"beam_width\" value=\"" + num(kCutoffDeg) +
      "\"/><texture type=\"checkerboard\" name=\"texture\"><rgb name=\"color0\" value=\"0.9, 0.2, 0.1\"/>"
      "<rgb name=\"color1\" value=\"0.1, 0.3, 0.8\"/><transform name=\"to_uv\"><scale x=\"4\" y=\"2\"/>"
      "<translate x=\"0.1\"/></transform></texture></emitter></scene>");
  const Emitter& e = *scene->emitters().at(0);
  const double t = std::tan(kCutoffDeg * kPi / 180);
  struct Case {
    double a, b;  // local direction (a t, b t, 1): uv = (0.5 + 0.5 a, 0.5 + 0.5 b)
    Color tex;
  };
  const std::vector<Case> cases = {
      {-0.7, -0.2, c0},  // uv (0.15, 0.40) -> (0.7, 0.8): both fractions above 0.5
      {-0.5, -0.3, c1},  // uv (0.25, 0.35) -> (1.1, 0.7): 0.1 below, 0.7 above
      {-0.7, 0.1, c1},   // uv (0.15, 0.55) -> (0.7, 1.1)
      {0.6, 0.1, c0},    // uv (0.80, 0.55) -> (3.3, 1.1): both below
  };
  for (const Case& c : cases) {
    const Vec3 local = Vec3(c.a * t, c.b * t, 1.0).normalized();
    const Vec3 ref = kDist * local;  // the light sits at the origin, shining along +z
    const auto s = e.sample(ref, Vec2(0.5, 0.5));
    ASSERT_TRUE(s.has_value()) << c.a << ", " << c.b;
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(s->radiance[k], kI * c.tex[k] / (kDist * kDist), 1e-12) << c.a << ", " << c.b << " channel " << k;
  }
}

TEST(EmittersSpot, LightsTheFloorBelowItWithIOverH2) {
  constexpr double kI = 5, kH = 1.5, kRho = 0.5;
  // Camera looking straight down (+z up) at the floor below the light; a
  // narrow view (fx = 40, 4 px: +-0.05 rad) so cos^3 stays within 4e-3.
  Mat4 cam = Mat4::Identity();
  cam.topLeftCorner<3, 3>() = frame(-Vec3::UnitZ());
  cam.topRightCorner<3, 1>() = Vec3(0, 0, 0.5);
  const std::string xml =
      "<scene version=\"3.0.0\"><sensor type=\"opencv\"><float name=\"fx\" value=\"40\"/><float name=\"fy\" value=\"40\"/>"
      "<transform name=\"to_world\">" + matrix_xml(cam) + "</transform>"
      "<sampler type=\"independent\"><integer name=\"sample_count\" value=\"4\"/></sampler>"
      "<film type=\"hdrfilm\"><integer name=\"width\" value=\"4\"/><integer name=\"height\" value=\"4\"/></film></sensor>"
      "<shape type=\"rectangle\"><bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"" + num(kRho) + "\"/></bsdf></shape>"
      "<emitter type=\"spot\"><rgb name=\"intensity\" value=\"" + num(kI) + "\"/><transform name=\"to_world\">"
      "<lookat origin=\"0, 0, " + num(kH) + "\" target=\"0, 0, 0\" up=\"0, 1, 0\"/></transform></emitter></scene>";
  auto scene = make_scene(xml);
  const Stats s = stats(render_with(*scene, *make_direct(DirectParams{}), quiet()).image);
  const double expected = kRho / kPi * kI / (kH * kH);
  std::printf("[emitters] spot floor %.6f vs rho/pi I/h^2 = %.6f\n", s.mean, expected);
  EXPECT_NEAR(s.mean, expected, 4e-3 * expected);
}

// ---------------------------------------------------------------------------
// envmap. Mitsuba 3's mapping, from its documentation and envmap.cpp:
// d = (sin phi sin theta, cos theta, -cos phi sin theta), phi = 2 pi u,
// theta = pi v; pixel column i at u = (i + 1/2) / W, row j at v = j / (H - 1).

Vec3 mitsuba_dir(double u, double v) {
  const double phi = 2 * kPi * u, theta = kPi * v;
  return Vec3(std::sin(phi) * std::sin(theta), std::cos(theta), -std::cos(phi) * std::sin(theta));
}

class EnvFile {
 public:
  EnvFile(int w, int h, const std::vector<Color>& px) : dir_("envmap"), path_(dir_.path() / "envmap.exr") {
    ImageBuffer img;
    img.resize(w, h, {"R", "G", "B"});
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        for (int c = 0; c < 3; ++c) img.at(c, x, y) = px[static_cast<std::size_t>(y) * w + x][c];
    write_image(path_, img);
  }
  std::string xml(const std::string& extra = "") const {
    return "<emitter type=\"envmap\"><string name=\"filename\" value=\"" + path_.string() + "\"/>" + extra +
           "</emitter>";
  }

 private:
  test::ScratchDir dir_;  // removed with the file
  fs::path path_;
};

TEST(EmittersEnvmap, ConstantMapRendersLikeConstant) {
  constexpr double kL = 0.75, kRho = 0.5;  // 0.75: exact in the EXR's float
  const EnvFile env(8, 5, std::vector<Color>(40, Color::Constant(kL)));
  const std::string plane = plane_and_camera(Vec3(0.3, -0.2, 1).normalized(), kRho, 16, 16, 64);
  auto with_env = make_scene("<scene version=\"3.0.0\">" + plane + env.xml() + "</scene>");
  auto with_const = make_scene("<scene version=\"3.0.0\">" + plane +
                               "<emitter type=\"constant\"><rgb name=\"radiance\" value=\"" + num(kL) +
                               "\"/></emitter></scene>");
  // A constant map's pdf is uniform: 1 / (4 pi), as constant's.
  EXPECT_NEAR(with_env->environment()->pdf_direction(Vec3(0.2, 0.9, -0.1).normalized()), 1 / (4 * kPi), 1e-12);
  EXPECT_NEAR(with_env->environment()->eval_environment(Vec3(-0.5, -0.3, 0.8).normalized())[1], kL, 1e-12);
  // A one-sided diffuse plane under a uniform sky of radiance L: rho L.
  for (const auto& integrator : {make_direct(DirectParams{}), make_path(PathParams{})}) {
    const Stats a = stats(render_with(*with_env, *integrator, quiet()).image);
    const Stats b = stats(render_with(*with_const, *integrator, quiet()).image);
    expect_mean("envmap const " + integrator->name(), a, kRho * kL, 0.01);
    expect_mean("constant " + integrator->name(), b, kRho * kL, 0.01);
    EXPECT_LE(std::abs(a.mean - b.mean), 4 * std::hypot(a.stderr_mean, b.stderr_mean)) << integrator->name();
  }
}

// A 16 x 9 map with a smooth pattern, a bright patch and a black region.
std::vector<Color> pattern(int w, int h) {
  std::vector<Color> px(static_cast<std::size_t>(w) * h);
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) {
      Color c(0.2 + 0.1 * i, 0.5 + 0.3 * std::sin(i + j), 0.1 * j);
      if (i >= 3 && i <= 4 && j >= 2 && j <= 3) c *= 20;
      if (i >= 10 && i <= 13 && j >= 5) c = Color::Zero();
      px[static_cast<std::size_t>(j) * w + i] = c;
    }
  return px;
}

TEST(EmittersEnvmap, EvalFollowsMitsubaMapping) {
  constexpr int kW = 16, kH = 9;
  const std::vector<Color> px = pattern(kW, kH);
  const EnvFile env(kW, kH, px);
  auto scene = make_scene("<scene version=\"3.0.0\">" + plane_and_camera(Vec3::UnitZ(), 0.5, 2, 2, 1) +
                          env.xml("<float name=\"scale\" value=\"2\"/>") + "</scene>");
  const Emitter& e = *scene->environment();
  double worst = 0;
  for (int j = 1; j + 1 < kH; ++j)  // rows 0 and H - 1 are the poles, where u is undefined
    for (int i = 0; i < kW; ++i) {
      const Color got = e.eval_environment(mitsuba_dir((i + 0.5) / kW, static_cast<double>(j) / (kH - 1)));
      const Color want = 2 * px[static_cast<std::size_t>(j) * kW + i].cast<float>().cast<double>();
      worst = std::max(worst, (got - want).abs().maxCoeff());
    }
  EXPECT_LT(worst, 1e-5);  // direction -> (u, v) round trip in double: ~1e-8 bilinear weights on values up to 24
  // Half-way between two columns, on a row: the average (bilinear); the
  // seam between the last and the first column is periodic.
  const Color mid = e.eval_environment(mitsuba_dir(1.0 / kW, 2.0 / (kH - 1)));
  const Color avg = px[2 * kW + 0].cast<float>().cast<double>() + px[2 * kW + 1].cast<float>().cast<double>();
  EXPECT_LT((mid - avg).abs().maxCoeff(), 1e-6);
  const Color seam = e.eval_environment(mitsuba_dir(0.0, 4.0 / (kH - 1)));
  const Color seam_avg = px[4 * kW + 0].cast<float>().cast<double>() + px[4 * kW + kW - 1].cast<float>().cast<double>();
  EXPECT_LT((seam - seam_avg).abs().maxCoeff(), 1e-6);
  // to_world rotates the map: a rotation of 90 degrees about +y takes the
  // map's -z (u = 0) to world -x.
  auto rotated = make_scene("<scene version=\"3.0.0\">" + plane_and_camera(Vec3::UnitZ(), 0.5, 2, 2, 1) +
                            env.xml("<transform name=\"to_world\"><rotate y=\"1\" angle=\"90\"/></transform>") +
                            "</scene>");
  for (const Vec3& d : {Vec3(0.3, 0.4, -0.8).normalized(), Vec3(-0.9, -0.1, 0.2).normalized()}) {
    const Vec3 world = Eigen::AngleAxisd(kPi / 2, Vec3::UnitY()) * d;
    EXPECT_LT((rotated->environment()->eval_environment(world) - 0.5 * e.eval_environment(d)).abs().maxCoeff(), 1e-9);
  }
}

TEST(EmittersEnvmap, SamplingDensityIsNormalisedProportionalToLuminanceAndMatchesItsSamples) {
  constexpr int kW = 16, kH = 9;
  const std::vector<Color> px = pattern(kW, kH);
  const EnvFile env(kW, kH, px);
  auto scene = make_scene("<scene version=\"3.0.0\">" + plane_and_camera(Vec3::UnitZ(), 0.5, 2, 2, 1) +
                          env.xml("<transform name=\"to_world\"><rotate x=\"1\" y=\"1\" angle=\"40\"/></transform>") +
                          "</scene>");
  const Emitter& e = *scene->environment();
  const Mat3 R = Eigen::AngleAxisd(40 * kPi / 180, Vec3(1, 1, 0).normalized()).toRotationMatrix();
  const auto lum = [&](int i, int j) {
    return luminance(px[static_cast<std::size_t>(j) * kW + (i % kW)].cast<float>().cast<double>());
  };

  // 1. The pdf integrates to 1 over the sphere (midpoint rule in theta, phi).
  {
    const int nt = 900, np = 1800;
    double sum = 0;
    for (int a = 0; a < nt; ++a) {
      const double theta = kPi * (a + 0.5) / nt;
      for (int b = 0; b < np; ++b) {
        const double phi = 2 * kPi * (b + 0.5) / np;
        const Vec3 d(std::sin(theta) * std::cos(phi), std::sin(theta) * std::sin(phi), std::cos(theta));
        sum += e.pdf_direction(d) * std::sin(theta) * (kPi / nt) * (2 * kPi / np);
      }
    }
    std::printf("[emitters] envmap: integral of pdf over the sphere %.6f\n", sum);
    EXPECT_NEAR(sum, 1.0, 2e-3);
  }

  // 2. The pdf is the cell's mean corner luminance over sum(mean lum x
  // solid angle): cells lie between pixel centres (Mitsuba's bilinear grid).
  std::vector<double> cell_pdf(kW * (kH - 1)), cell_omega(kW * (kH - 1));
  double total = 0;
  for (int j = 0; j + 1 < kH; ++j)
    for (int i = 0; i < kW; ++i) {
      const double mean = (lum(i, j) + lum(i + 1, j) + lum(i, j + 1) + lum(i + 1, j + 1)) / 4;
      const double omega = 2 * kPi / kW * (std::cos(kPi * j / (kH - 1)) - std::cos(kPi * (j + 1) / (kH - 1)));
      cell_pdf[j * kW + i] = mean;
      cell_omega[j * kW + i] = omega;
      total += mean * omega;
    }
  for (double& p : cell_pdf) p /= total;
  int zero_cells = 0;
  for (int j = 0; j + 1 < kH; ++j)
    for (int i = 0; i < kW; ++i) {
      const Vec3 d = R * mitsuba_dir((i + 1.0) / kW, (j + 0.5) / (kH - 1));  // the cell's centre
      EXPECT_NEAR(e.pdf_direction(d), cell_pdf[j * kW + i], 1e-6 * cell_pdf[j * kW + i] + 1e-12) << i << ", " << j;
      zero_cells += cell_pdf[j * kW + i] == 0;
    }
  EXPECT_GT(zero_cells, 0);

  // 3. Chi-square of 200000 samples over the cells against N pdf omega;
  // every sample's pdf and radiance agree with pdf_direction and eval.
  constexpr int kN = 200000;
  std::mt19937_64 rng(12345);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::vector<double> counts(cell_pdf.size(), 0.0);
  const Mat3 Rt = R.transpose();
  for (int k = 0; k < kN; ++k) {
    const auto s = e.sample(Vec3::Zero(), Vec2(uni(rng), uni(rng)));
    ASSERT_TRUE(s.has_value());
    ASSERT_TRUE(std::isinf(s->dist));
    ASSERT_FALSE(s->delta);
    ASSERT_NEAR(s->pdf, e.pdf_direction(s->wo), 1e-9 * s->pdf);
    ASSERT_LT((s->radiance - e.eval_environment(s->wo)).abs().maxCoeff(), 1e-9);
    const Vec3 d = Rt * s->wo;
    double u = std::atan2(d.x(), -d.z()) / (2 * kPi);
    u -= std::floor(u);
    const double v = std::acos(std::clamp(d.y(), -1.0, 1.0)) / kPi;
    int i = static_cast<int>(std::floor(u * kW - 0.5));
    i = (i % kW + kW) % kW;
    const int j = std::min(static_cast<int>(v * (kH - 1)), kH - 2);
    counts[j * kW + i] += 1;
  }
  double chi2 = 0;
  int dof = -1;
  for (std::size_t c = 0; c < counts.size(); ++c) {
    const double expected = kN * cell_pdf[c] * cell_omega[c];
    if (expected == 0) {
      EXPECT_EQ(counts[c], 0) << "samples in a zero-pdf cell " << c;
      continue;
    }
    chi2 += (counts[c] - expected) * (counts[c] - expected) / expected;
    ++dof;
  }
  // Wilson-Hilferty: chi2 / dof ~ N(1 - 2/(9 dof), 2/(9 dof))^3; 4.5 sigma.
  const double z = (std::cbrt(chi2 / dof) - (1 - 2.0 / (9 * dof))) / std::sqrt(2.0 / (9 * dof));
  std::printf("[emitters] envmap chi-square %.1f with %d dof (z = %.2f)\n", chi2, dof, z);
  EXPECT_LT(z, 4.5);
}

TEST(EmittersEnvmap, OneBrightPixelIsASmallDistantSourceInMitsubasDirection) {
  // Pixel (5, 10) of 64 x 33 sits at u = 5.5 / 64, v = 10 / 32: direction
  // (0.427, 0.556, -0.714), not on a symmetry plane, so a mirrored or
  // shifted convention lights other planes.
  constexpr int kW = 64, kH = 33, kI = 5, kJ = 10;
  constexpr double kV = 125, kRho = 0.8;
  std::vector<Color> px(kW * kH, Color::Zero());
  px[kJ * kW + kI] = Color::Constant(kV);
  const EnvFile env(kW, kH, px);
  const double u0 = (kI + 0.5) / kW, v0 = static_cast<double>(kJ) / (kH - 1);
  const Vec3 d0 = mitsuba_dir(u0, v0);
  // Irradiance on a plane facing n: the bilinear tent around the pixel,
  // integrated over (u, v) with d omega = 2 pi^2 sin(pi v) du dv.
  const auto irradiance = [&](const Vec3& n) {
    const int q = 400;
    double sum = 0;
    for (int a = 0; a < q; ++a)
      for (int b = 0; b < q; ++b) {
        const double du = (2.0 * (a + 0.5) / q - 1), dv = (2.0 * (b + 0.5) / q - 1);
        const double u = u0 + du / kW, v = v0 + dv / (kH - 1);
        const double L = kV * (1 - std::abs(du)) * (1 - std::abs(dv));
        const double jac = 2 * kPi * kPi * std::sin(kPi * v) * (2.0 / kW / q) * (2.0 / (kH - 1) / q);
        sum += L * std::max(0.0, n.dot(mitsuba_dir(u, v))) * jac;
      }
    return sum;
  };
  const double E_max = irradiance(d0);
  EXPECT_NEAR(E_max, kV * 2 * kPi * kPi * std::sin(kPi * v0) / (kW * (kH - 1)), 0.01 * E_max);  // ~ small source
  for (const Vec3& n : {d0, Vec3(d0.x(), 0, d0.z()).normalized(), Vec3(-d0.x(), d0.y(), d0.z()).normalized(),
                        Vec3(d0.x(), d0.y(), -d0.z()).normalized(), Vec3(d0.x(), -d0.y(), d0.z()).normalized(),
                        Vec3(Vec3::UnitY()), Vec3(-d0)}) {
    const double E = irradiance(n);
    auto scene = make_scene("<scene version=\"3.0.0\">" + plane_and_camera(n, kRho, 8, 8, 256) + env.xml() + "</scene>");
    const Stats s = stats(render_with(*scene, *make_direct(DirectParams{}), quiet()).image);
    const double expected = kRho / kPi * E;
    char what[96];
    std::snprintf(what, sizeof what, "bright pixel, plane n = (%.2f, %.2f, %.2f)", n.x(), n.y(), n.z());
    expect_mean(what, s, expected, 0.03 * kRho / kPi * E_max + 1e-12);
    if (n == -d0) {
      EXPECT_EQ(s.mean, 0.0);  // the source lies wholly behind this plane
    }
  }
}

// ---------------------------------------------------------------------------
// Bad parameters: errors at the parameter.

TEST(EmittersErrors, BadParametersAreInputErrors) {
  const std::string base =
      "<scene version=\"3.0.0\"><sensor type=\"perspective\"><film type=\"hdrfilm\"><integer name=\"width\" "
      "value=\"2\"/><integer name=\"height\" value=\"2\"/></film></sensor><shape type=\"rectangle\"/>";
  const auto fails = [&](const std::string& emitter, const std::string& text) {
    try {
      make_scene(base + emitter + "</scene>");
      ADD_FAILURE() << "no error for " << emitter;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(text), std::string::npos) << e.what();
    }
  };
  fails("<emitter type=\"spot\"><float name=\"cutoff_angle\" value=\"10\"/><float name=\"beam_width\" value=\"15\"/></emitter>",
        "beam_width must be in (0, cutoff_angle]");
  fails("<emitter type=\"spot\"><float name=\"cutoff_angle\" value=\"-5\"/></emitter>", "cutoff_angle must be");
  fails("<emitter type=\"spot\"><texture type=\"bitmap\" name=\"texture\"/></emitter>", "texture");
  fails("<emitter type=\"directional\"><vector name=\"direction\" value=\"0\"/></emitter>", "nonzero");
  fails("<emitter type=\"directional\"><vector name=\"direction\" value=\"0, 0, 1\"/><transform name=\"to_world\"/></emitter>",
        "either 'direction' or 'to_world'");
  const EnvFile tiny(2, 2, std::vector<Color>(4, Color::Ones()));
  fails(tiny.xml(), "at least 2 x 3");
  const EnvFile ok(4, 3, std::vector<Color>(12, Color::Ones()));
  fails(ok.xml("<float name=\"scale\" value=\"-1\"/>"), "scale must be");
  fails(ok.xml("<transform name=\"to_world\"><scale value=\"2\"/></transform>"), "must be a rotation");
}

}  // namespace
}  // namespace lfsim::render
