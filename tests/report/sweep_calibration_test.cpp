// The simulation -> calibration sweep in its quick form on the mirror rig
// (one view, four points): every column filled, every number finite, and the
// figures agree with a direct measurement: the translation median of one
// point recomputed by calibrating its dataset again and verifying it, and its
// simulation time per view read back from the dataset's log.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "lfsim/calib/calibrate.h"
#include "lfsim/calib/verify.h"
#include "lfsim/core/json.h"
#include "lfsim/formats/verification.h"
#include "lfsim/report/report.h"
#include "scratch_dir.h"

namespace fs = std::filesystem;
using namespace lfsim;
using namespace lfsim::report;

namespace {

double number_at(const Table& t, std::size_t r, const std::string& key) {
  const int c = t.column(key);
  EXPECT_GE(c, 0) << key;
  EXPECT_TRUE(t.rows[r][c].is_number()) << key << " in row " << r << ": " << t.rows[r][c].dump();
  return t.rows[r][c].is_number() ? t.rows[r][c].get<double>() : NAN;
}

TEST(CalibrationSweep, QuickMirrorsAgreesWithDirectMeasurement) {
  const test::ScratchDir dir("calibration_sweep");
  ReportOptions o;
  o.quick = true;
  o.rig = "tagroom-mirrors";
  o.out = dir.path();
  o.quiet = true;
  Progress progress(true);
  const SweepContext ctx{o, dir.path() / "work" / "calibration", progress};
  const Sweep s = run_calibration_sweep(ctx);

  EXPECT_EQ(s.id, "calibration");
  const Table& t = s.table;
  for (const auto& r : t.rows) std::printf("%s\n", Json(r).dump().c_str());
  for (const std::string& line : s.recommendations) std::printf("%s\n", line.c_str());
  for (const std::string& line : s.notes) std::printf("note: %s\n", line.c_str());
  // spp 4 and 16, with and without the sensor model: the quick plan on one rig.
  ASSERT_EQ(t.rows.size(), 4u);
  for (const char* key : {"rig", "integrator", "spp", "sensor_model", "s_per_view", "calibrate_s", "refined_corner_px",
                          "library_corner_px", "rotation_deg", "translation_mm", "facet_normal_deg_max",
                          "facet_offset_mm_max", "sigma1", "sigma2", "sigma3"})
    EXPECT_GE(t.column(key), 0) << key;
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    ASSERT_EQ(t.rows[r].size(), t.columns.size());
    for (std::size_t c = 0; c < t.columns.size(); ++c) {
      const Json& v = t.rows[r][c];
      // The mirror rig has facets: no cell of a verified point is empty.
      EXPECT_FALSE(v.is_null()) << t.columns[c].key << " in row " << r;
      if (v.is_number()) {
        EXPECT_TRUE(std::isfinite(v.get<double>())) << t.columns[c].key;
      }
    }
    EXPECT_EQ(t.rows[r][t.column("rig")], "tagroom-mirrors");
    EXPECT_GT(number_at(t, r, "s_per_view"), 0);
    const double s1 = number_at(t, r, "sigma1"), s2 = number_at(t, r, "sigma2"), s3 = number_at(t, r, "sigma3");
    EXPECT_LE(s1, s2);
    EXPECT_LE(s2, s3);
    EXPECT_LE(s3, 1.0);
  }
  // Rows of one rig run from cheap to dear (the plot's series order).
  for (std::size_t r = 1; r < t.rows.size(); ++r)
    EXPECT_LE(number_at(t, r - 1, "s_per_view"), number_at(t, r, "s_per_view"));
  EXPECT_EQ(s.pictures.size(), 4u);
  for (const Picture& p : s.pictures) {
    const cv::Mat thumb = cv::imread(p.path.string(), cv::IMREAD_COLOR);
    ASSERT_FALSE(thumb.empty()) << p.path;
    EXPECT_EQ(thumb.cols, 320) << p.path;  // the 640 px overlay, halved
    EXPECT_EQ(thumb.rows, 240) << p.path;
  }
  // 1, 0.1 and 0.01 mm, down to the first target no setting reaches.
  ASSERT_FALSE(s.recommendations.empty());
  EXPECT_LE(s.recommendations.size(), 3u);
  for (const std::string& line : s.recommendations) EXPECT_EQ(line.rfind("For a translation median of ", 0), 0u) << line;
  ASSERT_EQ(s.plots.size(), 2u);
  EXPECT_EQ(s.plots[0].y, "translation_mm");

  // Direct measurement on the 16 spp point without the sensor model.
  std::size_t row = t.rows.size();
  for (std::size_t r = 0; r < t.rows.size(); ++r)
    if (t.rows[r][t.column("spp")] == 16 && t.rows[r][t.column("sensor_model")] == false) row = r;
  ASSERT_LT(row, t.rows.size());
  const fs::path ds = ctx.work / "tagroom-mirrors-direct-16";
  ASSERT_TRUE(fs::exists(ds / "dataset.json"));
  calib::CalibrateOptions co;
  co.quiet = true;
  co.overlays = false;
  co.output = dir.path() / "again.json";
  calib::calibrate(ds, co);
  calib::VerifyOptions vo;
  vo.quiet = true;
  vo.calibrations = {co.output};
  vo.output_dir = dir.path() / "again";
  fs::create_directories(vo.output_dir);
  const formats::Verification v = formats::verification_from_json(calib::verify(ds, vo).verification, "again");
  std::vector<double> mm;
  for (const formats::ViewError& e : v.poses.per_view)
    if (e.translation_error_mm) mm.push_back(*e.translation_error_mm);
  ASSERT_FALSE(mm.empty());
  std::sort(mm.begin(), mm.end());
  const double median = mm.size() % 2 ? mm[mm.size() / 2] : 0.5 * (mm[mm.size() / 2 - 1] + mm[mm.size() / 2]);
  EXPECT_NEAR(number_at(t, row, "translation_mm"), median, 1e-9 * std::max(1.0, median));
  ASSERT_TRUE(v.facets);
  EXPECT_NEAR(number_at(t, row, "facet_normal_deg_max"), *v.facets->normal_error_deg.max, 1e-12);

  // The render time per view, from the simulation's own log.
  const Json log = Json::parse(std::ifstream(ds / "log.json"));
  double sum = 0;
  for (const Json& view : log.at("views")) sum += view.at("seconds").get<double>();
  EXPECT_NEAR(number_at(t, row, "s_per_view"), sum / log.at("views").size(), 1e-6 * sum);
}

}  // namespace
