// The light-field sweep in its quick form: every method on every setting,
// every column filled, every number finite, and one setting's PSNR and RMS
// error recomputed here from the renders and the held-out views' simulated
// images on disk (OpenCV's reading and our own sum, not the library's psnr).
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <set>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "lfsim/core/json.h"
#include "lfsim/lightfield/render.h"
#include "lfsim/report/report.h"
#include "scratch_dir.h"

namespace fs = std::filesystem;
using namespace lfsim;
using namespace lfsim::report;

namespace {

// Mean squared error over every pixel and channel of two 8-bit images.
double mse_of(const fs::path& a, const fs::path& b) {
  const cv::Mat x = cv::imread(a.string(), cv::IMREAD_COLOR), y = cv::imread(b.string(), cv::IMREAD_COLOR);
  EXPECT_FALSE(x.empty()) << a;
  EXPECT_FALSE(y.empty()) << b;
  EXPECT_EQ(x.size(), y.size());
  double sum = 0;
  for (int i = 0; i < x.rows; ++i)
    for (int j = 0; j < x.cols * 3; ++j) {
      const double d = double(x.ptr<uchar>(i)[j]) - double(y.ptr<uchar>(i)[j]);
      sum += d * d;
    }
  return sum / (double(x.rows) * x.cols * 3);
}

TEST(LightfieldSweep, QuickAgreesWithImagesOnDisk) {
  const test::ScratchDir dir("lightfield_sweep");
  ReportOptions o;
  o.quick = true;
  o.out = dir.path();
  o.quiet = true;
  Progress progress(true);
  const SweepContext ctx{o, dir.path() / "work" / "lightfield", progress};
  const Sweep s = run_lightfield_sweep(ctx);
  const Table& t = s.table;
  for (const auto& r : t.rows) std::printf("%s\n", Json(r).dump().c_str());
  for (const std::string& line : s.recommendations) std::printf("%s\n", line.c_str());
  for (const std::string& line : s.notes) std::printf("note: %s\n", line.c_str());

  EXPECT_EQ(s.id, "lightfield");
  const std::size_t methods = lightfield::all_methods().size();
  ASSERT_EQ(t.rows.size(), 4 * methods);  // four settings in the quick plan
  std::set<std::string> seen;
  for (std::size_t r = 0; r < t.rows.size(); ++r) {
    ASSERT_EQ(t.rows[r].size(), t.columns.size());
    seen.insert(t.rows[r][t.column("method")].get<std::string>());
    for (std::size_t c = 0; c < t.columns.size(); ++c) {
      const Json& v = t.rows[r][c];
      EXPECT_FALSE(v.is_null()) << t.columns[c].key << " in row " << r;  // every method serves a slab with depth
      if (v.is_number()) {
        EXPECT_TRUE(std::isfinite(v.get<double>())) << t.columns[c].key;
      }
    }
    // PSNR is the mean of per-view PSNRs, rmse pools the views' MSE: Jensen
    // puts the pooled PSNR at or below the mean.
    const double psnr = t.rows[r][t.column("psnr_db")].get<double>(), rmse = t.rows[r][t.column("rmse")].get<double>();
    EXPECT_LE(20 * std::log10(255 / rmse), psnr + 1e-9);
  }
  EXPECT_EQ(seen.size(), methods);
  EXPECT_EQ(s.pictures.size(), methods);
  for (const Picture& p : s.pictures) EXPECT_GT(fs::file_size(p.path), 100u) << p.path;
  EXPECT_EQ(s.recommendations.size(), 3u);
  ASSERT_FALSE(s.plots.empty());
  EXPECT_EQ(s.plots[0].y, "rmse");

  // The pictured setting (3x3 views, 0.1 m apart) with quadrilinear, from the files.
  std::size_t row = t.rows.size();
  for (std::size_t r = 0; r < t.rows.size(); ++r)
    if (t.rows[r][t.column("method")] == "quadrilinear" && t.rows[r][t.column("views")] == 9 &&
        std::abs(t.rows[r][t.column("baseline_m")].get<double>() - 0.1) < 1e-12)
      row = r;
  ASSERT_LT(row, t.rows.size());
  double psnr_sum = 0, mse_sum = 0;
  int n = 0;
  for (const char* ref : {"between", "off-lattice", "forward"}) {
    const double mse = mse_of(ctx.work / "views" / "3x3-stride2" / (std::string(ref) + "-quadrilinear.png"),
                              ctx.work / "data" / "holdouts" / "images" / (std::string(ref) + ".png"));
    ASSERT_GT(mse, 0);
    psnr_sum += 10 * std::log10(255.0 * 255.0 / mse);
    mse_sum += mse;
    ++n;
  }
  EXPECT_NEAR(t.rows[row][t.column("psnr_db")].get<double>(), psnr_sum / n, 1e-9);
  // Its error image: |render - truth| x 4 of the first held-out view, clamped.
  const cv::Mat render = cv::imread((ctx.work / "views" / "3x3-stride2" / "between-quadrilinear.png").string());
  const cv::Mat truth = cv::imread((ctx.work / "data" / "holdouts" / "images" / "between.png").string());
  const cv::Mat error = cv::imread((ctx.work / "errors" / "3x3-stride2-quadrilinear.png").string());
  ASSERT_FALSE(error.empty());
  cv::Mat expected;
  cv::absdiff(render, truth, expected);
  expected.convertTo(expected, CV_8U, 4);  // saturating
  EXPECT_EQ(cv::norm(error, expected, cv::NORM_INF), 0);
  EXPECT_NEAR(t.rows[row][t.column("rmse")].get<double>(), std::sqrt(mse_sum / n), 1e-9);
}

}  // namespace
