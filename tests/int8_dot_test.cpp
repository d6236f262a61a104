// The integer dot products of the fixed-point projection: every kernel gives the exact integer
// sums of a plain 64-bit loop (so predictions do not depend on the CPU), over rows of any width
// and stride, with 8- and 16-bit entries at their extremes.
#include "../src/skill/int8_dot.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <utility>
#include <vector>

using namespace eigenskill::detail;

namespace {
template <typename Q>
void check_random(int max_q) {
  std::mt19937 rng(1);
  for (int trial = 0; trial < 200; ++trial) {
    const int rows = 1 + static_cast<int>(rng() % 40), row_bytes = 1 + static_cast<int>(rng() % 400);
    const int stride = row_bytes + static_cast<int>(rng() % 20), cols = 1 + static_cast<int>(rng() % 23);
    std::vector<std::uint8_t> img(static_cast<std::size_t>(stride) * rows);
    for (auto& v : img) v = static_cast<std::uint8_t>(rng());
    const std::size_t dim = static_cast<std::size_t>(rows) * row_bytes;
    std::vector<Q> q(static_cast<std::size_t>(cols) * dim);
    for (auto& v : q) v = static_cast<Q>(static_cast<int>(rng() % (2 * max_q + 1)) - max_q);
    std::vector<std::int64_t> want(static_cast<std::size_t>(cols), 0);  // independent truth, pattern order
    std::int64_t want_energy = 0;
    for (int y = 0; y < rows; ++y)
      for (int j = 0; j < row_bytes; ++j) {
        const std::int64_t u = img[static_cast<std::size_t>(y) * stride + j];
        want_energy += u * u;
        for (int c = 0; c < cols; ++c) want[static_cast<std::size_t>(c)] += u * q[c * dim + static_cast<std::size_t>(y) * row_bytes + j];
      }
    const ByteRegion r{img.data(), stride, rows, row_bytes};
    for (const DotKernels* k : {&portable_dot_kernels(), &best_dot_kernels()}) {
      std::vector<std::int64_t> got(static_cast<std::size_t>(cols), 0);
      if constexpr (sizeof(Q) == 1) {
        k->dot8(r, q.data(), dim, cols, got.data());
      } else {  // with and without the energy in the same pass
        k->dot16(r, q.data(), dim, cols, got.data(), nullptr);
        ASSERT_EQ(got, want) << k->name << " trial " << trial;
        std::fill(got.begin(), got.end(), 0);
        std::int64_t energy = 0;
        k->dot16(r, q.data(), dim, cols, got.data(), &energy);
        ASSERT_EQ(energy, want_energy) << k->name << " trial " << trial;
      }
      ASSERT_EQ(got, want) << k->name << " trial " << trial;
    }
  }
}

template <typename Q>
void check_extremes(Q top) {
  // 255 × the largest entry over 196,608-byte rows (65,536 RGB pixels), many of them
  const int row_bytes = 196608, rows = 12;
  std::vector<std::uint8_t> img(static_cast<std::size_t>(row_bytes) * rows, 255);
  std::vector<Q> q(img.size(), top);
  const ByteRegion r{img.data(), row_bytes, rows, row_bytes};
  for (const DotKernels* k : {&portable_dot_kernels(), &best_dot_kernels()}) {
    std::int64_t d = 0, energy = 0;
    if constexpr (sizeof(Q) == 1) {
      k->dot8(r, q.data(), img.size(), 1, &d);
    } else {
      k->dot16(r, q.data(), img.size(), 1, &d, &energy);
      EXPECT_EQ(energy, std::int64_t{255} * 255 * row_bytes * rows) << k->name;
    }
    EXPECT_EQ(d, std::int64_t{255} * top * row_bytes * rows) << k->name;
  }
}

// Narrow and odd widths at the extremes: a row's masked tail step puts all its bytes in the first
// lanes, so a drain counted in bytes let those lanes overflow (33 × 992 at 16-bit gave 29.9e9
// instead of 34.2e9, 3 × 1100 a negative sum). Several columns, so drains happen mid-region.
template <typename Q>
void check_narrow_extremes(Q top, int row_bytes, int rows) {
  std::vector<std::uint8_t> img(static_cast<std::size_t>(row_bytes) * rows, 255);
  const std::size_t dim = img.size();
  std::vector<Q> q(3 * dim, top);
  const ByteRegion r{img.data(), row_bytes, rows, row_bytes};
  const std::int64_t want = std::int64_t{255} * top * row_bytes * rows;
  for (const DotKernels* k : {&portable_dot_kernels(), &best_dot_kernels()}) {
    std::int64_t d[3] = {0, 0, 0}, energy = 0;
    if constexpr (sizeof(Q) == 1) {
      k->dot8(r, q.data(), dim, 3, d);
    } else {
      k->dot16(r, q.data(), dim, 3, d, &energy);
      EXPECT_EQ(energy, std::int64_t{255} * 255 * row_bytes * rows) << k->name << " " << row_bytes << "×" << rows;
    }
    for (const std::int64_t v : d) EXPECT_EQ(v, want) << k->name << " " << row_bytes << "×" << rows;
  }
}
}  // namespace

TEST(IntegerDot, EveryKernelGivesTheExactSums8) { check_random<std::int8_t>(127); }
TEST(IntegerDot, EveryKernelGivesTheExactSums16) { check_random<std::int16_t>(kMax16); }
TEST(IntegerDot, ExtremeValuesDoNotOverflow8) { check_extremes<std::int8_t>(127); }
TEST(IntegerDot, ExtremeValuesDoNotOverflow16) { check_extremes<std::int16_t>(static_cast<std::int16_t>(kMax16)); }
TEST(IntegerDot, NarrowAndOddWidthsDoNotOverflow) {
  const std::pair<int, int> wide[] = {{33, 992}, {150, 218}, {3, 1100}, {1, 32768}, {64, 512}};
  for (const auto& [w, h] : wide) check_narrow_extremes<std::int16_t>(static_cast<std::int16_t>(kMax16), w, h);
  const std::pair<int, int> narrow[] = {{65, 16131}, {1, 70000}, {3, 40000}};
  for (const auto& [w, h] : narrow) check_narrow_extremes<std::int8_t>(127, w, h);
}
