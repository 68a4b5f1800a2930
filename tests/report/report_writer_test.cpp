// The report's pieces on hand-made tables: the Pareto front and the cheapest
// row within a target, the options' checks, and the writer (HTML that parses
// as XML, with no external reference; JSON with every cell).
#include <fstream>
#include <sstream>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <pugixml.hpp>

#include "lfsim/core/error.h"
#include "lfsim/core/json.h"
#include "lfsim/plot/plot.h"
#include "lfsim/report/report.h"
#include "run_lfsim.h"
#include "scratch_dir.h"

namespace lfsim::report {
namespace {

std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// (time, error) pairs, with a null and a duplicate.
Table hand_table() {
  Table t;
  t.columns = {{"name", "name", ""}, {"time", "time", "s"}, {"err", "error", "px"}};
  t.rows = {{"a", 1.0, 5.0}, {"b", 2.0, 3.0}, {"c", 3.0, 4.0}, {"d", 4.0, 1.0},
            {"e", 2.0, 3.0}, {"f", nullptr, 0.1}, {"g", 5.0, nullptr}, {"h", 6.0, 1.0}};
  return t;
}

TEST(ReportTable, ColumnIndex) {
  const Table t = hand_table();
  EXPECT_EQ(t.column("name"), 0);
  EXPECT_EQ(t.column("err"), 2);
  EXPECT_EQ(t.column("nope"), -1);
}

TEST(ReportTable, ParetoFrontByHand) {
  // a (1,5): fastest; b (2,3) beats c (3,4); d (4,1) most accurate; e equals
  // b (the first of equals stays); h (6,1) is beaten by d; f and g have no
  // number.
  const std::vector<std::size_t> front = pareto_front(hand_table(), "time", "err");
  EXPECT_EQ(front, (std::vector<std::size_t>{0, 1, 3}));
  EXPECT_THROW(pareto_front(hand_table(), "time", "missing"), std::invalid_argument);
}

TEST(ReportTable, CheapestWithinByHand) {
  const Table t = hand_table();
  EXPECT_EQ(cheapest_within(t, "time", "err", 3.0), std::optional<std::size_t>(1));   // b, not e (same cost)
  EXPECT_EQ(cheapest_within(t, "time", "err", 2.0), std::optional<std::size_t>(3));   // d
  EXPECT_EQ(cheapest_within(t, "time", "err", 100.0), std::optional<std::size_t>(0)); // a
  EXPECT_EQ(cheapest_within(t, "time", "err", 0.5), std::nullopt);                     // only f, which has no time
}

TEST(ReportOptionsCheck, RefusesImpossibleValues) {
  ReportOptions o;
  EXPECT_THROW(o.check(), InputError);  // no folder
  test::ScratchDir dir("report_check");
  o.out = dir.path() / "out";
  EXPECT_NO_THROW(o.check());
  o.out = dir.write("file", "x");  // a file, not a folder
  EXPECT_THROW(o.check(), InputError);
  o.out = dir.path() / "out";
  o.only = {"rendering", "nonsense"};
  try {
    o.check();
    ADD_FAILURE() << "no exception";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("nonsense"), std::string::npos) << e.what();
  }
  o.only = {};
  o.threads = -1;
  EXPECT_THROW(o.check(), InputError);
}

TEST(ReportCommand, BadInputExitsTwoAndWritesNothing) {
  test::ScratchDir dir("report_bad");
  const auto out = dir.path() / "out";
  const test::LfsimRun r = test::run_lfsim({"report", "--quick", "--only", "bogus", "-o", out.string()}, dir.path());
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("bogus"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(out));
}

Sweep hand_sweep(const std::filesystem::path& picture) {
  Sweep s = sweep_from_rows("hand", "A <hand> made & sweep", "Intro with \"quotes\".",
                            {{"name", "name", ""}, {"time", "time", "s"}, {"err", "error", "px"}, {"ok", "ok", ""}},
                            {{"a", 1.0, 5.0, true}, {"b", 2.0, 3.0, false}, {"c", 4.0, std::nan(""), true}});
  s.plots.push_back({"hand-plot", "error against time", "time", "err", "", true, true, true, "", ""});
  s.plots.push_back({"hand-plot-b", "only b", "time", "err", "", false, false, true, "name", "b"});
  s.pictures.push_back({picture, "a grey square"});
  s.recommendations.push_back("Use b.");
  s.notes.push_back("A note.");
  return s;
}

int count(const pugi::xml_node& n, const char* name) {
  int c = std::string(n.name()) == name;
  for (const pugi::xml_node& ch : n.children()) c += count(ch, name);
  return c;
}

TEST(ReportWriter, HtmlIsWellFormedSelfContainedAndJsonHoldsEveryCell) {
  test::ScratchDir dir("report_writer");
  const auto png = dir.path() / "grey.png";
  cv::imwrite(png.string(), cv::Mat(8, 8, CV_8UC1, cv::Scalar(128)));
  ReportOptions o;
  o.out = dir.path() / "out";
  o.quick = true;
  Machine m = describe_machine();
  const auto html = write_report({hand_sweep(png)}, m, o);
  EXPECT_EQ(html, o.out / "report.html");
  const std::string text = slurp(html);
  EXPECT_EQ(text.find("http://"), std::string::npos);
  EXPECT_EQ(text.find("https://"), std::string::npos);
  pugi::xml_document doc;
  const pugi::xml_parse_result r = doc.load_string(text.c_str(), pugi::parse_default | pugi::parse_doctype);
  ASSERT_TRUE(r) << r.description() << " at offset " << r.offset;
  const pugi::xml_node root = doc.child("html");
  ASSERT_TRUE(root);
  EXPECT_EQ(count(root, "img"), 1);
  EXPECT_EQ(count(root, "svg"), plot::available() ? 2 : 0);
  EXPECT_NE(text.find("data:image/png;base64,"), std::string::npos);
  EXPECT_NE(text.find("A &lt;hand&gt; made &amp; sweep"), std::string::npos);
  EXPECT_NE(text.find("time (s)"), std::string::npos);  // unit in the header
  EXPECT_NE(text.find("Where it runs"), std::string::npos);
  // Ids are unique across the inline SVGs.
  EXPECT_NE(text.find("id='p0_gpDot'"), std::string::npos);
  if (plot::available()) {
    EXPECT_NE(text.find("id='p1_gpDot'"), std::string::npos);
  }
  const Json j = read_json_file(o.out / "report.json");
  ASSERT_EQ(j["sweeps"].size(), 1u);
  const Json& rows = j["sweeps"][0]["rows"];
  ASSERT_EQ(rows.size(), 3u);
  EXPECT_EQ(rows[1]["name"], "b");
  EXPECT_DOUBLE_EQ(rows[1]["time"].get<double>(), 2.0);
  EXPECT_TRUE(rows[2]["err"].is_null());  // NaN becomes null
  EXPECT_EQ(rows[0]["ok"], true);
  EXPECT_EQ(j["machine"]["cores"], m.cores);
  EXPECT_TRUE(j["options"]["quick"].get<bool>());
  EXPECT_TRUE(j["versions"].contains("opencv"));
  // Atomic writes: nothing but the two files.
  int files = 0;
  for (const auto& e : std::filesystem::directory_iterator(o.out)) {
    (void)e;
    ++files;
  }
  EXPECT_EQ(files, 2);
}

TEST(ReportMachine, DescribesThisMachine) {
  const Machine m = describe_machine();
  EXPECT_GT(m.cores, 0);
  EXPECT_FALSE(m.processor.empty());
  EXPECT_FALSE(m.simd.empty());
  EXPECT_EQ(m.date.size(), 20u);  // 2026-12-24T18:00:00Z
  EXPECT_EQ(m.date.back(), 'Z');
}

}  // namespace
}  // namespace lfsim::report
