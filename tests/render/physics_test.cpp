// Physics tests of the renderer: scenes whose radiance (or ray geometry) is
// known in closed form, rendered through the public API (XML string ->
// build_scene -> render_with) and compared with a value derived here,
// independently of the renderer's code.
//
// Monte Carlo checks. lfsim's sampler scrambles its sequence per pixel from a
// hash of (seed, pixel), so the pixels of an image are independent randomised
// replicates of their estimators. Where every pixel estimates the same value
// (furnaces), the standard error of the image mean is the pixel spread over
// sqrt(N); where pixels estimate different values, the same holds for the
// pixels' relative residuals. Each check asserts both |error| <= 4 standard
// errors (for a Gaussian a false alarm of 6e-5) and |error| <= an absolute
// tolerance, and that the standard error is small enough for that tolerance
// to mean something. Everything is seeded, so every result is reproducible.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "lfsim/core/camera.h"
#include "lfsim/core/error.h"
#include "lfsim/render/integrators.h"
#include "lfsim/render/renderer.h"
#include "lfsim/render/scene.h"
#include "lfsim/scenes/loader.h"

#include "xml_number.h"

namespace lfsim::render {
namespace {

constexpr double kSigmas = 4.0;

std::unique_ptr<Scene> make_scene(const std::string& xml, const std::string& integrator = "") {
  const scenes::NodePtr root = scenes::load_scene_string(xml, std::filesystem::temp_directory_path());
  SceneOptions options;
  options.integrator_override = integrator;
  return build_scene(*root, options);
}

RenderOptions options(int threads = 0, int tile_size = 32) {
  RenderOptions o;
  o.threads = threads;
  o.tile_size = tile_size;
  o.progress = false;
  o.quiet = true;
  return o;
}

using test::num;

std::string short_num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

struct Spread {
  double mean = 0, stddev = 0, stderr_mean = 0;
  std::size_t n = 0;
};
Spread spread(const std::vector<double>& v) {
  Spread s;
  s.n = v.size();
  for (double x : v) s.mean += x;
  s.mean /= static_cast<double>(s.n);
  double ss = 0;
  for (double x : v) ss += (x - s.mean) * (x - s.mean);
  s.stddev = std::sqrt(ss / static_cast<double>(s.n - 1));
  s.stderr_mean = s.stddev / std::sqrt(static_cast<double>(s.n));
  return s;
}

// One value per pixel, the mean of R, G and B: in a grey scene the three
// channels are one estimate (the same samples), not three.
std::vector<double> pixel_values(const ImageBuffer& img) {
  std::vector<double> v;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) v.push_back((img.at(0, x, y) + img.at(1, x, y) + img.at(2, x, y)) / 3);
  return v;
}

// Asserts that the pixels' mean equals `expected` within kSigmas standard
// errors and within `abs_tol`, and that the standard error resolves abs_tol.
void expect_mean(const std::string& what, const std::vector<double>& pixels, double expected, double abs_tol) {
  const Spread s = spread(pixels);
  const double err = s.mean - expected;
  std::printf("[physics] %-44s mean %.6f expected %.6f  error %+.2e  (stderr %.2e, %.1f sigma; tol %.1e; %zu px)\n",
              what.c_str(), s.mean, expected, err, s.stderr_mean,
              s.stderr_mean > 0 ? std::abs(err) / s.stderr_mean : 0.0, abs_tol, s.n);
  // (1e-12: paths without sampling, whose pixels agree exactly.)
  EXPECT_LE(std::abs(err), kSigmas * s.stderr_mean + 1e-12)
      << what << ": mean " << num(s.mean) << " vs expected " << num(expected) << ", standard error "
      << num(s.stderr_mean) << " (pixel stddev " << num(s.stddev) << ", " << s.n << " pixels)";
  EXPECT_LE(std::abs(err), abs_tol) << what << ": mean " << num(s.mean) << " vs expected " << num(expected);
  EXPECT_LE(kSigmas * s.stderr_mean, abs_tol)
      << what << ": too few samples for the tolerance: " << kSigmas << " standard errors = "
      << num(kSigmas * s.stderr_mean) << " vs tolerance " << num(abs_tol);
}

std::string film(int w, int h, int spp, const std::string& rfilter = "", int seed = 7) {
  return "<sampler type=\"independent\"><integer name=\"sample_count\" value=\"" + std::to_string(spp) +
         "\"/><integer name=\"seed\" value=\"" + std::to_string(seed) +
         "\"/></sampler><film type=\"hdrfilm\"><integer name=\"width\" value=\"" + std::to_string(w) +
         "\"/><integer name=\"height\" value=\"" + std::to_string(h) + "\"/>" + rfilter + "</film>";
}

// 4x4 row-major matrix for <matrix value=".."/>.
std::string matrix_xml(const Mat4& m) {
  std::string s = "<matrix value=\"";
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) s += num(m(r, c)) + (r == 3 && c == 3 ? "" : " ");
  return s + "\"/>";
}

// ---------------------------------------------------------------------------
// 1. White furnace, sphere. A convex diffuse object of albedo rho in a
// uniform environment of radiance 1: every point sees only the environment,
// so L_o = rho * 1 exactly, in every direction (no indirect light).

std::string furnace_sphere_xml(double rho, int spp) {
  // Camera 3.02 m from the centre of a unit sphere: the sphere subtends a
  // half angle of asin(1 / 3.02) = 19.3 deg, the film's half diagonal plus
  // the Gaussian filter's 2-pixel support reach 15.4 deg: every sample hits it.
  return "<scene version=\"3.0.0\">"
         "<sensor type=\"perspective\"><float name=\"fov\" value=\"20\"/>"
         "<transform name=\"to_world\"><lookat origin=\"0.3, 0.2, 3\" target=\"0, 0, 0\" up=\"0, 1, 0\"/></transform>" +
         film(32, 32, spp) +
         "</sensor>"
         "<emitter type=\"constant\"><rgb name=\"radiance\" value=\"1\"/></emitter>"
         "<shape type=\"sphere\"><float name=\"radius\" value=\"1\"/>"
         "<bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"" + num(rho) + "\"/></bsdf></shape>"
         "</scene>";
}

TEST(PhysicsFurnace, DiffuseSphereRendersItsAlbedo) {
  for (double rho : {0.8, 1.0}) {
    auto scene = make_scene(furnace_sphere_xml(rho, 64 /* spp */));
    // Every pixel centre must see the sphere (the setup's premise).
    const ImageBuffer aov = render_with(*scene, *make_aov(), options()).image;
    const int sid = aov.channel("shape_id");
    for (int y = 0; y < aov.height; ++y)
      for (int x = 0; x < aov.width; ++x) ASSERT_EQ(aov.at(sid, x, y), 0.0) << "pixel " << x << "," << y;
    for (const auto& integrator : {make_path(PathParams{}), make_direct(DirectParams{})}) {
      const RenderResult r = render_with(*scene, *integrator, options());
      expect_mean("furnace sphere rho " + short_num(rho) + " " + integrator->name(), pixel_values(r.image), rho,
                  2e-3 /* 0.25 % of 0.8 */);
    }
  }
}

// ---------------------------------------------------------------------------
// 2. White furnace, closed box. Inside a closed enclosure whose walls all
// emit Le and reflect diffusely with albedo rho, radiance is uniform, so
// L = Le + rho * L: L = Le / (1 - rho) = 2 for Le = 1, rho = 0.5. A quarter
// of it arrives after two or more bounces, 1.6 % after more than five: an
// unlimited path tracer with biased Russian roulette or a depth cut misses it.
// rr_depth 1 plays roulette from the first bounce on (every path is a chain
// of survivals, which also exposes samples correlated across dimensions).
// Paths of at most m segments (max_depth m) sum the series' first m terms,
// 2 (1 - 2^-m): 1 for the emitters alone, 1.5 for direct light.

std::string furnace_box_xml(int spp) {
  return "<scene version=\"3.0.0\">"
         "<sensor type=\"perspective\"><float name=\"fov\" value=\"100\"/>"
         "<transform name=\"to_world\"><lookat origin=\"0.2, -0.1, 0.3\" target=\"1, 0.5, -0.7\" up=\"0, 1, 0\"/></transform>" +
         film(32, 32, spp) +
         "</sensor>"
         "<shape type=\"cube\"><boolean name=\"flip_normals\" value=\"true\"/>"
         "<transform name=\"to_world\"><scale x=\"1.2\" y=\"1\" z=\"0.9\"/></transform>"
         "<bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"0.5\"/></bsdf>"
         "<emitter type=\"area\"><rgb name=\"radiance\" value=\"1\"/></emitter></shape>"
         "</scene>";
}

TEST(PhysicsFurnace, ClosedEmittingBoxRendersLeOverOneMinusRho) {
  auto scene = make_scene(furnace_box_xml(256 /* spp */));
  for (int rr_depth : {5, 1}) {
    PathParams p;
    p.max_depth = -1;
    p.rr_depth = rr_depth;
    const RenderResult r = render_with(*scene, *make_path(p), options());
    EXPECT_EQ(r.nonfinite, 0u);
    expect_mean("closed box path rr_depth " + std::to_string(rr_depth), pixel_values(r.image), 2.0,
                1e-2 /* 0.5 % */);
  }
  for (int max_depth : {1, 2, 3, 5}) {
    PathParams p;
    p.max_depth = max_depth;
    const RenderResult r = render_with(*scene, *make_path(p), options());
    expect_mean("closed box path max_depth " + std::to_string(max_depth), pixel_values(r.image),
                2 * (1 - std::ldexp(1.0, -max_depth)), 1e-2);
  }
}

// ---------------------------------------------------------------------------
// 3. A square area light above a diffuse floor. Lambert's polygon formula:
// the irradiance at p (normal n) from a uniform Lambertian polygon of radiance
// L with vertices v_i is E = L/2 sum_i angle(r_i, r_i+1) n . unit(r_i x r_i+1),
// r_i = v_i - p; the floor's radiance is rho / pi * E.

double polygon_irradiance(const Vec3& p, const Vec3& n, const std::vector<Vec3>& verts, double L) {
  double sum = 0;
  for (std::size_t i = 0; i < verts.size(); ++i) {
    const Vec3 a = (verts[i] - p).normalized(), b = (verts[(i + 1) % verts.size()] - p).normalized();
    const Vec3 c = a.cross(b);
    sum += std::atan2(c.norm(), a.dot(b)) * n.dot(c.normalized());
  }
  return 0.5 * L * std::abs(sum);
}

// Differential area to a parallel a x b rectangle with one corner straight
// above it at height h (Howell's catalogue, C-11): the form factor, times pi L.
double corner_rectangle_irradiance(double a, double b, double h, double L) {
  const double X = a / h, Y = b / h;
  const double sx = std::sqrt(1 + X * X), sy = std::sqrt(1 + Y * Y);
  return 0.5 * L * (X / sx * std::atan(Y / sx) + Y / sy * std::atan(X / sy));
}

TEST(PhysicsAreaLight, PolygonFormulaMatchesTheCornerFormFactor) {
  // The test's own formula against an independent closed form: the point
  // below the centre of a 1 x 1.6 rectangle at height 0.7 sees four corner
  // rectangles of 0.5 x 0.8.
  const std::vector<Vec3> rect = {Vec3(-0.5, -0.8, 0.7), Vec3(0.5, -0.8, 0.7), Vec3(0.5, 0.8, 0.7),
                                  Vec3(-0.5, 0.8, 0.7)};
  const double polygon = polygon_irradiance(Vec3::Zero(), Vec3::UnitZ(), rect, 2.0);
  const double corner = 4 * corner_rectangle_irradiance(0.5, 0.8, 0.7, 2.0);
  EXPECT_NEAR(polygon, corner, 1e-12) << "Lambert " << num(polygon) << " vs form factor " << num(corner);
  // Off-centre: the point below a corner.
  const double p2 = polygon_irradiance(Vec3(-0.5, -0.8, 0), Vec3::UnitZ(), rect, 2.0);
  const double c2 = corner_rectangle_irradiance(1.0, 1.6, 0.7, 2.0);
  EXPECT_NEAR(p2, c2, 1e-12) << "Lambert " << num(p2) << " vs form factor " << num(c2);
}

TEST(PhysicsAreaLight, SquareLightAboveDiffuseFloorMatchesLambert) {
  constexpr double kL = 3.0, kRho = 0.6, kHalf = 0.5, kHeight = 1.0, kTurnDeg = 25;
  const Vec3 light_centre(0.2, -0.15, kHeight);
  Affine3 light = Affine3::Identity();
  light.translate(light_centre).rotate(Eigen::AngleAxisd(kTurnDeg * kPi / 180, Vec3::UnitZ())).scale(kHalf);
  std::vector<Vec3> verts;
  for (const Vec2& q : {Vec2(-1, -1), Vec2(1, -1), Vec2(1, 1), Vec2(-1, 1)}) verts.push_back(light * Vec3(q.x(), q.y(), 0));
  // A camera 0.6 m above the floor (below the light, which it does not
  // block) looking straight down: OpenCV axes x -> +x, y -> -y, z -> -z.
  Mat4 T_world_cam = Mat4::Identity();
  T_world_cam.topLeftCorner<3, 3>() = Vec3(1, -1, -1).asDiagonal();
  T_world_cam.topRightCorner<3, 1>() = Vec3(0.05, 0.02, 0.6);
  constexpr int kW = 24, kH = 24, kSpp = 1024;
  const double fx = 10, fy = 10;
  const std::string xml =
      "<scene version=\"3.0.0\">"
      "<sensor type=\"opencv\"><float name=\"fx\" value=\"" + num(fx) + "\"/><float name=\"fy\" value=\"" + num(fy) +
      "\"/><transform name=\"to_world\">" + matrix_xml(T_world_cam) + "</transform>" +
      film(kW, kH, kSpp, "<rfilter type=\"box\"/>") +
      "</sensor>"
      "<shape type=\"rectangle\" id=\"light\"><boolean name=\"flip_normals\" value=\"true\"/>"
      "<transform name=\"to_world\">" + matrix_xml(light.matrix()) + "</transform>"
      "<bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"0\"/></bsdf>"
      "<emitter type=\"area\"><rgb name=\"radiance\" value=\"" + num(kL) + "\"/></emitter></shape>"
      "<shape type=\"rectangle\" id=\"floor\"><transform name=\"to_world\"><scale value=\"4\"/></transform>"
      "<bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"" + num(kRho) + "\"/></bsdf></shape>"
      "</scene>";
  auto scene = make_scene(xml);

  // Expected pixel value: the box filter averages the floor's radiance over
  // the pixel's footprint; integrate Lambert's formula over it (16 x 16
  // midpoint rule, error ~1e-6 relative on this smooth field) through the
  // camera model.
  CameraModel cam = CameraModel::pinhole(kW, kH, fx, fy);
  const Mat3 R = T_world_cam.topLeftCorner<3, 3>();
  const Vec3 o = T_world_cam.topRightCorner<3, 1>();
  std::vector<double> expected(kW * kH);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      constexpr int kQ = 16;
      double sum = 0;
      for (int j = 0; j < kQ; ++j)
        for (int i = 0; i < kQ; ++i) {
          const Vec2 px(x - 0.5 + (i + 0.5) / kQ, y - 0.5 + (j + 0.5) / kQ);
          const Vec3 d = R * *cam.unproject(px);
          const Vec3 p = o + (-o.z() / d.z()) * d;
          sum += kRho / kPi * polygon_irradiance(p, Vec3::UnitZ(), verts, kL);
        }
      expected[y * kW + x] = sum / (kQ * kQ);
    }
  const auto [emin, emax] = std::minmax_element(expected.begin(), expected.end());
  std::printf("[physics] area light: expected floor radiance from %.4f to %.4f\n", *emin, *emax);

  for (const auto& integrator : {make_direct(DirectParams{}), make_path(PathParams{})}) {
    const ImageBuffer img = render_with(*scene, *integrator, options()).image;
    std::vector<double> rel;
    double worst = 0;
    int wx = 0, wy = 0;
    for (int y = 0; y < kH; ++y)
      for (int x = 0; x < kW; ++x) {
        const double e = expected[y * kW + x], m = img.at(0, x, y);
        const double r = (m - e) / e;
        rel.push_back(r);
        if (std::abs(r) > std::abs(worst)) worst = r, wx = x, wy = y;
        EXPECT_LE(std::abs(r), 0.01) << integrator->name() << " pixel (" << x << ", " << y << "): rendered "
                                     << num(m) << " vs Lambert " << num(e);
      }
    std::printf("[physics] area light %-6s worst pixel (%d, %d): rendered %.6f vs Lambert %.6f (%+.3f %%)\n",
                integrator->name().c_str(), wx, wy, img.at(0, wx, wy), expected[wy * kW + wx], 100 * worst);
    // The pixels' relative residuals: no bias beyond Monte Carlo error.
    expect_mean("area light " + integrator->name() + " relative residual", rel, 0.0, 1e-3);
  }
}

// ---------------------------------------------------------------------------
// 4. A tilted glass slab displaces a ray laterally by t sin(ti - tt) / cos tt
// (Snell: sin ti = n sin tt) and leaves its direction unchanged. The aov
// integrator's through.position is the first diffuse hit after refraction.

// Snell's law in vector form: d refracted at a surface whose normal m faces
// the incoming ray (m . d < 0), with eta = n_incident / n_transmitted.
Vec3 refract(const Vec3& d, const Vec3& m, double eta) {
  const double cos_i = -m.dot(d);
  const double sin2_t = eta * eta * (1 - cos_i * cos_i);
  return eta * d + (eta * cos_i - std::sqrt(1 - sin2_t)) * m;
}

TEST(PhysicsGlass, TiltedSlabShiftsRaysAsSnellPredicts) {
  constexpr double kIor = 1.5, kThickness = 0.1, kTiltDeg = 30, kReceiverZ = 3;
  const Vec3 centre(0.1, 0, 1.2);
  const Eigen::AngleAxisd tilt(kTiltDeg * kPi / 180, Vec3::UnitY());
  const Vec3 n = tilt * Vec3::UnitZ();  // slab normal, away from the camera
  constexpr int kW = 24, kH = 24;
  const double f = 30;
  const std::string xml =
      "<scene version=\"3.0.0\">"
      "<sensor type=\"opencv\"><float name=\"fx\" value=\"" + num(f) + "\"/><float name=\"fy\" value=\"" + num(f) +
      "\"/>" + film(kW, kH, 1) +
      "</sensor>"
      "<shape type=\"cube\" id=\"slab\"><transform name=\"to_world\"><scale x=\"1.5\" y=\"1.5\" z=\"" +
      num(kThickness / 2) + "\"/><rotate y=\"1\" angle=\"" + num(kTiltDeg) + "\"/><translate x=\"" + num(centre.x()) +
      "\" y=\"" + num(centre.y()) + "\" z=\"" + num(centre.z()) +
      "\"/></transform>"
      "<bsdf type=\"dielectric\"><float name=\"int_ior\" value=\"" + num(kIor) +
      "\"/><float name=\"ext_ior\" value=\"1\"/></bsdf></shape>"
      "<shape type=\"rectangle\" id=\"receiver\"><boolean name=\"flip_normals\" value=\"true\"/>"
      "<transform name=\"to_world\"><scale value=\"5\"/><translate z=\"" + num(kReceiverZ) + "\"/></transform></shape>"
      "<emitter type=\"constant\"/>"
      "</scene>";
  auto scene = make_scene(xml);
  const ImageBuffer aov = render_with(*scene, *make_aov(), options()).image;
  const int tx = aov.channel("through.position.X"), tshape = aov.channel("through.shape_id"),
            shape = aov.channel("shape_id");
  ASSERT_GE(tx, 0);
  const CameraModel cam = CameraModel::pinhole(kW, kH, f, f);
  double worst = 0, worst_shift_formula = 0, min_shift = kInf, max_shift = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      // The camera sits at the origin with OpenCV axes: the pixel centre's ray.
      const Vec3 d = *cam.unproject(Vec2(x, y));
      const double s1 = (n.dot(centre) - kThickness / 2) / n.dot(d);
      const Vec3 p1 = s1 * d;
      const Vec3 d1 = refract(d, -n, 1 / kIor);
      const double s2 = (n.dot(centre) + kThickness / 2 - n.dot(p1)) / n.dot(d1);
      const Vec3 p2 = p1 + s2 * d1;
      const Vec3 d2 = refract(d1, -n, kIor);
      const Vec3 p3 = p2 + ((kReceiverZ - p2.z()) / d2.z()) * d2;
      // The construction against the textbook displacement (and a parallel exit).
      const double ti = std::acos(n.dot(d)), tt = std::asin(std::sin(ti) / kIor);
      const double shift_formula = kThickness * std::sin(ti - tt) / std::cos(tt);
      const double shift = (p2 - p2.dot(d) * d).norm();
      worst_shift_formula = std::max(worst_shift_formula, std::abs(shift - shift_formula));
      ASSERT_LT((d2 - d).norm(), 1e-12) << "exit direction not parallel at pixel " << x << "," << y;
      min_shift = std::min(min_shift, shift), max_shift = std::max(max_shift, shift);

      ASSERT_EQ(aov.at(shape, x, y), 0.0) << "pixel " << x << "," << y << " does not see the slab first";
      ASSERT_EQ(aov.at(tshape, x, y), 1.0) << "pixel " << x << "," << y << " does not reach the receiver";
      const Vec3 got(aov.at(tx, x, y), aov.at(tx + 1, x, y), aov.at(tx + 2, x, y));
      const double err = (got - p3).norm();
      worst = std::max(worst, err);
      EXPECT_LT(err, 1e-6) << "pixel (" << x << ", " << y << "): through.position " << got.transpose()
                           << " vs Snell " << p3.transpose() << " (error " << num(err) << " m; lateral shift "
                           << num(shift) << " m)";
    }
  EXPECT_LT(worst_shift_formula, 1e-12) << "Snell construction vs t sin(ti - tt) / cos tt";
  std::printf("[physics] glass slab: lateral shifts %.6f..%.6f m; worst |through.position - Snell| = %.3e m "
              "(construction vs formula %.1e m)\n",
              min_shift, max_shift, worst, worst_shift_formula);
}

// ---------------------------------------------------------------------------
// 5. Determinism (docs/design.md "Randomness"): buffers are bit-identical across
// thread counts and tile sizes.

std::string room_xml(int spp, int seed, const std::string& integrator_xml = "") {
  return "<scene version=\"3.0.0\">" + integrator_xml +
         "<sensor type=\"perspective\"><float name=\"fov\" value=\"70\"/>"
         "<transform name=\"to_world\"><lookat origin=\"0, 0, 0.9\" target=\"0, -0.2, 0\" up=\"0, 1, 0\"/></transform>" +
         film(40, 36, spp, "", seed) +
         "</sensor>"
         "<shape type=\"cube\"><boolean name=\"flip_normals\" value=\"true\"/>"
         "<bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"0.7, 0.6, 0.5\"/></bsdf></shape>"
         "<shape type=\"sphere\" id=\"ball\"><point name=\"center\" x=\"-0.4\" y=\"-0.6\" z=\"-0.2\"/>"
         "<float name=\"radius\" value=\"0.35\"/></shape>"
         "<shape type=\"rectangle\" id=\"mirror\"><transform name=\"to_world\"><scale value=\"0.4\"/>"
         "<rotate y=\"1\" angle=\"-30\"/><translate x=\"0.5\" y=\"-0.3\" z=\"-0.9\"/></transform>"
         "<bsdf type=\"conductor\"/></shape>"
         "<shape type=\"rectangle\" id=\"lamp\"><transform name=\"to_world\"><scale value=\"0.3\"/>"
         "<rotate x=\"1\" angle=\"90\"/><translate y=\"0.98\"/></transform>"
         "<emitter type=\"area\"><rgb name=\"radiance\" value=\"8, 7, 6\"/></emitter></shape>"
         "</scene>";
}

bool identical(const ImageBuffer& a, const ImageBuffer& b) {
  return a.width == b.width && a.height == b.height && a.channels == b.channels && a.data.size() == b.data.size() &&
         std::memcmp(a.data.data(), b.data.data(), a.data.size() * sizeof(double)) == 0;
}

TEST(PhysicsDeterminism, BitIdenticalAcrossThreadsAndTiles) {
  auto scene = make_scene(room_xml(8 /* spp */, 3 /* seed */));
  for (const auto& integrator : {make_path(PathParams{}), make_aov()}) {
    const ImageBuffer ref = render_with(*scene, *integrator, options(1, 32)).image;
    double total = 0;
    for (double v : ref.data) total += std::abs(v);
    ASSERT_GT(total, 0) << integrator->name() << " rendered an empty buffer";
    for (int threads : {1, 2})
      for (int tile : {32, 7}) {
        const ImageBuffer img = render_with(*scene, *integrator, options(threads, tile)).image;
        std::size_t differ = 0;
        for (std::size_t i = 0; i < img.data.size() && i < ref.data.size(); ++i)
          differ += std::memcmp(&img.data[i], &ref.data[i], sizeof(double)) != 0;
        EXPECT_TRUE(identical(img, ref)) << integrator->name() << ": " << threads << " threads, tile " << tile
                                         << " differs from 1 thread, tile 32 in " << differ << " of "
                                         << img.data.size() << " values";
      }
    std::printf("[physics] determinism %-4s: 1/2 threads x tiles 32/7 bit-identical\n", integrator->name().c_str());
  }
  // The aov pass traces 16-ray packets or single rays: the same ground truth.
  const ImageBuffer packets = render_with(*scene, *make_aov(true), options(2, 32)).image;
  const ImageBuffer single = render_with(*scene, *make_aov(false), options(2, 32)).image;
  EXPECT_TRUE(identical(packets, single)) << "aov with packets differs from aov with single rays";
  // The comparison can fail: another seed changes the path-traced buffer.
  auto other = make_scene(room_xml(8 /* spp */, 4 /* seed */));
  const auto path = make_path(PathParams{});
  EXPECT_FALSE(identical(render_with(*scene, *path, options(2, 32)).image,
                         render_with(*other, *path, options(2, 32)).image));
}

// ---------------------------------------------------------------------------
// 6. No integrator renders black where another renders light, and auto's
// choice.

std::string mirror_xml(int spp) {
  // A perfect mirror 2 m in front of the camera, turned 20 deg about y, and a
  // large emitter behind the camera facing it: every camera ray reflects onto
  // the emitter (reflected rays leave 40 deg off axis and meet the emitter
  // plane within 2.6 m of the axis; it spans 10 m).
  return "<scene version=\"3.0.0\">"
         "<sensor type=\"opencv\"><float name=\"fx\" value=\"40\"/><float name=\"fy\" value=\"40\"/>" +
         film(32, 32, spp) +
         "</sensor>"
         "<shape type=\"rectangle\" id=\"mirror\"><boolean name=\"flip_normals\" value=\"true\"/>"
         "<transform name=\"to_world\"><scale value=\"3\"/><rotate y=\"1\" angle=\"20\"/><translate z=\"2\"/></transform>"
         "<bsdf type=\"conductor\"/></shape>"
         "<shape type=\"rectangle\" id=\"light\"><transform name=\"to_world\"><scale value=\"10\"/><translate z=\"-1\"/></transform>"
         "<bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"0\"/></bsdf>"
         "<emitter type=\"area\"><rgb name=\"radiance\" value=\"1.7, 2.3, 0.31\"/></emitter></shape>"
         "</scene>";
}

std::string no_emitter_xml() {
  return "<scene version=\"3.0.0\">"
         "<sensor type=\"perspective\"><transform name=\"to_world\"><lookat origin=\"0, 0, 4\" target=\"0, 0, 0\" "
         "up=\"0, 1, 0\"/></transform>" + film(16, 16, 4) + "</sensor>"
         "<shape type=\"sphere\"/>"
         "</scene>";
}

TEST(PhysicsIntegratorChoice, DirectFollowsMirrorsAndLightTransportRefusesDarkScenes) {
  // direct follows the mirror (a specular chain) to the emitter behind the
  // camera: every pixel shows the emitter's radiance, as with path (section 7).
  auto mirror = make_scene(mirror_xml(4));
  const ImageBuffer img = render(*make_scene(mirror_xml(4), "direct"), options()).image;
  const std::array<double, 3> Le = {1.7, 2.3, 0.31};
  for (int c = 0; c < 3; ++c) EXPECT_NEAR(img.at(c, 5, 7), Le[c], 1e-9) << "channel " << c;
  EXPECT_NO_THROW(render_with(*mirror, *make_path(PathParams{}), options()));

  auto dark = make_scene(no_emitter_xml());
  EXPECT_THROW(render_with(*dark, *make_path(PathParams{}), options()), InputError);
  EXPECT_THROW(render_with(*dark, *make_direct(DirectParams{}), options()), InputError);
  EXPECT_THROW(render(*dark, options()), InputError) << "auto must refuse a scene without emitters";
  const ImageBuffer aov = render_with(*dark, *make_aov(), options()).image;
  EXPECT_EQ(aov.at(aov.channel("shape_id"), 8, 8), 0.0) << "aov needs no light: the centre pixel sees the sphere";
  EXPECT_NEAR(aov.at(aov.channel("depth"), 8, 8), 3.0, 0.05) << "the sphere's front is 3 m away";
}

TEST(PhysicsIntegratorChoice, AutoPicksPathForIndirectLightElseDirect) {
  struct Case {
    std::string name, xml, expected;
  };
  // The mirror reflects the emitter and nothing else: direct (following the
  // mirror) renders all of it, so auto picks direct.
  const std::vector<Case> cases = {{"mirror", mirror_xml(4), "direct"},
                                   {"furnace sphere", furnace_sphere_xml(0.8, 4), "direct"},
                                   {"closed box", furnace_box_xml(4), "path"}};
  for (const Case& c : cases) {
    auto scene = make_scene(c.xml);
    ASSERT_EQ(scene->integrator_name, "auto");
    const IntegratorChoice choice = choose_integrator(*scene);
    std::printf("[physics] auto on %-14s -> %-6s (%s)\n", c.name.c_str(), choice.integrator->name().c_str(),
                choice.reason.c_str());
    EXPECT_EQ(choice.integrator->name(), c.expected) << c.name << ": " << choice.reason;
  }
}

// auto's pilot has its own seed: renders that differ only in the sampler's
// seed (independent renders for a variance estimate) get the same choice
// from the same estimates.
TEST(PhysicsIntegratorChoice, ChoiceDoesNotDependOnTheRenderSeed) {
  // The Cornell box at 4 spp: the pilot weighs direct against path (its
  // estimates are in the reason).
  SceneOptions so;
  so.load.defines = {{"res", "64"}, {"spp", "4"}};
  so.integrator_override = "auto";
  auto scene = load_scene("cornellbox", so);
  const IntegratorChoice a = choose_integrator(*scene);
  ASSERT_NE(a.reason.find("pilot"), std::string::npos) << a.reason;
  scene->sensor().sampler.seed = 987654321;
  const IntegratorChoice b = choose_integrator(*scene);
  EXPECT_EQ(a.integrator->name(), b.integrator->name());
  EXPECT_EQ(a.reason, b.reason) << "the pilot's estimates (printed in the reason) must not move with the seed";
}

// ---------------------------------------------------------------------------
// 7. A perfect mirror reflecting a uniform emitter: radiance is conserved
// along the delta path, so every pixel equals the emitter's radiance. No
// sampling enters (the mirror's lobe has weight 1 and every filter sample
// reflects onto the emitter), so the agreement is exact up to rounding.

TEST(PhysicsMirror, PerfectMirrorShowsTheEmitterRadianceExactly) {
  auto scene = make_scene(mirror_xml(16 /* spp */));
  const Color Le(1.7, 2.3, 0.31);
  const ImageBuffer aov = render_with(*scene, *make_aov(), options()).image;
  const ImageBuffer img = render_with(*scene, *make_path(PathParams{}), options()).image;
  double worst = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      ASSERT_EQ(aov.at(aov.channel("mirror_id"), x, y), 0.0) << "pixel " << x << "," << y << " misses the mirror";
      ASSERT_EQ(aov.at(aov.channel("through.shape_id"), x, y), 1.0) << "pixel " << x << "," << y;
      for (int c = 0; c < 3; ++c) {
        worst = std::max(worst, std::abs(img.at(c, x, y) - Le[c]));
        EXPECT_NEAR(img.at(c, x, y), Le[c], 1e-9) << "pixel (" << x << ", " << y << ") channel " << c
                                                  << ": rendered " << num(img.at(c, x, y)) << " vs emitter " << num(Le[c]);
      }
    }
  std::printf("[physics] mirror: every pixel equals the emitter radiance (1.7, 2.3, 0.31) within %.1e\n", worst);
}

}  // namespace
}  // namespace lfsim::render
