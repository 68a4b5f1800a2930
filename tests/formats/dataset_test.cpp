// dataset.json: write -> read gives the same struct, a second write the same
// bytes; malformed files are refused naming the file and the key path.
#include "lfsim/formats/dataset.h"

#include <gtest/gtest.h>

#include "test_util.h"

namespace lfsim::formats {
namespace {

namespace fs = std::filesystem;
using test::input_error;
using test::scratch;

Dataset sample_dataset() {
  Dataset d;
  CameraModel cam = CameraModel::pinhole(640, 480, 612.5, 611.25);
  cam.dist = {-0.1, 0.02, 1e-4, -2e-4, 0.003};
  d.camera = cam;
  d.images.encoding = "linear";
  d.images.bits = 16;
  d.images.sensor_model = true;
  d.images.adc_bits = 12;
  d.images.black_level_dn = 64.5;
  d.images.gain_e_per_dn = 2.25;
  d.default_family = "tag36h11";
  d.markers.push_back({3, "tag36h11", 0.12, test::rigid(Vec3(0.1, -0.2, 0.3), Vec3(1, 2, 3))});
  d.markers.push_back({7, "tagStandard41h12", 0.05, std::nullopt});
  d.facet_count = 2;
  d.facet_layout.push_back({0, Plane{Vec3(0, 0, 1), 1.5}, {Vec3(0, 0, 1.5), Vec3(1, 0, 1.5), Vec3(1, 1, 1.5), Vec3(0, 1, 1.5)}});
  d.facet_layout.push_back({1, Plane{Vec3(-1, 0, 0), -0.25}, {Vec3(0.25, 0, 0), Vec3(0.25, 1, 0), Vec3(0.25, 1, 1), Vec3(0.25, 0, 1)}});
  d.views.push_back({"view_000", "images/view_000.png", {}, 0.01, std::nullopt});
  d.views.push_back({"view_001", "images/view_001.png", {}, std::nullopt, std::nullopt});
  return d;
}

void expect_equal(const Dataset& a, const Dataset& b) {
  ASSERT_EQ(a.camera.has_value(), b.camera.has_value());
  if (a.camera) {
    EXPECT_EQ(a.camera->width, b.camera->width);
    EXPECT_EQ(a.camera->height, b.camera->height);
    EXPECT_EQ(a.camera->fx, b.camera->fx);
    EXPECT_EQ(a.camera->fy, b.camera->fy);
    EXPECT_EQ(a.camera->cx, b.camera->cx);
    EXPECT_EQ(a.camera->cy, b.camera->cy);
    EXPECT_EQ(a.camera->dist, b.camera->dist);
  }
  EXPECT_EQ(a.images.encoding, b.images.encoding);
  EXPECT_EQ(a.images.bits, b.images.bits);
  EXPECT_EQ(a.images.sensor_model, b.images.sensor_model);
  EXPECT_EQ(a.images.adc_bits, b.images.adc_bits);
  EXPECT_EQ(a.images.black_level_dn, b.images.black_level_dn);
  EXPECT_EQ(a.images.gain_e_per_dn, b.images.gain_e_per_dn);
  EXPECT_EQ(a.default_family, b.default_family);
  ASSERT_EQ(a.markers.size(), b.markers.size());
  for (std::size_t i = 0; i < a.markers.size(); ++i) {
    EXPECT_EQ(a.markers[i].id, b.markers[i].id);
    EXPECT_EQ(a.markers[i].family, b.markers[i].family);
    EXPECT_EQ(a.markers[i].size, b.markers[i].size);
    ASSERT_EQ(a.markers[i].T_world_tag.has_value(), b.markers[i].T_world_tag.has_value());
    if (a.markers[i].T_world_tag) {
      EXPECT_EQ(a.markers[i].T_world_tag->matrix(), b.markers[i].T_world_tag->matrix());
    }
  }
  EXPECT_EQ(a.facet_count, b.facet_count);
  ASSERT_EQ(a.facet_layout.size(), b.facet_layout.size());
  for (std::size_t i = 0; i < a.facet_layout.size(); ++i) {
    EXPECT_EQ(a.facet_layout[i].id, b.facet_layout[i].id);
    EXPECT_EQ(a.facet_layout[i].plane, b.facet_layout[i].plane);
    EXPECT_EQ(a.facet_layout[i].corners_world, b.facet_layout[i].corners_world);
  }
  ASSERT_EQ(a.views.size(), b.views.size());
  for (std::size_t i = 0; i < a.views.size(); ++i) {
    EXPECT_EQ(a.views[i].name, b.views[i].name);
    EXPECT_EQ(a.views[i].file, b.views[i].file);
    EXPECT_EQ(a.views[i].exposure_s, b.views[i].exposure_s);
  }
}

TEST(DatasetFile, RoundTrip) {
  const fs::path dir = scratch("dataset_round_trip");
  const Dataset d = sample_dataset();
  write_dataset(dir, d);
  const Dataset r = read_dataset(dir);
  expect_equal(d, r);
  EXPECT_EQ(r.root, fs::absolute(dir).lexically_normal());
  EXPECT_EQ(r.views[1].image, r.root / "images/view_001.png");
  EXPECT_FALSE(r.has_marker_map());  // tag 7 has no pose
  EXPECT_EQ(dataset_text(r), test::read_text(dir / "dataset.json"));
}

TEST(DatasetFile, MinimalRealCaptureDefaults) {
  const Json j = Json::parse(R"({"format": "lfsim-dataset", "version": 1,
    "markers": {"tags": [{"id": 1, "size": 0.1}]},
    "views": [{"name": "a", "image": "a.png"}]})");
  const Dataset d = dataset_from_json(j, "dataset.json", "/data");
  EXPECT_FALSE(d.camera.has_value());
  EXPECT_EQ(d.images.encoding, "srgb");
  EXPECT_EQ(d.images.bits, 8);
  EXPECT_EQ(d.markers[0].family, "tag36h11");
  EXPECT_EQ(d.facet_count, 0);
  EXPECT_FALSE(d.views[0].exposure_s.has_value());
  EXPECT_EQ(d.views[0].image, fs::path("/data/a.png"));
}

// A rendering without markers is a dataset too (exports, light fields);
// calibration refuses it, not the reader.
TEST(DatasetFile, NoMarkersIsAValidFile) {
  Dataset d = sample_dataset();
  d.markers.clear();
  const Dataset r = dataset_from_json(to_json(d), "dataset.json", "/d");
  EXPECT_TRUE(r.markers.empty());
  EXPECT_FALSE(r.has_marker_map());
}

// Each case edits a valid document; the reader must name the key path.
struct Malformed {
  const char* key_path;
  const char* expected;
  std::function<void(Json&)> edit;
};

TEST(DatasetFile, MalformedInputsNameFileAndKey) {
  const std::vector<Malformed> cases = {
      {"format", "\"lfsim-dataset\"", [](Json& j) { j["format"] = "lfsim-truth"; }},
      {"version", "1", [](Json& j) { j["version"] = 2; }},
      {"version", "a value", [](Json& j) { j.erase("version"); }},
      {"views[1].image", "a value", [](Json& j) { j["views"][1].erase("image"); }},
      {"views[0].name", "a string", [](Json& j) { j["views"][0]["name"] = 5; }},
      {"views[1].exposure_s", "a finite number", [](Json& j) { j["views"][1]["exposure_s"] = "long"; }},
      {"markers.tags[1].size", "a finite number", [](Json& j) { j["markers"]["tags"][1]["size"] = "big"; }},
      {"markers.tags[0].T_world_tag", "a 4x4 matrix of numbers",
       [](Json& j) { j["markers"]["tags"][0]["T_world_tag"][2] = Json::array({1, 2, 3}); }},
      {"markers.tags[0].T_world_tag", "a rigid motion",
       [](Json& j) { j["markers"]["tags"][0]["T_world_tag"][0][0] = 2.0; }},
      {"camera.fx", "a value", [](Json& j) { j["camera"].erase("fx"); }},
      {"camera.width", "an integer", [](Json& j) { j["camera"]["width"] = 640.5; }},
      {"images.bits", "8 or 16", [](Json& j) { j["images"]["bits"] = 12; }},
      {"mirrors.layout[1].n", "a unit vector", [](Json& j) { j["mirrors"]["layout"][1]["n"] = {0, 0, 2}; }},
      {"mirrors.layout[0].corners_world[3][2]", "a finite number",
       [](Json& j) { j["mirrors"]["layout"][0]["corners_world"][3][2] = nullptr; }},
      {"markers", "a value", [](Json& j) { j.erase("markers"); }},
  };
  const Json good = to_json(sample_dataset());
  ASSERT_NO_THROW(dataset_from_json(good, "/d/dataset.json", "/d"));
  for (const Malformed& c : cases) {
    SCOPED_TRACE(c.key_path);
    Json j = good;
    c.edit(j);
    const std::string m = input_error([&] { dataset_from_json(j, "/d/dataset.json", "/d"); });
    EXPECT_NAMES(m, "/d/dataset.json", c.key_path, c.expected);
  }
}

TEST(DatasetFile, MissingFileAndBadJsonAreInputErrors) {
  const fs::path dir = scratch("dataset_missing");
  EXPECT_NE(input_error([&] { read_dataset(dir); }).find("not a dataset folder"), std::string::npos);
  write_file_atomic(dir / "dataset.json", "{\"format\": \n");
  EXPECT_NE(input_error([&] { read_dataset(dir); }).find("dataset.json:2"), std::string::npos);
}

}  // namespace
}  // namespace lfsim::formats
