// calibration.json's board keys ("boards", "board_detections", gauge type
// "board"): round trip, the null rule for a board, refusal of malformed
// board keys with the key path, and files without boards unchanged.
#include <gtest/gtest.h>

#include <limits>

#include "lfsim/formats/calibration.h"
#include "test_util.h"

namespace lfsim::formats {
namespace {

namespace fs = std::filesystem;
using test::input_error;

Calibration boardless_calibration() {
  Calibration c;
  c.camera.model = CameraModel::pinhole(640, 480, 600.25, 599.75);
  c.camera.estimated = false;
  c.gauge = {"marker_map", -1, "world frame of the marker map in dataset.json", ""};
  ViewEstimate v;
  v.name = "view_000";
  v.T_world_cam = test::rigid(Vec3(0.1, -0.2, 0.05), Vec3(0.5, 0.25, -2));
  Mat6 cov = Mat6::Identity() * 1e-6;
  cov(0, 3) = cov(3, 0) = 2e-7;
  v.covariance = cov;
  v.sigma_rotation_deg = 0.06;
  v.sigma_position_mm = 1.0;
  v.rms_px = 0.125;
  v.status = Status::kOk;
  c.views.push_back(v);
  ViewEstimate w;
  w.name = "view_001";
  w.status = Status::kInsufficient;
  w.note = "no board or tag seen";
  c.views.push_back(w);
  c.solver.status = Status::kOk;
  c.solver.message = "converged";
  c.solver.loss = "huber";
  c.solver.derivatives = "analytic";
  c.detector = {"tag36h11", 1.0, 0.0, 2, false, true};
  return c;
}

// Two boards, the first the gauge, the second estimated; one detection of
// each in view_000 (one corner left out, one not reprojected) and one left
// out with its note.
Calibration board_calibration() {
  Calibration c = boardless_calibration();
  c.gauge = {"board", -1, "no tag of known pose seen: board charuco defines the world frame", "charuco"};
  BoardEstimate g;
  g.name = "charuco";
  g.type = "charuco";
  g.T_world_board = Rigid3::Identity();
  g.covariance = Mat6::Zero();
  g.status = Status::kOk;
  g.gauge = true;
  c.boards.push_back(g);
  BoardEstimate e;
  e.name = "checker";
  e.type = "checkerboard";
  e.T_world_board = test::rigid(Vec3(0, 0.5, 0), Vec3(0.3, 0, 0.1));
  Mat6 cov = Mat6::Identity() * 4e-8;
  cov(1, 2) = cov(2, 1) = -1e-8;
  e.covariance = cov;
  e.status = Status::kOk;
  c.boards.push_back(e);
  BoardEstimate u;
  u.name = "unseen";
  u.type = "checkerboard";
  u.status = Status::kInsufficient;
  u.note = "never detected";
  c.boards.push_back(u);
  BoardDetection d;
  d.view = "view_000";
  d.board = "charuco";
  d.markers = 7;
  d.ids = {0, 3, 4};
  d.corners_px = {Vec2(10.5, 20.25), Vec2(30, 40), Vec2(50.125, 60)};
  d.reprojected_px = {Vec2(10.5, 20.5), std::nullopt, Vec2(50, 60)};
  d.used = {true, false, true};
  c.board_detections.push_back(d);
  BoardDetection l;
  l.view = "view_000";
  l.board = "checker";
  l.ids = {1, 2};
  l.corners_px = {Vec2(1, 2), Vec2(3, 4)};
  l.reprojected_px = {std::nullopt, std::nullopt};
  l.used = {false, false};
  l.note = "checkerboard rotation undecided";
  c.board_detections.push_back(l);
  return c;
}

TEST(CalibrationBoards, RoundTripWithBoardGauge) {
  const fs::path file = test::scratch("calibration_boards_round_trip") / "calibration.json";
  const Calibration c = board_calibration();
  write_calibration(file, c);

  // The layout as written (docs/calibration.md "Boards"), read without formats.
  const Json j = read_json_file(file);
  EXPECT_EQ(j.at("gauge"), (Json{{"type", "board"}, {"board", "charuco"}, {"note", c.gauge.note}}));
  EXPECT_FALSE(j.contains("board_gauge"));
  ASSERT_EQ(j.at("boards").size(), 3u);
  EXPECT_EQ(j["boards"][0]["status"], "gauge");
  EXPECT_EQ(j["boards"][0]["note"], "");
  EXPECT_EQ(j["boards"][1]["status"], "ok");
  EXPECT_EQ(j["boards"][1]["type"], "checkerboard");
  EXPECT_EQ(j["boards"][1]["T_world_board"][0][3], 0.3);
  EXPECT_EQ(j["boards"][1]["covariance"][1][2], -1e-8);
  EXPECT_TRUE(j["boards"][2]["T_world_board"].is_null());
  EXPECT_TRUE(j["boards"][2]["covariance"].is_null());
  EXPECT_EQ(j["boards"][2]["status"], "insufficient");
  ASSERT_EQ(j.at("board_detections").size(), 2u);
  const Json& d = j["board_detections"][0];
  EXPECT_EQ(d["view"], "view_000");
  EXPECT_EQ(d["board"], "charuco");
  EXPECT_EQ(d["markers"], 7);
  EXPECT_EQ(d["ids"], Json::array({0, 3, 4}));
  EXPECT_EQ(d["corners_px"][2], Json::array({50.125, 60}));
  EXPECT_TRUE(d["reprojected_px"][1].is_null());
  EXPECT_EQ(d["used"], Json::array({true, false, true}));
  EXPECT_EQ(d["note"], "");
  EXPECT_EQ(j["board_detections"][1]["note"], "checkerboard rotation undecided");

  const Calibration r = read_calibration(file);
  EXPECT_EQ(r.gauge.type, "board");
  EXPECT_EQ(r.gauge.board, "charuco");
  EXPECT_EQ(r.gauge.note, c.gauge.note);
  ASSERT_EQ(r.boards.size(), 3u);
  EXPECT_TRUE(r.boards[0].gauge);
  EXPECT_EQ(r.boards[0].status, Status::kOk);
  EXPECT_EQ(*r.boards[0].covariance, Mat6::Zero());
  EXPECT_FALSE(r.boards[1].gauge);
  EXPECT_EQ(r.boards[1].T_world_board->matrix(), c.boards[1].T_world_board->matrix());
  EXPECT_EQ(*r.boards[1].covariance, *c.boards[1].covariance);
  EXPECT_FALSE(r.boards[2].T_world_board.has_value());
  EXPECT_FALSE(r.boards[2].covariance.has_value());
  EXPECT_EQ(r.boards[2].status, Status::kInsufficient);
  EXPECT_EQ(r.boards[2].note, "never detected");
  ASSERT_EQ(r.board_detections.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    const BoardDetection &a = r.board_detections[i], &b = c.board_detections[i];
    EXPECT_EQ(a.view, b.view);
    EXPECT_EQ(a.board, b.board);
    EXPECT_EQ(a.markers, b.markers);
    EXPECT_EQ(a.ids, b.ids);
    EXPECT_EQ(a.corners_px, b.corners_px);
    EXPECT_EQ(a.reprojected_px, b.reprojected_px);
    EXPECT_EQ(a.used, b.used);
    EXPECT_EQ(a.note, b.note);
  }
  // Nothing was lost: the second write is the first one's bytes.
  EXPECT_EQ(to_json(r).dump(2) + "\n", test::read_text(file));
}

// The null rule as for a tag: a board pose or covariance that is not finite
// is null, its status ill_conditioned with a note.
TEST(CalibrationBoards, NonFiniteBoardIsNullAndIllConditioned) {
  Calibration c = board_calibration();
  (*c.boards[1].covariance)(4, 4) = std::numeric_limits<double>::quiet_NaN();
  const Json j = to_json(c);
  EXPECT_TRUE(j["boards"][1]["covariance"].is_null());
  EXPECT_EQ(j["boards"][1]["status"], "ill_conditioned");
  EXPECT_NE(j["boards"][1]["note"].get<std::string>().find("not finite, written as null: covariance"),
            std::string::npos);
  const Calibration r = calibration_from_json(j, "calibration.json");
  EXPECT_FALSE(r.boards[1].covariance.has_value());
  EXPECT_EQ(r.boards[1].status, Status::kIllConditioned);
}

// Without boards nothing of them is written, and the gauge keeps its keys:
// such a file reads and writes as it did before boards existed.
TEST(CalibrationBoards, FilesWithoutBoardsUnchanged) {
  const Calibration c = boardless_calibration();
  const Json j = to_json(c);
  EXPECT_FALSE(j.contains("boards"));
  EXPECT_FALSE(j.contains("board_detections"));
  EXPECT_EQ(j.at("gauge"), (Json{{"type", "marker_map"}, {"note", c.gauge.note}}));
  const std::vector<std::string> keys = {"format", "version", "camera", "gauge", "views", "detections",
                                         "solver", "detector", "times_s", "warnings"};
  EXPECT_EQ(j.size(), keys.size()) << j.dump();
  for (const std::string& k : keys) EXPECT_TRUE(j.contains(k)) << k;
  const Calibration r = calibration_from_json(j, "calibration.json");
  EXPECT_TRUE(r.boards.empty());
  EXPECT_TRUE(r.board_detections.empty());
  EXPECT_TRUE(r.gauge.board.empty());
  EXPECT_EQ(to_json(r).dump(2), j.dump(2));
}

struct Malformed {
  const char* key_path;
  const char* expected;
  std::function<void(Json&)> edit;
};

TEST(CalibrationBoards, MalformedBoardKeysNameFileAndKey) {
  const std::vector<Malformed> cases = {
      {"gauge.type", "\"tag\", \"marker_map\" or \"board\"", [](Json& j) { j["gauge"]["type"] = "plate"; }},
      {"gauge.board", "a value", [](Json& j) { j["gauge"].erase("board"); }},
      {"gauge.board", "the name of a board in \"boards\", got \"plate\"", [](Json& j) { j["gauge"]["board"] = "plate"; }},
      {"gauge.board", "the name of a board in \"boards\"", [](Json& j) { j.erase("boards"); j.erase("board_detections"); }},
      {"boards", "an array", [](Json& j) { j["boards"] = "charuco"; }},
      {"boards[1].name", "a value", [](Json& j) { j["boards"][1].erase("name"); }},
      {"boards[1].name", "a name not already listed", [](Json& j) { j["boards"][1]["name"] = "charuco"; }},
      {"boards[1].T_world_board", "a rigid motion", [](Json& j) { j["boards"][1]["T_world_board"][0][1] = 0.5; }},
      {"boards[1].covariance", "a 6x6 matrix", [](Json& j) { j["boards"][1]["covariance"].erase(2); }},
      {"boards[1].covariance[2][1]", "a symmetric matrix", [](Json& j) { j["boards"][1]["covariance"][2][1] = 0.5; }},
      {"boards[2].status", "\"ok\", \"ill_conditioned\", \"insufficient\" or \"inconsistent\"",
       [](Json& j) { j["boards"][2]["status"] = "lost"; }},
      {"board_detections[1].board", "the name of a board in \"boards\", got \"gone\"",
       [](Json& j) { j["board_detections"][1]["board"] = "gone"; }},
      {"board_detections[0].markers", "an integer", [](Json& j) { j["board_detections"][0]["markers"] = 1.5; }},
      {"board_detections[0].ids", "an array", [](Json& j) { j["board_detections"][0]["ids"] = 3; }},
      {"board_detections[0].ids[1]", "an integer", [](Json& j) { j["board_detections"][0]["ids"][1] = "three"; }},
      {"board_detections[0].corners_px", "one entry per id (3), got 2",
       [](Json& j) { j["board_detections"][0]["corners_px"].erase(0); }},
      {"board_detections[0].corners_px[1]", "[x, y]", [](Json& j) { j["board_detections"][0]["corners_px"][1] = nullptr; }},
      {"board_detections[0].reprojected_px", "one entry per id (3), got 4",
       [](Json& j) { j["board_detections"][0]["reprojected_px"].push_back(nullptr); }},
      {"board_detections[0].reprojected_px[0]", "[x, y]",
       [](Json& j) { j["board_detections"][0]["reprojected_px"][0] = "none"; }},
      {"board_detections[0].used", "one entry per id (3), got 1",
       [](Json& j) { j["board_detections"][0]["used"] = Json::array({true}); }},
      {"board_detections[0].used[2]", "true or false", [](Json& j) { j["board_detections"][0]["used"][2] = 1; }},
      {"board_detections[1].view", "a value", [](Json& j) { j["board_detections"][1].erase("view"); }},
  };
  const Json good = to_json(board_calibration());
  ASSERT_NO_THROW(calibration_from_json(good, "/d/calibration.json"));
  for (const Malformed& c : cases) {
    SCOPED_TRACE(c.key_path);
    Json j = good;
    c.edit(j);
    const std::string m = input_error([&] { calibration_from_json(j, "/d/calibration.json"); });
    EXPECT_NAMES(m, "/d/calibration.json", c.key_path, c.expected);
  }
}

}  // namespace
}  // namespace lfsim::formats
