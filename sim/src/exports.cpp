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

}  // namespace lfsim::sim
