// Inputs that contradict each other must never give a confident answer:
// a declared camera of another size than the images (InputError: exit 2),
// a tag family the images do not show (failure with the family that decodes
// them: exit 1), and a marker map whose tag sizes are in millimetres or
// whose tag frames are turned by 180 deg (views `inconsistent`, exit 1, the
// cause named). Datasets from the test synthesiser (tests/support).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <random>
#include <set>
#include <string>

#include "lfsim/calib/calibrate.h"
#include "lfsim/calib/internal/consistency.h"
#include "lfsim/core/error.h"
#include "lfsim/core/json.h"
#include "lfsim/formats/calibration.h"
#include "scratch_dir.h"
#include "synth_dataset.h"

namespace lfsim::calib {
namespace {

namespace fs = std::filesystem;
using lfsim::test::ScratchDir;

bool contains(const std::string& s, const std::string& part) { return s.find(part) != std::string::npos; }

using test::quiet_options;

// Half the resolution of the room camera (same field of view), 0.3 m tags:
// about 45 px tags, 3 views, each seeing several tags of the known map.
CameraModel camera() { return CameraModel::pinhole(640, 480, 410, 410); }

void write_room(const fs::path& dir) {
  test::SynthDatasetOptions o;
  o.image.filter = test::PixelFilter::kBox;
  test::write_synth_dataset(dir, camera(), test::room_views(3, 1.2), test::room_tags(9, 0.3), o);
}

// Edits dataset.json in place.
template <typename F>
void edit_dataset(const fs::path& dir, F&& f) {
  Json j = read_json_file(dir / "dataset.json");
  f(j);
  write_json_file_atomic(dir / "dataset.json", j);
}

formats::Calibration written(const fs::path& dir) { return formats::read_calibration(dir / "calibration.json"); }

TEST(Contradiction, ConsistentDatasetCalibratesEveryViewOk) {
  const ScratchDir scratch("contra_ok");
  write_room(scratch.path());
  const CalibrationReport r = calibrate(scratch.path(), quiet_options());
  EXPECT_TRUE(r.failure.empty()) << r.failure;
  EXPECT_EQ(r.views_ok, 3);
  EXPECT_EQ(r.views_inconsistent, 0);
  EXPECT_TRUE(std::isfinite(r.rms_px));
  for (const formats::ViewEstimate& v : written(scratch.path()).views)
    EXPECT_EQ(v.status, Status::kOk) << v.name << ": " << v.note;
}

// A declared camera of another size than the images: refused before any
// work, naming dataset.json, the key, the image and both sizes.
TEST(Contradiction, DeclaredCameraSizeDiffersFromImages) {
  const ScratchDir scratch("contra_size");
  write_room(scratch.path());
  edit_dataset(scratch.path(), [](Json& j) {
    j["camera"]["width"] = 1280;
    j["camera"]["height"] = 960;
  });
  try {
    calibrate(scratch.path(), quiet_options());
    FAIL() << "a 1280x960 camera for 640x480 images was accepted";
  } catch (const InputError& e) {
    const std::string m = e.what();
    std::printf("[contradiction] %s\n", m.c_str());
    EXPECT_TRUE(contains(m, "dataset.json")) << m;
    EXPECT_TRUE(contains(m, "camera.width")) << m;
    EXPECT_TRUE(contains(m, "images/view_000.png")) << m;
    EXPECT_TRUE(contains(m, "640x480")) << m;
    EXPECT_TRUE(contains(m, "1280x960")) << m;
  }
  EXPECT_FALSE(fs::exists(scratch.path() / "calibration.json"));

  // Only the height differs: the key named is camera.height.
  edit_dataset(scratch.path(), [](Json& j) {
    j["camera"]["width"] = 640;
    j["camera"]["height"] = 481;
  });
  try {
    calibrate(scratch.path(), quiet_options());
    FAIL() << "a 640x481 camera for 640x480 images was accepted";
  } catch (const InputError& e) {
    EXPECT_TRUE(contains(e.what(), "camera.height")) << e.what();
  }
}

// Without a camera, every image must have the first one's size.
TEST(Contradiction, ImagesOfDifferentSizesWithoutCamera) {
  const ScratchDir scratch("contra_sizes");
  write_room(scratch.path());
  edit_dataset(scratch.path(), [](Json& j) { j.erase("camera"); });
  const fs::path other = scratch.path() / "other";
  test::SynthDatasetOptions o;
  test::write_synth_dataset(other, CameraModel::pinhole(320, 240, 205, 205), test::room_views(1, 0),
                            test::room_tags(9, 0.3), o);
  fs::copy_file(other / "images" / "view_000.png", scratch.path() / "images" / "view_002.png",
                fs::copy_options::overwrite_existing);
  try {
    calibrate(scratch.path(), quiet_options());
    FAIL() << "images of 640x480 and 320x240 were accepted as one camera";
  } catch (const InputError& e) {
    const std::string m = e.what();
    EXPECT_TRUE(contains(m, "images/view_002.png")) << m;
    EXPECT_TRUE(contains(m, "320x240")) << m;
    EXPECT_TRUE(contains(m, "640x480")) << m;
  }
}

// The dataset names tag25h9, the images show tag36h11: nothing detected,
// a failure that names the family that decodes the tags, nothing written.
TEST(Contradiction, WrongFamilyInDatasetFailsAndNamesTheImagesFamily) {
  const ScratchDir scratch("contra_family");
  write_room(scratch.path());
  edit_dataset(scratch.path(), [](Json& j) {
    j["markers"]["family"] = "tag25h9";
    for (Json& t : j["markers"]["tags"]) t["family"] = "tag25h9";
  });
  const CalibrationReport r = calibrate(scratch.path(), quiet_options());
  EXPECT_EQ(r.views_ok, 0);
  std::printf("[contradiction] %s\n", r.failure.c_str());
  EXPECT_TRUE(contains(r.failure, "no tag25h9 tag of the marker map found in 3 images")) << r.failure;
  EXPECT_TRUE(contains(r.failure, "tag36h11 decodes")) << r.failure;
  EXPECT_TRUE(contains(r.failure, "view_000.png")) << r.failure;
  EXPECT_TRUE(contains(r.failure, "set markers.family")) << r.failure;
  EXPECT_TRUE(std::isnan(r.rms_px)) << r.rms_px;
  EXPECT_FALSE(contains(r.summary(), "RMS 0.0000")) << r.summary();
  EXPECT_TRUE(contains(r.summary(), "RMS undetermined")) << r.summary();
  EXPECT_FALSE(fs::exists(scratch.path() / "calibration.json"));
}

// --family names another family than the map's: the advice is the option.
TEST(Contradiction, WrongFamilyOptionFailsAndNamesTheMapsFamily) {
  const ScratchDir scratch("contra_family_option");
  write_room(scratch.path());
  CalibrateOptions o = quiet_options();
  o.detector.family = "tagStandard41h12";
  const CalibrationReport r = calibrate(scratch.path(), o);
  EXPECT_TRUE(contains(r.failure, "no tagStandard41h12 tag")) << r.failure;
  std::printf("[contradiction] %s\n", r.failure.c_str());
  EXPECT_TRUE(contains(r.failure, "use --family tag36h11")) << r.failure;
}

// Sizes in millimetres (0.3 m entered as 300): residuals of hundreds of px
// against a corner noise of a fraction of a pixel.
TEST(Contradiction, TagSizesInMillimetresMakeEveryViewInconsistent) {
  const ScratchDir scratch("contra_mm");
  write_room(scratch.path());
  edit_dataset(scratch.path(), [](Json& j) {
    for (Json& t : j["markers"]["tags"]) t["size"] = t["size"].get<double>() * 1000;
  });
  const CalibrationReport r = calibrate(scratch.path(), quiet_options());
  EXPECT_EQ(r.views_ok, 0);
  EXPECT_EQ(r.views_inconsistent, 3);
  std::printf("[contradiction] %s\n", r.failure.c_str());
  EXPECT_TRUE(contains(r.failure, "no view is consistent")) << r.failure;
  EXPECT_TRUE(contains(r.failure, "sizes in millimetres?")) << r.failure;
  const formats::Calibration cal = written(scratch.path());
  ASSERT_EQ(cal.views.size(), 3u);
  for (const formats::ViewEstimate& v : cal.views) {
    EXPECT_EQ(v.status, Status::kInconsistent) << v.name;
    EXPECT_TRUE(contains(v.note, "chi2/dof")) << v.note;
    EXPECT_TRUE(contains(v.note, "looks like mm")) << v.note;
  }
}

// Without a marker map the layout absorbs any scale (every position 1000
// times too large fits as well): the implausible sizes are a warning.
TEST(Contradiction, SizesInMillimetresWithEstimatedLayoutWarn) {
  const ScratchDir scratch("contra_mm_layout");
  write_room(scratch.path());
  edit_dataset(scratch.path(), [](Json& j) {
    for (Json& t : j["markers"]["tags"]) {
      t["size"] = t["size"].get<double>() * 1000;
      t.erase("T_world_tag");
    }
  });
  const CalibrationReport r = calibrate(scratch.path(), quiet_options());
  bool warned = false;
  for (const std::string& w : r.warnings)
    warned = warned || (contains(w, "markers.tags[0].size = 300") && contains(w, "sizes in millimetres?"));
  EXPECT_TRUE(warned) << ::testing::PrintToString(r.warnings);
  EXPECT_TRUE(contains(r.summary(), "warning: dataset.json markers.tags[0].size = 300")) << r.summary();
}

// One tag's size in millimetres among sizes in metres: the views that keep
// its detection are inconsistent and the note names that tag.
TEST(Contradiction, OneTagSizeInMillimetresIsNamed) {
  const ScratchDir scratch("contra_one_mm");
  write_room(scratch.path());
  // The tag most views see (the outlier step drops at most a few detections).
  const Json truth = read_json_file(scratch.path() / "truth.json");
  std::map<int, int> views_of;
  for (const Json& ob : truth["observations"]) ++views_of[ob["tag"].get<int>()];
  int tag = -1;
  for (const auto& [id, n] : views_of)
    if (tag < 0 || n > views_of[tag]) tag = id;
  ASSERT_GE(views_of[tag], 3);
  int index = -1;
  edit_dataset(scratch.path(), [&](Json& j) {
    Json& tags = j["markers"]["tags"];
    for (std::size_t i = 0; i < tags.size(); ++i)
      if (tags[i]["id"] == tag) tags[i]["size"] = tags[i]["size"].get<double>() * 1000, index = static_cast<int>(i);
  });
  const CalibrationReport r = calibrate(scratch.path(), quiet_options());
  EXPECT_GE(r.views_inconsistent, 1);
  const std::string named = "markers.tags[" + std::to_string(index) + "].size = ";
  int noted = 0;
  for (const formats::ViewEstimate& v : written(scratch.path()).views)
    if (v.status == Status::kInconsistent) {
      EXPECT_TRUE(contains(v.note, "the sizes of 1 m or more divided by 1000")) << v.note;
      EXPECT_TRUE(contains(v.note, named)) << v.note;
      noted += contains(v.note, named);
    }
  EXPECT_EQ(noted, r.views_inconsistent);
  std::printf("[contradiction] tag %d (markers.tags[%d]) in mm: %d of 3 views inconsistent\n", tag, index,
              r.views_inconsistent);
}

// Every tag frame turned by 180 deg about its z axis: the corners' world
// positions are renumbered k -> k + 2, which no camera pose can fit once a
// view sees several tags.
TEST(Contradiction, TagFramesTurnedByPiMakeEveryViewInconsistent) {
  const ScratchDir scratch("contra_flip");
  write_room(scratch.path());
  edit_dataset(scratch.path(), [](Json& j) {
    for (Json& t : j["markers"]["tags"]) {
      Json& T = t["T_world_tag"];
      for (int r = 0; r < 3; ++r)
        for (int c = 0; c < 2; ++c) T[r][c] = -T[r][c].get<double>();  // x and y negated: Rz(pi)
    }
  });
  const CalibrationReport r = calibrate(scratch.path(), quiet_options());
  EXPECT_EQ(r.views_ok, 0);
  EXPECT_EQ(r.views_inconsistent, 3);
  std::printf("[contradiction] %s\n", r.failure.c_str());
  EXPECT_TRUE(contains(r.failure, "tag frame axes?")) << r.failure;
  EXPECT_TRUE(contains(r.failure, "turned by 180 deg")) << r.failure;
  for (const formats::ViewEstimate& v : written(scratch.path()).views) EXPECT_EQ(v.status, Status::kInconsistent);
}

// Every tag frame turned by 180 deg about its x axis (y and z negated: the
// printed face taken for the back): the corners are renumbered in reverse.
TEST(Contradiction, TagFramesFlippedAboutXAreNamed) {
  const ScratchDir scratch("contra_flip_x");
  write_room(scratch.path());
  edit_dataset(scratch.path(), [](Json& j) {
    for (Json& t : j["markers"]["tags"]) {
      Json& T = t["T_world_tag"];
      for (int r = 0; r < 3; ++r)
        for (int c = 1; c < 3; ++c) T[r][c] = -T[r][c].get<double>();  // Rx(pi)
    }
  });
  const CalibrationReport r = calibrate(scratch.path(), quiet_options());
  EXPECT_EQ(r.views_ok, 0);
  EXPECT_TRUE(contains(r.failure, "tag frame axes?")) << r.failure;
  EXPECT_TRUE(contains(r.failure, "the tag frame flipped")) << r.failure;
}

// One tag of the map misplaced by 0.5 m (in world y): a view that does not see it stays
// ok and the run succeeds; only views that see it may be inconsistent (the
// outlier step may also drop its detection instead).
TEST(Contradiction, AMisplacedTagSpoilsOnlyTheViewsThatSeeIt) {
  const ScratchDir scratch("contra_one_tag");
  write_room(scratch.path());
  // A tag some views see and others do not, from truth.json.
  const Json truth = read_json_file(scratch.path() / "truth.json");
  std::map<int, std::set<std::string>> seen_by;
  for (const Json& ob : truth["observations"]) seen_by[ob["tag"].get<int>()].insert(ob["view"].get<std::string>());
  int tag = -1;
  for (const auto& [id, views] : seen_by)
    if (views.size() < 3 && tag < 0) tag = id;
  ASSERT_GE(tag, 0) << "every view sees every tag: the test needs a view that does not";
  const std::set<std::string> seeing = seen_by[tag];
  edit_dataset(scratch.path(), [tag](Json& j) {
    for (Json& t : j["markers"]["tags"])
      if (t["id"] == tag) t["T_world_tag"][1][3] = t["T_world_tag"][1][3].get<double>() + 0.5;
  });
  const CalibrationReport r = calibrate(scratch.path(), quiet_options());
  EXPECT_TRUE(r.failure.empty()) << r.failure;
  for (const formats::ViewEstimate& v : written(scratch.path()).views) {
    if (!seeing.count(v.name)) {
      EXPECT_EQ(v.status, Status::kOk) << v.name << ": " << v.note;
    }
    if (v.status == Status::kInconsistent) {
      EXPECT_TRUE(seeing.count(v.name)) << v.name;
    }
  }
  std::printf("[contradiction] tag %d misplaced by 0.5 m: seen in %zu views, %d inconsistent\n", tag, seeing.size(),
              r.views_inconsistent);
}

// check_view_consistency alone: Gaussian residuals of the model's sigma give
// chi2/dof near 1; residuals 10 times the cap are inconsistent whatever the
// estimated sigma.
TEST(Contradiction, ChiSquareOfWhitenedResidualsAgainstDegreesOfFreedom) {
  std::vector<TagDetection> dets(6);
  for (int i = 0; i < 6; ++i) {
    dets[i].refined = false;  // library corners, independent
    for (int k = 0; k < 4; ++k) dets[i].corners[k] = Vec2(100 * i + 60 * (k == 1 || k == 2), 60 * (k >= 2));
  }
  const NoiseModel noise(false);
  const double sigma = 0.7;  // px, within the library clamp [0.25, 2]
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0, sigma);
  std::vector<DetectionResidual> res;
  for (const TagDetection& d : dets) {
    DetectionResidual x{&d, 0, Vec8::Zero()};
    for (int i = 0; i < 8; ++i) x.r(i) = n(rng);
    res.push_back(x);
  }
  const ViewConsistency ok = check_view_consistency(res, noise, sigma);
  EXPECT_TRUE(ok.checked);
  EXPECT_EQ(ok.corners, 24);
  EXPECT_EQ(ok.dof, 42);
  // 48 squared standard normals: chi2/dof = 48/42 on average, far below 25.
  EXPECT_TRUE(ok.consistent) << ok.chi2 / ok.dof;
  EXPECT_GT(ok.chi2 / ok.dof, 0.5);
  EXPECT_LT(ok.chi2 / ok.dof, 2.0);

  // Every residual 20 px with an estimated sigma of 20 px: the cap (2 px)
  // makes chi2/dof = 48 * 100 / 42 = 114.
  for (DetectionResidual& x : res) x.r.setConstant(20.0);
  const ViewConsistency bad = check_view_consistency(res, noise, 20.0);
  EXPECT_FALSE(bad.consistent);
  EXPECT_NEAR(bad.chi2 / bad.dof, 48.0 * 100 / 42, 1e-9);
  EXPECT_TRUE(contains(bad.note, "chi2/dof")) << bad.note;

  // One tag: 2 degrees of freedom, checked; none left below one tag's 4 corners.
  res.resize(1);
  EXPECT_EQ(check_view_consistency(res, noise, 20.0).dof, 2);
}

}  // namespace
}  // namespace lfsim::calib
