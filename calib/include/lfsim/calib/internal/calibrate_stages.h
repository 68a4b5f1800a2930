// The results of the stages of the calibration pipeline (calibrate.cpp,
// docs/calibration.md "Pipeline"), in pipeline order, and the detection
// filter of the bundle adjustment.
//
// Internal interface of lfsim_calib (calibrate.cpp and
// tests/calib/calibrate_stages_test.cpp); not part of the library's public API.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "lfsim/calib/internal/board_stages.h"
#include "lfsim/calib/pnp.h"
#include "lfsim/calib/types.h"
#include "lfsim/core/camera.h"

namespace lfsim::calib {

// Index of (id, family) in the marker list, -1 if absent.
inline int marker_index(const std::vector<MarkerInfo>& markers, const TagDetection& d) {
  for (std::size_t i = 0; i < markers.size(); ++i)
    if (markers[i].id == d.id && markers[i].family == d.family) return static_cast<int>(i);
  return -1;
}

// 1, 2: every view's detections, refined corners where refinement succeeded.
struct Detections {
  std::vector<ViewDetections> views;
  // Per view, per detection (views[v].tags order): why it is left out before
  // any estimate (stage 6: a mirrored tag cut by its facet's border); empty,
  // or a view not sized: used. Set by initial_facets.
  std::vector<std::vector<std::string>> excluded;
  int count = 0, mirrored = 0;
  BoardDetections boards;  // dataset.json "boards", per view (board_stages.h)
};

// 3: the camera the initial estimates use.
struct Intrinsics {
  CameraModel camera;
  bool estimated = false;  // refined in the bundle adjustment
  std::string note;        // of the initialisation
};

// 4: the marker map with the estimated tag poses filled in. A partial map
// (some tags with T_world_tag, some seen) keeps its given poses, which fix
// the world frame: gauge_tag_id is then -1 and the given tags are held.
struct Layout {
  std::vector<MarkerInfo> markers;
  bool estimated = false;
  int gauge_tag_id = -1;
  std::vector<bool> given;  // per marker: dataset.json gave its pose, held fixed
  std::string note;
  std::vector<ForcedIppeChoice> forced;  // IPPE choices made by residual alone (LayoutInit)
};

// 6: each facet's initial plane (nullopt: not seen), with notes, and the
// notes of the views.
struct Facets {
  std::vector<std::optional<Plane>> planes;
  std::vector<std::string> notes;
  std::vector<std::string> view_notes;
  int border_cut = 0;  // mirrored detections excluded as cut by a facet border (Detections::excluded)
  int border_cut_kept = 0;  // cut by a facet border but kept: their facet needs them (calibrate.cpp)
};

// 7: where each view, marker and facet sits in the bundle problem (-1: not
// in it).
struct BundleSlots {
  std::vector<int> view, tag, facet;
  std::vector<int> board;  // per dataset board: its slot among BundleProblem's tags (after the markers')
  // Detections::excluded, or null: none excluded.
  const std::vector<std::vector<std::string>>* excluded = nullptr;
  bool is_excluded(std::size_t v, std::size_t i) const {
    return excluded && v < excluded->size() && i < (*excluded)[v].size() && !(*excluded)[v][i].empty();
  }

  // Every detection the bundle adjustment can use, in view and detection
  // order: its view has a pose, its tag a pose, a mirrored one a facet with
  // a plane, and it is not rejected. Views is std::vector<ViewDetections>,
  // const or not; f(view, marker, detection) gets the detection as such.
  template <class Views, class F>
  void for_each_usable(Views& views, const std::vector<MarkerInfo>& markers, F&& f) const {
    const int facets = static_cast<int>(facet.size());
    for (std::size_t v = 0; v < views.size(); ++v) {
      if (view[v] < 0) continue;
      for (auto& d : views[v].tags) {
        const int m = marker_index(markers, d);
        if (m < 0 || tag[m] < 0) continue;
        if (d.rejected || is_excluded(v, static_cast<std::size_t>(&d - views[v].tags.data()))) continue;
        if (d.mirrored && (d.facet < 0 || d.facet >= facets || facet[d.facet] < 0)) continue;
        f(static_cast<int>(v), m, d);
      }
    }
  }
};

}  // namespace lfsim::calib
