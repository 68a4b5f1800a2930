// `lfsim calibrate` on a dataset.json that contradicts its images: exit 2
// for a camera of another size than the images, exit 1 with the cause for a
// tag family the images do not show and for tag sizes in millimetres; exit 0
// on the unchanged dataset. A small rendered capture of the tag room.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>

#include "lfsim/core/json.h"
#include "run_lfsim.h"
#include "scratch_dir.h"

namespace lfsim {
namespace {

namespace fs = std::filesystem;
using test::run_lfsim;
using test::ScratchDir;

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

TEST(CalibrateContradictionsCli, ExitCodesAndCauses) {
  const ScratchDir dir("calcontra_cli");
  const fs::path ds = dir.path() / "ds";
  std::ofstream(dir.path() / "rig.yaml")
      << "scene: tagroom\n"
         "render: {spp: 4, integrator: direct, seed: 5}\n"
         "camera: {width: 640, height: 480, fx: 500, fy: 500}\n"
         "path: {type: grid, rows: 1, columns: 2, spacing: 0.2, centre: [0, 1.4, 1.2], target: [0, 1.0, -1.5],"
         " aim: target}\n";
  auto r = run_lfsim({"simulate", (dir.path() / "rig.yaml").string(), "-o", ds.string(), "-q"}, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Json original = read_json_file(ds / "dataset.json");

  r = run_lfsim({"calibrate", ds.string(), "--no-overlays"}, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_TRUE(contains(r.out, "calibrated 2 of 2 views")) << r.out;

  Json j = original;
  j["camera"]["width"] = 1280;
  j["camera"]["height"] = 960;
  write_json_file_atomic(ds / "dataset.json", j);
  r = run_lfsim({"calibrate", ds.string(), "--no-overlays"}, dir.path());
  EXPECT_EQ(r.exit_code, 2) << r.out << r.err;
  EXPECT_TRUE(contains(r.err, "dataset.json")) << r.err;
  EXPECT_TRUE(contains(r.err, "camera.width")) << r.err;
  EXPECT_TRUE(contains(r.err, "images/view_000.png")) << r.err;
  EXPECT_TRUE(contains(r.err, "640x480")) << r.err;

  r = run_lfsim({"calibrate", ds.string(), "--no-overlays", "--family", "tag25h9"}, dir.path());
  EXPECT_EQ(r.exit_code, 2) << "the size check comes before any work: " << r.err;

  write_json_file_atomic(ds / "dataset.json", original);
  r = run_lfsim({"calibrate", ds.string(), "--no-overlays", "--family", "tag25h9"}, dir.path());
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_TRUE(contains(r.err, "no tag25h9 tag of the marker map")) << r.err;
  EXPECT_TRUE(contains(r.err, "use --family tag36h11")) << r.err;
  EXPECT_FALSE(contains(r.out, "RMS 0.0000")) << r.out;

  j = original;
  for (Json& t : j["markers"]["tags"]) t["size"] = t["size"].get<double>() * 1000;
  write_json_file_atomic(ds / "dataset.json", j);
  r = run_lfsim({"calibrate", ds.string(), "--no-overlays"}, dir.path());
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_TRUE(contains(r.err, "no view is consistent")) << r.err;
  EXPECT_TRUE(contains(r.err, "sizes in millimetres?")) << r.err;
  const Json cal = read_json_file(ds / "calibration.json");
  for (const Json& v : cal["views"]) EXPECT_EQ(v["status"], "inconsistent") << v.dump();
}

}  // namespace
}  // namespace lfsim
