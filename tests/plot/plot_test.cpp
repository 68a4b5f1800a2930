// The gnuplot driver: the SVG is XML with one plot group per series, its
// titles and axis labels; log axes; PNGs; and a clear error without gnuplot.
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <pugixml.hpp>

#include "lfsim/plot/plot.h"
#include "scratch_dir.h"

namespace lfsim::plot {
namespace {

// Every element whose id starts with "gnuplot_plot_": one per drawn series.
int count_plot_groups(const pugi::xml_node& n) {
  int c = 0;
  for (const pugi::xml_node& child : n.children()) {
    const std::string id = child.attribute("id").as_string();
    if (std::string(child.name()) == "g" && id.rfind("gnuplot_plot_", 0) == 0) ++c;
    c += count_plot_groups(child);
  }
  return c;
}

bool has_text(const pugi::xml_node& n, const std::string& t) {
  if (n.type() == pugi::node_pcdata && std::string(n.value()).find(t) != std::string::npos) return true;
  for (const pugi::xml_node& child : n.children())
    if (has_text(child, t)) return true;
  return false;
}

Figure two_series() {
  Figure f;
  f.title = "error against time";
  f.x_label = "time per view (s)";
  f.y_label = "relMSE";
  Series a{"direct_integrator", {1, 2, 4}, {0.5, 0.25, 0.125}, {}};
  Series b{"path", {1, 2, 4}, {0.9, 0.45, 0.2}, {0.1, 0.05, 0.02}};
  f.series = {a, b};
  f.h_lines = {0.3};
  return f;
}

class PlotTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!available()) GTEST_SKIP() << "gnuplot not on PATH (Debian: gnuplot-nox)";
  }
};

TEST_F(PlotTest, SvgIsXmlWithAGroupPerSeriesAndTheLabels) {
  const std::string text = svg(two_series());
  pugi::xml_document doc;
  const pugi::xml_parse_result r = doc.load_string(text.c_str());
  ASSERT_TRUE(r) << r.description();
  const pugi::xml_node root = doc.child("svg");
  ASSERT_TRUE(root);
  EXPECT_EQ(count_plot_groups(root), 3);  // the two series and the threshold line
  EXPECT_TRUE(has_text(root, "time per view (s)"));
  EXPECT_TRUE(has_text(root, "relMSE"));
  EXPECT_TRUE(has_text(root, "direct_integrator"));  // noenhanced: the underscore stays
  EXPECT_TRUE(has_text(root, "error against time"));
  // The same figure draws the same bytes.
  EXPECT_EQ(text, svg(two_series()));
}

TEST_F(PlotTest, LogAxisHasDecadeTicks) {
  Figure f = two_series();
  f.log_x = f.log_y = true;
  f.series[0].x = {1e-3, 1e-1, 10};
  f.series[0].y = {1e-4, 1e-2, 0};  // 0 cannot be drawn on a log axis: left out
  const std::string lin = svg(two_series()), log = svg(f);
  pugi::xml_document doc;
  ASSERT_TRUE(doc.load_string(log.c_str()));
  // Decade tick labels of the log x axis (set format '%g').
  EXPECT_TRUE(has_text(doc.child("svg"), "0.001"));
  EXPECT_TRUE(has_text(doc.child("svg"), "10"));
  EXPECT_TRUE(has_text(doc.child("svg"), "0.0001"));
  EXPECT_NE(lin, log);
}

TEST_F(PlotTest, BarsWithTickLabelsAndEmptyFigure) {
  Figure f;
  f.x_tick_labels = {"view_a", "view_b", "view_c"};
  f.series = {Series{"error", {0, 1, 2}, {1, 2, 3}, {0.1, 0.2, 0.3}, Series::Style::Bars}};
  pugi::xml_document doc;
  const std::string text = svg(f);
  ASSERT_TRUE(doc.load_string(text.c_str()));
  EXPECT_TRUE(has_text(doc.child("svg"), "view_b"));
  EXPECT_EQ(count_plot_groups(doc.child("svg")), 2);  // the bars and their error bars
  Figure empty;
  empty.series = {Series{"nothing", {1}, {std::nan("")}, {}}};
  pugi::xml_document doc2;
  ASSERT_TRUE(doc2.load_string(svg(empty).c_str()));
  EXPECT_TRUE(has_text(doc2.child("svg"), "no data"));
}

TEST_F(PlotTest, PngIsWrittenAtomically) {
  test::ScratchDir dir("plot");
  const auto p = dir.path() / "a.png";
  write_png(two_series(), p);
  std::ifstream in(p, std::ios::binary);
  std::string head(8, '\0');
  in.read(head.data(), 8);
  EXPECT_EQ(head, std::string("\x89PNG\r\n\x1a\n", 8));
  for (const auto& e : std::filesystem::directory_iterator(dir.path())) EXPECT_EQ(e.path().filename(), "a.png");
}

TEST(PlotMissing, WithoutGnuplotOnPathTheErrorNamesIt) {
  const char* old = std::getenv("PATH");
  const std::string saved = old ? old : "";
  test::ScratchDir dir("plot_nopath");
  ::setenv("PATH", dir.path().c_str(), 1);
  EXPECT_FALSE(available());
  try {
    svg(two_series());
    ADD_FAILURE() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("gnuplot"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("gnuplot-nox"), std::string::npos) << e.what();
  }
  EXPECT_THROW(write_png(two_series(), dir.path() / "x.png"), std::runtime_error);
  EXPECT_FALSE(std::filesystem::exists(dir.path() / "x.png"));
  ::setenv("PATH", saved.c_str(), 1);
}

}  // namespace
}  // namespace lfsim::plot
