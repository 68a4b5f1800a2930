// `lfsim bench lightfield`: what the two studies (bench_lightfield_study1.cpp,
// bench_lightfield_study2.cpp) and the report (bench_lightfield_cli.cpp) share.
#pragma once

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "bench_lightfield_cli.h"
#include "lfsim/core/camera.h"
#include "lfsim/core/json.h"
#include "lfsim/core/transform.h"
#include "lfsim/lightfield/study.h"
#include "lfsim/sim/rig.h"

namespace lfsim::cli {

// Image sizes and sample counts of a run.
struct Sizes {
  int width = 320;         // study 1's views
  int spp = 64;
  std::string integrator = "direct";  // the least noise per sample in the tag room; the same for capture and truth
  int dense = 9;           // the dense grid: dense x dense views
  double spacing = 0.05;   // metres between neighbouring dense views (sub-grids at 0.05, 0.1, 0.2 m)
  int photo_width = 1080;  // study 2's mirror photo (the grid's views: a third of its width and height)
  int mirror_spp = 64;     // both designs of study 2 (path tracing: the mirrors need it)
};
Sizes sizes_for(bool quick);

// Study 1's scene camera: the dense grid is centred on it.
struct SceneCamera {
  CameraModel model;
  Rigid3 T_world_cam = Rigid3::Identity();
};
// Loads the scene (InputError for a bad one, or one without a camera model).
SceneCamera scene_camera(const std::string& scene_argument);

struct Context {
  const BenchLightfieldArgs& args;
  Sizes sizes;
  std::filesystem::path out;
  std::vector<lightfield::Method> methods;
  SceneCamera scene_camera;
  std::chrono::steady_clock::time_point t0 = std::chrono::steady_clock::now();
  // One line on stderr (unless quiet), with the seconds since the start.
  void progress(const std::string& what) const {
    if (args.quiet) return;
    const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    std::fprintf(stderr, "lfsim bench lightfield [%6.1f s] %s\n", s, what.c_str());
  }
};

std::string num(double v, const char* fmt = "%.6g");
std::string vec3(const Vec3& v);
// The rig file's camera line.
std::string camera_yaml(const CameraModel& c);
// `c` at width `w`: the same field of view, pixel centres kept in place.
CameraModel scaled(const CameraModel& c, int w);
// A poses-rig entry: position, target 2 m along the optical axis, up = -y.
std::string pose_yaml(const Rigid3& T_world_cam);
// The scene as a rig file names it: an absolute path for a file, else the built-in name.
std::string scene_yaml_value(const std::string& scene);
// Writes OUT/rigs/<name>.yaml and loads it.
sim::Rig write_and_load_rig(Context& c, const std::string& name, const std::string& yaml);
// Simulates into OUT/data/<name> (a rerun of the same rig reuses its images).
std::filesystem::path simulate(Context& c, const sim::Rig& rig, const std::string& name);
// A simulated dataset's views as references: truth poses, their images.
std::vector<lightfield::StudyReference> references_of(const std::filesystem::path& dataset, const std::string& prefix);

// Study 1: novel-view quality against the number of views and the spacing.
struct Study1 {
  std::vector<lightfield::StudyRun> views_runs, spacing_runs;
  double noise_floor_db = 0;
  Json setup;
};
Study1 run_study1(Context& c);

// Study 2: a time-sequential grid and a mirror array at equal capture cost.
struct Design {
  std::string name;   // "grid", "mirrors"
  Json capture;       // views, image size, captured pixels, calibration and its verification
  // Per reference camera ("wide", "narrow"): the truth-pose run and the calibrated one.
  std::vector<lightfield::StudyRun> truth, calibrated;
};
struct Study2 {
  std::vector<std::string> cameras;  // the reference cameras, in the runs' order
  std::vector<Design> designs;
  Json setup;
};
Study2 run_study2(Context& c);

}  // namespace lfsim::cli
