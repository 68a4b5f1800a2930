// verification.json: round trip and refusal of malformed files with the key path.
#include "lfsim/formats/verification.h"

#include <gtest/gtest.h>

#include "test_util.h"

namespace lfsim::formats {
namespace {

namespace fs = std::filesystem;
using test::input_error;

Verification sample_verification() {
  Verification v;
  v.passed = false;
  v.failures = {"rotation_deg_max: 0.7 > 0.5"};
  v.calibrations = {"/d/calibration.json", "/e/calibration.json"};
  v.thresholds = {{"rotation_deg_max", 0.5}, {"recall_min", 0.9}, {"false_detections_max", std::nullopt}};
  v.poses.views = 3;
  v.poses.without_pose = 1;
  v.poses.status = {{"ok", 2}, {"insufficient", 1}};
  v.poses.rotation_deg = {0.1, 0.6, 0.7};
  v.poses.translation_mm = {1.5, std::nullopt, 2.5};
  v.poses.per_view = {{"a", "ok", 0.1, 1.5, 0.05, 5.5}, {"b", "insufficient", {}, {}, {}, {}}};
  v.intrinsics = IntrinsicsErrors{0.01, 0.2, std::nullopt};
  v.facets = FacetErrors{{0.01, 0.02}, {0.3, std::nullopt}, 1, {{0, "ok", 0.01, 0.3}, {1, "insufficient", {}, {}}}};
  v.reprojection_rms_px = 0.125;
  v.detection = {10, 9, 0.9, 0, {0.01, 0.02, 0.1, 0.2, 36}};
  v.uncertainty.poses = {12, 0.75, 0.875, 1.0, MahalanobisCheck{2, 5.5, 0.5, 1.0, 1.0}};
  v.uncertainty.intrinsics = {0, std::nullopt, std::nullopt, std::nullopt, std::nullopt};
  v.uncertainty.facets = {4, 0.5, 1.0, 1.0, std::nullopt};
  v.uncertainty.note = "pooled";
  return v;
}

TEST(VerificationFile, RoundTrip) {
  const fs::path file = test::scratch("verification_round_trip") / "verification.json";
  const Verification v = sample_verification();
  write_verification(file, v);
  const Verification r = read_verification(file);
  EXPECT_EQ(r.passed, v.passed);
  EXPECT_EQ(r.failures, v.failures);
  EXPECT_EQ(r.calibrations, v.calibrations);
  EXPECT_EQ(r.thresholds, v.thresholds);
  EXPECT_EQ(r.poses.status, v.poses.status);
  EXPECT_EQ(r.poses.translation_mm.p95, std::nullopt);
  ASSERT_EQ(r.poses.per_view.size(), 2u);
  EXPECT_EQ(r.poses.per_view[0].mahalanobis_d2, 5.5);
  EXPECT_FALSE(r.poses.per_view[1].rotation_error_deg.has_value());
  ASSERT_TRUE(r.intrinsics.has_value());
  EXPECT_EQ(r.intrinsics->cx_error_px, 0.2);
  ASSERT_TRUE(r.facets.has_value());
  EXPECT_EQ(r.facets->wrong_facet_assignments, 1);
  EXPECT_EQ(r.facets->per_facet[0].offset_error_mm, 0.3);
  EXPECT_EQ(r.detection.corner_error_px.corners, 36u);
  ASSERT_TRUE(r.uncertainty.poses.mahalanobis.has_value());
  EXPECT_EQ(r.uncertainty.poses.mahalanobis->mean_d2, 5.5);
  EXPECT_FALSE(r.uncertainty.facets.mahalanobis.has_value());
  EXPECT_FALSE(r.uncertainty.intrinsics.within_1_sigma.has_value());
  EXPECT_EQ(to_json(r).dump(2) + "\n", test::read_text(file));
}

struct Malformed {
  const char* key_path;
  const char* expected;
  std::function<void(Json&)> edit;
};

TEST(VerificationFile, MalformedInputsNameFileAndKey) {
  const std::vector<Malformed> cases = {
      {"format", "\"lfsim-verification\"", [](Json& j) { j["format"] = "lfsim-calibration"; }},
      {"format", "a string", [](Json& j) { j["format"] = 1; }},
      {"version", "1", [](Json& j) { j["version"] = 0; }},
      {"passed", "true or false", [](Json& j) { j["passed"] = "no"; }},
      {"failures[0]", "a string", [](Json& j) { j["failures"][0] = 1; }},
      {"thresholds.recall_min", "a finite number", [](Json& j) { j["thresholds"]["recall_min"] = "high"; }},
      {"poses.per_view[1].name", "a value", [](Json& j) { j["poses"]["per_view"][1].erase("name"); }},
      {"poses.rotation_deg.median", "a finite number", [](Json& j) { j["poses"]["rotation_deg"]["median"] = "x"; }},
      {"facets.per_facet[0].id", "an integer", [](Json& j) { j["facets"]["per_facet"][0]["id"] = "0"; }},
      {"detection.corner_error_px.corners", "a value", [](Json& j) { j["detection"]["corner_error_px"].erase("corners"); }},
      {"uncertainty.poses.mahalanobis.mean_d2", "a finite number",
       [](Json& j) { j["uncertainty"]["poses"]["mahalanobis"]["mean_d2"] = nullptr; }},
  };
  const Json good = to_json(sample_verification());
  ASSERT_NO_THROW(verification_from_json(good, "/d/verification.json"));
  for (const Malformed& c : cases) {
    SCOPED_TRACE(c.key_path);
    Json j = good;
    c.edit(j);
    const std::string m = input_error([&] { verification_from_json(j, "/d/verification.json"); });
    EXPECT_NAMES(m, "/d/verification.json", c.key_path, c.expected);
  }
}

}  // namespace
}  // namespace lfsim::formats
