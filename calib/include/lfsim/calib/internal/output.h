// calibration.json and overlay images (docs/design.md "Files between modules").
//
// Internal interface of lfsim_calib (calibrate.cpp, output.cpp and
// tests/calib/output_test.cpp); not part of the library's public API.
#pragma once

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include "lfsim/calib/calibrate.h"
#include "lfsim/calib/internal/board_stages.h"
#include "lfsim/calib/internal/png_writer.h"
#include "lfsim/core/json.h"
#include "lfsim/formats/calibration.h"

namespace lfsim::calib {

// Everything the pipeline knows at the end, for the writers.
struct CalibrationState {
  const Dataset* dataset = nullptr;
  const std::vector<ViewDetections>* detections = nullptr;
  // Detections::excluded (calibrate_stages.h), or null: none excluded.
  const std::vector<std::vector<std::string>>* excluded = nullptr;
  DetectorOptions detector;
  CameraModel camera;
  bool intrinsics_estimated = false;
  Status intrinsics_status = Status::kOk;  // with intrinsics_estimated
  std::string intrinsics_note;
  bool layout_estimated = false;
  int gauge_tag_id = -1;  // -1 with layout_estimated: a partial map's given poses fix the frame
  std::vector<bool> tag_given;  // per marker: pose given by dataset.json (held)
  // Per marker: why an estimated tag is ill_conditioned although the bundle
  // adjustment determined it (an ambiguous layout choice), empty otherwise.
  std::vector<std::string> tag_notes;
  std::string layout_note;
  std::vector<MarkerInfo> markers;   // with initial or given poses
  std::vector<ViewPose> poses;       // initial estimates
  std::vector<std::string> view_notes, facet_notes;
  // Per view: why its residuals contradict the noise model (status
  // inconsistent), empty for a consistent view.
  std::vector<std::string> inconsistency;
  std::vector<int> view_slot, tag_slot, facet_slot;  // index into the bundle result, -1: not estimated
  const BundleResult* bundle = nullptr;
  Json noise_model = Json::array();  // corner sigma per class of tag side (px)
  BundleOptions bundle_options;
  std::optional<formats::EncodingReport> encoding;  // the encoding check (encoding_check.h)
  std::vector<std::string> warnings;                // CalibrationReport::warnings
  // Boards (board_stages.h): detections per view, initial poses, slots in
  // the bundle result (-1: not in it); null: none.
  const BoardDetections* boards = nullptr;
  const BoardPoses* board_poses = nullptr;
  std::vector<int> board_slot;
};

// calibration.json's contents: statuses, notes, covariances and sigmas to
// 10 digits, the detections with their reprojections.
formats::Calibration calibration_of(const CalibrationState& st, const StageTimes& times);
void write_calibration_json(const CalibrationState& st, const std::filesystem::path& path, const StageTimes& times);
// overlay/<view>.png: detected corners, reprojected estimates, residuals
// magnified by `gain`, drawn on the view's image from `images` (taken: no
// longer held after its overlay), PNG-encoded with overlay_palette by
// encode_png_indexed8; the views on `threads` threads (0: all cores).
void write_overlays(const CalibrationState& st, const std::filesystem::path& folder, double gain, int threads,
                    ViewImages& images);
// An overlay's background: a decoded dataset image (read_dataset_image) as
// cv::IMREAD_COLOR reads the file (8-bit: the high byte of 16-bit codes,
// alpha dropped), in grey (cv::COLOR_BGR2GRAY) and dimmed to 0.6: one
// channel of levels 0 .. kOverlayGreys - 1. A new matrix.
cv::Mat overlay_base(const cv::Mat& decoded);
// The overlays' palette: the grey levels of overlay_base (index g is grey
// g), then one colour per OverlayMark (index kOverlayGreys + mark).
constexpr int kOverlayGreys = 154;  // 255 dimmed to 0.6, rounded, plus one
enum class OverlayMark { detected, mirrored, reprojected, residual, board, board_unused, legend };
const std::vector<PaletteColour>& overlay_palette();

}  // namespace lfsim::calib
