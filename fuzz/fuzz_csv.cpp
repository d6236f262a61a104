// libFuzzer target: the labels.csv / numeric CSV parser.
#include <cstdint>
#include <string_view>

#include "eigenskill/dataset.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const eigenskill::Dataset d =
        eigenskill::Dataset::parse_csv(std::string_view(reinterpret_cast<const char*>(data), size), "fuzz.csv", "/nonexistent");
    if (!d.numeric(d.numeric_columns()).allFinite()) __builtin_trap();  // labels are finite or refused
  } catch (const eigenskill::DatasetError&) {
  }
  return 0;
}
