// `lfsim verify --poses / --detections` end to end on a small simulated
// capture (6 views of 400x300, direct lighting, 2 spp): lfsim's own TUM and
// COLMAP exports judged as another tracker's output, a trajectory scaled by
// a known factor (Sim(3) recovers it, SE(3) leaves an error computed here
// from truth.json), EuRoC timestamps with an offset and a tolerance, truth's
// corners as another detector's in either pixel convention, and bad input.
#include <cmath>
#include <cstdio>
#include <fstream>
#include <memory>

#include <gtest/gtest.h>

#include "lfsim/core/json.h"
#include "lfsim/formats/calibration.h"
#include "lfsim/formats/truth.h"
#include "run_lfsim.h"
#include "scratch_dir.h"

namespace lfsim {
namespace {

namespace fs = std::filesystem;
using test::run_lfsim;
using test::ScratchDir;

std::string num(double x) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}

class VerifyExternalCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = std::make_unique<ScratchDir>("verify_external");
    std::ofstream(dir_->path() / "rig.yaml")
        << "scene: tagroom\n"
           "render: {spp: 2, integrator: direct, seed: 5}\n"
           "camera: {width: 400, height: 300, fx: 310, fy: 310}\n"
           "path: {type: grid, rows: 2, columns: 3, spacing: 0.15, centre: [0, 1.4, 1.2], target: [0, 1.0, -1.5],"
           " aim: target}\n";
    const auto r = run_lfsim({"simulate", (dir_->path() / "rig.yaml").string(), "-o", ds().string(), "-q", "--export",
                              "colmap", "--export", "tum"},
                             dir_->path());
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  static void TearDownTestSuite() { dir_.reset(); }
  static fs::path ds() { return dir_->path() / "ds"; }
  static formats::Truth truth() { return formats::read_truth(ds()).value(); }
  // verify DATASET ARGS -o <dir>/<out>; the verification.json (null when absent).
  static test::LfsimRun verify(const std::vector<std::string>& args, const std::string& out, Json* v = nullptr) {
    std::vector<std::string> a = {"verify", ds().string(), "-o", (dir_->path() / out).string()};
    a.insert(a.end(), args.begin(), args.end());
    const test::LfsimRun r = run_lfsim(a, dir_->path() / ("logs_" + out));
    if (v) *v = fs::exists(dir_->path() / out / "verification.json")
                    ? read_json_file(dir_->path() / out / "verification.json") : Json(nullptr);
    return r;
  }
  static fs::path write(const std::string& name, const std::string& text) {
    return dir_->write(name, text);
  }
  static std::unique_ptr<ScratchDir> dir_;
};
std::unique_ptr<ScratchDir> VerifyExternalCli::dir_;

TEST_F(VerifyExternalCli, LfsimsOwnTumAndColmapExportsPassWithNoError) {
  Json v;
  auto r = verify({"--poses", (ds() / "export" / "trajectory.tum").string()}, "tum", &v);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NE(r.out.find("ATE (mm)"), std::string::npos) << r.out;
  const Json& t = v["trajectory"];
  EXPECT_EQ(t["format"], "tum");
  EXPECT_EQ(t["matched"], 6);
  EXPECT_LT(t["ate_translation_m"]["rmse"].get<double>(), 1e-9);
  EXPECT_EQ(t["rpe"]["translation_m"]["count"], 5);
  EXPECT_EQ(v["poses"]["without_pose"], 0);
  EXPECT_EQ(v["detection"]["eligible"], 0);  // not judged: no detections given

  r = verify({"--poses", (ds() / "export" / "colmap" / "images.txt").string(), "--align", "none"}, "colmap", &v);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_EQ(v["trajectory"]["format"], "colmap");
  EXPECT_EQ(v["trajectory"]["matched"], 6);
  EXPECT_LT(v["trajectory"]["ate_translation_m"]["max"].get<double>(), 1e-9);
  EXPECT_LT(v["poses"]["rotation_deg"]["max"].get<double>(), 1e-6);
}

TEST_F(VerifyExternalCli, Sim3RecoversAHalfScaleTrajectoryAndSe3LeavesTheComputedError) {
  // The estimate in another frame at half the scale: c_est = R0^T (c - t0) / 2.
  const formats::Truth tr = truth();
  const Mat3 R0 = Eigen::AngleAxisd(0.4, Vec3(1, -2, 0.5).normalized()).toRotationMatrix();
  const Vec3 t0(2, -1, 0.3);
  std::string tum = "# timestamp tx ty tz qx qy qz qw\n";
  Vec3 centroid = Vec3::Zero();
  for (const formats::TruthView& view : tr.views) centroid += view.T_world_cam.translation() / tr.views.size();
  double sum2 = 0;
  for (const formats::TruthView& view : tr.views) {
    const Vec3 c = R0.transpose() * (view.T_world_cam.translation() - t0) / 2;
    const Eigen::Quaterniond q(R0.transpose() * view.T_world_cam.linear());
    tum += num(*view.time_s) + " " + num(c.x()) + " " + num(c.y()) + " " + num(c.z()) + " " + num(q.x()) + " " +
           num(q.y()) + " " + num(q.z()) + " " + num(q.w()) + "\n";
    sum2 += (view.T_world_cam.translation() - centroid).squaredNorm();
  }
  const fs::path f = write("half.tum", tum);
  Json v;
  auto r = verify({"--poses", f.string(), "--align", "sim3"}, "sim3", &v);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_NEAR(v["trajectory"]["scale"].get<double>(), 2.0, 1e-9);
  EXPECT_LT(v["trajectory"]["ate_translation_m"]["rmse"].get<double>(), 1e-9);
  EXPECT_LT(v["trajectory"]["ate_rotation_deg"]["max"].get<double>(), 1e-6);

  // SE(3): each centre is left half its distance from the centroid off.
  r = verify({"--poses", f.string(), "--align", "se3"}, "se3", &v);
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;  // beyond translation_mm_max
  const double expected_rmse = std::sqrt(sum2 / tr.views.size()) / 2;
  EXPECT_GT(expected_rmse, 0.05);
  EXPECT_NEAR(v["trajectory"]["ate_translation_m"]["rmse"].get<double>(), expected_rmse, 1e-9);
  EXPECT_EQ(v["trajectory"]["scale"].get<double>(), 1.0);
  // The per-view errors are the aligned ones: the same distances.
  EXPECT_NEAR(v["poses"]["translation_mm"]["max"].get<double>(),
              v["trajectory"]["ate_translation_m"]["max"].get<double>() * 1e3, 1e-6);
}

TEST_F(VerifyExternalCli, EurocTimestampsMatchWithAnOffsetAndWithinTheTolerance) {
  // Nanoseconds from another epoch (+1000 s), each 4 ms late.
  std::string csv = "#timestamp [ns],p_RS_R_x [m],p_RS_R_y [m],p_RS_R_z [m],q_RS_w [],q_RS_x [],q_RS_y [],q_RS_z []\n";
  for (const formats::TruthView& view : truth().views) {
    const Vec3 c = view.T_world_cam.translation();
    const Eigen::Quaterniond q(view.T_world_cam.linear());
    csv += std::to_string(static_cast<long long>(std::llround((*view.time_s + 1000.004) * 1e9))) + "," + num(c.x()) +
           "," + num(c.y()) + "," + num(c.z()) + "," + num(q.w()) + "," + num(q.x()) + "," + num(q.y()) + "," +
           num(q.z()) + "\n";
  }
  const fs::path f = write("gt.csv", csv);
  Json v;
  auto r = verify({"--poses", f.string(), "--time-offset", "-1000"}, "euroc", &v);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_EQ(v["trajectory"]["format"], "euroc");
  EXPECT_EQ(v["trajectory"]["matched"], 6);
  EXPECT_LT(v["trajectory"]["ate_translation_m"]["max"].get<double>(), 1e-6);
  // 4 ms is beyond a 1 ms tolerance: nothing matches, exit 2, and it says why.
  r = verify({"--poses", f.string(), "--time-offset", "-1000", "--time-tolerance", "0.001"}, "euroc_tight", &v);
  EXPECT_EQ(r.exit_code, 2) << r.out << r.err;
  EXPECT_NE(r.err.find("gt.csv: no pose within 0.001 s"), std::string::npos) << r.err;
  EXPECT_TRUE(v.is_null());
  // Without the offset: nothing matches either.
  r = verify({"--poses", f.string()}, "euroc_no_offset", &v);
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("--time-offset"), std::string::npos) << r.err;
}

TEST_F(VerifyExternalCli, TruthCornersAsAnotherDetectorsInEitherPixelConvention) {
  // Every observation with four projected corners, written at +0.5 px.
  std::string csv = "view,tag,x0,y0,x1,y1,x2,y2,x3,y3\n";
  int rows = 0;
  for (const formats::TruthObservation& o : truth().observations) {
    if (o.facet >= 0 || !o.corners_px[0] || !o.corners_px[1] || !o.corners_px[2] || !o.corners_px[3]) continue;
    csv += "images/" + o.view + ".png," + std::to_string(o.tag);
    for (int k = 0; k < 4; ++k) csv += "," + num(o.corners_px[k]->x() + 0.5) + "," + num(o.corners_px[k]->y() + 0.5);
    csv += "\n";
    ++rows;
  }
  ASSERT_GT(rows, 6);
  const fs::path f = write("corners.csv", csv);
  Json v;
  auto r = verify({"--detections", f.string(), "--pixel-convention", "plus-half"}, "det_half", &v);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;
  const Json& d = v["detection"];
  EXPECT_GT(d["eligible"].get<int>(), 0);
  EXPECT_EQ(d["recall"].get<double>(), 1.0);
  EXPECT_EQ(d["false_detections"], 0);
  EXPECT_LT(d["corner_error_px"]["refined_median"].get<double>(), 1e-9);
  EXPECT_EQ(v["external_detections"]["detections"], rows);
  EXPECT_EQ(v["external_detections"]["pixel_convention"], "plus-half");
  EXPECT_EQ(r.out.find("rotation error"), std::string::npos) << r.out;  // poses not judged
  // Read as OpenCV's convention the corners are (0.5, 0.5) off: sqrt(0.5) px.
  r = verify({"--detections", f.string()}, "det_cv", &v);
  EXPECT_NEAR(v["detection"]["corner_error_px"]["refined_median"].get<double>(), std::sqrt(0.5), 1e-9) << r.out;
}

TEST_F(VerifyExternalCli, OwnCalibrationJsonKeepsVerifysJudgementAndAddsTheTrajectory) {
  // A calibration.json with the true poses but view 4's centre 20 mm off
  // along x, and no detections.
  const formats::Truth tr = truth();
  formats::Calibration cal;
  cal.camera.model = tr.camera;
  cal.solver.status = formats::Status::kOk;
  cal.solver.rms_px = 0.1;
  for (const formats::TruthView& view : tr.views) {
    formats::ViewEstimate e;
    e.name = view.name;
    e.T_world_cam = view.T_world_cam;
    e.status = formats::Status::kOk;
    e.rms_px = 0.1;
    cal.views.push_back(e);
  }
  cal.views[4].T_world_cam->translation().x() += 0.02;
  const fs::path f = dir_->path() / "mine" / "calibration.json";
  formats::write_calibration(f, cal);
  Json v;
  const auto r = verify({"--poses", f.string(), "--align", "none"}, "own", &v);
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;  // it has no detections: recall 0 fails, as for any calibration
  EXPECT_EQ(v["trajectory"]["format"], "lfsim");
  EXPECT_EQ(v["trajectory"]["matched"], 6);
  EXPECT_NEAR(v["poses"]["translation_mm"]["max"].get<double>(), 20.0, 1e-6);
  EXPECT_NEAR(v["trajectory"]["ate_translation_m"]["max"].get<double>(), 0.02, 1e-9);
  EXPECT_NEAR(v["trajectory"]["ate_translation_m"]["rmse"].get<double>(), 0.02 / std::sqrt(6.0), 1e-9);
  ASSERT_EQ(v["failures"].size(), 2u) << v["failures"].dump();
  EXPECT_NE(v["failures"][0].get<std::string>().find("translation_mm_max"), std::string::npos);
  EXPECT_NE(v["failures"][1].get<std::string>().find("recall_min"), std::string::npos);
}

TEST_F(VerifyExternalCli, BadInputNamesTheFileAndLineExitsTwoAndWritesNothing) {
  const fs::path bad = write("bad.tum", "# t x y z qx qy qz qw\n0 0 0 0 0 0 0 1\n0.1 0 0 0 0 0 1\n");
  Json v;
  auto r = verify({"--poses", bad.string()}, "bad", &v);
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("bad.tum:3"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("expected 8 numbers"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir_->path() / "bad"));
  r = verify({"--poses", bad.string(), "--align", "affine"}, "bad_align");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--align"), std::string::npos) << r.err;
  const fs::path det = write("bad.csv", "view_000,1,0,0,0,0,0,0,0,0\nno_such_view,1,0,0,0,0,0,0,0,0\n");
  r = verify({"--detections", det.string()}, "bad_det");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("bad.csv:2"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("no_such_view"), std::string::npos) << r.err;

  // The same tag in the same view twice: refused at the second (a view's
  // name and its image file are one view), in CSV by line, in JSON by key path.
  const std::string corners = "10,10,20,10,20,20,10,20";
  const fs::path dup = write("dup.csv", "view,tag,x0,y0,x1,y1,x2,y2,x3,y3\nview_000,1," + corners + "\nview_000,2," +
                                            corners + "\nimages/view_000.png,1," + corners + "\n");
  r = verify({"--detections", dup.string()}, "dup_det");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(dup.string() + ":4: tag 1 in view 'images/view_000.png' (view 'view_000') is detected a "
                       "second time (first at " + dup.string() + ":2); expected at most one detection of a tag in a view"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(dir_->path() / "dup_det"));
  const std::string c = "[[10, 10], [20, 10], [20, 20], [10, 20]]";
  const fs::path dup_json = write("dup.json", R"({"format": "lfsim-detections", "version": 1, "detections": [)"
                                              R"({"view": "view_001", "tag": 5, "corners_px": )" + c + "}, " +
                                              R"({"view": "view_002", "tag": 5, "corners_px": )" + c + "}, " +
                                              R"({"view": "view_001", "tag": 5, "corners_px": )" + c + "}]}");
  r = verify({"--detections", dup_json.string()}, "dup_json");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find(dup_json.string() + ": detections[2]: tag 5 in view 'view_001' is detected a second time "
                       "(first at " + dup_json.string() + ": detections[0])"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(dir_->path() / "dup_json"));

  // Views taken at one time (an array capture) cannot be matched by timestamp.
  const fs::path arr = dir_->path() / "array";
  fs::create_directories(arr);
  fs::copy_file(ds() / "dataset.json", arr / "dataset.json");
  Json t = read_json_file(ds() / "truth.json");
  for (Json& view : t["views"]) view["time_s"] = 0.0;
  std::ofstream(arr / "truth.json") << t.dump(2);
  r = run_lfsim({"verify", arr.string(), "--poses", (ds() / "export" / "trajectory.tum").string()}, arr / "logs");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("share times"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(arr / "verification.json"));
}

// Options that only make sense with another (a format without --poses, a
// pixel convention without --detections) and unknown units are refused
// before anything is read (so no dataset is needed), each naming the option
// as the command line spells it (the Python module spells them name=value:
// tests/python).
TEST(VerifyExternalOptions, OptionsWithoutTheirFileAreRefusedNamingBoth) {
  const ScratchDir dir("verify_external_options");
  struct Case {
    std::vector<std::string> args;
    std::string message;
  };
  const std::vector<Case> cases = {
      {{"--format", "tum"}, "--format tum: expected --poses FILE with it"},
      {{"--pixel-convention", "plus-half"}, "--pixel-convention plus-half: expected --detections FILE with it"},
      {{"--corner-order", "aruco"}, "--corner-order aruco: expected --detections FILE with it"},
      {{"--rpe-unit", "km"}, "--rpe-unit km: expected frames or m"},
  };
  for (std::size_t k = 0; k < cases.size(); ++k) {
    const fs::path out = dir.path() / ("out_" + std::to_string(k));
    std::vector<std::string> args = {"verify", (dir.path() / "ds").string(), "-o", out.string()};
    args.insert(args.end(), cases[k].args.begin(), cases[k].args.end());
    const test::LfsimRun r = run_lfsim(args, dir.path() / ("logs_" + std::to_string(k)));
    EXPECT_EQ(r.exit_code, 2) << cases[k].message;
    EXPECT_NE(r.err.find(cases[k].message), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out));
  }
}

}  // namespace
}  // namespace lfsim
