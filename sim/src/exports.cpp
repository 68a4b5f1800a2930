// Exports of a dataset's ground truth (exports.h). Formats, from their
// reference implementations:
//  - COLMAP text model: Reconstruction::Write{Cameras,Images,Points3D}Text
//    (header lines) and sensor/models (OPENCV: fx fy cx cy k1 k2 p1 p2;
//    FULL_OPENCV: fx fy cx cy k1 k2 p1 p2 k3 k4 k5 k6, radial factor
//    (1 + k1 r^2 + k2 r^4 + k3 r^6) / (1 + k4 r^2 + k5 r^4 + k6 r^6)).
//    Images store cam_from_world; pixel centres at +0.5.
//  - TUM RGB-D trajectory: "timestamp tx ty tz qx qy qz qw", the camera's
//    pose in the world (translation = optical centre).
//  - HCI 4D light field benchmark (Honauer et al., ACCV 2016): the layout
//    written by its Blender add-on (lightfield-analysis/blender-addon:
//    import_export.py, lightfield_simulator.py) and read by its tools
//    (evaluation-toolkit scenes/base_scene.py, python-tools file_io.py).
//    parameters.cfg sections [intrinsics], [extrinsics], [meta]; views
//    input_Cam%03d.png with index row * num_cams_x + column, row 0 at the
//    top and column 0 at the left as seen by the camera (the add-on places
//    camera (i, j) at x = (j - (nx-1)/2) b, y = ((ny-1)/2 - i) b in the
//    Blender camera's x-right, y-up frame); f_px = focal_length_mm /
//    sensor_size_mm * max(W, H) (depth2disp); focus_distance_m = 0 means
//    focused at infinity, i.e. no sensor shift (add-on property doc).
#include "lfsim/sim/exports.h"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <map>
#include <optional>
#include <set>
#include <string>
#include <system_error>
#include <vector>

#include "lfsim/core/camera.h"
#include "lfsim/core/error.h"
#include "lfsim/core/transform.h"

namespace fs = std::filesystem;

namespace lfsim::sim {
namespace {

using formats::Dataset;
using formats::Truth;
using formats::TruthFacet;
using formats::TruthGrid;
using formats::TruthTag;
using formats::TruthView;
using formats::ViewInfo;

constexpr double kHciTol = 1e-9;           // pixels, metres, rotation-matrix entries
constexpr double kHciSensorSizeMm = 35.0;  // nominal: only focal_length_mm / sensor_size_mm matters

// Shortest text that parses back to the same double (std::to_chars); -0 as 0.
std::string num(double v) {
  if (v == 0.0) v = 0.0;
  std::array<char, 64> buf{};
  const auto res = std::to_chars(buf.data(), buf.data() + buf.size(), v);
  LFSIM_CHECK(res.ec == std::errc());
  return std::string(buf.data(), res.ptr);
}

// One decimal, as HCI writes disparity bounds.
std::string tenths(long long k) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", static_cast<double>(k) / 10.0);
  return buf;
}

// Hamilton quaternion of a rotation with w >= 0 (q and -q are the same
// rotation; fixing the sign makes the output deterministic).
Eigen::Quaterniond canonical_quaternion(const Mat3& rotation) {
  Eigen::Quaterniond q(rotation);
  q.normalize();
  if (q.w() < 0) q.coeffs() = -q.coeffs();
  return q;
}

struct ExportView {
  std::string name;
  std::string image;  // as in dataset.json, relative to the dataset folder
  Rigid3 T_world_cam;
  const TruthView* truth_view = nullptr;
  std::optional<formats::RollingShutter> rolling_shutter;  // dataset.json's; absent: a global shutter
};

// Dataset views in dataset order, each with its truth pose (matched by name).
std::vector<ExportView> export_views(const Dataset& dataset, const Truth& truth) {
  if (dataset.views.empty()) throw InputError("dataset.json: 'views' must be a non-empty array");
  std::map<std::string, const TruthView*> by_name;
  for (const TruthView& tv : truth.views) by_name[tv.name] = &tv;
  std::vector<ExportView> out;
  std::set<std::string> seen;
  for (const ViewInfo& dv : dataset.views) {
    ExportView v;
    v.name = dv.name;
    if (!seen.insert(v.name).second) throw InputError("dataset.json: view '" + v.name + "': the name appears twice");
    v.image = dv.file;
    v.rolling_shutter = dv.rolling_shutter;
    const auto it = by_name.find(v.name);
    if (it == by_name.end()) throw InputError("truth.json: no view named '" + v.name + "'");
    v.truth_view = it->second;
    v.T_world_cam = v.truth_view->T_world_cam;
    out.push_back(std::move(v));
  }
  return out;
}

// dataset.json's camera when it has one, else the truth camera.
CameraModel export_camera(const Dataset& dataset, const Truth& truth) {
  return dataset.camera ? *dataset.camera : truth.camera;
}

fs::path make_dir(const fs::path& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw InputError(dir.string() + ": cannot create folder (" + ec.message() + ")");
  return dir;
}

// ---- HCI -------------------------------------------------------------------

struct HciPlan {
  int rows = 0, columns = 0;
  double baseline_m = 0;
  CameraModel camera;
  Rigid3 T_world_centre;               // the grid centre, the common orientation
  std::vector<std::size_t> cam_order;  // indices into views, input_Cam000 first
  std::vector<ExportView> views;
};

std::string dataset_label(const Truth& truth) {
  if (truth.simulation) return "dataset of rig '" + truth.simulation->rig + "'";
  return "the dataset";
}

void join(std::string* out, const std::string& reason) {
  if (!out->empty()) *out += "; ";
  *out += reason;
}

// The grid of the capture: rows, columns, spacing (dx, dy) and the baseline.
// nullptr when there is no usable grid.
const TruthGrid* hci_grid(const Truth& truth, HciPlan* plan, double* dx, double* dy, std::string* reasons) {
  const std::string path = truth.capture ? truth.capture->path : "";
  if (path != "grid") {
    join(reasons, "its capture path is " + (path.empty() ? std::string("not stated") : "'" + path + "'") +
                      ", HCI needs a planar camera grid (path 'grid')");
    return nullptr;
  }
  if (!truth.capture->grid) {
    join(reasons, "truth.json has no capture.grid, HCI needs the grid's rows, columns and spacing");
    return nullptr;
  }
  const TruthGrid& g = *truth.capture->grid;
  if (g.rows < 1 || g.columns < 1) {
    join(reasons, "capture.grid has " + std::to_string(g.rows) + " rows and " + std::to_string(g.columns) +
                      " columns, HCI needs at least one of each");
    return nullptr;
  }
  plan->rows = g.rows;
  plan->columns = g.columns;
  *dx = g.spacing_x;
  *dy = g.spacing_y;
  if (!(*dx > 0) || !(*dy > 0)) {
    join(reasons, "grid spacing [" + num(*dx) + ", " + num(*dy) + "] m is not positive, HCI needs a positive baseline");
    return nullptr;
  }
  if (plan->rows > 1 && plan->columns > 1 && std::abs(*dx - *dy) > kHciTol)
    join(reasons, "grid spacing is " + num(*dx) + " m across and " + num(*dy) +
                      " m down, HCI needs one baseline for both directions");
  // A single row or column has one spacing that matters.
  plan->baseline_m = plan->columns > 1 ? *dx : *dy;
  return &g;
}

// Intrinsics: HCI's cameras are ideal pinholes with square pixels and a
// centred principal point (Blender, no lens shift at infinity focus).
void hci_camera(const CameraModel& c, std::string* reasons) {
  if (std::any_of(c.dist.begin(), c.dist.end(), [](double k) { return k != 0; }))
    join(reasons, "the lens has distortion [k1, k2, p1, p2, k3] = [" + num(c.dist[0]) + ", " + num(c.dist[1]) +
                      ", " + num(c.dist[2]) + ", " + num(c.dist[3]) + ", " + num(c.dist[4]) +
                      "], HCI needs an undistorted pinhole");
  if (std::abs(c.fx - c.fy) > kHciTol)
    join(reasons, "fx = " + num(c.fx) + " differs from fy = " + num(c.fy) + " px (non-square pixels), HCI needs fx = fy");
  const double cx0 = c.width / 2.0 - 0.5, cy0 = c.height / 2.0 - 0.5;
  if (std::abs(c.cx - cx0) > kHciTol || std::abs(c.cy - cy0) > kHciTol)
    join(reasons, "the principal point is (" + num(c.cx) + ", " + num(c.cy) + "), HCI needs the image centre (" +
                      num(cx0) + ", " + num(cy0) + ")");
}

// Images: 8-bit sRGB PNG files.
void hci_images(const Dataset& dataset, std::string* reasons) {
  const std::string& enc = dataset.images.encoding;
  const int bits = dataset.images.bits;
  if (enc != "srgb" || bits != 8)
    join(reasons, "images are " + (enc.empty() ? std::string("of unstated encoding") : "'" + enc + "'") + " " +
                      (bits ? std::to_string(bits) + "-bit" : std::string("of unstated depth")) +
                      ", HCI needs 8-bit sRGB PNG");
}

void hci_png_files(const std::vector<ExportView>& views, std::string* reasons) {
  for (const ExportView& v : views) {
    std::string ext = fs::path(v.image).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char ch) { return std::tolower(ch); });
    if (ext != ".png") {
      join(reasons, "view '" + v.name + "' has image '" + v.image + "', HCI needs PNG files");
      break;
    }
  }
}

// Each view in its own grid cell, parallel cameras on a regular grid in
// their image plane; fills cam_order and the grid centre.
void hci_cells(HciPlan* plan_ptr, double dx, double dy, std::string* reasons) {
  HciPlan& plan = *plan_ptr;
  const int n = plan.rows * plan.columns;
  std::vector<const ExportView*> cells(n, nullptr);
  bool cells_ok = static_cast<int>(plan.views.size()) == n;
  if (!cells_ok)
    join(reasons, std::to_string(plan.views.size()) + " views for a " + std::to_string(plan.rows) + " x " +
                      std::to_string(plan.columns) + " grid, HCI needs one view per grid cell");
  for (const ExportView& v : plan.views) {
    if (!cells_ok) break;
    const TruthView& tv = *v.truth_view;
    if (!tv.grid) {
      join(reasons, "truth view '" + v.name + "' has no grid [row, column], HCI needs each view's cell");
      cells_ok = false;
      break;
    }
    const int r = (*tv.grid)[0], c = (*tv.grid)[1];
    if (r < 0 || r >= plan.rows || c < 0 || c >= plan.columns || cells[r * plan.columns + c]) {
      join(reasons, "truth view '" + v.name + "' has grid cell [" + std::to_string(r) + ", " +
                        std::to_string(c) + "] outside the grid or taken twice, HCI needs each cell once");
      cells_ok = false;
      break;
    }
    cells[r * plan.columns + c] = &v;
  }
  if (cells_ok) {
    // Parallel cameras: every rotation equals the top-left view's.
    const Mat3 R0 = cells[0]->T_world_cam.linear();
    for (const ExportView* v : cells) {
      const double d = (v->T_world_cam.linear() - R0).cwiseAbs().maxCoeff();
      if (d > kHciTol) {
        join(reasons, "view '" + v->name + "' is rotated against view '" + cells[0]->name + "' by " +
                          num(rotation_angle_between(R0, v->T_world_cam.linear())) +
                          " rad (cameras not parallel), HCI needs identical orientations");
        cells_ok = false;
        break;
      }
    }
  }
  if (cells_ok) {
    // Regular grid in the cameras' x-y plane (perpendicular to the optical
    // axis): column c steps dx along x (right), row r steps dy along y (down).
    const Rigid3& T00 = cells[0]->T_world_cam;
    for (int r = 0; r < plan.rows && cells_ok; ++r)
      for (int c = 0; c < plan.columns; ++c) {
        const ExportView* v = cells[r * plan.columns + c];
        const Vec3 expected = T00 * Vec3(c * dx, r * dy, 0.0);
        const double d = (v->T_world_cam.translation() - expected).cwiseAbs().maxCoeff();
        if (d > kHciTol) {
          join(reasons, "view '" + v->name + "' (grid cell [" + std::to_string(r) + ", " +
                            std::to_string(c) + "]) lies " + num(d) +
                            " m off the regular grid of the stated spacing in the image plane, HCI needs "
                            "cameras on a regular grid perpendicular to the optical axis");
          cells_ok = false;
          break;
        }
      }
    if (cells_ok) {
      for (const ExportView* v : cells)
        plan.cam_order.push_back(static_cast<std::size_t>(v - plan.views.data()));
      plan.T_world_centre = T00;
      plan.T_world_centre.translation() =
          T00 * Vec3(0.5 * (plan.columns - 1) * dx, 0.5 * (plan.rows - 1) * dy, 0.0);
    }
  }
}

// Either a plan or the reasons why there is none (all that apply, "; "-separated).
std::optional<HciPlan> hci_plan(const Dataset& dataset, const Truth& truth, std::string* reasons) {
  reasons->clear();
  HciPlan plan;
  double dx = 0, dy = 0;
  const TruthGrid* grid = hci_grid(truth, &plan, &dx, &dy, reasons);
  plan.camera = export_camera(dataset, truth);
  hci_camera(plan.camera, reasons);
  hci_images(dataset, reasons);
  try {
    plan.views = export_views(dataset, truth);
  } catch (const InputError& e) {
    join(reasons, e.what());
    grid = nullptr;
  }
  hci_png_files(plan.views, reasons);
  if (grid) hci_cells(&plan, dx, dy, reasons);
  if (!reasons->empty()) {
    *reasons =
        dataset_label(truth) + " cannot be exported to the HCI 4D light field layout: " + *reasons + ".";
    return std::nullopt;
  }
  LFSIM_CHECK(static_cast<int>(plan.cam_order.size()) == plan.rows * plan.columns);
  return plan;
}

// Blender XYZ Euler angles (R = Rz(rz) Ry(ry) Rx(rx)) of a rotation.
Vec3 euler_xyz(const Mat3& R) {
  const double ry = std::asin(std::clamp(-R(2, 0), -1.0, 1.0));
  if (std::abs(R(2, 0)) < 1.0 - 1e-12)
    return {std::atan2(R(2, 1), R(2, 2)), ry, std::atan2(R(1, 0), R(0, 0))};
  return {std::atan2(-R(1, 2), R(1, 1)), ry, 0.0};  // gimbal lock: rz folded into rx
}

// The known world points of the truth: tag corners, then facet corners.
std::vector<Vec3> world_points(const Truth& truth) {
  std::vector<Vec3> out;
  for (const TruthTag& t : truth.tags)
    if (t.corners_world) out.insert(out.end(), t.corners_world->begin(), t.corners_world->end());
  for (const TruthFacet& f : truth.facets) out.insert(out.end(), f.corners_world.begin(), f.corners_world.end());
  return out;
}

std::string dataset_name(const fs::path& dataset_dir) {
  fs::path p = fs::absolute(dataset_dir).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  return p.filename().string();
}

std::string hci_parameters(const HciPlan& plan, const Truth& truth, const std::string& scene) {
  const CameraModel& c = plan.camera;
  const int max_res = std::max(c.width, c.height);
  // HCI: f_px = focal_length_mm / sensor_size_mm * max(W, H).
  const double focal_length_mm = c.fx * kHciSensorSizeMm / max_res;
  const double f_b = c.fx * plan.baseline_m;  // disparity * depth, px m

  // Disparity range: unshifted parallel cameras see a point at depth z with
  // disparity f b / z between neighbours. The scene's depth range is not in
  // truth.json; the tag and facet corners in front of the centre view are
  // the known points, rounded outwards to 0.1 px with a 0.1 px margin as the
  // add-on does. Without any known point: [-0.1, 0.1].
  const std::vector<Vec3> points = world_points(truth);
  double dmin = INFINITY, dmax = -INFINITY;
  const Rigid3 T_centre_world = plan.T_world_centre.inverse();
  for (const Vec3& X : points) {
    const double z = (T_centre_world * X).z();
    if (z <= 0) continue;
    dmin = std::min(dmin, f_b / z);
    dmax = std::max(dmax, f_b / z);
  }
  long long kmin = -1, kmax = 1;
  if (dmin <= dmax) {
    kmin = static_cast<long long>(std::floor(dmin * 10.0)) - 1;
    kmax = static_cast<long long>(std::ceil(dmax * 10.0)) + 1;
  }

  // center_cam_*: the grid centre (the add-on's light-field container, whose
  // children are the cameras), in lfsim's world frame; rotations are the
  // Blender camera's (x right, y up, z backward) XYZ Euler angles:
  // R_world_blendercam = R_world_cam * diag(1, -1, -1).
  const Mat3 R_blender = plan.T_world_centre.linear() * Vec3(1, -1, -1).asDiagonal();
  const Vec3 euler = euler_xyz(R_blender);
  const Vec3 centre = plan.T_world_centre.translation();

  std::string s;
  s += "# HCI 4D light field benchmark parameters, exported by lfsim.\n";
  s += "# Parallel cameras without sensor shift: focus_distance_m = 0 means focused at\n";
  s += "# infinity (HCI add-on convention), disparity = f_px * baseline / depth.\n";
  s += "# sensor_size_mm is nominal (35); focal_length_mm = fx * sensor_size_mm / max(W, H).\n";
  s += "# fstop: ideal pinhole (everything in focus), written as HCI's 100.\n";
  s += "# center_cam_*: grid centre in lfsim's world frame (not Blender's), Blender camera\n";
  s += "# axes (x right, y up, z backward), XYZ Euler angles.\n";
  s += "# disp_min/disp_max: from the tag and facet corners only (the scene's depth range\n";
  s += "# is unknown); frustum_disp_* repeat them. No ground-truth depth or disparity maps\n";
  s += "# are exported (depth_map_scale = 1). date, authors, contact: unknown (empty);\n";
  s += "# cycles_seed: not a Blender rendering (-1, the add-on's unset value).\n";
  s += "\n[intrinsics]\n";
  s += "focal_length_mm = " + num(focal_length_mm) + "\n";
  s += "image_resolution_x_px = " + std::to_string(c.width) + "\n";
  s += "image_resolution_y_px = " + std::to_string(c.height) + "\n";
  s += "sensor_size_mm = " + num(kHciSensorSizeMm) + "\n";
  s += "fstop = 100\n";
  s += "\n[extrinsics]\n";
  s += "num_cams_x = " + std::to_string(plan.columns) + "\n";
  s += "num_cams_y = " + std::to_string(plan.rows) + "\n";
  s += "baseline_mm = " + num(plan.baseline_m * 1000.0) + "\n";
  s += "focus_distance_m = 0\n";
  s += "center_cam_x_m = " + num(centre.x()) + "\n";
  s += "center_cam_y_m = " + num(centre.y()) + "\n";
  s += "center_cam_z_m = " + num(centre.z()) + "\n";
  s += "center_cam_rx_rad = " + num(euler.x()) + "\n";
  s += "center_cam_ry_rad = " + num(euler.y()) + "\n";
  s += "center_cam_rz_rad = " + num(euler.z()) + "\n";
  s += "\n[meta]\n";
  s += "scene = " + scene + "\n";
  s += "category = lfsim\n";
  s += "date = \n";
#ifdef LFSIM_VERSION
  s += "version = lfsim " LFSIM_VERSION "\n";
#else
  s += "version = lfsim\n";
#endif
  s += "authors = \n";
  s += "contact = \n";
  s += "cycles_seed = -1\n";
  s += "disp_min = " + tenths(kmin) + "\n";
  s += "disp_max = " + tenths(kmax) + "\n";
  s += "frustum_disp_min = " + tenths(kmin) + "\n";
  s += "frustum_disp_max = " + tenths(kmax) + "\n";
  s += "depth_map_scale = 1\n";
  return s;
}

// Byte copy to a temporary name in the destination folder, then rename.
void copy_file_atomic(const fs::path& src, const fs::path& dst) {
  const fs::path tmp =
      dst.parent_path() / ("." + dst.filename().string() + ".tmp" + std::to_string(::getpid()));
  std::error_code ec;
  fs::copy_file(src, tmp, fs::copy_options::overwrite_existing, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw InputError(src.string() + ": cannot copy to " + dst.string());
  }
  fs::rename(tmp, dst, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw InputError(dst.string() + ": cannot rename the copied image into place");
  }
}

std::string hci_cam_name(std::size_t index) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "input_Cam%03zu.png", index);
  return buf;
}

}  // namespace

// ---- COLMAP ----------------------------------------------------------------

void export_colmap(const fs::path& dataset_dir, const Dataset& dataset, const Truth& truth) {
  const CameraModel c = export_camera(dataset, truth);
  const std::vector<ExportView> views = export_views(dataset, truth);
  const fs::path dir = make_dir(dataset_dir / "export" / "colmap");

  // COLMAP puts pixel centres at +0.5: its principal point is ours + 0.5.
  const bool full = c.dist[4] != 0;
  std::string cams = "# Camera list with one line of data per camera:\n";
  cams += "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n";
  cams += "# Number of cameras: 1\n";
  cams += std::string("1 ") + (full ? "FULL_OPENCV " : "OPENCV ") + std::to_string(c.width) + " " +
          std::to_string(c.height) + " " + num(c.fx) + " " + num(c.fy) + " " + num(c.cx + 0.5) + " " +
          num(c.cy + 0.5) + " " + num(c.dist[0]) + " " + num(c.dist[1]) + " " + num(c.dist[2]) + " " +
          num(c.dist[3]);
  // FULL_OPENCV's rational denominator (k4, k5, k6) = 0 is OpenCV's 5-term model.
  if (full) cams += " " + num(c.dist[4]) + " 0 0 0";
  cams += "\n";

  std::string imgs = "# Image list with two lines of data per image:\n";
  imgs += "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n";
  imgs += "#   POINTS2D[] as (X, Y, POINT3D_ID)\n";
  imgs += "# Number of images: " + std::to_string(views.size()) + ", mean observations per image: 0\n";
  for (std::size_t i = 0; i < views.size(); ++i) {
    const ExportView& v = views[i];
    // NAME is relative to COLMAP's image_path, <dataset>/images.
    const fs::path rel = fs::path(v.image).lexically_normal().lexically_relative("images");
    const std::string name = rel.generic_string();
    if (rel.empty() || name == "." || name.rfind("..", 0) == 0)
      throw InputError("dataset.json: view '" + v.name + "': image '" + v.image +
                       "' is not inside images/, which COLMAP's image_path needs");
    if (name.find_first_of(" \t\r\n") != std::string::npos)
      throw InputError("dataset.json: view '" + v.name + "': image '" + v.image +
                       "' contains whitespace, which COLMAP's text format cannot hold");
    const Rigid3 cam_from_world = v.T_world_cam.inverse();
    const Eigen::Quaterniond q = canonical_quaternion(cam_from_world.linear());
    const Vec3 t = cam_from_world.translation();
    imgs += std::to_string(i + 1) + " " + num(q.w()) + " " + num(q.x()) + " " + num(q.y()) + " " +
            num(q.z()) + " " + num(t.x()) + " " + num(t.y()) + " " + num(t.z()) + " 1 " + name + "\n\n";
  }

  std::string pts = "# 3D point list with one line of data per point:\n";
  pts += "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n";
  pts += "# Number of points: 0, mean track length: 0\n";

  write_file_atomic(dir / "cameras.txt", cams);
  write_file_atomic(dir / "images.txt", imgs);
  write_file_atomic(dir / "points3D.txt", pts);
}

// ---- TUM -------------------------------------------------------------------

void export_tum(const fs::path& dataset_dir, const Dataset& dataset, const Truth& truth) {
  const std::vector<ExportView> views = export_views(dataset, truth);
  std::string s = "# timestamp tx ty tz qx qy qz qw\n";
  for (const ExportView& v : views) {
    const TruthView& tv = *v.truth_view;
    if (!tv.time_s) throw InputError("truth.json: view '" + v.name + "': key 'time_s' must be a number");
    const Vec3 c = v.T_world_cam.translation();
    const Eigen::Quaterniond q = canonical_quaternion(v.T_world_cam.linear());
    s += num(*tv.time_s) + " " + num(c.x()) + " " + num(c.y()) + " " + num(c.z()) + " " +
         num(q.x()) + " " + num(q.y()) + " " + num(q.z()) + " " + num(q.w()) + "\n";
  }
  const fs::path dir = make_dir(dataset_dir / "export");
  write_file_atomic(dir / "trajectory.tum", s);
}

// ---- HCI -------------------------------------------------------------------

std::string hci_refusal(const Dataset& dataset, const Truth& truth) {
  std::string reasons;
  hci_plan(dataset, truth, &reasons);
  return reasons;
}

void export_hci(const fs::path& dataset_dir, const Dataset& dataset, const Truth& truth) {
  std::string reasons;
  const std::optional<HciPlan> plan = hci_plan(dataset, truth, &reasons);
  if (!plan) throw InputError(SourceLocation{dataset_dir.string()}, reasons);
  const fs::path dir = make_dir(dataset_dir / "export" / "hci");

  std::set<std::string> written;
  for (std::size_t i = 0; i < plan->cam_order.size(); ++i) {
    const std::string name = hci_cam_name(i);
    copy_file_atomic(dataset_dir / plan->views[plan->cam_order[i]].image, dir / name);
    written.insert(name);
  }
  // Views of an earlier, larger export would be read as part of this grid
  // (HCI's readers list input_*.png).
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(dir, ec)) {
    const std::string f = e.path().filename().string();
    if (f.rfind("input_Cam", 0) == 0 && e.path().extension() == ".png" && !written.count(f))
      fs::remove(e.path(), ec);
  }
  write_file_atomic(dir / "parameters.cfg", hci_parameters(*plan, truth, dataset_name(dataset_dir)));
}

// ---- EuRoC / ASL and Kalibr --------------------------------------------------
//  - EuRoC MAV dataset (Burri et al., IJRR 2016), ASL folder layout:
//    mav0/<sensor>/{data.csv, sensor.yaml, data/}; cam data.csv
//    "#timestamp [ns],filename"; sensor.yaml with T_BS {cols, rows, data}
//    (row-major), rate_hz, resolution, camera_model pinhole, intrinsics
//    [fu, fv, cu, cv], distortion_model radial-tangential,
//    distortion_coefficients [k1, k2, p1, p2]; state_groundtruth_estimate0
//    rows: timestamp, p_RS_R, q_RS (w first), v_RS_R, b_w_RS_S, b_a_RS_S.
//  - Kalibr (ethz-asl/kalibr wiki "YAML formats", "Calibration targets"):
//    camchain camK {camera_model, intrinsics [fu fv pu pv], distortion_model,
//    distortion_coeffs, T_cn_cnm1 (cam n-1 to cam n coordinates), rostopic,
//    resolution [w h]}; aprilgrid {tagCols, tagRows, tagSize, tagSpacing}.
// Both put the centre of pixel (0, 0) at (0, 0), as OpenCV and lfsim do
// (docs/conventions.md): the intrinsics are written unchanged.
//  - Rolling shutter: EuRoC's sensor.yaml has no key for it (its cameras are
//    global shutters) and Kalibr's own camchain none either: its
//    kalibr_calibrate_rs_cameras (models pinhole-radtan-rs, ...) prints the
//    line delay it estimates. Its model (aslam_cv RollingShutter::
//    temporalOffset = lineDelay * y) times image row y at the image's
//    timestamp + lineDelay * y: the timestamp is row 0's time, as lfsim's
//    frame_start_s. The camchain key read by Kalibr's rolling-shutter
//    camera-IMU calibration (the JzHuai0108/kalibr fork, its ConfigReader and
//    the OKVIS-based estimators that read its camchain) is
//    camK.line_delay_nanoseconds, an integer >= 0 (0: global shutter); in
//    sensor.yaml lfsim writes its own line_delay_s (docs/dataset.md).

std::string radtan_refusal(const CameraModel& c, const std::string& format) {
  if (c.dist[4] == 0) return {};
  return "the camera's k3 = " + num(c.dist[4]) + ", but " + format +
         "'s radial-tangential model has four coefficients [k1, k2, p1, p2]: expected k3 = 0";
}

namespace {

constexpr double kKalibrGridTol = 1e-9;  // metres and rotation-matrix entries

void require_radtan(const CameraModel& c, const std::string& format) {
  const std::string why = radtan_refusal(c, format);
  if (!why.empty()) throw InputError("dataset.json: camera.dist: " + why);
}

std::string yaml_list(const std::vector<double>& v, const char* sep = ", ") {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? sep : "") + num(v[i]);
  return s + "]";
}

bool several_cameras(const Truth& truth, const std::vector<ExportView>& views) {
  return truth.capture && truth.capture->type == "array" && views.size() > 1;
}

// The line delay of the views' camera: dataset.json's rolling_shutter, which
// every view must then have, with one delay and its frame start at the view's
// time_s (row 0's time, docs/dataset.md); nullopt for a global shutter.
std::optional<double> export_line_delay(const std::vector<ExportView>& views) {
  const auto rolling = std::count_if(views.begin(), views.end(), [](const ExportView& v) { return v.rolling_shutter; });
  if (rolling == 0) return std::nullopt;
  if (rolling != static_cast<long>(views.size()))
    throw InputError("dataset.json: " + std::to_string(rolling) + " of " + std::to_string(views.size()) +
                     " views have 'rolling_shutter': expected all or none (one camera, one shutter)");
  const double d = views[0].rolling_shutter->line_delay_s;
  for (const ExportView& v : views) {
    const formats::RollingShutter& rs = *v.rolling_shutter;
    if (rs.line_delay_s != d)
      throw InputError("dataset.json: view '" + v.name + "': rolling_shutter.line_delay_s = " + num(rs.line_delay_s) +
                       ": expected view '" + views[0].name + "''s " + num(d) + " (one camera, one line delay)");
    if (v.truth_view->time_s && *v.truth_view->time_s != rs.frame_start_s)
      throw InputError("dataset.json: view '" + v.name + "': rolling_shutter.frame_start_s = " +
                       num(rs.frame_start_s) + ": expected truth.json's time_s " + num(*v.truth_view->time_s) +
                       " (the frame starts at the view's time, row 0's)");
  }
  return d;
}

// Nanosecond timestamps of the views: their time_s (a rolling shutter's
// frame start, row 0's time), or kEurocFramePeriodS apart when no view has
// one.
std::vector<long long> euroc_timestamps(const std::vector<ExportView>& views, bool sequential) {
  const auto time_of = [](const ExportView& v) -> std::optional<double> {
    return v.rolling_shutter ? v.rolling_shutter->frame_start_s : v.truth_view->time_s;
  };
  const auto timed = std::count_if(views.begin(), views.end(), [&](const ExportView& v) { return time_of(v).has_value(); });
  if (timed != 0 && timed != static_cast<long>(views.size()))
    throw InputError("truth.json: " + std::to_string(timed) + " of " + std::to_string(views.size()) +
                     " views have 'time_s': expected all or none (EuRoC needs every frame's time)");
  std::vector<long long> out;
  for (std::size_t i = 0; i < views.size(); ++i) {
    const double t = timed ? *time_of(views[i]) : static_cast<double>(i) * kEurocFramePeriodS;
    if (!(t >= 0 && t < 9.2e9))
      throw InputError("truth.json: view '" + views[i].name + "': time_s = " + num(t) +
                       ": EuRoC timestamps are non-negative nanoseconds below 2^63 (expected 0 <= time_s < 9.2e9)");
    out.push_back(std::llround(t * 1e9));
    if (sequential && i > 0 && out[i] <= out[i - 1])
      throw InputError("truth.json: view '" + views[i].name + "': timestamp " + std::to_string(out[i]) +
                       " ns does not follow view '" + views[i - 1].name + "' (" + std::to_string(out[i - 1]) +
                       " ns): EuRoC needs increasing, distinct frame times");
  }
  return out;
}

std::string euroc_sensor_yaml(const CameraModel& c, const Rigid3& T_body_cam, double rate_hz, const std::string& comment,
                              std::optional<double> line_delay_s) {
  const Mat4 T = T_body_cam.matrix();
  std::string s = "# General sensor definitions.\nsensor_type: camera\ncomment: " + comment + "\n\n";
  s += "# Sensor extrinsics wrt. the body-frame (body = cam0).\nT_BS:\n  cols: 4\n  rows: 4\n  data: [";
  for (int r = 0; r < 4; ++r)
    for (int k = 0; k < 4; ++k) s += num(T(r, k)) + (r == 3 && k == 3 ? "]\n" : k == 3 ? ",\n         " : ", ");
  s += "\n# Camera specific definitions.\n";
  s += "rate_hz: " + num(rate_hz) + "\n";
  s += "resolution: [" + std::to_string(c.width) + ", " + std::to_string(c.height) + "]\n";
  s += "camera_model: pinhole\n";
  s += "intrinsics: " + yaml_list({c.fx, c.fy, c.cx, c.cy}) + " #fu, fv, cu, cv\n";
  s += "distortion_model: radial-tangential\n";
  s += "distortion_coefficients: " + yaml_list({c.dist[0], c.dist[1], c.dist[2], c.dist[3]}) + "\n";
  // EuRoC's sensor.yaml has no rolling-shutter key (its cameras have a global
  // shutter): lfsim's own, in seconds as dataset.json states it. Kalibr's and
  // aslam's model: row y is read line delay x y after the image's timestamp.
  if (line_delay_s)
    s += "\n# Rolling shutter (lfsim's key; EuRoC defines none): image row r is exposed at the data.csv\n"
         "# timestamp (row 0's time) + r * line_delay_s.\n"
         "line_delay_s: " + num(*line_delay_s) + "\n";
  return s;
}

// One camera folder: images copied to data/<ns>.png, data.csv, sensor.yaml;
// files of an earlier export that this one did not write are removed.
void euroc_camera(const fs::path& cam_dir, const fs::path& dataset_dir, const std::vector<const ExportView*>& frames,
                  const std::vector<long long>& stamps, const std::string& sensor_yaml) {
  const fs::path data = make_dir(cam_dir / "data");
  std::string csv = "#timestamp [ns],filename\n";
  std::set<std::string> written;
  for (std::size_t i = 0; i < frames.size(); ++i) {
    const std::string name = std::to_string(stamps[i]) + ".png";
    copy_file_atomic(dataset_dir / frames[i]->image, data / name);
    written.insert(name);
    csv += std::to_string(stamps[i]) + "," + name + "\n";
  }
  std::error_code ec;
  for (const fs::directory_entry& e : fs::directory_iterator(data, ec))
    if (!written.count(e.path().filename().string())) fs::remove(e.path(), ec);
  write_file_atomic(cam_dir / "data.csv", csv);
  write_file_atomic(cam_dir / "sensor.yaml", sensor_yaml);
}

// Velocity of the body at each row: central differences of the positions
// (one-sided at the ends), zero for a single row.
std::vector<Vec3> finite_difference_velocity(const std::vector<Vec3>& p, const std::vector<long long>& ns) {
  std::vector<Vec3> v(p.size(), Vec3::Zero());
  if (p.size() < 2) return v;
  for (std::size_t i = 0; i < p.size(); ++i) {
    const std::size_t a = i == 0 ? 0 : i - 1, b = i + 1 == p.size() ? i : i + 1;
    v[i] = (p[b] - p[a]) / (static_cast<double>(ns[b] - ns[a]) * 1e-9);
  }
  return v;
}

std::string euroc_groundtruth(const std::vector<const ExportView*>& rows, const std::vector<long long>& ns) {
  std::string s =
      "#timestamp, p_RS_R_x [m], p_RS_R_y [m], p_RS_R_z [m], q_RS_w [], q_RS_x [], q_RS_y [], q_RS_z [], "
      "v_RS_R_x [m s^-1], v_RS_R_y [m s^-1], v_RS_R_z [m s^-1], b_w_RS_S_x [rad s^-1], b_w_RS_S_y [rad s^-1], "
      "b_w_RS_S_z [rad s^-1], b_a_RS_S_x [m s^-2], b_a_RS_S_y [m s^-2], b_a_RS_S_z [m s^-2]\n";
  std::vector<Vec3> p;
  for (const ExportView* v : rows) p.push_back(v->T_world_cam.translation());
  const std::vector<Vec3> vel = finite_difference_velocity(p, ns);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const Eigen::Quaterniond q = canonical_quaternion(rows[i]->T_world_cam.linear());
    s += std::to_string(ns[i]) + "," + num(p[i].x()) + "," + num(p[i].y()) + "," + num(p[i].z()) + "," +
         num(q.w()) + "," + num(q.x()) + "," + num(q.y()) + "," + num(q.z()) + "," + num(vel[i].x()) + "," +
         num(vel[i].y()) + "," + num(vel[i].z()) + ",0,0,0,0,0,0\n";
  }
  return s;
}

std::string kalibr_camera(const CameraModel& c, int index, const std::optional<Rigid3>& T_cn_cnm1,
                          std::optional<double> line_delay_s) {
  std::string s = "cam" + std::to_string(index) + ":\n";
  s += "  camera_model: pinhole\n";
  s += "  intrinsics: " + yaml_list({c.fx, c.fy, c.cx, c.cy}) + "\n";
  s += "  distortion_model: radtan\n";
  s += "  distortion_coeffs: " + yaml_list({c.dist[0], c.dist[1], c.dist[2], c.dist[3]}) + "\n";
  if (T_cn_cnm1) {
    const Mat4 T = T_cn_cnm1->matrix();
    s += "  T_cn_cnm1:\n";
    for (int r = 0; r < 4; ++r) s += "  - " + yaml_list({T(r, 0), T(r, 1), T(r, 2), T(r, 3)}) + "\n";
  }
  s += "  rostopic: /cam" + std::to_string(index) + "/image_raw\n";
  s += "  resolution: [" + std::to_string(c.width) + ", " + std::to_string(c.height) + "]\n";
  // An integer number of nanoseconds, as the readers of this key require.
  if (line_delay_s) s += "  line_delay_nanoseconds: " + std::to_string(std::llround(*line_delay_s * 1e9)) + "\n";
  return s;
}

// Tags by id, with the common family and size checked; empty on failure.
std::vector<const TruthTag*> kalibr_tags(const Truth& truth, std::string* reason) {
  std::vector<const TruthTag*> by_id(truth.tags.size(), nullptr);
  if (truth.tags.size() < 2) {
    *reason = std::to_string(truth.tags.size()) + " tag(s) in truth.json; an AprilGrid needs at least two";
    return {};
  }
  for (const TruthTag& t : truth.tags) {
    if (t.family != "tag36h11") {
      *reason = "tag " + std::to_string(t.id) + " is of family '" + t.family + "'; Kalibr's AprilGrid uses tag36h11";
      return {};
    }
    if (std::abs(t.size - truth.tags.front().size) > kKalibrGridTol) {
      *reason = "tags " + std::to_string(truth.tags.front().id) + " and " + std::to_string(t.id) +
                " differ in size (" + num(truth.tags.front().size) + " and " + num(t.size) +
                " m); an AprilGrid has one tagSize";
      return {};
    }
    if (t.id < 0 || t.id >= static_cast<int>(by_id.size()) || by_id[t.id]) {
      *reason = "tag ids are not 0.." + std::to_string(by_id.size() - 1) + " each once (tag " +
                std::to_string(t.id) + "); an AprilGrid numbers its tags from 0";
      return {};
    }
    by_id[t.id] = &t;
  }
  return by_id;
}

// How many tags, by id from 0, fit `cols` columns: tag id at (c, -r)
// pitches in tag 0's (x right, y down) frame, with tag 0's orientation.
// *miss describes the first that does not.
std::size_t kalibr_fits(const std::vector<const TruthTag*>& tags, int cols, double pitch, std::string* miss) {
  const Rigid3& T0 = tags[0]->T_world_tag;
  for (std::size_t id = 0; id < tags.size(); ++id) {
    const int r = static_cast<int>(id) / cols, c = static_cast<int>(id) % cols;
    const Vec3 expected = T0 * Vec3(c * pitch, -r * pitch, 0.0);
    const double dp = (tags[id]->T_world_tag.translation() - expected).cwiseAbs().maxCoeff();
    const double dr = (tags[id]->T_world_tag.linear() - T0.linear()).cwiseAbs().maxCoeff();
    if (dp > kKalibrGridTol || dr > kKalibrGridTol) {
      *miss = "tag " + std::to_string(id) + " lies " + num(dp) + " m off its cell (row " + std::to_string(r) +
              ", column " + std::to_string(c) + ") and is rotated by " +
              num(rotation_angle_between(T0.linear(), tags[id]->T_world_tag.linear())) + " rad against tag 0";
      return id;
    }
  }
  return tags.size();
}

}  // namespace

std::optional<KalibrGrid> kalibr_target(const Truth& truth, std::string* reason) {
  reason->clear();
  const std::vector<const TruthTag*> tags = kalibr_tags(truth, reason);
  if (tags.empty()) return std::nullopt;
  const int n = static_cast<int>(tags.size());
  const double size = tags[0]->size;
  std::string worst;  // the miss of the column count that fits the most tags
  std::size_t most = 0;
  // Columns: every divisor of n. The pitch is the step from tag 0 to tag 1,
  // its right neighbour (or, with one column, the tag above it).
  const double pitch = (tags[1]->T_world_tag.translation() - tags[0]->T_world_tag.translation()).norm();
  if (!(pitch > size + kKalibrGridTol)) {
    *reason = "tags 0 and 1 are " + num(pitch) + " m apart, not more than their size " + num(size) +
              " m; AprilGrid tags do not touch or overlap";
    return std::nullopt;
  }
  for (int cols = n; cols >= 1; --cols) {
    if (n % cols) continue;
    std::string miss;
    const std::size_t fit = kalibr_fits(tags, cols, pitch, &miss);
    if (fit == tags.size()) return KalibrGrid{n / cols, cols, size, pitch / size - 1.0};
    if (fit > most) most = fit, worst = miss;
  }
  *reason = "the " + std::to_string(n) + " tags do not form a regular AprilGrid (ids row by row from the bottom "
            "left as printed, one pitch, one orientation" + (worst.empty() ? std::string() : "; " + worst) + ")";
  return std::nullopt;
}

void export_euroc(const fs::path& dataset_dir, const Dataset& dataset, const Truth& truth) {
  const CameraModel c = export_camera(dataset, truth);
  require_radtan(c, "EuRoC");
  const std::vector<ExportView> views = export_views(dataset, truth);
  for (const ExportView& v : views)
    if (fs::path(v.image).extension() != ".png")
      throw InputError("dataset.json: view '" + v.name + "': image '" + v.image + "': EuRoC expects PNG images");
  const bool array = several_cameras(truth, views);
  const std::optional<double> line_delay = export_line_delay(views);
  const std::vector<long long> ns = euroc_timestamps(views, !array);
  const fs::path mav = make_dir(dataset_dir / "export" / "euroc" / "mav0");
  const std::string rig = truth.simulation ? "rig '" + truth.simulation->rig + "'" : std::string("lfsim dataset");
  std::vector<const ExportView*> gt_rows;
  std::vector<long long> gt_ns;
  if (!array) {
    std::vector<const ExportView*> frames;
    for (const ExportView& v : views) frames.push_back(&v);
    // rate_hz: the median frame interval (one view: the nominal frame period).
    std::vector<long long> dt;
    for (std::size_t i = 1; i < ns.size(); ++i) dt.push_back(ns[i] - ns[i - 1]);
    std::nth_element(dt.begin(), dt.begin() + dt.size() / 2, dt.end());
    const double rate = dt.empty() ? 1.0 / kEurocFramePeriodS : 1e9 / static_cast<double>(dt[dt.size() / 2]);
    euroc_camera(mav / "cam0", dataset_dir, frames, ns,
                 euroc_sensor_yaml(c, Rigid3::Identity(), rate, "lfsim camera, " + rig, line_delay));
    gt_rows = frames;
    gt_ns = ns;
  } else {
    // One camera per view, all one capture; body = cam0.
    const Rigid3 T_cam0_world = views[0].T_world_cam.inverse();
    for (std::size_t k = 0; k < views.size(); ++k)
      euroc_camera(mav / ("cam" + std::to_string(k)), dataset_dir, {&views[k]}, {ns[k]},
                   euroc_sensor_yaml(c, T_cam0_world * views[k].T_world_cam, 1.0 / kEurocFramePeriodS,
                                     "lfsim array camera '" + views[k].name + "', " + rig, line_delay));
    gt_rows = {&views[0]};
    gt_ns = {ns[0]};
  }
  // Camera folders of an earlier, larger array export would read as cameras of this one.
  std::error_code ec;
  for (std::size_t k = array ? views.size() : 1; fs::exists(mav / ("cam" + std::to_string(k)), ec); ++k)
    fs::remove_all(mav / ("cam" + std::to_string(k)), ec);
  const fs::path gt = make_dir(mav / "state_groundtruth_estimate0");
  write_file_atomic(gt / "data.csv", euroc_groundtruth(gt_rows, gt_ns));
}

void export_kalibr(const fs::path& dataset_dir, const Dataset& dataset, const Truth& truth) {
  const CameraModel c = export_camera(dataset, truth);
  require_radtan(c, "Kalibr");
  const std::vector<ExportView> views = export_views(dataset, truth);
  const std::size_t n = several_cameras(truth, views) ? views.size() : 1;
  const std::optional<double> line_delay = export_line_delay(views);
  std::string chain = "# Kalibr camera chain, exported by lfsim: pinhole-radtan, OpenCV pixel centres.\n";
  if (line_delay)
    chain += "# Rolling shutter: line_delay_nanoseconds (" + num(*line_delay) +
             " s rounded to the ns) as Kalibr's rolling-shutter\n# camera-IMU calibration reads it; row y is read "
             "line delay x y after the image timestamp (row 0).\n";
  if (n > 1) chain += "# One camera per array view in dataset.json's order (cam0 = '" + views[0].name + "').\n";
  for (std::size_t k = 0; k < n; ++k) {
    std::optional<Rigid3> T_cn_cnm1;
    if (k > 0) T_cn_cnm1 = views[k].T_world_cam.inverse() * views[k - 1].T_world_cam;
    chain += kalibr_camera(c, static_cast<int>(k), T_cn_cnm1, line_delay);
  }
  const fs::path dir = make_dir(dataset_dir / "export" / "kalibr");
  write_file_atomic(dir / "camchain.yaml", chain);

  std::string reason;
  const std::optional<KalibrGrid> grid = kalibr_target(truth, &reason);
  std::error_code ec;
  if (grid) {
    std::string t = "target_type: 'aprilgrid'\n";
    t += "tagCols: " + std::to_string(grid->cols) + "\n";
    t += "tagRows: " + std::to_string(grid->rows) + "\n";
    t += "tagSize: " + num(grid->tag_size) + "\n";
    t += "tagSpacing: " + num(grid->tag_spacing) + "\n";
    write_file_atomic(dir / "target.yaml", t);
    fs::remove(dir / "target_note.txt", ec);
  } else {
    write_file_atomic(dir / "target_note.txt", "No Kalibr target.yaml: " + reason + ".\n");
    fs::remove(dir / "target.yaml", ec);
  }
}

}  // namespace lfsim::sim
