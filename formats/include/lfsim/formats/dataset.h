// dataset.json (format "lfsim-dataset", version 1; docs/dataset.md): what a
// real capture also has. Everything but the views and the tag sizes is
// optional. One reader, one writer; the only code that parses or writes it.
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "lfsim/core/board.h"
#include "lfsim/core/camera.h"
#include "lfsim/core/json.h"
#include "lfsim/core/transform.h"

namespace lfsim::formats {

// A mirror plane n . x = d, n unit and out of the reflecting side.
struct Plane {
  Vec3 n = Vec3::UnitZ();
  double d = 0;
  bool operator==(const Plane&) const = default;
};

// A marker of the marker map ("markers.tags").
struct MarkerInfo {
  int id = -1;
  std::string family;                 // the map's default family when the file names none
  double size = 0;                    // metres, side of the detected quad
  std::optional<Rigid3> T_world_tag;  // absent: the layout is estimated
};

// A printed board of the marker map (dataset.json "boards"; docs/dataset.md):
// a ChArUco board or a checkerboard, its layout in OpenCV's board frame
// (core/board.h) and, when the map is known, its pose.
struct BoardInfo {
  std::string name;                     // the scene shape's id
  BoardLayout layout;
  std::optional<Rigid3> T_world_board;  // absent: the pose is estimated
};

// A facet of a nominal mirror layout (dataset.json "mirrors.layout").
struct FacetNominal {
  int id = -1;
  Plane plane;                          // n normalised on reading
  std::array<Vec3, 4> corners_world{};
};

struct ImageEncoding {
  // "srgb", "linear" or "auto" (docs/dataset.md: calibrate estimates it from
  // the tags' edges; other readers take "auto" as "srgb").
  std::string encoding = "srgb";
  int bits = 8;                   // 8 or 16
  std::optional<bool> sensor_model;  // simulated through the sensor model
  // Sensor model datasets: ADC resolution and black level in DN (0 when absent).
  int adc_bits = 0;
  double black_level_dn = 0;
  std::optional<double> gain_e_per_dn;
};

// A rolling-shutter frame (docs/dataset.md): row r's exposure is centred at
// frame_start_s + r * line_delay_s (row 0 at frame_start_s, the view's time).
struct RollingShutter {
  double frame_start_s = 0;
  double line_delay_s = 0;  // > 0
};

struct ViewInfo {
  std::string name;
  std::string file;             // as in dataset.json: relative to the dataset folder
  std::filesystem::path image;  // root / file (set by the reader)
  std::optional<double> exposure_s;
  std::optional<RollingShutter> rolling_shutter;  // absent: a global shutter
};

struct Dataset {
  std::filesystem::path root;          // absolute dataset folder (set by the reader)
  std::optional<CameraModel> camera;   // absent: intrinsics are calibrated
  ImageEncoding images;
  std::string default_family = "tag36h11";
  std::vector<MarkerInfo> markers;     // written with every tag's family; may be empty (no markers)
  std::vector<BoardInfo> boards;       // ChArUco boards and checkerboards (absent from the file: none)
  int facet_count = 0;                 // 0: no mirror array
  std::vector<FacetNominal> facet_layout;
  std::vector<ViewInfo> views;

  bool has_marker_map() const;  // every marker has a pose
};

// <folder>/dataset.json. Throws InputError naming the file and the key path
// for anything malformed, and when the folder holds no dataset.json.
Dataset read_dataset(const std::filesystem::path& folder);
// A parsed document; `file` names it in errors, `root` resolves image paths.
Dataset dataset_from_json(const Json& j, const std::string& file, const std::filesystem::path& root);

Json to_json(const Dataset& dataset);
// The file's bytes (2-space indentation, newline at the end).
std::string dataset_text(const Dataset& dataset);
// <folder>/dataset.json, atomically.
void write_dataset(const std::filesystem::path& folder, const Dataset& dataset);

}  // namespace lfsim::formats
