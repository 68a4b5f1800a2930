// shapegroup and instance (Mitsuba 3 instancing) against independent truths:
//  - an instanced rectangle, cube and smooth mesh under a non-uniform scale,
//    rotation and translation (and a mirroring one) give the same points,
//    distances, geometric normals, uv and flat shading normals as the shape
//    placed directly with the same to_world, to 1e-9, for random rays; smooth
//    shading normals are those of the untransformed mesh mapped by the
//    inverse transpose (the hit found by a second, identity-placed scene);
//    the cylinder (an Embree user geometry) under a similarity;
//  - an instanced sphere under a non-uniform scale is the ellipsoid solved
//    here in closed form (point, normal, distance, uv);
//  - a rendered scene of instances against the same shapes placed directly
//    (path integrator, and aov layers through packets and single rays);
//  - a group instanced N times is built once: Embree geometries counted,
//    Embree's memory measured by its device monitor;
//  - shadow rays see instances; the scene's bounds hold them;
//  - refusals (Mitsuba 3's and lfsim's) name the file and line.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <unistd.h>

#include <Eigen/Geometry>

#include "lfsim/core/error.h"
#include "lfsim/render/base/bsdf.h"
#include "lfsim/render/integrators.h"
#include "lfsim/render/renderer.h"
#include "lfsim/render/scene.h"
#include "lfsim/render/shapes.h"
#include "lfsim/scenes/loader.h"
#include "scratch_dir.h"

#include "xml_number.h"

namespace lfsim::render {
namespace {

namespace fs = std::filesystem;

// ---------------------------------------------------------------------------
// Helpers
// ---------------------------------------------------------------------------

using test::ScratchDir;

using test::num;

// A to_world as a <matrix>, so that both scenes of a comparison read the
// same numbers.
std::string matrix_xml(const Mat4& m) {
  std::string s = "<transform name=\"to_world\"><matrix value=\"";
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) s += num(m(r, c)) + (r == 3 && c == 3 ? "" : " ");
  return s + "\"/></transform>";
}

Mat4 affine(const Mat3& lin, const Vec3& t) {
  Mat4 m = Mat4::Identity();
  m.topLeftCorner<3, 3>() = lin;
  m.topRightCorner<3, 1>() = t;
  return m;
}

Mat3 rotation(const Vec3& axis, double angle) { return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix(); }

// Non-uniform scale, then a rotation, then a translation.
Mat4 skewed_placement() {
  return affine(rotation(Vec3(1, 2, 3), 0.65) * Vec3(1.7, 0.6, 1.25).asDiagonal(), Vec3(0.3, -0.2, 4.0));
}
// The same with a reflection (negative determinant).
Mat4 mirrored_placement() {
  return affine(rotation(Vec3(-2, 1, 0.5), 1.1) * Vec3(-1.3, 0.8, 1.1).asDiagonal(), Vec3(-0.4, 0.5, 3.5));
}

const char* kSensor = R"(<sensor type="perspective">
    <transform name="to_world"><lookat origin="0, 0, -6" target="0, 0, 4" up="0, 1, 0"/></transform>
    <film type="hdrfilm"><integer name="width" value="4"/><integer name="height" value="4"/></film>
  </sensor>)";

std::unique_ptr<Scene> scene_with(const std::string& body, const fs::path& dir = LFSIM_TEST_DATA) {
  const std::string xml = std::string("<scene version=\"3.0.0\">\n  ") + kSensor + "\n" + body + "\n</scene>\n";
  return build_scene(*scenes::load_scene_string(xml, dir), SceneOptions{});
}

std::string instanced(const std::string& member, const Mat4& to_world) {
  return "<shape type=\"shapegroup\" id=\"g\">" + member + "</shape>\n<shape type=\"instance\"><ref id=\"g\"/>" +
         matrix_xml(to_world) + "</shape>";
}

// A ray from a random point on a sphere of radius 12 around `target`
// towards it.
Ray ray_towards(const Vec3& target, std::mt19937_64& rng) {
  std::normal_distribution<double> g;
  const Vec3 dir = Vec3(g(rng), g(rng), g(rng)).normalized();
  Ray r;
  r.o = target + 12 * dir;
  r.d = (target - r.o).normalized();
  return r;
}

std::string num_vec(const Vec3& v) { return num(v.x()) + ", " + num(v.y()) + ", " + num(v.z()); }

double dist(const Vec3& a, const Vec3& b) { return (a - b).norm(); }

// A height field z = 0.25 sin(2x) cos(3y) over [-1, 1]^2 as OBJ, without
// normals: the loader gives it smooth angle-weighted ones.
std::string bumpy_obj(int n) {
  std::string s;
  for (int j = 0; j <= n; ++j)
    for (int i = 0; i <= n; ++i) {
      const double x = -1 + 2.0 * i / n, y = -1 + 2.0 * j / n;
      s += "v " + num(x) + " " + num(y) + " " + num(0.25 * std::sin(2 * x) * std::cos(3 * y)) + "\n";
    }
  for (int j = 0; j < n; ++j)
    for (int i = 0; i < n; ++i) {
      const int a = j * (n + 1) + i + 1, b = a + 1, c = a + n + 2, d = a + n + 1;
      s += "f " + std::to_string(a) + " " + std::to_string(b) + " " + std::to_string(c) + " " + std::to_string(d) + "\n";
    }
  return s;
}

// ---------------------------------------------------------------------------
// Geometry of instanced hits
// ---------------------------------------------------------------------------

struct Agreement {
  int rays = 0, both = 0, mismatched = 0, grazing = 0;
  double dp = 0, dng = 0, dsh = 0, duv = 0, dt = 0;
};

// Instanced against direct placement of one shape, rays aimed at
// `target_local` points mapped by to_world.
Agreement compare_placements(const Scene& inst, const Scene& direct, const Mat4& to_world,
                             const std::function<Vec3(std::mt19937_64&)>& target_local, bool compare_shading,
                             int count) {
  std::mt19937_64 rng(20261218);
  Agreement a;
  const auto* instance = dynamic_cast<const InstanceShape*>(inst.shapes().at(0).get());
  EXPECT_NE(instance, nullptr);
  if (!instance) return a;
  const Shape* member = instance->group()->members().at(0).get();
  for (int k = 0; k < count; ++k) {
    const Vec3 target = (to_world * target_local(rng).homogeneous()).head<3>();
    const Ray r = ray_towards(target, rng);
    ++a.rays;
    SurfaceInteraction si, sd;
    const bool hi = inst.intersect(r, &si), hd = direct.intersect(r, &sd);
    if (hi != hd) {
      // A ray within a few float ulps of tangent: Embree's float ray in the
      // group's frame is not the float world ray, and the root may vanish.
      const SurfaceInteraction& h = hi ? si : sd;
      const double cos_n = std::abs(h.ng.dot(r.d));
      if (cos_n < 2e-3) {
        ++a.grazing;
      } else {
        ++a.mismatched;
        std::printf("  mismatch: only the %s placement hits, t %.9g, |cos| to the normal %.3g, local point %s\n",
                    hi ? "instanced" : "direct", h.t, cos_n,
                    num_vec((to_world.inverse() * h.p.homogeneous()).head<3>()).c_str());
      }
      continue;
    }
    if (!hi) continue;
    ++a.both;
    EXPECT_EQ(si.shape, member);
    EXPECT_EQ(si.shape->bsdf.get(), member->bsdf.get());
    EXPECT_EQ(si.shape_index, 0);
    a.dp = std::max(a.dp, dist(si.p, sd.p));
    a.dng = std::max(a.dng, dist(si.ng, sd.ng));
    a.duv = std::max(a.duv, (si.uv - sd.uv).norm());
    a.dt = std::max(a.dt, std::abs(si.t - sd.t));
    if (compare_shading) a.dsh = std::max(a.dsh, dist(si.sh.n, sd.sh.n));
    a.dp = std::max(a.dp, dist(si.p, r.o + si.t * r.d));  // t belongs to the world ray
  }
  return a;
}

void expect_agreement(const Agreement& a, const char* what) {
  std::printf("[instance %s] %d rays, %d hits, %d hit/miss mismatches (+ %d grazing, |cos| < 2e-3); max |dp| %.3g, "
              "|dng| %.3g, |dsh| %.3g, |duv| %.3g, |dt| %.3g\n",
              what, a.rays, a.both, a.mismatched, a.grazing, a.dp, a.dng, a.dsh, a.duv, a.dt);
  EXPECT_GT(a.both, a.rays * 9 / 10) << what;
  EXPECT_EQ(a.mismatched, 0) << what;
  EXPECT_LE(a.grazing, a.rays / 500) << what;
  EXPECT_LE(a.dp, 1e-9) << what;
  EXPECT_LE(a.dng, 1e-9) << what;
  EXPECT_LE(a.dsh, 1e-9) << what;
  EXPECT_LE(a.duv, 1e-9) << what;
  EXPECT_LE(a.dt, 1e-9) << what;
}

Vec3 in_square(std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-0.95, 0.95);
  return Vec3(u(rng), u(rng), 0);
}

TEST(Instance, RectangleMatchesDirectPlacementUnderSkewedAndMirroredMaps) {
  for (const Mat4& m : {skewed_placement(), mirrored_placement()}) {
    for (const char* flip : {"false", "true"}) {
      const std::string member = std::string("<shape type=\"rectangle\"><boolean name=\"flip_normals\" value=\"") +
                                 flip + "\"/><bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"0.3\"/></bsdf></shape>";
      const auto inst = scene_with(instanced(member, m));
      const auto direct = scene_with(std::string("<shape type=\"rectangle\"><boolean name=\"flip_normals\" value=\"") +
                                     flip + "\"/>" + matrix_xml(m) + "</shape>");
      const std::string what = std::string(m.topLeftCorner<3, 3>().determinant() < 0 ? "rectangle, mirrored" : "rectangle, skewed") +
                               ", flip_normals " + flip;
      expect_agreement(compare_placements(*inst, *direct, m, in_square, true, 4000), what.c_str());
    }
  }
}

TEST(Instance, CubeMatchesDirectPlacement) {
  std::uniform_real_distribution<double> u(-0.9, 0.9);
  const auto inside = [&u](std::mt19937_64& rng) { return Vec3(u(rng), u(rng), u(rng)); };
  for (const Mat4& m : {skewed_placement(), mirrored_placement()}) {
    const auto inst = scene_with(instanced("<shape type=\"cube\"/>", m));
    const auto direct = scene_with("<shape type=\"cube\">" + matrix_xml(m) + "</shape>");
    expect_agreement(compare_placements(*inst, *direct, m, inside, true, 4000),
                     m.topLeftCorner<3, 3>().determinant() < 0 ? "cube, mirrored" : "cube, skewed");
  }
}

TEST(Instance, SmoothMeshPointsAndNormalsMatchDirectPlacementAndTheGroupFrame) {
  ScratchDir dir;
  dir.write("bumpy.obj", bumpy_obj(12));
  const std::string obj = "<shape type=\"obj\"><string name=\"filename\" value=\"bumpy.obj\"/>";
  std::uniform_real_distribution<double> u(-0.9, 0.9);
  const auto on_surface = [&u](std::mt19937_64& rng) {
    const double x = u(rng), y = u(rng);
    return Vec3(x, y, 0.25 * std::sin(2 * x) * std::cos(3 * y));
  };
  // Skewed: points, distances and geometric normals as placed directly;
  // shading normals those of the identity-placed mesh at the local hit,
  // mapped by the inverse transpose.
  const Mat4 m = skewed_placement();
  const auto inst = scene_with(instanced(obj + "</shape>", m), dir.path());
  const auto direct = scene_with(obj + matrix_xml(m) + "</shape>", dir.path());
  const auto local = scene_with(obj + "</shape>", dir.path());
  expect_agreement(compare_placements(*inst, *direct, m, on_surface, false, 3000), "smooth mesh, skewed (geometry)");
  const Mat3 lin = m.topLeftCorner<3, 3>(), inv = lin.inverse();
  std::mt19937_64 rng(7);
  double dsh = 0;
  int hits = 0;
  for (int k = 0; k < 3000; ++k) {
    const Ray r = ray_towards((m * on_surface(rng).homogeneous()).head<3>(), rng);
    Ray rl;
    rl.o = inv * (r.o - m.topRightCorner<3, 1>());
    rl.d = (inv * r.d).normalized();
    SurfaceInteraction si, sl;
    if (!inst->intersect(r, &si) || !local->intersect(rl, &sl)) continue;
    ++hits;
    dsh = std::max(dsh, dist(si.sh.n, (inv.transpose() * sl.sh.n).normalized()));
    EXPECT_NEAR(si.sh.s.dot(si.sh.n), 0, 1e-12);
  }
  std::printf("[instance smooth mesh, skewed] %d hits, max |dsh| against the group frame %.3g\n", hits, dsh);
  EXPECT_GT(hits, 2700);
  EXPECT_LE(dsh, 1e-9);
  // A similarity (rotation, uniform scale): the smooth normals agree with
  // direct placement too (angle weights do not change).
  const Mat4 sim = affine(rotation(Vec3(0.3, -1, 2), 2.0) * 1.6, Vec3(0.5, 0.1, 3));
  const auto inst2 = scene_with(instanced(obj + "</shape>", sim), dir.path());
  const auto direct2 = scene_with(obj + matrix_xml(sim) + "</shape>", dir.path());
  expect_agreement(compare_placements(*inst2, *direct2, sim, on_surface, true, 3000), "smooth mesh, similarity");
}

// The cylinder is an Embree user geometry: Embree hands its callbacks the
// ray in the group's frame. A cylinder placed directly takes a similarity
// (and a scale along its axis), so the instance's map is one here.
TEST(Instance, CylinderMatchesDirectPlacement) {
  const Mat4 m = affine(rotation(Vec3(1, -2, 0.5), 0.8) * 1.4, Vec3(0.2, 0.3, 4));
  const std::string cyl = "<shape type=\"cylinder\"><point name=\"p0\" z=\"-0.5\"/><point name=\"p1\" z=\"0.7\"/>"
                          "<float name=\"radius\" value=\"0.6\"/>";
  const auto inst = scene_with(instanced(cyl + "</shape>", m));
  const auto direct = scene_with(cyl + matrix_xml(m) + "</shape>");
  std::uniform_real_distribution<double> u(0, 1);
  const auto on_tube = [&u](std::mt19937_64& rng) {
    const double phi = 2 * kPi * u(rng);
    return Vec3(0.6 * std::cos(phi), 0.6 * std::sin(phi), -0.45 + 1.1 * u(rng));
  };
  expect_agreement(compare_placements(*inst, *direct, m, on_tube, true, 3000), "cylinder");
}

// |A^-1 (o + t d - T) - c| = r in closed form: the ellipsoid that a sphere
// (centre c, radius r) becomes under to_world = [A T].
TEST(Instance, SphereUnderNonUniformScaleIsTheExactEllipsoid) {
  const Mat4 m = skewed_placement();
  const Vec3 c(0.2, -0.1, 0.3);
  const double radius = 0.8;
  const auto scene = scene_with(instanced("<shape type=\"sphere\"><point name=\"center\" x=\"0.2\" y=\"-0.1\" z=\"0.3\"/>"
                                          "<float name=\"radius\" value=\"0.8\"/></shape>",
                                          m));
  const Mat3 inv = m.topLeftCorner<3, 3>().inverse();
  const Vec3 tr = m.topRightCorner<3, 1>();
  std::mt19937_64 rng(99);
  std::normal_distribution<double> g;
  double dp = 0, dn = 0, dt = 0, duv = 0;
  int hits = 0;
  const int count = 4000;
  for (int k = 0; k < count; ++k) {
    Vec3 q(g(rng), g(rng), g(rng));
    q = c + 0.7 * radius * std::cbrt(std::uniform_real_distribution<double>(0, 1)(rng)) * q.normalized();
    const Ray r = ray_towards((m * q.homogeneous()).head<3>(), rng);
    const Vec3 ol = inv * (r.o - tr) - c, dl = inv * r.d;
    const double a = dl.squaredNorm(), b = ol.dot(dl), cc = ol.squaredNorm() - radius * radius;
    const double t = (-b - std::sqrt(b * b - a * cc)) / a;
    const Vec3 pl = ol + t * dl;
    const Vec3 p = r.o + t * r.d;
    const Vec3 n = (inv.transpose() * pl).normalized();
    const Vec3 l = pl / radius;
    double phi = std::atan2(l.y(), l.x());
    if (phi < 0) phi += 2 * kPi;
    const Vec2 uv(phi / (2 * kPi), std::acos(std::clamp(l.z(), -1.0, 1.0)) / kPi);
    SurfaceInteraction si;
    ASSERT_TRUE(scene->intersect(r, &si)) << "ray " << k;
    ++hits;
    dp = std::max(dp, dist(si.p, p));
    dn = std::max({dn, dist(si.ng, n), dist(si.sh.n, n)});
    dt = std::max(dt, std::abs(si.t - t));
    duv = std::max(duv, (si.uv - uv).norm());
  }
  std::printf("[instance sphere -> ellipsoid] %d hits; max |dp| %.3g, |dn| %.3g, |dt| %.3g, |duv| %.3g\n", hits, dp, dn,
              dt, duv);
  EXPECT_EQ(hits, count);
  EXPECT_LE(dp, 1e-9);
  EXPECT_LE(dn, 1e-9);
  EXPECT_LE(dt, 1e-9);
  EXPECT_LE(duv, 1e-9);
}

// Several members: each hit names its own member, BSDF and primitive.
TEST(Instance, EachMemberKeepsItsBsdfAndTheHitNamesTheInstance) {
  const auto scene = scene_with(R"(
    <shape type="rectangle" id="floor"><transform name="to_world"><translate z="9"/></transform></shape>
    <shape type="shapegroup" id="pair">
      <shape type="cube" id="box"><transform name="to_world"><scale value="0.3"/><translate x="-0.6"/></transform>
        <bsdf type="diffuse"><rgb name="reflectance" value="0.2"/></bsdf></shape>
      <shape type="sphere" id="ball"><point name="center" x="0.6"/><float name="radius" value="0.3"/>
        <bsdf type="conductor"/></shape>
    </shape>
    <shape type="instance" id="left"><ref id="pair"/><transform name="to_world"><translate x="-1.5" z="3"/></transform></shape>
    <shape type="instance" id="right"><ref id="pair"/><transform name="to_world"><rotate z="1" angle="180"/><translate x="1.5" z="3"/></transform></shape>)");
  ASSERT_EQ(scene->shapes().size(), 3u);  // floor and two instances; the group is not rendered by itself
  const auto& left = dynamic_cast<const InstanceShape&>(*scene->shapes()[1]);
  const auto& right = dynamic_cast<const InstanceShape&>(*scene->shapes()[2]);
  EXPECT_EQ(left.group().get(), right.group().get());
  const Shape* box = left.group()->members()[0].get();
  const Shape* ball = left.group()->members()[1].get();
  EXPECT_EQ(box->name, "box");
  EXPECT_EQ(ball->name, "ball");
  // The conductor makes the scene need specular paths; scans over shapes() see it through the instance.
  EXPECT_TRUE(scene->has_delta_bsdf());
  EXPECT_TRUE(left.bsdf && left.bsdf->has_delta());
  struct Case {
    Vec3 target;
    int shape_index;
    const Shape* member;
  };
  // left: box at x = -2.1, ball at x = -0.9; right (turned half a turn about z): ball at 0.9, box at 2.1.
  for (const Case& c : {Case{Vec3(-2.1, 0, 3), 1, box}, Case{Vec3(-0.9, 0, 3), 1, ball},
                        Case{Vec3(0.9, 0, 3), 2, ball}, Case{Vec3(2.1, 0, 3), 2, box}}) {
    Ray r;
    r.o = Vec3(c.target.x(), c.target.y(), -5);
    SurfaceInteraction si;
    ASSERT_TRUE(scene->intersect(r, &si));
    EXPECT_EQ(si.shape_index, c.shape_index);
    EXPECT_EQ(si.shape, c.member);
    EXPECT_EQ(si.shape->bsdf.get(), c.member->bsdf.get());
    EXPECT_EQ(si.shape->emitter, nullptr);
    // Front faces toward the ray: the box's face at z = 3 - 0.3 and the ball's pole.
    EXPECT_NEAR(si.p.z(), 2.7, 1e-12);
    EXPECT_NEAR(dist(si.ng, Vec3(0, 0, -1)), 0, 1e-12);
    // The hit's (shape_index, prim_index) give it back through finish_hit,
    // as the aov integrator refines hits.
    SurfaceInteraction again;
    ASSERT_TRUE(scene->finish_hit(r, static_cast<unsigned>(si.shape_index), static_cast<unsigned>(si.prim_index),
                                  static_cast<float>(si.t), &again));
    EXPECT_EQ(again.shape, si.shape);
    EXPECT_LE(dist(again.p, si.p), 1e-12);
    // Embree's own ids (instID and a group-local geomID) give the same hit.
    RTCIntersectContext ctx;
    rtcInitIntersectContext(&ctx);
    RTCRayHit rh{};
    rh.ray.org_x = static_cast<float>(r.o.x());
    rh.ray.org_y = static_cast<float>(r.o.y());
    rh.ray.org_z = static_cast<float>(r.o.z());
    rh.ray.dir_z = 1;
    rh.ray.tfar = std::numeric_limits<float>::infinity();
    rh.ray.mask = 0xFFFFFFFFu;
    rh.hit.geomID = rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(scene->embree_scene(), &ctx, &rh);
    EXPECT_EQ(rh.hit.instID[0], static_cast<unsigned>(c.shape_index));
    EXPECT_GE(rh.hit.geomID, scene->shapes().size());
    SurfaceInteraction with_inst;
    ASSERT_TRUE(scene->finish_hit(r, rh.hit.instID[0], rh.hit.geomID, rh.hit.primID, rh.ray.tfar, &with_inst));
    EXPECT_EQ(with_inst.shape, si.shape);
    EXPECT_EQ(with_inst.shape_index, si.shape_index);
    EXPECT_LE(dist(with_inst.p, si.p), 1e-12);
  }
}

TEST(Instance, ShadowRaysSeeInstancesAndTheBoundsHoldThem) {
  const auto scene = scene_with(R"(
    <shape type="shapegroup" id="g"><shape type="cube"/></shape>
    <shape type="instance"><ref id="g"/><transform name="to_world"><scale x="2" y="0.5" z="1"/><rotate z="1" angle="90"/><translate x="5" z="2"/></transform></shape>
    <shape type="rectangle"><transform name="to_world"><translate z="-4"/></transform></shape>)");
  // The cube scaled to [-2, 2] x [-0.5, 0.5] x [-1, 1], turned a quarter about z
  // ([-0.5, 0.5] x [-2, 2] x [-1, 1]) and moved: with the rectangle at z = -4.
  const Vec3 lo = scene->bounds_min(), hi = scene->bounds_max();
  EXPECT_LE(dist(lo, Vec3(-1, -2, -4)), 1e-12) << lo.transpose();
  EXPECT_LE(dist(hi, Vec3(5.5, 2, 3)), 1e-12) << hi.transpose();
  Ray blocked;
  blocked.o = Vec3(5, 1.9, -3);
  blocked.d = Vec3(0, 0, 1);
  blocked.tmax = 10;
  EXPECT_TRUE(scene->occluded(blocked));
  Ray beside = blocked;
  beside.o = Vec3(5, 2.1, -3);  // just outside the turned, scaled cube
  EXPECT_FALSE(scene->occluded(beside));
  Ray short_ray = blocked;
  short_ray.tmax = 3.9;  // ends before the cube's face at z = 1
  EXPECT_FALSE(scene->occluded(short_ray));
}

// ---------------------------------------------------------------------------
// Rendering: instances against the same shapes placed directly
// ---------------------------------------------------------------------------

struct Placed {
  std::string type_and_params;  // inside <shape ...>, before the transform
  Mat4 member;
};

std::string render_scene(bool instances, const std::string& integrator) {
  const std::vector<Placed> members = {
      {"type=\"cube\"><bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"0.7, 0.3, 0.2\"/></bsdf",
       affine(Vec3(0.4, 0.25, 0.3).asDiagonal(), Vec3(-0.3, 0, 0))},
      {"type=\"sphere\"><float name=\"radius\" value=\"0.35\"/><bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"0.2, 0.5, 0.8\"/></bsdf",
       affine(Mat3::Identity(), Vec3(0.45, 0.1, 0))},
      {"type=\"rectangle\"><bsdf type=\"conductor\"/",
       affine(rotation(Vec3(1, 0, 0), 0.4) * 0.3, Vec3(0, 0.55, 0.2))}};
  // Rigid placements with a uniform scale: a sphere placed directly takes no other.
  const std::vector<Mat4> places = {affine(rotation(Vec3(0, 1, 0), 0.5), Vec3(-1.1, -0.3, 4)),
                                    affine(rotation(Vec3(1, 1, 0), -0.7) * 1.3, Vec3(0.2, 0.2, 5)),
                                    affine(rotation(Vec3(0, 0, 1), 2.5) * 0.8, Vec3(1.2, -0.5, 3.6))};
  std::string s = std::string("<scene version=\"3.0.0\">\n") + "<integrator type=\"" + integrator +
                  "\"><integer name=\"max_depth\" value=\"4\"/></integrator>\n" +
                  R"(<sensor type="perspective"><float name="fov" value="45"/>
    <transform name="to_world"><lookat origin="0, 0.5, -1" target="0, 0, 4" up="0, 1, 0"/></transform>
    <sampler type="independent"><integer name="sample_count" value="8"/></sampler>
    <film type="hdrfilm"><integer name="width" value="48"/><integer name="height" value="36"/></film>
  </sensor>
  <shape type="rectangle"><transform name="to_world"><scale value="6"/><rotate x="1" angle="-90"/><translate y="-1" z="4"/></transform></shape>
  <shape type="rectangle"><transform name="to_world"><rotate x="1" angle="90"/><translate y="3"/></transform>
    <emitter type="area"><rgb name="radiance" value="6"/></emitter></shape>
  <emitter type="constant"><rgb name="radiance" value="0.1"/></emitter>
)";
  if (instances) {
    s += "<shape type=\"shapegroup\" id=\"g\">\n";
    for (const Placed& p : members) s += "  <shape " + p.type_and_params + ">" + matrix_xml(p.member) + "</shape>\n";
    s += "</shape>\n";
    for (const Mat4& place : places) s += "<shape type=\"instance\"><ref id=\"g\"/>" + matrix_xml(place) + "</shape>\n";
  } else {
    for (const Mat4& place : places)
      for (const Placed& p : members)
        s += "<shape " + p.type_and_params + ">" + matrix_xml(place * p.member) + "</shape>\n";
  }
  if (integrator == "aov") {
    // aov takes no max_depth
    const std::string from = "<integer name=\"max_depth\" value=\"4\"/>";
    s.erase(s.find(from), from.size());
  }
  return s + "</scene>\n";
}

ImageBuffer render_xml(const std::string& xml, const Integrator* integrator = nullptr) {
  const auto scene = build_scene(*scenes::load_scene_string(xml, LFSIM_TEST_DATA), SceneOptions{});
  RenderOptions opts;
  opts.threads = 2;
  opts.progress = false;
  opts.quiet = true;
  return integrator ? render_with(*scene, *integrator, opts).image : render(*scene, opts).image;
}

TEST(Instance, PathTracedImageEqualsDirectPlacement) {
  const ImageBuffer a = render_xml(render_scene(true, "path"));
  const ImageBuffer b = render_xml(render_scene(false, "path"));
  ASSERT_EQ(a.data.size(), b.data.size());
  double max_diff = 0, sum = 0;
  int differing = 0, exact = 0;
  const std::size_t pixels = static_cast<std::size_t>(a.width) * a.height;
  for (std::size_t i = 0; i < pixels; ++i) {
    double d = 0;
    for (std::size_t c = 0; c < a.channels.size(); ++c)
      d = std::max(d, std::abs(a.data[i * a.channels.size() + c] - b.data[i * a.channels.size() + c]));
    for (std::size_t c = 0; c < a.channels.size(); ++c) sum += a.data[i * a.channels.size() + c];
    max_diff = std::max(max_diff, d);
    if (d > 1e-9) ++differing;
    if (d == 0) ++exact;
  }
  std::printf("[instance render] %zu pixels: %d bit-identical, %d differ by > 1e-9, max difference %.3g (mean value %.3g)\n",
              pixels, exact, differing, max_diff, sum / (pixels * a.channels.size()));
  EXPECT_GT(sum, 0);
  // Embree traverses an instance with the float ray mapped into the group's
  // frame, and the hit is recomputed there in double: points and normals
  // agree to rounding (not bit for bit), so most pixels are identical and
  // the rest differ in the last bits. A float decision at a silhouette or a
  // grazing shadow ray could flip one path; allow a few such pixels.
  EXPECT_LE(differing, static_cast<int>(pixels / 100)) << "max difference " << max_diff;
}

TEST(Instance, AovLayersEqualDirectPlacementWithPacketsAndSingleRays) {
  const std::string xi = render_scene(true, "aov"), xd = render_scene(false, "aov");
  const auto packets = make_aov(true), single = make_aov(false);
  const ImageBuffer d = render_xml(xd, single.get());
  for (const Integrator* integ : {packets.get(), single.get()}) {
    const ImageBuffer a = render_xml(xi, integ);
    const int shape = a.channel("shape_id"), px = a.channel("position.X"), nx = a.channel("normal.X"),
              depth = a.channel("depth");
    int hits = 0, mismatched = 0;
    double dp = 0, dn = 0;
    for (int y = 0; y < a.height; ++y)
      for (int x = 0; x < a.width; ++x) {
        const double ai = a.at(shape, x, y), di = d.at(shape, x, y);
        // Direct shape k (k >= 2) is instance 2 + (k - 2) / 3; the two rectangles come first in both.
        const double expected = di < 2 ? di : 2 + std::floor((di - 2) / 3);
        if (ai != expected) {
          ++mismatched;
          continue;
        }
        if (ai < 0) continue;
        ++hits;
        for (int k = 0; k < 3; ++k) {
          dp = std::max(dp, std::abs(a.at(px + k, x, y) - d.at(px + k, x, y)));
          dn = std::max(dn, std::abs(a.at(nx + k, x, y) - d.at(nx + k, x, y)));
        }
        dp = std::max(dp, std::abs(a.at(depth, x, y) - d.at(depth, x, y)));
      }
    std::printf("[instance aov %s] %d hits, %d pixels on another shape, max |dp| %.3g, |dn| %.3g\n",
                integ == packets.get() ? "packets" : "single rays", hits, mismatched, dp, dn);
    EXPECT_GT(hits, a.width * a.height / 2);
    EXPECT_LE(mismatched, a.width * a.height / 200);
    EXPECT_LE(dp, 1e-9);
    EXPECT_LE(dn, 1e-9);
  }
}

// ---------------------------------------------------------------------------
// One copy of the geometry
// ---------------------------------------------------------------------------

TEST(Instance, AGroupInstancedManyTimesIsBuiltOnce) {
  ScratchDir dir;
  dir.write("grid.obj", bumpy_obj(80));  // 12 800 triangles
  const std::string mesh = "<shape type=\"obj\"><string name=\"filename\" value=\"grid.obj\"/>";
  const auto place = [](int k) { return affine(rotation(Vec3(0, 0, 1), 0.1 * k), Vec3(3.0 * (k % 8), 3.0 * (k / 8), 6)); };
  const auto instances = [&](int n) {
    std::string s = "<shape type=\"shapegroup\" id=\"g\">" + mesh + "</shape></shape>\n";
    for (int k = 0; k < n; ++k) s += "<shape type=\"instance\"><ref id=\"g\"/>" + matrix_xml(place(k)) + "</shape>\n";
    return scene_with(s, dir.path());
  };
  const auto copies = [&](int n) {
    std::string s;
    for (int k = 0; k < n; ++k) s += mesh + matrix_xml(place(k)) + "</shape>\n";
    return scene_with(s, dir.path());
  };
  const int n = 32;
  const auto i1 = instances(1), in = instances(n), c1 = copies(1), cn = copies(n);
  EXPECT_EQ(i1->embree_geometry_count(), 2u);                                // the mesh, one instance
  EXPECT_EQ(in->embree_geometry_count(), static_cast<std::size_t>(n) + 1);  // the mesh once, n instances
  EXPECT_EQ(in->embree_group_scene_count(), 1u);
  EXPECT_EQ(cn->embree_geometry_count(), static_cast<std::size_t>(n));
  const Shape* mesh0 = dynamic_cast<const InstanceShape&>(*in->shapes()[0]).group()->members()[0].get();
  for (const auto& s : in->shapes()) EXPECT_EQ(dynamic_cast<const InstanceShape&>(*s).group()->members()[0].get(), mesh0);
  const double per_copy = static_cast<double>(cn->embree_memory_bytes() - c1->embree_memory_bytes()) / (n - 1);
  const double per_instance = static_cast<double>(in->embree_memory_bytes() - i1->embree_memory_bytes()) / (n - 1);
  std::printf("[instance memory] Embree bytes: 1 instance %lld, %d instances %lld (%.0f per instance); 1 copy %lld, "
              "%d copies %lld (%.0f per copy)\n",
              static_cast<long long>(i1->embree_memory_bytes()), n, static_cast<long long>(in->embree_memory_bytes()),
              per_instance, static_cast<long long>(c1->embree_memory_bytes()), n,
              static_cast<long long>(cn->embree_memory_bytes()), per_copy);
  EXPECT_GT(per_copy, 12800 * 12.0);  // at least the index buffer of each copy
  EXPECT_LT(per_instance, 0.02 * per_copy);
  // And every instance is where it was put: a ray down onto the centre of each.
  for (int k = 0; k < n; ++k) {
    Ray r;
    const Vec3 c = place(k).topRightCorner<3, 1>();
    r.o = c - Vec3(0, 0, 3);
    SurfaceInteraction si;
    ASSERT_TRUE(in->intersect(r, &si));
    EXPECT_EQ(si.shape_index, k);
    EXPECT_NEAR(si.p.z(), 6.0, 1e-12);  // the height field is 0 at its centre
  }
}

// ---------------------------------------------------------------------------
// Refusals
// ---------------------------------------------------------------------------

// Builds `body` (the lines after the sensor, numbered from 6) and expects an
// InputError at that line whose message contains `needle`.
void expect_refused(const std::string& body, int line, const std::string& needle) {
  const std::string xml = std::string("<scene version=\"3.0.0\">\n") + R"(<sensor type="perspective">
  <film type="hdrfilm"><integer name="width" value="4"/><integer name="height" value="4"/></film>
</sensor>
<shape type="sphere" id="ball"/>
)" + body + "\n</scene>\n";
  try {
    build_scene(*scenes::load_scene_string(xml, LFSIM_TEST_DATA), SceneOptions{});
    ADD_FAILURE() << "accepted:\n" << body;
  } catch (const InputError& e) {
    std::printf("[instance refused] %s\n", e.what());
    EXPECT_EQ(e.where().line, line) << e.what();
    EXPECT_NE(std::string(e.what()).find(needle), std::string::npos) << e.what();
  }
}

TEST(Instance, RefusesWhatMitsubaRefusesAndMarkers) {
  expect_refused("<shape type=\"instance\"><ref id=\"nothing\"/></shape>", 6, "unknown id 'nothing'");
  // A referenced child is named at its <ref> (line 7), not at the instance.
  expect_refused("<shape type=\"instance\">\n<ref id=\"ball\"/></shape>", 7, "shapegroup");
  expect_refused("<shape type=\"instance\"/>", 6, "without a shapegroup");
  expect_refused("<shape type=\"instance\"><shape type=\"shapegroup\"><shape type=\"cube\"/></shape>\n"
                 "<bsdf type=\"diffuse\"/></shape>",
                 7, "shapegroup only");
  expect_refused("<shape type=\"shapegroup\" id=\"g\">\n<shape type=\"rectangle\">\n"
                 "<emitter type=\"area\"><rgb name=\"radiance\" value=\"1\"/></emitter></shape></shape>",
                 8, "emitting shapes cannot be instanced");
  expect_refused("<shape type=\"shapegroup\" id=\"g\">\n<emitter type=\"point\"/></shape>", 7, "emitters cannot be instanced");
  expect_refused("<shape type=\"shapegroup\" id=\"g\">\n<shape type=\"shapegroup\"><shape type=\"cube\"/></shape></shape>", 7,
                 "nested shapegroups");
  expect_refused("<shape type=\"shapegroup\" id=\"g\"><shape type=\"cube\"/></shape>\n<shape type=\"shapegroup\" id=\"h\">"
                 "<ref id=\"g\"/></shape>",
                 7, "nested shapegroups");
  expect_refused("<shape type=\"shapegroup\" id=\"g\"><shape type=\"cube\"/></shape>\n<shape type=\"shapegroup\" id=\"h\">\n"
                 "<ref id=\"g\"/></shape>",
                 8, "it refers to shape 'shapegroup'");
  expect_refused("<shape type=\"shapegroup\" id=\"g\"><shape type=\"cube\"/></shape>\n<shape type=\"shapegroup\" id=\"h\">\n"
                 "<shape type=\"instance\"><ref id=\"g\"/></shape></shape>",
                 8, "nested instancing");
  expect_refused("<shape type=\"shapegroup\" id=\"g\">\n<shape type=\"apriltag\"><integer name=\"id\" value=\"1\"/>"
                 "<float name=\"size\" value=\"0.1\"/></shape></shape>",
                 7, "apriltag");
  expect_refused("<shape type=\"shapegroup\" id=\"g\"/>", 6, "without shapes");
  // References are named at the <ref>: the second of two, a bsdf, an
  // emitting shape.
  expect_refused("<shape type=\"shapegroup\" id=\"g\"><shape type=\"cube\"/></shape>\n<shape type=\"instance\">\n"
                 "<ref id=\"g\"/>\n<ref id=\"g\"/></shape>",
                 9, "a second shapegroup");
  expect_refused("<bsdf type=\"diffuse\" id=\"white\"/>\n<shape type=\"shapegroup\" id=\"g\"><shape type=\"cube\"/>\n"
                 "<ref id=\"white\"/></shape>",
                 8, "a bsdf directly inside shapegroup 'g'");
  expect_refused("<shape type=\"rectangle\" id=\"lamp\"><emitter type=\"area\"><rgb name=\"radiance\" value=\"1\"/>"
                 "</emitter></shape>\n<shape type=\"shapegroup\" id=\"g\">\n<ref id=\"lamp\"/></shape>",
                 8, "it refers to shape 'rectangle' id='lamp'");
  expect_refused("<shape type=\"shapegroup\" id=\"g\"><shape type=\"cube\"/></shape>\n<shape type=\"instance\"><ref id=\"g\"/>"
                 "\n<transform name=\"to_world\"><scale x=\"1\" y=\"0\" z=\"1\"/></transform></shape>",
                 8, "invertible");
}

}  // namespace
}  // namespace lfsim::render
