// truth.json: round trip and refusal of malformed files with the key path.
#include "lfsim/formats/truth.h"

#include <gtest/gtest.h>

#include "test_util.h"

namespace lfsim::formats {
namespace {

namespace fs = std::filesystem;
using test::input_error;

Truth sample_truth() {
  Truth t;
  t.camera = CameraModel::pinhole(320, 240, 300, 300);
  t.capture = TruthCapture{"array", "grid", TruthGrid{2, 3, 0.05, 0.04, true}};
  for (int i = 0; i < 4; ++i) {
    TruthView v{"view_00" + std::to_string(i), test::rigid(Vec3(0.01 * i, 0.2, -0.1), Vec3(i, 0.5, -2)),
                0.25 * i, std::nullopt, std::nullopt};
    if (i < 3) v.grid = std::array<int, 2>{i / 3, i % 3};
    t.views.push_back(v);
  }
  t.views[3].time_s.reset();
  t.tags.push_back({4, "tag36h11", 0.1, test::rigid(Vec3(0, 0.3, 0), Vec3(0, 0, 1)),
                    std::array<Vec3, 4>{Vec3(-0.05, 0.05, 1), Vec3(0.05, 0.05, 1), Vec3(0.05, -0.05, 1), Vec3(-0.05, -0.05, 1)}});
  t.tags.push_back({9, "tag25h9", 0.2, test::rigid(Vec3(0.1, 0, 0), Vec3(1, 0, 1)), std::nullopt});
  TruthFacet f;
  f.id = 0;
  f.plane = Plane{Vec3(0, 1, 0), 0.75};
  f.corners_world = {Vec3(0, 0.75, 0), Vec3(1, 0.75, 0), Vec3(1, 0.75, 1), Vec3(0, 0.75, 1)};
  f.size = Vec2(1, 1);
  t.facets.push_back(f);
  TruthObservation o;
  o.view = "view_000";
  o.tag = 4;
  o.corners_px = {Vec2(10.5, 20.25), Vec2(30, 20), Vec2(30, 40), Vec2(10, 40)};
  o.visible = {true, true, false, true};
  o.shortest_side_px = 19.5;
  t.observations.push_back(o);
  o.facet = 0;
  o.corners_px[2].reset();
  o.shortest_side_px.reset();
  t.observations.push_back(o);
  t.simulation = TruthSimulation{"tagroom-grid", "0123abcd"};
  return t;
}

TEST(TruthFile, RoundTrip) {
  const fs::path dir = test::scratch("truth_round_trip");
  const Truth t = sample_truth();
  write_truth(dir, t);
  const std::optional<Truth> r = read_truth(dir);
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->camera.fx, 300);
  ASSERT_TRUE(r->capture && r->capture->grid);
  EXPECT_EQ(r->capture->type, "array");
  EXPECT_EQ(r->capture->grid->columns, 3);
  EXPECT_EQ(r->capture->grid->spacing_y, 0.04);
  ASSERT_EQ(r->views.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(r->views[i].name, t.views[i].name);
    EXPECT_EQ(r->views[i].T_world_cam.matrix(), t.views[i].T_world_cam.matrix());
    EXPECT_EQ(r->views[i].time_s, t.views[i].time_s);
    EXPECT_EQ(r->views[i].grid, t.views[i].grid);
  }
  ASSERT_EQ(r->tags.size(), 2u);
  EXPECT_EQ(r->tags[0].corners_world, t.tags[0].corners_world);
  EXPECT_FALSE(r->tags[1].corners_world.has_value());
  EXPECT_EQ(r->tags[1].T_world_tag.matrix(), t.tags[1].T_world_tag.matrix());
  ASSERT_EQ(r->facets.size(), 1u);
  EXPECT_EQ(r->facets[0].plane, t.facets[0].plane);
  EXPECT_EQ(r->facets[0].size, t.facets[0].size);
  ASSERT_EQ(r->observations.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(r->observations[i].facet, t.observations[i].facet);
    EXPECT_EQ(r->observations[i].corners_px, t.observations[i].corners_px);
    EXPECT_EQ(r->observations[i].visible, t.observations[i].visible);
    EXPECT_EQ(r->observations[i].shortest_side_px, t.observations[i].shortest_side_px);
  }
  ASSERT_TRUE(r->simulation.has_value());
  EXPECT_EQ(r->simulation->fingerprint, "0123abcd");
  EXPECT_EQ(truth_text(*r), test::read_text(dir / "truth.json"));
}

TEST(TruthFile, AbsentFileIsNoTruth) {
  EXPECT_FALSE(read_truth(test::scratch("truth_absent")).has_value());
}

struct Malformed {
  const char* key_path;
  const char* expected;
  std::function<void(Json&)> edit;
};

TEST(TruthFile, MalformedInputsNameFileAndKey) {
  const std::vector<Malformed> cases = {
      {"format", "\"lfsim-truth\"", [](Json& j) { j["format"] = "lfsim-dataset"; }},
      {"version", "1", [](Json& j) { j["version"] = "1"; }},
      {"views[3].T_world_cam", "a 4x4 matrix of numbers", [](Json& j) { j["views"][3]["T_world_cam"] = "identity"; }},
      {"views[3].T_world_cam", "a value", [](Json& j) { j["views"][3].erase("T_world_cam"); }},
      {"views[1].T_world_cam", "a rigid motion", [](Json& j) { j["views"][1]["T_world_cam"][3][3] = 2.0; }},
      {"views[0].grid", "[row, column]", [](Json& j) { j["views"][0]["grid"] = {1}; }},
      {"tags[1].family", "a string", [](Json& j) { j["tags"][1]["family"] = nullptr; }},
      {"tags[0].corners_world", "four [x, y, z] corners", [](Json& j) { j["tags"][0]["corners_world"].erase(0); }},
      {"facets[0].size", "[x, y]", [](Json& j) { j["facets"][0]["size"] = 1.0; }},
      {"observations[1].visible[2]", "true or false", [](Json& j) { j["observations"][1]["visible"][2] = 0; }},
      {"observations[0].corners_px[1]", "[x, y]", [](Json& j) { j["observations"][0]["corners_px"][1] = {1, 2, 3}; }},
      {"observations[0].tag", "an integer", [](Json& j) { j["observations"][0]["tag"] = 1.5; }},
      {"capture.grid.spacing", "a value", [](Json& j) { j["capture"]["grid"].erase("spacing"); }},
      {"capture.grid.spacing", "[x, y]", [](Json& j) { j["capture"]["grid"]["spacing"] = {0.1, 0.2, 0.3}; }},
      {"camera", "a value", [](Json& j) { j.erase("camera"); }},
      {"simulation.fingerprint", "a string", [](Json& j) { j["simulation"]["fingerprint"] = 12; }},
  };
  const Json good = to_json(sample_truth());
  ASSERT_NO_THROW(truth_from_json(good, "/d/truth.json"));
  for (const Malformed& c : cases) {
    SCOPED_TRACE(c.key_path);
    Json j = good;
    c.edit(j);
    const std::string m = input_error([&] { truth_from_json(j, "/d/truth.json"); });
    EXPECT_NAMES(m, "/d/truth.json", c.key_path, c.expected);
  }
}

// The example of docs/design.md, exactly.
TEST(TruthFile, PoseErrorMessage) {
  Json j = to_json(sample_truth());
  j["views"][3]["T_world_cam"][1] = "row";
  EXPECT_EQ(input_error([&] { truth_from_json(j, "/data/truth.json"); }),
            "/data/truth.json: views[3].T_world_cam: expected a 4x4 matrix of numbers (row-major nested arrays)");
}

}  // namespace
}  // namespace lfsim::formats
