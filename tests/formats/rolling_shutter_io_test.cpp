// A view's rolling_shutter in dataset.json and truth.json: written only when
// present, read back exactly, absent in older files, refused when malformed.
#include <gtest/gtest.h>

#include "lfsim/formats/dataset.h"
#include "lfsim/formats/truth.h"
#include "test_util.h"

namespace lfsim::formats {
namespace {

using test::input_error;

Truth two_view_truth() {
  Truth t;
  t.camera = CameraModel::pinhole(64, 48, 50, 50);
  t.views.push_back(TruthView{"view_000", Rigid3::Identity(), 0.0, std::nullopt, std::nullopt});
  t.views.push_back(TruthView{"view_001", Rigid3::Identity(), 0.1, std::nullopt, std::nullopt});
  t.views[1].rolling_shutter = RollingShutter{0.1, 2.5e-5};
  return t;
}

TEST(RollingShutterIo, TruthRoundTripsAndOmitsTheKeyForAGlobalShutter) {
  const Truth t = two_view_truth();
  const Json j = to_json(t);
  EXPECT_FALSE(j["views"][0].contains("rolling_shutter"));
  EXPECT_EQ(j["views"][1]["rolling_shutter"]["line_delay_s"].get<double>(), 2.5e-5);
  const Truth back = truth_from_json(j, "truth.json");
  EXPECT_FALSE(back.views[0].rolling_shutter.has_value());
  ASSERT_TRUE(back.views[1].rolling_shutter.has_value());
  EXPECT_EQ(back.views[1].rolling_shutter->frame_start_s, 0.1);
  EXPECT_EQ(back.views[1].rolling_shutter->line_delay_s, 2.5e-5);
  EXPECT_EQ(truth_text(back), truth_text(t));
}

TEST(RollingShutterIo, DatasetRoundTripsAndRefusesANonPositiveDelay) {
  Dataset d;
  d.views.push_back(ViewInfo{"view_000", "images/view_000.png", {}, 0.01, std::nullopt});
  d.views.push_back(ViewInfo{"view_001", "images/view_001.png", {}, 0.01, RollingShutter{0.1, 1e-5}});
  Json j = to_json(d);
  EXPECT_FALSE(j["views"][0].contains("rolling_shutter"));
  const Dataset back = dataset_from_json(j, "dataset.json", "/tmp");
  ASSERT_TRUE(back.views[1].rolling_shutter.has_value());
  EXPECT_EQ(back.views[1].rolling_shutter->frame_start_s, 0.1);
  EXPECT_EQ(back.views[1].rolling_shutter->line_delay_s, 1e-5);
  EXPECT_FALSE(back.views[0].rolling_shutter.has_value());
  j["views"][1]["rolling_shutter"]["line_delay_s"] = -1e-5;
  const std::string m = input_error([&] { dataset_from_json(j, "dataset.json", "/tmp"); });
  EXPECT_NE(m.find("dataset.json"), std::string::npos) << m;
  EXPECT_NE(m.find("views[1].rolling_shutter.line_delay_s"), std::string::npos) << m;
  j["views"][1]["rolling_shutter"] = Json{{"line_delay_s", 1e-5}};
  const std::string m2 = input_error([&] { dataset_from_json(j, "dataset.json", "/tmp"); });
  EXPECT_NE(m2.find("frame_start_s"), std::string::npos) << m2;
}

}  // namespace
}  // namespace lfsim::formats
