// The README opens with the two commands that set everything up, in a fenced
// shell block (so that Markdown shows them as two commands, not one run-on
// paragraph); .ci/run runs the second one. Read as a user would copy them.
#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace {

namespace fs = std::filesystem;

const fs::path kRoot = fs::path(LFSIM_TEST_DATA).parent_path().parent_path();

std::vector<std::string> lines_of(const fs::path& file) {
  std::ifstream in(file);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

// The command of a line: up to the first blank ("./scripts/run-tests.sh   # ...").
std::string command_of(const std::string& line) { return line.substr(0, line.find(' ')); }

TEST(ReadmeCommands, FileStartsWithAFencedShellBlockOfTheTwoCommands) {
  const std::vector<std::string> lines = lines_of(kRoot / "README.md");
  ASSERT_GE(lines.size(), 4u);
  EXPECT_EQ(lines[0], "```sh");
  EXPECT_EQ(command_of(lines[1]), "./scripts/run-demo.sh");
  EXPECT_EQ(command_of(lines[2]), "./scripts/run-tests.sh");
  EXPECT_EQ(lines[3], "```");
  for (const std::string& line : {lines[1], lines[2]}) {
    const fs::path script = kRoot / command_of(line);
    std::error_code ec;
    EXPECT_TRUE(fs::is_regular_file(script, ec)) << script;
    EXPECT_NE(fs::status(script, ec).permissions() & fs::perms::owner_exec, fs::perms::none) << script;
  }
  // CI runs the README's test command.
  const std::vector<std::string> ci = lines_of(kRoot / ".ci" / "run");
  EXPECT_NE(std::find(ci.begin(), ci.end(), command_of(lines[2])), ci.end());
}

}  // namespace
