// The direct integrator's specular chains (render/src/integrators/direct.cpp):
// camera paths followed through mirrors and smooth glass to the first
// non-delta surface. Each test compares with a value derived here from the
// geometry (docs/design.md "Mirror facets", Snell and Fresnel), not from the
// renderer's code.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "lfsim/core/camera.h"
#include "lfsim/core/error.h"
#include "lfsim/render/integrators.h"
#include "lfsim/render/renderer.h"
#include "lfsim/render/scene.h"
#include "lfsim/scenes/loader.h"

#include "xml_number.h"

namespace lfsim::render {
namespace {

using test::num;

std::unique_ptr<Scene> make_scene(const std::string& xml, const std::string& integrator = "") {
  const scenes::NodePtr root = scenes::load_scene_string(xml, std::filesystem::temp_directory_path());
  SceneOptions options;
  options.integrator_override = integrator;
  return build_scene(*root, options);
}

RenderOptions quiet() {
  RenderOptions o;
  o.threads = 2;
  o.progress = false;
  o.quiet = true;
  return o;
}

std::string matrix_xml(const Mat4& m) {
  std::string s = "<matrix value=\"";
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) s += num(m(r, c)) + (r == 3 && c == 3 ? "" : " ");
  return s + "\"/>";
}

std::string sampler_film(int w, int h, int spp, const std::string& rfilter) {
  return "<sampler type=\"independent\"><integer name=\"sample_count\" value=\"" + std::to_string(spp) +
         "\"/><integer name=\"seed\" value=\"5\"/></sampler><film type=\"hdrfilm\"><integer name=\"width\" value=\"" +
         std::to_string(w) + "\"/><integer name=\"height\" value=\"" + std::to_string(h) + "\"/>" + rfilter +
         "</film>";
}

// ---------------------------------------------------------------------------
// (a) A tag seen in a flat mirror is the tag seen from the virtual camera
// T_world_virtual = M_f T_world_cam diag(-1, 1, 1, 1), with the image flipped
// (x' = W - 1 - x) and cx' = W - 1 - cx, times the mirror's reflectance. The
// tag is lit by a directional light (the same irradiance everywhere on it,
// so that where a sample lands inside a pixel does not matter) and fills the
// view; the box filter gives exact pixel footprints, which the mirror must
// reflect for the two images to agree to rounding.

struct MirrorSetup {
  static constexpr int kW = 64, kH = 48;
  static constexpr double kF = 50, kCx = 31.3, kCy = 24.1, kReflectance = 0.8;
  Mat4 T_world_cam = Mat4::Identity();  // OpenCV axes at the origin, looking along +z
  Vec3 n = Vec3(0, 0, -1);              // mirror normal, toward the camera
  double d = -2;                        // the mirror plane n . x = d (z = 2)

  std::string sensor(const Mat4& T_world, double cx) const {
    return "<sensor type=\"opencv\"><float name=\"fx\" value=\"" + num(kF) + "\"/><float name=\"fy\" value=\"" +
           num(kF) + "\"/><float name=\"cx\" value=\"" + num(cx) + "\"/><float name=\"cy\" value=\"" + num(kCy) +
           "\"/><transform name=\"to_world\">" + matrix_xml(T_world) + "</transform>" +
           sampler_film(kW, kH, 2, "<rfilter type=\"box\"/>") + "</sensor>";
  }
  // The tag 0.5 m behind the camera facing the mirror, its white margin wide
  // enough to fill the reflected view; the light comes in 70 deg off the
  // tag's normal so that its shadow rays pass beside the mirror.
  static std::string tag_and_light() {
    const double a = 70 * kPi / 180;
    return "<shape type=\"apriltag\"><integer name=\"id\" value=\"7\"/><float name=\"size\" value=\"1.6\"/>"
           "<float name=\"border\" value=\"3\"/>"
           "<transform name=\"to_world\"><lookat origin=\"0.1, -0.05, -0.5\" target=\"0.1, -0.05, -1.5\" "
           "up=\"0, -1, 0\"/></transform></shape>"
           "<emitter type=\"directional\"><vector name=\"direction\" x=\"" + num(-std::sin(a)) + "\" y=\"0\" z=\"" +
           num(-std::cos(a)) + "\"/><rgb name=\"irradiance\" value=\"3, 2, 1\"/></emitter>";
  }
  std::string mirrored_xml() const {
    return "<scene version=\"3.0.0\">" + sensor(T_world_cam, kCx) + tag_and_light() +
           "<shape type=\"rectangle\" id=\"mirror\"><boolean name=\"flip_normals\" value=\"true\"/>"
           "<transform name=\"to_world\"><scale x=\"1.6\" y=\"1.3\"/><translate z=\"" + num(-d) +
           "\"/></transform><bsdf type=\"conductor\"><float name=\"specular_reflectance\" value=\"" +
           num(kReflectance) + "\"/></bsdf></shape></scene>";
  }
  std::string virtual_xml() const {
    Mat4 M = Mat4::Identity();
    M.topLeftCorner<3, 3>() -= 2 * n * n.transpose();
    M.topRightCorner<3, 1>() = 2 * d * n;
    const Mat4 T_world_virtual = M * T_world_cam * Vec4(-1, 1, 1, 1).asDiagonal();
    return "<scene version=\"3.0.0\">" + sensor(T_world_virtual, kW - 1 - kCx) + tag_and_light() + "</scene>";
  }
};

TEST(SpecularChain, MirrorSeenTagIsTheVirtualCamerasFlippedImageTimesReflectance) {
  const MirrorSetup s;
  auto mirrored = make_scene(s.mirrored_xml());
  auto virt = make_scene(s.virtual_xml());
  const ImageBuffer a = render_with(*mirrored, *make_direct(DirectParams{}), quiet()).image;
  const ImageBuffer b = render_with(*virt, *make_direct(DirectParams{}), quiet()).image;
  double worst = 0, lo = kInf, hi = 0;
  for (int y = 0; y < s.kH; ++y)
    for (int x = 0; x < s.kW; ++x)
      for (int c = 0; c < 3; ++c) {
        const double m = a.at(c, x, y), v = b.at(c, s.kW - 1 - x, y);
        lo = std::min(lo, v), hi = std::max(hi, v);
        worst = std::max(worst, std::abs(m - s.kReflectance * v));
        ASSERT_NEAR(m, s.kReflectance * v, 1e-9 * std::max(1.0, v))
            << "pixel (" << x << ", " << y << ") channel " << c << ": through the mirror " << num(m)
            << ", virtual camera at (" << s.kW - 1 - x << ", " << y << ") " << num(v) << " x " << s.kReflectance;
      }
  // The comparison means something: the tag's pattern spans dark and light
  // pixels, and an unflipped comparison differs.
  EXPECT_LT(lo, 0.2 * hi) << "the view should contain black cells and the white margin";
  double unflipped = 0;
  for (int y = 0; y < s.kH; ++y)
    for (int x = 0; x < s.kW; ++x)
      unflipped = std::max(unflipped, std::abs(a.at(0, x, y) - s.kReflectance * b.at(0, x, y)));
  EXPECT_GT(unflipped, 0.1 * hi);
  std::printf("[specular chain] mirror vs virtual camera: worst |difference| %.2e (pixel values %.3g..%.3g)\n", worst,
              lo, hi);
}

// ---------------------------------------------------------------------------
// (b) A tilted glass slab in front of a half-plane emitter. Pixel-centre rays
// (a Gaussian filter of 1e-7 px) refract by Snell into the slab and out of it
// parallel to themselves, shifted sideways; a pixel is lit exactly when its
// shifted ray lands on the emitter. Through the slab the expected radiance
// is Le (1 - F)^2 sum_k F^2k = Le (1 - F) / (1 + F) (k internal reflection
// pairs; both interfaces see the same angle), with F the unpolarised Fresnel
// reflectance; the n^2 radiance factors of entering and leaving cancel.

Vec3 refract(const Vec3& d, const Vec3& m, double eta) {  // m faces the ray, eta = n_i / n_t
  const double ci = -m.dot(d);
  const double s2 = eta * eta * (1 - ci * ci);
  return eta * d + (eta * ci - std::sqrt(1 - s2)) * m;
}
double fresnel(double cos_i, double n) {  // from air into index n
  const double sin_t = std::sqrt(1 - cos_i * cos_i) / n, cos_t = std::sqrt(1 - sin_t * sin_t);
  const double rs = (cos_i - n * cos_t) / (cos_i + n * cos_t), rp = (n * cos_i - cos_t) / (n * cos_i + cos_t);
  return 0.5 * (rs * rs + rp * rp);
}

TEST(SpecularChain, GlassSlabShiftsTheLitRegionAsSnellPredicts) {
  constexpr double kIor = 1.5, kThickness = 0.3, kTiltDeg = 35, kReceiverZ = 3, kF = 30, kLe = 2;
  constexpr int kW = 24, kH = 24, kSpp = 128;
  const Vec3 centre(0, 0, 1.2);
  const Vec3 n = Eigen::AngleAxisd(kTiltDeg * kPi / 180, Vec3::UnitY()) * Vec3::UnitZ();
  const CameraModel cam = CameraModel::pinhole(kW, kH, kF, kF);
  // Where each pixel-centre ray meets the receiver plane after the slab
  // (Snell) and without it (a straight line).
  std::vector<double> x_snell(kW * kH), x_straight(kW * kH), expected(kW * kH);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const Vec3 d = cam.unproject(Vec2(x, y))->normalized();
      const Vec3 p1 = ((n.dot(centre) - kThickness / 2) / n.dot(d)) * d;
      const Vec3 d1 = refract(d, -n, 1 / kIor);
      const Vec3 p2 = p1 + ((n.dot(centre) + kThickness / 2 - n.dot(p1)) / n.dot(d1)) * d1;
      const Vec3 d2 = refract(d1, -n, kIor);
      x_snell[y * kW + x] = (p2 + ((kReceiverZ - p2.z()) / d2.z()) * d2).x();
      x_straight[y * kW + x] = (kReceiverZ / d.z()) * d.x();
      const double F = fresnel(n.dot(d), kIor);
      expected[y * kW + x] = kLe * (1 - F) / (1 + F);
    }
  // The emitter covers x > edge. Along x, a ray that reflects twice inside
  // the slab lands short of the straight line and the straight line short
  // of the refracted ray (the in-plane drift inside the glass is 2 t tan(tt)
  // per reflected pair, toward -x here), so a pixel that Snell leaves dark
  // stays exactly black. The edge sits between the straight and the
  // refracted landing points of one column, 3 mm from every landing point,
  // so that Snell and a straight line disagree there.
  const int col = kW / 2 - 6;
  double lo = kInf, hi = -kInf;
  for (int y = 0; y < kH; ++y) lo = std::min(lo, x_snell[y * kW + col]), hi = std::max(hi, x_straight[y * kW + col]);
  ASSERT_GT(lo - hi, 0.01) << "the slab's shift should exceed the column's spread";
  const double edge = 0.5 * (lo + hi);
  for (double xs : x_snell) ASSERT_GT(std::abs(xs - edge), 0.003);
  const std::string xml =
      "<scene version=\"3.0.0\"><integrator type=\"direct\"/>"
      "<sensor type=\"opencv\"><float name=\"fx\" value=\"" + num(kF) + "\"/><float name=\"fy\" value=\"" + num(kF) +
      "\"/>" +
      sampler_film(kW, kH, kSpp, "<rfilter type=\"gaussian\"><float name=\"stddev\" value=\"1e-7\"/></rfilter>") +
      "</sensor>"
      "<shape type=\"cube\"><transform name=\"to_world\"><scale x=\"3\" y=\"3\" z=\"" + num(kThickness / 2) +
      "\"/><rotate y=\"1\" angle=\"" + num(kTiltDeg) + "\"/><translate x=\"" + num(centre.x()) + "\" y=\"" +
      num(centre.y()) + "\" z=\"" + num(centre.z()) + "\"/></transform>"
      "<bsdf type=\"dielectric\"><float name=\"int_ior\" value=\"" + num(kIor) +
      "\"/><float name=\"ext_ior\" value=\"1\"/></bsdf></shape>"
      "<shape type=\"rectangle\"><boolean name=\"flip_normals\" value=\"true\"/><transform name=\"to_world\">"
      "<scale value=\"20\"/><translate x=\"" + num(edge + 20) + "\" z=\"" + num(kReceiverZ) + "\"/></transform>"
      "<bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"0\"/></bsdf>"
      "<emitter type=\"area\"><rgb name=\"radiance\" value=\"" + num(kLe) + "\"/></emitter></shape></scene>";
  auto scene = make_scene(xml);
  const ImageBuffer img = render(*scene, quiet()).image;
  int lit = 0, disagree = 0;
  double sum_ratio = 0, sum_ratio2 = 0;
  int deep = 0;
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) {
      const int i = y * kW + x;
      const double v = img.at(0, x, y);
      const bool on = x_snell[i] > edge;
      disagree += on != (x_straight[i] > edge);
      if (!on) {
        EXPECT_EQ(v, 0.0) << "pixel (" << x << ", " << y << "): Snell puts its ray beside the emitter";
        continue;
      }
      ++lit;
      EXPECT_GT(v, 0.5 * expected[i]) << "pixel (" << x << ", " << y << "): Snell puts its ray on the emitter";
      if (x_snell[i] > edge + 1.0) {  // far from the edge: internal reflections land on the emitter too
        sum_ratio += v / expected[i], sum_ratio2 += (v / expected[i]) * (v / expected[i]);
        ++deep;
      }
    }
  EXPECT_EQ(disagree, kH) << "the edge column must tell Snell from a straight line";
  ASSERT_GT(deep, 100);
  const double mean = sum_ratio / deep, sd = std::sqrt(std::max(0.0, sum_ratio2 / deep - mean * mean));
  const double se = sd / std::sqrt(static_cast<double>(deep));
  EXPECT_LT(std::abs(mean - 1), 4 * se + 1e-12)
      << "rendered / Le (1 - F) / (1 + F): mean " << num(mean) << " +- " << num(se);
  EXPECT_LT(se, 0.005) << "the check must tell the Fresnel loss (about 8 %) from none";
  std::printf("[specular chain] glass slab: %d lit pixels, the edge column flips by Snell; far from the edge "
              "rendered / Le (1-F)/(1+F) = %.4f +- %.4f\n", lit, mean, se);
}

// ---------------------------------------------------------------------------
// (c) A mirror furnace: a closed box whose inner walls are mirrors of
// reflectance rho that also emit Le. Every camera path bounces from mirror to
// mirror, so direct with chains of K delta surfaces sees Le sum_{k<=K} rho^k
// = Le (1 - rho^(K+1)) / (1 - rho) exactly (no random choice anywhere), which
// tends to the furnace's Le / (1 - rho); hide_emitters drops the k = 0 term.

std::string mirror_furnace_xml(double rho, double Le) {
  return "<scene version=\"3.0.0\"><sensor type=\"perspective\"><float name=\"fov\" value=\"80\"/>"
         "<transform name=\"to_world\"><lookat origin=\"0.1, 0.2, 0.3\" target=\"0.5, -0.3, -1\" up=\"0, 1, 0\"/>"
         "</transform>" + sampler_film(16, 12, 2, "") + "</sensor>"
         "<shape type=\"cube\"><boolean name=\"flip_normals\" value=\"true\"/>"
         "<bsdf type=\"conductor\"><float name=\"specular_reflectance\" value=\"" + num(rho) + "\"/></bsdf>"
         "<emitter type=\"area\"><rgb name=\"radiance\" value=\"" + num(Le) + "\"/></emitter></shape></scene>";
}

TEST(SpecularChain, MirrorFurnaceSumsTheChainInClosedForm) {
  constexpr double kRho = 0.6, kLe = 0.7;
  auto scene = make_scene(mirror_furnace_xml(kRho, kLe));
  for (int K : {0, 1, 8})
    for (bool hide : {false, true}) {
      DirectParams p;
      p.max_specular = K;
      p.hide_emitters = hide;
      const ImageBuffer img = render_with(*scene, *make_direct(p), quiet()).image;
      const double expected = kLe * (1 - std::pow(kRho, K + 1)) / (1 - kRho) - (hide ? kLe : 0.0);
      for (int y = 0; y < img.height; ++y)
        for (int x = 0; x < img.width; ++x)
          ASSERT_NEAR(img.at(1, x, y), expected, 1e-12 * (1 + expected))
              << "max_specular " << K << (hide ? ", emitters hidden" : "") << ", pixel (" << x << ", " << y << ")";
    }
  // Long chains reach the furnace's closed form (a chain that slips through
  // a cube edge after some 30 bounces loses rho^30 of it: below 1e-6).
  DirectParams p;
  p.max_specular = 60;
  const ImageBuffer img = render_with(*scene, *make_direct(p), quiet()).image;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x)
      ASSERT_NEAR(img.at(0, x, y), kLe / (1 - kRho), 1e-6) << "pixel (" << x << ", " << y << ")";
}

// ---------------------------------------------------------------------------
// A mixed surface: smooth plastic (a diffuse base under a delta
// coating). Direct lights the base as before and adds the emitter the
// coating reflects (a BSDF sample in the delta lobe, weight 1); path, which
// also lacks other light here (a black room), agrees within noise.

TEST(SpecularChain, SmoothPlasticAddsTheReflectedEmitterAndMatchesPath) {
  const std::string xml =
      "<scene version=\"3.0.0\"><sensor type=\"perspective\"><float name=\"fov\" value=\"30\"/>"
      "<transform name=\"to_world\"><lookat origin=\"0, 1, 3\" target=\"0, 0, 0\" up=\"0, 1, 0\"/></transform>" +
      sampler_film(24, 24, 64, "") +
      "</sensor>"
      "<shape type=\"rectangle\"><transform name=\"to_world\"><scale value=\"2\"/><rotate x=\"1\" angle=\"-90\"/>"
      "</transform><bsdf type=\"plastic\"/></shape>"
      "<shape type=\"rectangle\"><transform name=\"to_world\"><scale value=\"4\"/><rotate x=\"1\" angle=\"20\"/>"
      "<translate y=\"1.3\" z=\"-4\"/></transform><bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"0\"/></bsdf>"
      "<emitter type=\"area\"><rgb name=\"radiance\" value=\"1\"/></emitter></shape></scene>";
  auto scene = make_scene(xml);
  const ImageBuffer d = render_with(*scene, *make_direct(DirectParams{}), quiet()).image;
  const ImageBuffer p = render_with(*scene, *make_path(PathParams{}), quiet()).image;
  double sd = 0, sp = 0;
  for (int y = 0; y < d.height; ++y)
    for (int x = 0; x < d.width; ++x) sd += d.at(1, x, y), sp += p.at(1, x, y);
  ASSERT_GT(sp, 0);
  EXPECT_NEAR(sd / sp, 1.0, 0.03) << "direct " << num(sd) << " vs path " << num(sp);
}

// A negative chain length is bad input, refused at its parameter.
TEST(SpecularChain, NegativeMaxSpecularIsRefused) {
  const std::string xml = "<scene version=\"3.0.0\"><integrator type=\"direct\"><integer name=\"max_specular\" "
                          "value=\"-1\"/></integrator><sensor type=\"perspective\">" +
                          sampler_film(8, 8, 1, "") + "</sensor><emitter type=\"constant\"/></scene>";
  try {
    make_scene(xml);
    ADD_FAILURE() << "max_specular -1 accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("max_specular"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace lfsim::render
