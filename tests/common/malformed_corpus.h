// The malformed-scene corpora (tests/data/malformed*/): each file's first
// line states where loading must fail:
//   <!-- expect-line: N [; expect-file: parts/x.xml] [; expect-message: text] ; why -->
// Shared by the loader tests (tests/scenes) and the command-line tests (tests/render).
#pragma once

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <optional>
#include <regex>
#include <string>
#include <vector>

namespace lfsim::testing_corpus {

namespace fs = std::filesystem;

// The .xml files of a corpus folder, sorted.
inline std::vector<std::string> xml_files(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& entry : fs::directory_iterator(dir))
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
inline bool read_expectation(const fs::path& path, Expectation* out) {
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

}  // namespace lfsim::testing_corpus
