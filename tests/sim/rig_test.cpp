// Rig files (docs/rigs.md): the poses each path type generates, the mirror
// facet layout, timing, fingerprints and the built-in rigs, checked against
// geometry derived here (not with the functions under test); plus the corpus
// of bad rig files tests/data/bad_rigs/ (tests/data/README.md), loaded
// in-process and through `lfsim simulate`.
#include <gtest/gtest.h>


#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "scratch_dir.h"
#include "run_lfsim.h"
#include "lfsim/core/error.h"
#include "lfsim/core/json.h"
#include "lfsim/render/scene.h"
#include "lfsim/sim/rig.h"


namespace lfsim {
namespace {

namespace fs = std::filesystem;
using sim::Rig;

constexpr double kDeg = M_PI / 180.0;
const fs::path kBadRigs = fs::path(LFSIM_TEST_DATA) / "bad_rigs";

// A fresh folder under GoogleTest's temp dir, removed at the end.
using test::ScratchDir;

Rig load_text(const std::string& yaml) {
  ScratchDir dir("load");
  return sim::load_rig(dir.write("rig.yaml", yaml).string());
}

Vec3 centre_of(const sim::View& v) { return v.T_world_cam.translation(); }
Vec3 axis_of(const sim::View& v) { return v.T_world_cam.linear().col(2); }

// Distance of point p from the line through a with direction d.
double line_distance(const Vec3& p, const Vec3& a, const Vec3& d) { return (p - a).cross(d.normalized()).norm(); }

// Angle of a rotation matrix, from its trace.
double rotation_angle(const Mat3& R) { return std::acos(std::clamp((R.trace() - 1) / 2, -1.0, 1.0)); }

// The camera looks at `target`: its optical axis passes through it, in front.
void expect_looks_at(const sim::View& v, const Vec3& target, double tol = 1e-9) {
  EXPECT_LT(line_distance(target, centre_of(v), axis_of(v)), tol) << v.name;
  EXPECT_GT(axis_of(v).dot(target - centre_of(v)), 0) << v.name << " looks away from the target";
}

// Rotation orthonormal with det +1.
void expect_rotation(const Mat3& R, double tol = 1e-12) {
  EXPECT_LT((R.transpose() * R - Mat3::Identity()).cwiseAbs().maxCoeff(), tol);
  EXPECT_NEAR(R.determinant(), 1.0, tol);
}

// Signed roll of a camera about its optical axis, measured against the
// horizontal right direction z x up (the unrolled camera x): positive turns x
// toward the camera's y (right-handed about z).
double measured_roll(const Mat3& R, const Vec3& up) {
  const Vec3 z = R.col(2);
  const Vec3 right = z.cross(up).normalized(), down = z.cross(right);
  return std::atan2(R.col(0).dot(down), R.col(0).dot(right));
}

// ---- camera_look_at ---------------------------------------------------------

TEST(RigCameraLookAt, FacesTargetUprightAndOrthonormal) {
  const std::vector<std::array<Vec3, 3>> cases = {
      {Vec3(0, 1.45, 1.35), Vec3(0, 0.95, -0.6), Vec3(0, 1, 0)},
      {Vec3(1, 2, 3), Vec3(-2, 0.5, 0.1), Vec3(0, 1, 0)},
      {Vec3(0.3, -0.2, 0.5), Vec3(0.1, 0.4, -2), Vec3(0, 0, 1)},
      {Vec3(-1, 0, 0), Vec3(1, 0, 0), Vec3(0.2, 1, 0.3)},  // up not perpendicular to the view
      {Vec3(0, 0, 0), Vec3(0, 0, -1), Vec3(0, 1, 0)},
  };
  for (const auto& [pos, target, up] : cases) {
    const Rigid3 T = sim::camera_look_at(pos, target, up);
    const Mat3 R = T.linear();
    expect_rotation(R);
    EXPECT_LT((T.translation() - pos).norm(), 1e-15);
    EXPECT_NEAR(R.col(2).dot((target - pos).normalized()), 1.0, 1e-12);
    // World up in camera coordinates: image up is -y, and no sideways tilt.
    const Vec3 up_cam = R.transpose() * up.normalized();
    EXPECT_LT(up_cam.y(), -1e-6) << "world up does not appear up in the image";
    EXPECT_NEAR(up_cam.x(), 0.0, 1e-12) << "the horizon is not level";
    // The target projects onto the principal point, in front.
    const Vec3 t_cam = T.inverse() * target;
    EXPECT_GT(t_cam.z(), 0);
    EXPECT_NEAR(t_cam.x(), 0, 1e-12);
    EXPECT_NEAR(t_cam.y(), 0, 1e-12);
  }
}

// ---- grid -------------------------------------------------------------------

const char* kGrid5x5 = R"(scene: tagroom
path:
  type: grid
  rows: 5
  columns: 5
  spacing: 0.1
  centre: [0, 1.45, 1.35]
  target: [0, 0.95, -0.6]
  up: [0, 1, 0]
  aim: %s
)";

std::string grid_text(const char* aim) {
  char buf[512];
  std::snprintf(buf, sizeof buf, kGrid5x5, aim);
  return buf;
}

// Positions in the centre camera's frame, its orientation computed here.
void expect_grid_layout(const Rig& rig, int rows, int columns, double dx, double dy, const Vec3& centre,
                        const Vec3& target) {
  ASSERT_EQ(rig.views.size(), static_cast<std::size_t>(rows * columns));
  const Vec3 z = (target - centre).normalized();
  const Vec3 x = z.cross(Vec3::UnitY()).normalized(), y = z.cross(x);
  Mat3 R_centre;
  R_centre << x, y, z;
  Vec3 mean = Vec3::Zero();
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < columns; ++c) {
      const int i = r * columns + c;
      const sim::View& v = rig.views[i];
      EXPECT_EQ(v.grid_row, r);
      EXPECT_EQ(v.grid_column, c);
      mean += centre_of(v);
      if (c + 1 < columns) {
        const Vec3 step = R_centre.transpose() * (centre_of(rig.views[i + 1]) - centre_of(v));
        EXPECT_LT((step - Vec3(dx, 0, 0)).norm(), 1e-12) << "column step after view " << i << ": " << step.transpose();
      }
      if (r + 1 < rows) {
        const Vec3 step = R_centre.transpose() * (centre_of(rig.views[i + columns]) - centre_of(v));
        EXPECT_LT((step - Vec3(0, dy, 0)).norm(), 1e-12) << "row step after view " << i << ": " << step.transpose();
      }
    }
  EXPECT_LT((mean / (rows * columns) - centre).norm(), 1e-12) << "the grid is not centred on 'centre'";
}

TEST(RigGrid, ParallelFiveByFive) {
  const Rig rig = load_text(grid_text("parallel"));
  const Vec3 centre(0, 1.45, 1.35), target(0, 0.95, -0.6);
  EXPECT_EQ(rig.path_type, "grid");
  ASSERT_TRUE(rig.grid);
  EXPECT_EQ(rig.grid->rows, 5);
  EXPECT_EQ(rig.grid->columns, 5);
  EXPECT_TRUE(rig.grid->parallel);
  expect_grid_layout(rig, 5, 5, 0.1, 0.1, centre, target);
  // The middle view of an odd grid is the centre camera, looking at target.
  EXPECT_LT((centre_of(rig.views[12]) - centre).norm(), 1e-15);
  expect_looks_at(rig.views[12], target);
  for (const auto& v : rig.views) {
    expect_rotation(v.T_world_cam.linear());
    EXPECT_TRUE(Mat3(v.T_world_cam.linear()) == Mat3(rig.views[12].T_world_cam.linear())) << v.name;
  }
  // Top-left first as the camera sees it.
  const Mat3 R = rig.views[12].T_world_cam.linear();
  EXPECT_GT((R.transpose() * (centre_of(rig.views[1]) - centre_of(rig.views[0]))).x(), 0);
  EXPECT_GT((R.transpose() * (centre_of(rig.views[5]) - centre_of(rig.views[0]))).y(), 0);
}

TEST(RigGrid, AimTargetEveryAxisThroughTarget) {
  const Rig rig = load_text(grid_text("target"));
  const Vec3 centre(0, 1.45, 1.35), target(0, 0.95, -0.6);
  ASSERT_TRUE(rig.grid);
  EXPECT_FALSE(rig.grid->parallel);
  expect_grid_layout(rig, 5, 5, 0.1, 0.1, centre, target);
  for (const auto& v : rig.views) {
    expect_rotation(v.T_world_cam.linear());
    expect_looks_at(v, target);
    EXPECT_LT((v.T_world_cam.linear().transpose() * Vec3::UnitY()).y(), 0) << v.name << " is upside down";
  }
  // Off-centre cameras converge: their rotations differ from the centre's.
  EXPECT_GT(rotation_angle(rig.views[0].T_world_cam.linear().transpose() * rig.views[12].T_world_cam.linear()), 1e-3);
}

TEST(RigGrid, SeparateSpacingsAndEvenSize) {
  const Rig rig = load_text(R"(scene: tagroom
path:
  type: grid
  rows: 3
  columns: 4
  spacing: [0.07, 0.13]
  centre: [0.2, 1.3, 1.0]
  target: [-0.1, 0.9, -0.6]
)");
  ASSERT_TRUE(rig.grid);
  EXPECT_DOUBLE_EQ(rig.grid->spacing_x, 0.07);
  EXPECT_DOUBLE_EQ(rig.grid->spacing_y, 0.13);
  expect_grid_layout(rig, 3, 4, 0.07, 0.13, Vec3(0.2, 1.3, 1.0), Vec3(-0.1, 0.9, -0.6));
}

// ---- orbit ------------------------------------------------------------------

struct OrbitMeasure {
  double azimuth, elevation, roll, radius;
};

// Azimuth right-handed about `axis` from `front`, elevation from the plane
// perpendicular to the axis, roll as measured_roll.
OrbitMeasure measure_orbit(const sim::View& v, const Vec3& target, const Vec3& axis, const Vec3& front) {
  const Vec3 off = centre_of(v) - target;
  const Vec3 f = (front - front.dot(axis) * axis).normalized(), s = axis.cross(f);
  OrbitMeasure m;
  m.radius = off.norm();
  m.elevation = std::asin(off.dot(axis) / m.radius);
  m.azimuth = std::atan2(off.dot(s), off.dot(f));
  m.roll = measured_roll(v.T_world_cam.linear(), axis);
  return m;
}

TEST(RigOrbit, RadiusAimAnglesAndRollAtTheEnds) {
  const Rig rig = load_text(R"(scene: tagroom
path:
  type: orbit
  target: [0, 1.0, -0.7]
  radius: 2.0
  views: 12
  azimuth_deg: [-35, 35]
  elevation_deg: [15, 30]
  roll_deg: [-20, 20]
)");
  const Vec3 target(0, 1.0, -0.7);
  ASSERT_EQ(rig.views.size(), 12u);
  for (std::size_t i = 0; i < rig.views.size(); ++i) {
    const auto& v = rig.views[i];
    expect_rotation(v.T_world_cam.linear());
    expect_looks_at(v, target);
    const OrbitMeasure m = measure_orbit(v, target, Vec3::UnitY(), Vec3::UnitZ());
    EXPECT_NEAR(m.radius, 2.0, 1e-12) << v.name;
    const double f = i / 11.0;
    EXPECT_NEAR(m.roll, (-20 + 40 * f) * kDeg, 1e-9) << v.name;
    EXPECT_NEAR(m.azimuth, (-35 + 70 * f) * kDeg, 1e-9) << v.name;
    EXPECT_NEAR(m.elevation, (15 + 15 * f) * kDeg, 1e-9) << v.name;
  }
  const OrbitMeasure first = measure_orbit(rig.views.front(), target, Vec3::UnitY(), Vec3::UnitZ());
  const OrbitMeasure last = measure_orbit(rig.views.back(), target, Vec3::UnitY(), Vec3::UnitZ());
  EXPECT_NEAR(first.roll, -20 * kDeg, 1e-12);
  EXPECT_NEAR(last.roll, 20 * kDeg, 1e-12);
  EXPECT_NEAR(first.azimuth, -35 * kDeg, 1e-12);
  EXPECT_NEAR(last.azimuth, 35 * kDeg, 1e-12);
  EXPECT_NEAR(first.elevation, 15 * kDeg, 1e-12);
  EXPECT_NEAR(last.elevation, 30 * kDeg, 1e-12);
  // Positive azimuth is right-handed about +y from +z: toward +x.
  EXPECT_GT(centre_of(rig.views.back()).x(), 0);
}

TEST(RigOrbit, CustomAxisAndFrontScalarElevation) {
  const Rig rig = load_text(R"(scene: tagroom
path:
  type: orbit
  target: [0.1, 1.0, -0.5]
  radius: 1.2
  views: 5
  axis: [0, 0, 2]
  front: [1, 0, 0.5]
  azimuth_deg: [0, 90]
  elevation_deg: 10
)");
  const Vec3 target(0.1, 1.0, -0.5), axis = Vec3::UnitZ(), front = Vec3::UnitX();
  ASSERT_EQ(rig.views.size(), 5u);
  for (std::size_t i = 0; i < rig.views.size(); ++i) {
    const OrbitMeasure m = measure_orbit(rig.views[i], target, axis, front);
    expect_looks_at(rig.views[i], target);
    EXPECT_NEAR(m.radius, 1.2, 1e-12);
    EXPECT_NEAR(m.elevation, 10 * kDeg, 1e-12);
    EXPECT_NEAR(m.azimuth, 90 * kDeg * i / 4.0, 1e-12);
    EXPECT_NEAR(m.roll, 0, 1e-12);
  }
}

// ---- cap --------------------------------------------------------------------

TEST(RigCap, RingsAtRadiusLookingAtTarget) {
  const Rig rig = load_text(R"(scene: tagroom
path:
  type: cap
  target: [0, 0.9, -0.5]
  radius: 1.5
  axis: [0, 0.6, 0.8]
  half_angle_deg: 40
  rings: 2
  views_per_ring: 6
)");
  const Vec3 target(0, 0.9, -0.5), axis(0, 0.6, 0.8);
  ASSERT_EQ(rig.views.size(), 1u + 2 * 6);
  for (const auto& v : rig.views) {
    expect_rotation(v.T_world_cam.linear());
    EXPECT_NEAR((centre_of(v) - target).norm(), 1.5, 1e-12) << v.name;
    expect_looks_at(v, target);
  }
  auto angle_from_axis = [&](const sim::View& v) {
    return std::acos(std::clamp((centre_of(v) - target).normalized().dot(axis), -1.0, 1.0));
  };
  EXPECT_NEAR(angle_from_axis(rig.views[0]), 0, 1e-7);
  for (int k = 0; k < 6; ++k) {
    EXPECT_NEAR(angle_from_axis(rig.views[1 + k]), 20 * kDeg, 1e-9);
    EXPECT_NEAR(angle_from_axis(rig.views[7 + k]), 40 * kDeg, 1e-9) << "outer ring not at half_angle";
  }
  // Views of a ring evenly spaced around the axis: neighbours equally far apart.
  const double chord = (centre_of(rig.views[7]) - centre_of(rig.views[8])).norm();
  for (int k = 0; k < 6; ++k)
    EXPECT_NEAR((centre_of(rig.views[7 + k]) - centre_of(rig.views[7 + (k + 1) % 6])).norm(), chord, 1e-12);
}

// ---- line -------------------------------------------------------------------

TEST(RigLine, EndpointsEqualStepsLookingAtTarget) {
  const Rig rig = load_text(R"(scene: tagroom
path:
  type: line
  start: [-0.5, 1.2, 1.0]
  end: [0.5, 1.4, 0.8]
  views: 5
  target: [0, 1.0, -0.5]
)");
  const Vec3 start(-0.5, 1.2, 1.0), end(0.5, 1.4, 0.8), target(0, 1.0, -0.5);
  ASSERT_EQ(rig.views.size(), 5u);
  EXPECT_LT((centre_of(rig.views.front()) - start).norm(), 1e-15);
  EXPECT_LT((centre_of(rig.views.back()) - end).norm(), 1e-15);
  for (std::size_t i = 0; i < 5; ++i) {
    EXPECT_LT((centre_of(rig.views[i]) - (start + (end - start) * (i / 4.0))).norm(), 1e-12);
    expect_looks_at(rig.views[i], target);
    expect_rotation(rig.views[i].T_world_cam.linear());
  }
}

TEST(RigLine, DirectionGivesParallelCameras) {
  const Rig rig = load_text(R"(scene: tagroom
path:
  type: line
  start: [-0.5, 1.2, 1.0]
  end: [0.5, 1.2, 1.0]
  views: 3
  direction: [0, 0, -2]
)");
  ASSERT_EQ(rig.views.size(), 3u);
  for (const auto& v : rig.views) {
    EXPECT_LT((axis_of(v) - Vec3(0, 0, -1)).norm(), 1e-12);
    EXPECT_LT((v.T_world_cam.linear() - rig.views[0].T_world_cam.linear()).norm(), 1e-15);
  }
}

// ---- poses ------------------------------------------------------------------

TEST(RigPoses, ExplicitMatrixAndLookAtWithRoll) {
  const Rig rig = load_text(R"(scene: tagroom
path:
  type: poses
  poses:
    - T_world_cam: [[0.6, 0, 0.8, 0.25], [0, 1, 0, 1.125], [-0.8, 0, 0.6, -0.375], [0, 0, 0, 1]]
    - position: [0.2, 1.3, 0.4]
      target: [0, 1.0, -0.5]
      up: [0, 2, 0]
      roll_deg: 30
    - {position: [0.2, 1.3, 0.4], target: [0, 1.0, -0.5]}
)");
  ASSERT_EQ(rig.views.size(), 3u);
  Mat4 expected;
  expected << 0.6, 0, 0.8, 0.25, 0, 1, 0, 1.125, -0.8, 0, 0.6, -0.375, 0, 0, 0, 1;
  EXPECT_TRUE(rig.views[0].T_world_cam.matrix() == expected) << "not reproduced exactly:\n" << rig.views[0].T_world_cam.matrix();
  const Vec3 pos(0.2, 1.3, 0.4), target(0, 1.0, -0.5);
  for (int i = 1; i < 3; ++i) {
    EXPECT_TRUE(centre_of(rig.views[i]) == pos) << centre_of(rig.views[i]).transpose();
    expect_looks_at(rig.views[i], target);
    expect_rotation(rig.views[i].T_world_cam.linear());
  }
  EXPECT_NEAR(measured_roll(rig.views[1].T_world_cam.linear(), Vec3::UnitY()), 30 * kDeg, 1e-12);
  EXPECT_NEAR(measured_roll(rig.views[2].T_world_cam.linear(), Vec3::UnitY()), 0, 1e-12);
}

// ---- tum --------------------------------------------------------------------

// Five poses rotating about world y by 10 degrees per pose, with comments.
std::string tum_text(const std::vector<double>& times) {
  std::string s = "# TUM RGB-D: timestamp tx ty tz qx qy qz qw\n\n";
  for (std::size_t i = 0; i < times.size(); ++i) {
    const double half = 0.5 * 10 * kDeg * i;
    char line[256];
    std::snprintf(line, sizeof line, "%.17g %.17g 1.25 %.17g 0 %.17g 0 %.17g\n", times[i], 0.1 * i, 1.0 - 0.05 * i,
                  std::sin(half), std::cos(half));
    s += line;
    if (i == 2) s += "  # a comment between poses\n";
  }
  return s;
}

Mat3 about_y(double angle) {
  Mat3 R;
  R << std::cos(angle), 0, std::sin(angle), 0, 1, 0, -std::sin(angle), 0, std::cos(angle);
  return R;
}

TEST(RigTum, PosesTimestampsEveryAndMaxViews) {
  ScratchDir dir("tum");
  const std::vector<double> times = {10.0, 10.5, 11.25, 12.0, 13.5};
  dir.write("traj.tum", tum_text(times));
  auto load = [&](const std::string& extra) {
    return sim::load_rig(dir.write("rig.yaml", "scene: tagroom\npath:\n  type: tum\n  file: traj.tum\n" + extra).string());
  };
  const Rig all = load("");
  ASSERT_EQ(all.views.size(), 5u);
  for (std::size_t i = 0; i < 5; ++i) {
    const auto& v = all.views[i];
    EXPECT_EQ(v.time_s, times[i]);
    EXPECT_LT((centre_of(v) - Vec3(0.1 * i, 1.25, 1.0 - 0.05 * i)).norm(), 1e-15);
    EXPECT_LT((v.T_world_cam.linear() - about_y(10 * kDeg * i)).cwiseAbs().maxCoeff(), 1e-12) << v.name;
  }
  const Rig every2 = load("  every: 2\n");
  ASSERT_EQ(every2.views.size(), 3u);
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(every2.views[k].time_s, times[2 * k]);
    EXPECT_TRUE(every2.views[k].T_world_cam.matrix() == all.views[2 * k].T_world_cam.matrix());
    EXPECT_EQ(every2.views[k].name, all.views[k].name);  // renumbered
  }
  const Rig first2 = load("  max_views: 2\n");
  ASSERT_EQ(first2.views.size(), 2u);
  EXPECT_EQ(first2.views[1].time_s, times[1]);
  const Rig both = load("  every: 2\n  max_views: 2\n");
  ASSERT_EQ(both.views.size(), 2u);
  EXPECT_EQ(both.views[1].time_s, times[2]);
}

TEST(RigTum, NonIncreasingTimestampsRejected) {
  ScratchDir dir("tum_bad");
  const fs::path rig = dir.write("rig.yaml", "scene: tagroom\npath:\n  type: tum\n  file: traj.tum\n");
  for (const auto& times : std::vector<std::vector<double>>{{1, 2, 2, 3, 4}, {1, 2, 1.5, 3, 4}}) {
    dir.write("traj.tum", tum_text(times));
    try {
      sim::load_rig(rig.string());
      ADD_FAILURE() << "timestamps " << times[1] << ", " << times[2] << " accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("increase"), std::string::npos) << e.what();
      EXPECT_EQ(e.where().file, fs::absolute(rig).lexically_normal().string());
    }
  }
  // Only kept poses count: every: 2 keeps 1, 2, 4 of {1, 2, 2, 3, 4}.
  dir.write("traj.tum", tum_text({1, 2, 2, 3, 4}));
  EXPECT_NO_THROW(sim::load_rig(dir.write("rig2.yaml", "scene: tagroom\npath:\n  type: tum\n  file: traj.tum\n  every: 2\n").string()));
}

// ---- mirror arrays ----------------------------------------------------------

const char* kMirrorRig = R"(scene: tagroom
path:
  type: poses
  poses:
    - {position: [0, 1.3, 0.1], target: [0, 1.3, 1.1], up: [0, 1, 0]}
mirrors:
  rows: %d
  columns: %d
  facet_size: %s
  gap: %s
  centre: [0, 1.3, 1.1]
  up: [0, 1, 0]
%s)";

Rig mirror_rig(int rows, int columns, const std::string& size, const std::string& gap, const std::string& tilt) {
  char buf[1024];
  std::snprintf(buf, sizeof buf, kMirrorRig, rows, columns, size.c_str(), gap.c_str(), tilt.c_str());
  return load_text(buf);
}

// Plane reflection properties of M and the facet's numbering and corners.
void expect_facet_geometry(const Rig& rig) {
  ASSERT_TRUE(rig.mirrors);
  const sim::MirrorArray& a = *rig.mirrors;
  ASSERT_EQ(a.facets.size(), static_cast<std::size_t>(a.rows * a.columns));
  const Rigid3 T_cam_world = rig.views[0].T_world_cam.inverse();
  const Vec3 cam = centre_of(rig.views[0]);
  auto image_xy = [&](const Vec3& p) {
    const Vec3 q = T_cam_world * p;
    EXPECT_GT(q.z(), 0);
    return Vec2(q.x() / q.z(), q.y() / q.z());
  };
  for (std::size_t i = 0; i < a.facets.size(); ++i) {
    const sim::Facet& f = a.facets[i];
    EXPECT_EQ(f.id, static_cast<int>(i));
    EXPECT_NEAR(f.n.norm(), 1, 1e-12);
    const Mat4 M = f.reflection();
    EXPECT_LT((M * M - Mat4::Identity()).cwiseAbs().maxCoeff(), 1e-12) << "facet " << i;
    EXPECT_NEAR(Mat3(M.topLeftCorner<3, 3>()).determinant(), -1, 1e-12);
    EXPECT_TRUE(M.row(3) == Eigen::RowVector4d(0, 0, 0, 1)) << M;
    for (int k = 0; k < 4; ++k) {
      const Vec4 c = f.corner(k).homogeneous();
      EXPECT_LT((M * c - c).norm(), 1e-12) << "corner " << k << " of facet " << i << " is not on its plane";
    }
    EXPECT_LT((M * f.centre.homogeneous() - f.centre.homogeneous()).norm(), 1e-12);
    // A point and its mirror image: the segment is along n, its midpoint on the plane.
    const Vec3 cam_image = (M * cam.homogeneous()).head<3>();
    EXPECT_LT((cam_image - cam).cross(f.n).norm(), 1e-12);
    EXPECT_NEAR(f.n.dot(0.5 * (cam_image + cam)), f.n.dot(f.centre), 1e-12);
    EXPECT_GT((cam - f.centre).dot(f.n), 0) << "the camera is not on the reflecting side of facet " << i;
    // Corners top-left, top-right, bottom-right, bottom-left in the image.
    const Vec2 c0 = image_xy(f.corner(0)), c1 = image_xy(f.corner(1)), c2 = image_xy(f.corner(2)),
               c3 = image_xy(f.corner(3));
    EXPECT_LT(c0.x(), c1.x());
    EXPECT_LT(c3.x(), c2.x());
    EXPECT_LT(c0.y(), c3.y());
    EXPECT_LT(c1.y(), c2.y());
    EXPECT_NEAR((f.corner(1) - f.corner(0)).norm(), f.width, 1e-12);
    EXPECT_NEAR((f.corner(3) - f.corner(0)).norm(), f.height, 1e-12);
  }
  // Row-major, top-left first, as the camera sees the facet centres.
  for (int r = 0; r < a.rows; ++r)
    for (int c = 0; c < a.columns; ++c) {
      const Vec2 p = image_xy(a.facets[r * a.columns + c].centre);
      if (c + 1 < a.columns) {
        EXPECT_LT(p.x(), image_xy(a.facets[r * a.columns + c + 1].centre).x());
      }
      if (r + 1 < a.rows) {
        EXPECT_LT(p.y(), image_xy(a.facets[(r + 1) * a.columns + c].centre).y());
      }
    }
}

TEST(RigMirrors, AimReflectsCameraRaysOntoTarget) {
  const Vec3 target(0.05, 0.76, -0.5);
  const Rig rig = mirror_rig(3, 3, "0.3", "0.01", "  tilt: aim\n  target: [0.05, 0.76, -0.5]\n");
  expect_facet_geometry(rig);
  const Vec3 cam = centre_of(rig.views[0]);
  for (const sim::Facet& f : rig.mirrors->facets) {
    const Vec3 d = (f.centre - cam).normalized();
    const Vec3 reflected = d - 2 * d.dot(f.n) * f.n;
    EXPECT_LT(line_distance(target, f.centre, reflected), 1e-9) << "facet " << f.id;
    EXPECT_GT(reflected.dot(target - f.centre), 0) << "facet " << f.id;
    EXPECT_GT((target - f.centre).dot(f.n), 0) << "the target is behind facet " << f.id;
    // The same through M: the mirrored camera, the facet centre and the target are collinear.
    const Vec3 virtual_cam = (f.reflection() * cam.homogeneous()).head<3>();
    EXPECT_LT(line_distance(target, virtual_cam, f.centre - virtual_cam), 1e-9);
  }
}

TEST(RigMirrors, FlatFacetsSpacedBySizePlusGap) {
  const Rig rig = mirror_rig(2, 3, "[0.2, 0.15]", "0.02", "  tilt: flat\n");
  expect_facet_geometry(rig);
  const auto& f = rig.mirrors->facets;
  const Vec3 n0 = (centre_of(rig.views[0]) - Vec3(0, 1.3, 1.1)).normalized();
  for (const auto& facet : f) {
    EXPECT_LT((facet.n - n0).norm(), 1e-12);
    EXPECT_DOUBLE_EQ(facet.width, 0.2);
    EXPECT_DOUBLE_EQ(facet.height, 0.15);
  }
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c + 1 < 3; ++c) EXPECT_NEAR((f[r * 3 + c + 1].centre - f[r * 3 + c].centre).norm(), 0.22, 1e-12);
  for (int c = 0; c < 3; ++c) EXPECT_NEAR((f[3 + c].centre - f[c].centre).norm(), 0.17, 1e-12);
  // The gap between facet edges: corner 1 of facet 0 to corner 0 of facet 1.
  EXPECT_NEAR((f[1].corner(0) - f[0].corner(1)).norm(), 0.02, 1e-12);
  EXPECT_NEAR((f[3].corner(0) - f[0].corner(3)).norm(), 0.02, 1e-12);
  Vec3 mean = Vec3::Zero();
  for (const auto& facet : f) mean += facet.centre;
  EXPECT_LT((mean / 6 - Vec3(0, 1.3, 1.1)).norm(), 1e-12);
}

TEST(RigMirrors, ExplicitTiltsRotateTheNormal) {
  const Rig rig = mirror_rig(1, 3, "0.3", "0", "  tilt: explicit\n  tilts_deg: [[10, 0], [0, 15], [5, -8]]\n");
  expect_facet_geometry(rig);
  // The array frame, from the camera: n0 toward it, u the in-plane up, r = u x n0.
  const Vec3 n0 = (centre_of(rig.views[0]) - Vec3(0, 1.3, 1.1)).normalized();
  const Vec3 u = (Vec3::UnitY() - Vec3::UnitY().dot(n0) * n0).normalized(), right = u.cross(n0);
  const auto& f = rig.mirrors->facets;
  // Right-handed rotations about the facet's right and up axes.
  EXPECT_LT((f[0].n - (std::cos(10 * kDeg) * n0 - std::sin(10 * kDeg) * u)).norm(), 1e-12);
  EXPECT_LT((f[1].n - (std::cos(15 * kDeg) * n0 + std::sin(15 * kDeg) * right)).norm(), 1e-12);
  // Both: the angle from n0 is the same whichever rotation comes first.
  EXPECT_NEAR(f[2].n.dot(n0), std::cos(5 * kDeg) * std::cos(8 * kDeg), 1e-12);
  EXPECT_LT(f[2].n.dot(u), 0);
  EXPECT_LT(f[2].n.dot(right), 0);
  // Tilting turns a facet about its centre.
  EXPECT_NEAR((f[1].centre - f[0].centre).norm(), 0.3, 1e-12);
}

// Frame tags: in the array plane, left / right / top / bottom of the facets
// with their printed margin clear of them, facing the camera and seen
// upright and unmirrored (corner order as for a tag viewed head-on).
TEST(RigMirrors, FrameTagsBesideTheArrayFaceTheCamera) {
  const Rig rig = mirror_rig(3, 3, "0.3", "0.01", "  tilt: flat\n  frame_tags: {ids: [40, 41, 42, 43], size: 0.12}\n");
  ASSERT_TRUE(rig.mirrors);
  const auto& tags = rig.mirrors->frame_tags;
  ASSERT_EQ(tags.size(), 4u);
  const Vec3 centre(0, 1.3, 1.1), cam = centre_of(rig.views[0]);
  const Vec3 n0 = (cam - centre).normalized();
  const Rigid3 T_cam_world = rig.views[0].T_world_cam.inverse();
  const double half_extent = 0.5 * (3 * 0.3 + 2 * 0.01), half_print = 0.5 * 0.12 * 10 / 8;
  std::array<Vec2, 4> image_centre;
  for (int i = 0; i < 4; ++i) {
    const sim::FrameTag& t = tags[i];
    EXPECT_EQ(t.id, 40 + i);
    EXPECT_DOUBLE_EQ(t.size, 0.12);
    const Mat3 R = t.T_world_tag.block<3, 3>(0, 0);
    const Vec3 p = t.T_world_tag.block<3, 1>(0, 3);
    EXPECT_LT((R.transpose() * R - Mat3::Identity()).norm(), 1e-12);
    EXPECT_NEAR(R.determinant(), 1, 1e-12);
    EXPECT_LT((R.col(2) + n0).norm(), 1e-12) << "the printed face (-z) must look at the camera";
    EXPECT_NEAR((p - centre).dot(n0), 0, 1e-12) << "in the array plane";
    // Clear of the facets: the printed square's near edge beyond the array's edge.
    const Vec3 off = p - centre;
    EXPECT_GT(std::max(std::abs(off.x()), std::abs(off.y())) - half_print, half_extent);
    // Image corners of the quad (docs/design.md corner k): head-on order, 0 bottom-left,
    // 1 bottom-right, 2 top-right, 3 top-left.
    std::array<Vec2, 4> q;
    const double h = 0.06;
    const std::array<Vec3, 4> local = {Vec3(-h, h, 0), Vec3(h, h, 0), Vec3(h, -h, 0), Vec3(-h, -h, 0)};
    for (int k = 0; k < 4; ++k) {
      const Vec3 c = T_cam_world * (R * local[k] + p);
      ASSERT_GT(c.z(), 0);
      q[k] = Vec2(c.x() / c.z(), c.y() / c.z());
    }
    EXPECT_LT(q[0].x(), q[1].x());
    EXPECT_GT(q[0].y(), q[3].y());
    EXPECT_LT(q[3].x(), q[2].x());
    image_centre[i] = 0.25 * (q[0] + q[1] + q[2] + q[3]);
  }
  EXPECT_LT(image_centre[0].x(), 0);  // left
  EXPECT_GT(image_centre[1].x(), 0);  // right
  EXPECT_LT(image_centre[2].y(), 0);  // top (image y down)
  EXPECT_GT(image_centre[3].y(), 0);  // bottom
}

// ---- time -------------------------------------------------------------------

TEST(RigPoseAtTime, ViewsAndMidpoints) {
  const Rig rig = load_text(R"(scene: tagroom
timing: {frame_interval_s: 0.2}
path:
  type: poses
  poses:
    - {position: [0, 1.3, 1.0], target: [0, 1.0, -0.5]}
    - {position: [0.3, 1.4, 0.9], target: [0.2, 0.8, -0.5], roll_deg: 12}
    - {position: [0.5, 1.2, 0.6], target: [-0.3, 1.1, -0.6], roll_deg: -25}
)");
  ASSERT_EQ(rig.views.size(), 3u);
  for (const auto& v : rig.views) {
    const Rigid3 T = sim::pose_at_time(rig.views, v.time_s);
    EXPECT_LT((T.matrix() - v.T_world_cam.matrix()).cwiseAbs().maxCoeff(), 1e-12) << v.name;
  }
  for (std::size_t i = 0; i + 1 < rig.views.size(); ++i) {
    const auto &a = rig.views[i], &b = rig.views[i + 1];
    const Rigid3 T = sim::pose_at_time(rig.views, 0.5 * (a.time_s + b.time_s));
    expect_rotation(T.linear());
    EXPECT_LT((T.translation() - 0.5 * (centre_of(a) + centre_of(b))).norm(), 1e-12);
    const double full = rotation_angle(a.T_world_cam.linear().transpose() * b.T_world_cam.linear());
    ASSERT_GT(full, 0.05);
    EXPECT_NEAR(rotation_angle(a.T_world_cam.linear().transpose() * T.linear()), full / 2, 1e-9);
    EXPECT_NEAR(rotation_angle(T.linear().transpose() * b.T_world_cam.linear()), full / 2, 1e-9);
  }
  // Before the first view: extrapolated along the first segment.
  const Rigid3 before = sim::pose_at_time(rig.views, -0.1);
  EXPECT_LT((before.translation() - (1.5 * centre_of(rig.views[0]) - 0.5 * centre_of(rig.views[1]))).norm(), 1e-12);
}

// ---- capture and timing ----------------------------------------------------

TEST(RigCapture, ArrayNamesAndTimes) {
  const std::string path = R"(path:
  type: grid
  rows: 2
  columns: 3
  spacing: 0.1
  centre: [0, 1.45, 1.35]
  target: [0, 0.95, -0.6]
)";
  const Rig array = load_text("scene: tagroom\ncapture: array\n" + path);
  const Rig seq = load_text("scene: tagroom\n" + path);
  const Rig slow = load_text("scene: tagroom\ntiming: {frame_interval_s: 0.25}\n" + path);
  ASSERT_EQ(array.views.size(), 6u);
  ASSERT_EQ(seq.views.size(), 6u);
  EXPECT_EQ(array.capture, "array");
  EXPECT_EQ(seq.capture, "sequential");
  for (std::size_t i = 0; i < 6; ++i) {
    char name[16];
    std::snprintf(name, sizeof name, "cam_%03zu", i);
    EXPECT_EQ(array.views[i].name, name);
    EXPECT_EQ(array.views[i].time_s, 0.0);
    std::snprintf(name, sizeof name, "view_%03zu", i);
    EXPECT_EQ(seq.views[i].name, name);
    EXPECT_DOUBLE_EQ(seq.views[i].time_s, i * 0.1);
    EXPECT_DOUBLE_EQ(slow.views[i].time_s, i * 0.25);
  }
}

// ---- fingerprint ------------------------------------------------------------

TEST(RigFingerprint, FollowsTheFileAndOverrides) {
  ScratchDir dir("fp");
  const std::string text = "scene: tagroom\nrender: {spp: 4}\npath:\n  type: orbit\n  target: [0, 1.0, -0.7]\n"
                           "  radius: %s\n  views: 3\n";
  auto write = [&](const char* radius) {
    char buf[256];
    std::snprintf(buf, sizeof buf, text.c_str(), radius);
    return dir.write("rig.yaml", buf).string();
  };
  const std::string file = write("2.0");
  const Rig a = sim::load_rig(file), b = sim::load_rig(file);
  EXPECT_FALSE(a.fingerprint.empty());
  EXPECT_EQ(a.fingerprint, b.fingerprint);
  const Rig c = sim::load_rig(write("2.5"));
  EXPECT_NE(a.fingerprint, c.fingerprint);
  EXPECT_EQ(sim::load_rig(write("2.0")).fingerprint, a.fingerprint);

  // The trajectory file of a TUM path is part of what determines the output.
  const std::vector<double> times = {1, 2, 3};
  dir.write("traj.tum", tum_text(times));
  const std::string tum_rig = dir.write("tum.yaml", "scene: tagroom\npath: {type: tum, file: traj.tum}\n").string();
  const std::string tum_a = sim::load_rig(tum_rig).fingerprint;
  dir.write("traj.tum", tum_text({1, 2, 3.5}));
  EXPECT_NE(sim::load_rig(tum_rig).fingerprint, tum_a);

  Rig d = a;
  sim::apply_overrides(d, 0, "");
  EXPECT_EQ(d.fingerprint, a.fingerprint);
  sim::apply_overrides(d, 64, "");
  EXPECT_EQ(d.render.spp, 64);
  EXPECT_NE(d.fingerprint, a.fingerprint);
  Rig e = a;
  sim::apply_overrides(e, 0, "path");
  EXPECT_EQ(e.render.integrator, "path");
  EXPECT_NE(e.fingerprint, a.fingerprint);
  EXPECT_NE(e.fingerprint, d.fingerprint);
}

// ---- parameters -------------------------------------------------------------

// A grid whose size and spacing are parameters, and a name built from one.
const char* kParamRig = R"(scene: tagroom
name: grid_${side}x${side}
parameters:
  side: 3
  spacing: 0.05
  spp: 2
render: {spp: $spp}
path:
  type: grid
  rows: $side
  columns: $side
  spacing: $spacing
  centre: [0, $y_not_used_here_is_an_error, 1.35]
  target: [0, 0.95, -0.6]
)";

// kParamRig with its one deliberate error (an undeclared $name) fixed.
std::string param_rig_text() {
  std::string t = kParamRig;
  const std::string bad = "$y_not_used_here_is_an_error";
  t.replace(t.find(bad), bad.size(), "1.45");
  return t;
}

// Neighbouring cameras of row 0: their distance, from the generated centres.
double first_row_step(const Rig& rig) { return (centre_of(rig.views[1]) - centre_of(rig.views[0])).norm(); }

TEST(RigParameters, DefaultsAreSubstitutedIntoScalars) {
  ScratchDir dir("params");
  const Rig rig = sim::load_rig(dir.write("rig.yaml", param_rig_text()).string());
  ASSERT_EQ(rig.views.size(), 9u);
  ASSERT_TRUE(rig.grid);
  EXPECT_EQ(rig.grid->rows, 3);
  EXPECT_EQ(rig.grid->columns, 3);
  EXPECT_NEAR(first_row_step(rig), 0.05, 1e-12);
  EXPECT_EQ(rig.render.spp, 2);
  EXPECT_EQ(rig.name, "grid_3x3");
  EXPECT_EQ(rig.parameters, (std::map<std::string, std::string>{{"side", "3"}, {"spacing", "0.05"}, {"spp", "2"}}));
  // An odd grid has a camera at the centre: the middle view sits on it.
  EXPECT_LT((centre_of(rig.views[4]) - Vec3(0, 1.45, 1.35)).norm(), 1e-12);
}

TEST(RigParameters, CommandLineValuesOverrideDefaults) {
  ScratchDir dir("params_override");
  const std::string file = dir.write("rig.yaml", param_rig_text()).string();
  const Rig rig = sim::load_rig(file, {{"side", "4"}, {"spacing", "0.1"}});
  ASSERT_EQ(rig.views.size(), 16u);
  EXPECT_EQ(rig.grid->rows, 4);
  EXPECT_NEAR(first_row_step(rig), 0.1, 1e-12);
  EXPECT_EQ(rig.render.spp, 2);  // not overridden: its default
  EXPECT_EQ(rig.name, "grid_4x4");
  EXPECT_EQ(rig.parameters.at("side"), "4");
  // An even grid has no centre camera, but stays centred on `centre`.
  Vec3 mean = Vec3::Zero();
  for (const auto& v : rig.views) mean += centre_of(v) / rig.views.size();
  EXPECT_LT((mean - Vec3(0, 1.45, 1.35)).norm(), 1e-12);
  for (const auto& v : rig.views) EXPECT_GT((centre_of(v) - Vec3(0, 1.45, 1.35)).norm(), 0.07) << v.name;
  // A '$' not followed by a name is text.
  const Rig text = load_text("scene: tagroom\nname: \"cost $ 5 $9\"\nparameters: {a: 1}\n"
                             "path: {type: poses, poses: [{position: [0, 1.45, 1.35], target: [0, 0.95, -0.6]}]}\n");
  EXPECT_EQ(text.name, "cost $ 5 $9");
}

TEST(RigParameters, UnknownCommandLineNameIsRefusedNamingFileAndParameters) {
  ScratchDir dir("params_unknown");
  const std::string file = dir.write("rig.yaml", param_rig_text()).string();
  try {
    sim::load_rig(file, {{"sides", "4"}});
    ADD_FAILURE() << "accepted -D sides=4";
  } catch (const InputError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(msg.rfind(file + ": -D sides=4", 0), 0u) << msg;
    for (const char* name : {"side (default 3)", "spacing (default 0.05)", "spp (default 2)"})
      EXPECT_NE(msg.find(name), std::string::npos) << msg;
  }
  // A rig without parameters says so.
  const std::string plain = dir.write("plain.yaml", "scene: tagroom\npath: {type: poses, poses: "
                                                    "[{position: [0, 1.45, 1.35], target: [0, 0.95, -0.6]}]}\n").string();
  try {
    sim::load_rig(plain, {{"side", "4"}});
    ADD_FAILURE() << "accepted -D side=4 for a rig without parameters";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("the rig declares no parameters"), std::string::npos) << e.what();
  }
  // Through the command line: exit 2, nothing written.
  const fs::path out = dir.path() / "out";
  const test::LfsimRun r = test::run_lfsim({"simulate", file, "-D", "sides=4", "-o", out.string(), "-q"}, dir.path());
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find(file + ": -D sides=4: not a parameter of this rig"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("spacing (default 0.05)"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST(RigParameters, UndeclaredNameIsRefusedAtItsLineAndColumn) {
  ScratchDir dir("params_undeclared");
  const std::string file = dir.write("rig.yaml", kParamRig).string();
  try {
    sim::load_rig(file);
    ADD_FAILURE() << "accepted an undeclared $name";
  } catch (const InputError& e) {
    // Line 13 of kParamRig: "  centre: [0, $y_not_used_here_is_an_error, 1.35]"; the scalar starts at column 15.
    EXPECT_EQ(e.where().file, file);
    EXPECT_EQ(e.where().line, 13) << e.what();
    EXPECT_EQ(e.where().column, 15) << e.what();
    EXPECT_NE(std::string(e.what()).find("path.centre[1]: '$y_not_used_here_is_an_error' names no declared parameter"),
              std::string::npos) << e.what();
  }
}

TEST(RigParameters, ValuesEnterTheFingerprint) {
  ScratchDir dir("params_fp");
  const std::string file = dir.write("rig.yaml", param_rig_text()).string();
  const Rig def = sim::load_rig(file);
  EXPECT_EQ(sim::load_rig(file, {{"side", "3"}}).fingerprint, def.fingerprint);  // the default, given
  const Rig spp = sim::load_rig(file, {{"spp", "3"}});
  EXPECT_NE(spp.fingerprint, def.fingerprint);
  EXPECT_NE(sim::load_rig(file, {{"spacing", "0.050001"}}).fingerprint, def.fingerprint);
  EXPECT_NE(sim::load_rig(file, {{"spp", "4"}}).fingerprint, spp.fingerprint);

  // A finished dataset of one value is refused to a run with another: resume
  // and merge compare fingerprints.
  const std::string tiny = dir.write("tiny.yaml", R"(scene: cornellbox
parameters: {spp: 1, seed: 0}
render: {spp: $spp, seed: $seed}
camera: {width: 16, height: 12, fx: 14, fy: 14}
path:
  type: poses
  poses:
    - {position: [0, 0, 3.9], target: [0, 0, 0]}
)").string();
  const fs::path out = dir.path() / "out";
  const test::LfsimRun a = test::run_lfsim({"simulate", tiny, "-D", "seed=1", "-o", out.string(), "-t", "1", "-q"}, dir.path());
  ASSERT_EQ(a.exit_code, 0) << a.err;
  EXPECT_EQ(read_json_file(out / "log.json").at("parameters"), (Json{{"seed", "1"}, {"spp", "1"}}));
  const test::LfsimRun same = test::run_lfsim({"simulate", tiny, "-D", "seed=1", "-o", out.string(), "-t", "1", "-q"}, dir.path());
  EXPECT_EQ(same.exit_code, 0) << same.err;  // the same run: already finished
  const test::LfsimRun other = test::run_lfsim({"simulate", tiny, "-D", "seed=2", "-o", out.string(), "-t", "1", "-q"}, dir.path());
  EXPECT_EQ(other.exit_code, 2) << other.err;
  EXPECT_NE(other.err.find("holds a finished dataset of another rig"), std::string::npos) << other.err;
}

// ---- built-in rigs ----------------------------------------------------------

TEST(RigBuiltin, NamesLoadWithExpectedViewCounts) {
  const auto names = sim::builtin_rig_names();
  const std::vector<std::pair<std::string, std::size_t>> expected = {
      {"tagroom-grid", 25}, {"tagroom-orbit", 12}, {"tagroom-mirrors", 1}, {"cornellbox", 9},
      {"mybox-grid", 9},    {"balls-grid", 9},     {"matpreview-grid", 9}, {"redball-grid", 25},
      {"aprilgrid-handheld", 30}, {"charuco-handheld", 30}};
  for (const auto& [name, views] : expected) {
    EXPECT_NE(std::find(names.begin(), names.end(), name), names.end()) << name;
    try {
      const Rig rig = sim::load_rig(name);
      EXPECT_EQ(rig.views.size(), views) << name;
      EXPECT_EQ(rig.name, name);
      EXPECT_FALSE(sim::builtin_rig_summary(name).empty()) << name;
      if (name == "tagroom-mirrors") {
        ASSERT_TRUE(rig.mirrors);
        EXPECT_EQ(rig.mirrors->facets.size(), 9u);
        expect_facet_geometry(rig);
      } else {
        EXPECT_FALSE(rig.mirrors) << name;
      }
    } catch (const InputError& e) {
      ADD_FAILURE() << name << ": " << e.what();
    }
  }
}

// The 2016 study's grids: 1, 4, 9, 16 and 25 views around the red-ball
// scene's own camera (read from the scene file, not the rig), all parallel
// to it; the even grids have no view at the centre.
TEST(RigBuiltin, RedballGridIsCentredOnTheScenesCamera) {
  render::SceneOptions so;
  so.load.defines = {{"res", "40"}};
  const Rigid3 scene_cam = render::load_scene("redball", so)->sensor().T_world_cam();
  const Vec3 c = scene_cam.translation();
  for (int side = 1; side <= 5; ++side) {
    const Rig rig = sim::load_rig("redball-grid", {{"side", std::to_string(side)}, {"res", "40"}});
    ASSERT_EQ(rig.views.size(), static_cast<std::size_t>(side * side)) << side;
    EXPECT_EQ(rig.render.integrator, "path");
    EXPECT_TRUE(rig.aov);
    EXPECT_EQ(rig.defines.at("res"), "40");
    Vec3 mean = Vec3::Zero();
    double nearest = 1e9;
    for (const auto& v : rig.views) {
      mean += centre_of(v) / static_cast<double>(rig.views.size());
      nearest = std::min(nearest, (centre_of(v) - c).norm());
      EXPECT_LT((axis_of(v) - scene_cam.linear().col(2)).norm(), 1e-12) << v.name;
      EXPECT_NEAR((centre_of(v) - c).dot(axis_of(v)), 0, 1e-12) << v.name << ": off the grid plane";
    }
    EXPECT_LT((mean - c).norm(), 1e-12) << side;
    // Odd: a view on the scene's camera; even: the nearest is half a diagonal
    // of the 0.02 m grid cell away.
    EXPECT_NEAR(nearest, side % 2 ? 0.0 : 0.01 * std::sqrt(2.0), 1e-12) << side;
  }
}

// ---- bad rig corpus ---------------------------------------------------------

struct BadRigExpectation {
  int line = 0;         // 0: the error has no line (found by simulate, not load_rig)
  std::string file;     // relative to bad_rigs/, default the rig file itself
  std::string message;  // substring of the message
};

// First line: "# expect-line: N [; expect-file: F] ; expect-message: text ; why".
std::optional<BadRigExpectation> read_bad_rig_expectation(const fs::path& path) {
  std::ifstream in(path);
  std::string first;
  std::getline(in, first);
  if (first.rfind("# ", 0) != 0) return std::nullopt;
  BadRigExpectation e;
  e.file = path.filename().string();
  bool have_line = false;
  const std::string body = first.substr(2);
  std::size_t start = 0;
  while (start <= body.size()) {
    std::size_t end = body.find(" ; ", start);
    if (end == std::string::npos) end = body.size();
    const std::string field = body.substr(start, end - start);
    auto value = [&](const std::string& key) -> std::optional<std::string> {
      if (field.rfind(key + ": ", 0) != 0) return std::nullopt;
      return field.substr(key.size() + 2);
    };
    if (auto v = value("expect-line")) {
      e.line = std::stoi(*v);
      have_line = true;
    } else if (auto f = value("expect-file")) {
      e.file = *f;
    } else if (auto m = value("expect-message")) {
      e.message = *m;
    }
    start = end + 3;
  }
  if (!have_line || e.message.empty()) return std::nullopt;
  return e;
}

std::vector<std::string> bad_rig_files() {
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(kBadRigs))
    if (entry.is_regular_file() && entry.path().extension() == ".yaml") names.push_back(entry.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

std::string test_name(const ::testing::TestParamInfo<std::string>& info) {
  std::string name = fs::path(info.param).stem().string();
  std::replace_if(name.begin(), name.end(), [](char c) { return !std::isalnum(static_cast<unsigned char>(c)); }, '_');
  return name;
}

TEST(BadRigCorpus, AtLeastTwentyFiveFilesEachWithAnExpectation) {
  const auto names = bad_rig_files();
  EXPECT_GE(names.size(), 25u);
  for (const auto& n : names) EXPECT_TRUE(read_bad_rig_expectation(kBadRigs / n)) << n << ": bad first line";
}

class BadRigFile : public ::testing::TestWithParam<std::string> {};

TEST_P(BadRigFile, LoadRigThrowsAtFileAndLine) {
  const fs::path file = kBadRigs / GetParam();
  const auto expect = read_bad_rig_expectation(file);
  ASSERT_TRUE(expect) << file;
  if (expect->line == 0) {
    // Found only once the scene is loaded (simulate): the rig itself is fine.
    EXPECT_NO_THROW(sim::load_rig(file.string()));
    return;
  }
  try {
    sim::load_rig(file.string());
    ADD_FAILURE() << file << ": accepted";
  } catch (const InputError& e) {
    std::printf("[%s] %s\n", GetParam().c_str(), e.what());
    EXPECT_EQ(e.where().file, (kBadRigs / expect->file).lexically_normal().string()) << e.what();
    EXPECT_EQ(e.where().line, expect->line) << e.what();
    EXPECT_NE(std::string(e.what()).find(expect->message), std::string::npos)
        << "message lacks '" << expect->message << "': " << e.what();
  }
}

INSTANTIATE_TEST_SUITE_P(BadRigs, BadRigFile, ::testing::ValuesIn(bad_rig_files()), test_name);

// ---- command line -----------------------------------------------------------


using RunResult = test::LfsimRun;
using test::run_lfsim;

// The harness: a valid tiny rig exits 0 and writes its dataset, so the
// exit-code and no-output checks below can fail.
TEST(BadRigCliHarness, ValidRigWritesItsDataset) {
  ScratchDir dir("cli_valid");
  const fs::path rig = dir.write("rig.yaml", R"(scene: cornellbox
render: {spp: 1}
camera: {width: 16, height: 12, fx: 14, fy: 14}
path:
  type: poses
  poses:
    - {position: [0, 0, 3.9], target: [0, 0, 0]}
)");
  const fs::path out = dir.path() / "out";
  const RunResult r = run_lfsim({"simulate", rig.string(), "-o", out.string(), "-t", "1", "-q"}, dir.path());
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(out / "dataset.json")) << r.err;
}

class BadRigFileCli : public ::testing::TestWithParam<std::string> {};

TEST_P(BadRigFileCli, SimulateExitsTwoNamingFileAndLineWithoutOutput) {
  const fs::path file = kBadRigs / GetParam();
  const auto expect = read_bad_rig_expectation(file);
  ASSERT_TRUE(expect) << file;
  ScratchDir dir("cli_" + fs::path(GetParam()).stem().string());
  const fs::path out = dir.path() / "out";
  const RunResult r = run_lfsim({"simulate", file.string(), "-o", out.string(), "-t", "1", "-q"}, dir.path());
  const std::string where = (kBadRigs / expect->file).lexically_normal().string() +
                            (expect->line > 0 ? ":" + std::to_string(expect->line) + ":" : ": ");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find(where), std::string::npos) << "expected stderr to name " << where << "\n  got: " << r.err;
  EXPECT_NE(r.err.find(expect->message), std::string::npos) << "expected '" << expect->message << "' in: " << r.err;
  EXPECT_FALSE(fs::exists(out)) << "the output folder was created before the rig was rejected";
}

INSTANTIATE_TEST_SUITE_P(BadRigs, BadRigFileCli, ::testing::ValuesIn(bad_rig_files()), test_name);

}  // namespace
}  // namespace lfsim
