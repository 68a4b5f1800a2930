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
#include "scene_test_util.h"

namespace lfsim::scenes {
namespace {

namespace fs = std::filesystem;

const fs::path kCorpus = fs::path(LFSIM_TEST_DATA) / "malformed";

std::vector<std::string> corpus_files() {
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(kCorpus))
    if (entry.is_regular_file() && entry.path().extension() == ".xml")
      names.push_back(entry.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

struct Expectation {
  int line = 0;
  std::string file;     // relative to the corpus folder
  std::string message;  // substring; may be empty
};

// Parses the first-line comment; false when it is missing or malformed.
bool read_expectation(const fs::path& path, Expectation* out) {
  std::ifstream in(path);
  std::string first;
  std::getline(in, first);
  static const std::regex comment(R"(^<!--(.*)-->\s*$)");
  std::smatch m;
  if (!std::regex_match(first, m, comment)) return false;
  const std::string body = m[1];
  out->file = path.filename().string();
  bool have_line = false;
  // Fields are separated by " ; "; the free-text reason has no "key:" prefix.
  size_t start = 0;
  while (start <= body.size()) {
    size_t end = body.find(" ; ", start);
    if (end == std::string::npos) end = body.size();
    std::string field = body.substr(start, end - start);
    field.erase(0, field.find_first_not_of(' '));
    field.erase(field.find_last_not_of(' ') + 1);
    const auto value_of = [&](const std::string& key) -> std::optional<std::string> {
      if (field.rfind(key + ":", 0) != 0) return std::nullopt;
      std::string v = field.substr(key.size() + 1);
      v.erase(0, v.find_first_not_of(' '));
      return v;
    };
    if (auto v = value_of("expect-line")) {
      out->line = std::stoi(*v);
      have_line = true;
    } else if (auto f = value_of("expect-file")) {
      out->file = *f;
    } else if (auto msg = value_of("expect-message")) {
      out->message = *msg;
    }
    start = end + 3;
  }
  return have_line && out->line > 0;
}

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
