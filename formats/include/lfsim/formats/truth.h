// truth.json (format "lfsim-truth", version 1; docs/dataset.md): exact
// ground truth, read by verify, exports and benchmarks, never by calibrate.
// Written by simulate; one reader, one writer.
#pragma once

#include <array>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "lfsim/formats/dataset.h"

namespace lfsim::formats {

struct TruthGrid {
  int rows = 0, columns = 0;
  double spacing_x = 0, spacing_y = 0;  // metres, along the camera's x and y
  bool parallel = true;
};

// How the views were taken ("capture"): the rig's capture type and path.
struct TruthCapture {
  std::string type;  // "sequential" or "array"
  std::string path;  // grid, orbit, cap, line, poses, tum
  std::optional<TruthGrid> grid;
};

struct TruthView {
  std::string name;
  Rigid3 T_world_cam = Rigid3::Identity();  // middle of the exposure
  std::optional<double> time_s;
  std::optional<std::array<int, 2>> grid;   // (row, column) of a grid capture
  // Rolling shutter: T_world_cam is row 0's pose (at frame_start_s); each
  // corner of the view is projected at the time of the row it lands on.
  std::optional<RollingShutter> rolling_shutter;
};

struct TruthTag {
  int id = -1;
  std::string family;
  double size = 0;
  Rigid3 T_world_tag = Rigid3::Identity();
  std::optional<std::array<Vec3, 4>> corners_world;
};

// A board (dataset.json's BoardInfo, always with its pose). A ChArUco
// board's markers are also listed in `tags` (their family: "tag36h11" for
// DICT_APRILTAG_36h11, whose markers the AprilTag library decodes, else the
// dictionary's name), so that every tag-corner check applies to them.
struct TruthBoard {
  std::string name;
  BoardLayout layout;
  Rigid3 T_world_board = Rigid3::Identity();
};

// One per (view, board, facet or direct) with at least one inner corner in
// view: every inner corner of the board, in id order (core/board.h).
struct TruthBoardObservation {
  std::string view;
  int board = -1;  // index into Truth::boards
  int facet = -1;  // -1: seen directly
  std::vector<std::optional<Vec2>> corners_px;  // nullopt: no projection
  std::vector<bool> visible;                    // in the image, unoccluded, printed face toward the camera
};

struct TruthFacet : FacetNominal {
  std::optional<Vec2> size;  // (width, height) in metres
};

// One per (view, tag, facet or direct) with at least one corner in view.
struct TruthObservation {
  std::string view;
  int tag = -1;
  int facet = -1;  // -1: seen directly
  std::array<std::optional<Vec2>, 4> corners_px;  // nullopt: no projection
  std::array<bool, 4> visible{};
  std::optional<double> shortest_side_px;  // with all four corners projected
};

struct TruthSimulation {
  std::string rig, fingerprint;
};

struct Truth {
  using Tag = TruthTag;
  CameraModel camera;
  std::optional<TruthCapture> capture;
  std::vector<TruthView> views;
  std::vector<TruthTag> tags;
  std::vector<TruthFacet> facets;
  std::vector<TruthObservation> observations;
  std::vector<TruthBoard> boards;
  std::vector<TruthBoardObservation> board_observations;
  std::optional<TruthSimulation> simulation;
};

// <folder>/truth.json; nullopt when the folder has none. Throws InputError
// naming the file and the key path for anything malformed.
std::optional<Truth> read_truth(const std::filesystem::path& folder);
Truth truth_from_json(const Json& j, const std::string& file);

Json to_json(const Truth& truth);
std::string truth_text(const Truth& truth);  // the file's bytes
void write_truth(const std::filesystem::path& folder, const Truth& truth);

}  // namespace lfsim::formats
