// Reading a dataset folder (docs/design.md "Dataset"): dataset.json, the images,
// and (for verify only) truth.json. Works on real captures: everything but
// the views and the tag sizes is optional.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "lfsim/calib/types.h"
#include "lfsim/core/camera.h"
#include "lfsim/core/json.h"

namespace lfsim::calib {

struct FacetNominal {
  int id = -1;
  Plane plane;
  std::array<Vec3, 4> corners_world;
};

struct ImageEncoding {
  std::string encoding = "srgb";  // "srgb" or "linear"
  int bits = 8;
  // Sensor model datasets: black level in DN at adc_bits (0 when absent).
  int adc_bits = 0;
  double black_level_dn = 0;
};

struct ViewInfo {
  std::string name;
  std::filesystem::path image;  // absolute
  double exposure_s = 0;
};

struct Dataset {
  std::filesystem::path root;
  std::optional<CameraModel> camera;   // absent: intrinsics are calibrated
  ImageEncoding images;
  std::string default_family = "tag36h11";
  std::vector<MarkerInfo> markers;
  int facet_count = 0;                 // 0: no mirror array
  std::vector<FacetNominal> facet_layout;
  std::vector<ViewInfo> views;

  bool has_marker_map() const;  // every marker has a pose
};

// Throws InputError naming dataset.json and the key for anything malformed.
Dataset load_dataset(const std::filesystem::path& folder);

// A grey image in linear intensity (0 black .. 1 white of the encoding range)
// plus the 8-bit encoded grey the detector sees.
struct GreyImage {
  int width = 0, height = 0;
  std::vector<float> linear;          // row-major
  std::vector<std::uint8_t> encoded;  // row-major, as stored (sRGB or linear), 8 bit
  float at(int x, int y) const { return linear[static_cast<size_t>(y) * width + x]; }
};
// Loads an image (PNG 8/16 bit, grey or RGB), linearises it with the
// dataset's encoding (black level removed). Throws InputError naming the file.
GreyImage load_grey(const std::filesystem::path& path, const ImageEncoding& encoding);

// truth.json (read by verify and benchmarks, never by calibrate).
struct TruthObservation {
  std::string view;
  int tag = -1;
  int facet = -1;
  std::array<std::optional<Vec2>, 4> corners_px;
  std::array<bool, 4> visible{};
  double shortest_side_px = 0;
};
struct Truth {
  CameraModel camera;
  std::vector<std::string> view_names;
  std::vector<Rigid3> T_world_cam;
  struct Tag { int id; std::string family; double size; Rigid3 T_world_tag; };
  std::vector<Tag> tags;
  std::vector<FacetNominal> facets;
  std::vector<TruthObservation> observations;
};
std::optional<Truth> load_truth(const std::filesystem::path& folder);  // nullopt: no truth.json

}  // namespace lfsim::calib
