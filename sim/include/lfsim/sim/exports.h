// Exports of a dataset's ground truth for other tools: COLMAP text model,
// TUM trajectory, HCI 4D light field benchmark layout, EuRoC/ASL folders,
// Kalibr camchain and target YAML. Inputs are the
// dataset's own dataset.json and truth.json as read by lfsim_formats, so any
// finished dataset can be exported; outputs are written to temporary names
// and renamed.
#pragma once

#include <filesystem>
#include <optional>
#include <string>

#include "lfsim/formats/dataset.h"
#include "lfsim/formats/truth.h"

namespace lfsim::sim {

// <dataset>/export/colmap/{cameras.txt, images.txt, points3D.txt}.
// cameras.txt: one camera, model OPENCV (k3 == 0) or FULL_OPENCV (k3 != 0),
// principal point shifted by +0.5 (COLMAP puts pixel centres at +0.5).
// images.txt: per view (dataset order) IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME
// with (q, t) = cam_from_world = inverse(T_world_cam), an empty 2D-point line.
void export_colmap(const std::filesystem::path& dataset_dir, const formats::Dataset& dataset, const formats::Truth& truth);

// <dataset>/export/trajectory.tum: "timestamp tx ty tz qx qy qz qw" per view,
// T_world_cam (camera centre and orientation in the world), view time_s.
void export_tum(const std::filesystem::path& dataset_dir, const formats::Dataset& dataset, const formats::Truth& truth);

// Empty when the dataset can be exported to the HCI layout, else the reason
// (a clear sentence naming what is wrong: not a planar grid, cameras not
// parallel, lens distortion, non-square pixels, off-centre principal point...).
std::string hci_refusal(const formats::Dataset& dataset, const formats::Truth& truth);
// <dataset>/export/hci/{parameters.cfg, input_Cam000.png ...}: InputError with
// hci_refusal() when the dataset does not qualify.
void export_hci(const std::filesystem::path& dataset_dir, const formats::Dataset& dataset, const formats::Truth& truth);

// <dataset>/export/euroc/mav0/: the EuRoC MAV (ASL) dataset layout that
// ORB-SLAM3, OpenVINS, Basalt and Kalibr's bag creator read.
//   camK/data/<timestamp_ns>.png (copies of the images), camK/data.csv
//   ("#timestamp [ns],filename"), camK/sensor.yaml (T_BS, rate_hz,
//   resolution, pinhole [fu, fv, cu, cv], radial-tangential [k1, k2, p1, p2]);
//   state_groundtruth_estimate0/data.csv: the body's pose (p_RS_R, q_RS with
//   w first), velocity v_RS_R from finite differences of the view positions,
//   biases 0.
// Body = cam0 (T_BS = identity for cam0). A sequential capture is one camera
// (cam0) with a frame per view; an array capture of several views is one
// camera per view (camK = view K in dataset order, T_BS = T_cam0_camK) and
// one ground-truth row. Timestamps: round(view time_s * 1e9) ns; views
// without time_s are kEurocFramePeriodS apart from 0. A rolling shutter
// (dataset.json's rolling_shutter): timestamps are the frame starts (row 0),
// sensor.yaml gets lfsim's line_delay_s (EuRoC has no key) and camchain.yaml
// line_delay_nanoseconds (docs/dataset.md). InputError when k3 != 0
// (radial-tangential has four coefficients), when images are not PNG, when
// timestamps are negative or (sequential) not increasing, or when the views'
// rolling shutters disagree.
// Empty when `camera` fits EuRoC's and Kalibr's radial-tangential model
// (k3 == 0), else the reason; `format` names the format in it.
std::string radtan_refusal(const CameraModel& camera, const std::string& format);
inline constexpr double kEurocFramePeriodS = 0.1;
void export_euroc(const std::filesystem::path& dataset_dir, const formats::Dataset& dataset, const formats::Truth& truth);

// <dataset>/export/kalibr/camchain.yaml: cam0 (and, for an array capture of
// several views, cam1..camN-1, one per view in dataset order, each with
// T_cn_cnm1 = T_camn_world * T_world_camn-1, which takes camera n-1
// coordinates to camera n coordinates), pinhole-radtan, rostopic
// /camK/image_raw. <dataset>/export/kalibr/target.yaml (target_type
// 'aprilgrid') when the marker map is a regular AprilGrid (kalibr_target()),
// otherwise target_note.txt with the reason. InputError when k3 != 0.
void export_kalibr(const std::filesystem::path& dataset_dir, const formats::Dataset& dataset, const formats::Truth& truth);

// Kalibr's AprilGrid of the truth's tags: tag36h11 tags of one size, coplanar,
// printed with one orientation, ids 0..rows*cols-1 with id = r * cols + c,
// tag 0 at the bottom left as printed, columns to the right, rows upwards
// (Kalibr's kalibr_create_target_pdf), pitch = size * (1 + tagSpacing).
struct KalibrGrid {
  int rows = 0, cols = 0;
  double tag_size = 0, tag_spacing = 0;  // metres; ratio of the gap to tag_size
};
// The grid, or nullopt with *reason saying why the tags are not one.
std::optional<KalibrGrid> kalibr_target(const formats::Truth& truth, std::string* reason);

}  // namespace lfsim::sim
