// Acquisition rigs: a scene, a camera, and where the camera is for every view
// (time-sequential paths, simultaneous arrays), optionally looking into an
// array of flat mirror facets. Rig files are YAML (docs/rigs.md); every error
// names the file, line and column, and is raised before any rendering.
#pragma once

#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "lfsim/core/camera.h"
#include "lfsim/core/error.h"
#include "lfsim/core/transform.h"
#include "lfsim/sim/sensor_model.h"

namespace lfsim::sim {

// A camera orientation in OpenCV axes from a viewing direction and the world
// direction that appears up in the image: z = direction, x = z × up, y = z × x.
Rigid3 camera_look_at(const Vec3& position, const Vec3& target, const Vec3& up);

struct View {
  std::string name;
  Rigid3 T_world_cam = Rigid3::Identity();  // middle of the exposure
  double time_s = 0;
  int grid_row = -1, grid_column = -1;      // planar grids only
};

struct GridInfo {
  int rows = 0, columns = 0;
  double spacing_x = 0, spacing_y = 0;
  bool parallel = true;
};

// One flat mirror facet: plane n·x = d (n out of the reflecting side) and its
// corners as seen from the camera (top-left, top-right, bottom-right,
// bottom-left). right/up span the facet; size = (width, height).
struct Facet {
  int id = 0;
  Vec3 centre = Vec3::Zero(), n = Vec3::UnitZ(), right = Vec3::UnitX(), up = Vec3::UnitY();
  double width = 0, height = 0;
  double d() const { return n.dot(centre); }
  Vec3 corner(int k) const;
  // M_f = [I - 2nn^T, 2dn; 0, 1] (docs/design.md "Mirror facets").
  Mat4 reflection() const;
};

// A marker on the array's frame, in the array plane beside the facets,
// printed face toward the camera (seen directly, as real rigs mount them).
struct FrameTag {
  int id = 0;
  double size = 0;     // side of the detected quad, m
  Mat4 T_world_tag = Mat4::Identity();
};

struct MirrorArray {
  int rows = 0, columns = 0;
  double facet_width = 0, facet_height = 0, gap = 0;
  double reflectance = 1.0;
  std::vector<Facet> facets;  // row-major from the camera's view, top-left first
  std::vector<FrameTag> frame_tags;
};

struct MotionBlur {
  bool enabled = false;
  int steps = 8;  // exposure-time sub-frames, stratified; at most the view's spp
  SourceLocation where;  // the rig's motion_blur (steps) entry, for messages
};

// The largest samples per pixel a rig's render.spp (or --spp) may ask for,
// as the command line and the scenes' samplers allow.
constexpr int kMaxRigSpp = 65536;

// Samples of motion-blur sub-frame `step` of `steps` for a view of `spp`
// samples (steps <= spp): spp / steps each, the remainder to the first
// sub-frames, so that a view has exactly spp samples.
inline int sub_frame_spp(int spp, int steps, int step) { return spp / steps + (step < spp % steps ? 1 : 0); }

struct RenderSettings {
  int spp = 0;                  // 0 = the scene's
  std::string integrator;       // empty = the scene's
  std::uint64_t seed = 0;
};

struct DatasetSettings {
  bool intrinsics = true;    // write the camera into dataset.json
  bool marker_map = true;    // write tag poses into dataset.json
  bool facet_layout = true;  // write the nominal facet layout into dataset.json
};

struct Rig {
  std::filesystem::path file;         // the rig file
  std::string name;                   // rig name (file stem, or `name:`)
  std::filesystem::path scene_path;   // resolved scene file
  std::map<std::string, std::string> defines;
  // The rig's `parameters:` with the values in force (defaults, or -D).
  std::map<std::string, std::string> parameters;
  RenderSettings render;
  std::optional<CameraModel> camera;  // nullopt = the scene sensor's
  double exposure_s = 0.01;
  // Rolling shutter (camera.line_delay_s): row r of a view's image is
  // exposed at time_s + r * line_delay_s; 0 = a global shutter.
  double line_delay_s = 0;
  SensorModelOptions sensor;
  OutputEncoding images;
  MotionBlur motion_blur;
  double frame_interval_s = 0.1;      // time between consecutive sequential views
  std::string capture = "sequential"; // or "array"
  std::string path_type;              // grid, orbit, cap, line, poses, tum
  std::optional<GridInfo> grid;
  std::vector<View> views;
  std::optional<MirrorArray> mirrors;
  bool aov = false;
  std::vector<std::string> exports;   // colmap, tum, hci
  DatasetSettings dataset;
  // Fingerprint of everything that determines the output (rig file, scene
  // file, parameter values, lfsim version): resume and merge refuse outputs of another rig.
  std::string fingerprint;
};

// Reads a rig file or the name of a built-in rig (sim/rigs/<name>.yaml).
// InputError (exit 2) at file:line:col for unknown keys, wrong types and
// impossible values. `parameters` (the command line's -D name=value) set the
// rig's declared `parameters:`; a name the rig does not declare is an
// InputError naming the rig file and listing its parameters. The camera is resolved against the scene later
// (resolve_camera), since intrinsics may come from the scene's sensor.
Rig load_rig(const std::string& rig_argument, const std::map<std::string, std::string>& parameters = {});

// Command-line overrides of the rig's render settings (spp > 0, integrator
// non-empty); they enter the fingerprint, so a resumed run must repeat them.
void apply_overrides(Rig& rig, int spp, const std::string& integrator);

std::filesystem::path builtin_rig_path(const std::string& name);
std::vector<std::string> builtin_rig_names();
// The rig file's first comment line, without a leading "name: " (--list-rigs).
std::string builtin_rig_summary(const std::string& name);

// Pose at time t along a sequential path: piecewise linear in position and
// slerp in rotation between consecutive views (extrapolated past the ends).
Rigid3 pose_at_time(const std::vector<View>& views, double t);

}  // namespace lfsim::sim
