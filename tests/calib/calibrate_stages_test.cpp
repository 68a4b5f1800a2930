// The bundle adjustment's detection filter (calib/src/calibrate_stages.h):
// which detections it passes, in which order, the same for const and
// mutable use.
#include <tuple>
#include <utility>

#include <gtest/gtest.h>

#include "lfsim/calib/internal/calibrate_stages.h"

namespace lfsim::calib {
namespace {

TagDetection tag(int id, bool mirrored = false, int facet = -1) {
  TagDetection d;
  d.id = id;
  d.family = "tag36h11";
  d.mirrored = mirrored;
  d.facet = facet;
  return d;
}

TEST(BundleSlots, PassesOnlyDetectionsTheAdjustmentCanUse) {
  // Markers 0 (id 5, posed), 1 (id 7, not in the problem), 2 (id 9, posed).
  std::vector<MarkerInfo> markers(3);
  markers[0].id = 5, markers[1].id = 7, markers[2].id = 9;
  for (MarkerInfo& m : markers) m.family = "tag36h11";
  BundleSlots slots;
  slots.view = {0, -1, 1};   // view 1 has no pose
  slots.tag = {0, -1, 1};    // marker 1 has no pose
  slots.facet = {-1, 0};     // facet 0 has no plane, facet 1 has one
  std::vector<ViewDetections> views(3);
  views[0].tags = {tag(5), tag(7), tag(9), tag(42)};   // 7: no slot; 42: not in the map
  views[1].tags = {tag(5), tag(9)};                      // view without a pose
  views[2].tags = {tag(9, true, 0), tag(9, true, 1), tag(5, true, -1), tag(5, true, 2), tag(9), tag(5)};
  views[2].tags[4].rejected = true;                      // an outlier
  // Expected (view, marker, index in the view): mirrored only through facet 1.
  const std::vector<std::tuple<int, int, int>> expected = {{0, 0, 0}, {0, 2, 2}, {2, 2, 1}, {2, 0, 5}};

  std::vector<std::tuple<int, int, int>> seen_const, seen_mutable;
  slots.for_each_usable(std::as_const(views), markers, [&](int v, int m, const TagDetection& d) {
    seen_const.emplace_back(v, m, static_cast<int>(&d - views[v].tags.data()));
  });
  slots.for_each_usable(views, markers, [&](int v, int m, TagDetection& d) {
    seen_mutable.emplace_back(v, m, static_cast<int>(&d - views[v].tags.data()));
    d.rejected = true;  // mutable use: the filter hands out the detections themselves
  });
  EXPECT_EQ(seen_const, expected);
  EXPECT_EQ(seen_mutable, expected);
  EXPECT_TRUE(views[0].tags[0].rejected);
  EXPECT_FALSE(views[0].tags[1].rejected);
  // Rejected now, so none is used any more.
  int left = 0;
  slots.for_each_usable(std::as_const(views), markers, [&](int, int, const TagDetection&) { ++left; });
  EXPECT_EQ(left, 0);
}

TEST(BundleSlots, MarkerIndexMatchesIdAndFamily) {
  std::vector<MarkerInfo> markers(2);
  markers[0].id = 3, markers[0].family = "tag36h11";
  markers[1].id = 3, markers[1].family = "tagStandard41h12";
  TagDetection d = tag(3);
  EXPECT_EQ(marker_index(markers, d), 0);
  d.family = "tagStandard41h12";
  EXPECT_EQ(marker_index(markers, d), 1);
  d.id = 4;
  EXPECT_EQ(marker_index(markers, d), -1);
}

}  // namespace
}  // namespace lfsim::calib
