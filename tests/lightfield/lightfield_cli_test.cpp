// lfsim lightfield build|render|info through the command line: exactness at
// a captured pose, determinism, coverage, the memory refusal and malformed
// camera and slab files (exit 2 naming the file, nothing written).
#include <gtest/gtest.h>

#include <fstream>
#include <memory>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "lfsim/core/json.h"
#include "lfsim/lightfield/evaluate.h"
#include "run_lfsim.h"
#include "scratch_dir.h"
#include "shared_folder.h"

namespace fs = std::filesystem;

namespace lfsim::test {
namespace {

void spit(const fs::path& p, const std::string& s) { std::ofstream(p, std::ios::binary) << s; }

std::string slurp(const fs::path& p) { return read_text(p); }

class LightfieldCli : public ::testing::Test {
 protected:
  // The 3x3 capture and its slab, made once for all of the suite's test
  // processes (ctest runs each test in its own) in a shared folder
  // (tests/common/shared_folder.h) that the tests only read; what they
  // write goes to root_.
  static void SetUpTestSuite() {
    scratch_ = std::make_unique<ScratchDir>("lightfield_cli");
    root_ = scratch_->path();
    const std::string rig = R"(# 3x3 at 2 cm in the tag room
scene: tagroom
render: {spp: 2, integrator: direct, seed: 1}
camera: {width: 160, height: 120, fx: 150, fy: 150}
path: {type: grid, rows: 3, columns: 3, spacing: 0.02, centre: [0, 1.45, 1.35], target: [0, 0.95, -0.6], up: [0, 1, 0]}
)";
    shared_ = shared_folder("lightfield_cli",
                            "lfsim simulate rig.yaml -o ds -q; lfsim lightfield build ds --poses truth -o grid.slab -q\n" + rig,
                            [&](const fs::path& d) {
                              fs::create_directories(d);
                              spit(d / "rig.yaml", rig);
                              const LfsimRun sim = run_lfsim({"simulate", (d / "rig.yaml").string(), "-o", (d / "ds").string(), "-q"},
                                                             d / "logs_sim");
                              EXPECT_EQ(sim.exit_code, 0) << sim.err;
                              if (sim.exit_code != 0) return false;
                              const LfsimRun b = run_lfsim({"lightfield", "build", (d / "ds").string(), "--poses", "truth", "-o",
                                                            (d / "grid.slab").string(), "-q"},
                                                           d / "logs_build");
                              EXPECT_EQ(b.exit_code, 0) << b.err;
                              return b.exit_code == 0;
                            });
    // The camera file of view_004 (the centre) at its exact pose.
    const Json truth = read_json_file(shared_ / "ds" / "truth.json");
    const Json ds = read_json_file(shared_ / "ds" / "dataset.json");
    centre_pose_ = truth["views"][4]["T_world_cam"];
    camera_ = ds["camera"];
    write_camera(root_ / "centre.json", camera_, centre_pose_);
  }
  static void TearDownTestSuite() { scratch_.reset(); }

  static fs::path slab() { return shared_ / "grid.slab"; }
  static void write_camera(const fs::path& p, const Json& camera, const Json& pose) {
    spit(p, Json{{"format", "lfsim-camera"}, {"version", 1}, {"camera", camera}, {"T_world_cam", pose}}.dump());
  }
  LfsimRun run(const std::vector<std::string>& args, const std::string& name) { return run_lfsim(args, root_ / ("logs_" + name)); }

  static inline std::unique_ptr<ScratchDir> scratch_;
  static inline fs::path root_;    // this process's scratch folder
  static inline fs::path shared_;  // ds/ and grid.slab, shared
  static inline Json centre_pose_, camera_;
};

// lightfield::psnr (tested against hand-derived values in evaluate_test.cpp).
double psnr(const fs::path& a, const fs::path& b) {
  return lightfield::psnr(lightfield::read_srgb8(a, "srgb"), lightfield::read_srgb8(b, "srgb"));
}

TEST_F(LightfieldCli, CapturedPoseIsReproducedAndRendersAreDeterministic) {
  const cv::Mat captured = cv::imread((shared_ / "ds" / "images" / "view_004.png").string());
  for (const char* m : {"nearest", "quadrilinear"}) {
    const fs::path out1 = root_ / (std::string(m) + "_t1.png"), out2 = root_ / (std::string(m) + "_t2.png");
    ASSERT_EQ(run({"lightfield", "render", slab().string(), "-o", out1.string(), "--camera", (root_ / "centre.json").string(),
                   "--method", m, "-t", "1"}, std::string(m) + "1").exit_code, 0);
    const LfsimRun r = run({"lightfield", "render", slab().string(), "-o", out2.string(), "--camera",
                            (root_ / "centre.json").string(), "--method", m, "-t", "2"}, std::string(m) + "2");
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find("0 pixels (0.00 %) not covered"), std::string::npos) << r.out;
    EXPECT_EQ(slurp(out1), slurp(out2)) << m << ": thread count changed the image";
    const cv::Mat img = cv::imread(out1.string());
    if (std::string(m) == "nearest")
      EXPECT_EQ(cv::norm(img, captured, cv::NORM_INF), 0) << "nearest is bit-exact at a captured pose";
    else
      EXPECT_GE(psnr(out1, shared_ / "ds" / "images" / "view_004.png"), 50.0);
  }
}

TEST_F(LightfieldCli, BuildIsByteIdenticalAcrossThreadCounts) {
  const fs::path a = root_ / "t1.slab", b = root_ / "t2.slab";
  ASSERT_EQ(run({"lightfield", "build", (shared_ / "ds").string(), "--poses", "truth", "-o", a.string(), "-q", "-t", "1"}, "b1").exit_code, 0);
  ASSERT_EQ(run({"lightfield", "build", (shared_ / "ds").string(), "--poses", "truth", "-o", b.string(), "-q", "-t", "2"}, "b2").exit_code, 0);
  EXPECT_EQ(slurp(a), slurp(b));
}

TEST_F(LightfieldCli, UncoveredPixelsAreFilledAndMarked) {
  // A camera 0.5 m to the side, turned 20 degrees: part of its view lies
  // outside every captured image.
  Json pose = centre_pose_;
  Mat4 T = mat4_from_json(pose, "pose");
  const Eigen::Matrix3d R = Eigen::AngleAxisd(0.35, Eigen::Vector3d::UnitY()).toRotationMatrix();
  T.topLeftCorner<3, 3>() = T.topLeftCorner<3, 3>() * R;
  T(0, 3) += 0.5;
  write_camera(root_ / "side.json", camera_, to_json(T));
  const fs::path img = root_ / "side.png", cov = root_ / "side_coverage.png";
  const LfsimRun r = run({"lightfield", "render", slab().string(), "-o", img.string(), "--camera", (root_ / "side.json").string(),
                          "--coverage", cov.string()}, "side");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("filled from the nearest data"), std::string::npos) << r.out;
  const cv::Mat mask = cv::imread(cov.string(), cv::IMREAD_GRAYSCALE), out = cv::imread(img.string());
  ASSERT_FALSE(mask.empty());
  const int uncovered = static_cast<int>(mask.total()) - cv::countNonZero(mask);
  EXPECT_GT(uncovered, 0);
  // Filled, not black: the uncovered pixels carry data.
  cv::Mat grey;
  cv::cvtColor(out, grey, cv::COLOR_BGR2GRAY);
  EXPECT_GT(cv::mean(grey, mask == 0)[0], 5.0);
}

TEST_F(LightfieldCli, InfoDescribesTheSlab) {
  const LfsimRun r = run({"lightfield", "info", slab().string()}, "info");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("3x3 grid"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("poses truth"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("focal plane:"), std::string::npos) << r.out;
  const LfsimRun j = run({"lightfield", "info", slab().string(), "--json"}, "info_json");
  ASSERT_EQ(j.exit_code, 0);
  const Json info = Json::parse(j.out);
  EXPECT_EQ(info["views"]["count"], 9);
  // The grid's centres are exactly planar: 0 off the plane.
  EXPECT_LT(info["views"]["off_plane_max_m"].get<double>(), 1e-12);
}

TEST_F(LightfieldCli, MemoryLimitRefusesBeforeWriting) {
  const fs::path out = root_ / "big.slab";
  const LfsimRun r = run({"lightfield", "build", (shared_ / "ds").string(), "--poses", "truth", "-o", out.string(),
                          "--max-memory", "0.0001"}, "memory");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("needs"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--max-memory"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(fs::exists(out.string() + ".partial"));
}

TEST_F(LightfieldCli, MalformedCameraFilesAreRefused) {
  const std::string cam = camera_.dump(), pose = centre_pose_.dump();
  struct Case {
    const char* name;
    std::string text;
    const char* expect;
  };
  Json bad_size = camera_;
  bad_size["width"] = 0;
  Json bad_fx = camera_;
  bad_fx["fx"] = -3;
  Json scaled = centre_pose_;
  scaled[0][0] = 2.0;
  const std::vector<Case> cases = {
      {"not_json", "{\"format\": ", "invalid JSON"},
      {"wrong_format", R"({"format": "lfsim-dataset", "version": 1})", "format"},
      {"wrong_version", R"({"format": "lfsim-camera", "version": 7})", "version"},
      {"no_camera", R"({"format": "lfsim-camera", "version": 1, "T_world_cam": )" + pose + "}", "camera"},
      {"no_pose", R"({"format": "lfsim-camera", "version": 1, "camera": )" + cam + "}", "T_world_cam"},
      {"zero_width", R"({"format": "lfsim-camera", "version": 1, "camera": )" + bad_size.dump() + ", \"T_world_cam\": " + pose + "}", "width"},
      {"negative_fx", R"({"format": "lfsim-camera", "version": 1, "camera": )" + bad_fx.dump() + ", \"T_world_cam\": " + pose + "}", "fx"},
      {"not_rigid", R"({"format": "lfsim-camera", "version": 1, "camera": )" + cam + ", \"T_world_cam\": " + scaled.dump() + "}", "T_world_cam"},
      {"empty_list", R"({"format": "lfsim-camera", "version": 1, "views": []})", "views"},
      {"both_forms", R"({"format": "lfsim-camera", "version": 1, "views": [], "camera": )" + cam + "}", "not both"},
      {"slash_name", R"({"format": "lfsim-camera", "version": 1, "views": [{"name": "../x", "camera": )" + cam + ", \"T_world_cam\": " + pose + "}]}", "name"},
      {"duplicate_names", R"({"format": "lfsim-camera", "version": 1, "views": [{"name": "a", "camera": )" + cam + ", \"T_world_cam\": " + pose +
                              R"(}, {"name": "a", "camera": )" + cam + ", \"T_world_cam\": " + pose + "}]}", "repeats"},
  };
  for (const Case& c : cases) {
    const fs::path file = root_ / (std::string("bad_") + c.name + ".json");
    spit(file, c.text);
    const fs::path out = root_ / (std::string("bad_") + c.name + "_out");
    const fs::path img = out.string() + ".png";
    const LfsimRun r = run({"lightfield", "render", slab().string(), "-o", c.text.find("views") != std::string::npos ? out.string() : img.string(),
                            "--camera", file.string()}, c.name);
    EXPECT_EQ(r.exit_code, 2) << c.name << "\n" << r.err;
    EXPECT_NE(r.err.find(file.filename().string()), std::string::npos) << c.name << ": " << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << c.name << ": " << r.err;
    EXPECT_FALSE(fs::exists(img)) << c.name;
    EXPECT_FALSE(fs::exists(out)) << c.name;
  }
}

TEST_F(LightfieldCli, MalformedSlabsAndOptionsAreRefused) {
  const std::string bytes = slurp(slab());
  const std::string header_start = bytes.substr(0, 16);
  struct Case {
    const char* name;
    std::string content;
    const char* expect;
  };
  std::string wrong_format = bytes;
  wrong_format.replace(wrong_format.find("lfsim-slab"), 10, "lfsim-slib");
  std::string bad_json = bytes;
  bad_json[16] = '[';
  std::string bad_depth = bytes;
  const auto at = bad_depth.find("\"focal_depth\":");
  bad_depth.replace(at, 15, "\"focal_depth\":-");
  const std::vector<Case> cases = {
      {"empty", "", "shorter than"},
      {"png", "\x89PNG\r\n\x1a\n" + std::string(64, '\0'), "magic"},
      {"truncated", bytes.substr(0, bytes.size() / 2), "truncated"},
      {"header_only", bytes.substr(0, 200), "runs past the end"},
      {"wrong_format", wrong_format, "format"},
      {"bad_json", bad_json, "JSON"},
      {"negative_focal_depth", bad_depth, "focal_depth"},
  };
  for (const Case& c : cases) {
    const fs::path file = root_ / (std::string("bad_") + c.name + ".slab");
    spit(file, c.content);
    const fs::path img = root_ / (std::string("bad_slab_") + c.name + ".png");
    const LfsimRun r = run({"lightfield", "render", file.string(), "-o", img.string(), "--camera", (root_ / "centre.json").string()}, c.name);
    EXPECT_EQ(r.exit_code, 2) << c.name << "\n" << r.err;
    EXPECT_NE(r.err.find(file.filename().string()), std::string::npos) << c.name << ": " << r.err;
    EXPECT_NE(r.err.find(c.expect), std::string::npos) << c.name << ": " << r.err;
    EXPECT_FALSE(fs::exists(img)) << c.name;
    const LfsimRun i = run({"lightfield", "info", file.string()}, std::string(c.name) + "_info");
    EXPECT_EQ(i.exit_code, 2) << c.name;
  }
  const fs::path img = root_ / "bad_method.png";
  const LfsimRun m = run({"lightfield", "render", slab().string(), "-o", img.string(), "--camera", (root_ / "centre.json").string(),
                          "--method", "bicubic"}, "bad_method");
  EXPECT_EQ(m.exit_code, 2);
  EXPECT_NE(m.err.find("expected one of"), std::string::npos) << m.err;
  EXPECT_FALSE(fs::exists(img));
  const LfsimRun d = run({"lightfield", "build", (root_ / "nowhere").string(), "-o", (root_ / "x.slab").string()}, "no_input");
  EXPECT_EQ(d.exit_code, 2);
  EXPECT_NE(d.err.find("nowhere"), std::string::npos) << d.err;
}

}  // namespace
}  // namespace lfsim::test
