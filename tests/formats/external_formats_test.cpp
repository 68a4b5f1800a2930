// Readers of other programs' poses and detections (formats/external.h), each
// on a small file written here by hand from the format's definition, and
// their refusals, which name the file and the line.
#include <cmath>

#include <gtest/gtest.h>

#include "lfsim/formats/external.h"
#include "lfsim/formats/verification.h"
#include "test_util.h"

namespace lfsim::formats {
namespace {

namespace fs = std::filesystem;
using test::input_error;

fs::path write(const fs::path& dir, const std::string& name, const std::string& text) {
  const fs::path p = dir / name;
  std::ofstream(p) << text;
  return p;
}

// 90 deg about z: q = (w, x, y, z) = (cos 45, 0, 0, sin 45); maps x to y.
const double kC = std::sqrt(0.5);

TEST(ExternalFormats, TumTrajectoryIsCameraToWorldWithTheQuaternionLast) {
  const fs::path dir = test::scratch("ext_tum");
  const fs::path f = write(dir, "traj.txt",
                           "# timestamp tx ty tz qx qy qz qw\n"
                           "1.5 1 2 3 0 0 " + std::to_string(kC) + " " + std::to_string(kC) + "\n"
                           "\n"
                           "1.6 4 5 6 0 0 0 1\n");
  const std::vector<StampedPose> p = read_tum_trajectory(f);
  ASSERT_EQ(p.size(), 2u);
  EXPECT_EQ(p[0].time_s, 1.5);
  EXPECT_EQ(p[0].line, 2);
  EXPECT_LT((p[0].T_world_cam.translation() - Vec3(1, 2, 3)).norm(), 1e-15);
  // The camera's x axis points along the world's y.
  EXPECT_LT((p[0].T_world_cam.linear() * Vec3::UnitX() - Vec3::UnitY()).norm(), 1e-6);
  EXPECT_EQ(p[1].line, 4);
  std::string how;
  EXPECT_EQ(guess_pose_format(f, &how), PoseFormat::kTum);
  EXPECT_NE(how.find("TUM"), std::string::npos) << how;

  const std::string e1 = input_error([&] { read_tum_trajectory(write(dir, "a.txt", "0 0 0 0 0 0 0 1\n1 2 3\n")); });
  EXPECT_NE(e1.find("a.txt:2"), std::string::npos) << e1;
  EXPECT_NE(e1.find("expected 8 numbers"), std::string::npos) << e1;
  const std::string e2 = input_error([&] { read_tum_trajectory(write(dir, "b.txt", "0 0 0 0 0 0 0 2\n")); });
  EXPECT_NE(e2.find("b.txt:1"), std::string::npos) << e2;
  EXPECT_NE(e2.find("unit quaternion"), std::string::npos) << e2;
  const std::string e3 = input_error([&] { read_tum_trajectory(write(dir, "c.txt", "1 0 0 0 0 0 0 1\n0.5 0 0 0 0 0 0 1\n")); });
  EXPECT_NE(e3.find("c.txt:2"), std::string::npos) << e3;
  EXPECT_NE(e3.find("increasing"), std::string::npos) << e3;
  const std::string e4 = input_error([&] { read_tum_trajectory(write(dir, "d.txt", "0 0 x 0 0 0 0 1\n")); });
  EXPECT_NE(e4.find("d.txt:1"), std::string::npos) << e4;
  EXPECT_NE(e4.find("ty"), std::string::npos) << e4;
}

TEST(ExternalFormats, EurocCsvHasNanosecondsAndTheQuaternionWFirst) {
  const fs::path dir = test::scratch("ext_euroc");
  // state_groundtruth_estimate0/data.csv: 17 columns (pose, velocity, biases).
  const std::string header =
      "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z [], "
      "v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], b_w_RS_S_y [rad s^-1], "
      "b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], b_a_RS_S_z [m s^-2]\n";
  const std::string c = std::to_string(kC);
  const fs::path f = write(dir, "data.csv",
                           header + "1403636579758555392,4.688,-1.786,0.783," + c + ",0,0," + c +
                               ",0,0,0,0,0,0,0,0,0\n"
                               "1403636579763555584, 4.7, -1.8, 0.8, 1, 0, 0, 0, 0,0,0, 0,0,0, 0,0,0\n");
  const std::vector<StampedPose> p = read_euroc_trajectory(f);
  ASSERT_EQ(p.size(), 2u);
  EXPECT_NEAR(p[0].time_s, 1403636579.758555392, 1e-6);
  EXPECT_NEAR(p[1].time_s - p[0].time_s, 0.005000192, 1e-6);
  EXPECT_LT((p[0].T_world_cam.translation() - Vec3(4.688, -1.786, 0.783)).norm(), 1e-12);
  EXPECT_LT((p[0].T_world_cam.linear() * Vec3::UnitX() - Vec3::UnitY()).norm(), 1e-6);
  std::string how;
  EXPECT_EQ(guess_pose_format(f, &how), PoseFormat::kEuroc);
  // Without the header: by the first data line's comma-separated fields.
  const fs::path bare = write(dir, "bare.csv", "5,0,0,0,1,0,0,0\n");
  EXPECT_EQ(guess_pose_format(bare, nullptr), PoseFormat::kEuroc);
  EXPECT_EQ(read_euroc_trajectory(bare)[0].time_s, 5e-9);

  const std::string e1 = input_error([&] { read_euroc_trajectory(write(dir, "a.csv", "1.5,0,0,0,1,0,0,0\n")); });
  EXPECT_NE(e1.find("a.csv:1"), std::string::npos) << e1;
  EXPECT_NE(e1.find("nanoseconds"), std::string::npos) << e1;
  const std::string e2 = input_error([&] { read_euroc_trajectory(write(dir, "b.csv", "1,0,0,0,1,0,0,0\n2,0,0,0,1,0,0,0,9\n")); });
  EXPECT_NE(e2.find("b.csv:2"), std::string::npos) << e2;
  EXPECT_NE(e2.find("same number"), std::string::npos) << e2;
}

TEST(ExternalFormats, ColmapImagesAreWorldToCameraAndNamedByFile) {
  const fs::path dir = test::scratch("ext_colmap");
  // cam_from_world: R = 90 deg about z, t = (1, 0, 0). The camera centre is
  // -R^T t = (0, 1, 0) and T_world_cam's rotation is R^T.
  const std::string c = std::to_string(kC);
  const fs::path f = write(dir, "images.txt",
                           "# Image list with two lines of data per image:\n"
                           "1 " + c + " 0 0 " + c + " 1 0 0 1 view 000.png\n"
                           "10.5 20.5 -1\n"
                           "2 1 0 0 0 0 0 0 1 view_001.png\n"
                           "\n");
  const std::vector<NamedPose> p = read_colmap_images(f);
  ASSERT_EQ(p.size(), 2u);
  EXPECT_EQ(p[0].name, "view 000.png");
  EXPECT_LT((p[0].T_world_cam.translation() - Vec3(0, 1, 0)).norm(), 1e-6);
  EXPECT_LT((p[0].T_world_cam.linear() * Vec3::UnitY() - Vec3::UnitX()).norm(), 1e-6);
  EXPECT_EQ(p[1].name, "view_001.png");
  EXPECT_EQ(p[1].line, 4);
  EXPECT_EQ(guess_pose_format(f, nullptr), PoseFormat::kColmap);

  const std::string e1 = input_error([&] {
    read_colmap_images(write(dir, "a.txt", "1 1 0 0 0 0 0 0 1 x.png\n\n2 1 0 0 0 0 0 0 1 x.png\n\n"));
  });
  EXPECT_NE(e1.find("a.txt:3"), std::string::npos) << e1;
  EXPECT_NE(e1.find("appears twice"), std::string::npos) << e1;
  const std::string e2 = input_error([&] { read_colmap_images(write(dir, "b.txt", "1 1 0 0 0 0 0 0 1 x.png\n1 2\n")); });
  EXPECT_NE(e2.find("b.txt:2"), std::string::npos) << e2;
  EXPECT_NE(e2.find("POINT3D_ID"), std::string::npos) << e2;
}

TEST(ExternalFormats, GuessingRefusesWhatFitsNoFormat) {
  const fs::path dir = test::scratch("ext_guess");
  const std::string e = input_error([&] { guess_pose_format(write(dir, "p.txt", "# c\nhello world\n"), nullptr); });
  EXPECT_NE(e.find("p.txt:2"), std::string::npos) << e;
  EXPECT_NE(e.find("--format"), std::string::npos) << e;
  EXPECT_EQ(guess_pose_format(dir / "calibration.json", nullptr), PoseFormat::kLfsim);
  EXPECT_EQ(pose_format_from_name("euroc", "--format"), PoseFormat::kEuroc);
  EXPECT_THROW(pose_format_from_name("kitti", "--format"), InputError);
}

TEST(ExternalFormats, DetectionsJsonAndCsvWithEitherPixelConvention) {
  const fs::path dir = test::scratch("ext_det");
  const fs::path json = write(dir, "d.json",
                              R"({"format": "lfsim-detections", "version": 1, "pixel_convention": "plus-half",
                                  "detections": [{"view": "view_001", "tag": 7,
                                                  "corners_px": [[10.5, 20.5], [30.5, 20.5], [30.5, 40.5], [10.5, 40.5]]}]})");
  PixelConvention applied = PixelConvention::kOpenCv;
  const auto j = read_detections(json, PixelConvention::kOpenCv, false, &applied);
  ASSERT_EQ(j.size(), 1u);
  EXPECT_EQ(applied, PixelConvention::kPlusHalf);
  EXPECT_EQ(j[0].view, "view_001");
  EXPECT_EQ(j[0].tag, 7);
  EXPECT_EQ(j[0].corners_px[0], Vec2(10, 20));  // converted to OpenCV's convention
  EXPECT_EQ(j[0].corners_px[2], Vec2(30, 40));
  // The command line may not contradict the file.
  const std::string e1 = input_error([&] { read_detections(json, PixelConvention::kOpenCv, true); });
  EXPECT_NE(e1.find("pixel_convention"), std::string::npos) << e1;

  const fs::path csv = write(dir, "d.csv",
                             "view,tag,x0,y0,x1,y1,x2,y2,x3,y3\n"
                             "images/view_000.png, 3, 1,2, 3,4, 5,6, 7,8\n");
  const auto c = read_detections(csv, PixelConvention::kOpenCv, false);
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c[0].view, "images/view_000.png");
  EXPECT_EQ(c[0].corners_px[3], Vec2(7, 8));
  EXPECT_EQ(read_detections(csv, PixelConvention::kPlusHalf, true)[0].corners_px[3], Vec2(6.5, 7.5));

  const std::string e2 = input_error([&] { read_detections(write(dir, "b.csv", "v,3,1,2,3,4,5,6,7\n"), PixelConvention::kOpenCv, false); });
  EXPECT_NE(e2.find("b.csv:1"), std::string::npos) << e2;
  EXPECT_NE(e2.find("10 comma-separated"), std::string::npos) << e2;
  const std::string e3 = input_error([&] {
    read_detections(write(dir, "b.json", R"({"format": "lfsim-detections", "version": 1,
                                            "detections": [{"view": "v", "tag": 1, "corners_px": [[1, 2]]}]})"),
                    PixelConvention::kOpenCv, false);
  });
  EXPECT_NE(e3.find("detections[0].corners_px"), std::string::npos) << e3;
  EXPECT_THROW(pixel_convention_from_name("matlab", "--pixel-convention"), InputError);
}

TEST(ExternalFormats, VerificationTrajectorySectionReadsBackAsWritten) {
  Verification v;
  TrajectoryErrors t;
  t.poses_file = "traj.tum";
  t.format = "tum";
  t.format_note = "given";
  t.matching = "by timestamp";
  t.views = 5;
  t.matched = 4;
  t.alignment = "sim3";
  t.scale = 2;
  t.T_truth_estimate(0, 3) = 1.5;
  t.ate_translation_m = ErrorStatistics{4, 0.1, 0.09, 0.08, 0.01, 0.07, 0.12};
  t.rpe_unit = "m";
  t.rpe_delta = 0.5;
  t.rpe_rotation_deg = ErrorStatistics{3, 1, 1, 1, 0, 1, 1};
  v.trajectory = t;
  v.external_detections = ExternalDetectionsInfo{"d.csv", "plus-half", 12, "aruco"};
  const Verification back = verification_from_json(to_json(v), "verification.json");
  ASSERT_TRUE(back.trajectory.has_value());
  EXPECT_EQ(back.trajectory->format, "tum");
  EXPECT_EQ(back.trajectory->matched, 4);
  EXPECT_EQ(back.trajectory->scale, 2);
  EXPECT_EQ(back.trajectory->T_truth_estimate(0, 3), 1.5);
  EXPECT_EQ(back.trajectory->ate_translation_m.max, 0.12);
  EXPECT_EQ(back.trajectory->rpe_unit, "m");
  EXPECT_EQ(back.trajectory->rpe_rotation_deg.count, 3u);
  EXPECT_FALSE(back.trajectory->rpe_translation_m.rmse.has_value());
  ASSERT_TRUE(back.external_detections.has_value());
  EXPECT_EQ(back.external_detections->detections, 12);
  EXPECT_EQ(back.external_detections->corner_order, "aruco");
  EXPECT_FALSE(verification_from_json(to_json(Verification{}), "v.json").trajectory.has_value());
}

}  // namespace
}  // namespace lfsim::formats
