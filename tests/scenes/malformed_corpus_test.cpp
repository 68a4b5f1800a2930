// Every file in tests/data/malformed/ must fail to load with an InputError at
// the line its first-line comment states:
//   <!-- expect-line: N [; expect-file: parts/x.xml] [; expect-message: text] ; why -->
// expect-file names the file the error is in when it is not the file itself
// (errors inside included files); expect-message is a substring of the message.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <regex>

#include "lfsim/scenes/loader.h"
#include "malformed_corpus.h"
#include "scene_test_util.h"

namespace lfsim::scenes {
namespace {

namespace fs = std::filesystem;

const fs::path kCorpus = fs::path(LFSIM_TEST_DATA) / "malformed";

using testing_corpus::Expectation;
using testing_corpus::read_expectation;

std::vector<std::string> corpus_files() { return testing_corpus::xml_files(kCorpus); }

TEST(MalformedCorpus, HasAtLeastTwentyFilesEachWithAnExpectation) {
  const std::vector<std::string> names = corpus_files();
  EXPECT_GE(names.size(), 20u);
  for (const std::string& name : names) {
    Expectation e;
    EXPECT_TRUE(read_expectation(kCorpus / name, &e))
        << name << ": first line must be <!-- expect-line: N ; ... -->";
  }
}

class MalformedFile : public ::testing::TestWithParam<std::string> {};

TEST_P(MalformedFile, FailsAtTheStatedLine) {
  const fs::path path = kCorpus / GetParam();
  Expectation expect;
  ASSERT_TRUE(read_expectation(path, &expect)) << path;
  const InputError e = testing::expect_input_error([&] { load_scene_file(path); });
  const std::string what = e.what();
  const std::string where_prefix =
      (kCorpus / expect.file).lexically_normal().string() + ":" + std::to_string(expect.line) + ":";
  EXPECT_EQ(what.rfind(where_prefix, 0), 0u)
      << "expected the message to start with " << where_prefix << "\n  got: " << what;
  EXPECT_EQ(e.where().line, expect.line) << what;
  EXPECT_GT(e.where().column, 0) << what;
  EXPECT_NE(what.find(expect.message), std::string::npos)
      << "expected the message to contain: " << expect.message << "\n  got: " << what;
}

std::string test_name(const ::testing::TestParamInfo<std::string>& info) {
  std::string name = fs::path(info.param).stem().string();
  std::replace_if(name.begin(), name.end(), [](char c) { return !std::isalnum(c); }, '_');
  return name;
}

INSTANTIATE_TEST_SUITE_P(Corpus, MalformedFile, ::testing::ValuesIn(corpus_files()), test_name);

}  // namespace
}  // namespace lfsim::scenes
