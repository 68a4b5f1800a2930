// Reading the text files of foreign captures (COLMAP's cameras.txt,
// images.txt, points3D.txt; HCI's parameters.cfg): lines, fields and numbers
// with the file and line in every error. Numbers go through std::from_chars,
// which does not depend on the locale.
#pragma once

#include <charconv>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <string_view>
#include <system_error>
#include <vector>

#include "lfsim/core/error.h"
#include "lfsim/core/limits.h"

namespace lfsim::lightfield::detail {

struct TextLine {
  int number = 0;    // 1-based
  std::string text;  // without the line end (LF or CRLF) and surrounding blanks
};

inline std::string trim(std::string_view s) {
  const auto first = s.find_first_not_of(" \t\r\n\f\v");
  if (first == std::string_view::npos) return {};
  const auto last = s.find_last_not_of(" \t\r\n\f\v");
  return std::string(s.substr(first, last - first + 1));
}

// Every line of a text file (blank ones included, so that line numbers and
// COLMAP's possibly empty 2-D points lines survive).
inline std::vector<TextLine> read_lines(const std::filesystem::path& file) {
  // A regular file within the text limit (core/limits.h), never a device.
  std::istringstream in(read_input_file(file, "text file"));
  std::vector<TextLine> out;
  int n = 0;
  for (std::string line; std::getline(in, line);) out.push_back({++n, trim(line)});
  if (in.bad()) throw InputError(file.string() + ": read error");
  return out;
}

inline std::vector<std::string> split_fields(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string w; in >> w;) out.push_back(w);
  return out;
}

// A finite number; InputError at `where` naming `what` otherwise.
inline double parse_number(const std::string& token, const SourceLocation& where, const std::string& what) {
  std::string_view s = token;
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  double v = 0;
  const auto res = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || res.ec != std::errc() || res.ptr != s.data() + s.size())
    throw InputError(where, what + ": '" + token + "' is not a number");
  if (!std::isfinite(v)) throw InputError(where, what + ": '" + token + "' is not a finite number");
  return v;
}

// A whole number (no fraction, no exponent) that fits in a long long.
inline long long parse_integer(const std::string& token, const SourceLocation& where, const std::string& what) {
  std::string_view s = token;
  if (!s.empty() && s.front() == '+') s.remove_prefix(1);
  long long v = 0;
  const auto res = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || res.ec != std::errc() || res.ptr != s.data() + s.size())
    throw InputError(where, what + ": '" + token + "' is not a whole number");
  return v;
}

}  // namespace lfsim::lightfield::detail
