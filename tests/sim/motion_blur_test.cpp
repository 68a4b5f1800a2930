// Motion blur against an independent model: a camera translating parallel to
// a fronto-parallel wall at depth Z during the exposure sees the static image
// convolved with a horizontal box of width s = fx * (distance moved) / Z
// pixels (pinhole, no distortion). The blurred render must match the static
// render convolved with that box, and fit it better than boxes of other widths.
#include <cmath>
#include <filesystem>
#include <fstream>
#include <gtest/gtest.h>

#include "lfsim/render/image_io.h"
#include "lfsim/sim/rig.h"
#include "lfsim/sim/simulate.h"
#include "scratch_dir.h"

namespace fs = std::filesystem;
using namespace lfsim;

namespace {

constexpr double kFx = 110, kZ = 2.5;       // camera at z = 1.0, the back wall at z = -1.5
constexpr double kStep = 0.2;               // metres between views = distance moved in one exposure
constexpr int kW = 160, kH = 120;

fs::path write_rig(const fs::path& dir, bool blur) {
  fs::create_directories(dir);
  const fs::path f = dir / (blur ? "blur.yaml" : "static.yaml");
  std::ofstream(f) << "scene: tagroom\n"
                      "render: {spp: 1024, integrator: direct, seed: 9}\n"
                      "camera: {width: "
                   << kW << ", height: " << kH << ", fx: " << kFx << ", fy: " << kFx
                   << ", exposure_s: 0.1}\n"
                      "timing: {frame_interval_s: 0.1}\n"
                      "images: {encoding: linear, bits: 16}\n"
                   << (blur ? "motion_blur: {steps: 32}\n" : "")
                   << "path: {type: line, start: [-0.2, 1.45, 1.0], end: [0.2, 1.45, 1.0], views: 3, "
                      "direction: [0, 0, -1]}\n";
  return f;
}

// Luminance-free: channel 1 (G) of the middle view.
std::vector<double> green(const fs::path& png) {
  const render::ImageBuffer im = render::read_image(png, true);
  std::vector<double> g(static_cast<std::size_t>(im.width) * im.height);
  for (int y = 0; y < im.height; ++y)
    for (int x = 0; x < im.width; ++x) g[static_cast<std::size_t>(y) * im.width + x] = im.at(1, x, y);
  return g;
}

// Horizontal box of width s (pixels), exact for a fractional width: the mean
// of the linearly interpolated row over [x - s/2, x + s/2].
double box(const std::vector<double>& img, int x, int y, double s) {
  auto at = [&](double u) {
    const int i = static_cast<int>(std::floor(u));
    const double f = u - i;
    const auto px = [&](int k) { return img[static_cast<std::size_t>(y) * kW + std::clamp(k, 0, kW - 1)]; };
    return (1 - f) * px(i) + f * px(i + 1);
  };
  const int n = 256;
  double sum = 0;
  for (int k = 0; k < n; ++k) sum += at(x - 0.5 * s + (k + 0.5) / n * s);
  return sum / n;
}

double rms_against_box(const std::vector<double>& blurred, const std::vector<double>& sharp, double s) {
  double e = 0;
  int n = 0;
  for (int y = 10; y < kH - 10; ++y)
    for (int x = 16; x < kW - 16; ++x) {
      const double d = blurred[static_cast<std::size_t>(y) * kW + x] - box(sharp, x, y, s);
      e += d * d;
      ++n;
    }
  return std::sqrt(e / n);
}

}  // namespace

TEST(MotionBlur, MatchesTheStaticImageConvolvedWithTheMotionBox) {
  const test::ScratchDir scratch("motion_blur");
  const fs::path& dir = scratch.path();
  // Only the middle view is compared: shard 2/3 renders view 1 alone, bit for
  // bit what the whole run renders for it (ResumeShard.ShardAndMerge), at a
  // third of the cost.
  sim::SimulateOptions o;
  o.quiet = true;
  o.shard = 2;
  o.shard_count = 3;
  o.output = dir / "static";
  sim::simulate(sim::load_rig(write_rig(dir, false).string()), o);
  o.output = dir / "blur";
  sim::simulate(sim::load_rig(write_rig(dir, true).string()), o);
  const auto sharp = green(dir / "static" / "images" / "view_001.png");
  const auto blurred = green(dir / "blur" / "images" / "view_001.png");

  const double s = kFx * kStep / kZ;  // 8.8 px
  const double e_true = rms_against_box(blurred, sharp, s);
  const double e_none = rms_against_box(blurred, sharp, 1e-9);
  const double e_half = rms_against_box(blurred, sharp, 0.5 * s);
  const double e_double = rms_against_box(blurred, sharp, 2 * s);
  std::printf("[motion blur] box %.1f px: rms %.5f; no blur %.5f; half width %.5f; double width %.5f\n", s, e_true,
              e_none, e_half, e_double);
  EXPECT_LT(e_true, 0.25 * e_none);
  EXPECT_LT(e_true, 0.6 * e_half);
  EXPECT_LT(e_true, 0.6 * e_double);
  fs::remove_all(dir);
}
