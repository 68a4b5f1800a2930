// lfsim bench lightfield: the study library's pieces against hand-derived
// values (centred sub-grids, masked PSNR, subsets, the plot writer without
// gnuplot), bad options (exit 2, nothing written), and the --quick run
// (BenchLightfieldSlow: label slow) with its report checked for what the
// geometry implies.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <fstream>

#include "lfsim/plot/plot.h"
#include "lfsim/core/error.h"
#include "lfsim/core/json.h"
#include "lfsim/lightfield/study.h"
#include "run_lfsim.h"
#include "scratch_dir.h"

namespace fs = std::filesystem;

namespace lfsim::test {
namespace {

using lightfield::centred_subgrid;

TEST(BenchLightfieldStudy, CentredSubgridsOfANineByNineGrid) {
  using RC = std::vector<std::array<int, 2>>;
  EXPECT_EQ(centred_subgrid(9, 9, 1, 1, 2), (RC{{4, 4}}));
  // Even sub-grids at stride 2 straddle the centre: rows and columns 3 and 5.
  EXPECT_EQ(centred_subgrid(9, 9, 2, 2, 2), (RC{{3, 3}, {3, 5}, {5, 3}, {5, 5}}));
  const RC wide = centred_subgrid(9, 9, 3, 3, 4);
  EXPECT_EQ(wide.front(), (std::array<int, 2>{0, 0}));
  EXPECT_EQ(wide[4], (std::array<int, 2>{4, 4}));
  EXPECT_EQ(wide.back(), (std::array<int, 2>{8, 8}));
  EXPECT_EQ(centred_subgrid(9, 9, 5, 5, 2).size(), 25u);
  // An even sub-grid at an odd stride cannot be centred on an odd grid; 3x3 at stride 5 does not fit.
  EXPECT_THROW(centred_subgrid(9, 9, 2, 2, 1), InputError);
  EXPECT_THROW(centred_subgrid(9, 9, 3, 3, 5), InputError);
  EXPECT_THROW(centred_subgrid(9, 9, 0, 0, 1), InputError);
}

TEST(BenchLightfieldStudy, MaskedPsnrCountsOnlyMaskedPixels) {
  lightfield::Rgb8Image a{2, 1, {10, 10, 10, 50, 50, 50}}, b{2, 1, {13, 13, 13, 50, 50, 50}};
  // Pixel 0 differs by 3 in every channel: MSE 9 over it, 4.5 over both.
  EXPECT_NEAR(lightfield::psnr_masked(a, b, {255, 0}), 10 * std::log10(255.0 * 255.0 / 9.0), 1e-12);
  EXPECT_NEAR(lightfield::psnr_masked(a, b, {1, 1}), lightfield::psnr(a, b), 1e-12);
  EXPECT_NEAR(lightfield::psnr(a, b), 10 * std::log10(255.0 * 255.0 / 4.5), 1e-12);
  EXPECT_TRUE(std::isinf(lightfield::psnr_masked(a, b, {0, 1})));
  EXPECT_TRUE(std::isinf(lightfield::psnr_masked(a, b, {0, 0})));
}

TEST(BenchLightfieldStudy, SubsetKeepsCaptureOrderAndRefusesUnknownViews) {
  lightfield::Capture c;
  c.input = "ds";
  for (const char* n : {"a", "b", "c"}) {
    lightfield::PosedView v;
    v.name = n;
    c.views.push_back(v);
  }
  const lightfield::Capture s = lightfield::subset_capture(c, {"c", "a"});
  ASSERT_EQ(s.views.size(), 2u);
  EXPECT_EQ(s.views[0].name, "a");
  EXPECT_EQ(s.views[1].name, "c");
  try {
    lightfield::subset_capture(c, {"a", "zz"});
    FAIL() << "no InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("zz"), std::string::npos) << e.what();
  }
}

TEST(BenchLightfieldStudy, PlotWithoutGnuplotWritesTheDataAndSaysWhy) {
  ScratchDir dir("bench_plot");
  lightfield::Plot p;
  p.title = "t";
  p.x = {1, 4};
  p.series = {{"quadrilinear", {20.5, NAN}}};
  const char* old = std::getenv("PATH");
  const std::string saved = old ? old : "";
  ::setenv("PATH", (dir.path() / "nothing-here").c_str(), 1);
  std::string why;
  const auto files = lightfield::write_plot(p, dir.path() / "p", &why);
  ::setenv("PATH", saved.c_str(), 1);
  EXPECT_TRUE(files.empty());
  EXPECT_NE(why.find("gnuplot"), std::string::npos) << why;
  EXPECT_EQ(read_text(dir.path() / "p.dat"), "# x \"quadrilinear\"\n1 20.5\n4 NaN\n");
  EXPECT_FALSE(fs::exists(dir.path() / "p.svg"));
  if (plot::available()) {  // and with it: an SVG and a PNG
    const auto drawn = lightfield::write_plot(p, dir.path() / "q", &why);
    ASSERT_EQ(drawn.size(), 2u) << why;
    EXPECT_NE(read_text(dir.path() / "q.svg").find("<svg"), std::string::npos);
    EXPECT_EQ(read_text(dir.path() / "q.png").substr(1, 3), "PNG");
  }
}

TEST(BenchLightfieldCli, BadOptionsExitTwoAndWriteNothing) {
  ScratchDir dir("bench_cli");
  const fs::path out = dir.path() / "out";
  struct Case {
    std::vector<std::string> args;
    std::string message;
  };
  const Case cases[] = {
      {{"--methods", "quadrilinear,bogus"}, "bogus"},
      {{"--scene", "no-such-scene"}, "no-such-scene"},
      {{"--threads", "-1"}, "threads"},
      {{"--spacing", "0"}, "spacing"},
      {{"--bogus-option"}, "bogus-option"},
  };
  int k = 0;
  for (const Case& c : cases) {
    std::vector<std::string> args = {"bench", "lightfield", "--quick", "-o", out.string()};
    args.insert(args.end(), c.args.begin(), c.args.end());
    const LfsimRun r = run_lfsim(args, dir.path() / ("logs" + std::to_string(k++)));
    EXPECT_EQ(r.exit_code, 2) << c.args.front() << ": " << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out)) << c.args.front();
  }
  // A scene file that does not parse: refused before the output folder is made.
  std::ofstream(dir.path() / "bad.xml") << "<scene version=\"3.0.0\"><shape type=\"nosuchshape\"/></scene>\n";
  const LfsimRun bad = run_lfsim({"bench", "lightfield", "--quick", "-o", out.string(), "--scene", (dir.path() / "bad.xml").string()},
                                 dir.path() / "logs_bad_scene");
  EXPECT_EQ(bad.exit_code, 2) << bad.err;
  EXPECT_NE(bad.err.find("bad.xml"), std::string::npos) << bad.err;
  EXPECT_FALSE(fs::exists(out));
  // An output that is a file.
  std::ofstream(dir.path() / "file") << "x";
  const LfsimRun r = run_lfsim({"bench", "lightfield", "--quick", "-o", (dir.path() / "file").string()}, dir.path() / "logs_file");
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("not a folder"), std::string::npos) << r.err;
}

// The PSNR of a summary: a number, "inf" (identical) or null.
double db(const Json& v) {
  if (v.is_string()) return v.get<std::string>() == "inf" ? INFINITY : NAN;
  return v.is_number() ? v.get<double>() : NAN;
}

const Json& summary_of(const Json& run, const std::string& method) {
  for (const Json& m : run["summary"])
    if (m["method"] == method) return m;
  ADD_FAILURE() << "no " << method << " in " << run["label"];
  static const Json none;
  return none;
}

TEST(BenchLightfieldSlow, QuickRunWritesAConsistentReport) {
  ScratchDir dir("bench_quick");
  const fs::path out = dir.path() / "bench";
  const LfsimRun r = run_lfsim({"bench", "lightfield", "--quick", "-t", "2", "-q", "-o", out.string()}, dir.path() / "logs");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  ASSERT_TRUE(fs::is_regular_file(out / "lightfield-bench.md"));
  const std::string md = read_text(out / "lightfield-bench.md");
  EXPECT_NE(md.find("## Study 1"), std::string::npos);
  EXPECT_NE(md.find("## Study 2"), std::string::npos);
  const Json j = Json::parse(read_text(out / "lightfield-bench.json"));
  ASSERT_EQ(j["format"], "lfsim-bench-lightfield");

  // Study 1: the sub-grids hold 1, 4, 9, 16 and 25 views of the dense grid.
  const Json& views = j["study1"]["views"];
  ASSERT_EQ(views.size(), 5u);
  double last_coverage = -1;
  for (std::size_t i = 0; i < views.size(); ++i) {
    const int n = int(i + 1);
    EXPECT_EQ(views[i]["params"]["views"], n * n);
    EXPECT_EQ(views[i]["views"].size(), std::size_t(n * n));
    const Json& q = summary_of(views[i], "quadrilinear");
    // The centre pose's captured image: the odd grids hold that view, and
    // quadrilinear at a captured pose returns it.
    if (n % 2 == 1) {
      EXPECT_GE(db(q["captured_psnr_db"]), 45.0) << views[i]["label"];
    }
    // Nested hulls: more views never cover less of a novel view.
    EXPECT_GE(q["coverage"].get<double>(), last_coverage) << views[i]["label"];
    last_coverage = q["coverage"].get<double>();
    EXPECT_TRUE(std::isfinite(db(q["psnr_db"])));
  }
  // One view has no hull: quadrilinear covers nothing but that view's own pixels (none of a moved pose's).
  EXPECT_LT(summary_of(views[0], "quadrilinear")["coverage"].get<double>(), 0.05);
  const Json& spacing = j["study1"]["spacing"];
  ASSERT_EQ(spacing.size(), 3u);
  for (std::size_t i = 1; i < spacing.size(); ++i) {
    EXPECT_NEAR(spacing[i]["params"]["spacing_m"].get<double>(), 2 * spacing[i - 1]["params"]["spacing_m"].get<double>(), 1e-12);
    EXPECT_GE(summary_of(spacing[i], "quadrilinear")["coverage"].get<double>(),
              summary_of(spacing[i - 1], "quadrilinear")["coverage"].get<double>());
  }
  EXPECT_GT(j["study1"]["setup"]["noise_floor_db"].get<double>(), 10.0);

  // Study 2: equal cost, and the mirror views see only through their facets.
  const Json& designs = j["study2"]["designs"];
  ASSERT_EQ(designs.size(), 2u);
  EXPECT_EQ(designs[0]["design"], "grid");
  EXPECT_EQ(designs[0]["capture"]["captured_pixels"], designs[1]["capture"]["captured_pixels"]);
  EXPECT_EQ(designs[0]["capture"]["views"], 9);
  EXPECT_EQ(designs[1]["capture"]["views"], 9);
  const double grid_cov = summary_of(designs[0]["truth"][0], "quadrilinear")["coverage"].get<double>();
  const double mirror_cov = summary_of(designs[1]["truth"][0], "quadrilinear")["coverage"].get<double>();
  EXPECT_GT(grid_cov, 0.9);  // each grid view sees the whole wide field
  EXPECT_LT(mirror_cov, 0.5);
  // The footprint is the mirrors' exact-pose quadrilinear coverage: over it
  // their quadrilinear renders score what they score over their covered pixels.
  for (const Json& ref : designs[1]["truth"][0]["references"])
    for (const Json& m : ref["methods"])
      if (m["method"] == "quadrilinear") {
        EXPECT_EQ(db(m["psnr_footprint_db"]), db(m["psnr_covered_db"])) << ref["reference"];
      }
  EXPECT_TRUE(std::isfinite(db(summary_of(designs[0]["truth"][0], "quadrilinear")["psnr_footprint_db"])));
  EXPECT_GT(j["study2"]["setup"]["noise_floor_db"]["wide"].get<double>(), 10.0);
  for (const Json& d : designs) {
    EXPECT_TRUE(d["capture"]["calibration"].contains("verification") || d["capture"]["calibration"].contains("error"));
    if (!d["calibrated"].empty()) {
      EXPECT_TRUE(d["calibration_loss_db"].contains("wide"));
    }
  }
  // Plots: drawn when gnuplot is installed, else the report says why.
  if (plot::available()) {
    for (const char* p : {"study1-views.svg", "study1-spacing.svg", "study2-wide.svg", "study2-narrow.svg"})
      EXPECT_TRUE(fs::is_regular_file(out / p)) << p;
  } else {
    EXPECT_FALSE(j["plot_note"].get<std::string>().empty());
  }
}

}  // namespace
}  // namespace lfsim::test
