// lfsim datasets as posed captures (capture.h).
#include "lfsim/lightfield/capture.h"

#include <map>

#include "capture_internal.h"
#include "lfsim/core/apriltag.h"
#include "lfsim/core/error.h"
#include "lfsim/formats/calibration.h"
#include "lfsim/formats/dataset.h"
#include "lfsim/formats/truth.h"

namespace lfsim::lightfield {

namespace fs = std::filesystem;

namespace detail {

std::array<Vec3, 4> tag_corners(const Rigid3& T_world_tag, double size) {
  std::array<Vec3, 4> out = lfsim::tag_corners(size);  // docs/conventions.md order
  for (Vec3& c : out) c = T_world_tag * c;
  return out;
}

}  // namespace detail

Capture capture_from_dataset(const fs::path& folder, PoseSource source, const fs::path& calibration_file) {
  const formats::Dataset ds = formats::read_dataset(folder);
  Capture cap;
  cap.input = folder.string();
  cap.input_type = ds.facet_count > 0 ? "lfsim-mirror-dataset" : "lfsim-dataset";
  cap.encoding = ds.images.encoding;
  std::optional<formats::Truth> truth = formats::read_truth(folder);
  for (const formats::MarkerInfo& m : ds.markers)
    if (m.T_world_tag)
      for (const Vec3& c : detail::tag_corners(*m.T_world_tag, m.size)) cap.scene_points.push_back(c);

  // name -> (camera, pose) of every usable view.
  struct Posed {
    CameraModel camera;
    Rigid3 T_world_cam;
  };
  std::map<std::string, Posed> posed;
  std::optional<formats::Calibration> calibration;
  if (source == PoseSource::kTruth) {
    if (!truth)
      throw InputError((folder / "truth.json").string() +
                       ": not found; --poses truth needs a simulated dataset (its exact poses)");
    cap.poses = "truth";
    for (const formats::TruthView& v : truth->views) posed[v.name] = {truth->camera, v.T_world_cam};
    for (const formats::TruthTag& t : truth->tags)
      for (const Vec3& c : detail::tag_corners(t.T_world_tag, t.size)) cap.scene_points.push_back(c);
  } else {
    const fs::path file = calibration_file.empty() ? folder / "calibration.json" : calibration_file;
    calibration = formats::read_calibration(file);
    cap.poses = "calibration";
    for (const formats::ViewEstimate& v : calibration->views) {
      if (v.status != formats::Status::kOk || !v.T_world_cam) {
        cap.notes.push_back("view " + v.name + " left out: its calibration status is " +
                            formats::status_name(v.status) + (v.note.empty() ? "" : " (" + v.note + ")"));
        continue;
      }
      posed[v.name] = {calibration->camera.model, *v.T_world_cam};
    }
    for (const formats::TagEstimate& t : calibration->tags)
      if (t.T_world_tag)
        for (const Vec3& c : detail::tag_corners(*t.T_world_tag, t.size)) cap.scene_points.push_back(c);
  }

  if (ds.facet_count > 0) {
    detail::add_mirror_views(ds, truth ? &*truth : nullptr, calibration ? &*calibration : nullptr, source, cap);
  } else {
    for (const formats::ViewInfo& v : ds.views) {
      const auto it = posed.find(v.name);
      if (it == posed.end()) {
        if (source == PoseSource::kTruth) cap.notes.push_back("view " + v.name + " left out: truth.json has no pose for it");
        continue;
      }
      PosedView pv;
      pv.name = v.name;
      pv.camera = it->second.camera;
      pv.T_world_cam = it->second.T_world_cam;
      pv.image = v.image;
      const fs::path aov = ds.root / "aov" / (v.name + ".exr");
      std::error_code ec;
      if (fs::is_regular_file(aov, ec)) pv.depth_aov = aov;
      cap.views.push_back(std::move(pv));
    }
  }
  if (cap.views.empty())
    throw InputError(folder.string() + ": no view has a usable pose (" +
                     (source == PoseSource::kTruth ? std::string("truth.json") : std::string("calibration.json")) +
                     "); nothing to build a light field from");
  return cap;
}

}  // namespace lfsim::lightfield
