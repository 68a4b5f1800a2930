// Honest uncertainty where the residuals cannot show the corner error:
// single-view captures with an estimated layout (each tag's pose is then
// free, so a corner bias of the gauge tag moves the camera and leaves no
// residual). The stated covariance must cover the error against truth (pose
// Mahalanobis d2 of the order of its 6 degrees of freedom), or the view must
// not be `ok`. Corner errors: additive image noise, a pixel filter other than
// an area-exact box (supersampled Gaussian, bilinear texture lookups), and
// every tag printed 1 % too large. Datasets from the test synthesiser
// (tests/support); the d2 is computed here from truth.json's poses in the
// gauge tag's frame, independently of verify.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "lfsim/core/apriltag.h"

#include "lfsim/calib/calibrate.h"
#include "lfsim/core/json.h"
#include "lfsim/formats/calibration.h"
#include "lfsim/formats/truth.h"
#include "scratch_dir.h"
#include "synth_dataset.h"

namespace lfsim::calib {
namespace {

namespace fs = std::filesystem;
using lfsim::test::ScratchDir;
using test::PixelFilter;

using test::quiet_options;

CameraModel camera() { return CameraModel::pinhole(640, 480, 410, 410); }

// One camera in front of the back wall of the synthetic room, 9 tags of
// 0.3 m (about 45 px), the layout unknown.
void write_single_view(const fs::path& dir, const test::SynthOptions& image, double printed_scale = 1.0,
                       const char* declared_encoding = nullptr, double tag_size = 0.3) {
  test::SynthDatasetOptions o;
  o.image = image;
  o.write_marker_map = false;
  std::vector<test::SynthTag> tags = test::room_tags(9, tag_size);
  for (test::SynthTag& t : tags) t.size *= printed_scale;
  test::write_synth_dataset(dir, camera(), test::room_views(1, 1.2), tags, o);
  Json j = read_json_file(dir / "dataset.json");
  // The map states the nominal sizes: every tag is printed too large.
  for (Json& t : j["markers"]["tags"]) t["size"] = t["size"].get<double>() / printed_scale;
  if (declared_encoding) j["images"]["encoding"] = declared_encoding;
  write_json_file_atomic(dir / "dataset.json", j);
}

struct ViewCheck {
  Status status = Status::kInsufficient;
  double d2 = NAN;
  std::string note;
};

// The view's pose error in the gauge tag's frame (truth mapped into it)
// against its stated covariance (docs/calibration.md: delta = (omega, v) in
// the world frame, R_true = Exp(omega) R_est, c_true = c_est + v).
ViewCheck check_view(const fs::path& dir) {
  const formats::Calibration cal = formats::read_calibration(dir / "calibration.json");
  const formats::Truth truth = *formats::read_truth(dir);
  ViewCheck out;
  if (cal.views.empty()) return out;
  const formats::ViewEstimate& v = cal.views.front();
  out.status = v.status;
  out.note = v.note;
  if (!v.T_world_cam || !v.covariance) return out;
  Rigid3 T_world_gauge = Rigid3::Identity();
  if (cal.gauge.type == "tag")
    for (const formats::TruthTag& t : truth.tags)
      if (t.id == cal.gauge.tag) T_world_gauge = t.T_world_tag;
  const Rigid3 tru = T_world_gauge.inverse() * truth.views.front().T_world_cam;
  const Rigid3& est = *v.T_world_cam;
  Eigen::Matrix<double, 6, 1> e;
  e << so3_log(tru.linear() * est.linear().transpose()), tru.translation() - est.translation();
  const Mat6 C = *v.covariance;
  out.d2 = e.dot(C.ldlt().solve(e));
  std::printf("  error %.3g deg %.3g mm, stated sigma (worst direction) %.3g deg %.3g mm\n",
              e.head<3>().norm() * 180 / M_PI, e.tail<3>().norm() * 1e3, v.sigma_rotation_deg.value_or(NAN),
              v.sigma_position_mm.value_or(NAN));
  return out;
}

ViewCheck run(const std::string& name, const test::SynthOptions& image, double printed_scale = 1.0,
              const char* declared_encoding = nullptr, double tag_size = 0.3) {
  const ScratchDir scratch(name);
  write_single_view(scratch.path(), image, printed_scale, declared_encoding, tag_size);
  calibrate(scratch.path(), quiet_options());
  const ViewCheck c = check_view(scratch.path());
  std::printf("%s: status %s, d2 %.4g, note: %s\n", name.c_str(), std::string(status_name(c.status)).c_str(), c.d2,
              c.note.c_str());
  return c;
}

// d2 against chi2(6): below 30 happens with probability 4e-5; the errors
// before the prior were 10^2-10^4 times the dof.
constexpr double kMaxD2 = 30;

// These captures have a clear IPPE choice: the view must be ok and honest.
void expect_honest(const ViewCheck& c) {
  EXPECT_EQ(c.status, Status::kOk) << c.note;
  EXPECT_TRUE(std::isfinite(c.d2));
  EXPECT_LT(c.d2, kMaxD2) << c.note;
}

TEST(HonestSigma, SingleViewNoise) {
  test::SynthOptions o;
  o.filter = PixelFilter::kBox;
  o.noise_sigma = 0.02;
  expect_honest(run("honest_noise", o));
}

TEST(HonestSigma, SingleViewGaussianFilter) {
  test::SynthOptions o;
  o.filter = PixelFilter::kGaussian;
  o.gaussian_sigma_px = 0.8;
  o.noise_sigma = 0.004;
  expect_honest(run("honest_gauss", o));
}

TEST(HonestSigma, SingleViewBilinearTexture) {
  test::SynthOptions o;
  o.filter = PixelFilter::kBilinear;
  o.texels_per_cell = 2;
  expect_honest(run("honest_bilinear", o));
}

TEST(HonestSigma, SingleViewTagsPrintedOnePercentLarge) {
  test::SynthOptions o;
  o.filter = PixelFilter::kBox;
  o.noise_sigma = 0.004;
  expect_honest(run("honest_scale", o, 1.01));
}

// A blurred edge read through the wrong tone curve (sRGB images declared
// linear) moves every edge of a tag alike: the tags look smaller or larger.
TEST(HonestSigma, SingleViewBlurThroughWrongToneCurve) {
  test::SynthOptions o;
  o.filter = PixelFilter::kGaussian;
  o.gaussian_sigma_px = 1.0;
  o.noise_sigma = 0.004;
  expect_honest(run("honest_tone", o, 1.0, "linear"));
}

// Small tags (about 17 px) with noise: the IPPE solutions of a tag differ in
// RMS by 0.13 against 0.15 px, and the layout search picks one by residual
// alone; here it picks the wrong branch (the camera off by 46 deg). The view
// rests on that choice and is ill_conditioned with a note, not ok.
TEST(HonestSigma, LayoutOnAnUnclearIppeChoiceIsIllConditioned) {
  test::SynthOptions o;
  o.filter = PixelFilter::kBox;
  o.noise_sigma = 0.04;
  o.seed = 3;
  const ViewCheck c = run("honest_ippe", o, 1.0, nullptr, 0.12);
  EXPECT_EQ(c.status, Status::kIllConditioned);
  EXPECT_NE(c.note.find("IPPE choice made by residual alone"), std::string::npos) << c.note;
}

// Large tags: the IPPE choice is clear (0.84 px against 0.05 px, over 3
// prior sigmas of 0.12 px), so nothing is flagged for it.
TEST(HonestSigma, ClearIppeChoiceStaysOk) {
  test::SynthOptions o;
  o.filter = PixelFilter::kBox;
  o.noise_sigma = 0.02;
  const ViewCheck c = run("honest_clear", o);
  EXPECT_EQ(c.status, Status::kOk) << c.note;
  EXPECT_EQ(c.note.find("IPPE choice"), std::string::npos) << c.note;
}

// The gauge tag's single-tag uncertainty reaches the camera: in one view
// every other tag's pose is free, so the camera's covariance in the gauge
// frame is that of a single-tag pose from the gauge's four corners,
// sigma^2 (J^T J)^-1 with J the corners' projections differentiated here
// numerically, plus the gauge's print-scale term on the position (corners
// independent, so that sigma is the class's).
TEST(HonestSigma, GaugeSingleTagCovarianceReachesTheCamera) {
  const ScratchDir scratch("honest_gauge");
  test::SynthOptions image;
  image.filter = PixelFilter::kBox;
  image.noise_sigma = 0.02;
  write_single_view(scratch.path(), image);
  CalibrateOptions opt = quiet_options();
  opt.correlated_corners = false;
  calibrate(scratch.path(), opt);
  const formats::Calibration cal = formats::read_calibration(scratch.path() / "calibration.json");
  ASSERT_EQ(cal.gauge.type, "tag");
  const formats::ViewEstimate& v = cal.views.front();
  ASSERT_TRUE(v.T_world_cam && v.covariance);
  const formats::Detection* gauge = nullptr;
  for (const formats::Detection& d : cal.detections)
    if (d.tag == cal.gauge.tag && d.used) gauge = &d;
  ASSERT_TRUE(gauge);
  double size = 0;
  for (const formats::TagEstimate& t : cal.tags)
    if (t.id == cal.gauge.tag) size = t.size;
  // The class sigma of the gauge detection (noise_model.h classes).
  double side = 1e300;
  for (int k = 0; k < 4; ++k) side = std::min(side, (gauge->corners_px[k] - gauge->corners_px[(k + 1) % 4]).norm());
  double sigma = NAN;
  for (const formats::NoiseClass& n : cal.solver.noise_model)
    if (n.corners == (gauge->refined ? "refined" : "library") && side >= n.shortest_side_px_from &&
        (!n.shortest_side_px_to || side < *n.shortest_side_px_to))
      sigma = n.sigma_px.value_or(NAN);
  ASSERT_TRUE(std::isfinite(sigma));
  const Rigid3 T = *v.T_world_cam;
  const std::array<Vec3, 4> X = tag_corners(size);
  const auto predict = [&](const Eigen::Matrix<double, 6, 1>& delta) {
    Rigid3 P = T;
    P.linear() = so3_exp(delta.head<3>()) * T.linear();
    P.translation() = T.translation() + delta.tail<3>();
    Eigen::Matrix<double, 8, 1> q;
    for (int k = 0; k < 4; ++k) q.segment<2>(2 * k) = cal.camera.model.project_unchecked(P.inverse() * X[k]);
    return q;
  };
  Eigen::Matrix<double, 8, 6> J;
  for (int i = 0; i < 6; ++i) {
    Eigen::Matrix<double, 6, 1> h = Eigen::Matrix<double, 6, 1>::Zero();
    h(i) = 1e-6;
    J.col(i) = (predict(h) - predict(-h)) / 2e-6;
  }
  Mat6 expected = sigma * sigma * (J.transpose() * J).inverse();
  const Vec3 c = T.translation();
  expected.bottomRightCorner<3, 3>() += 0.005 * 0.005 * c * c.transpose();
  const Mat6 stated = *v.covariance;
  for (int i = 0; i < 6; ++i)
    EXPECT_NEAR(std::sqrt(stated(i, i)), std::sqrt(expected(i, i)), 0.05 * std::sqrt(expected(i, i))) << i;
}

}  // namespace
}  // namespace lfsim::calib
