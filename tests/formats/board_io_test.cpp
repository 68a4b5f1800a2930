// dataset.json "boards" and truth.json "boards" / "board_observations":
// round trips through the one writer and the one reader, old files without
// the keys, and malformed values refused with the file and the key path.
#include <gtest/gtest.h>

#include "lfsim/formats/dataset.h"
#include "lfsim/formats/truth.h"
#include "test_util.h"

namespace lfsim::formats {
namespace {

namespace fs = std::filesystem;
using test::input_error;

BoardLayout charuco_layout() {
  BoardLayout b;
  b.type = "charuco";
  b.squares_x = 7;
  b.squares_y = 5;
  b.square = 0.08;
  b.marker = 0.06;
  b.dictionary = "DICT_APRILTAG_36h11";
  b.legacy = true;
  return b;
}

BoardLayout checker_layout() {
  BoardLayout b;
  b.type = "checkerboard";
  b.squares_x = 4;
  b.squares_y = 3;
  b.square = 0.025;
  return b;
}

Dataset sample_dataset() {
  Dataset d;
  d.camera = CameraModel::pinhole(64, 48, 60, 60);
  d.markers.push_back({3, "tag36h11", 0.06, std::nullopt});
  d.boards.push_back({"board", charuco_layout(), test::rigid(Vec3(0.1, 0.2, -0.3), Vec3(0.5, 0.4, 1))});
  d.boards.push_back({"cb", checker_layout(), std::nullopt});
  d.views.push_back({"view_000", "images/view_000.png", {}, std::nullopt, std::nullopt});
  return d;
}

Truth sample_truth() {
  Truth t;
  t.camera = CameraModel::pinhole(64, 48, 60, 60);
  t.views.push_back({"view_000", Rigid3::Identity(), std::nullopt, std::nullopt, std::nullopt});
  t.boards.push_back({"cb", checker_layout(), test::rigid(Vec3(0, 0.3, 0), Vec3(0, 0, 1))});
  t.boards.push_back({"board", charuco_layout(), Rigid3::Identity()});
  TruthBoardObservation o;
  o.view = "view_000";
  o.board = 0;
  o.corners_px = {Vec2(1.5, 2.25), std::nullopt, Vec2(3, 4), Vec2(5, 6), Vec2(7, 8), Vec2(9, 10)};
  o.visible = {true, false, true, false, true, true};
  t.board_observations.push_back(o);
  o.facet = 2;
  t.board_observations.push_back(o);
  return t;
}

void expect_layout(const BoardLayout& a, const BoardLayout& b) {
  EXPECT_EQ(a.type, b.type);
  EXPECT_EQ(a.squares_x, b.squares_x);
  EXPECT_EQ(a.squares_y, b.squares_y);
  EXPECT_EQ(a.square, b.square);
  EXPECT_EQ(a.marker, b.marker);
  EXPECT_EQ(a.dictionary, b.dictionary);
  EXPECT_EQ(a.legacy, b.legacy);
}

TEST(BoardFiles, DatasetRoundTrip) {
  const fs::path dir = test::scratch("boards_dataset");
  const Dataset d = sample_dataset();
  write_dataset(dir, d);
  const Dataset r = read_dataset(dir);
  ASSERT_EQ(r.boards.size(), 2u);
  EXPECT_EQ(r.boards[0].name, "board");
  expect_layout(r.boards[0].layout, d.boards[0].layout);
  ASSERT_TRUE(r.boards[0].T_world_board);
  EXPECT_TRUE(r.boards[0].T_world_board->isApprox(*d.boards[0].T_world_board, 1e-15));
  expect_layout(r.boards[1].layout, d.boards[1].layout);
  EXPECT_FALSE(r.boards[1].T_world_board);
  EXPECT_EQ(dataset_text(r), dataset_text(d));
  // Without boards the key is not written, and a file without it reads.
  Dataset none = d;
  none.boards.clear();
  EXPECT_FALSE(to_json(none).contains("boards"));
  EXPECT_TRUE(dataset_from_json(to_json(none), "dataset.json", dir).boards.empty());
}

TEST(BoardFiles, TruthRoundTrip) {
  const fs::path dir = test::scratch("boards_truth");
  const Truth t = sample_truth();
  write_truth(dir, t);
  const std::optional<Truth> r = read_truth(dir);
  ASSERT_TRUE(r);
  ASSERT_EQ(r->boards.size(), 2u);
  EXPECT_EQ(r->boards[1].name, "board");
  expect_layout(r->boards[0].layout, t.boards[0].layout);
  expect_layout(r->boards[1].layout, t.boards[1].layout);
  EXPECT_TRUE(r->boards[0].T_world_board.isApprox(t.boards[0].T_world_board, 1e-15));
  ASSERT_EQ(r->board_observations.size(), 2u);
  EXPECT_EQ(r->board_observations[0].facet, -1);
  EXPECT_EQ(r->board_observations[1].facet, 2);
  EXPECT_EQ(r->board_observations[0].corners_px, t.board_observations[0].corners_px);
  EXPECT_EQ(r->board_observations[0].visible, t.board_observations[0].visible);
  EXPECT_EQ(truth_text(*r), truth_text(t));
  Truth none = t;
  none.boards.clear();
  none.board_observations.clear();
  const Json j = to_json(none);
  EXPECT_FALSE(j.contains("boards"));
  EXPECT_FALSE(j.contains("board_observations"));
  EXPECT_TRUE(truth_from_json(j, "truth.json").board_observations.empty());
}

TEST(BoardFiles, MalformedKeysNamed) {
  const Json good_d = to_json(sample_dataset());
  const auto dataset_error = [&](const std::function<void(Json&)>& edit) {
    Json j = good_d;
    edit(j);
    return input_error([&] { dataset_from_json(j, "dataset.json", "/data"); });
  };
  EXPECT_NAMES(dataset_error([](Json& j) { j["boards"] = 3; }), "dataset.json", "boards", "array");
  EXPECT_NAMES(dataset_error([](Json& j) { j["boards"][0]["layout"]["type"] = "chessboard"; }), "dataset.json",
               "boards[0].layout.type", "\"charuco\" or \"checkerboard\"");
  EXPECT_NAMES(dataset_error([](Json& j) { j["boards"][0]["layout"]["squares_x"] = 2; }), "dataset.json",
               "boards[0].layout.squares_x", "integer");
  EXPECT_NAMES(dataset_error([](Json& j) { j["boards"][0]["layout"]["marker"] = 0.09; }), "dataset.json",
               "boards[0].layout.marker", "below square");
  EXPECT_NAMES(dataset_error([](Json& j) { j["boards"][0]["layout"]["dictionary"] = "DICT_9X9"; }), "dataset.json",
               "boards[0].layout.dictionary", "DICT_9X9");
  EXPECT_NAMES(dataset_error([](Json& j) { j["boards"][1]["layout"].erase("square"); }), "dataset.json",
               "boards[1].layout.square", "missing");
  EXPECT_NAMES(dataset_error([](Json& j) { j["boards"][1]["name"] = "board"; }), "dataset.json", "boards[1].name",
               "repeats");
  EXPECT_NAMES(dataset_error([](Json& j) { j["boards"][0]["T_world_board"] = "x"; }), "dataset.json",
               "boards[0].T_world_board", "");

  const Json good_t = to_json(sample_truth());
  const auto truth_error = [&](const std::function<void(Json&)>& edit) {
    Json j = good_t;
    edit(j);
    return input_error([&] { truth_from_json(j, "truth.json"); });
  };
  EXPECT_NAMES(truth_error([](Json& j) { j["boards"][0].erase("T_world_board"); }), "truth.json",
               "boards[0].T_world_board", "missing");
  EXPECT_NAMES(truth_error([](Json& j) { j["board_observations"][0]["board"] = 2; }), "truth.json",
               "board_observations[0].board", "integer");
  EXPECT_NAMES(truth_error([](Json& j) { j["board_observations"][0]["corners_px"].erase(0); }), "truth.json",
               "board_observations[0].corners_px", "6 [x, y] inner corners");
  EXPECT_NAMES(truth_error([](Json& j) { j["board_observations"][1]["visible"][3] = 1; }), "truth.json",
               "board_observations[1].visible[3]", "");
  EXPECT_NAMES(truth_error([](Json& j) { j["board_observations"][0]["corners_px"][2] = "p"; }), "truth.json",
               "board_observations[0].corners_px[2]", "");
}

}  // namespace
}  // namespace lfsim::formats
