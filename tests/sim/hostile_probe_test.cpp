// Inputs a hostile tester tries on the command line: an output path that is
// one of the command's own inputs (refused with exit 2 before anything is
// written, the input left byte for byte as it was), and inputs that used to
// be ignored without a word.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "lfsim/core/json.h"
#include "run_lfsim.h"
#include "scratch_dir.h"

namespace lfsim {
namespace {

namespace fs = std::filesystem;
using test::read_text;
using test::run_lfsim;
using test::ScratchDir;

// Two views of the tag room at 64x48, one sample: a dataset in a fraction of a second.
const char* kTinyRig =
    "scene: tagroom\n"
    "render: {spp: 1, integrator: direct, seed: 3}\n"
    "camera: {width: 64, height: 48, fx: 60, fy: 60}\n"
    "path: {type: grid, rows: 1, columns: 2, spacing: 0.1, centre: [0, 1.4, 1.2], target: [0, 1.0, -1.5],"
    " aim: target}\n";

fs::path simulate_tiny(const fs::path& dir) {
  std::ofstream(dir / "rig.yaml") << kTinyRig;
  const auto r = run_lfsim({"simulate", (dir / "rig.yaml").string(), "-o", (dir / "ds").string(), "-q"}, dir);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return dir / "ds";
}

// Runs lfsim ARGS, expects exit 2 with a message naming `victim` as an input,
// and `victim` unchanged.
void expect_refused_onto(const std::vector<std::string>& args, const fs::path& victim, const fs::path& logs) {
  const std::string before = read_text(victim);
  ASSERT_FALSE(before.empty()) << victim;
  const auto r = run_lfsim(args, logs);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("is one of this command's inputs"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(victim.filename().string()), std::string::npos) << r.err;
  EXPECT_EQ(read_text(victim), before) << victim << " was overwritten";
}

TEST(HostileProbe, CalibrateOutputOntoItsDatasetIsRefused) {
  const ScratchDir dir("hostile_cal_out");
  const fs::path ds = simulate_tiny(dir.path());
  const fs::path logs = dir.path();
  expect_refused_onto({"calibrate", ds.string(), "-o", (ds / "dataset.json").string(), "-q"}, ds / "dataset.json", logs);
  // The same file by another spelling.
  expect_refused_onto({"calibrate", ds.string(), "-o", (ds / "images" / ".." / "dataset.json").string(), "-q"},
                      ds / "dataset.json", logs);
  expect_refused_onto({"calibrate", ds.string(), "-o", (ds / "truth.json").string(), "-q"}, ds / "truth.json", logs);
  expect_refused_onto({"calibrate", ds.string(), "-o", (ds / "images" / "view_001.png").string(), "-q"},
                      ds / "images" / "view_001.png", logs);
  EXPECT_FALSE(fs::exists(ds / "calibration.json"));
  EXPECT_FALSE(fs::exists(ds / "overlay"));
  // A hard link is the same file too.
  fs::create_hard_link(ds / "dataset.json", dir.path() / "linked.json");
  expect_refused_onto({"calibrate", ds.string(), "-o", (dir.path() / "linked.json").string(), "-q"},
                      ds / "dataset.json", logs);
  // A folder as -o: refused before the overlays or a temporary file are written beside it.
  fs::create_directories(dir.path() / "out");
  auto r = run_lfsim({"calibrate", ds.string(), "-o", (dir.path() / "out").string(), "-q"}, logs);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("is a folder"), std::string::npos) << r.err;
  EXPECT_TRUE(fs::is_empty(dir.path() / "out"));
  EXPECT_FALSE(fs::exists(dir.path() / "overlay"));
  for (const auto& e : fs::directory_iterator(dir.path()))
    EXPECT_EQ(e.path().filename().string().find(".out.tmp"), std::string::npos) << e.path();
  // A new output beside the inputs is not refused as one of them: the
  // calibration runs (and fails on its own terms: at 64x48 no tag is found).
  r = run_lfsim({"calibrate", ds.string(), "-o", (ds / "cal.json").string(), "-q", "--no-overlays"}, logs);
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_EQ(r.err.find("is one of this command's inputs"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("no tag36h11 tag of the marker map found"), std::string::npos) << r.err;
}

TEST(HostileProbe, RenderOutputOntoTheScenesOwnFilesIsRefused) {
  const ScratchDir dir("hostile_render_out");
  const fs::path d = dir.path();
  const std::string head =
      "<scene version=\"3.0.0\">\n"
      "  <sensor type=\"perspective\"><float name=\"fov\" value=\"40\"/>\n"
      "    <transform name=\"to_world\"><lookat origin=\"0, 0, 3\" target=\"0, 0, 0\" up=\"0, 1, 0\"/></transform>\n"
      "    <sampler type=\"independent\"><integer name=\"sample_count\" value=\"1\"/></sampler>\n"
      "    <film type=\"hdrfilm\"><integer name=\"width\" value=\"8\"/><integer name=\"height\" value=\"8\"/></film>\n"
      "  </sensor>\n"
      "  <emitter type=\"constant\"/>\n";
  // A plain scene renders the texture the second one uses.
  std::ofstream(d / "plain.xml") << head << "  <shape type=\"rectangle\"/>\n</scene>\n";
  auto r = run_lfsim({"render", (d / "plain.xml").string(), "-o", (d / "tex.png").string(), "-q"}, d);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  // The texture is named from an included file, relative to it.
  fs::create_directories(d / "parts");
  fs::copy_file(d / "tex.png", d / "parts" / "tex.png");
  std::ofstream(d / "parts" / "shape.xml")
      << "<scene version=\"3.0.0\"><shape type=\"rectangle\"><bsdf type=\"diffuse\"><texture type=\"bitmap\" "
         "name=\"reflectance\"><string name=\"filename\" value=\"tex.png\"/></texture></bsdf></shape></scene>\n";
  // Named .png so that the image writer would accept it as an output.
  std::ofstream(d / "scene.png") << head << "  <include filename=\"parts/shape.xml\"/>\n</scene>\n";
  expect_refused_onto({"render", (d / "scene.png").string(), "-o", (d / "parts" / "tex.png").string(), "-q"},
                      d / "parts" / "tex.png", d);
  expect_refused_onto({"render", (d / "scene.png").string(), "-o", (d / "scene.png").string(), "-q"},
                      d / "scene.png", d);
  // tex.png beside the scene is not the texture (that is parts/tex.png): it may be overwritten.
  r = run_lfsim({"render", (d / "scene.png").string(), "-o", (d / "tex.png").string(), "-q"}, d);
  EXPECT_EQ(r.exit_code, 0) << r.err;
}

TEST(HostileProbe, SimulateOutputOntoTheRigOrSceneIsRefused) {
  const ScratchDir dir("hostile_sim_out");
  const fs::path d = dir.path();
  std::ofstream(d / "scene.xml")
      << "<scene version=\"3.0.0\"><sensor type=\"perspective\"><film type=\"hdrfilm\"/></sensor>"
         "<shape type=\"rectangle\"/><emitter type=\"constant\"/></scene>\n";
  std::string rig = kTinyRig;
  rig.replace(rig.find("tagroom"), 7, "scene.xml");
  std::ofstream(d / "rig.yaml") << rig;
  for (const char* victim : {"rig.yaml", "scene.xml"}) {
    const std::string before = read_text(d / victim);
    const auto r = run_lfsim({"simulate", (d / "rig.yaml").string(), "-o", (d / victim).string(), "-q"}, d);
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find(victim), std::string::npos) << r.err;
    EXPECT_EQ(read_text(d / victim), before);
  }
}

TEST(HostileProbe, BlackLevelAtTheAdcMaximumIsRefusedInARig) {
  const ScratchDir dir("hostile_black_level");
  const fs::path d = dir.path();
  for (const char* level : {"4095", "5000"}) {
    std::ofstream(d / "rig.yaml") << kTinyRig << "sensor: {adc_bits: 12, black_level_dn: " << level << "}\n";
    const auto r = run_lfsim({"simulate", (d / "rig.yaml").string(), "-o", (d / "ds").string(), "-q"}, d);
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find("rig.yaml"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("black_level_dn"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("12-bit ADC"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(d / "ds"));
  }
}

TEST(HostileProbe, UnknownFamilyOptionNamesTheOptionAndTheKnownFamilies) {
  const ScratchDir dir("hostile_family");
  const fs::path ds = simulate_tiny(dir.path());
  const auto r = run_lfsim({"calibrate", ds.string(), "--family", "tag99h9", "-q"}, dir.path());
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("--family tag99h9: unknown AprilTag family"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("tag36h11, tag36h11b2, tag25h9"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(ds / "calibration.json"));
}

TEST(HostileProbe, MalformedShardManifestNamesFileAndKeyBeforeWriting) {
  const ScratchDir dir("hostile_shard");
  const fs::path d = dir.path();
  std::ofstream(d / "rig.yaml") << kTinyRig;
  for (const char* k : {"1/2", "2/2"}) {
    const std::string name = std::string("s") + k[0];
    const auto r = run_lfsim({"simulate", (d / "rig.yaml").string(), "-o", (d / name).string(), "--shard", k, "-q"}, d);
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  const Json good = read_json_file(d / "s2" / "shard.json");
  struct Case {
    const char* key;
    std::function<void(Json&)> edit;
  };
  const std::vector<Case> cases = {{"shard_count", [](Json& j) { j.erase("shard_count"); }},
                                   {"shard", [](Json& j) { j["shard"] = "two"; }},
                                   {"views", [](Json& j) { j["views"] = 3; }},
                                   {"log.views", [](Json& j) { j["log"].erase("views"); }},
                                   {"fingerprint", [](Json& j) { j["fingerprint"] = 5; }}};
  for (const Case& c : cases) {
    SCOPED_TRACE(c.key);
    Json j = good;
    c.edit(j);
    std::ofstream(d / "s2" / "shard.json") << j.dump(2);
    const auto r = run_lfsim({"merge", (d / "s1").string(), (d / "s2").string(), "-o", (d / "merged").string()}, d);
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find("shard.json: key '" + std::string(c.key) + "'"), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("json.exception"), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(d / "merged"));
  }
  std::ofstream(d / "s2" / "shard.json") << good.dump(2);
  const auto r = run_lfsim({"merge", (d / "s1").string(), (d / "s2").string(), "-o", (d / "merged").string(), "-q"}, d);
  EXPECT_EQ(r.exit_code, 0) << r.err;
}

// Failures found in set-up leave no output folder behind (no
// .lfsim-partial/state.json that a later run would have to resume).
TEST(HostileProbe, SimulateSetupFailuresWriteNothing) {
  const ScratchDir dir("hostile_sim_setup");
  const fs::path d = dir.path();
  struct Case {
    const char* what;
    std::string rig;
    std::vector<std::string> extra;
    const char* message;
  };
  std::string aov_rig = kTinyRig, big_rig = kTinyRig;
  aov_rig.replace(aov_rig.find("direct"), 6, "aov");
  big_rig.replace(big_rig.find("width: 64, height: 48"), 21, "width: 100000, height: 100000");
  const std::vector<Case> cases = {
      {"aov on the command line", kTinyRig, {"--integrator", "aov"}, "integrator 'aov'"},
      {"aov in the rig", aov_rig, {}, "writes 16 channels; simulate renders RGB images"},
      {"a 100000x100000 camera", big_rig, {}, "camera: 100000x100000 pixels x 3 channels, which would take 224 GiB"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.what);
    std::ofstream(d / "rig.yaml") << c.rig;
    std::vector<std::string> args = {"simulate", (d / "rig.yaml").string(), "-o", (d / "ds").string(), "-q"};
    args.insert(args.end(), c.extra.begin(), c.extra.end());
    auto r = run_lfsim(args, d);
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_NE(r.err.find("rig.yaml"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(d / "ds")) << "left behind";
    // Into an existing empty folder: it stays empty.
    fs::create_directories(d / "empty");
    args[3] = (d / "empty").string();
    r = run_lfsim(args, d);
    EXPECT_EQ(r.exit_code, 2) << r.err;
    EXPECT_TRUE(fs::is_empty(d / "empty"));
  }
}

}  // namespace
}  // namespace lfsim
