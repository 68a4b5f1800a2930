// Why a detection was not refined (refine_quad's `why`, TagDetection and
// calibration.json's refine_note), on synthetic tags (tests/support/synth.h)
// built to break one limit each; and the family table of
// docs/calibration.md against the AprilTag library's layouts.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>
#include <regex>
#include <sstream>

#include "lfsim/calib/detect.h"
#include "lfsim/calib/refine.h"
#include "lfsim/core/apriltag.h"
#include "lfsim/core/json.h"
#include "lfsim/formats/calibration.h"
#include "scratch_dir.h"
#include "synth.h"

namespace lfsim::calib {
namespace {

using test::SynthOptions;
using test::SynthResult;
using test::SynthTag;

CameraModel camera() { return CameraModel::pinhole(640, 480, 600, 600); }

// One upright tag whose quad side is side_px, centred at pixel (cx, cy).
SynthResult one_tag(double side_px, double cx, double cy, const SynthOptions& o = {}, SynthTag t = {}) {
  t.size = side_px / 600.0;
  t.T_world_tag = test::tag_pose_cam(Vec3((cx - 319.5) / 600, (cy - 239.5) / 600, 1.0), 0, 0, 0);
  return test::synthesize(camera(), Rigid3::Identity(), {t}, o);
}

bool starts_with(const std::string& s, const std::string& prefix) { return s.rfind(prefix, 0) == 0; }

// The reason for refining `s`'s tag from its true corners (shifted by `shift`
// px), or "refined" when it was.
std::string reason(const SynthResult& s, const RefineOptions& ro = {}, const Vec2& shift = Vec2::Zero()) {
  EXPECT_EQ(s.truth.size(), 1u);
  std::array<Vec2, 4> start = s.truth[0].corners_px;
  for (Vec2& p : start) p += shift;
  std::string why = "untouched";
  const std::optional<RefinedQuad> q = refine_quad(s.image, start, ro, &why);
  if (q) {
    EXPECT_EQ(why, "untouched") << "a success wrote a reason";
    return "refined";
  }
  EXPECT_FALSE(why.empty());
  EXPECT_NE(why, "untouched") << "a failure without a reason";
  return why;
}

TEST(RefineNote, SuccessWritesNoReason) { EXPECT_EQ(reason(one_tag(60, 320, 240)), "refined"); }

// Sides of 6 px: under min_side_px (8) before anything else is tried.
TEST(RefineNote, SideUnderMinSide) {
  const std::string why = reason(one_tag(6, 320, 240));
  EXPECT_TRUE(starts_with(why, "too small: side 0 is 6.0 px, under min_side_px 8")) << why;
}

// A 16 px quad: border cells of 16 / 8 = 2 px, a half-cell window of 1 px < 1.25 px.
TEST(RefineNote, CellsTooNarrowForTheWindow) {
  const std::string why = reason(one_tag(16, 320, 240));
  EXPECT_TRUE(starts_with(why, "too small: side 0's border cells are 2.00 px across")) << why;
  EXPECT_NE(why.find("about 20 px"), std::string::npos) << why;
  // 24 px (cells of 3 px, a 1.5 px window) is refined.
  EXPECT_EQ(reason(one_tag(24, 320, 240)), "refined");
}

// A quad whose left side lies 1 px from the image's left edge: the profiles
// across it (+-3 px in the coarse search) leave the image.
TEST(RefineNote, AtTheImageBorder) {
  const std::string why = reason(one_tag(60, 31.0, 240));
  EXPECT_NE(why.find("at the image border"), std::string::npos) << why;
  EXPECT_TRUE(starts_with(why, "side 3: ")) << why;  // side 3 runs from corner 3 to corner 0, the left one
}

// Black cells at 0.77 against white at 0.8: a step of 0.03 < min_contrast 0.05.
TEST(RefineNote, TooLittleContrast) {
  SynthTag t;
  t.black = 0.77;
  t.white = 0.8;
  SynthOptions o;
  o.background = 0.8;
  const std::string why = reason(one_tag(60, 320, 240, o, t));
  EXPECT_NE(why.find("too little contrast"), std::string::npos) << why;
  EXPECT_NE(why.find("min_contrast 0.05"), std::string::npos) << why;
}

// Started 1.2 px off the true corners with max_shift_px 0.5: the refined
// corners (back on the truth) move too far.
TEST(RefineNote, MovedTooFar) {
  RefineOptions ro;
  ro.max_shift_px = 0.5;
  const std::string why = reason(one_tag(60, 320, 240), ro, Vec2(1.2, 0.0));
  EXPECT_TRUE(starts_with(why, "fit failed: corner 0 moved 1.2")) << why;
  EXPECT_NE(why.find("over max_shift_px 0.5"), std::string::npos) << why;
}

// A grey bar hiding most of the bottom side (side 0, corner 0 to corner 1):
// its profiles are flat, too few show an edge, and the reason names the side.
TEST(RefineNote, OccludedSideNamesTheSide) {
  SynthOptions o;
  // The quad spans y in [210, 270]; the profiles of the bottom side lie at x in [296, 344].
  o.occluders.push_back({300, 262, 340, 278, 0.35});
  const std::string why = reason(one_tag(60, 320, 240, o));
  EXPECT_TRUE(starts_with(why, "side 0: too little contrast")) << why;
  EXPECT_NE(why.find("profiles span less than min_contrast"), std::string::npos) << why;
}

// TagDetector: every detection that is not refined says why.
TEST(RefineNote, DetectorFillsTheNote) {
  const SynthResult big = one_tag(80, 320, 240), small = one_tag(16, 320, 240);
  DetectorOptions d;
  d.threads = 1;
  {
    const std::vector<TagDetection> tags = TagDetector(d).detect(big.image);
    ASSERT_EQ(tags.size(), 1u);
    EXPECT_TRUE(tags[0].refined);
    EXPECT_TRUE(tags[0].refine_note.empty()) << tags[0].refine_note;
  }
  {
    const std::vector<TagDetection> tags = TagDetector(d).detect(small.image);
    ASSERT_EQ(tags.size(), 1u);
    EXPECT_FALSE(tags[0].refined);
    EXPECT_TRUE(starts_with(tags[0].refine_note, "too small")) << tags[0].refine_note;
  }
  d.refine = false;
  const std::vector<TagDetection> tags = TagDetector(d).detect(big.image);
  ASSERT_EQ(tags.size(), 1u);
  EXPECT_FALSE(tags[0].refined);
  EXPECT_EQ(tags[0].refine_note, "refinement off (--no-refine)");
}

// calibration.json: refine_note written for an unrefined detection only, and read back.
TEST(RefineNote, CalibrationFileRoundTrip) {
  const lfsim::test::ScratchDir dir("refine_note_file");
  formats::Calibration c;
  c.camera.model = camera();
  formats::Detection unrefined;
  unrefined.view = "view_000";
  unrefined.tag = 3;
  unrefined.family = "tag36h11";
  unrefined.refine_note = "too small: side 0 is 6.0 px, under min_side_px 8";
  formats::Detection refined = unrefined;
  refined.tag = 4;
  refined.refined = true;
  refined.refine_note.clear();
  c.detections = {unrefined, refined};
  const std::filesystem::path file = dir.path() / "calibration.json";
  formats::write_calibration(file, c);
  const Json j = read_json_file(file);
  EXPECT_EQ(j["detections"][0]["refine_note"], unrefined.refine_note);
  EXPECT_FALSE(j["detections"][1].contains("refine_note"));
  const formats::Calibration r = formats::read_calibration(file);
  ASSERT_EQ(r.detections.size(), 2u);
  EXPECT_EQ(r.detections[0].refine_note, unrefined.refine_note);
  EXPECT_TRUE(r.detections[1].refine_note.empty());
}

// docs/calibration.md "Tag families and sizes": one row per family the
// detector accepts, with the library's layout and the fractions derived from it.
TEST(RefineNote, DocumentedFamilyTableMatchesTheLibrary) {
  std::ifstream in(std::string(LFSIM_TEST_DATA) + "/../../docs/calibration.md");
  ASSERT_TRUE(in) << "docs/calibration.md not found";
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string doc = ss.str();
  for (const std::string& name : tag_family_names()) {
    SCOPED_TRACE(name);
    const TagFamilyInfo& f = tag_family(name);
    const std::regex row("\\| `" + name + "` \\| (\\d+) \\| (\\d+) \\| ([0-9.]+) \\| ([0-9.]+) m \\| (\\d+) / (\\d+) \\| (\\d+) × (\\d+) px \\|");
    std::smatch m;
    ASSERT_TRUE(std::regex_search(doc, m, row)) << "no table row for " << name;
    EXPECT_EQ(std::stoi(m[1]), f.total_width);
    EXPECT_EQ(std::stoi(m[2]), f.width_at_border);
    char buf[32];
    std::snprintf(buf, sizeof buf, "%.3f", static_cast<double>(f.width_at_border) / f.total_width);
    EXPECT_EQ(m[3].str(), buf);
    std::snprintf(buf, sizeof buf, "%.3f", tag_printed_side(f, 0.1));
    EXPECT_EQ(m[4].str(), buf);
    EXPECT_EQ(std::stoi(m[7]), f.total_width);
    // Data bits inside and outside the quad add up to the family's code length.
    const std::string code = name.substr(name.find_first_of("0123456789"));
    EXPECT_EQ(std::stoi(m[5]) + std::stoi(m[6]), std::stoi(code.substr(0, code.find('h'))));
    // The reversed-border families, and only they, have bits outside the quad.
    EXPECT_EQ(std::stoi(m[6]) > 0, f.reversed_border);
  }
}

}  // namespace
}  // namespace lfsim::calib
