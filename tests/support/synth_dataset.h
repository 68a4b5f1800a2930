// Writes a complete dataset folder (dataset.json, images, truth.json) from
// the test synthesiser, so calibrate and verify can be run end to end on
// images that lfsim's renderer did not make.
#pragma once

#include <filesystem>
#include <string>
#include <vector>

#include "lfsim/calib/calibrate.h"
#include "synth.h"

namespace lfsim::calib::test {

// Options for calibrating these datasets in tests and benchmarks: no
// progress, no overlays, two threads.
inline CalibrateOptions quiet_options() {
  CalibrateOptions o;
  o.quiet = true;
  o.overlays = false;
  o.detector.threads = 2;
  o.bundle.threads = 2;
  return o;
}

struct SynthView {
  std::string name;
  Rigid3 T_world_cam;
  std::vector<Occluder> occluders;
};

struct SynthDatasetOptions {
  SynthOptions image;            // filter, noise (the seed is mixed with the view index)
  bool write_camera = true;      // dataset.json "camera"
  bool write_marker_map = true;  // dataset.json tag poses
  bool write_truth = true;
  int facet_count = 0;           // mirror array (planes in image.mirrors)
  int bits = 8;                  // 8: sRGB grey PNG; 16: linear grey PNG
  std::vector<Plane> nominal_layout;  // written as dataset.json mirrors.layout when not empty
};

// A 3x3 array of 0.3 m facets 1 m in front of a camera at (0, 1.3, 0.1)
// looking along +z, each aimed so that its virtual camera looks at `target`
// (the facet normal bisects the directions to the camera and to the target).
// Planes are in facet order: row-major, top-left first as the camera sees them.
std::vector<Plane> aimed_facets(const Vec3& target, std::vector<Vec3>* centres = nullptr);
Rigid3 mirror_camera_pose();

// Shortest side (px) a truth observation needs to count as eligible (docs/design.md).
constexpr double kEligibleSidePx = 20;

void write_synth_dataset(const std::filesystem::path& folder, const CameraModel& camera,
                         const std::vector<SynthView>& views, const std::vector<SynthTag>& tags,
                         const SynthDatasetOptions& options);

// A 3.2 m x 2.5 m x 3 m room like the built-in tag room: `count` tag36h11 tags
// on the back and side walls and the floor, facing the room's centre.
std::vector<SynthTag> room_tags(int count, double size);

// Cameras on an arc in front of the back wall, looking at it.
std::vector<SynthView> room_views(int count, double spread_m);

}  // namespace lfsim::calib::test
