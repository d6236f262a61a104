// Internal: one table per enum gives both directions of its text form, so to_string and parsing
// cannot drift apart. A table lists the canonical name of every value first; later rows are aliases.
#pragma once

#include <string>
#include <string_view>
#include <utility>

#include "eigenskill/error.hpp"

namespace eigenskill::util {

template <typename E, std::size_t N>
using NameTable = std::pair<E, std::string_view>[N];

template <typename E, std::size_t N>
std::string name_of(const NameTable<E, N>& table, E value) {
  for (const auto& [v, name] : table)
    if (v == value) return std::string(name);
  return "?";
}

// The value named `text`; throws OptionError(field) listing the canonical names.
template <typename E, std::size_t N>
E parse_name(const NameTable<E, N>& table, std::string_view text, const std::string& field) {
  for (const auto& [v, name] : table)
    if (name == text) return v;
  std::string names;
  for (std::size_t i = 0; i < N; ++i) {
    bool canonical = true;
    for (std::size_t j = 0; j < i; ++j) canonical &= table[j].first != table[i].first;
    if (canonical) names += (names.empty() ? "" : ", ") + std::string(table[i].second);
  }
  throw OptionError(field, "'" + std::string(text) + "' is not one of " + names);
}

}  // namespace eigenskill::util
