// Exports of a dataset's ground truth for other tools: COLMAP text model,
// TUM trajectory, HCI 4D light field benchmark layout. Inputs are the
// dataset's own dataset.json and truth.json as read by lfsim_formats, so any
// finished dataset can be exported; outputs are written to temporary names
// and renamed.
#pragma once

#include <filesystem>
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

}  // namespace lfsim::sim
