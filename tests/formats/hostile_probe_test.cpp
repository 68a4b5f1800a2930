// Files of a hostile tester that used to be read without a word: a duplicate
// view in truth.json (the later one silently won), negative or zero
// covariances in calibration.json (verify silently dropped them), a black
// level at or above the ADC's largest code in dataset.json (every pixel
// black), and numbers beyond double range (a bare JSON-library message that
// named no file). Each is an InputError naming the file and the key path.
#include <gtest/gtest.h>

#include <fstream>

#include "lfsim/formats/calibration.h"
#include "lfsim/formats/dataset.h"
#include "lfsim/formats/truth.h"
#include "test_util.h"

namespace lfsim::formats {
namespace {

using test::input_error;

Json truth_doc() {
  Truth t;
  t.camera = CameraModel::pinhole(320, 240, 300, 300);
  t.views.push_back({"view_000", test::rigid(Vec3(0, 0.1, 0), Vec3(0, 0, -2)), std::nullopt, std::nullopt, std::nullopt});
  t.views.push_back({"view_001", test::rigid(Vec3(0, 0.2, 0), Vec3(0.1, 0, -2)), std::nullopt, std::nullopt, std::nullopt});
  t.views.push_back({"view_002", test::rigid(Vec3(0, 0.3, 0), Vec3(0.2, 0, -2)), std::nullopt, std::nullopt, std::nullopt});
  return to_json(t);
}

TEST(HostileProbeFormats, DuplicateViewInTruthIsRefused) {
  Json j = truth_doc();
  ASSERT_NO_THROW(truth_from_json(j, "/d/truth.json"));
  j["views"][2]["name"] = "view_000";
  const std::string m = input_error([&] { truth_from_json(j, "/d/truth.json"); });
  EXPECT_NAMES(m, "/d/truth.json", "views[2].name", "also views[0]");
  EXPECT_NE(m.find("view_000"), std::string::npos) << m;
}

Json calibration_doc() {
  Calibration c;
  c.camera.model = CameraModel::pinhole(320, 240, 300, 300);
  c.camera.estimated = true;
  c.camera.status = Status::kOk;
  Mat9 c9 = Mat9::Identity() * 0.25;
  c9(8, 8) = 0;  // k3 held fixed: its row and column are zero
  c9(0, 1) = c9(1, 0) = 0.125;
  c.camera.covariance = c9;
  c.gauge = {"tag", 0, "", ""};
  ViewEstimate v;
  v.name = "view_000";
  v.T_world_cam = Rigid3::Identity();
  Mat6 c6 = Mat6::Identity() * 1e-6;
  c6(0, 1) = c6(1, 0) = 5e-7;
  v.covariance = c6;
  v.status = Status::kOk;
  c.views.push_back(v);
  // The gauge tag is held: its covariance is all zero.
  c.tags.push_back({0, "tag36h11", 0.1, Rigid3::Identity(), Mat6::Zero(), Status::kOk, true, ""});
  return to_json(c);
}

TEST(HostileProbeFormats, CovarianceThatIsNoCovarianceIsRefused) {
  const Json good = calibration_doc();
  ASSERT_NO_THROW(calibration_from_json(good, "/d/calibration.json"));
  struct Case {
    std::string key_path, expected;
    std::function<void(Json&)> edit;
  };
  const std::vector<Case> cases = {
      {"views[0].covariance[2][2]", "a variance >= 0", [](Json& j) { j["views"][0]["covariance"][2][2] = -1e-6; }},
      {"views[0].covariance[3][3]", "a variance > 0", [](Json& j) { j["views"][0]["covariance"][3][3] = 0.0; }},
      {"views[0].covariance[1][0]", "a symmetric matrix", [](Json& j) { j["views"][0]["covariance"][1][0] = 1e-7; }},
      {"views[0].covariance[1][0]", "a correlation beyond +-1",
       [](Json& j) { j["views"][0]["covariance"][1][0] = j["views"][0]["covariance"][0][1] = 2e-6; }},
      {"camera.covariance[4][4]", "a variance >= 0", [](Json& j) { j["camera"]["covariance"][4][4] = -0.25; }},
      // Zero with a non-zero row is no held coefficient.
      {"camera.covariance[1][1]", "its whole row and column 0", [](Json& j) { j["camera"]["covariance"][1][1] = 0.0; }},
      {"camera.covariance", "not all zero", [](Json& j) {
         for (auto& row : j["camera"]["covariance"])
           for (auto& x : row) x = 0.0;
       }},
      {"tags[0].covariance[5][5]", "a variance >= 0", [](Json& j) { j["tags"][0]["covariance"][5][5] = -1.0; }},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.key_path);
    Json j = good;
    c.edit(j);
    const std::string m = input_error([&] { calibration_from_json(j, "/d/calibration.json"); });
    EXPECT_NAMES(m, "/d/calibration.json", c.key_path, c.expected);
  }
}

TEST(HostileProbeFormats, BlackLevelAtTheAdcMaximumIsRefused) {
  Dataset d;
  d.images.encoding = "linear";
  d.images.bits = 16;
  d.images.adc_bits = 12;
  d.images.black_level_dn = 4094;  // one code of signal left
  d.views.push_back({"view_000", "images/view_000.png", {}, std::nullopt, std::nullopt});
  Json j = to_json(d);
  ASSERT_NO_THROW(dataset_from_json(j, "/d/dataset.json", "/d"));
  j["images"]["black_level_dn"] = 4095;  // 2^12 - 1: nothing left
  EXPECT_NAMES(input_error([&] { dataset_from_json(j, "/d/dataset.json", "/d"); }), "/d/dataset.json",
               "images.black_level_dn", "a number below 4095");
  j["images"]["black_level_dn"] = 1e6;
  EXPECT_NAMES(input_error([&] { dataset_from_json(j, "/d/dataset.json", "/d"); }), "/d/dataset.json",
               "images.black_level_dn", "12-bit ADC");
  // Without adc_bits nothing would subtract it.
  j["images"].erase("adc_bits");
  j["images"]["black_level_dn"] = 64;
  EXPECT_NAMES(input_error([&] { dataset_from_json(j, "/d/dataset.json", "/d"); }), "/d/dataset.json",
               "images.black_level_dn", "images.adc_bits beside it");
}

TEST(HostileProbeFormats, NumberBeyondDoubleRangeNamesFileAndLine) {
  const auto dir = test::scratch("hostile_overflow");
  std::ofstream(dir / "x.json") << "{\n  \"a\": 1,\n  \"b\": [0, 1e400]\n}\n";
  const std::string m = input_error([&] { read_json_file(dir / "x.json"); });
  EXPECT_NE(m.find((dir / "x.json").string() + ":3:12: invalid JSON: number overflow parsing '1e400'"),
            std::string::npos)
      << m;
  EXPECT_EQ(m.find("json.exception"), std::string::npos) << m;
}

}  // namespace
}  // namespace lfsim::formats
