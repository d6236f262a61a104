// Internal: the small text conventions shared by the dataset, the model file and the front ends —
// comma-separated lists and numbers that must be read whole (no trailing junk, no silent wrap).
#pragma once

#include <charconv>
#include <cstdint>
#include <cstdio>
#include <string>
#include <string_view>
#include <vector>

namespace eigenskill::util {

// Splits at commas; cells are trimmed of blanks and '\r'. Empty cells are kept.
inline std::vector<std::string> split(std::string_view s, char sep = ',') {
  std::vector<std::string> out;
  std::size_t start = 0;
  for (;;) {
    const std::size_t end = s.find(sep, start);
    std::string_view cell = s.substr(start, end == std::string_view::npos ? std::string_view::npos : end - start);
    const auto b = cell.find_first_not_of(" \t\r"), e = cell.find_last_not_of(" \t\r");
    out.emplace_back(b == std::string_view::npos ? std::string_view() : cell.substr(b, e - b + 1));
    if (end == std::string_view::npos) break;
    start = end + 1;
  }
  return out;
}

inline std::string join(const std::vector<std::string>& items, std::string_view sep = ",") {
  std::string s;
  for (const auto& x : items) {
    if (!s.empty()) s += sep;
    s += x;
  }
  return s;
}

// A number in 6 significant digits, for messages.
inline std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.6g", v);
  return b;
}

// The whole of s as a number (from_chars: no locale, no leading '+', no trailing characters).
inline bool parse_double(std::string_view s, double& v) {
  if (s.empty()) return false;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ec == std::errc() && p == s.data() + s.size();
}

template <typename Int>
bool parse_int(std::string_view s, Int& v) {
  if (s.empty()) return false;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ec == std::errc() && p == s.data() + s.size();
}

}  // namespace eigenskill::util
