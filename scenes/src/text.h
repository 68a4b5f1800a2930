// Text helpers shared by the loader (loader.cpp) and the upgrade of older
// scene versions (legacy.cpp): the object categories and locale-independent
// number parsing.
#pragma once

#include <array>
#include <charconv>
#include <cmath>
#include <string_view>
#include <system_error>

namespace lfsim::scenes::text {

inline constexpr std::array<std::string_view, 9> kCategories = {
    "shape", "bsdf", "texture", "emitter", "sensor", "film", "rfilter", "sampler", "integrator"};

inline bool is_category(std::string_view tag) {
  for (std::string_view c : kCategories)
    if (c == tag) return true;
  return false;
}

inline std::string_view trim(std::string_view s) {
  const auto ws = [](char c) { return c == ' ' || c == '\t' || c == '\n' || c == '\r'; };
  while (!s.empty() && ws(s.front())) s.remove_prefix(1);
  while (!s.empty() && ws(s.back())) s.remove_suffix(1);
  return s;
}

// Locale-independent and complete: the whole (trimmed) text must be one number.
enum class NumberStatus { Ok, NotANumber, NotFinite };

inline NumberStatus parse_double(std::string_view text, double* out) {
  std::string_view s = trim(text);
  if (!s.empty() && s[0] == '+') s.remove_prefix(1);
  if (s.empty()) return NumberStatus::NotANumber;
  const auto [end, ec] = std::from_chars(s.data(), s.data() + s.size(), *out);
  if (end != s.data() + s.size()) return NumberStatus::NotANumber;
  if (ec == std::errc::result_out_of_range) return NumberStatus::NotFinite;
  if (ec != std::errc()) return NumberStatus::NotANumber;
  if (!std::isfinite(*out)) return NumberStatus::NotFinite;
  return NumberStatus::Ok;
}

}  // namespace lfsim::scenes::text
