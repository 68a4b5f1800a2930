// `lfsim report --quick --only rendering detection stability`, run once (one
// test, so that ctest's process per test runs it once too): one figure of each sweep against a direct measurement, the page
// against an XML parser, and the page in headless Chromium when installed.
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <map>
#include <memory>

#include <gtest/gtest.h>
#include <pugixml.hpp>

#include "lfsim/calib/dataset.h"
#include "lfsim/calib/detect.h"
#include "lfsim/core/json.h"
#include "lfsim/render/study.h"
#include "lfsim/report/stability.h"
#include "run_lfsim.h"
#include "scratch_dir.h"

extern char** environ;

namespace lfsim::report {
namespace {

namespace fs = std::filesystem;

// The run shared by every check (one test: ctest runs each test in its own
// process, and the report is run once).
std::unique_ptr<test::ScratchDir> dir_;
fs::path out_;
test::LfsimRun run_;
Json json_;

const Json& sweep(const std::string& id) {
  for (const Json& s : json_["sweeps"])
    if (s["id"] == id) return s;
  ADD_FAILURE() << "no sweep " << id;
  static const Json none = Json::object();
  return none;
}
const Json* row(const std::string& id, const std::string& key, const Json& value, const std::string& key2 = "",
                const Json& value2 = nullptr) {
  for (const Json& r : sweep(id)["rows"])
    if (r[key] == value && (key2.empty() || r[key2] == value2)) return &r;
  return nullptr;
}

void CheckPrintsThePageAndHoldsTheThreeSweepsAndTheMachine() {
  EXPECT_NE(run_.out.find((out_ / "report.html").string()), std::string::npos) << run_.out;
  ASSERT_EQ(json_["sweeps"].size(), 3u);
  for (const char* id : {"rendering", "detection", "stability"}) EXPECT_FALSE(sweep(id)["rows"].empty()) << id;
  EXPECT_GT(json_["machine"]["cores"].get<int>(), 0);
  EXPECT_FALSE(json_["machine"]["simd"].get<std::string>().empty());
}

// Same scene, integrator, sample count, scale, seed: the renderer is
// deterministic, so a direct study of the one cell gives the same relMSE.
void CheckRenderingFigureMatchesADirectRender() {
  const Json* r = row("rendering", "scene", "cornellbox", "integrator", "path");
  ASSERT_TRUE(r);
  const Json* cell = nullptr;
  for (const Json& x : sweep("rendering")["rows"])
    if (x["scene"] == "cornellbox" && x["integrator"] == "path" && x["spp"] == 16) cell = &x;
  ASSERT_TRUE(cell);
  render::StudyOptions o;
  o.scenes = {"cornellbox"};
  o.integrators = {"path"};
  o.spp = {16};
  o.reference_spp = 256;
  o.repeats = 1;
  o.scale = 0.125;
  o.seed = 1;
  o.progress = false;
  const render::StudyResult direct = render::run_integrator_study(o);
  ASSERT_EQ(direct.scenes.size(), 1u);
  ASSERT_EQ(direct.scenes[0].cells.size(), 1u);
  EXPECT_NEAR((*cell)["rel_mse"].get<double>(), direct.scenes[0].cells[0].rel_mse,
              1e-12 * direct.scenes[0].cells[0].rel_mse);
  EXPECT_NEAR((*cell)["reference_rel_mse"].get<double>(), direct.scenes[0].reference_rel_mse,
              1e-12 * direct.scenes[0].reference_rel_mse);
}

// Every view of the report's detection dataset detected again here, the
// matching to truth and the median written out independently.
void CheckDetectionFigureMatchesADirectDetection() {
  const Json* r = row("detection", "decimate", 1, "refine", true);
  ASSERT_TRUE(r);
  const fs::path ds = out_ / "work" / "detection" / "dataset";
  const calib::Dataset dataset = calib::load_dataset(ds);
  const std::optional<formats::Truth> truth = calib::load_truth(ds);
  ASSERT_TRUE(truth);
  calib::DetectorOptions o;
  o.decimate = 1;
  o.refine = true;
  calib::TagDetector detector(o);
  std::vector<double> errors;
  for (const calib::ViewInfo& v : dataset.views) {
    const calib::GreyImage img = calib::load_grey(v.image, dataset.images);
    for (const calib::TagDetection& d : detector.detect(img))
      for (const formats::TruthObservation& ob : truth->observations)
        if (ob.view == v.name && ob.tag == d.id && ob.facet == -1)
          for (int k = 0; k < 4; ++k)
            if (ob.corners_px[k]) errors.push_back((d.corners[k] - *ob.corners_px[k]).norm());
  }
  ASSERT_FALSE(errors.empty());
  std::sort(errors.begin(), errors.end());
  const std::size_t n = errors.size();
  const double median = n % 2 ? errors[n / 2] : 0.5 * (errors[n / 2 - 1] + errors[n / 2]);
  EXPECT_NEAR((*r)["corner_median_px"].get<double>(), median, 1e-9);
  EXPECT_LT(median, 0.5);  // refined corners on a clean render
}

// One stability case's image detected here against its exact corners.
void CheckStabilityFigureMatchesADirectDetection() {
  const std::string name = "steep tag (75 deg)";
  const Json* r = row("stability", "case", name);
  ASSERT_TRUE(r);
  EXPECT_EQ((*r)["status"], "ok");
  const StabilityCaseImage c = stability_case_image(name, 0, 1);
  ASSERT_EQ(c.truth.size(), 1u);
  calib::DetectorOptions o;
  o.threads = 1;
  calib::TagDetector detector(o);
  const std::vector<calib::TagDetection> dets = detector.detect(c.image);
  ASSERT_EQ(dets.size(), 1u);
  EXPECT_EQ(dets[0].id, c.truth[0].id);
  double worst = 0;
  for (int k = 0; k < 4; ++k) worst = std::max(worst, (dets[0].corners[k] - c.truth[0].corners_px[k]).norm());
  EXPECT_NEAR((*r)["corner_max_px"].get<double>(), worst, 1e-9);
  // The truth corners: a tag turned 75 deg is much narrower than tall.
  const double w = (c.truth[0].corners_px[1] - c.truth[0].corners_px[0]).norm();
  const double h = (c.truth[0].corners_px[3] - c.truth[0].corners_px[0]).norm();
  EXPECT_LT(w, 0.4 * h);
  for (const Json& x : sweep("stability")["rows"]) EXPECT_NE(x["status"], "FAILED") << x.dump();
}

int count_elements(const pugi::xml_node& n, const char* name) {
  int c = std::string(n.name()) == name;
  for (const pugi::xml_node& ch : n.children()) c += count_elements(ch, name);
  return c;
}

void CheckPageParsesAndHoldsEveryPlotAndPicture() {
  const std::string text = test::read_text(out_ / "report.html");
  EXPECT_EQ(text.find("http://"), std::string::npos);
  EXPECT_EQ(text.find("https://"), std::string::npos);
  pugi::xml_document doc;
  const pugi::xml_parse_result pr = doc.load_string(text.c_str(), pugi::parse_default | pugi::parse_doctype);
  ASSERT_TRUE(pr) << pr.description() << " at " << pr.offset;
  std::size_t plots = 0, pictures = 0;
  for (const Json& s : json_["sweeps"]) {
    plots += s["plots"].size();
    pictures += s["pictures"].size();
  }
  EXPECT_GE(plots, 5u);  // a plot per rendered scene, two of detection
  EXPECT_EQ(count_elements(doc.child("html"), "svg"), static_cast<int>(plots));
  EXPECT_EQ(count_elements(doc.child("html"), "img"), static_cast<int>(pictures));
}

// --- headless Chromium --------------------------------------------------

std::optional<fs::path> on_path(const std::string& program) {
  const char* path = std::getenv("PATH");
  if (!path) return std::nullopt;
  std::stringstream ss(path);
  std::string d;
  while (std::getline(ss, d, ':'))
    if (!d.empty() && ::access((fs::path(d) / program).c_str(), X_OK) == 0) return fs::path(d) / program;
  return std::nullopt;
}

// Runs `argv` with stdout and stderr into files; returns the exit status.
int run_program(const std::vector<std::string>& argv, const fs::path& out, const fs::path& err) {
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, STDIN_FILENO, "/dev/null", O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&fa, STDOUT_FILENO, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&fa, STDERR_FILENO, err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  std::vector<std::string> copy = argv;
  std::vector<char*> args;
  for (std::string& a : copy) args.push_back(a.data());
  args.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawn(&pid, copy[0].c_str(), &fa, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  if (rc != 0) return -1;
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

// False when Chromium is not installed (nothing checked).
bool CheckLoadsInHeadlessChromiumWithEveryImageAndPlot() {
  const std::optional<fs::path> chromium = on_path("chromium");
  if (!chromium) return false;
  const fs::path work = dir_->path() / "chromium";
  fs::create_directories(work);
  const std::string url = "file://" + fs::absolute(out_ / "report.html").string();
  const std::vector<std::string> common{chromium->string(), "--headless=new", "--disable-gpu", "--no-sandbox",
                                        "--enable-logging=stderr", "--v=0",
                                        "--user-data-dir=" + (work / "profile").string()};
  std::vector<std::string> dump = common;
  dump.push_back("--dump-dom");
  dump.push_back(url);
  EXPECT_EQ(run_program(dump, work / "dom.html", work / "dom.log"), 0) << test::read_text(work / "dom.log");
  std::vector<std::string> shot = common;
  shot.push_back("--screenshot=" + (work / "report.png").string());
  shot.push_back("--window-size=1280,2000");
  shot.push_back(url);
  EXPECT_EQ(run_program(shot, work / "shot.out", work / "shot.log"), 0) << test::read_text(work / "shot.log");
  // No console message of the page (it has no script: any is an error).
  for (const fs::path& log : {work / "dom.log", work / "shot.log"}) {
    const std::string text = test::read_text(log);
    EXPECT_EQ(text.find("CONSOLE"), std::string::npos) << text;
    EXPECT_EQ(text.find("Not allowed to load local resource"), std::string::npos) << text;
  }
  // The DOM as the browser built it: every picture's data and every plot's drawing.
  const std::string dom = test::read_text(work / "dom.html");
  // (Scanned by hand: std::regex recurses once per character of a long match.)
  int imgs = 0;
  const std::string img_tag = "<img src=\"data:image/";
  for (std::size_t p = dom.find(img_tag); p != std::string::npos; p = dom.find(img_tag, p + 1)) {
    const std::size_t data = dom.find(";base64,", p);
    const std::size_t end = dom.find('"', p + img_tag.size());
    if (data == std::string::npos || end == std::string::npos || data > end) {
      ADD_FAILURE() << "an <img> without base64 data";
      break;
    }
    const std::string mime = dom.substr(p + img_tag.size(), data - p - img_tag.size());
    EXPECT_TRUE(mime == "png" || mime == "jpeg") << mime;
    const std::string payload = dom.substr(data + 8, end - data - 8);
    EXPECT_GT(payload.size(), 100u) << "an empty picture";
    EXPECT_EQ(payload.find_first_not_of("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/="),
              std::string::npos);
    ++imgs;
  }
  std::size_t pictures = 0, plots = 0;
  for (const Json& s : json_["sweeps"]) {
    pictures += s["pictures"].size();
    plots += s["plots"].size();
  }
  EXPECT_EQ(imgs, static_cast<int>(pictures));
  int svgs = 0;
  for (std::size_t p = dom.find("<svg"); p != std::string::npos; p = dom.find("<svg", p + 1)) {
    const std::size_t end = dom.find("</svg>", p);
    if (end == std::string::npos) {
      ADD_FAILURE() << "an unclosed <svg>";
      break;
    }
    const std::string body = dom.substr(p, end - p);
    EXPECT_NE(body.find("gnuplot_plot_1"), std::string::npos) << "a plot without a series";
    EXPECT_NE(body.find("<path"), std::string::npos) << "a plot without lines";
    ++svgs;
  }
  EXPECT_EQ(svgs, static_cast<int>(plots));
  const std::string png = test::read_text(work / "report.png");
  EXPECT_GT(png.size(), 10000u);
  EXPECT_EQ(png.substr(0, 8), std::string("\x89PNG\r\n\x1a\n", 8));
  return true;
}

TEST(QuickReport, FiguresMatchDirectMeasurementsAndThePageLoads) {
  dir_ = std::make_unique<test::ScratchDir>("report_quick");
  out_ = dir_->path() / "report";
  run_ = test::run_lfsim({"report", "--quick", "--only", "rendering", "detection", "stability", "-o", out_.string()},
                         dir_->path());
  ASSERT_EQ(run_.exit_code, 0) << run_.err;
  json_ = read_json_file(out_ / "report.json");
  {
    SCOPED_TRACE("the page and its sweeps");
    CheckPrintsThePageAndHoldsTheThreeSweepsAndTheMachine();
  }
  {
    SCOPED_TRACE("rendering against a direct render");
    CheckRenderingFigureMatchesADirectRender();
  }
  {
    SCOPED_TRACE("detection against a direct detection");
    CheckDetectionFigureMatchesADirectDetection();
  }
  {
    SCOPED_TRACE("stability against a direct detection");
    CheckStabilityFigureMatchesADirectDetection();
  }
  {
    SCOPED_TRACE("the page as XML");
    CheckPageParsesAndHoldsEveryPlotAndPicture();
  }
  bool browsed = false;
  {
    SCOPED_TRACE("headless Chromium");
    browsed = CheckLoadsInHeadlessChromiumWithEveryImageAndPlot();
  }
  const bool failed = ::testing::Test::HasFailure();
  dir_.reset();  // kept for inspection when a check failed
  if (!browsed && !failed)
    GTEST_SKIP() << "chromium not on PATH (Debian: apt-get install chromium; scripts/install-deps.sh): the "
                    "figures were checked, the page was not opened in a browser";
}

}  // namespace
}  // namespace lfsim::report
