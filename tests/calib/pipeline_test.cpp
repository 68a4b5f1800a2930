// calibrate + verify end to end on datasets written by the test synthesiser
// (tests/calib/synth.h), whose images lfsim's renderer did not make: a
// supersampled Gaussian pixel filter, bilinear texture filtering and additive
// noise. Truth is the synthesiser's own geometry. The baseline is a plain
// OpenCV ArUco + solvePnP pipeline on the same images.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <opencv2/aruco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>

#include "lfsim/calib/calibrate.h"
#include "lfsim/calib/verify.h"
#include "lfsim/core/apriltag.h"
#include "lfsim/core/error.h"
#include "synth_dataset.h"

namespace lfsim::calib {
namespace {

namespace fs = std::filesystem;
using test::PixelFilter;

fs::path scratch(const std::string& name) {
  const fs::path p = fs::path(testing::TempDir()) / ("lfsim_pipeline_" + name);
  fs::remove_all(p);
  return p;
}

CameraModel room_camera() {
  CameraModel c = CameraModel::pinhole(1280, 960, 820, 820);
  c.dist = {-0.08, 0.02, 0, 0, 0};
  return c;
}

CalibrateOptions quiet_options() {
  CalibrateOptions o;
  o.quiet = true;
  o.overlays = false;
  o.detector.threads = 2;
  o.bundle.threads = 2;
  return o;
}

VerifyResult verify_quiet(const fs::path& ds, Thresholds th = {}) {
  VerifyOptions vo;
  vo.quiet = true;
  vo.thresholds = th;
  return verify(ds, vo);
}

double jd(const Json& j) { return j.is_number() ? j.get<double>() : NAN; }

void print_result(const std::string& what, const VerifyResult& r) {
  const Json& p = r.verification["poses"];
  const Json& d = r.verification["detection"];
  std::printf("[pipeline %s] rotation median %.5f deg (max %.5f), translation median %.4f mm (max %.4f), "
              "corners refined %.4f px / library %.4f px, recall %d/%d, false %d\n",
              what.c_str(), jd(p["rotation_deg"]["median"]), jd(p["rotation_deg"]["max"]),
              jd(p["translation_mm"]["median"]), jd(p["translation_mm"]["max"]),
              jd(d["corner_error_px"]["refined_median"]), jd(d["corner_error_px"]["library_median"]),
              d["recalled"].get<int>(), d["eligible"].get<int>(), d["false_detections"].get<int>());
}

// Plain baseline: ArUco's AprilTag dictionary, its own corner refinement,
// one solvePnP over all tags of a view. ArUco numbers corners from the
// marker's top-left; the cyclic shift to lfsim's order is picked once as the
// one with the lowest multi-tag reprojection error (a square's cyclic shift
// alone cannot be told from one tag).
std::vector<double> baseline_translation_errors_mm(const fs::path& folder, const CameraModel& cam,
                                                   const std::vector<test::SynthView>& views,
                                                   const std::vector<test::SynthTag>& tags) {
  cv::Ptr<cv::aruco::Dictionary> dict = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_APRILTAG_36h11);
  cv::Ptr<cv::aruco::DetectorParameters> params = cv::aruco::DetectorParameters::create();
  params->cornerRefinementMethod = cv::aruco::CORNER_REFINE_SUBPIX;
  const cv::Mat K = (cv::Mat_<double>(3, 3) << cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1);
  const cv::Mat dist = (cv::Mat_<double>(1, 5) << cam.dist[0], cam.dist[1], cam.dist[2], cam.dist[3], cam.dist[4]);
  std::vector<double> errors;
  int shift = -1;
  for (const test::SynthView& v : views) {
    const cv::Mat img = cv::imread((folder / "images" / (v.name + ".png")).string(), cv::IMREAD_GRAYSCALE);
    std::vector<std::vector<cv::Point2f>> corners;
    std::vector<int> ids;
    cv::aruco::detectMarkers(img, dict, corners, ids, params);
    auto solve = [&](int s, Rigid3* T_world_cam) {
      std::vector<cv::Point3d> obj;
      std::vector<cv::Point2d> px;
      for (std::size_t i = 0; i < ids.size(); ++i)
        for (const test::SynthTag& t : tags)
          if (t.id == ids[i]) {
            const auto tc = tag_corners(t.size);
            for (int k = 0; k < 4; ++k) {
              const Vec3 X = t.T_world_tag * tc[k];
              obj.emplace_back(X.x(), X.y(), X.z());
              px.emplace_back(corners[i][(k + s) % 4]);
            }
          }
      if (obj.size() < 8) return 1e9;
      cv::Mat rvec, tvec;
      cv::solvePnP(obj, px, K, dist, rvec, tvec, false, cv::SOLVEPNP_SQPNP);
      cv::solvePnP(obj, px, K, dist, rvec, tvec, true, cv::SOLVEPNP_ITERATIVE);
      std::vector<cv::Point2d> proj;
      cv::projectPoints(obj, rvec, tvec, K, dist, proj);
      double e = 0;
      for (std::size_t i = 0; i < px.size(); ++i) e += std::hypot(proj[i].x - px[i].x, proj[i].y - px[i].y);
      cv::Mat R;
      cv::Rodrigues(rvec, R);
      Mat3 Rc;
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 3; ++c) Rc(r, c) = R.at<double>(r, c);
      const Vec3 t(tvec.at<double>(0), tvec.at<double>(1), tvec.at<double>(2));
      T_world_cam->linear() = Rc.transpose();
      T_world_cam->translation() = -Rc.transpose() * t;
      return e / px.size();
    };
    Rigid3 T = Rigid3::Identity();
    if (shift < 0) {
      double best = 1e18;
      for (int s = 0; s < 4; ++s) {
        const double e = solve(s, &T);
        if (e < best) best = e, shift = s;
      }
    }
    if (solve(shift, &T) < 1e8) errors.push_back((T.translation() - v.T_world_cam.translation()).norm() * 1e3);
  }
  return errors;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? NAN : v[v.size() / 2];
}

// ---------------------------------------------------------------------------

TEST(Pipeline, KnownMarkerMapOtherRendererBeatsArucoBaseline) {
  const fs::path dir = scratch("room");
  const CameraModel cam = room_camera();
  const auto tags = test::room_tags(12, 0.16);
  const auto views = test::room_views(6, 1.2);
  test::SynthDatasetOptions o;
  o.image.filter = PixelFilter::kGaussian;
  o.image.gaussian_sigma_px = 0.6;
  o.image.samples = 6;
  o.image.noise_sigma = 0.01;
  test::write_synth_dataset(dir, cam, views, tags, o);

  const CalibrationReport rep = calibrate(dir, quiet_options());
  EXPECT_EQ(rep.views_ok, 6);
  const VerifyResult r = verify_quiet(dir);
  print_result("gaussian filter, noise 1 %", r);
  EXPECT_TRUE(r.passed) << r.table;
  const double ours = jd(r.verification["poses"]["translation_mm"]["median"]);
  const double base = median(baseline_translation_errors_mm(dir, cam, views, tags));
  std::printf("[pipeline baseline] ArUco + solvePnP median translation error %.4f mm, lfsim %.4f mm: %.1fx\n", base,
              ours, base / ours);
  EXPECT_LT(ours * 3, base) << "must beat the plain ArUco + solvePnP baseline by 3x";
  EXPECT_EQ(r.verification["detection"]["false_detections"].get<int>(), 0);
}

TEST(Pipeline, BilinearTextureNoIntrinsicsInTheDataset) {
  const fs::path dir = scratch("intrinsics");
  const CameraModel cam = room_camera();
  const auto tags = test::room_tags(15, 0.16);
  const auto views = test::room_views(10, 1.8);
  test::SynthDatasetOptions o;
  o.image.filter = PixelFilter::kBilinear;
  o.image.samples = 4;
  o.image.noise_sigma = 0.004;
  o.write_camera = false;
  test::write_synth_dataset(dir, cam, views, tags, o);
  calibrate(dir, quiet_options());
  const VerifyResult r = verify_quiet(dir);
  print_result("bilinear texture, intrinsics estimated", r);
  const double fe = jd(r.verification["intrinsics"]["focal_error_percent"]);
  std::printf("[pipeline intrinsics] focal error %.5f %%\n", fe);
  EXPECT_LT(fe, 0.1);
  EXPECT_TRUE(r.passed) << r.table;
}

TEST(Pipeline, UnknownMarkerLayoutIsEstimatedUpToTheStatedGauge) {
  const fs::path dir = scratch("layout");
  const CameraModel cam = room_camera();
  const auto tags = test::room_tags(9, 0.16);
  const auto views = test::room_views(8, 1.6);
  test::SynthDatasetOptions o;
  o.image.filter = PixelFilter::kBox;
  o.image.noise_sigma = 0.004;
  o.write_marker_map = false;
  test::write_synth_dataset(dir, cam, views, tags, o);
  calibrate(dir, quiet_options());
  const Json cal = read_json_file(dir / "calibration.json");
  ASSERT_EQ(cal["gauge"]["type"], "tag");
  const VerifyResult r = verify_quiet(dir);
  print_result("unknown layout", r);
  EXPECT_TRUE(r.passed) << r.table;
}

TEST(Pipeline, StrongBarrelDistortionWithAndWithoutFullPreimage) {
  for (const double fx : {1400.0, 1000.0}) {
    const fs::path dir = scratch("barrel" + std::to_string(static_cast<int>(fx)));
    CameraModel cam = CameraModel::pinhole(1280, 960, fx, fx);
    cam.dist = {-0.3, 0, 0, 0, 0};
    const auto tags = test::room_tags(12, 0.16);
    const auto views = test::room_views(5, 1.2);
    test::SynthDatasetOptions o;
    o.image.filter = PixelFilter::kBox;
    o.image.noise_sigma = 0.004;
    test::write_synth_dataset(dir, cam, views, tags, o);
    calibrate(dir, quiet_options());
    const VerifyResult r = verify_quiet(dir);
    print_result("k1 = -0.3, fx = " + std::to_string(static_cast<int>(fx)), r);
    EXPECT_TRUE(r.passed) << r.table;
  }
}

TEST(Pipeline, HeavyNoiseGivesHonestStatusesNeverNaN) {
  const fs::path dir = scratch("heavy");
  const CameraModel cam = room_camera();
  const auto tags = test::room_tags(12, 0.16);
  const auto views = test::room_views(5, 1.2);
  test::SynthDatasetOptions o;
  o.image.filter = PixelFilter::kGaussian;
  o.image.samples = 4;
  o.image.noise_sigma = 0.08;
  test::write_synth_dataset(dir, cam, views, tags, o);
  calibrate(dir, quiet_options());
  const std::string text = [&] {
    std::ifstream in(dir / "calibration.json");
    return std::string(std::istreambuf_iterator<char>(in), {});
  }();
  EXPECT_EQ(text.find("nan"), std::string::npos);
  EXPECT_EQ(text.find("NaN"), std::string::npos);
  Thresholds loose;
  loose.recall_min = 0;
  const VerifyResult r = verify_quiet(dir, loose);
  print_result("noise 8 %", r);
  // Whatever was found must be right: a pose that is stated ok is within its error bound.
  for (const Json& v : r.verification["poses"]["per_view"])
    if (v["status"] == "ok") {
      EXPECT_LT(jd(v["translation_error_mm"]), 20.0) << v.dump();
    }
}

TEST(Pipeline, ThreadCountDoesNotChangeTheCalibration) {
  const fs::path dir = scratch("threads");
  const CameraModel cam = room_camera();
  const auto tags = test::room_tags(9, 0.16);
  const auto views = test::room_views(4, 1.0);
  test::SynthDatasetOptions o;
  o.image.noise_sigma = 0.004;
  test::write_synth_dataset(dir, cam, views, tags, o);
  CalibrateOptions a = quiet_options(), b = quiet_options();
  a.detector.threads = 1, a.bundle.threads = 1;
  a.output = dir / "cal1.json";
  b.output = dir / "cal2.json";
  calibrate(dir, a);
  calibrate(dir, b);
  Json j1 = read_json_file(a.output), j2 = read_json_file(b.output);
  j1.erase("times_s");
  j2.erase("times_s");
  EXPECT_EQ(j1.dump(), j2.dump());
}

TEST(Pipeline, WithoutTruthCalibratesButDoesNotVerify) {
  const fs::path dir = scratch("notruth");
  const CameraModel cam = room_camera();
  test::SynthDatasetOptions o;
  o.write_truth = false;
  test::write_synth_dataset(dir, cam, test::room_views(3, 1.0), test::room_tags(9, 0.16), o);
  EXPECT_NO_THROW(calibrate(dir, quiet_options()));
  EXPECT_TRUE(fs::exists(dir / "calibration.json"));
  try {
    verify_quiet(dir);
    FAIL() << "verify without truth.json must refuse";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("truth.json"), std::string::npos) << e.what();
  }
}

TEST(Pipeline, MalformedDatasetNamesFileAndKey) {
  const fs::path dir = scratch("bad");
  test::write_synth_dataset(dir, room_camera(), test::room_views(1, 0), test::room_tags(3, 0.16), {});
  Json ds = read_json_file(dir / "dataset.json");
  ds["markers"]["tags"][1].erase("size");
  write_json_file_atomic(dir / "dataset.json", ds);
  try {
    calibrate(dir, quiet_options());
    FAIL() << "a tag without size must be refused";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_NE(m.find("dataset.json"), std::string::npos) << m;
    EXPECT_NE(m.find("markers.tags[1].size"), std::string::npos) << m;
  }
  EXPECT_FALSE(fs::exists(dir / "calibration.json"));
}

}  // namespace
}  // namespace lfsim::calib
