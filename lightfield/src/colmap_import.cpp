// COLMAP text models as posed captures (docs/lightfield.md, "COLMAP and HCI
// input"). The formats as COLMAP's Reconstruction::Read{Cameras,Images,
// Points3D}Text read them and sensor/models.h defines the cameras:
//  - cameras.txt: CAMERA_ID MODEL WIDTH HEIGHT PARAMS[], one line each.
//  - images.txt: two lines per image, IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID
//    NAME (q, t: cam_from_world, Hamilton quaternion) and the 2-D points
//    line (X Y POINT3D_ID triples), which may be empty.
//  - points3D.txt: POINT3D_ID X Y Z R G B ERROR TRACK[] (IMAGE_ID POINT2D_IDX pairs).
//  Comment lines start with '#'. Pixel centres are at +0.5 (COLMAP's image
//  origin is the corner of the first pixel): our cx = COLMAP's cx - 0.5,
//  the inverse of sim/src/exports.cpp's export.
// Camera models map onto lfsim's (OpenCV k1, k2, p1, p2, k3) only where the
// map is exact: SIMPLE_PINHOLE, PINHOLE, SIMPLE_RADIAL (k1 = k), RADIAL,
// OPENCV, and FULL_OPENCV with k4 = k5 = k6 = 0 (its rational denominator
// 1 + k4 r^2 + k5 r^4 + k6 r^6 is then 1).
#include <algorithm>
#include <cmath>
#include <map>
#include <set>
#include <string>
#include <vector>

#include "capture_internal.h"
#include "import_text.h"
#include "lfsim/core/error.h"

namespace lfsim::lightfield::detail {

namespace fs = std::filesystem;

namespace {

struct ColmapModel {
  const char* name;
  int params;
  const char* param_names;
};

constexpr ColmapModel kMappedModels[] = {
    {"SIMPLE_PINHOLE", 3, "f cx cy"},
    {"PINHOLE", 4, "fx fy cx cy"},
    {"SIMPLE_RADIAL", 4, "f cx cy k"},
    {"RADIAL", 5, "f cx cy k1 k2"},
    {"OPENCV", 8, "fx fy cx cy k1 k2 p1 p2"},
    {"FULL_OPENCV", 12, "fx fy cx cy k1 k2 p1 p2 k3 k4 k5 k6"},
};

// COLMAP's other models and why none maps exactly onto a pinhole with
// Brown-Conrady distortion.
const char* refused_model_reason(const std::string& name) {
  static const std::map<std::string, const char*> reasons = {
      {"SIMPLE_RADIAL_FISHEYE", "a fisheye (equidistant) projection"},
      {"RADIAL_FISHEYE", "a fisheye (equidistant) projection"},
      {"OPENCV_FISHEYE", "a fisheye (equidistant) projection with Kannala-Brandt terms"},
      {"THIN_PRISM_FISHEYE", "a fisheye projection with thin-prism terms"},
      {"RAD_TAN_THIN_PRISM_FISHEYE", "a fisheye projection with thin-prism terms"},
      {"FOV", "the FOV (arctangent) distortion of Devernay and Faugeras"},
      {"SIMPLE_DIVISION", "the division distortion model"},
      {"DIVISION", "the division distortion model"},
  };
  const auto it = reasons.find(name);
  return it == reasons.end() ? nullptr : it->second;
}

std::string supported_names() {
  std::string s;
  for (const ColmapModel& m : kMappedModels) s += std::string(s.empty() ? "" : ", ") + m.name;
  return s;
}

std::string num_text(double v) {
  std::ostringstream os;
  os.precision(17);
  os << v;
  return os.str();
}

// One cameras.txt line (already split) as lfsim's camera model.
CameraModel colmap_camera(const std::vector<std::string>& f, const SourceLocation& at) {
  const std::string& id = f[0];
  const std::string& name = f[1];
  const ColmapModel* model = nullptr;
  for (const ColmapModel& m : kMappedModels)
    if (name == m.name) model = &m;
  if (!model) {
    if (const char* why = refused_model_reason(name))
      throw InputError(at, "camera " + id + ": COLMAP camera model " + name + " is " + why +
                               ", which lfsim's camera model (pinhole with OpenCV k1 k2 p1 p2 k3) cannot "
                               "represent exactly; supported: " + supported_names());
    throw InputError(at, "camera " + id + ": '" + name + "' is not a COLMAP camera model (expected one of " +
                             supported_names() + ")");
  }
  if (static_cast<int>(f.size()) != 4 + model->params)
    throw InputError(at, "camera " + id + " (" + name + "): expected CAMERA_ID MODEL WIDTH HEIGHT and " +
                             std::to_string(model->params) + " parameters (" + model->param_names + "), found " +
                             std::to_string(f.size()) + " fields");
  CameraModel c;
  const long long w = parse_integer(f[2], at, "camera " + id + " WIDTH");
  const long long h = parse_integer(f[3], at, "camera " + id + " HEIGHT");
  if (w <= 0 || h <= 0 || w > 1'000'000 || h > 1'000'000)
    throw InputError(at, "camera " + id + ": size " + f[2] + " x " + f[3] + " px, expected positive WIDTH and HEIGHT");
  c.width = static_cast<int>(w);
  c.height = static_cast<int>(h);
  std::vector<double> p;
  std::istringstream names(model->param_names);
  for (int k = 0; k < model->params; ++k) {
    std::string pname;
    names >> pname;
    p.push_back(parse_number(f[4 + k], at, "camera " + id + " (" + name + ") parameter " + pname));
  }
  const std::string m = name;
  if (m == "SIMPLE_PINHOLE" || m == "SIMPLE_RADIAL" || m == "RADIAL") {
    c.fx = c.fy = p[0];
    c.cx = p[1];
    c.cy = p[2];
    if (m != "SIMPLE_PINHOLE") c.dist[0] = p[3];
    if (m == "RADIAL") c.dist[1] = p[4];
  } else {
    c.fx = p[0];
    c.fy = p[1];
    c.cx = p[2];
    c.cy = p[3];
    if (m != "PINHOLE")
      for (int k = 0; k < 4; ++k) c.dist[k] = p[4 + k];
    if (m == "FULL_OPENCV") {
      if (p[9] != 0 || p[10] != 0 || p[11] != 0)
        throw InputError(at, "camera " + id + " (FULL_OPENCV): k4, k5, k6 = " + num_text(p[9]) + ", " +
                                 num_text(p[10]) + ", " + num_text(p[11]) +
                                 ": the rational denominator 1 + k4 r^2 + k5 r^4 + k6 r^6 has no exact counterpart "
                                 "in lfsim's camera model (OpenCV k1 k2 p1 p2 k3); only k4 = k5 = k6 = 0 maps exactly");
      c.dist[4] = p[8];
    }
  }
  // COLMAP's pixel centres are at +0.5, ours at integers.
  c.cx -= 0.5;
  c.cy -= 0.5;
  try {
    c.Check();
  } catch (const InputError& e) {
    std::string why = e.detail();
    if (why.rfind("camera: ", 0) == 0) why = why.substr(8);
    throw InputError(at, "camera " + id + " (" + name + "): " + why);
  }
  return c;
}

std::map<long long, CameraModel> read_cameras(const fs::path& file) {
  std::map<long long, CameraModel> out;
  std::map<long long, int> line_of;
  for (const TextLine& l : read_lines(file)) {
    if (l.text.empty() || l.text[0] == '#') continue;
    const SourceLocation at{file.string(), l.number};
    const std::vector<std::string> f = split_fields(l.text);
    if (f.size() < 4)
      throw InputError(at, "expected CAMERA_ID MODEL WIDTH HEIGHT PARAMS[], found " + std::to_string(f.size()) +
                               " field" + (f.size() == 1 ? "" : "s"));
    const long long id = parse_integer(f[0], at, "CAMERA_ID");
    const CameraModel c = colmap_camera(f, at);
    if (!out.emplace(id, c).second)
      throw InputError(at, "camera " + f[0] + " is defined twice (first on line " + std::to_string(line_of[id]) + ")");
    line_of[id] = l.number;
  }
  if (out.empty()) throw InputError(file.string() + ": no cameras (expected CAMERA_ID MODEL WIDTH HEIGHT PARAMS[] lines)");
  return out;
}

struct ColmapImage {
  long long id = 0;
  long long camera_id = 0;
  Rigid3 T_world_cam = Rigid3::Identity();
  std::string name;
  int line = 0;
};

// The 2-D points line after an image line: X Y POINT3D_ID triples.
void check_points2d(const TextLine& l, const SourceLocation& at, long long image_id, int image_line) {
  const std::vector<std::string> f = split_fields(l.text);
  if (f.size() % 3 != 0)
    throw InputError(at, "expected the 2-D points of image " + std::to_string(image_id) + " (line " +
                             std::to_string(image_line) + ") as X Y POINT3D_ID triples, found " +
                             std::to_string(f.size()) + " fields (every image takes two lines; the second may be empty)");
  for (std::size_t k = 0; k < f.size(); k += 3) {
    parse_number(f[k], at, "POINTS2D X");
    parse_number(f[k + 1], at, "POINTS2D Y");
    parse_integer(f[k + 2], at, "POINTS2D POINT3D_ID");
  }
}

ColmapImage parse_image_line(const TextLine& l, const SourceLocation& at,
                             const std::map<long long, CameraModel>& cameras, const fs::path& cameras_file) {
  const std::vector<std::string> f = split_fields(l.text);
  if (f.size() < 10)
    throw InputError(at, "expected IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME (10 fields), found " +
                             std::to_string(f.size()));
  ColmapImage im;
  im.line = l.number;
  im.id = parse_integer(f[0], at, "IMAGE_ID");
  const std::string img = "image " + f[0];
  double q[4], t[3];
  const char* qn[4] = {"QW", "QX", "QY", "QZ"};
  const char* tn[3] = {"TX", "TY", "TZ"};
  for (int k = 0; k < 4; ++k) q[k] = parse_number(f[1 + k], at, img + " " + qn[k]);
  for (int k = 0; k < 3; ++k) t[k] = parse_number(f[5 + k], at, img + " " + tn[k]);
  im.camera_id = parse_integer(f[8], at, img + " CAMERA_ID");
  if (!cameras.count(im.camera_id))
    throw InputError(at, img + ": CAMERA_ID " + f[8] + " is not in " + cameras_file.string());
  // NAME: the rest of the line (it may hold spaces).
  std::size_t pos = 0;
  for (int k = 0; k < 9; ++k) {
    pos = l.text.find_first_not_of(" \t", pos);
    pos = l.text.find_first_of(" \t", pos);
  }
  im.name = trim(l.text.substr(pos));
  Eigen::Quaterniond quat(q[0], q[1], q[2], q[3]);
  const double norm = quat.norm();
  // Text rounding leaves a quaternion slightly off unit length: normalised.
  if (!(norm > 0) || std::abs(norm - 1) > 1e-3)
    throw InputError(at, img + ": quaternion (QW QX QY QZ) = (" + f[1] + ", " + f[2] + ", " + f[3] + ", " + f[4] +
                             ") has norm " + num_text(norm) + ", expected a unit quaternion");
  quat.normalize();
  Rigid3 T_cam_world = Rigid3::Identity();
  T_cam_world.linear() = quat.toRotationMatrix();
  T_cam_world.translation() = Vec3(t[0], t[1], t[2]);
  im.T_world_cam = T_cam_world.inverse(Eigen::Isometry);
  return im;
}

std::vector<ColmapImage> read_images(const fs::path& file, const std::map<long long, CameraModel>& cameras,
                                     const fs::path& cameras_file) {
  const std::vector<TextLine> lines = read_lines(file);
  std::vector<ColmapImage> out;
  std::map<long long, int> id_line;
  std::map<std::string, int> name_line;
  for (std::size_t i = 0; i < lines.size(); ++i) {
    const TextLine& l = lines[i];
    if (l.text.empty() || l.text[0] == '#') continue;
    const SourceLocation at{file.string(), l.number};
    ColmapImage im = parse_image_line(l, at, cameras, cameras_file);
    if (!id_line.emplace(im.id, l.number).second)
      throw InputError(at, "IMAGE_ID " + std::to_string(im.id) + " appears twice (first on line " +
                               std::to_string(id_line[im.id]) + ")");
    if (!name_line.emplace(im.name, l.number).second)
      throw InputError(at, "image NAME '" + im.name + "' appears twice (first on line " +
                               std::to_string(name_line[im.name]) + ")");
    // The 2-D points line follows at once (COLMAP writes it even when empty);
    // a file that ends after the last image line lacks only that empty line.
    if (i + 1 < lines.size()) {
      ++i;
      check_points2d(lines[i], SourceLocation{file.string(), lines[i].number}, im.id, l.number);
    }
    out.push_back(std::move(im));
  }
  if (out.empty())
    throw InputError(file.string() + ": no images (expected IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME lines)");
  return out;
}

std::vector<Vec3> read_points3d(const fs::path& file) {
  std::vector<Vec3> out;
  for (const TextLine& l : read_lines(file)) {
    if (l.text.empty() || l.text[0] == '#') continue;
    const SourceLocation at{file.string(), l.number};
    const std::vector<std::string> f = split_fields(l.text);
    if (f.size() < 8 || (f.size() - 8) % 2 != 0)
      throw InputError(at, "expected POINT3D_ID X Y Z R G B ERROR and (IMAGE_ID POINT2D_IDX) pairs, found " +
                               std::to_string(f.size()) + " fields");
    parse_integer(f[0], at, "POINT3D_ID");
    out.emplace_back(parse_number(f[1], at, "point " + f[0] + " X"), parse_number(f[2], at, "point " + f[0] + " Y"),
                     parse_number(f[3], at, "point " + f[0] + " Z"));
  }
  return out;
}

bool is_dir(const fs::path& p) {
  std::error_code ec;
  return fs::is_directory(p, ec);
}

// Where the images are: --images, else INPUT/images, else COLMAP's project
// layout (INPUT = project/sparse/0 or project/sparse beside project/images),
// else the dataset of lfsim's own export (INPUT = <dataset>/export/colmap,
// whose NAMEs are relative to <dataset>/images).
fs::path images_folder(const fs::path& model, const fs::path& images) {
  if (!images.empty()) {
    if (!is_dir(images)) throw InputError("--images " + images.string() + ": not a folder");
    return images;
  }
  std::vector<fs::path> tried = {model / "images"};
  fs::path abs = fs::absolute(model).lexically_normal();
  if (abs.filename().empty()) abs = abs.parent_path();
  const fs::path parent = abs.parent_path(), grandparent = parent.parent_path();
  if (abs.filename() == "sparse") tried.push_back(parent / "images");
  if (parent.filename() == "sparse") tried.push_back(grandparent / "images");
  std::error_code ec;
  if (abs.filename() == "colmap" && parent.filename() == "export" && fs::is_regular_file(grandparent / "dataset.json", ec))
    tried.push_back(grandparent / "images");
  std::string list;
  for (const fs::path& p : tried) {
    if (is_dir(p)) return p;
    list += (list.empty() ? "" : ", ") + p.string();
  }
  throw InputError(model.string() + ": no images folder for this COLMAP model (looked for " + list +
                   "; a project's model is project/sparse/0 beside project/images); give --images DIR");
}

}  // namespace

Capture capture_from_colmap(const fs::path& folder, const fs::path& images) {
  const fs::path cameras_file = folder / "cameras.txt", images_file = folder / "images.txt",
                 points_file = folder / "points3D.txt";
  std::error_code ec;
  for (const fs::path& p : {cameras_file, images_file})
    if (!fs::is_regular_file(p, ec))
      throw InputError(p.string() + ": not found; a COLMAP text model needs cameras.txt and images.txt");
  Capture cap;
  cap.input = folder.string();
  cap.input_type = "colmap";
  cap.poses = "colmap";
  const std::map<long long, CameraModel> cameras = read_cameras(cameras_file);
  const std::vector<ColmapImage> list = read_images(images_file, cameras, cameras_file);
  if (fs::is_regular_file(points_file, ec)) cap.scene_points = read_points3d(points_file);
  const fs::path dir = images_folder(folder, images);
  std::map<std::string, std::string> view_names;  // view name (NAME without extension) -> NAME
  for (const ColmapImage& im : list) {
    PosedView v;
    v.image = dir / im.name;
    if (!fs::is_regular_file(v.image, ec))
      throw InputError(SourceLocation{images_file.string(), im.line},
                       "image " + std::to_string(im.id) + ": file '" + im.name + "' not found in " + dir.string());
    v.name = fs::path(im.name).replace_extension().generic_string();
    if (const auto [it, fresh] = view_names.emplace(v.name, im.name); !fresh)
      throw InputError(SourceLocation{images_file.string(), im.line},
                       "image NAME '" + im.name + "' and '" + it->second + "' would both be view '" + v.name +
                           "' (names differ only in their extension)");
    v.camera = cameras.at(im.camera_id);
    v.T_world_cam = im.T_world_cam;
    cap.views.push_back(std::move(v));
  }
  cap.notes.push_back("COLMAP model: " + std::to_string(list.size()) + " images, " + std::to_string(cameras.size()) +
                      " camera(s), " + std::to_string(cap.scene_points.size()) +
                      " 3-D points; principal points moved by -0.5 px (COLMAP's pixel centres are at +0.5)");
  return cap;
}

}  // namespace lfsim::lightfield::detail
