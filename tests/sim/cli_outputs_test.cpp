// Where the command line writes, what it refuses before writing, and what
// it leaves after a failure: calibrate's -o and --overlay (overlays stay in
// the dataset's folder; an -o in a missing folder or onto a folder is exit 2
// with nothing written), -q hiding progress and summaries but never a
// warning or note (calibrate, render, lightfield build), merge refusing a changed shard before it
// writes, and refine_note in calibration.json.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>

#include "lfsim/core/json.h"
#include "run_lfsim.h"
#include "scratch_dir.h"

namespace lfsim {
namespace {

namespace fs = std::filesystem;
using test::run_lfsim;
using test::ScratchDir;

// Every file and folder under `dir`, relative, sorted (what a failure may have left).
std::vector<std::string> listing(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::recursive_directory_iterator(dir)) out.push_back(e.path().lexically_relative(dir).string());
  std::sort(out.begin(), out.end());
  return out;
}

bool has(const std::string& text, const std::string& what) { return text.find(what) != std::string::npos; }

// Two views of the tag room at 64x48, one sample (no tag detectable: calibrate exits 1).
const char* kTinyRig =
    "scene: tagroom\n"
    "render: {spp: 1, integrator: direct, seed: 3}\n"
    "camera: {width: 64, height: 48, fx: 60, fy: 60}\n"
    "path: {type: grid, rows: 1, columns: 2, spacing: 0.1, centre: [0, 1.4, 1.2], target: [0, 1.0, -1.5],"
    " aim: target}\n";

// Two views at 800x600 that calibrate (direct lighting, 4 spp): 20
// detections, 12 refined, the others too small or too rough to refine.
const char* kCalibratableRig =
    "scene: tagroom\n"
    "render: {spp: 4, integrator: direct, seed: 5}\n"
    "camera: {width: 800, height: 600, fx: 620, fy: 620}\n"
    "path: {type: grid, rows: 1, columns: 2, spacing: 0.15, centre: [0, 1.4, 1.2], target: [0, 1.0, -1.5],"
    " aim: target}\n";

fs::path simulate(const fs::path& dir, const std::string& rig, const std::string& name,
                  const std::vector<std::string>& extra = {}) {
  std::ofstream(dir / (name + ".yaml")) << rig;
  std::vector<std::string> args = {"simulate", (dir / (name + ".yaml")).string(), "-o", (dir / name).string(), "-q"};
  args.insert(args.end(), extra.begin(), extra.end());
  const auto r = run_lfsim(args, dir);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return dir / name;
}

class CalibrateOutputs : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new ScratchDir("cli_outputs_cal");
    ds_ = new fs::path(simulate(dir_->path(), kCalibratableRig, "ds"));
  }
  static void TearDownTestSuite() {
    delete ds_;
    delete dir_;
  }
  static ScratchDir* dir_;
  static fs::path* ds_;
  const fs::path& d() const { return dir_->path(); }
  const fs::path& ds() const { return *ds_; }
};
ScratchDir* CalibrateOutputs::dir_ = nullptr;
fs::path* CalibrateOutputs::ds_ = nullptr;

// -o in a folder that does not exist: exit 2 naming it, the folder not made,
// no overlay and no calibration.json anywhere.
TEST_F(CalibrateOutputs, OutputInAMissingFolderIsRefusedBeforeWriting) {
  const auto before = listing(d());
  const fs::path missing = d() / "missing" / "deeper";
  const auto r = run_lfsim({"calibrate", ds().string(), "-o", (missing / "cal.json").string(), "-q"}, d() / "logs1");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_TRUE(has(r.err, missing.string() + " does not exist")) << r.err;
  EXPECT_FALSE(fs::exists(d() / "missing"));
  fs::remove_all(d() / "logs1");
  EXPECT_EQ(listing(d()), before);
}

// -o onto an existing folder: exit 2, nothing inside it or beside it (no
// .<name>.tmp<pid>, no overlay/), the dataset untouched.
TEST_F(CalibrateOutputs, OutputOntoAFolderIsRefusedBeforeWriting) {
  fs::create_directories(d() / "out");
  const auto before = listing(d());
  const auto r = run_lfsim({"calibrate", ds().string(), "-o", (d() / "out").string()}, d() / "logs2");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_TRUE(has(r.err, (d() / "out").string() + " (-o): is a folder")) << r.err;
  fs::remove_all(d() / "logs2");
  EXPECT_EQ(listing(d()), before);
}

// --overlay whose parent is missing, or that is a file: exit 2 naming it, nothing written.
TEST_F(CalibrateOutputs, BadOverlayFolderIsRefusedBeforeWriting) {
  std::ofstream(d() / "a_file.txt") << "not a folder\n";
  fs::create_directories(d() / "dest");
  const auto before = listing(d());
  auto r = run_lfsim({"calibrate", ds().string(), "-o", (d() / "dest" / "cal.json").string(), "--overlay",
                      (d() / "nope" / "ov").string(), "-q"},
                     d() / "logs3");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_TRUE(has(r.err, "--overlay): its parent folder " + (d() / "nope").string() + " does not exist")) << r.err;
  r = run_lfsim({"calibrate", ds().string(), "-o", (d() / "dest" / "cal.json").string(), "--overlay",
                 (d() / "a_file.txt").string(), "-q"},
                d() / "logs3");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_TRUE(has(r.err, (d() / "a_file.txt").string() + " (--overlay): is not a folder")) << r.err;
  fs::remove_all(d() / "logs3");
  EXPECT_EQ(listing(d()), before);
}

// -o FILE elsewhere: calibration.json there, the overlays in DATASET/overlay
// (none beside FILE); --overlay DIR puts them in DIR (created) instead.
// Every detection left unrefined says why in calibration.json.
TEST_F(CalibrateOutputs, OverlaysStayWithTheDatasetOrGoToOverlayDir) {
  fs::create_directories(d() / "elsewhere");
  fs::remove_all(ds() / "overlay");
  auto r = run_lfsim({"calibrate", ds().string(), "-o", (d() / "elsewhere" / "cal.json").string()}, d() / "logs4");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(d() / "elsewhere" / "cal.json"));
  EXPECT_FALSE(fs::exists(d() / "elsewhere" / "overlay"));
  EXPECT_FALSE(fs::exists(ds() / "calibration.json"));
  for (const char* v : {"view_000.png", "view_001.png"}) EXPECT_TRUE(fs::exists(ds() / "overlay" / v)) << v;
  const Json cal = read_json_file(d() / "elsewhere" / "cal.json");
  int refined = 0, unrefined = 0;
  for (const Json& det : cal["detections"]) {
    if (det["refined"].get<bool>()) {
      ++refined;
      EXPECT_FALSE(det.contains("refine_note")) << det.dump();
    } else {
      ++unrefined;
      ASSERT_TRUE(det.contains("refine_note")) << det.dump();
      EXPECT_FALSE(det["refine_note"].get<std::string>().empty()) << det.dump();
    }
  }
  EXPECT_GT(refined, 0);
  EXPECT_GT(unrefined, 0);  // the case under test occurs

  fs::remove_all(ds() / "overlay");
  r = run_lfsim({"calibrate", ds().string(), "-o", (d() / "elsewhere" / "cal2.json").string(), "--overlay",
                 (d() / "ov").string()},
                d() / "logs4");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* v : {"view_000.png", "view_001.png"}) EXPECT_TRUE(fs::exists(d() / "ov" / v)) << v;
  EXPECT_FALSE(fs::exists(ds() / "overlay"));

  // --no-refine: every detection says refinement was off.
  r = run_lfsim({"calibrate", ds().string(), "-o", (d() / "elsewhere" / "cal3.json").string(), "--no-refine",
                 "--no-overlays", "-q"},
                d() / "logs4");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;  // -q: no summary
  const Json lib = read_json_file(d() / "elsewhere" / "cal3.json");
  ASSERT_FALSE(lib["detections"].empty());
  for (const Json& det : lib["detections"]) EXPECT_EQ(det.value("refine_note", ""), "refinement off (--no-refine)");
}

// -q hides the summary, never a warning: a tag size of 300 (millimetres
// given as metres) is a warning with and without -q, printed once, on stderr.
TEST(CliQuiet, CalibrateWarningsSurviveQuiet) {
  const ScratchDir dir("cli_quiet_cal");
  const fs::path ds = simulate(dir.path(), kTinyRig, "ds");
  Json j = read_json_file(ds / "dataset.json");
  j["markers"]["tags"][0]["size"] = 300;
  std::ofstream(ds / "dataset.json") << j.dump(2);
  const std::string warning = "warning: dataset.json markers.tags[0].size = 300";
  auto r = run_lfsim({"calibrate", ds.string(), "-q", "--no-overlays"}, dir.path());
  EXPECT_EQ(r.exit_code, 1) << r.err;  // 64x48: no tag found
  EXPECT_TRUE(has(r.err, warning)) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
  r = run_lfsim({"calibrate", ds.string(), "--no-overlays"}, dir.path());
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_TRUE(has(r.err, warning)) << r.err;
  EXPECT_TRUE(has(r.out, "calibrated 0 of 2 views")) << r.out;  // the summary, without the warning again
  EXPECT_FALSE(has(r.out, warning)) << r.out;
}

// render -q: no summary, but the pixels beyond the lens model's valid radius
// (k1 = -0.5: r (1 + k1 r^2) peaks at r = 0.816; the film's corners lie at
// r = 1.13) are still reported.
TEST(CliQuiet, RenderWarningsSurviveQuiet) {
  const ScratchDir dir("cli_quiet_render");
  std::ofstream(dir.path() / "scene.xml")
      << "<scene version=\"3.0.0\">\n"
         "  <integrator type=\"direct\"/>\n"
         "  <sensor type=\"opencv\">\n"
         "    <float name=\"fx\" value=\"20\"/> <float name=\"fy\" value=\"20\"/> <float name=\"k1\" value=\"-0.5\"/>\n"
         "    <film type=\"hdrfilm\"><integer name=\"width\" value=\"32\"/><integer name=\"height\" value=\"32\"/></film>\n"
         "    <sampler type=\"independent\"><integer name=\"sample_count\" value=\"1\"/></sampler>\n"
         "  </sensor>\n"
         "  <emitter type=\"constant\"/>\n"
         "</scene>\n";
  const std::regex warning("warning: [1-9][0-9]* pixels lie outside the camera model's valid radius");
  auto r = run_lfsim({"render", (dir.path() / "scene.xml").string(), "-o", (dir.path() / "a.exr").string(), "-q"},
                     dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(std::regex_search(r.err, warning)) << r.err;
  EXPECT_FALSE(has(r.err, "rendered 32x32")) << r.err;  // no summary
  r = run_lfsim({"render", (dir.path() / "scene.xml").string(), "-o", (dir.path() / "b.exr").string()}, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(has(r.err, "rendered 32x32")) << r.err;
  EXPECT_TRUE(has(r.err, "pixels lie outside the camera model's valid radius")) << r.err;
}

// lightfield build -q: no summary, but a view left out (no pose for it in
// truth.json) is still noted.
TEST(CliQuiet, LightfieldBuildNotesSurviveQuiet) {
  const ScratchDir dir("cli_quiet_lf");
  std::string rig = kTinyRig;
  rig.replace(rig.find("columns: 2"), 10, "columns: 3");
  const fs::path ds = simulate(dir.path(), rig, "ds");
  Json truth = read_json_file(ds / "truth.json");
  Json kept = Json::array();
  for (const Json& v : truth["views"])
    if (v["name"] != "view_002") kept.push_back(v);
  ASSERT_EQ(kept.size(), 2u);
  truth["views"] = kept;
  std::ofstream(ds / "truth.json") << truth.dump(2);
  const auto r = run_lfsim(
      {"lightfield", "build", ds.string(), "--poses", "truth", "-o", (dir.path() / "a.slab").string(), "-q"}, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(has(r.err, "note: view view_002 left out: truth.json has no pose for it")) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;  // no "built ..." summary
}

// A shard changed after it finished (an image or an AOV file removed):
// merge refuses it naming the file, before writing anything: no output
// folder, an empty one left empty.
TEST(MergeChangedShard, RefusedBeforeWritingAnything) {
  const ScratchDir dir("cli_outputs_merge");
  const fs::path d = dir.path();
  std::string aov_rig = kTinyRig;
  aov_rig += "aov: true\n";
  for (const std::string& kind : {std::string("png"), std::string("exr")}) {
    SCOPED_TRACE(kind);
    const std::string tag = kind == "png" ? "img" : "aov";
    const fs::path s1 = simulate(d, aov_rig, tag + "1", {"--shard", "1/2"});
    const fs::path s2 = simulate(d, aov_rig, tag + "2", {"--shard", "2/2"});
    const fs::path gone = kind == "png" ? s2 / "images" / "view_001.png" : s1 / "aov" / "view_000.exr";
    ASSERT_TRUE(fs::exists(gone));
    fs::remove(gone);
    const fs::path out = d / (tag + "-merged");
    auto r = run_lfsim({"merge", s1.string(), s2.string(), "-o", out.string()}, d);
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_TRUE(has(r.err, gone.string() + ": missing")) << r.err;
    EXPECT_FALSE(fs::exists(out)) << "left behind: " << (fs::exists(out) ? listing(out).size() : 0) << " entries";
    fs::create_directories(out);
    r = run_lfsim({"merge", s1.string(), s2.string(), "-o", out.string(), "-q"}, d);
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_TRUE(fs::is_empty(out));
  }
}

}  // namespace
}  // namespace lfsim
