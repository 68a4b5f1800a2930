// calibration.json: round trip, the null rule (a non-finite estimate or
// covariance is written as null with status ill_conditioned and a note),
// and refusal of malformed files with the key path.
#include "lfsim/formats/calibration.h"

#include <gtest/gtest.h>

#include <limits>

#include "test_util.h"

namespace lfsim::formats {
namespace {

namespace fs = std::filesystem;
using test::input_error;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

Mat6 spd6(double scale) {
  Mat6 a;
  for (int i = 0; i < 6; ++i)
    for (int k = 0; k < 6; ++k) a(i, k) = 0.01 * (i + 1) * (k % 3 + 1) + (i == k ? 1 : 0);
  return scale * (a * a.transpose());
}

Calibration sample_calibration() {
  Calibration c;
  c.camera.model = CameraModel::pinhole(640, 480, 600.125, 600.5);
  c.camera.model.dist = {-0.1, 0.01, 0, 0, 0};
  c.camera.estimated = true;
  c.camera.status = Status::kOk;
  Mat9 c9 = Mat9::Identity() * 0.25;
  c9(0, 1) = c9(1, 0) = 0.125;
  c.camera.covariance = c9;
  c.camera.sigma = std::array<double, 9>{0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5};
  c.gauge = {"tag", 3, "tag 3 defines the world frame", ""};
  ViewEstimate v;
  v.name = "view_000";
  v.T_world_cam = test::rigid(Vec3(0.1, 0.2, 0.3), Vec3(1, -1, 2));
  v.covariance = spd6(1e-6);
  v.sigma_rotation_deg = 0.01;
  v.sigma_position_mm = 0.2;
  v.rms_px = 0.05;
  v.status = Status::kOk;
  v.tags_used = 4;
  v.ippe_ambiguous = true;
  v.note = "resolved by view_001";
  c.views.push_back(v);
  ViewEstimate none;
  none.name = "view_001";
  none.status = Status::kInsufficient;
  none.note = "no pose: not enough observations";
  c.views.push_back(none);
  c.tags.push_back({3, "tag36h11", 0.1, Rigid3::Identity(), Mat6::Zero(), Status::kOk, true, ""});
  c.tags.push_back({5, "tag36h11", 0.1, std::nullopt, std::nullopt, Status::kInsufficient, false, "never detected"});
  FacetEstimate f;
  f.id = 0;
  f.plane = Plane{Vec3(0, 0.6, 0.8), 1.25};
  f.covariance = Eigen::Matrix4d::Identity() * 1e-8;
  f.sigma_normal_deg = 0.001;
  f.sigma_offset_mm = 0.1;
  f.status = Status::kOk;
  c.facets.push_back(f);
  c.facets.push_back({1, std::nullopt, std::nullopt, std::nullopt, std::nullopt, Status::kInsufficient, "no tag"});
  Detection d;
  d.view = "view_000";
  d.tag = 3;
  d.family = "tag36h11";
  d.mirrored = true;
  d.facet = 0;
  d.corners_px = {Vec2(1, 2), Vec2(3, 4), Vec2(5, 6), Vec2(7, 8.5)};
  d.library_corners_px = {Vec2(1.5, 2), Vec2(3, 4.5), Vec2(5, 6), Vec2(7, 8)};
  d.reprojected_px = {Vec2(1, 2.125), std::nullopt, Vec2(5, 6), Vec2(7, 8)};
  d.refined = true;
  d.hamming = 1;
  d.decision_margin = 80.5;
  d.used = true;
  c.detections.push_back(d);
  c.solver = {Status::kOk, "converged", 0.05, 0.9, 12, 400, 60, "huber", 1.5, "analytic",
              {{"refined", 0, 30.0, 10, 0.01}, {"library", 60, std::nullopt, 0, std::nullopt}}, true, true, false};
  c.detector = {"tag36h11", 1.0, 0.0, 2, true, true};
  c.times = {0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7};
  return c;
}

// A view whose residuals contradict the noise model: "inconsistent" is
// written, read back and kept (the null rule changes only ok statuses).
TEST(CalibrationFile, InconsistentViewStatusRoundTrips) {
  const fs::path file = test::scratch("calibration_inconsistent") / "calibration.json";
  Calibration c = sample_calibration();
  c.views[0].status = Status::kInconsistent;
  c.views[0].note = "residuals contradict the corner noise model";
  write_calibration(file, c);
  EXPECT_EQ(read_json_file(file)["views"][0]["status"], "inconsistent");
  const Calibration r = read_calibration(file);
  EXPECT_EQ(r.views[0].status, Status::kInconsistent);
  EXPECT_EQ(r.views[0].note, c.views[0].note);
  EXPECT_EQ(status_from_name("inconsistent"), Status::kInconsistent);
  EXPECT_STREQ(status_name(Status::kInconsistent), "inconsistent");
}

TEST(CalibrationFile, RoundTrip) {
  const fs::path file = test::scratch("calibration_round_trip") / "sub" / "calibration.json";
  const Calibration c = sample_calibration();
  write_calibration(file, c);
  const Calibration r = read_calibration(file);
  EXPECT_EQ(r.camera.model.fx, c.camera.model.fx);
  EXPECT_EQ(r.camera.model.dist, c.camera.model.dist);
  EXPECT_EQ(r.camera.status, Status::kOk);
  EXPECT_EQ(*r.camera.covariance, *c.camera.covariance);
  EXPECT_EQ(*r.camera.sigma, *c.camera.sigma);
  EXPECT_EQ(r.gauge.type, "tag");
  EXPECT_EQ(r.gauge.tag, 3);
  ASSERT_EQ(r.views.size(), 2u);
  EXPECT_EQ(r.views[0].T_world_cam->matrix(), c.views[0].T_world_cam->matrix());
  EXPECT_EQ(*r.views[0].covariance, *c.views[0].covariance);
  EXPECT_EQ(r.views[0].rms_px, 0.05);
  EXPECT_TRUE(r.views[0].ippe_ambiguous);
  EXPECT_EQ(r.views[0].note, c.views[0].note);
  EXPECT_FALSE(r.views[1].T_world_cam.has_value());
  EXPECT_FALSE(r.views[1].covariance.has_value());
  EXPECT_EQ(r.views[1].status, Status::kInsufficient);
  ASSERT_EQ(r.tags.size(), 2u);
  EXPECT_TRUE(r.tags[0].gauge);
  EXPECT_EQ(r.tags[0].status, Status::kOk);
  EXPECT_FALSE(r.tags[1].T_world_tag.has_value());
  ASSERT_EQ(r.facets.size(), 2u);
  EXPECT_EQ(*r.facets[0].plane, *c.facets[0].plane);
  EXPECT_EQ(*r.facets[0].covariance, *c.facets[0].covariance);
  EXPECT_FALSE(r.facets[1].plane.has_value());
  ASSERT_EQ(r.detections.size(), 1u);
  EXPECT_EQ(r.detections[0].reprojected_px, c.detections[0].reprojected_px);
  EXPECT_EQ(r.detections[0].library_corners_px, c.detections[0].library_corners_px);
  EXPECT_EQ(r.detections[0].facet, 0);
  ASSERT_EQ(r.solver.noise_model.size(), 2u);
  EXPECT_EQ(r.solver.noise_model[0].shortest_side_px_to, 30.0);
  EXPECT_FALSE(r.solver.noise_model[1].sigma_px.has_value());
  EXPECT_EQ(r.solver.derivatives, "analytic");
  EXPECT_TRUE(r.detector.mirrored);
  EXPECT_EQ(r.times.bundle_adjustment, 0.5);
  // Nothing was lost: the second write is the first one's bytes.
  EXPECT_EQ(to_json(r).dump(2) + "\n", test::read_text(file));
}

// The null rule: a calibration never states zero uncertainty it does not have.
TEST(CalibrationFile, NonFiniteCovarianceIsNullAndIllConditioned) {
  Calibration c = sample_calibration();
  (*c.views[0].covariance)(2, 4) = kNaN;
  c.views[0].sigma_rotation_deg = kNaN;  // derived from the same block
  (*c.facets[0].covariance)(3, 3) = std::numeric_limits<double>::infinity();
  (*c.camera.covariance)(8, 8) = kNaN;
  (*c.camera.sigma)[8] = kNaN;
  const fs::path file = test::scratch("calibration_null_rule") / "calibration.json";
  write_calibration(file, c);

  // The file as written, read without formats.
  const Json j = read_json_file(file);
  const Json& v = j["views"][0];
  EXPECT_TRUE(v["covariance"].is_null());
  EXPECT_TRUE(v["sigma_rotation_deg"].is_null());
  EXPECT_EQ(v["sigma_position_mm"], 0.2);
  EXPECT_EQ(v["status"], "ill_conditioned");
  EXPECT_NE(v["note"].get<std::string>().find("resolved by view_001; not finite, written as null: covariance, "
                                              "sigma_rotation_deg"),
            std::string::npos)
      << v["note"];
  EXPECT_FALSE(v["T_world_cam"].is_null());  // the finite estimate stays
  const Json& f = j["facets"][0];
  EXPECT_TRUE(f["covariance"].is_null());
  EXPECT_EQ(f["status"], "ill_conditioned");
  EXPECT_NE(f["note"].get<std::string>().find("covariance"), std::string::npos);
  EXPECT_TRUE(j["camera"]["covariance"].is_null());
  EXPECT_TRUE(j["camera"]["sigma"]["k3"].is_null());
  EXPECT_EQ(j["camera"]["sigma"]["fx"], 0.5);
  EXPECT_EQ(j["camera"]["status"], "ill_conditioned");
  // The untouched entities keep their statuses.
  EXPECT_EQ(j["views"][1]["status"], "insufficient");
  EXPECT_EQ(j["tags"][0]["status"], "gauge");

  // And read back: no covariance, ill-conditioned.
  const Calibration r = read_calibration(file);
  EXPECT_FALSE(r.views[0].covariance.has_value());
  EXPECT_EQ(r.views[0].status, Status::kIllConditioned);
  EXPECT_FALSE(r.facets[0].covariance.has_value());
  EXPECT_EQ(r.camera.status, Status::kIllConditioned);
  EXPECT_TRUE(std::isnan((*r.camera.sigma)[8]));
}

TEST(CalibrationFile, NonFiniteEstimateIsNull) {
  Calibration c = sample_calibration();
  c.views[0].T_world_cam->translation().x() = kNaN;
  c.facets[0].plane->d = kNaN;
  const Json j = to_json(c);
  EXPECT_TRUE(j["views"][0]["T_world_cam"].is_null());
  EXPECT_EQ(j["views"][0]["status"], "ill_conditioned");
  EXPECT_NE(j["views"][0]["note"].get<std::string>().find("T_world_cam"), std::string::npos);
  EXPECT_TRUE(j["facets"][0]["d"].is_null());
  EXPECT_EQ(j["facets"][0]["status"], "ill_conditioned");
}

struct Malformed {
  const char* key_path;
  const char* expected;
  std::function<void(Json&)> edit;
};

TEST(CalibrationFile, MalformedInputsNameFileAndKey) {
  const std::vector<Malformed> cases = {
      {"format", "\"lfsim-calibration\"", [](Json& j) { j["format"] = "calibration"; }},
      {"version", "1", [](Json& j) { j["version"] = 3; }},
      {"views[0].status", "\"ok\", \"ill_conditioned\", \"insufficient\" or \"inconsistent\"", [](Json& j) { j["views"][0]["status"] = "great"; }},
      {"views[0].covariance", "a 6x6 matrix", [](Json& j) { j["views"][0]["covariance"].erase(5); }},
      {"views[0].T_world_cam", "a rigid motion", [](Json& j) { j["views"][0]["T_world_cam"][0][1] = 0.5; }},
      {"views[1].tags_used", "a value", [](Json& j) { j["views"][1].erase("tags_used"); }},
      {"camera.covariance", "a 9x9 matrix", [](Json& j) { j["camera"]["covariance"] = {1, 2}; }},
      {"camera.estimated", "true or false", [](Json& j) { j["camera"]["estimated"] = "yes"; }},
      {"gauge.tag", "an integer", [](Json& j) { j["gauge"]["tag"] = "three"; }},
      {"tags[1].size", "a value", [](Json& j) { j["tags"][1].erase("size"); }},
      {"facets[0].n", "[x, y, z]", [](Json& j) { j["facets"][0]["n"] = {0, 1}; }},
      {"detections[0].reprojected_px[1]", "[x, y]", [](Json& j) { j["detections"][0]["reprojected_px"][1] = "none"; }},
      {"detections[0].corners_px[1]", "[x, y]", [](Json& j) { j["detections"][0]["corners_px"][1] = nullptr; }},
      {"solver.noise_model[1].detections", "an integer", [](Json& j) { j["solver"]["noise_model"][1]["detections"] = 0.5; }},
      {"solver.rms_px", "a value", [](Json& j) { j["solver"].erase("rms_px"); }},
      {"times_s.write", "a finite number", [](Json& j) { j["times_s"]["write"] = "soon"; }},
  };
  const Json good = to_json(sample_calibration());
  ASSERT_NO_THROW(calibration_from_json(good, "/d/calibration.json"));
  for (const Malformed& c : cases) {
    SCOPED_TRACE(c.key_path);
    Json j = good;
    c.edit(j);
    const std::string m = input_error([&] { calibration_from_json(j, "/d/calibration.json"); });
    EXPECT_NAMES(m, "/d/calibration.json", c.key_path, c.expected);
  }
  EXPECT_NE(input_error([] { read_calibration("/nonexistent/calibration.json"); }).find("run lfsim calibrate first"),
            std::string::npos);
}

}  // namespace
}  // namespace lfsim::formats
