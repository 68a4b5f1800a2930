// The integrator study (render/study.h) on tiny images: its cells, its
// estimate of the reference's own error, and its verdicts.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "lfsim/core/error.h"
#include "lfsim/render/study.h"

namespace lfsim::render {
namespace {

namespace fs = std::filesystem;

const StudyCell* cell(const StudyScene& s, const std::string& integrator, int spp) {
  for (const StudyCell& c : s.cells)
    if (c.integrator == integrator && c.spp == spp) return &c;
  return nullptr;
}

// The reference is the mean of two halves of h = reference_spp / 2 samples;
// its own relMSE is estimated as a quarter of the halves' difference, i.e.
// sigma^2 / (2 h). A path cell of h samples, compared with the reference,
// has sigma^2 / h + sigma^2 / (2 h): three times the estimate. The study's
// estimate must predict that, and path's error must fall as 1 / spp.
TEST(IntegratorStudy, ReferenceErrorEstimatePredictsTheCellsError) {
  StudyOptions o;
  o.scenes = {"cornellbox"};
  o.spp = {4, 16, 64};
  o.reference_spp = 128;
  o.repeats = 1;
  o.scale = 0.08;  // 48 x 48
  o.threads = 2;
  o.progress = false;
  const StudyResult r = run_integrator_study(o);
  ASSERT_EQ(r.scenes.size(), 1u);
  const StudyScene& s = r.scenes[0];
  EXPECT_EQ(s.width, 48);
  ASSERT_EQ(s.cells.size(), 6u);
  for (const StudyCell& c : s.cells) {
    EXPECT_TRUE(c.success) << c.integrator << " " << c.spp << ": " << c.failure;
    EXPECT_GT(c.rel_mse, 0);
    EXPECT_GT(c.efficiency, 0);
  }
  const StudyCell* p4 = cell(s, "path", 4);
  const StudyCell* p16 = cell(s, "path", 16);
  const StudyCell* p64 = cell(s, "path", 64);
  const StudyCell* d64 = cell(s, "direct", 64);
  ASSERT_TRUE(p4 && p16 && p64 && d64);
  std::printf("[study] cornellbox 48x48: reference own relMSE %.3e; path relMSE 4/16/64 spp %.3e / %.3e / %.3e "
              "(64 spp over the estimate: %.2f, expected 3); direct 64 spp %.3e\n",
              s.reference_rel_mse, p4->rel_mse, p16->rel_mse, p64->rel_mse, p64->rel_mse / s.reference_rel_mse,
              d64->rel_mse);
  EXPECT_GT(p64->rel_mse / s.reference_rel_mse, 2.0);
  EXPECT_LT(p64->rel_mse / s.reference_rel_mse, 4.5);
  // Monte Carlo: relMSE ~ 1 / spp (plus the reference's share).
  EXPECT_LT(p16->rel_mse, 0.5 * p4->rel_mse);
  // Direct misses the indirect light (22 % of the Cornell box): a bias that
  // samples do not remove, far above path's error.
  EXPECT_GT(d64->rel_mse, 5 * p64->rel_mse);
  // auto weighs expected error against cost at each budget: at 64 spp
  // direct's bias is five times path's error and more, so path.
  ASSERT_EQ(s.auto_choice.size(), 3u);
  EXPECT_EQ(s.auto_choice[2], "path") << s.auto_reason[2];
  // Reports.
  EXPECT_NE(r.markdown().find("| path (auto) | 64 | yes |"), std::string::npos) << r.markdown();
  EXPECT_EQ(r.to_json()["scenes"][0]["cells"].size(), 6u);
}

// auto weighs each integrator's expected error at the render's budget
// against its rays per sample. Checked here against what the study measures
// (error against a 1024 spp reference, rays counted): at 1 spp direct's bias
// (the Cornell box's indirect light) is smaller than path's noise, at 64 spp
// far larger. Where the measured efficiencies differ by more than a quarter,
// auto must pick the better one.
TEST(IntegratorStudy, AutoPicksTheIntegratorWithTheBetterMeasuredErrorPerRay) {
  StudyOptions o;
  o.scenes = {"cornellbox"};
  o.spp = {1, 64};
  o.reference_spp = 1024;
  o.repeats = 1;
  o.scale = 0.08;  // 48 x 48
  o.threads = 2;
  o.progress = false;
  const StudyResult r = run_integrator_study(o);
  const StudyScene& s = r.scenes.at(0);
  ASSERT_EQ(s.auto_choice.size(), 2u);
  int decided = 0;
  for (std::size_t i = 0; i < o.spp.size(); ++i) {
    const StudyCell* d = cell(s, "direct", o.spp[i]);
    const StudyCell* p = cell(s, "path", o.spp[i]);
    ASSERT_TRUE(d && p && d->success && p->success);
    // The cell's own error: its error against the reference less the reference's.
    const auto efficiency = [&](const StudyCell* c) {
      return 1.0 / (std::max(c->rel_mse - s.reference_rel_mse, 1e-12) * c->rays_per_sample);
    };
    const double ed = efficiency(d), ep = efficiency(p);
    std::printf("[study] cornellbox 48x48 at %d spp: direct relMSE %.3e, %.2f rays/sample; path %.3e, %.2f; "
                "direct/path efficiency %.2f; auto: %s\n", o.spp[i], d->rel_mse, d->rays_per_sample, p->rel_mse,
                p->rays_per_sample, ed / ep, s.auto_choice[i].c_str());
    if (std::max(ed, ep) < 1.25 * std::min(ed, ep)) continue;
    ++decided;
    EXPECT_EQ(s.auto_choice[i], ed > ep ? "direct" : "path") << o.spp[i] << " spp: " << s.auto_reason[i];
  }
  EXPECT_EQ(decided, 2) << "both budgets are clear cases on the Cornell box";
}

// A scene with a mirror: direct follows it (specular chains) and is a cell
// with a number like path; nothing refuses the scene.
TEST(IntegratorStudy, MirrorSceneIsACellOfDirectToo) {
  const fs::path dir = fs::path(testing::TempDir()) / "lfsim_study_mirror";
  fs::create_directories(dir);
  const fs::path scene = dir / "mirror.xml";
  std::ofstream(scene) << R"(<scene version="3.0.0">
  <sensor type="perspective"><float name="fov" value="40"/>
    <transform name="to_world"><lookat origin="0, 0, 4" target="0, 0, 0" up="0, 1, 0"/></transform>
    <film type="hdrfilm"><integer name="width" value="200"/><integer name="height" value="200"/></film></sensor>
  <shape type="sphere"><float name="radius" value="0.8"/><bsdf type="conductor"/></shape>
  <shape type="rectangle"><transform name="to_world"><scale value="3"/><translate z="-2"/></transform>
    <emitter type="area"><rgb name="radiance" value="1"/></emitter></shape>
</scene>
)";
  StudyOptions o;
  o.scenes = {scene.string()};
  o.spp = {4};
  o.reference_spp = 16;
  o.repeats = 1;
  o.scale = 0.1;
  o.threads = 2;
  o.progress = false;
  const StudyResult r = run_integrator_study(o);
  const StudyScene& s = r.scenes.at(0);
  const StudyCell* d = cell(s, "direct", 4);
  const StudyCell* p = cell(s, "path", 4);
  ASSERT_TRUE(d && p);
  EXPECT_TRUE(d->success) << d->failure;
  EXPECT_TRUE(p->success) << p->failure;
  // The mirror sphere shows the emitter behind it, which direct renders
  // exactly; what it leaves out (the emitter's own diffuse surface lit
  // through the sphere) is small, so its error is of path's order.
  EXPECT_GT(d->rel_mse, 0.0);
  EXPECT_LT(d->rel_mse, 0.1) << "direct misses the mirror sphere's reflection";
  EXPECT_EQ(r.markdown().find("refuses the scene"), std::string::npos);
}

TEST(IntegratorStudy, ImpossibleOptionsAreRefused) {
  StudyOptions o;
  o.spp = {0};
  EXPECT_THROW(o.Check(), InputError);
  o.spp = {4};
  o.integrators = {"aov"};
  EXPECT_THROW(o.Check(), InputError);
  o.integrators = {"path"};
  o.scale = 0;
  EXPECT_THROW(o.Check(), InputError);
}

}  // namespace
}  // namespace lfsim::render
