// EuRoC/ASL and Kalibr exports (sim/exports.h), read back with parsers of
// the formats' documentation written here: the CSV by hand, the YAML with
// yaml-cpp. Independent truths: the synthetic views' own poses and times, a
// constant-velocity path (whose finite-difference velocity is exact),
// EuRoC's and Kalibr's pinhole-radtan projection u = fu x_d + cu (no
// half-pixel shift) against lfsim::CameraModel::project, camera-chain
// transforms checked on world points, and Kalibr's AprilGrid geometry
// (tag 0 bottom left, pitch tagSize (1 + tagSpacing)) against the tag poses.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "lfsim/core/camera.h"
#include "lfsim/core/error.h"
#include "lfsim/core/json.h"
#include "lfsim/core/transform.h"
#include "lfsim/formats/dataset.h"
#include "lfsim/formats/truth.h"
#include "lfsim/sim/exports.h"
#include "run_lfsim.h"
#include "scratch_dir.h"

namespace lfsim::sim {
namespace {

namespace fs = std::filesystem;

struct View {
  std::string name;
  Rigid3 T_world_cam;
  std::optional<double> time_s;
};

Rigid3 pose(const Mat3& R, const Vec3& c) {
  Rigid3 T = Rigid3::Identity();
  T.linear() = R;
  T.translation() = c;
  return T;
}

CameraModel test_camera() {
  CameraModel c = CameraModel::pinhole(64, 48, 70, 72);
  c.cx = 30.25;
  c.cy = 24.75;
  c.dist = {-0.12, 0.03, 0.002, -0.001, 0.0};
  return c;
}

std::string name_of(std::size_t i, const char* stem = "view") {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%s_%03zu", stem, i);
  return buf;
}

// Constant velocity `vel` from `p0`, rotating, times t0 + i dt.
std::vector<View> line_views(int n, double t0, double dt, const Vec3& p0, const Vec3& vel) {
  std::vector<View> out;
  for (int i = 0; i < n; ++i) {
    const double t = t0 + i * dt;
    out.push_back({name_of(i), pose(so3_exp(Vec3(0.3 + 0.2 * i, -0.9, 0.1 * i)), p0 + vel * (t - t0)), t});
  }
  return out;
}

Json tag_json(int id, double size, const Rigid3& T_world_tag) {
  return {{"id", id}, {"family", "tag36h11"}, {"size", size}, {"T_world_tag", to_json(Mat4(T_world_tag.matrix()))}};
}

// Kalibr grid: tag (r, c) = id r * cols + c at (c p, -r p) in tag 0's frame (x right, y down).
std::vector<Json> grid_tags(int rows, int cols, double size, double spacing, const Rigid3& T0) {
  std::vector<Json> out;
  const double p = size * (1 + spacing);
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) {
      Rigid3 T = T0;
      T.translation() = T0 * Vec3(c * p, -r * p, 0.0);
      out.push_back(tag_json(r * cols + c, size, T));
    }
  return out;
}

class EurocKalibrExport : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    scratch_ = std::make_unique<lfsim::test::ScratchDir>("euroc_kalibr_" + std::string(info->name()));
    dir_ = scratch_->path();
    fs::create_directories(dir_ / "images");
  }
  // Writes the documents and a distinct dummy PNG per view; returns them as
  // lfsim_formats reads them.
  void make(const std::vector<View>& views, const std::string& capture_type, const std::vector<Json>& tags = {},
            const CameraModel& cam = test_camera()) {
    views_ = views;
    Json dataset = {{"format", "lfsim-dataset"}, {"version", 1}, {"camera", to_json(cam)},
                    {"images", {{"encoding", "srgb"}, {"bits", 8}, {"sensor_model", false}}},
                    {"markers", {{"family", "tag36h11"}, {"tags", Json::array()}}}, {"views", Json::array()}};
    Json truth = {{"format", "lfsim-truth"}, {"version", 1}, {"camera", to_json(cam)},
                  {"capture", {{"type", capture_type}, {"path", "poses"}}}, {"views", Json::array()},
                  {"tags", Json::array()}, {"observations", Json::array()},
                  {"simulation", {{"rig", "euroc-kalibr-test"}, {"fingerprint", "0123456789abcdef"}}}};
    for (const Json& t : tags) truth["tags"].push_back(t);
    for (const View& v : views) {
      Json dv = {{"name", v.name}, {"image", "images/" + v.name + ".png"}, {"exposure_s", 0.01}};
      Json tv = {{"name", v.name}, {"T_world_cam", to_json(Mat4(v.T_world_cam.matrix()))}};
      if (v.time_s) tv["time_s"] = *v.time_s;
      if (line_delay_s_) {  // as simulate writes it: the frame start is the view's time (row 0)
        const Json rs = {{"frame_start_s", v.time_s.value_or(0.0)}, {"line_delay_s", *line_delay_s_}};
        dv["rolling_shutter"] = rs;
        tv["rolling_shutter"] = rs;
      }
      dataset["views"].push_back(dv);
      truth["views"].push_back(tv);
      std::ofstream(dir_ / "images" / (v.name + ".png"), std::ios::binary) << "\x89PNG dummy " << v.name;
    }
    dataset_ = formats::dataset_from_json(dataset, "dataset.json", fs::path());
    truth_ = formats::truth_from_json(truth, "truth.json");
  }
  std::unique_ptr<lfsim::test::ScratchDir> scratch_;
  fs::path dir_;
  std::optional<double> line_delay_s_;  // set before make(): a rolling-shutter camera
  std::vector<View> views_;
  formats::Dataset dataset_;
  formats::Truth truth_;
};

std::string read_text(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  EXPECT_TRUE(in.good()) << p;
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

std::vector<std::string> csv_fields(const std::string& line) {
  std::vector<std::string> out;
  std::stringstream in(line);
  for (std::string f; std::getline(in, f, ',');) out.push_back(f);
  return out;
}

// EuRoC/Kalibr pinhole-radtan projection (OpenCV's for k3 = 0), with the
// coefficients as the files give them.
Vec2 radtan_project(const std::vector<double>& k, const std::vector<double>& d, const Vec3& p) {
  const double x = p.x() / p.z(), y = p.y() / p.z(), r2 = x * x + y * y;
  const double radial = 1 + d[0] * r2 + d[1] * r2 * r2;
  const double xd = x * radial + 2 * d[2] * x * y + d[3] * (r2 + 2 * x * x);
  const double yd = y * radial + d[2] * (r2 + 2 * y * y) + 2 * d[3] * x * y;
  return {k[0] * xd + k[2], k[1] * yd + k[3]};
}

void expect_same_projection(const CameraModel& cam, const std::vector<double>& k, const std::vector<double>& d) {
  for (const Vec3& p : {Vec3(0.1, -0.05, 1.0), Vec3(-0.2, 0.15, 0.9), Vec3(0, 0, 2)}) {
    const Vec2 q = radtan_project(k, d, p);
    const std::optional<Vec2> ours = cam.project(p);
    ASSERT_TRUE(ours);
    EXPECT_NEAR((q - *ours).norm(), 0, 1e-12) << p.transpose();
  }
}

Mat4 yaml_T_BS(const YAML::Node& n) {
  EXPECT_EQ(n["cols"].as<int>(), 4);
  EXPECT_EQ(n["rows"].as<int>(), 4);
  const auto d = n["data"].as<std::vector<double>>();
  EXPECT_EQ(d.size(), 16u);
  Mat4 T = Mat4::Zero();
  for (int i = 0; i < 16 && i < static_cast<int>(d.size()); ++i) T(i / 4, i % 4) = d[i];  // row-major
  return T;
}

void check_sensor_yaml(const fs::path& file, const CameraModel& cam, double rate_hz, Mat4* T_BS) {
  const YAML::Node s = YAML::LoadFile(file.string());
  EXPECT_EQ(s["sensor_type"].as<std::string>(), "camera");
  EXPECT_FALSE(s["comment"].as<std::string>().empty());
  *T_BS = yaml_T_BS(s["T_BS"]);
  EXPECT_DOUBLE_EQ(s["rate_hz"].as<double>(), rate_hz);
  EXPECT_EQ(s["resolution"].as<std::vector<int>>(), (std::vector<int>{cam.width, cam.height}));
  EXPECT_EQ(s["camera_model"].as<std::string>(), "pinhole");
  const auto k = s["intrinsics"].as<std::vector<double>>();
  EXPECT_EQ(k, (std::vector<double>{cam.fx, cam.fy, cam.cx, cam.cy}));
  EXPECT_EQ(s["distortion_model"].as<std::string>(), "radial-tangential");
  const auto d = s["distortion_coefficients"].as<std::vector<double>>();
  EXPECT_EQ(d, (std::vector<double>{cam.dist[0], cam.dist[1], cam.dist[2], cam.dist[3]}));
  if (k.size() == 4 && d.size() == 4) expect_same_projection(cam, k, d);
}

// A camera folder: data.csv rows (timestamp, file) matching `stamps`, each
// file a byte copy of the view's image.
void check_camera_folder(const fs::path& cam_dir, const fs::path& dataset_dir, const std::vector<View>& views,
                         const std::vector<long long>& stamps) {
  const auto lines = lines_of(read_text(cam_dir / "data.csv"));
  ASSERT_EQ(lines.size(), views.size() + 1);
  EXPECT_EQ(lines[0], "#timestamp [ns],filename");
  for (std::size_t i = 0; i < views.size(); ++i) {
    const auto f = csv_fields(lines[i + 1]);
    ASSERT_EQ(f.size(), 2u) << lines[i + 1];
    EXPECT_EQ(std::stoll(f[0]), stamps[i]);
    EXPECT_EQ(f[1], std::to_string(stamps[i]) + ".png");
    EXPECT_EQ(read_text(cam_dir / "data" / f[1]), read_text(dataset_dir / "images" / (views[i].name + ".png")));
  }
  std::size_t files = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator(cam_dir / "data")) ++files;
  EXPECT_EQ(files, views.size());
}

struct GroundTruthRow {
  long long ns = 0;
  Vec3 p, v, bw, ba;
  Eigen::Quaterniond q;
};

std::vector<GroundTruthRow> read_groundtruth(const fs::path& file) {
  const auto lines = lines_of(read_text(file));
  EXPECT_FALSE(lines.empty());
  // The header of EuRoC's state_groundtruth_estimate0/data.csv.
  EXPECT_EQ(lines.empty() ? "" : lines[0],
            "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z [], "
            "v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], "
            "b_w_RS_S_y [rad s^-1], b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], "
            "b_a_RS_S_z [m s^-2]");
  std::vector<GroundTruthRow> out;
  for (std::size_t i = 1; i < lines.size(); ++i) {
    const auto f = csv_fields(lines[i]);
    EXPECT_EQ(f.size(), 17u) << lines[i];
    if (f.size() != 17) continue;
    std::vector<double> x;
    for (std::size_t k = 1; k < 17; ++k) x.push_back(std::stod(f[k]));
    GroundTruthRow r;
    r.ns = std::stoll(f[0]);
    r.p = {x[0], x[1], x[2]};
    r.q = Eigen::Quaterniond(x[3], x[4], x[5], x[6]);  // w first
    r.v = {x[7], x[8], x[9]};
    r.bw = {x[10], x[11], x[12]};
    r.ba = {x[13], x[14], x[15]};
    out.push_back(r);
  }
  return out;
}

// ---- EuRoC -------------------------------------------------------------------

TEST_F(EurocKalibrExport, EurocSequentialFramesPosesAndVelocityReadBack) {
  const Vec3 vel(0.4, -0.1, 0.25);
  make(line_views(5, 12.5, 0.05, Vec3(0.3, 1.2, -2.0), vel), "sequential");
  export_euroc(dir_, dataset_, truth_);
  const fs::path mav = dir_ / "export" / "euroc" / "mav0";

  std::vector<long long> stamps;
  for (const View& v : views_) stamps.push_back(std::llround(*v.time_s * 1e9));
  EXPECT_EQ(stamps[1] - stamps[0], 50000000);
  check_camera_folder(mav / "cam0", dir_, views_, stamps);
  Mat4 T_BS;
  check_sensor_yaml(mav / "cam0" / "sensor.yaml", test_camera(), 20.0, &T_BS);
  EXPECT_EQ(T_BS, Mat4::Identity());  // body = camera
  EXPECT_FALSE(fs::exists(mav / "cam1"));

  const auto rows = read_groundtruth(mav / "state_groundtruth_estimate0" / "data.csv");
  ASSERT_EQ(rows.size(), views_.size());
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const Rigid3& T = views_[i].T_world_cam;
    EXPECT_EQ(rows[i].ns, stamps[i]);
    EXPECT_NEAR((rows[i].p - T.translation()).norm(), 0, 1e-15);
    EXPECT_NEAR(rows[i].q.norm(), 1, 1e-15);
    EXPECT_NEAR((rows[i].q.toRotationMatrix() - T.linear()).cwiseAbs().maxCoeff(), 0, 1e-15);
    // The quaternion rotates the optical axis to the camera's viewing direction.
    EXPECT_NEAR((rows[i].q * Vec3::UnitZ() - T.linear().col(2)).norm(), 0, 1e-15);
    EXPECT_NEAR((rows[i].v - vel).norm(), 0, 1e-9) << "row " << i;  // constant velocity: differences are exact
    EXPECT_EQ(rows[i].bw, Vec3::Zero());
    EXPECT_EQ(rows[i].ba, Vec3::Zero());
  }
}

TEST_F(EurocKalibrExport, EurocViewsWithoutTimesAreOneFramePeriodApart) {
  std::vector<View> views = line_views(3, 0, 1, Vec3::Zero(), Vec3(1, 0, 0));
  for (View& v : views) v.time_s.reset();
  make(views, "sequential");
  export_euroc(dir_, dataset_, truth_);
  const fs::path cam0 = dir_ / "export" / "euroc" / "mav0" / "cam0";
  check_camera_folder(cam0, dir_, views_, {0, 100000000, 200000000});
  Mat4 T_BS;
  check_sensor_yaml(cam0 / "sensor.yaml", test_camera(), 10.0, &T_BS);
  // Positions 1 m apart per view, 0.1 s apart: 10 m/s along x.
  const auto rows = read_groundtruth(dir_ / "export" / "euroc" / "mav0" / "state_groundtruth_estimate0" / "data.csv");
  ASSERT_EQ(rows.size(), 3u);
  for (const auto& r : rows) EXPECT_NEAR((r.v - Vec3(10, 0, 0)).norm(), 0, 1e-9);
}

TEST_F(EurocKalibrExport, EurocArrayIsOneCameraPerViewWithExtrinsicsToCam0) {
  std::vector<View> views = line_views(3, 0, 0, Vec3(0.1, 0.2, 0.3), Vec3::Zero());
  views[1].T_world_cam.translation() += Vec3(0.1, 0, 0);
  views[2].T_world_cam.translation() += Vec3(0, -0.2, 0.05);
  for (std::size_t i = 0; i < views.size(); ++i) views[i] = {name_of(i, "cam"), views[i].T_world_cam, 0.0};
  make(views, "array");
  export_euroc(dir_, dataset_, truth_);
  const fs::path mav = dir_ / "export" / "euroc" / "mav0";
  const Vec3 X(0.3, -0.4, 2.5);  // a world point
  for (std::size_t k = 0; k < views.size(); ++k) {
    const fs::path cam = mav / ("cam" + std::to_string(k));
    check_camera_folder(cam, dir_, {views[k]}, {0});
    Mat4 T_BS;
    check_sensor_yaml(cam / "sensor.yaml", test_camera(), 10.0, &T_BS);
    // T_BS maps camera-k coordinates to body (= cam0) coordinates.
    const Vec3 p_camk = views[k].T_world_cam.inverse() * X;
    const Vec3 p_body = (T_BS * p_camk.homogeneous()).head<3>();
    EXPECT_NEAR((views[0].T_world_cam * p_body - X).norm(), 0, 1e-12) << "cam" << k;
  }
  EXPECT_FALSE(fs::exists(mav / "cam3"));
  const auto rows = read_groundtruth(mav / "state_groundtruth_estimate0" / "data.csv");
  ASSERT_EQ(rows.size(), 1u);
  EXPECT_NEAR((rows[0].p - views[0].T_world_cam.translation()).norm(), 0, 1e-15);
  EXPECT_EQ(rows[0].v, Vec3::Zero());
}

TEST_F(EurocKalibrExport, EurocReExportLeavesNoStaleFramesOrCameras) {
  std::vector<View> views = line_views(3, 0, 0, Vec3::Zero(), Vec3::Zero());
  for (std::size_t i = 0; i < views.size(); ++i) views[i] = {name_of(i, "cam"), views[i].T_world_cam, 0.0};
  make(views, "array");
  export_euroc(dir_, dataset_, truth_);
  const fs::path mav = dir_ / "export" / "euroc" / "mav0";
  ASSERT_TRUE(fs::exists(mav / "cam2"));
  // The same folder exported again as a two-frame sequence: one camera, two frames.
  make(line_views(2, 1.0, 0.5, Vec3::Zero(), Vec3(0, 1, 0)), "sequential");
  export_euroc(dir_, dataset_, truth_);
  check_camera_folder(mav / "cam0", dir_, views_, {1000000000, 1500000000});
  EXPECT_FALSE(fs::exists(mav / "cam1"));
  EXPECT_FALSE(fs::exists(mav / "cam2"));
  EXPECT_EQ(read_groundtruth(mav / "state_groundtruth_estimate0" / "data.csv").size(), 2u);
}

TEST_F(EurocKalibrExport, RefusesK3AndUnorderedTimesWithoutWriting) {
  CameraModel cam = test_camera();
  cam.dist[4] = 0.01;
  make(line_views(2, 0, 0.1, Vec3::Zero(), Vec3(1, 0, 0)), "sequential", {}, cam);
  try {
    export_euroc(dir_, dataset_, truth_);
    ADD_FAILURE() << "k3 accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("k3 = 0.01"), std::string::npos) << e.what();
  }
  EXPECT_THROW(export_kalibr(dir_, dataset_, truth_), InputError);
  EXPECT_FALSE(fs::exists(dir_ / "export"));
  EXPECT_NE(radtan_refusal(cam, "EuRoC"), "");
  EXPECT_EQ(radtan_refusal(test_camera(), "EuRoC"), "");

  std::vector<View> views = line_views(3, 0, 0.1, Vec3::Zero(), Vec3(1, 0, 0));
  views[2].time_s = 0.1;  // same time as view 1
  make(views, "sequential");
  try {
    export_euroc(dir_, dataset_, truth_);
    ADD_FAILURE() << "repeated timestamp accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("view_002"), std::string::npos) << e.what();
  }
}

// ---- rolling shutter ----------------------------------------------------------

// The files of a global-shutter camera as lfsim wrote them before the
// rolling-shutter keys existed (two views at 0.5 s and 0.55 s, test_camera());
// the tests above check what they mean.
const char* const kGlobalSensorYaml =
    "# General sensor definitions.\n"
    "sensor_type: camera\n"
    "comment: lfsim camera, rig 'euroc-kalibr-test'\n"
    "\n"
    "# Sensor extrinsics wrt. the body-frame (body = cam0).\n"
    "T_BS:\n"
    "  cols: 4\n"
    "  rows: 4\n"
    "  data: [1, 0, 0, 0,\n"
    "         0, 1, 0, 0,\n"
    "         0, 0, 1, 0,\n"
    "         0, 0, 0, 1]\n"
    "\n"
    "# Camera specific definitions.\n"
    "rate_hz: 20\n"
    "resolution: [64, 48]\n"
    "camera_model: pinhole\n"
    "intrinsics: [70, 72, 30.25, 24.75] #fu, fv, cu, cv\n"
    "distortion_model: radial-tangential\n"
    "distortion_coefficients: [-0.12, 0.03, 0.002, -0.001]\n";
const char* const kGlobalDataCsv =
    "#timestamp [ns],filename\n"
    "500000000,500000000.png\n"
    "550000000,550000000.png\n";
const char* const kGlobalCamchain =
    "# Kalibr camera chain, exported by lfsim: pinhole-radtan, OpenCV pixel centres.\n"
    "cam0:\n"
    "  camera_model: pinhole\n"
    "  intrinsics: [70, 72, 30.25, 24.75]\n"
    "  distortion_model: radtan\n"
    "  distortion_coeffs: [-0.12, 0.03, 0.002, -0.001]\n"
    "  rostopic: /cam0/image_raw\n"
    "  resolution: [64, 48]\n";

std::vector<View> two_views() { return line_views(2, 0.5, 0.05, Vec3(0.25, -0.5, 1.0), Vec3(0.5, 0, -0.25)); }

TEST_F(EurocKalibrExport, GlobalShutterFilesAreAsBefore) {
  make(two_views(), "sequential");
  export_euroc(dir_, dataset_, truth_);
  export_kalibr(dir_, dataset_, truth_);
  const fs::path cam0 = dir_ / "export" / "euroc" / "mav0" / "cam0";
  EXPECT_EQ(read_text(cam0 / "sensor.yaml"), kGlobalSensorYaml);
  EXPECT_EQ(read_text(cam0 / "data.csv"), kGlobalDataCsv);
  EXPECT_EQ(read_text(dir_ / "export" / "kalibr" / "camchain.yaml"), kGlobalCamchain);
}

// Kalibr's readers of line_delay_nanoseconds take an integer (a YAML int).
bool is_yaml_integer(const YAML::Node& n) {
  const std::string t = n.Scalar();
  return !t.empty() && t.find_first_not_of("0123456789") == std::string::npos;
}

TEST_F(EurocKalibrExport, RollingShutterFilesCarryTheLineDelayAndTheFrameStart) {
  // 1/30 s read out over 480 rows: 69444.44 ns, not a whole number of ns;
  // and 30 us, which is one.
  for (const double delay : {1.0 / (30 * 480), 3e-5}) {
    SCOPED_TRACE(delay);
    line_delay_s_ = delay;
    make(two_views(), "sequential");
    export_euroc(dir_, dataset_, truth_);
    export_kalibr(dir_, dataset_, truth_);
    const fs::path mav = dir_ / "export" / "euroc" / "mav0";
    // data.csv: each frame's start (row 0's time) as dataset.json states it, in ns.
    std::vector<long long> stamps;
    for (const formats::ViewInfo& v : dataset_.views) {
      ASSERT_TRUE(v.rolling_shutter);
      stamps.push_back(std::llround(v.rolling_shutter->frame_start_s * 1e9));
    }
    EXPECT_EQ(stamps, (std::vector<long long>{500000000, 550000000}));
    check_camera_folder(mav / "cam0", dir_, views_, stamps);
    EXPECT_EQ(read_text(mav / "cam0" / "data.csv"), kGlobalDataCsv);  // the global shutter's times
    const auto rows = read_groundtruth(mav / "state_groundtruth_estimate0" / "data.csv");
    ASSERT_EQ(rows.size(), 2u);
    for (std::size_t i = 0; i < rows.size(); ++i) {
      EXPECT_EQ(rows[i].ns, stamps[i]);
      // Row 0's pose, at row 0's time.
      EXPECT_NEAR((rows[i].p - views_[i].T_world_cam.translation()).norm(), 0, 1e-15);
    }
    // sensor.yaml: the global shutter's file and the delay in seconds, exactly.
    const std::string sensor = read_text(mav / "cam0" / "sensor.yaml");
    EXPECT_EQ(sensor.substr(0, std::string(kGlobalSensorYaml).size()), kGlobalSensorYaml);
    Mat4 T_BS;
    check_sensor_yaml(mav / "cam0" / "sensor.yaml", test_camera(), 20.0, &T_BS);
    const YAML::Node s = YAML::Load(sensor);
    ASSERT_TRUE(s["line_delay_s"]);
    EXPECT_EQ(s["line_delay_s"].as<double>(), dataset_.views[0].rolling_shutter->line_delay_s);
    // camchain.yaml: cam0's line_delay_nanoseconds, the delay rounded to the ns.
    const YAML::Node c0 = YAML::LoadFile((dir_ / "export" / "kalibr" / "camchain.yaml").string())["cam0"];
    ASSERT_TRUE(c0["line_delay_nanoseconds"]);
    EXPECT_TRUE(is_yaml_integer(c0["line_delay_nanoseconds"])) << c0["line_delay_nanoseconds"].Scalar();
    const long long ns = c0["line_delay_nanoseconds"].as<long long>();
    EXPECT_LE(std::abs(ns * 1e-9 - delay), 0.5e-9);
    EXPECT_EQ(ns, delay == 3e-5 ? 30000 : 69444);
    EXPECT_EQ(c0["intrinsics"].as<std::vector<double>>(), (std::vector<double>{70, 72, 30.25, 24.75}));
  }
}

TEST_F(EurocKalibrExport, RollingShutterViewsMustAgree) {
  line_delay_s_ = 2e-5;
  make(two_views(), "sequential");
  const formats::Dataset good = dataset_;
  dataset_.views[1].rolling_shutter->line_delay_s = 4e-5;
  for (const auto exporter : {export_euroc, export_kalibr}) {
    try {
      exporter(dir_, dataset_, truth_);
      ADD_FAILURE() << "two line delays accepted";
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find("view 'view_001': rolling_shutter.line_delay_s = 4e-05"), std::string::npos)
          << e.what();
    }
  }
  dataset_ = good;
  dataset_.views[0].rolling_shutter->frame_start_s = 0.25;  // truth.json says 0.5
  EXPECT_THROW(export_euroc(dir_, dataset_, truth_), InputError);
  dataset_ = good;
  dataset_.views[0].rolling_shutter.reset();
  EXPECT_THROW(export_euroc(dir_, dataset_, truth_), InputError);
  EXPECT_FALSE(fs::exists(dir_ / "export"));
}

// ---- Kalibr ------------------------------------------------------------------

TEST_F(EurocKalibrExport, KalibrCamchainAndAprilGridTarget) {
  const double size = 0.08, spacing = 0.3;
  const Rigid3 T0 = pose(so3_exp(Vec3(0.2, 0.5, -0.1)), Vec3(0.4, -0.2, 1.5));
  make(line_views(3, 0, 0.1, Vec3::Zero(), Vec3(0.2, 0, 0)), "sequential", grid_tags(2, 3, size, spacing, T0));
  export_kalibr(dir_, dataset_, truth_);
  const fs::path dir = dir_ / "export" / "kalibr";

  const YAML::Node chain = YAML::LoadFile((dir / "camchain.yaml").string());
  ASSERT_EQ(chain.size(), 1u);  // a sequential capture is one camera
  const YAML::Node c0 = chain["cam0"];
  const CameraModel cam = test_camera();
  EXPECT_EQ(c0["camera_model"].as<std::string>(), "pinhole");
  const auto k = c0["intrinsics"].as<std::vector<double>>();
  EXPECT_EQ(k, (std::vector<double>{cam.fx, cam.fy, cam.cx, cam.cy}));
  EXPECT_EQ(c0["distortion_model"].as<std::string>(), "radtan");
  const auto d = c0["distortion_coeffs"].as<std::vector<double>>();
  EXPECT_EQ(d, (std::vector<double>{cam.dist[0], cam.dist[1], cam.dist[2], cam.dist[3]}));
  EXPECT_EQ(c0["resolution"].as<std::vector<int>>(), (std::vector<int>{64, 48}));
  EXPECT_EQ(c0["rostopic"].as<std::string>(), "/cam0/image_raw");
  EXPECT_FALSE(c0["T_cn_cnm1"]);
  if (k.size() == 4 && d.size() == 4) expect_same_projection(cam, k, d);

  const YAML::Node t = YAML::LoadFile((dir / "target.yaml").string());
  EXPECT_EQ(t["target_type"].as<std::string>(), "aprilgrid");
  const int cols = t["tagCols"].as<int>(), rows = t["tagRows"].as<int>();
  EXPECT_EQ(cols, 3);
  EXPECT_EQ(rows, 2);
  const double ts = t["tagSize"].as<double>(), sp = t["tagSpacing"].as<double>();
  EXPECT_DOUBLE_EQ(ts, size);
  EXPECT_NEAR(sp, spacing, 1e-12);
  // Kalibr's geometry: tag (r, c) has its lower-left corner at
  // (c, r) * tagSize * (1 + tagSpacing) in the target frame (x right, y up as
  // printed, origin at tag 0's lower-left corner). In a tag frame (x right,
  // y down) the lower-left corner is at (-s/2, +s/2).
  const Vec3 origin = T0 * Vec3(-size / 2, size / 2, 0);
  const Mat3 R_world_target = T0.linear() * Vec3(1, -1, -1).asDiagonal();
  for (const formats::TruthTag& tag : truth_.tags) {
    const int r = tag.id / cols, c = tag.id % cols;
    const Vec3 centre_target(c * ts * (1 + sp) + ts / 2, r * ts * (1 + sp) + ts / 2, 0);
    EXPECT_NEAR((origin + R_world_target * centre_target - tag.T_world_tag.translation()).norm(), 0, 1e-12)
        << "tag " << tag.id;
  }
  EXPECT_FALSE(fs::exists(dir / "target_note.txt"));
}

TEST_F(EurocKalibrExport, KalibrArrayChainsCameraToCamera) {
  std::vector<View> views;
  for (int i = 0; i < 3; ++i)
    views.push_back({name_of(i, "cam"), pose(so3_exp(Vec3(0.05 * i, 0.3, -0.02 * i)), Vec3(0.1 * i, 0.02 * i * i, 0)), 0.0});
  make(views, "array");
  export_kalibr(dir_, dataset_, truth_);
  const fs::path dir = dir_ / "export" / "kalibr";
  const YAML::Node chain = YAML::LoadFile((dir / "camchain.yaml").string());
  ASSERT_EQ(chain.size(), 3u);
  const Vec3 X(0.2, 0.1, 3.0);
  for (int n = 0; n < 3; ++n) {
    const YAML::Node cn = chain["cam" + std::to_string(n)];
    ASSERT_TRUE(cn) << n;
    EXPECT_EQ(cn["rostopic"].as<std::string>(), "/cam" + std::to_string(n) + "/image_raw");
    EXPECT_EQ(cn["intrinsics"].as<std::vector<double>>().size(), 4u);
    if (n == 0) {
      EXPECT_FALSE(cn["T_cn_cnm1"]);
      continue;
    }
    const auto m = cn["T_cn_cnm1"].as<std::vector<std::vector<double>>>();
    ASSERT_EQ(m.size(), 4u);
    Mat4 T;
    for (int r = 0; r < 4; ++r) {
      ASSERT_EQ(m[r].size(), 4u);
      for (int c = 0; c < 4; ++c) T(r, c) = m[r][c];
    }
    // Kalibr: T_cn_cnm1 takes camera n-1 coordinates to camera n coordinates.
    const Vec3 p_prev = views[n - 1].T_world_cam.inverse() * X;
    const Vec3 p_n = views[n].T_world_cam.inverse() * X;
    EXPECT_NEAR(((T * p_prev.homogeneous()).head<3>() - p_n).norm(), 0, 1e-12) << "cam" << n;
  }
  // No tags: a note instead of a target.
  EXPECT_FALSE(fs::exists(dir / "target.yaml"));
  EXPECT_NE(read_text(dir / "target_note.txt").find("at least two"), std::string::npos);
}

TEST_F(EurocKalibrExport, KalibrIrregularMarkersGetANoteNotATarget) {
  const Rigid3 T0 = pose(Mat3::Identity(), Vec3(0, 0, 2));
  std::vector<Json> tags = grid_tags(2, 2, 0.1, 0.25, T0);
  // Tag 3 moved 1 cm off its cell.
  Mat4 M = Mat4::Identity();
  M.topLeftCorner<3, 3>() = T0.linear();
  M.topRightCorner<3, 1>() = T0 * Vec3(0.125 + 0.01, -0.125, 0);
  tags[3] = tag_json(3, 0.1, Rigid3(M));
  make(line_views(2, 0, 0.1, Vec3::Zero(), Vec3(0.1, 0, 0)), "sequential", tags);
  std::string reason;
  EXPECT_FALSE(kalibr_target(truth_, &reason));
  EXPECT_NE(reason.find("tag 3"), std::string::npos) << reason;
  export_kalibr(dir_, dataset_, truth_);
  EXPECT_FALSE(fs::exists(dir_ / "export" / "kalibr" / "target.yaml"));
  EXPECT_NE(read_text(dir_ / "export" / "kalibr" / "target_note.txt").find("tag 3"), std::string::npos);

  // The same grid in place is one: 2 x 2, tagSpacing 0.25.
  const std::vector<Json> good = grid_tags(2, 2, 0.1, 0.25, T0);
  make(line_views(2, 0, 0.1, Vec3::Zero(), Vec3(0.1, 0, 0)), "sequential", good);
  const std::optional<KalibrGrid> g = kalibr_target(truth_, &reason);
  ASSERT_TRUE(g) << reason;
  EXPECT_EQ(g->rows, 2);
  EXPECT_EQ(g->cols, 2);
  EXPECT_NEAR(g->tag_spacing, 0.25, 1e-12);
  export_kalibr(dir_, dataset_, truth_);
  EXPECT_TRUE(fs::exists(dir_ / "export" / "kalibr" / "target.yaml"));
  EXPECT_FALSE(fs::exists(dir_ / "export" / "kalibr" / "target_note.txt"));  // the stale note is gone
}

// ---- through simulate --------------------------------------------------------

std::string tiny_orbit_rig(const std::string& dist) {
  return "scene: tagroom\n"
         "render: {spp: 1, integrator: direct, seed: 4}\n"
         "camera: {width: 80, height: 60, fx: 70, fy: 71, cx: 39.2, cy: 30.1, dist: " + dist + "}\n"
         "path: {type: orbit, target: [0, 1.0, -0.7], radius: 2.0, views: 3, azimuth_deg: [-20, 20],"
         " elevation_deg: [15, 25]}\n"
         "timing: {frame_interval_s: 0.04}\n"
         "exports: [euroc]\n";
}

TEST(EurocKalibrSimulate, RigAndCommandLineExportsMatchTruthJson) {
  const lfsim::test::ScratchDir dir("euroc_kalibr_cli");
  std::ofstream(dir.path() / "rig.yaml") << tiny_orbit_rig("[-0.1, 0.02, 0.001, -0.002, 0]");
  const fs::path ds = dir.path() / "ds";
  const auto r = lfsim::test::run_lfsim(
      {"simulate", (dir.path() / "rig.yaml").string(), "-o", ds.string(), "-q", "--export", "kalibr"}, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::optional<formats::Truth> truth = formats::read_truth(ds);
  ASSERT_TRUE(truth);
  ASSERT_EQ(truth->views.size(), 3u);

  std::vector<View> views;
  std::vector<long long> stamps;
  for (const formats::TruthView& v : truth->views) {
    ASSERT_TRUE(v.time_s);
    views.push_back({v.name, v.T_world_cam, v.time_s});
    stamps.push_back(std::llround(*v.time_s * 1e9));
  }
  EXPECT_EQ(stamps[1] - stamps[0], 40000000);
  const fs::path mav = ds / "export" / "euroc" / "mav0";
  check_camera_folder(mav / "cam0", ds, views, stamps);
  Mat4 T_BS;
  check_sensor_yaml(mav / "cam0" / "sensor.yaml", truth->camera, 25.0, &T_BS);
  const auto rows = read_groundtruth(mav / "state_groundtruth_estimate0" / "data.csv");
  ASSERT_EQ(rows.size(), 3u);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i].ns, stamps[i]);
    EXPECT_NEAR((rows[i].p - views[i].T_world_cam.translation()).norm(), 0, 1e-12);
    EXPECT_NEAR((rows[i].q.toRotationMatrix() - views[i].T_world_cam.linear()).cwiseAbs().maxCoeff(), 0, 1e-12);
  }
  const YAML::Node chain = YAML::LoadFile((ds / "export" / "kalibr" / "camchain.yaml").string());
  EXPECT_EQ(chain["cam0"]["intrinsics"].as<std::vector<double>>(), (std::vector<double>{70, 71, 39.2, 30.1}));
  // The tag room's tags hang on its walls: no AprilGrid, a note saying so.
  std::string reason;
  EXPECT_FALSE(kalibr_target(*truth, &reason));
  EXPECT_EQ(read_text(ds / "export" / "kalibr" / "target_note.txt"), "No Kalibr target.yaml: " + reason + ".\n");
}

TEST(EurocKalibrSimulate, RollingShutterRigExportsStateDatasetJsonsDelayAndStarts) {
  const lfsim::test::ScratchDir dir("euroc_kalibr_rolling");
  std::string rig = tiny_orbit_rig("[-0.1, 0.02, 0.001, -0.002, 0]");
  rig.replace(rig.find("dist:"), 5, "line_delay_s: 0.00025, dist:");
  std::ofstream(dir.path() / "rig.yaml") << rig;
  const fs::path ds = dir.path() / "ds";
  const auto r = lfsim::test::run_lfsim(
      {"simulate", (dir.path() / "rig.yaml").string(), "-o", ds.string(), "-q", "--export", "kalibr"}, dir.path());
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const formats::Dataset dataset = formats::read_dataset(ds);
  ASSERT_EQ(dataset.views.size(), 3u);
  std::vector<View> views;
  std::vector<long long> stamps;
  for (const formats::ViewInfo& v : dataset.views) {
    ASSERT_TRUE(v.rolling_shutter);
    EXPECT_EQ(v.rolling_shutter->line_delay_s, 0.00025);
    views.push_back({v.name, Rigid3::Identity(), v.rolling_shutter->frame_start_s});
    stamps.push_back(std::llround(v.rolling_shutter->frame_start_s * 1e9));
  }
  EXPECT_EQ(stamps, (std::vector<long long>{0, 40000000, 80000000}));
  const fs::path mav = ds / "export" / "euroc" / "mav0";
  check_camera_folder(mav / "cam0", ds, views, stamps);
  const auto rows = read_groundtruth(mav / "state_groundtruth_estimate0" / "data.csv");
  ASSERT_EQ(rows.size(), 3u);
  for (std::size_t i = 0; i < rows.size(); ++i) EXPECT_EQ(rows[i].ns, stamps[i]);
  EXPECT_EQ(YAML::LoadFile((mav / "cam0" / "sensor.yaml").string())["line_delay_s"].as<double>(), 0.00025);
  const YAML::Node c0 = YAML::LoadFile((ds / "export" / "kalibr" / "camchain.yaml").string())["cam0"];
  EXPECT_TRUE(is_yaml_integer(c0["line_delay_nanoseconds"]));
  EXPECT_EQ(c0["line_delay_nanoseconds"].as<long long>(), 250000);
}

TEST(EurocKalibrSimulate, K3IsRefusedBeforeRendering) {
  const lfsim::test::ScratchDir dir("euroc_kalibr_k3");
  std::ofstream(dir.path() / "rig.yaml") << tiny_orbit_rig("[-0.1, 0.02, 0.001, -0.002, 0.004]");
  const fs::path ds = dir.path() / "ds";
  const auto r = lfsim::test::run_lfsim({"simulate", (dir.path() / "rig.yaml").string(), "-o", ds.string(), "-q"}, dir.path());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("k3 = 0.004"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(ds / "dataset.json"));
  EXPECT_FALSE(fs::exists(ds / "images"));
}

}  // namespace
}  // namespace lfsim::sim
