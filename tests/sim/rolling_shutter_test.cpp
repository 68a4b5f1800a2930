// Rolling shutter: the fixed-point row solve against a brute-force scan of
// every row's pose, a render whose rows lean by the analytic amount for a
// camera moving sideways past a wall, truth corners against the analytic
// shift, determinism across threads, the 0-delay identity, and the rig
// file's checks of camera.line_delay_s.
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <gtest/gtest.h>

#include <Eigen/Geometry>

#include "lfsim/formats/dataset.h"
#include "lfsim/formats/truth.h"
#include "lfsim/render/image_io.h"
#include "lfsim/sim/rig.h"
#include "lfsim/sim/rolling_shutter.h"
#include "lfsim/sim/simulate.h"
#include "scratch_dir.h"

namespace fs = std::filesystem;
using namespace lfsim;

namespace {

std::string slurp(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

// A path that translates and turns: views 0.05 s apart.
std::vector<sim::View> moving_path() {
  std::vector<sim::View> views;
  for (int i = 0; i < 4; ++i) {
    sim::View v;
    v.name = "v" + std::to_string(i);
    v.time_s = 0.05 * i;
    const Eigen::AngleAxisd turn(0.08 * i, Vec3(0.3, 1, 0.2).normalized());
    v.T_world_cam.linear() = turn.toRotationMatrix();
    v.T_world_cam.translation() = Vec3(0.15 * i, -0.1 * i, 0.02 * i * i);
    views.push_back(v);
  }
  return views;
}

// The brute force: every row's pose, the point projected from it; the row
// whose projection lands on it (|y - r| <= 1/2), and the continuous root of
// y_r - r between the consecutive rows where it changes sign.
struct BruteForce {
  int row = -1;
  Vec2 px_at_row = Vec2::Zero();
  std::optional<double> root;
};

BruteForce brute_force(const CameraModel& cam, const std::vector<sim::View>& views, double t0, double delay,
                       const Vec3& X) {
  BruteForce b;
  double best = 1e300;
  std::optional<double> g_prev;
  for (int r = 0; r < cam.height; ++r) {
    const Rigid3 T = sim::pose_at_time(views, t0 + r * delay);
    const auto q = cam.project(T.inverse() * X);
    if (!q) {
      g_prev.reset();
      continue;
    }
    const double g = q->y() - r;
    if (std::abs(g) <= 0.5 && std::abs(g) < best) best = std::abs(g), b.row = r, b.px_at_row = *q;
    if (g_prev && ((*g_prev <= 0) != (g <= 0))) b.root = (r - 1) + *g_prev / (*g_prev - g);
    g_prev = g;
  }
  return b;
}

}  // namespace

TEST(RollingShutter, FixedPointSolveAgreesWithABruteForceScanOfEveryRow) {
  CameraModel cam = CameraModel::pinhole(320, 240, 300, 300);
  cam.dist = {-0.05, 0.01, 0.0005, -0.0003, 0};
  const auto views = moving_path();
  const double t0 = 0.04, delay = 2e-4;  // 48 ms of readout
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  int on_image = 0, checked = 0;
  double worst_root = 0, worst_px = 0;
  for (int i = 0; i < 400; ++i) {
    // Points in front of the camera over the readout, some off the image.
    const Rigid3 T_mid = sim::pose_at_time(views, t0 + 120 * delay);
    const Vec3 X = T_mid * Vec3(1.2 * u(rng), 0.9 * u(rng), 2.0 + 0.8 * u(rng));
    const auto fp = sim::rolling_projection(cam, [&](double t) { return sim::pose_at_time(views, t); }, t0, delay, X);
    const BruteForce bf = brute_force(cam, views, t0, delay, X);
    ASSERT_TRUE(fp.converged) << "point " << i;
    ++checked;
    // The solution is its own row's projection.
    const Rigid3 T_row = sim::pose_at_time(views, t0 + fp.row * delay);
    const Vec2 q = *cam.project(T_row.inverse() * X);
    EXPECT_NEAR(q.y(), fp.row, 1e-8);
    EXPECT_LT((q - *fp.px).norm(), 1e-7);
    EXPECT_EQ(fp.on_image, bf.row >= 0) << "point " << i << " row " << fp.row;
    if (!fp.on_image || bf.row < 0) continue;
    ++on_image;
    // The row it lands on is the brute force's; the continuous root too.
    EXPECT_LE(std::abs(fp.row - bf.row), 0.5 + 1e-9) << "point " << i;
    // No sign change between row centres: the root lies in an edge row's
    // outer half (film y in [-0.5, 0) or (H - 1, H - 0.5]).
    if (bf.root) worst_root = std::max(worst_root, std::abs(fp.row - *bf.root));
    else EXPECT_TRUE(bf.row == 0 || bf.row == cam.height - 1) << "point " << i << " row " << bf.row;
    // Within a row of the brute force's row, the image moves less than a
    // pixel here (the fast corner: about 0.4 px a row).
    worst_px = std::max(worst_px, (*fp.px - bf.px_at_row).norm());
  }
  std::printf("[rolling shutter] %d points, %d on the image: |row - brute-force root| <= %.2e px, "
              "|px - brute-force row's px| <= %.3f px\n", checked, on_image, worst_root, worst_px);
  EXPECT_GT(on_image, 100);
  EXPECT_LT(worst_root, 2e-3);  // the linear interpolation between rows
  EXPECT_LT(worst_px, 0.5);
}

TEST(RollingShutter, ZeroDelayIsTheProjectionAtTheFrameStart) {
  const CameraModel cam = CameraModel::pinhole(64, 48, 50, 50);
  const auto views = moving_path();
  const Vec3 X(0.1, 0.05, 2);
  const auto fp = sim::rolling_projection(cam, [&](double t) { return sim::pose_at_time(views, t); }, 0.07, 0, X);
  const Rigid3 T = sim::pose_at_time(views, 0.07);
  ASSERT_TRUE(fp.converged && fp.px);
  EXPECT_EQ(*fp.px, *cam.project(T.inverse() * X));
  EXPECT_EQ(fp.iterations, 1);
}

TEST(RollingShutter, NoFixedPointWhenTheImageOutrunsTheReadoutAndNoneBehindTheCamera) {
  const CameraModel cam = CameraModel::pinhole(64, 48, 50, 50);
  // Down the image at 3 rows per line delay: y <- a + 3 y diverges.
  std::vector<sim::View> views(2);
  views[1].time_s = 1;
  views[1].T_world_cam.translation() = Vec3(0, -3 * 2.0 / 50 / 1e-3, 0);  // 3 px per ms at depth 2
  const auto fast = sim::rolling_projection(cam, [&](double t) { return sim::pose_at_time(views, t); }, 0, 1e-3,
                                            Vec3(0, 0, 2));
  EXPECT_FALSE(fast.converged);
  EXPECT_FALSE(fast.px.has_value());
  const auto behind = sim::rolling_projection(cam, [&](double t) { return sim::pose_at_time(views, t); }, 0, 1e-6,
                                              Vec3(0, 0, -2));
  EXPECT_FALSE(behind.converged);
  EXPECT_FALSE(behind.px.has_value());
}

namespace {

// The motion blur test's geometry: the camera at z = 1 looks down -z at the
// tagroom's back wall (z = -1.5, depth 2.5) and moves along +x at 2 m/s.
constexpr double kFx = 110, kZ = 2.5, kSpeed = 2.0;
constexpr int kW = 160, kH = 120;

fs::path write_rig(const fs::path& dir, const std::string& name, const std::string& delay_line, int spp = 64) {
  fs::create_directories(dir);
  const fs::path f = dir / (name + ".yaml");
  std::ofstream(f) << "scene: tagroom\n"
                      "render: {spp: " << spp << ", integrator: direct, seed: 3}\n"
                      "camera: {width: " << kW << ", height: " << kH << ", fx: " << kFx << ", fy: " << kFx
                   << ", exposure_s: 0.005" << delay_line << "}\n"
                      "timing: {frame_interval_s: 0.1}\n"
                      "images: {encoding: linear, bits: 16}\n"
                      "path: {type: line, start: [-0.2, 1.45, 1.0], end: [0.2, 1.45, 1.0], views: 3, "
                      "direction: [0, 0, -1]}\n";
  return f;
}

std::vector<double> green(const fs::path& png) {
  const render::ImageBuffer im = render::read_image(png, true);
  std::vector<double> g(static_cast<std::size_t>(im.width) * im.height);
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) g[static_cast<std::size_t>(y) * im.width + x] = im.at(1, x, y);
  return g;
}

// Pixels of the back wall's tags (depth kZ; the room's objects are nearer):
// the boxes of their four visible corners in the global truth, 3 px wider
// (the wall around them, so that the tags' edges are inside).
std::vector<std::array<int, 4>> wall_tag_boxes(const formats::Truth& t, const std::string& view) {
  std::vector<std::array<int, 4>> boxes;
  for (const auto& o : t.observations) {
    if (o.view != view || o.facet >= 0 || !(o.visible[0] && o.visible[1] && o.visible[2] && o.visible[3])) continue;
    bool wall = false;
    for (const auto& tag : t.tags)
      if (tag.id == o.tag && tag.corners_world) wall = std::abs((*tag.corners_world)[0].z() + 1.5) < 0.01;
    if (!wall) continue;
    double x0 = 1e9, x1 = -1e9, y0 = 1e9, y1 = -1e9;
    for (const auto& c : o.corners_px)
      x0 = std::min(x0, c->x()), x1 = std::max(x1, c->x()), y0 = std::min(y0, c->y()), y1 = std::max(y1, c->y());
    boxes.push_back({static_cast<int>(std::floor(x0)) - 3, static_cast<int>(std::ceil(x1)) + 3,
                     static_cast<int>(std::floor(y0)) - 3, static_cast<int>(std::ceil(y1)) + 3});
  }
  return boxes;
}

// RMS of rolling(x, r) - global(x + a r, r) (linear interpolation) over
// the boxes.
double rms_for_lean(const std::vector<double>& rolling, const std::vector<double>& global, double a,
                    const std::vector<std::array<int, 4>>& boxes) {
  double e = 0;
  int n = 0;
  for (const auto& b : boxes)
  for (int y = std::max(b[2], 0); y <= std::min(b[3], kH - 1); ++y)
    for (int x = std::max(b[0], 8); x <= std::min(b[1], kW - 9); ++x) {
      const double u = x + a * y;
      const int i = static_cast<int>(std::floor(u));
      const double f = u - i;
      const auto px = [&](int k) { return global[static_cast<std::size_t>(y) * kW + std::clamp(k, 0, kW - 1)]; };
      const double d = rolling[static_cast<std::size_t>(y) * kW + x] - ((1 - f) * px(i) + f * px(i + 1));
      e += d * d;
      ++n;
    }
  return std::sqrt(e / n);
}

}  // namespace

TEST(RollingShutter, RowsOfARenderLeanByTheCameraMotionDuringTheReadout) {
  const test::ScratchDir scratch("rolling_render");
  const fs::path& dir = scratch.path();
  constexpr double kDelay = 5e-4;  // 60 ms of readout: 5.3 px of lean over the frame
  sim::SimulateOptions o;
  o.quiet = true;
  o.output = dir / "global";
  sim::simulate(sim::load_rig(write_rig(dir, "global", "").string()), o);
  o.output = dir / "rolling";
  sim::simulate(sim::load_rig(write_rig(dir, "rolling", ", line_delay_s: 0.0005").string()), o);
  const auto global = green(dir / "global" / "images" / "view_001.png");
  const auto rolling = green(dir / "rolling" / "images" / "view_001.png");
  const auto tg = formats::read_truth(dir / "global");
  const auto tr = formats::read_truth(dir / "rolling");
  ASSERT_TRUE(tg && tr);
  const auto boxes = wall_tag_boxes(*tg, "view_001");
  ASSERT_GE(boxes.size(), 2u);

  // Row r is seen r * delay later, the camera kSpeed * r * delay further
  // along +x: the wall moves left by fx * that / Z, so a vertical edge leans.
  const double a_true = kFx * kSpeed * kDelay / kZ;  // 0.044 px per row
  double a_best = 0, e_best = 1e300;
  for (int k = 0; k <= 200; ++k) {
    const double a = 0.1 * k / 200;
    const double e = rms_for_lean(rolling, global, a, boxes);
    if (e < e_best) e_best = e, a_best = a;
  }
  const double e_none = rms_for_lean(rolling, global, 0, boxes);
  std::printf("[rolling shutter] lean %.4f px/row (predicted %.4f); rms %.5f at it, %.5f without lean\n", a_best,
              a_true, e_best, e_none);
  EXPECT_NEAR(a_best, a_true, 0.05 * a_true);
  EXPECT_LT(e_best, 0.5 * e_none);

  // Truth: each corner moves left by fx * v * (its row's time) / depth and
  // stays on its row (the motion is horizontal), against the global truth.
  ASSERT_TRUE(tr->views[1].rolling_shutter.has_value());
  EXPECT_EQ(tr->views[1].rolling_shutter->frame_start_s, 0.1);
  EXPECT_EQ(tr->views[1].rolling_shutter->line_delay_s, kDelay);
  EXPECT_FALSE(tg->views[1].rolling_shutter.has_value());
  const auto ds = formats::read_dataset(dir / "rolling");
  ASSERT_TRUE(ds.views[1].rolling_shutter.has_value());
  EXPECT_EQ(ds.views[1].rolling_shutter->line_delay_s, kDelay);
  int compared = 0;
  for (const auto& og : tg->observations) {
    if (og.view != "view_001" || og.facet >= 0) continue;
    for (const auto& orr : tr->observations) {
      if (orr.view != og.view || orr.tag != og.tag || orr.facet != og.facet) continue;
      const formats::TruthTag* tag = nullptr;
      for (const auto& t : tg->tags)
        if (t.id == og.tag) tag = &t;
      ASSERT_TRUE(tag && tag->corners_world);
      for (int k = 0; k < 4; ++k) {
        if (!og.corners_px[k] || !orr.corners_px[k]) continue;
        const Vec2 g = *og.corners_px[k];
        const double depth = (tg->views[1].T_world_cam.inverse() * (*tag->corners_world)[k]).z();
        EXPECT_NEAR(orr.corners_px[k]->y(), g.y(), 1e-9);
        EXPECT_NEAR(orr.corners_px[k]->x(), g.x() - kFx * kSpeed * g.y() * kDelay / depth, 1e-9);
        ++compared;
      }
    }
  }
  EXPECT_GT(compared, 8);
}

TEST(RollingShutter, SameBytesWhateverTheThreadCount) {
  const test::ScratchDir scratch("rolling_threads");
  const fs::path& dir = scratch.path();
  const fs::path rig = write_rig(dir, "rolling", ", line_delay_s: 0.0005", 8);
  sim::SimulateOptions o;
  o.quiet = true;
  o.threads = 1;
  o.output = dir / "one";
  sim::simulate(sim::load_rig(rig.string()), o);
  o.threads = 2;
  o.output = dir / "two";
  sim::simulate(sim::load_rig(rig.string()), o);
  for (const char* f : {"images/view_000.png", "images/view_001.png", "images/view_002.png", "truth.json",
                        "dataset.json"})
    EXPECT_EQ(slurp(dir / "one" / f), slurp(dir / "two" / f)) << f;
}

TEST(RollingShutter, ZeroDelayWritesWhatARigWithoutTheKeyWrites) {
  const test::ScratchDir scratch("rolling_zero");
  const fs::path& dir = scratch.path();
  sim::SimulateOptions o;
  o.quiet = true;
  o.output = dir / "absent";
  sim::simulate(sim::load_rig(write_rig(dir, "absent", "", 8).string()), o);
  o.output = dir / "zero";
  sim::simulate(sim::load_rig(write_rig(dir, "zero", ", line_delay_s: 0", 8).string()), o);
  for (const char* f : {"images/view_000.png", "images/view_001.png", "images/view_002.png", "dataset.json"})
    EXPECT_EQ(slurp(dir / "absent" / f), slurp(dir / "zero" / f)) << f;
  // truth.json differs only in the rig's fingerprint (the rig files differ).
  auto ta = formats::read_truth(dir / "absent"), tz = formats::read_truth(dir / "zero");
  ASSERT_TRUE(ta && tz);
  ta->simulation.reset();
  tz->simulation.reset();
  EXPECT_EQ(formats::truth_text(*ta), formats::truth_text(*tz));
  EXPECT_EQ(slurp(dir / "absent" / "truth.json").find("rolling_shutter"), std::string::npos);
}

TEST(RollingShutter, RigRefusesANegativeDelayAReadoutLongerThanTheFrameAndAnArray) {
  const test::ScratchDir scratch("rolling_checks");
  const fs::path& dir = scratch.path();
  const auto message = [&](const std::string& name, const std::string& body) -> std::string {
    const fs::path f = dir / (name + ".yaml");
    std::ofstream(f) << body;
    try {
      sim::load_rig(f.string());
    } catch (const InputError& e) {
      return e.what();
    }
    return "";
  };
  const std::string head = "scene: tagroom\ncamera: {width: 100, height: 100, fx: 80, fy: 80, line_delay_s: ";
  const std::string path = "path: {type: line, start: [0, 1.4, 1], end: [0.2, 1.4, 1], views: 2, direction: [0, 0, -1]}\n";
  const std::string neg = message("neg", head + "-1e-5}\n" + path);
  EXPECT_NE(neg.find("neg.yaml"), std::string::npos) << neg;
  EXPECT_NE(neg.find("line_delay_s"), std::string::npos) << neg;
  // 100 rows x 2 ms = 0.2 s > the 0.1 s between views.
  const std::string slow = message("slow", head + "0.002}\n" + path);
  EXPECT_NE(slow.find("slow.yaml"), std::string::npos) << slow;
  EXPECT_NE(slow.find("camera.line_delay_s"), std::string::npos) << slow;
  EXPECT_NE(slow.find("frame period 0.1"), std::string::npos) << slow;
  EXPECT_EQ(message("fits", head + "0.0009}\n" + path), "");
  const std::string array = message("array", head + "1e-5}\ncapture: array\n" + path);
  EXPECT_NE(array.find("camera.line_delay_s"), std::string::npos) << array;
}
