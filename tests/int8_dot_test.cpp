// The integer dot products of the fixed-point projection: every kernel gives the exact integer
// sums of a plain 64-bit loop (so predictions do not depend on the CPU), over rows of any width
// and stride, with entries and pixels at their extremes (|q| ≤ kMaxEntry, the kernels' contract);
// wide entries through their two bytes.
#include "../src/skill/int8_dot.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <random>
#include <string>
#include <utility>
#include <vector>

using namespace eigenskill::detail;

namespace {
void check_random() {
  std::mt19937 rng(1);
  for (int trial = 0; trial < 200; ++trial) {
    const int rows = 1 + static_cast<int>(rng() % 40), row_bytes = 1 + static_cast<int>(rng() % 400);
    const int stride = row_bytes + static_cast<int>(rng() % 20), cols = 1 + static_cast<int>(rng() % 40);
    std::vector<std::uint8_t> img(static_cast<std::size_t>(stride) * rows);
    for (auto& v : img) v = static_cast<std::uint8_t>(rng());
    const std::size_t dim = static_cast<std::size_t>(rows) * row_bytes;
    std::vector<std::int8_t> q(static_cast<std::size_t>(cols) * dim);
    for (auto& v : q) v = static_cast<std::int8_t>(static_cast<int>(rng() % (2 * kMaxEntry + 1)) - kMaxEntry);
    std::vector<std::int64_t> want(static_cast<std::size_t>(cols), 0);  // independent truth, pattern order
    std::int64_t want_energy = 0;
    for (int y = 0; y < rows; ++y)
      for (int j = 0; j < row_bytes; ++j) {
        const std::int64_t u = img[static_cast<std::size_t>(y) * stride + j];
        want_energy += u * u;
        for (int c = 0; c < cols; ++c) want[static_cast<std::size_t>(c)] += u * q[c * dim + static_cast<std::size_t>(y) * row_bytes + j];
      }
    const ByteRegion r{img.data(), stride, rows, row_bytes};
    for (const DotKernels* k : cpu_dot_kernels()) {
      std::vector<std::int64_t> got(static_cast<std::size_t>(cols), 0);
      k->dot(r, q.data(), dim, cols, got.data(), nullptr);  // with and without the energy in the same pass
      ASSERT_EQ(got, want) << k->name << " trial " << trial;
      std::fill(got.begin(), got.end(), 0);
      std::int64_t energy = 0;
      k->dot(r, q.data(), dim, cols, got.data(), &energy);
      ASSERT_EQ(energy, want_energy) << k->name << " trial " << trial;
      ASSERT_EQ(got, want) << k->name << " trial " << trial;
    }
  }
}

void check_extremes(std::int8_t top) {
  // 255 × the largest entry over 196,608-byte rows (65,536 RGB pixels), many of them
  const int row_bytes = 196608, rows = 12;
  std::vector<std::uint8_t> img(static_cast<std::size_t>(row_bytes) * rows, 255);
  std::vector<std::int8_t> q(img.size(), top);
  const ByteRegion r{img.data(), row_bytes, rows, row_bytes};
  for (const DotKernels* k : cpu_dot_kernels()) {
    std::int64_t d = 0, energy = 0;
    k->dot(r, q.data(), img.size(), 1, &d, &energy);
    EXPECT_EQ(energy, std::int64_t{255} * 255 * row_bytes * rows) << k->name;
    EXPECT_EQ(d, std::int64_t{255} * top * row_bytes * rows) << k->name;
  }
}

// Narrow and odd widths at the extremes: a row's masked tail step puts all its bytes in the first
// lanes, so a drain counted in bytes let those lanes overflow (33 × 992 at 16-bit gave 29.9e9
// instead of 34.2e9, 3 × 1100 a negative sum, with entries of ±128). Several columns, so drains happen mid-region. The
// rows a byte apart (each its own masked tail) and back to back (the kernels read them as one).
void check_narrow_extremes(std::int8_t top, int row_bytes, int rows) {
  for (const int gap : {1, 0}) {
    const int stride = row_bytes + gap;
    std::vector<std::uint8_t> img(static_cast<std::size_t>(stride) * rows, 255);
    const std::size_t dim = static_cast<std::size_t>(row_bytes) * rows;
    std::vector<std::int8_t> q(3 * dim, top);
    const ByteRegion r{img.data(), stride, rows, row_bytes};
    const std::int64_t want = std::int64_t{255} * top * row_bytes * rows;
    for (const DotKernels* k : cpu_dot_kernels()) {
      std::int64_t d[3] = {0, 0, 0}, energy = 0;
      k->dot(r, q.data(), dim, 3, d, &energy);
      EXPECT_EQ(energy, std::int64_t{255} * 255 * row_bytes * rows) << k->name << " " << row_bytes << "×" << rows << " gap " << gap;
      for (const std::int64_t v : d) EXPECT_EQ(v, want) << k->name << " " << row_bytes << "×" << rows << " gap " << gap;
    }
  }
}
}  // namespace

TEST(IntegerDot, EveryKernelGivesTheExactSums) { check_random(); }
TEST(IntegerDot, ExtremeValuesDoNotOverflow) {
  check_extremes(kMaxEntry);
  check_extremes(-kMaxEntry);
}
TEST(IntegerDot, NarrowAndOddWidthsDoNotOverflow) {
  const std::pair<int, int> shapes[] = {{33, 992}, {150, 218}, {3, 1100}, {1, 32768}, {64, 512}, {65, 16131}, {1, 70000}, {3, 40000}};
  for (const auto& [w, h] : shapes) {
    check_narrow_extremes(kMaxEntry, w, h);
    check_narrow_extremes(-kMaxEntry, w, h);
  }
}

// A wide entry as two bytes: q = 128 h + l with both halves entries (|h|, |l| ≤ kMaxEntry) over
// the whole range, and the two byte columns' sums give Σ u·q exactly.
TEST(IntegerDot, WideEntriesSplitIntoTwoEntries) {
  for (int q = -kMaxWide; q <= kMaxWide; ++q) {
    std::int8_t h = 0, l = 0;
    split_wide(q, h, l);
    ASSERT_EQ(128 * h + l, q);
    ASSERT_LE(std::abs(h), kMaxEntry);
    ASSERT_LE(std::abs(l), kMaxEntry);
  }
  std::mt19937 rng(5);
  const int rows = 37, row_bytes = 301;
  const std::size_t dim = static_cast<std::size_t>(rows) * row_bytes;
  std::vector<std::uint8_t> img(dim);
  for (auto& v : img) v = static_cast<std::uint8_t>(rng());
  std::vector<std::int8_t> q(2 * dim);
  std::int64_t want = 0;
  for (std::size_t j = 0; j < dim; ++j) {
    const int v = j % 7 == 0 ? (j % 2 ? kMaxWide : -kMaxWide) : static_cast<int>(rng() % (2 * kMaxWide + 1)) - kMaxWide;
    split_wide(v, q[j], q[dim + j]);
    want += std::int64_t{img[j]} * v;
  }
  const ByteRegion r{img.data(), row_bytes, rows, row_bytes};
  for (const DotKernels* k : cpu_dot_kernels()) {
    std::int64_t d[2] = {0, 0};
    k->dot(r, q.data(), dim, 2, d, nullptr);
    EXPECT_EQ(128 * d[0] + d[1], want) << k->name;
  }
}

// The kernels above are those this CPU runs: the portable one always, last; the AVX2 one wherever
// the CPU has AVX2 (so the exactness tests cannot pass by leaving it out); the fastest first.
TEST(IntegerDot, EveryKernelThisCpuRunsIsTested) {
  const auto all = cpu_dot_kernels();
  ASSERT_FALSE(all.empty());
  EXPECT_STREQ(all.back()->name, "portable");
  EXPECT_EQ(&best_dot_kernels(), all.front());
#if defined(__x86_64__)
  const bool avx2 = std::any_of(all.begin(), all.end(), [](const DotKernels* k) { return std::string(k->name) == "avx2"; });
  EXPECT_EQ(avx2, __builtin_cpu_supports("avx2") != 0);
#endif
}
