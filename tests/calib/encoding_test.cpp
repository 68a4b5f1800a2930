// The encoding check (encoding_check.h, docs/calibration.md "Encoding
// check"): images written with one tone curve and declared with another
// give a warning naming the right one; the right declaration gives none,
// on noisy images too; "auto" picks the right one, and its corners are
// those of the right declaration. Images from the test synthesiser
// (tests/support/synth.h: exact box or supersampled Gaussian pixel
// filters, independent of lfsim's renderer), written here with the tone
// curve under test.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>

#include <opencv2/imgcodecs.hpp>

#include "lfsim/calib/calibrate.h"
#include "lfsim/calib/internal/encoding_check.h"
#include "lfsim/core/error.h"
#include "lfsim/core/json.h"
#include "lfsim/formats/calibration.h"
#include "scratch_dir.h"
#include "synth_dataset.h"

namespace lfsim::calib {
namespace {

namespace fs = std::filesystem;
using lfsim::test::ScratchDir;

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

// The inverse of each tone curve (linear intensity -> code in [0, 1]),
// written independently of encoding_check.cpp's decoding.
double encode(ToneCurve c, double L) {
  L = std::clamp(L, 0.0, 1.0);
  switch (c) {
    case ToneCurve::kSrgb: return L <= 0.0031308 ? 12.92 * L : 1.055 * std::pow(L, 1 / 2.4) - 0.055;
    case ToneCurve::kLinear: return L;
    case ToneCurve::kGamma22: return std::pow(L, 1 / 2.2);
  }
  return L;
}

CodeImage to_codes(const GreyImage& im, ToneCurve c, int bits) {
  CodeImage out;
  out.width = im.width;
  out.height = im.height;
  out.bits = bits;
  const double code_max = std::ldexp(1.0, bits) - 1;
  out.codes.resize(im.linear.size());
  for (std::size_t i = 0; i < im.linear.size(); ++i)
    out.codes[i] = static_cast<std::uint16_t>(std::lround(code_max * encode(c, im.linear[i])));
  return out;
}

// Tags at several distances, angles and in-plane rotations (so that the
// sides' phases against the pixel grid differ).
std::vector<test::SynthTag> wall_tags(const std::string& family = "tag36h11") {
  std::vector<test::SynthTag> tags;
  for (int i = 0; i < 6; ++i) {
    test::SynthTag t;
    t.family = family;
    t.id = i;
    t.size = 0.12;
    const double x = -0.24 + 0.24 * (i % 3), y = i < 3 ? -0.12 : 0.12;
    t.T_world_tag = test::tag_pose_cam(Vec3(x, y, 1.0 + 0.1 * i), 0.3 * (i % 3 - 1), 0.2 * (i % 2), 0.25 + 0.4 * i);
    tags.push_back(t);
  }
  return tags;
}

CameraModel wall_camera() { return CameraModel::pinhole(640, 480, 600, 600); }

struct Measured {
  EncodingCheck check;
  EdgeSamples samples;
};

// The check on one synthesised image of wall_tags written with `written`
// and declared `declared`, measured at the true corners.
Measured measure(const test::SynthOptions& so, ToneCurve written, int bits, const std::string& declared,
                 const std::string& family = "tag36h11") {
  const test::SynthResult r = test::synthesize(wall_camera(), Rigid3::Identity(), wall_tags(family), so);
  const CodeImage codes = to_codes(r.image, written, bits);
  std::array<std::vector<float>, 3> linear;
  for (std::size_t c = 0; c < 3; ++c) linear[c] = linearise(codes, kToneCurves[c]);
  Measured m;
  const EncodingCheckOptions o;
  for (const test::SynthTruth& t : r.truth) {
    if (!t.inside) continue;
    TagDetection d;
    d.id = t.id;
    d.family = t.family;
    d.corners = t.corners_px;
    d.refined = true;
    measure_detection(linear, codes.width, codes.height, d, o, &m.samples);
  }
  m.check = decide_encoding(declared, m.samples, o);
  return m;
}

TEST(EncodingCheck, ProfilesAreSymmetricUnderTheirOwnCurveOnly) {
  for (const test::PixelFilter filter : {test::PixelFilter::kBox, test::PixelFilter::kGaussian}) {
    test::SynthOptions so;
    so.filter = filter;
    so.gaussian_sigma_px = 0.7;
    for (const ToneCurve written : {ToneCurve::kSrgb, ToneCurve::kLinear}) {
      const Measured m = measure(so, written, 16, "auto");
      ASSERT_EQ(m.check.curves.size(), 3u);
      std::printf("filter %d written %s: %s\n", static_cast<int>(filter), tone_curve_name(written),
                  m.check.summary.c_str());
      const std::size_t right = written == ToneCurve::kSrgb ? 0 : 1, wrong = 1 - right;
      EXPECT_LT(std::abs(m.check.curves[right].bias_px), 0.02) << m.check.summary;
      EXPECT_GT(std::abs(m.check.curves[wrong].bias_px), 0.1) << m.check.summary;
      EXPECT_EQ(m.check.likely, tone_curve_name(written)) << m.check.summary;
    }
  }
}

// The edge bias reads any family's printed pattern (tag_pattern), also
// those whose detected quad is not the outer border (tagStandard41h12's
// border is reversed, white inside black).
TEST(EncodingCheck, OtherFamilies) {
  test::SynthOptions so;
  so.filter = test::PixelFilter::kGaussian;
  so.gaussian_sigma_px = 0.7;
  for (const std::string family : {"tag25h9", "tagStandard41h12", "tagCircle21h7"})
    for (const ToneCurve written : {ToneCurve::kSrgb, ToneCurve::kLinear}) {
      const char* other = written == ToneCurve::kSrgb ? "linear" : "srgb";
      const Measured m = measure(so, written, 16, other, family);
      std::printf("%s written %s: %s\n", family.c_str(), tone_curve_name(written), m.check.summary.c_str());
      EXPECT_EQ(m.check.tags, 6) << family;
      EXPECT_EQ(m.check.likely, tone_curve_name(written)) << family << ": " << m.check.summary;
      EXPECT_TRUE(m.check.contradicted) << family << ": " << m.check.summary;
    }
}

// Images under a plain 2.2 power (neither of dataset.json's curves): the
// power's own bias is the smallest, sRGB (the nearer declarable curve) is
// the likely encoding, and "linear" is contradicted.
TEST(EncodingCheck, PowerCurveImagesAreNearestToSrgb) {
  test::SynthOptions so;
  so.filter = test::PixelFilter::kGaussian;
  so.gaussian_sigma_px = 0.7;
  const Measured m = measure(so, ToneCurve::kGamma22, 16, "linear");
  std::printf("written gamma2.2: %s\n", m.check.summary.c_str());
  ASSERT_EQ(m.check.curves.size(), 3u);
  EXPECT_LT(std::abs(m.check.curves[2].bias_px), 0.002) << m.check.summary;
  EXPECT_LT(std::abs(m.check.curves[2].bias_px), std::abs(m.check.curves[0].bias_px)) << m.check.summary;
  EXPECT_EQ(m.check.likely, "srgb");
  EXPECT_TRUE(m.check.contradicted);
}

// The right declaration on noisy images: never contradicted, over seeds
// and both pixel filters (noise of 2/255 in linear intensity, about 1.5
// codes of an 8-bit sRGB file in the mid-tones).
TEST(EncodingCheck, NoisyImagesWithTheRightDeclarationAreNotContradicted) {
  for (const test::PixelFilter filter : {test::PixelFilter::kBox, test::PixelFilter::kGaussian})
    for (std::uint64_t seed = 1; seed <= 4; ++seed) {
      test::SynthOptions so;
      so.filter = filter;
      so.gaussian_sigma_px = 0.7;
      so.noise_sigma = 2.0 / 255;
      so.seed = seed;
      for (const ToneCurve written : {ToneCurve::kSrgb, ToneCurve::kLinear}) {
        const Measured right = measure(so, written, 8, tone_curve_name(written));
        EXPECT_FALSE(right.check.contradicted) << right.check.summary;
        EXPECT_EQ(right.check.likely, tone_curve_name(written)) << right.check.summary;
        const char* other = written == ToneCurve::kSrgb ? "linear" : "srgb";
        const Measured wrong = measure(so, written, 8, other);
        EXPECT_TRUE(wrong.check.contradicted) << wrong.check.summary;
        if (seed == 1)
          std::printf("noisy, filter %d, written %s, declared %s: %s\n", static_cast<int>(filter),
                      tone_curve_name(written), other, wrong.check.summary.c_str());
      }
    }
}

// ---------------------------------------------------------------------------
// End to end: calibrate on synthesised datasets re-encoded here.

using test::quiet_options;

CameraModel room_camera() { return CameraModel::pinhole(640, 480, 410, 410); }

// A room of 9 tags in 3 views, Gaussian pixel filter, written as 16-bit
// linear PNGs (made once; each test copies it).
const fs::path& base_dataset() {
  static ScratchDir dir("encoding_base");
  static bool made = false;
  if (!made) {
    test::SynthDatasetOptions o;
    o.image.filter = test::PixelFilter::kGaussian;
    o.image.gaussian_sigma_px = 0.8;
    o.image.samples = 6;
    o.image.noise_sigma = 1.0 / 255;
    o.bits = 16;
    test::write_synth_dataset(dir.path(), room_camera(), test::room_views(3, 1.2), test::room_tags(9, 0.3), o);
    made = true;
  }
  return dir.path();
}

// A copy of the base dataset with its images written under `written` at
// `bits` bits and dataset.json declaring `declared`.
void write_encoded(const fs::path& dir, ToneCurve written, int bits, const std::string& declared) {
  fs::remove_all(dir);
  fs::copy(base_dataset(), dir, fs::copy_options::recursive);
  Json j = read_json_file(dir / "dataset.json");
  for (const Json& v : j.at("views")) {
    const fs::path file = dir / v.at("image").get<std::string>();
    const cv::Mat in = cv::imread(file.string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(in.depth(), CV_16U);
    cv::Mat out(in.rows, in.cols, bits == 8 ? CV_8UC1 : CV_16UC1);
    const double code_max = std::ldexp(1.0, bits) - 1;
    for (int y = 0; y < in.rows; ++y)
      for (int x = 0; x < in.cols; ++x) {
        const double code = std::lround(code_max * encode(written, in.at<std::uint16_t>(y, x) / 65535.0));
        if (bits == 8)
          out.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(code);
        else
          out.at<std::uint16_t>(y, x) = static_cast<std::uint16_t>(code);
      }
    ASSERT_TRUE(cv::imwrite(file.string(), out));
  }
  j["images"]["encoding"] = declared;
  j["images"]["bits"] = bits;
  write_json_file_atomic(dir / "dataset.json", j);
}

// RMS distance (px) of the calibrated detections' corners from the truth.
double corner_rms_px(const fs::path& dir) {
  const formats::Calibration cal = formats::read_calibration(dir / "calibration.json");
  const std::optional<formats::Truth> truth = formats::read_truth(dir);
  double ss = 0;
  int n = 0;
  for (const formats::Detection& d : cal.detections) {
    if (!d.refined) continue;
    for (const formats::TruthObservation& o : truth->observations)
      if (o.view == d.view && o.tag == d.tag && o.facet < 0)
        for (int k = 0; k < 4; ++k)
          if (o.corners_px[k]) {
            ss += (d.corners_px[k] - *o.corners_px[k]).squaredNorm();
            ++n;
          }
  }
  EXPECT_GT(n, 40);
  return std::sqrt(ss / std::max(n, 1));
}

struct Case {
  ToneCurve written;
  int bits;
  const char* right;
  const char* wrong;
};

TEST(EncodingCalibrate, WrongDeclarationWarnsAndAutoMatchesTheRightOne) {
  for (const Case c : {Case{ToneCurve::kSrgb, 8, "srgb", "linear"}, Case{ToneCurve::kLinear, 16, "linear", "srgb"}}) {
    SCOPED_TRACE(std::string("written ") + c.right);
    ScratchDir scratch("encoding");
    double rms[3];
    const std::string declared[3] = {c.wrong, c.right, "auto"};
    std::vector<std::array<Vec2, 4>> corners[3];
    for (int i = 0; i < 3; ++i) {
      const fs::path dir = scratch.path() / declared[i];
      write_encoded(dir, c.written, c.bits, declared[i]);
      const CalibrationReport r = calibrate(dir, quiet_options());
      ASSERT_TRUE(r.failure.empty()) << r.failure;
      const formats::Calibration cal = formats::read_calibration(dir / "calibration.json");
      ASSERT_TRUE(cal.images.has_value());
      EXPECT_EQ(cal.images->declared, declared[i]);
      EXPECT_EQ(cal.images->used, i == 0 ? c.wrong : c.right);
      EXPECT_EQ(cal.images->likely, c.right) << cal.images->note;
      bool warned = false;
      for (const std::string& w : r.warnings)
        warned = warned || (contains(w, "images.encoding") && contains(w, std::string("likely \"") + c.right + "\""));
      EXPECT_EQ(warned, i == 0) << r.summary();
      EXPECT_EQ(cal.images->contradicted, i == 0);
      EXPECT_EQ(cal.warnings.size(), r.warnings.size());
      if (i == 2) {
        EXPECT_TRUE(contains(r.encoding_note, std::string("chose ") + c.right)) << r.encoding_note;
      }
      rms[i] = corner_rms_px(dir);
      for (const formats::Detection& d : cal.detections) corners[i].push_back(d.corners_px);
      std::printf("written %s, declared %s: corner RMS against truth %.4f px, reprojection RMS %.4f px; %s\n",
                  c.right, declared[i].c_str(), rms[i], r.rms_px, cal.images->note.c_str());
    }
    // The wrong declaration biases the corners; auto gives exactly the
    // right declaration's corners.
    EXPECT_GT(rms[0], 3 * rms[1]);
    ASSERT_EQ(corners[2].size(), corners[1].size());
    for (std::size_t i = 0; i < corners[1].size(); ++i)
      for (int k = 0; k < 4; ++k) EXPECT_EQ(corners[2][i][k], corners[1][i][k]);
    EXPECT_DOUBLE_EQ(rms[2], rms[1]);
  }
}

// --encoding (CalibrateOptions::encoding) overrides dataset.json: auto
// corrects a wrong declaration, a wrong override is the warning, naming the
// option; an unknown value is refused.
TEST(EncodingCalibrate, OptionOverridesTheDataset) {
  ScratchDir scratch("encoding_option");
  const fs::path dir = scratch.path() / "ds";
  write_encoded(dir, ToneCurve::kLinear, 16, "srgb");
  CalibrateOptions o = quiet_options();
  o.encoding = "auto";
  CalibrationReport r = calibrate(dir, o);
  ASSERT_TRUE(r.failure.empty()) << r.failure;
  EXPECT_TRUE(r.warnings.empty()) << r.summary();
  EXPECT_TRUE(contains(r.encoding_note, "--encoding \"auto\": chose linear")) << r.encoding_note;
  EXPECT_EQ(formats::read_calibration(dir / "calibration.json").images->used, "linear");

  o.encoding = "srgb";
  r = calibrate(dir, o);
  ASSERT_EQ(r.warnings.size(), 1u) << r.summary();
  EXPECT_TRUE(contains(r.warnings[0], "--encoding = \"srgb\" is contradicted")) << r.warnings[0];
  EXPECT_TRUE(contains(r.warnings[0], "likely \"linear\"")) << r.warnings[0];

  o.encoding = "gamma";
  try {
    calibrate(dir, o);
    ADD_FAILURE() << "--encoding gamma accepted";
  } catch (const InputError& e) {
    EXPECT_TRUE(contains(e.what(), "--encoding")) << e.what();
  }
}

// dataset.json accepts "auto" and refuses other names, naming the key.
TEST(EncodingCalibrate, DatasetAcceptsAutoOnly) {
  ScratchDir scratch("encoding_json");
  const fs::path dir = scratch.path() / "ds";
  write_encoded(dir, ToneCurve::kSrgb, 8, "auto");
  EXPECT_EQ(load_dataset(dir).images.encoding, "auto");
  Json j = read_json_file(dir / "dataset.json");
  j["images"]["encoding"] = "gamma2.2";
  write_json_file_atomic(dir / "dataset.json", j);
  try {
    load_dataset(dir);
    ADD_FAILURE() << "images.encoding gamma2.2 accepted";
  } catch (const InputError& e) {
    EXPECT_TRUE(contains(e.what(), "images.encoding") && contains(e.what(), "auto")) << e.what();
  }
}

}  // namespace
}  // namespace lfsim::calib
