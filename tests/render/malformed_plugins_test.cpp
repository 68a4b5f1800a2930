// Scenes that are well-formed XML but wrong at plugin level, run through the
// lfsim command line (`lfsim render FILE -o OUT`): each must exit with code 2
// (bad input, docs/design.md "Command line"), name the file and line of the
// mistake as "file:line:" on stderr, and write no output.
//
// Corpus: tests/data/malformed_plugins/*.xml (see tests/data/README.md). The
// first line of each file states the expectation:
//   <!-- expect-line: N [; expect-file: other.obj] ; what is wrong -->
// expect-file names the file the error is in when it is not the scene itself
// (a broken OBJ the scene loads). The XML-level corpus tests/data/malformed/
// (loader errors, tested in-process by tests/scenes) must fail the same way
// through the command line.
#include <gtest/gtest.h>

#include "scratch_dir.h"
#include "malformed_corpus.h"
#include "run_lfsim.h"


#include <algorithm>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <optional>
#include <regex>
#include <sstream>
#include <string>
#include <vector>


namespace lfsim {
namespace {

namespace fs = std::filesystem;

const fs::path kPluginCorpus = fs::path(LFSIM_TEST_DATA) / "malformed_plugins";
const fs::path kXmlCorpus = fs::path(LFSIM_TEST_DATA) / "malformed";

using testing_corpus::xml_files;

std::optional<testing_corpus::Expectation> read_expectation(const fs::path& path) {
  testing_corpus::Expectation e;
  if (!testing_corpus::read_expectation(path, &e)) return std::nullopt;
  return e;
}

// A fresh folder under GoogleTest's temp dir, removed at the end.
using test::ScratchDir;


using RunResult = test::LfsimRun;
using test::run_lfsim;

// Renders `scene` to dir/x.exr and checks the failure contract.
void expect_rejected(const fs::path& corpus, const std::string& name) {
  const fs::path scene = corpus / name;
  const auto expect = read_expectation(scene);
  ASSERT_TRUE(expect) << scene << ": first line must be <!-- expect-line: N ; ... -->";
  ScratchDir dir(fs::path(name).stem().string());
  const fs::path output = dir.path() / "x.exr";
  const RunResult r = run_lfsim({"render", scene.string(), "-o", output.string(), "-t", "1"}, dir.path());
  const std::string where = (corpus / expect->file).lexically_normal().string() + ":" +
                            std::to_string(expect->line) + ":";
  std::printf("[%s] exit %d: %s", name.c_str(), r.exit_code, r.err.c_str());
  EXPECT_EQ(r.exit_code, 2) << "stderr: " << r.err;
  EXPECT_NE(r.err.find(where), std::string::npos) << "expected stderr to name " << where << "\n  got: " << r.err;
  EXPECT_FALSE(fs::exists(output)) << "an output file was written for a rejected scene";
}

std::string test_name(const ::testing::TestParamInfo<std::string>& info) {
  std::string name = fs::path(info.param).stem().string();
  std::replace_if(name.begin(), name.end(), [](char c) { return !std::isalnum(static_cast<unsigned char>(c)); }, '_');
  return name;
}

// ---------------------------------------------------------------------------

TEST(MalformedPluginsCorpus, HasAtLeastFifteenFilesEachWithAnExpectation) {
  const auto names = xml_files(kPluginCorpus);
  std::printf("[MalformedPlugins] %zu files in %s\n", names.size(), kPluginCorpus.c_str());
  EXPECT_GE(names.size(), 15u);
  for (const std::string& n : names) EXPECT_TRUE(read_expectation(kPluginCorpus / n)) << n;
}

// The harness itself: a correct scene in the same form exits 0 and writes
// its output, so the "no output" and exit-code checks below can fail.
TEST(MalformedPluginsHarness, ValidSceneRendersAndWritesItsOutput) {
  ScratchDir dir("valid");
  const fs::path scene = dir.path() / "valid.xml";
  std::ofstream(scene) << R"(<scene version="3.0.0">
  <sensor type="perspective">
    <film type="hdrfilm"><integer name="width" value="16"/><integer name="height" value="12"/></film>
    <sampler type="independent"><integer name="sample_count" value="1"/></sampler>
  </sensor>
  <shape type="rectangle">
    <transform name="to_world"><translate z="3"/></transform>
    <emitter type="area"><rgb name="radiance" value="1"/></emitter>
  </shape>
</scene>
)";
  const fs::path output = dir.path() / "x.exr";
  const RunResult r = run_lfsim({"render", scene.string(), "-o", output.string(), "-t", "1", "-q"}, dir.path());
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(fs::exists(output));
}

class MalformedPluginFile : public ::testing::TestWithParam<std::string> {};
TEST_P(MalformedPluginFile, ExitsTwoNamingFileAndLineWithoutOutput) { expect_rejected(kPluginCorpus, GetParam()); }
INSTANTIATE_TEST_SUITE_P(MalformedPlugins, MalformedPluginFile, ::testing::ValuesIn(xml_files(kPluginCorpus)), test_name);

// The XML-level corpus through the command line: exit 2, file and line named.
class MalformedXmlFileCli : public ::testing::TestWithParam<std::string> {};
TEST_P(MalformedXmlFileCli, ExitsTwoNamingFileAndLineWithoutOutput) { expect_rejected(kXmlCorpus, GetParam()); }
INSTANTIATE_TEST_SUITE_P(MalformedXml, MalformedXmlFileCli, ::testing::ValuesIn(xml_files(kXmlCorpus)), test_name);

}  // namespace
}  // namespace lfsim

