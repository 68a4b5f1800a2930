// Mirror-array datasets as light fields: the virtual camera of a facet (the
// flipped photo seen from the reflected, x-flipped pose) checked against the
// mirror-imaging rule of docs/conventions.md and against the simulator's own
// projections through the facets; the facet masks; the calibration route
// (nominal corners on the calibrated planes, facets not ok left out, no
// corners refused); and a small rendered 3x3 array built into a light field
// and rendered at a facet's own pose and at a novel pose, compared with a
// render of the scene from that pose.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "lfsim/core/error.h"
#include "lfsim/core/json.h"
#include "lfsim/formats/calibration.h"
#include "lfsim/formats/dataset.h"
#include "lfsim/formats/slab.h"
#include "lfsim/formats/truth.h"
#include "lfsim/lightfield/capture.h"
#include "run_lfsim.h"
#include "scratch_dir.h"

namespace lfsim {
namespace {

namespace fs = std::filesystem;
using lightfield::Capture;
using lightfield::PosedView;
using lightfield::PoseSource;
using test::run_lfsim;
using test::ScratchDir;

// The reflection of a point through n.x = d, written out (not through the module).
Vec3 mirror(const formats::Plane& p, const Vec3& x) { return x - 2 * (p.n.dot(x) - p.d) * p.n; }

Rigid3 look(const Vec3& eye, const Vec3& target, const Vec3& up) {
  const Vec3 z = (target - eye).normalized();
  const Vec3 x = (-up).cross(z).normalized();
  Rigid3 T = Rigid3::Identity();
  T.linear().col(0) = x;
  T.linear().col(1) = z.cross(x);
  T.linear().col(2) = z;
  T.translation() = eye;
  return T;
}

formats::Plane plane_through(const Vec3& point, const Vec3& normal) {
  formats::Plane p;
  p.n = normal.normalized();
  p.d = p.n.dot(point);
  return p;
}

// The four corners of a square facet of side `s` centred at `c` in plane p.
std::array<Vec3, 4> square(const formats::Plane& p, const Vec3& c, double s) {
  const Vec3 a = p.n.cross(Vec3::UnitY()).normalized(), b = p.n.cross(a);
  return {c + s / 2 * (-a - b), c + s / 2 * (a - b), c + s / 2 * (a + b), c + s / 2 * (-a + b)};
}

// A mirror dataset written without rendering: one photo, two tilted facets in
// front of a camera with strong, non-centred distortion.
struct SyntheticMirrors {
  CameraModel camera;
  Rigid3 T_world_cam;
  std::vector<formats::TruthFacet> facets;
};

SyntheticMirrors write_synthetic(const fs::path& dir, bool layout) {
  SyntheticMirrors s;
  s.camera.width = 640;
  s.camera.height = 480;
  s.camera.fx = 500;
  s.camera.fy = 505;
  s.camera.cx = 331.25;
  s.camera.cy = 228.75;
  s.camera.dist = {-0.12, 0.03, 0.0015, -0.0025, 0.004};
  s.T_world_cam = look(Vec3(0.05, 1.3, 0.1), Vec3(0, 1.32, 1.1), Vec3(0, 1, 0));
  const Vec3 centres[2] = {{-0.17, 1.3, 1.1}, {0.17, 1.33, 1.12}};
  const Vec3 normals[2] = {{0.12, 0.05, -1}, {-0.08, -0.1, -1}};
  for (int f = 0; f < 2; ++f) {
    formats::TruthFacet t;
    t.id = f;
    t.plane = plane_through(centres[f], normals[f]);
    t.corners_world = square(t.plane, centres[f], 0.3);
    t.size = Vec2(0.3, 0.3);
    s.facets.push_back(t);
  }
  formats::Dataset ds;
  ds.root = fs::absolute(dir);
  ds.camera = s.camera;
  ds.facet_count = 2;
  if (layout)
    for (const formats::TruthFacet& f : s.facets) ds.facet_layout.push_back(f);
  formats::ViewInfo v;
  v.name = "view_000";
  v.file = "images/view_000.png";
  ds.views.push_back(v);
  formats::write_dataset(dir, ds);
  formats::Truth truth;
  truth.camera = s.camera;
  formats::TruthView tv;
  tv.name = "view_000";
  tv.T_world_cam = s.T_world_cam;
  truth.views.push_back(tv);
  truth.facets = s.facets;
  formats::write_truth(dir, truth);
  return s;
}

TEST(MirrorViews, VirtualCameraSeesThroughTheMirrorWhatThePhotoShowsFlipped) {
  const ScratchDir dir("mirror_identity");
  const SyntheticMirrors s = write_synthetic(dir.path(), true);
  const Capture cap = lightfield::capture_from_dataset(dir.path(), PoseSource::kTruth);
  EXPECT_EQ(cap.input_type, "lfsim-mirror-dataset");
  ASSERT_EQ(cap.views.size(), 2u);
  const int W = s.camera.width;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> ux(-0.5, 0.5), uz(1.5, 4.0);
  for (const PosedView& v : cap.views) {
    SCOPED_TRACE(v.name);
    const formats::TruthFacet& f = s.facets.at(v.facet);
    EXPECT_EQ(v.name, "view_000_facet" + std::to_string(f.id));
    EXPECT_TRUE(v.flip);
    EXPECT_EQ(v.image.filename(), "view_000.png");
    // A proper rigid motion.
    EXPECT_NEAR(v.T_world_cam.linear().determinant(), 1.0, 1e-12);
    EXPECT_LT((v.T_world_cam.linear().transpose() * v.T_world_cam.linear() - Mat3::Identity()).norm(), 1e-12);
    // The virtual centre is the camera centre mirrored.
    EXPECT_LT((v.T_world_cam.translation() - mirror(f.plane, s.T_world_cam.translation())).norm(), 1e-12);
    EXPECT_DOUBLE_EQ(v.camera.cx, W - 1 - s.camera.cx);
    EXPECT_DOUBLE_EQ(v.camera.dist[3], -s.camera.dist[3]);
    // World points X in front of the virtual camera: the photo shows each at
    // project(K, T_cam_world M X); the flipped photo must show it at
    // project(K', T_virt_world X), W - 1 - x of the former.
    const Rigid3 T_cam_world = s.T_world_cam.inverse(), T_virt_world = v.T_world_cam.inverse();
    int checked = 0;
    for (int i = 0; i < 500; ++i) {
      const Vec3 p_cam(ux(rng) * 2.5, ux(rng) * 2, uz(rng));  // in front of the real camera
      const Vec3 X = mirror(f.plane, s.T_world_cam * p_cam);  // behind the mirror, seen through it
      const std::optional<Vec2> q = s.camera.project(T_cam_world * mirror(f.plane, X));
      const std::optional<Vec2> qv = v.camera.project(T_virt_world * X);
      ASSERT_EQ(q.has_value(), qv.has_value());
      if (!q) continue;
      ++checked;
      EXPECT_NEAR(qv->x(), W - 1 - q->x(), 1e-9);
      EXPECT_NEAR(qv->y(), q->y(), 1e-9);
    }
    EXPECT_GT(checked, 400);
    // The mask: the facet's corners where the flipped photo shows them.
    ASSERT_EQ(v.mask.size(), 4u);
    for (int k = 0; k < 4; ++k) {
      const Vec2 q = *s.camera.project(T_cam_world * f.corners_world[k]);
      EXPECT_NEAR(v.mask[k].x(), W - 1 - q.x(), 1e-9);
      EXPECT_NEAR(v.mask[k].y(), q.y(), 1e-9);
    }
  }
}

// calibration.json for the synthetic dataset: the camera pose moved a little,
// facet 0 with its plane shifted 1 cm, facet 1 as `facet1_status` says.
void write_calibration(const fs::path& dir, const SyntheticMirrors& s, formats::Status facet1_status,
                       const formats::Mat6& pose_cov = formats::Mat6::Identity() * 1e-8,
                       const Eigen::Matrix4d& plane_cov = Eigen::Matrix4d::Identity() * 1e-8) {
  formats::Calibration c;
  c.camera.model = s.camera;
  formats::ViewEstimate v;
  v.name = "view_000";
  v.T_world_cam = s.T_world_cam;
  v.T_world_cam->translation() += Vec3(0.002, 0, 0);
  v.covariance = pose_cov;
  v.status = formats::Status::kOk;
  c.views.push_back(v);
  for (const formats::TruthFacet& t : s.facets) {
    formats::FacetEstimate f;
    f.id = t.id;
    f.plane = t.plane;
    if (t.id == 0) f.plane->d += 0.01;
    f.covariance = plane_cov;
    f.status = t.id == 1 ? facet1_status : formats::Status::kOk;
    if (t.id == 1 && facet1_status != formats::Status::kOk) f.note = "seen in too few views";
    c.facets.push_back(f);
  }
  formats::write_calibration(dir / "calibration.json", c);
}

TEST(MirrorViews, CalibratedPlanesCarryTheNominalCornersAndFacetsNotOkAreLeftOut) {
  const ScratchDir dir("mirror_calibrated");
  const SyntheticMirrors s = write_synthetic(dir.path(), true);
  write_calibration(dir.path(), s, formats::Status::kIllConditioned);
  const Capture cap = lightfield::capture_from_dataset(dir.path(), PoseSource::kCalibration);
  ASSERT_EQ(cap.views.size(), 1u);
  const PosedView& v = cap.views[0];
  EXPECT_EQ(v.facet, 0);
  bool noted = false;
  for (const std::string& n : cap.notes) noted = noted || (n.find("facet 1 left out") != std::string::npos &&
                                                           n.find("ill_conditioned") != std::string::npos);
  EXPECT_TRUE(noted) << testing::PrintToString(cap.notes);
  // The calibrated plane (1 cm further along n) and pose make the virtual
  // pose; the mask is the nominal corners moved onto that plane.
  formats::Plane p = s.facets[0].plane;
  p.d += 0.01;
  Rigid3 T_world_cam = s.T_world_cam;
  T_world_cam.translation() += Vec3(0.002, 0, 0);
  EXPECT_LT((v.T_world_cam.translation() - mirror(p, T_world_cam.translation())).norm(), 1e-12);
  const Rigid3 T_cam_world = T_world_cam.inverse();
  for (int k = 0; k < 4; ++k) {
    const Vec3 c = s.facets[0].corners_world[k] + 0.01 * p.n;  // on the calibrated plane
    const Vec2 q = *s.camera.project(T_cam_world * c);
    EXPECT_NEAR(v.mask[k].x(), s.camera.width - 1 - q.x(), 1e-9);
    EXPECT_NEAR(v.mask[k].y(), q.y(), 1e-9);
  }
}

// The covariance gate of a facet's view adds the facet plane's uncertainty
// to the camera pose's: checked against Monte Carlo sampling of both (the
// photo's pose as R = Exp(omega) R_est, c = c_est + v; the plane as
// (n + dn, d + dd)), each probe point seen through the sampled mirror.
TEST(MirrorViews, GateRayErrorAgreesWithMonteCarloOverPoseAndPlane) {
  const ScratchDir dir("mirror_gate");
  const SyntheticMirrors s = write_synthetic(dir.path(), true);
  std::mt19937_64 rng(5);
  std::normal_distribution<double> normal;
  formats::Mat6 A;
  Eigen::Matrix4d B;
  for (int i = 0; i < 36; ++i) A.data()[i] = 1e-3 * normal(rng);
  for (int i = 0; i < 16; ++i) B.data()[i] = 1e-3 * normal(rng);
  const formats::Mat6 pose_cov = A * A.transpose();
  const Eigen::Matrix4d plane_cov = B * B.transpose();
  write_calibration(dir.path(), s, formats::Status::kOk, pose_cov, plane_cov);
  fs::remove(dir.path() / "truth.json");
  Capture cap = lightfield::capture_from_dataset(dir.path(), PoseSource::kCalibration);
  ASSERT_EQ(cap.views.size(), 2u);
  const double D = 3.0;
  (void)lightfield::covariance_gate(dir.path(), {}, 0.5, D, cap);
  const formats::Calibration cal = formats::read_calibration(dir.path() / "calibration.json");
  const Rigid3 T = *cal.views[0].T_world_cam;
  const Eigen::LLT<formats::Mat6> Lp(pose_cov);
  const Eigen::LLT<Eigen::Matrix4d> Lf(plane_cov);
  const int samples = 20000;
  for (std::size_t vi = 0; vi < cap.views.size(); ++vi) {
    const PosedView& v = cap.views[vi];
    const formats::Plane plane = *cal.facets.at(v.facet).plane;
    ASSERT_EQ(cap.gate["views"][vi]["name"], v.name);
    const double gate_px = cap.gate["views"][vi]["ray_error_px"].get<double>();
    std::vector<Vec2> probes = v.mask;
    Vec2 mean_px = Vec2::Zero();
    for (const Vec2& q : v.mask) mean_px += q / double(v.mask.size());
    probes.push_back(mean_px);
    double worst = 0;
    for (const Vec2& px : probes) {
      const Vec2 xy = *v.camera.unproject_normalized(px);
      const Vec3 P = v.T_world_cam * Vec3(xy.x() * D, xy.y() * D, D);
      const Vec2 q0 = *s.camera.project(T.inverse() * mirror(plane, P));
      Vec2 m = Vec2::Zero();
      Mat2 second = Mat2::Zero();
      for (int k = 0; k < samples; ++k) {
        Eigen::Matrix<double, 6, 1> z6;
        Vec4 z4;
        for (int i = 0; i < 6; ++i) z6(i) = normal(rng);
        for (int i = 0; i < 4; ++i) z4(i) = normal(rng);
        const Eigen::Matrix<double, 6, 1> dp = Lp.matrixL() * z6;
        const Vec4 df = Lf.matrixL() * z4;
        const double a = dp.head<3>().norm();
        const Mat3 R = (a > 0 ? Eigen::AngleAxisd(a, dp.head<3>() / a).toRotationMatrix() : Mat3::Identity()) *
                       T.linear();
        const Vec3 c = T.translation() + dp.tail<3>();
        const Vec3 n = plane.n + df.head<3>();
        const double d = plane.d + df(3);
        const Vec3 X = P - 2 * (n.dot(P) - d) * n;
        const Vec2 q = *s.camera.project(R.transpose() * (X - c)) - q0;
        m += q;
        second += q * q.transpose();
      }
      m /= samples;
      const Eigen::SelfAdjointEigenSolver<Mat2> es(second / samples - m * m.transpose());
      worst = std::max(worst, std::sqrt(es.eigenvalues()(1)));
    }
    std::printf("%s: gate ray error %.4f px, Monte Carlo over pose and plane %.4f px\n", v.name.c_str(), gate_px, worst);
    EXPECT_GT(worst, 0.5);  // the plane's share matters at this scale
    EXPECT_NEAR(gate_px, worst, 0.05 * worst) << v.name;
  }
  // A facet plane without covariance (null) refuses its view, and only its.
  Json j = read_json_file(dir.path() / "calibration.json");
  j["facets"][1]["covariance"] = nullptr;
  std::ofstream(dir.path() / "calibration.json") << j.dump(2);
  Capture cap2 = lightfield::capture_from_dataset(dir.path(), PoseSource::kCalibration);
  const lightfield::CovarianceGate g = lightfield::covariance_gate(dir.path(), {}, 100, D, cap2);
  EXPECT_FALSE(g.passed);
  ASSERT_EQ(g.refused.size(), 1u);
  EXPECT_EQ(g.refused[0], "view_000_facet1: facet 1 has no plane covariance (null: undetermined)");
  EXPECT_TRUE(cap2.gate["views"][0]["passed"].get<bool>());
  EXPECT_TRUE(cap2.gate["views"][1]["ray_error_px"].is_null());
}

TEST(MirrorViews, NoCornersAnywhereIsRefused) {
  const ScratchDir dir("mirror_nocorners");
  const SyntheticMirrors s = write_synthetic(dir.path(), false);
  write_calibration(dir.path(), s, formats::Status::kOk);
  fs::remove(dir.path() / "truth.json");
  try {
    (void)lightfield::capture_from_dataset(dir.path(), PoseSource::kCalibration);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("facet 0 has no corners"), std::string::npos) << m;
    EXPECT_NE(m.find("mirrors.layout"), std::string::npos) << m;
  }
}

// ---------------------------------------------------------------------------
// A rendered array: the tag room through 3x3 aimed facets, half the size of
// the built-in tagroom-mirrors (640x480, 16 spp, path tracing), with a
// tangential term so that the flip of p2 matters.

const char* kCamera = "camera: {width: 640, height: 480, fx: 410, fy: 410, dist: [-0.08, 0.02, 0, 0.001, 0]}\n";

std::string mirror_rig() {
  return std::string("scene: tagroom\nrender: {spp: 16, integrator: path, seed: 3}\n") + kCamera +
         "path: {type: poses, poses: [{position: [0, 1.3, 0.1], target: [0, 1.3, 1.1], up: [0, 1, 0]}]}\n"
         "mirrors: {rows: 3, columns: 3, facet_size: 0.3, gap: 0.01, centre: [0, 1.3, 1.1], up: [0, 1, 0],"
         " tilt: aim, target: [0, 1.45, -1.5], frame_tags: {ids: [40, 41], size: 0.12}}\n";
}

Json matrix_json(const Rigid3& T) { return to_json(Mat4(T.matrix())); }

// 8-bit PSNR over the pixels where `mask` (if given) is non-zero.
double psnr(const cv::Mat& a, const cv::Mat& b, const cv::Mat& mask, std::size_t* counted) {
  double se = 0;
  std::size_t n = 0;
  for (int y = 0; y < a.rows; ++y)
    for (int x = 0; x < a.cols; ++x) {
      if (!mask.empty() && mask.at<std::uint8_t>(y, x) == 0) continue;
      const cv::Vec3b p = a.at<cv::Vec3b>(y, x), q = b.at<cv::Vec3b>(y, x);
      for (int c = 0; c < 3; ++c) se += (double(p[c]) - q[c]) * (double(p[c]) - q[c]);
      n += 3;
    }
  *counted = n / 3;
  return n == 0 ? 0 : 10 * std::log10(255.0 * 255.0 / (se / double(n)));
}

TEST(MirrorViews, SmallArrayBuildsA3x3LightFieldAndRendersNovelViews) {
  const ScratchDir dir("mirror_lf");
  const fs::path d = dir.path();
  std::ofstream(d / "rig.yaml") << mirror_rig();
  auto r = run_lfsim({"simulate", (d / "rig.yaml").string(), "-o", (d / "ds").string(), "-q"}, d);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const fs::path ds = d / "ds";

  // The simulator's exact projections through each facet (truth.json
  // observations, in the unflipped photo) are where the virtual cameras see
  // the tag corners, flipped.
  const Capture cap = lightfield::capture_from_dataset(ds, PoseSource::kTruth);
  ASSERT_EQ(cap.views.size(), 9u);
  const formats::Truth truth = *formats::read_truth(ds);
  const int W = truth.camera.width;
  int corners = 0;
  for (const formats::TruthObservation& o : truth.observations) {
    if (o.facet < 0) continue;
    const PosedView& v = cap.views.at(o.facet);
    ASSERT_EQ(v.facet, o.facet);
    for (const formats::TruthTag& t : truth.tags) {
      if (t.id != o.tag || !t.corners_world) continue;
      for (int k = 0; k < 4; ++k) {
        if (!o.corners_px[k]) continue;
        const std::optional<Vec2> q = v.camera.project(v.T_world_cam.inverse() * (*t.corners_world)[k]);
        ASSERT_TRUE(q);
        EXPECT_NEAR(q->x(), W - 1 - o.corners_px[k]->x(), 1e-6) << v.name << " tag " << t.id;
        EXPECT_NEAR(q->y(), o.corners_px[k]->y(), 1e-6) << v.name << " tag " << t.id;
        ++corners;
      }
    }
  }
  EXPECT_GE(corners, 16);

  // The light field: 3x3 flipped, masked views. The back wall is ~3.65 m from
  // the virtual cameras' plane; focus there.
  const std::string slab = (d / "m.slab").string();
  r = run_lfsim({"lightfield", "build", ds.string(), "--poses", "truth", "--focal-depth", "3.65", "-o", slab, "-q"}, d);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = run_lfsim({"lightfield", "info", slab, "--json"}, d);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json info = Json::parse(r.out);
  EXPECT_EQ(info["views"]["count"], 9);
  EXPECT_EQ(info["views"]["grid"]["rows"], 3);
  EXPECT_EQ(info["views"]["grid"]["columns"], 3);
  EXPECT_EQ(info["views"]["flipped"], 9);
  EXPECT_EQ(info["views"]["masked"], 9);
  EXPECT_EQ(info["build"]["input_type"], "lfsim-mirror-dataset");

  // From the calibration: the same 3x3 virtual cameras, near the exact ones
  // (the camera pose and planes estimated from the mirrored tags alone).
  r = run_lfsim({"calibrate", ds.string(), "-q"}, d);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Capture calibrated = lightfield::capture_from_dataset(ds, PoseSource::kCalibration);
  ASSERT_EQ(calibrated.views.size(), 9u);
  for (int i = 0; i < 9; ++i) {
    const PosedView &a = calibrated.views[i], &b = cap.views[i];
    EXPECT_EQ(a.name, b.name);
    EXPECT_LT((a.T_world_cam.translation() - b.T_world_cam.translation()).norm(), 0.02) << a.name;
    EXPECT_LT(Eigen::AngleAxisd(a.T_world_cam.linear().transpose() * b.T_world_cam.linear()).angle(), 0.5 * M_PI / 180)
        << a.name;
  }
  // Built past whatever the gate says (at this size the facet offsets miss
  // verify's 1 mm), recorded.
  r = run_lfsim({"lightfield", "build", ds.string(), "--force", "-o", (d / "c.slab").string(), "-q"}, d);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = run_lfsim({"lightfield", "info", (d / "c.slab").string(), "--json"}, d);
  const Json cinfo = Json::parse(r.out);
  EXPECT_EQ(cinfo["views"]["grid"]["rows"], 3);
  EXPECT_EQ(cinfo["views"]["grid"]["columns"], 3);
  EXPECT_EQ(cinfo["build"]["poses"], "calibration");
  EXPECT_EQ(cinfo["build"]["gate"]["type"], "verification");

  // At the centre facet's own pose, the light field gives back its image:
  // the flipped photo inside the facet.
  const PosedView& centre = cap.views[4];
  std::ofstream(d / "own.json") << Json{{"format", "lfsim-camera"}, {"version", 1}, {"camera", to_json(centre.camera)},
                                        {"T_world_cam", matrix_json(centre.T_world_cam)}}
                                       .dump();
  r = run_lfsim({"lightfield", "render", slab, "-o", (d / "own.png").string(), "--camera", (d / "own.json").string(),
                 "--method", "nearest", "--coverage", (d / "own_cov.png").string()},
                d);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  cv::Mat photo = cv::imread((ds / "images" / "view_000.png").string(), cv::IMREAD_COLOR), flipped;
  cv::flip(photo, flipped, 1);
  const cv::Mat own = cv::imread((d / "own.png").string(), cv::IMREAD_COLOR);
  const cv::Mat own_cov = cv::imread((d / "own_cov.png").string(), cv::IMREAD_GRAYSCALE);
  std::size_t n_own = 0;
  const double psnr_own = psnr(own, flipped, own_cov, &n_own);
  std::printf("mirror light field: facet 4 at its own pose (nearest): %.2f dB over %zu covered pixels\n", psnr_own,
              n_own);
  // The facet spans ~0.3 m at ~1 m: ~120 px square.
  EXPECT_GT(n_own, 8000u);
  EXPECT_GT(psnr_own, 50);

  // Novel views looking at the target: from facet 4's own centre (the
  // capture's noise floor) and from between facets 4 and 5, 2 cm towards the
  // scene. The virtual cameras stand outside the room, so the reference is
  // rendered through the mirror as the rig would see it: a real camera at
  // R = M_4 T_novel diag(-1, 1, 1, 1) (the novel pose's mirror image through
  // facet 4), its photo flipped, compared inside facet 4's outline where that
  // photo shows the room through facet 4. The reference rig's first view is
  // the original camera, which fixes the facets' aim.
  const Vec3 target(0, 1.45, -1.5);
  const formats::TruthFacet& f4 = truth.facets.at(4);
  ASSERT_EQ(f4.id, 4);
  const int N = 96;
  const CameraModel nc = CameraModel::pinhole(N, N, 410, 410);  // centred, no distortion: its own flip
  const char* names[2] = {"facet 4's centre", "between facets 4 and 5"};
  Rigid3 T_novel[2], R[2];
  for (int i = 0; i < 2; ++i) {
    Vec3 eye = cap.views[4].T_world_cam.translation();
    if (i == 1) {
      eye = 0.5 * (eye + cap.views[5].T_world_cam.translation());
      eye += 0.02 * (target - eye).normalized();
    }
    T_novel[i] = look(eye, target, Vec3(0, 1, 0));
    R[i] = Rigid3::Identity();
    for (int k = 0; k < 3; ++k) {
      const Vec3 a = T_novel[i].linear().col(k);
      R[i].linear().col(k) = (k == 0 ? -1.0 : 1.0) * (a - 2 * f4.plane.n.dot(a) * f4.plane.n);
    }
    R[i].translation() = mirror(f4.plane, eye);
    std::ofstream(d / ("novel" + std::to_string(i) + ".json"))
        << Json{{"format", "lfsim-camera"}, {"version", 1}, {"camera", to_json(nc)}, {"T_world_cam", matrix_json(T_novel[i])}}
               .dump();
  }
  std::string ref_rig = mirror_rig();
  ref_rig.replace(ref_rig.find("spp: 16"), 7, "spp: 32");
  ref_rig.replace(ref_rig.find(kCamera), std::string(kCamera).size(), "camera: {width: 96, height: 96, fx: 410, fy: 410}\n");
  ref_rig.replace(ref_rig.find("up: [0, 1, 0]}]"), 15,
                  "up: [0, 1, 0]}, {T_world_cam: " + matrix_json(R[0]).dump() + "}, {T_world_cam: " +
                      matrix_json(R[1]).dump() + "}]");
  std::ofstream(d / "ref.yaml") << ref_rig;
  r = run_lfsim({"simulate", (d / "ref.yaml").string(), "-o", (d / "ref").string(), "-q"}, d);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  double psnr_quad[2] = {0, 0};
  for (int i = 0; i < 2; ++i) {
    cv::Mat ref = cv::imread((d / "ref" / "images" / ("view_00" + std::to_string(i + 1) + ".png")).string(), cv::IMREAD_COLOR);
    ASSERT_FALSE(ref.empty());
    cv::flip(ref, ref, 1);
    // Facet 4's outline in the flipped reference, shrunk by 2 px.
    std::vector<Vec2> poly;
    for (const Vec3& c : f4.corners_world) {
      const Vec2 q = *nc.project(R[i].inverse() * c);
      poly.emplace_back(N - 1 - q.x(), q.y());
    }
    Vec2 mid = Vec2::Zero();
    for (const Vec2& q : poly) mid += q / 4;
    cv::Mat in_facet(N, N, CV_8U, cv::Scalar(0));
    for (int y = 0; y < N; ++y)
      for (int x = 0; x < N; ++x) {
        bool inside = true;
        for (int k = 0; k < 4; ++k) {
          const Vec2 a = poly[k], e = (poly[(k + 1) % 4] - a).normalized();
          const double side = e.x() * (y - a.y()) - e.y() * (x - a.x());
          const double mid_side = e.x() * (mid.y() - a.y()) - e.y() * (mid.x() - a.x());
          if (side * (mid_side > 0 ? 1 : -1) < 2) inside = false;
        }
        if (inside) in_facet.at<std::uint8_t>(y, x) = 255;
      }
    EXPECT_GT(cv::countNonZero(in_facet), N * N / 4) << names[i] << ": should look mostly through facet 4";
    for (const char* method : {"nearest", "quadrilinear"}) {
      const std::string stem = std::string(method) + std::to_string(i);
      const std::string out = (d / (stem + ".png")).string(), cov = (d / (stem + "_cov.png")).string();
      r = run_lfsim({"lightfield", "render", slab, "-o", out, "--camera", (d / ("novel" + std::to_string(i) + ".json")).string(),
                     "--method", method, "--coverage", cov},
                    d);
      ASSERT_EQ(r.exit_code, 0) << r.err;
      const cv::Mat img = cv::imread(out, cv::IMREAD_COLOR), covered = cv::imread(cov, cv::IMREAD_GRAYSCALE);
      cv::Mat mask;
      cv::bitwise_and(covered, in_facet, mask);
      std::size_t n = 0;
      const double p = psnr(img, ref, mask, &n);
      std::printf("mirror light field: novel view at %s (%s): %.2f dB against the 32 spp reference over %zu pixels "
                  "(covered, inside facet 4)\n",
                  names[i], method, p, n);
      EXPECT_GT(n, std::size_t(N * N / 4)) << names[i] << " " << method;
      EXPECT_GT(p, 20) << names[i] << " " << method;
      if (std::string(method) == "quadrilinear") psnr_quad[i] = p;
    }
  }
  // Between the facets the light field does no worse than at a facet's own
  // centre, where it is bound by the capture's render noise (blending
  // neighbours averages some of that noise away).
  EXPECT_GT(psnr_quad[1], psnr_quad[0] - 1);
}

}  // namespace
}  // namespace lfsim
