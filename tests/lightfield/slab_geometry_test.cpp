// The slab's geometry: the plane fit, grid detection and the camera-plane
// index, against brute force and exact properties.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "lfsim/lightfield/build.h"
#include "lfsim/lightfield/lightfield.h"
#include "scratch_dir.h"

namespace lfsim::lightfield {
namespace {

Rigid3 pose(const Vec3& c, const Mat3& R) {
  Rigid3 T = Rigid3::Identity();
  T.linear() = R;
  T.translation() = c;
  return T;
}

Mat3 rotation(double ax, double ay, double az) {
  return (Eigen::AngleAxisd(az, Vec3::UnitZ()) * Eigen::AngleAxisd(ay, Vec3::UnitY()) *
          Eigen::AngleAxisd(ax, Vec3::UnitX()))
      .toRotationMatrix();
}

TEST(FitPlanes, RecoversATiltedPlaneOfCentres) {
  // Centres on a plane with normal n (cameras looking roughly along n), any
  // in-plane rotation: the fit gives n, its sign along the viewing direction,
  // and the centroid.
  const Mat3 R = rotation(0.3, -0.5, 0.2);
  const Vec3 n = R.col(2), origin(1, 2, 3);
  std::vector<Rigid3> poses;
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-0.2, 0.2);
  Vec3 mean = Vec3::Zero();
  for (int i = 0; i < 30; ++i) {
    const Vec3 c = origin + u(rng) * R.col(0) + u(rng) * R.col(1);
    mean += c;
    poses.push_back(pose(c, R * rotation(0.05 * u(rng), 0.05 * u(rng), 0)));
  }
  const formats::SlabPlanes p = fit_planes(poses);
  EXPECT_NEAR(p.normal.dot(n), 1.0, 1e-12);
  EXPECT_LT((p.origin - mean / 30).norm(), 1e-12);
  EXPECT_NEAR(p.s_axis.dot(p.normal), 0, 1e-12);
  EXPECT_NEAR((p.s_axis.cross(p.t_axis) - p.normal).norm(), 0, 1e-12);
}

TEST(FitPlanes, CollinearAndSingleCentres) {
  // A line of cameras along x looking along z tilted by 10 degrees about x:
  // the plane contains the line and is closest to perpendicular to the view.
  const Mat3 R = rotation(0.17, 0, 0);
  std::vector<Rigid3> line;
  for (int i = 0; i < 5; ++i) line.push_back(pose(Vec3(0.1 * i, 0, 0), R));
  const formats::SlabPlanes p = fit_planes(line);
  EXPECT_NEAR(p.normal.dot(Vec3::UnitX()), 0, 1e-12);
  const Vec3 v = R.col(2);
  const Vec3 expected = (v - v.dot(Vec3::UnitX()) * Vec3::UnitX()).normalized();
  EXPECT_NEAR(p.normal.dot(expected), 1, 1e-12);
  const formats::SlabPlanes one = fit_planes({pose(Vec3(1, 1, 1), R)});
  EXPECT_NEAR(one.normal.dot(R.col(2)), 1, 1e-12);
}

TEST(FindGrid, FindsShuffledNoisyGridsAndRejectsOthers) {
  std::mt19937 rng(7);
  std::normal_distribution<double> noise(0, 1e-4);
  std::vector<Vec2> st;
  std::vector<std::array<int, 2>> rc;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 6; ++c) {
      st.emplace_back(0.05 * c + noise(rng), 0.03 * r + noise(rng));
      rc.push_back({r, c});
    }
  std::vector<int> perm(st.size());
  std::iota(perm.begin(), perm.end(), 0);
  std::shuffle(perm.begin(), perm.end(), rng);
  std::vector<Vec2> shuffled;
  for (int i : perm) shuffled.push_back(st[i]);
  const auto g = find_grid(shuffled);
  ASSERT_TRUE(g);
  EXPECT_EQ(g->rows, 4);
  EXPECT_EQ(g->columns, 6);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 6; ++c) EXPECT_EQ(rc[perm[g->index[r * 6 + c]]], (std::array<int, 2>{r, c}));
  // One view missing: a grid with a hole where it was; one moved half a
  // spacing: not a grid.
  std::vector<Vec2> holed(st.begin(), st.end() - 1);
  const auto gh = find_grid(holed);
  ASSERT_TRUE(gh);
  EXPECT_EQ(gh->rows * gh->columns, 24);
  EXPECT_EQ(gh->index[23], -1);
  EXPECT_EQ(std::count(gh->index.begin(), gh->index.end(), -1), 1);
  // The first row and the first column: 9 of 24 lattice points, not a grid.
  std::vector<Vec2> sparse(st.begin(), st.begin() + 6);
  for (int r = 1; r < 4; ++r) sparse.push_back(st[r * 6]);
  EXPECT_FALSE(find_grid(sparse));
  std::vector<Vec2> moved = st;
  moved[7].x() += 0.025;
  EXPECT_FALSE(find_grid(moved));
  std::vector<Vec2> random;
  for (int i = 0; i < 20; ++i) random.emplace_back(std::uniform_real_distribution<double>(0, 1)(rng), std::uniform_real_distribution<double>(0, 1)(rng));
  EXPECT_FALSE(find_grid(random));
}

// A slab of tiny views at the given camera-plane positions (plane z = 0,
// cameras looking along +z).
LightField slab_at(const test::ScratchDir& dir, const std::string& name, const std::vector<Vec2>& st) {
  formats::SlabHeader h;
  h.planes.focal_depth = 1;
  h.planes.focal_depth_source = "option";
  for (std::size_t i = 0; i < st.size(); ++i) {
    formats::SlabView v;
    v.name = "v" + std::to_string(i);
    v.camera = CameraModel::pinhole(4, 4, 4, 4);
    v.T_world_cam.translation() = Vec3(st[i].x(), st[i].y(), 0);
    v.st = st[i];
    h.views.push_back(v);
  }
  std::vector<Vec2> copy = st;
  h.grid = find_grid(copy);
  h.provenance.input_type = "test";
  const auto path = dir.path() / (name + ".slab");
  formats::write_slab(path, h, std::vector<bool>(st.size(), false),
                      [](std::size_t, std::uint8_t* rgba, float*) { std::fill(rgba, rgba + 64, 255); });
  return LightField::open(path);
}

void expect_reproduces_position(const LightField& lf, const Vec2& x) {
  const CameraWeights w = lf.interpolation_weights(x);
  ASSERT_GE(w.count, 1);
  Vec2 sum = Vec2::Zero();
  double wsum = 0;
  for (int k = 0; k < w.count; ++k) {
    EXPECT_GE(w.weight[k], 0);
    sum += double(w.weight[k]) * lf.views()[w.view[k]].st;
    wsum += w.weight[k];
  }
  EXPECT_NEAR(wsum, 1, 1e-6);
  if (w.inside) {
    EXPECT_LT((sum - x).norm(), 1e-6) << x.transpose();
  }
}

TEST(CameraIndex, WeightsReproduceThePointOnGridsAndTriangulations) {
  // Linear precision: inside the hull, the weighted view positions are the
  // point itself (bilinear on a grid and barycentric weights both have it).
  test::ScratchDir dir("camera_index");
  std::vector<Vec2> grid, scattered;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) grid.emplace_back(0.1 * c, 0.07 * r);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  for (int i = 0; i < 17; ++i) scattered.emplace_back(u(rng), u(rng));
  const LightField lg = slab_at(dir, "grid", grid), ls = slab_at(dir, "scattered", scattered);
  ASSERT_TRUE(lg.header().grid);
  ASSERT_FALSE(ls.header().grid);
  // The grid without an interior view: bilinear where a cell is complete,
  // barycentric around the hole, both exact for linear functions.
  std::vector<Vec2> holed = grid;
  holed.erase(holed.begin() + 5);
  const LightField lh = slab_at(dir, "holed", holed);
  ASSERT_TRUE(lh.header().grid);
  EXPECT_EQ(std::count(lh.header().grid->index.begin(), lh.header().grid->index.end(), -1), 1);
  int inside = 0;
  for (int i = 0; i < 400; ++i) {
    const Vec2 a(u(rng) * 0.5 + 0.15, u(rng) * 0.2 + 0.07), b(u(rng) * 1.2, u(rng) * 1.2);
    expect_reproduces_position(lg, a);
    expect_reproduces_position(lh, a);
    expect_reproduces_position(ls, b);
    inside += ls.interpolation_weights(b).inside;
  }
  EXPECT_GT(inside, 100);  // the test exercised the triangulation
}

TEST(CameraIndex, NearestViewMatchesBruteForce) {
  test::ScratchDir dir("camera_index_nearest");
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  std::vector<Vec2> st;
  for (int i = 0; i < 40; ++i) st.emplace_back(u(rng), 0.3 * u(rng));
  const LightField lf = slab_at(dir, "n", st);
  for (int i = 0; i < 2000; ++i) {
    const Vec2 x(1.3 * u(rng), 0.6 * u(rng));
    int best = 0;
    for (int k = 1; k < 40; ++k)
      if ((st[k] - x).squaredNorm() < (st[best] - x).squaredNorm()) best = k;
    EXPECT_DOUBLE_EQ((lf.views()[lf.nearest_view(x)].st - x).squaredNorm(), (st[best] - x).squaredNorm());
  }
}

TEST(CameraIndex, RayCrossingsAreExact) {
  test::ScratchDir dir("camera_index_cross");
  const LightField lf = slab_at(dir, "c", {Vec2(0, 0), Vec2(0.1, 0), Vec2(0, 0.1)});
  Vec2 st;
  Vec3 p;
  // A ray from (0.3, -0.2, -0.5) towards (1, 1, 2): crosses z = 0 and z = 2.
  const Vec3 o(0.3, -0.2, -0.5), d = Vec3(0.7, 1.2, 2.5);
  ASSERT_TRUE(lf.cross(o, d, 2.0, &st, &p));
  EXPECT_LT((st - Vec2(0.3 + 0.7 * 0.2, -0.2 + 1.2 * 0.2)).norm(), 1e-15);
  EXPECT_LT((p - (o + d)).norm(), 1e-15);
  EXPECT_FALSE(lf.cross(o, Vec3(1, 0, 0), 2.0, &st, &p));   // parallel
  EXPECT_FALSE(lf.cross(o, Vec3(0, 0, -1), 2.0, &st, &p));  // away from the focal plane
}

}  // namespace
}  // namespace lfsim::lightfield
