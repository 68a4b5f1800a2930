// Motion-blur sub-frames and samples per pixel: `steps` above the view's spp
// is refused at the rig's steps line (whether spp comes from render.spp,
// --spp or the scene's sampler), and a view has exactly spp samples split
// spp / steps over its sub-frames (steps used to raise spp silently).
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "lfsim/core/json.h"
#include "lfsim/sim/rig.h"
#include "run_lfsim.h"
#include "scratch_dir.h"

namespace lfsim::sim {
namespace {

namespace fs = std::filesystem;
using lfsim::test::read_text;
using lfsim::test::run_lfsim;
using lfsim::test::ScratchDir;

// motion_blur on line 4 (its steps at column 22 after "motion_blur: {steps: ").
std::string rig(const std::string& render, int steps) {
  return "scene: tagroom\n"
         "camera: {width: 16, height: 12, fx: 15, fy: 15}\n" +
         (render.empty() ? std::string("# the scene's spp\n") : "render: " + render + "\n") +
         "motion_blur: {steps: " + std::to_string(steps) + "}\n"
         "path: {type: line, start: [-0.2, 1.45, 1.0], end: [0.2, 1.45, 1.0], views: 2, direction: [0, 0, -1]}\n";
}

TEST(MotionBlurSteps, SubFramesShareExactlyTheViewsSamples) {
  for (int spp = 1; spp <= 70; ++spp)
    for (int steps = 1; steps <= spp; ++steps) {
      int total = 0, lo = spp, hi = 0;
      for (int k = 0; k < steps; ++k) {
        const int n = sub_frame_spp(spp, steps, k);
        total += n;
        lo = std::min(lo, n);
        hi = std::max(hi, n);
      }
      EXPECT_EQ(total, spp) << spp << " / " << steps;
      EXPECT_GE(lo, 1);
      EXPECT_LE(hi - lo, 1);
    }
}

TEST(MotionBlurSteps, StepsAboveTheSamplesPerPixelAreRefusedAtTheirLine) {
  ScratchDir dir("motion_blur_steps");
  struct Case {
    std::string render;
    std::vector<std::string> extra;
    std::string message;
  };
  const Case cases[] = {
      {"{spp: 4, integrator: direct}", {}, "1000 steps exceed render.spp 4"},
      {"", {}, "1000 steps exceed the 16 samples per pixel of each view (the scene's sampler)"},
      {"{spp: 2000, integrator: direct}", {"--spp", "5"}, "1000 steps exceed the 5 samples per pixel"},
  };
  int n = 0;
  for (const Case& c : cases) {
    const fs::path file = dir.write("rig" + std::to_string(n) + ".yaml", rig(c.render, 1000));
    const fs::path out = dir.path() / ("ds" + std::to_string(n));
    std::vector<std::string> args = {"simulate", file.string(), "-o", out.string(), "-q"};
    args.insert(args.end(), c.extra.begin(), c.extra.end());
    const auto r = run_lfsim(args, dir.path() / ("log" + std::to_string(n)));
    ++n;
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find(file.string() + ":4:22:"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out)) << "nothing written for a refused rig";
  }
}

TEST(MotionBlurSteps, AViewHasExactlyItsSamplesPerPixel) {
  ScratchDir dir("motion_blur_spp");
  const fs::path file = dir.write("rig.yaml", rig("{spp: 10, integrator: direct}", 4));
  const fs::path out = dir.path() / "ds";
  const auto r = run_lfsim({"simulate", file.string(), "-o", out.string(), "-q"}, dir.path() / "log");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json log = Json::parse(read_text(out / "log.json"));
  ASSERT_EQ(log["views"].size(), 2u);
  for (const Json& v : log["views"]) {
    EXPECT_EQ(v["spp"].get<int>(), 10);  // 3 + 3 + 2 + 2, not 4 x ceil(10 / 4) = 12
    EXPECT_EQ(v["exposure_steps"].get<int>(), 4);
    EXPECT_EQ(v["samples"].get<long long>(), 16 * 12 * 10);  // camera samples of all sub-frames
  }
}

}  // namespace
}  // namespace lfsim::sim
