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
std::vector<test::SynthTag> wall_tags() {
  std::vector<test::SynthTag> tags;
  for (int i = 0; i < 6; ++i) {
    test::SynthTag t;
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
Measured measure(const test::SynthOptions& so, ToneCurve written, int bits, const std::string& declared) {
  const test::SynthResult r = test::synthesize(wall_camera(), Rigid3::Identity(), wall_tags(), so);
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

}  // namespace
}  // namespace lfsim::calib
