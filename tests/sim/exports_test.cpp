// Export tests (sim/exports.h). Synthetic datasets with known poses: a
// parallel grid of rotated cameras (not looking down +z), listed out of grid
// order, and an orbit. Independent truths: COLMAP's own projection formulas
// (OPENCV / FULL_OPENCV from colmap/sensor/models, pixel centres at +0.5)
// applied to the parsed files against lfsim::CameraModel::project; the TUM
// quaternion rotating the optical axis; HCI's camera numbering (row-major,
// top-left first as seen by the camera) recovered from the camera positions,
// not from the grid labels.
#include "lfsim/sim/exports.h"

#include <gtest/gtest.h>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "lfsim/core/camera.h"
#include "lfsim/core/error.h"
#include "lfsim/core/json.h"
#include "lfsim/core/transform.h"
#include "scratch_dir.h"

namespace lfsim::sim {
namespace {

namespace fs = std::filesystem;

// ---- synthetic datasets ------------------------------------------------------

struct ViewSpec {
  std::string name;
  Rigid3 T_world_cam;
  double time_s = 0;
  std::optional<std::array<int, 2>> grid;  // (row, column)
};

struct Synthetic {
  Json dataset, truth;
  std::vector<ViewSpec> views;  // dataset order
};

Rigid3 pose(const Mat3& R_world_cam, const Vec3& centre) {
  Rigid3 T = Rigid3::Identity();
  T.linear() = R_world_cam;
  T.translation() = centre;
  return T;
}

// A rotation that is not near the identity: the optical axis is not +z.
Mat3 tilted_rotation() { return so3_exp(Vec3(0.4, -1.2, 0.3)); }

CameraModel hci_camera() {
  CameraModel c = CameraModel::pinhole(64, 48, 800, 800);  // cx = 31.5, cy = 23.5
  return c;
}

std::string view_name(std::size_t i) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "view_%03zu", i);
  return buf;
}

// Grid rows x columns: column c steps dx along the camera's x (right), row r
// steps dy along its y (down), centred on `centre`. Listed column-major so that
// the dataset order differs from HCI's row-major order.
std::vector<ViewSpec> grid_views(int rows, int columns, double dx, double dy, const Mat3& R,
                                 const Vec3& centre) {
  std::vector<ViewSpec> out;
  for (int c = 0; c < columns; ++c)
    for (int r = 0; r < rows; ++r) {
      ViewSpec v;
      v.name = view_name(out.size());
      const Vec3 pos =
          centre + (c - 0.5 * (columns - 1)) * dx * R.col(0) + (r - 0.5 * (rows - 1)) * dy * R.col(1);
      v.T_world_cam = pose(R, pos);
      v.time_s = 0.25 * static_cast<double>(out.size());
      v.grid = std::array<int, 2>{r, c};
      out.push_back(v);
    }
  return out;
}

std::vector<ViewSpec> orbit_views(int n, const Vec3& target, double radius) {
  std::vector<ViewSpec> out;
  for (int i = 0; i < n; ++i) {
    const double a = 2 * M_PI * i / n;
    const Vec3 pos = target + Vec3(radius * std::cos(a), 0.3 * radius, radius * std::sin(a));
    // Mitsuba's look_at (x left, y up) to OpenCV axes (docs/design.md).
    Rigid3 T;
    EXPECT_TRUE(to_rigid(look_at(pos, target, Vec3::UnitY()) * mitsuba_to_opencv(), &T));
    out.push_back({view_name(i), T, 0.1 * i, std::nullopt});
  }
  return out;
}

Synthetic make_synthetic(const CameraModel& cam, std::vector<ViewSpec> views, const Json& capture,
                         bool camera_in_dataset = true) {
  Synthetic s;
  s.views = std::move(views);
  s.dataset = {{"format", "lfsim-dataset"},
               {"version", 1},
               {"images", {{"encoding", "srgb"}, {"bits", 8}, {"sensor_model", false}}},
               {"markers", {{"family", "tag36h11"}, {"tags", {{{"id", 0}, {"size", 0.1}}}}}},
               {"views", Json::array()}};
  if (camera_in_dataset) s.dataset["camera"] = to_json(cam);
  s.truth = {{"format", "lfsim-truth"},
             {"version", 1},
             {"camera", to_json(cam)},
             {"capture", capture},
             {"views", Json::array()},
             {"tags", Json::array()},
             {"observations", Json::array()},
             {"simulation", {{"rig", "exports-test"}, {"fingerprint", "0123456789abcdef"}}}};
  for (const ViewSpec& v : s.views)
    s.dataset["views"].push_back(
        {{"name", v.name}, {"image", "images/" + v.name + ".png"}, {"exposure_s", 0.01}});
  // Truth views in reverse order: the exports must match views by name.
  for (auto it = s.views.rbegin(); it != s.views.rend(); ++it) {
    Json tv = {
        {"name", it->name}, {"T_world_cam", to_json(it->T_world_cam.matrix())}, {"time_s", it->time_s}};
    if (it->grid) tv["grid"] = {(*it->grid)[0], (*it->grid)[1]};
    s.truth["views"].push_back(tv);
  }
  return s;
}

Json grid_capture(int rows, int columns, double dx, double dy, bool parallel = true) {
  return {{"type", "array"},
          {"path", "grid"},
          {"grid", {{"rows", rows}, {"columns", columns}, {"spacing", {dx, dy}}, {"parallel", parallel}}}};
}

// The HCI-compatible dataset: 3 x 3 parallel grid, undistorted centred pinhole.
Synthetic hci_grid(int rows = 3, int columns = 3) {
  const double s = 0.05;
  return make_synthetic(hci_camera(),
                        grid_views(rows, columns, s, s, tilted_rotation(), Vec3(0.7, 1.4, -2.1)),
                        grid_capture(rows, columns, s, s));
}

// The exports take the files as lfsim_formats reads them: the synthetic
// documents go through the same readers.
formats::Dataset typed_dataset(const Json& j) { return formats::dataset_from_json(j, "dataset.json", fs::path()); }
formats::Truth typed_truth(const Json& j) { return formats::truth_from_json(j, "truth.json"); }
void export_colmap(const fs::path& dir, const Json& dataset, const Json& truth) {
  sim::export_colmap(dir, typed_dataset(dataset), typed_truth(truth));
}
void export_tum(const fs::path& dir, const Json& dataset, const Json& truth) {
  sim::export_tum(dir, typed_dataset(dataset), typed_truth(truth));
}
void export_hci(const fs::path& dir, const Json& dataset, const Json& truth) {
  sim::export_hci(dir, typed_dataset(dataset), typed_truth(truth));
}
std::string hci_refusal(const Json& dataset, const Json& truth) {
  return sim::hci_refusal(typed_dataset(dataset), typed_truth(truth));
}

std::string read_bytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  EXPECT_TRUE(in.good()) << p;
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void write_bytes(const fs::path& p, const std::string& bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(out.good()) << p;
}

std::string dummy_png(const std::string& name) {
  return std::string("\x89PNG\r\n\x1a\n", 8) + "dummy image of " + name +
         std::string(16, static_cast<char>(name.size()));
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

std::vector<std::string> split(const std::string& line) {
  std::vector<std::string> out;
  std::istringstream in(line);
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

class ExportTest : public ::testing::Test {
 protected:
  // Folders of failed tests stay for inspection; LFSIM_KEEP=1 keeps all (scratch_dir.h).
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    scratch_ = std::make_unique<lfsim::test::ScratchDir>("exports_" + std::string(info->name()));
    dir_ = scratch_->path();
    fs::create_directories(dir_ / "images");
  }
  void TearDown() override { scratch_.reset(); }
  void write(const Synthetic& s) {
    write_json_file_atomic(dir_ / "dataset.json", s.dataset);
    write_json_file_atomic(dir_ / "truth.json", s.truth);
    for (const ViewSpec& v : s.views) write_bytes(dir_ / "images" / (v.name + ".png"), dummy_png(v.name));
  }
  std::unique_ptr<lfsim::test::ScratchDir> scratch_;
  fs::path dir_;
};

// ---- COLMAP ------------------------------------------------------------------

struct ColmapCamera {
  std::string model;
  int width = 0, height = 0;
  std::vector<double> params;
};
struct ColmapImage {
  int id = 0;
  Eigen::Quaterniond q;
  Vec3 t;
  int camera_id = 0;
  std::string name;
};

ColmapCamera parse_cameras(const std::string& text) {
  const auto lines = lines_of(text);
  EXPECT_GE(lines.size(), 4u);
  EXPECT_EQ(lines[0], "# Camera list with one line of data per camera:");
  EXPECT_EQ(lines[1], "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]");
  EXPECT_EQ(lines[2], "# Number of cameras: 1");
  std::vector<ColmapCamera> cams;
  for (const std::string& l : lines) {
    if (l.empty() || l[0] == '#') continue;
    const auto w = split(l);
    EXPECT_GE(w.size(), 4u);
    EXPECT_EQ(w[0], "1");
    ColmapCamera c;
    c.model = w[1];
    c.width = std::stoi(w[2]);
    c.height = std::stoi(w[3]);
    for (std::size_t k = 4; k < w.size(); ++k) c.params.push_back(std::stod(w[k]));
    cams.push_back(c);
  }
  EXPECT_EQ(cams.size(), 1u);
  return cams.empty() ? ColmapCamera{} : cams[0];
}

std::vector<ColmapImage> parse_images(const std::string& text) {
  const auto lines = lines_of(text);
  EXPECT_GE(lines.size(), 4u);
  EXPECT_EQ(lines[0], "# Image list with two lines of data per image:");
  EXPECT_EQ(lines[1], "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME");
  EXPECT_EQ(lines[2], "#   POINTS2D[] as (X, Y, POINT3D_ID)");
  std::size_t k = 0;
  while (k < lines.size() && !lines[k].empty() && lines[k][0] == '#') ++k;
  std::vector<ColmapImage> out;
  // Two lines per image: the pose line, then the (empty) 2D point line.
  for (; k < lines.size(); k += 2) {
    const auto w = split(lines[k]);
    EXPECT_EQ(w.size(), 10u) << lines[k];
    if (w.size() != 10) break;
    ColmapImage im;
    im.id = std::stoi(w[0]);
    im.q = Eigen::Quaterniond(std::stod(w[1]), std::stod(w[2]), std::stod(w[3]), std::stod(w[4]));
    im.t = Vec3(std::stod(w[5]), std::stod(w[6]), std::stod(w[7]));
    im.camera_id = std::stoi(w[8]);
    im.name = w[9];
    EXPECT_TRUE(k + 1 < lines.size() && lines[k + 1].empty())
        << "no empty 2D point line after image " << im.id;
    out.push_back(im);
  }
  return out;
}

// COLMAP's OPENCV / FULL_OPENCV distortion (colmap/sensor/models/opencv.h),
// written from its formulas, independent of lfsim::CameraModel.
Vec2 colmap_img_from_cam(const ColmapCamera& c, const Vec3& p) {
  const double* k = c.params.data();
  const double u = p.x() / p.z(), v = p.y() / p.z();
  const double u2 = u * u, uv = u * v, v2 = v * v, r2 = u2 + v2, r4 = r2 * r2, r6 = r4 * r2;
  double du, dv;
  if (c.model == "OPENCV") {
    const double radial = k[4] * r2 + k[5] * r4;
    du = u * radial + 2 * k[6] * uv + k[7] * (r2 + 2 * u2);
    dv = v * radial + 2 * k[7] * uv + k[6] * (r2 + 2 * v2);
  } else {
    const double radial = (1 + k[4] * r2 + k[5] * r4 + k[8] * r6) / (1 + k[9] * r2 + k[10] * r4 + k[11] * r6);
    du = u * radial + 2 * k[6] * uv + k[7] * (r2 + 2 * u2) - u;
    dv = v * radial + 2 * k[7] * uv + k[6] * (r2 + 2 * v2) - v;
  }
  return {k[0] * (u + du) + k[2], k[1] * (v + dv) + k[3]};
}

void check_colmap(const fs::path& dir, const Synthetic& s, const CameraModel& cam) {
  const ColmapCamera c = parse_cameras(read_bytes(dir / "export/colmap/cameras.txt"));
  const bool full = cam.dist[4] != 0;
  EXPECT_EQ(c.model, full ? "FULL_OPENCV" : "OPENCV");
  ASSERT_EQ(c.params.size(), full ? 12u : 8u);
  EXPECT_EQ(c.width, cam.width);
  EXPECT_EQ(c.height, cam.height);
  if (full) {
    EXPECT_EQ(c.params[8], cam.dist[4]);
    EXPECT_EQ(c.params[9], 0.0);
    EXPECT_EQ(c.params[10], 0.0);
    EXPECT_EQ(c.params[11], 0.0);
  }
  const auto images = parse_images(read_bytes(dir / "export/colmap/images.txt"));
  ASSERT_EQ(images.size(), s.views.size());
  const std::string pts = read_bytes(dir / "export/colmap/points3D.txt");
  EXPECT_EQ(lines_of(pts).at(0), "# 3D point list with one line of data per point:");

  double worst = 0;
  for (std::size_t i = 0; i < images.size(); ++i) {
    const ColmapImage& im = images[i];
    const ViewSpec& v = s.views[i];
    EXPECT_EQ(im.id, static_cast<int>(i) + 1);
    EXPECT_EQ(im.camera_id, 1);
    EXPECT_EQ(im.name, v.name + ".png");
    EXPECT_NEAR(im.q.norm(), 1.0, 1e-15);
    const Mat3 R_cam_world = im.q.normalized().toRotationMatrix();
    for (double z : {1.5, 4.0})
      for (double x : {-0.4, 0.0, 0.3})
        for (double y : {-0.3, 0.1, 0.35}) {
          const Vec3 X_world = v.T_world_cam * Vec3(x * z, y * z, z);
          // COLMAP: X_cam = R q X + t; pixel centres at +0.5.
          const Vec2 q_colmap = colmap_img_from_cam(c, R_cam_world * X_world + im.t) - Vec2(0.5, 0.5);
          const auto q_lfsim = cam.project(v.T_world_cam.inverse() * X_world);
          ASSERT_TRUE(q_lfsim.has_value());
          worst = std::max(worst, (q_colmap - *q_lfsim).cwiseAbs().maxCoeff());
        }
  }
  EXPECT_LT(worst, 1e-9) << "largest COLMAP vs lfsim reprojection difference, px";
}

CameraModel colmap_camera(double k3) {
  CameraModel c;
  c.width = 1280;
  c.height = 960;
  // fx != fy and an off-centre principal point catch swapped parameters.
  c.fx = 1000.0;
  c.fy = 1002.5;
  c.cx = 639.3;
  c.cy = 481.7;
  c.dist = {-0.08, 0.02, 0.0005, -0.0003, k3};
  c.Check();
  return c;
}

TEST_F(ExportTest, ColmapOpencvMatchesCameraModelOnGrid) {
  const CameraModel cam = colmap_camera(0.0);
  const Synthetic s =
      make_synthetic(cam, grid_views(3, 3, 0.05, 0.05, tilted_rotation(), Vec3(0.7, 1.4, -2.1)),
                     grid_capture(3, 3, 0.05, 0.05));
  write(s);
  export_colmap(dir_, s.dataset, s.truth);
  check_colmap(dir_, s, cam);
}

TEST_F(ExportTest, ColmapFullOpencvFromTruthCameraOnOrbit) {
  const CameraModel cam = colmap_camera(-0.02);
  // No camera in dataset.json: the export takes the truth camera.
  const Synthetic s = make_synthetic(cam, orbit_views(8, Vec3(0.2, 0.5, -1.0), 2.5),
                                     {{"type", "sequential"}, {"path", "orbit"}}, false);
  write(s);
  export_colmap(dir_, s.dataset, s.truth);
  check_colmap(dir_, s, cam);
}

TEST_F(ExportTest, ColmapRejectsImageOutsideImagesFolder) {
  Synthetic s = make_synthetic(colmap_camera(0), orbit_views(3, Vec3::Zero(), 2.0), {{"path", "orbit"}});
  s.dataset["views"][1]["image"] = "elsewhere/view_001.png";
  EXPECT_THROW(export_colmap(dir_, s.dataset, s.truth), InputError);
}

// ---- TUM ---------------------------------------------------------------------

TEST_F(ExportTest, TumPosesAreWorldFromCamera) {
  const Synthetic s = make_synthetic(colmap_camera(0), orbit_views(8, Vec3(0.2, 0.5, -1.0), 2.5),
                                     {{"type", "sequential"}, {"path", "orbit"}});
  write(s);
  export_tum(dir_, s.dataset, s.truth);
  const auto lines = lines_of(read_bytes(dir_ / "export/trajectory.tum"));
  ASSERT_EQ(lines.size(), s.views.size() + 1);
  EXPECT_EQ(lines[0], "# timestamp tx ty tz qx qy qz qw");
  for (std::size_t i = 0; i < s.views.size(); ++i) {
    const auto w = split(lines[i + 1]);
    ASSERT_EQ(w.size(), 8u) << lines[i + 1];
    std::vector<double> x;
    for (const auto& s_ : w) x.push_back(std::stod(s_));
    const ViewSpec& v = s.views[i];
    EXPECT_EQ(x[0], v.time_s);
    // Shortest round-trip text: the camera centre comes back exactly.
    EXPECT_EQ(Vec3(x[1], x[2], x[3]), v.T_world_cam.translation());
    const Eigen::Quaterniond q(x[7], x[4], x[5], x[6]);  // (w, x, y, z)
    EXPECT_GE(q.w(), 0.0);
    EXPECT_NEAR(q.norm(), 1.0, 1e-15);
    const Vec3 axis = q * Vec3::UnitZ();
    EXPECT_LT((axis - v.T_world_cam.linear().col(2)).norm(), 1e-12) << v.name;
    EXPECT_LT((q.toRotationMatrix() - v.T_world_cam.linear()).cwiseAbs().maxCoeff(), 1e-12) << v.name;
  }
}

TEST_F(ExportTest, TumRequiresViewTimes) {
  Synthetic s = make_synthetic(colmap_camera(0), orbit_views(3, Vec3::Zero(), 2.0), {{"path", "orbit"}});
  s.truth["views"][0].erase("time_s");
  EXPECT_THROW(export_tum(dir_, s.dataset, s.truth), InputError);
}

// ---- HCI ---------------------------------------------------------------------

using Ini = std::map<std::string, std::map<std::string, std::string>>;

Ini parse_ini(const std::string& text) {
  Ini ini;
  std::string section;
  for (std::string l : lines_of(text)) {
    const auto b = l.find_first_not_of(" \t"), e = l.find_last_not_of(" \t\r");
    if (b == std::string::npos) continue;
    l = l.substr(b, e - b + 1);
    if (l[0] == '#' || l[0] == ';') continue;
    if (l.front() == '[') {
      EXPECT_EQ(l.back(), ']') << l;
      section = l.substr(1, l.size() - 2);
      continue;
    }
    const auto eq = l.find('=');
    EXPECT_NE(eq, std::string::npos) << l;
    EXPECT_FALSE(section.empty()) << "key outside a section: " << l;
    auto key = l.substr(0, eq), value = l.substr(eq + 1);
    key = key.substr(0, key.find_last_not_of(" \t") + 1);
    const auto vb = value.find_first_not_of(" \t");
    value = vb == std::string::npos ? "" : value.substr(vb);
    EXPECT_FALSE(ini[section].count(key)) << "duplicate key " << key;
    ini[section][key] = value;
  }
  return ini;
}

double number(const Ini& ini, const std::string& section, const std::string& key) {
  const auto s = ini.find(section);
  if (s == ini.end() || !s->second.count(key)) {
    ADD_FAILURE() << "parameters.cfg lacks [" << section << "] " << key;
    return NAN;
  }
  return std::stod(s->second.at(key));
}

// Expected HCI order from the geometry alone: row-major, top-left first as
// seen by the (common) camera orientation: sort by camera-frame y, then x.
std::vector<std::size_t> hci_order_from_positions(const Synthetic& s, int columns) {
  const Mat3 R = s.views[0].T_world_cam.linear();
  std::vector<std::size_t> idx(s.views.size());
  for (std::size_t i = 0; i < idx.size(); ++i) idx[i] = i;
  auto local = [&](std::size_t i) { return Vec3(R.transpose() * s.views[i].T_world_cam.translation()); };
  std::sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) {
    const Vec3 pa = local(a), pb = local(b);
    if (std::abs(pa.y() - pb.y()) > 1e-6) return pa.y() < pb.y();
    return pa.x() < pb.x();
  });
  // Sanity: consecutive cameras in a row step right by one baseline.
  for (std::size_t k = 1; k < idx.size(); ++k)
    if (k % columns) {
      EXPECT_GT(local(idx[k]).x(), local(idx[k - 1]).x());
    }
  return idx;
}

void check_hci(const fs::path& dir, const Synthetic& s, int rows, int columns, double spacing) {
  ASSERT_EQ(hci_refusal(s.dataset, s.truth), "");
  export_hci(dir, s.dataset, s.truth);
  const fs::path out = dir / "export/hci";
  const Ini ini = parse_ini(read_bytes(out / "parameters.cfg"));
  const CameraModel cam = hci_camera();
  EXPECT_EQ(number(ini, "intrinsics", "image_resolution_x_px"), cam.width);
  EXPECT_EQ(number(ini, "intrinsics", "image_resolution_y_px"), cam.height);
  EXPECT_EQ(number(ini, "extrinsics", "num_cams_x"), columns);
  EXPECT_EQ(number(ini, "extrinsics", "num_cams_y"), rows);
  EXPECT_DOUBLE_EQ(number(ini, "extrinsics", "baseline_mm"), spacing * 1000);
  EXPECT_EQ(number(ini, "extrinsics", "focus_distance_m"), 0.0);  // infinity
  // HCI: f_px = focal_length_mm / sensor_size_mm * max(W, H).
  EXPECT_NEAR(number(ini, "intrinsics", "focal_length_mm") / number(ini, "intrinsics", "sensor_size_mm") *
                  std::max(cam.width, cam.height),
              cam.fx, 1e-9);
  for (const char* key : {"fstop"}) number(ini, "intrinsics", key);
  for (const char* key : {"disp_min", "disp_max", "frustum_disp_min", "frustum_disp_max", "depth_map_scale"})
    number(ini, "meta", key);

  // Centre camera: the mean of the camera centres; Blender XYZ Euler angles of
  // the Blender camera axes (x right, y up, z backward).
  Vec3 mean = Vec3::Zero();
  for (const ViewSpec& v : s.views) mean += v.T_world_cam.translation() / static_cast<double>(s.views.size());
  const Vec3 centre(number(ini, "extrinsics", "center_cam_x_m"), number(ini, "extrinsics", "center_cam_y_m"),
                    number(ini, "extrinsics", "center_cam_z_m"));
  EXPECT_LT((centre - mean).norm(), 1e-12);
  const double rx = number(ini, "extrinsics", "center_cam_rx_rad"),
               ry = number(ini, "extrinsics", "center_cam_ry_rad"),
               rz = number(ini, "extrinsics", "center_cam_rz_rad");
  const Mat3 R_euler = (Eigen::AngleAxisd(rz, Vec3::UnitZ()) * Eigen::AngleAxisd(ry, Vec3::UnitY()) *
                        Eigen::AngleAxisd(rx, Vec3::UnitX()))
                           .toRotationMatrix();
  const Mat3 R_blender = s.views[0].T_world_cam.linear() * Vec3(1, -1, -1).asDiagonal();
  EXPECT_LT((R_euler - R_blender).cwiseAbs().maxCoeff(), 1e-12);

  const auto order = hci_order_from_positions(s, columns);
  for (std::size_t k = 0; k < order.size(); ++k) {
    char name[48];
    std::snprintf(name, sizeof name, "input_Cam%03zu.png", k);
    EXPECT_EQ(read_bytes(out / name), read_bytes(dir / "images" / (s.views[order[k]].name + ".png")))
        << name << " should be " << s.views[order[k]].name;
  }
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(out)) {
    ++files;
    const std::string f = e.path().filename().string();
    EXPECT_TRUE(f == "parameters.cfg" || f.rfind("input_Cam", 0) == 0) << "unexpected file " << f;
  }
  EXPECT_EQ(files, order.size() + 1);
}

TEST_F(ExportTest, HciExportsParallelGrid) {
  const Synthetic s = hci_grid();
  write(s);
  check_hci(dir_, s, 3, 3, 0.05);
}

TEST_F(ExportTest, HciExportsNonSquareGridRowMajor) {
  const Synthetic s = hci_grid(2, 3);
  write(s);
  check_hci(dir_, s, 2, 3, 0.05);
}

TEST_F(ExportTest, HciDisparityRangeFromTagCorners) {
  Synthetic s = hci_grid();
  // Tag corners at depths 1.7 and 3.3 m in front of the centre camera:
  // f b / z = 800 * 0.05 / z = 23.53 and 12.12 px -> [12.0, 23.7] after
  // HCI's outward rounding to 0.1 px with a 0.1 px margin.
  const Mat3 R = tilted_rotation();
  const Vec3 c(0.7, 1.4, -2.1);
  Json corners = Json::array();
  for (const Vec3& p : {Vec3(0.1, 0.1, 1.7), Vec3(-0.1, 0.1, 1.7), Vec3(0.2, -0.1, 3.3), Vec3(0, 0, 3.3)}) {
    const Vec3 X = c + R * p;
    corners.push_back({X.x(), X.y(), X.z()});
  }
  // Ignored: a tag behind the cameras.
  Json behind_corners = Json::array();
  for (const Vec3& p : {Vec3(0.1, 0.1, -2), Vec3(-0.1, 0.1, -2), Vec3(-0.1, -0.1, -2), Vec3(0.1, -0.1, -2)}) {
    const Vec3 X = c + R * p;
    behind_corners.push_back({X.x(), X.y(), X.z()});
  }
  for (const auto& [id, cs] : {std::pair<int, Json>{0, corners}, std::pair<int, Json>{1, behind_corners}})
    s.truth["tags"].push_back({{"id", id},
                               {"family", "tag36h11"},
                               {"size", 0.1},
                               {"T_world_tag", to_json(Mat4(Mat4::Identity()))},
                               {"corners_world", cs}});
  write(s);
  export_hci(dir_, s.dataset, s.truth);
  const Ini ini = parse_ini(read_bytes(dir_ / "export/hci/parameters.cfg"));
  EXPECT_EQ(ini.at("meta").at("disp_min"), "12.0");
  EXPECT_EQ(ini.at("meta").at("disp_max"), "23.7");
}

struct RefusalCase {
  std::string name;
  std::string keyword;  // the reason must say what is wrong
  void (*modify)(Synthetic*);
};

void set_camera(Synthetic* s, const CameraModel& c) {
  s->dataset["camera"] = to_json(c);
  s->truth["camera"] = to_json(c);
}

const std::vector<RefusalCase>& refusal_cases() {
  static const std::vector<RefusalCase> cases = {
      {"distortion", "distortion",
       [](Synthetic* s) {
         CameraModel c = hci_camera();
         c.dist = {0.01, 0, 0, 0, 0};
         set_camera(s, c);
       }},
      {"tangential_only", "distortion",
       [](Synthetic* s) {
         CameraModel c = hci_camera();
         c.dist = {0, 0, 0, 1e-6, 0};
         set_camera(s, c);
       }},
      {"fx_ne_fy", "fy",
       [](Synthetic* s) {
         CameraModel c = hci_camera();
         c.fy += 0.5;
         set_camera(s, c);
       }},
      {"off_centre_principal_point", "principal point",
       [](Synthetic* s) {
         CameraModel c = hci_camera();
         c.cx += 0.3;
         set_camera(s, c);
       }},
      {"principal_point_at_w_over_2", "principal point",
       [](Synthetic* s) {
         CameraModel c = hci_camera();
         c.cx = c.width / 2.0;  // COLMAP's centre, not OpenCV's
         c.cy = c.height / 2.0;
         set_camera(s, c);
       }},
      {"non_parallel_grid", "parallel",
       [](Synthetic* s) {
         // Same positions, every camera turned towards a common target.
         const Vec3 target = s->views[4].T_world_cam * Vec3(0, 0, 3.0);
         for (std::size_t i = 0; i < s->views.size(); ++i) {
           const Vec3 pos = s->views[i].T_world_cam.translation();
           Rigid3 T;
           to_rigid(look_at(pos, target, -s->views[4].T_world_cam.linear().col(1)) * mitsuba_to_opencv(), &T);
           s->views[i].T_world_cam = T;
         }
         *s = make_synthetic(hci_camera(), s->views, grid_capture(3, 3, 0.05, 0.05, false));
       }},
      {"orbit", "grid",
       [](Synthetic* s) {
         *s = make_synthetic(hci_camera(), orbit_views(9, Vec3::Zero(), 2.0),
                             {{"type", "sequential"}, {"path", "orbit"}});
       }},
      {"grid_without_grid_block", "capture.grid", [](Synthetic* s) { s->truth["capture"].erase("grid"); }},
      {"unequal_spacing", "spacing",
       [](Synthetic* s) {
         *s = make_synthetic(hci_camera(),
                             grid_views(3, 3, 0.05, 0.06, tilted_rotation(), Vec3(0.7, 1.4, -2.1)),
                             grid_capture(3, 3, 0.05, 0.06));
       }},
      {"off_grid_along_optical_axis", "regular grid",
       [](Synthetic* s) {
         s->views[5].T_world_cam.translation() += s->views[5].T_world_cam.linear().col(2) * 1e-6;
         *s = make_synthetic(hci_camera(), s->views, grid_capture(3, 3, 0.05, 0.05));
       }},
      {"wrong_stated_spacing", "regular grid",
       [](Synthetic* s) {
         s->truth["capture"]["grid"]["spacing"] = {0.04, 0.04};
       }},
      {"linear_images", "sRGB", [](Synthetic* s) { s->dataset["images"]["encoding"] = "linear"; }},
      {"sixteen_bit_images", "8-bit", [](Synthetic* s) { s->dataset["images"]["bits"] = 16; }},
  };
  return cases;
}

TEST_F(ExportTest, HciRefusesIncompatibleDatasets) {
  for (const RefusalCase& rc : refusal_cases()) {
    SCOPED_TRACE(rc.name);
    Synthetic s = hci_grid();
    rc.modify(&s);
    write(s);
    const std::string reason = hci_refusal(s.dataset, s.truth);
    EXPECT_FALSE(reason.empty());
    EXPECT_NE(reason.find(rc.keyword), std::string::npos) << reason;
    EXPECT_NE(reason.find("exports-test"), std::string::npos) << "names the dataset: " << reason;
    EXPECT_NE(reason.find("HCI needs"), std::string::npos) << "says what HCI needs: " << reason;
    try {
      export_hci(dir_, s.dataset, s.truth);
      ADD_FAILURE() << "export_hci accepted " << rc.name;
    } catch (const InputError& e) {
      EXPECT_NE(std::string(e.what()).find(reason), std::string::npos) << e.what();
    }
    EXPECT_FALSE(fs::exists(dir_ / "export/hci/parameters.cfg"));
  }
}

// ---- determinism -------------------------------------------------------------

std::map<std::string, std::string> snapshot(const fs::path& root) {
  std::map<std::string, std::string> files;
  for (const auto& e : fs::recursive_directory_iterator(root))
    if (e.is_regular_file()) files[fs::relative(e.path(), root).generic_string()] = read_bytes(e.path());
  return files;
}

TEST_F(ExportTest, ExportsAreByteIdenticalWhenRepeated) {
  const Synthetic s = hci_grid();
  write(s);
  export_colmap(dir_, s.dataset, s.truth);
  export_tum(dir_, s.dataset, s.truth);
  export_hci(dir_, s.dataset, s.truth);
  const auto first = snapshot(dir_ / "export");
  EXPECT_EQ(first.size(), 3u + 1u + 10u);
  export_colmap(dir_, s.dataset, s.truth);
  export_tum(dir_, s.dataset, s.truth);
  export_hci(dir_, s.dataset, s.truth);
  EXPECT_EQ(snapshot(dir_ / "export"), first);  // also: no temporary files left behind
}

}  // namespace
}  // namespace lfsim::sim
