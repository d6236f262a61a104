// Internal: the integer dot products of the fixed-point projection — 8-bit pixels (unsigned)
// times byte eigenvector entries (signed, |q| ≤ kMaxEntry), summed exactly in integers, so every
// kernel (AVX-512 VNNI, AVX2, portable) gives the same sums and the same predictions. A wide column
// is two byte ones (split_wide): Σ u·q = 128 Σ u·h + Σ u·l, so one kind of pass serves both
// precisions.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

namespace eigenskill::detail {

// A region of an 8-bit image: `rows` rows of `row_bytes` bytes, `row_stride` bytes apart.
struct ByteRegion {
  const std::uint8_t* data = nullptr;
  std::ptrdiff_t row_stride = 0;
  int rows = 0, row_bytes = 0;
};

// A byte entry's bound: 7 bits and sign, so that AVX2's VPMADDUBSW (pairs of u·q summed in 16 bits,
// saturating) stays exact: 2 · 255 · 64 = 32,640 < 2¹⁵. With full bytes it needed both sides
// widened to 16 bits first, 1.3–1.4× the time per frame (BM_ProjectFixedPoint; the AVX2 kernel is
// then bound by reading the tables from L2).
inline constexpr int kMaxEntry = 64;
// Wide entries: |q| ≤ kMaxWide (14 bits and sign), so that both halves of the split are entries.
inline constexpr int kMaxWide = 128 * kMaxEntry + kMaxEntry - 1;
// q = 128 h + l with h in [−64, 64], l in [−64, 63] (h = ⌊(q + 64) / 128⌋), for |q| ≤ kMaxWide.
inline void split_wide(int q, std::int8_t& h, std::int8_t& l) {
  const int hi = (q + 64) >> 7;  // arithmetic shift: the floor
  h = static_cast<std::int8_t>(hi);
  l = static_cast<std::int8_t>(q - 128 * hi);
}

// dots[c] += Σ_j q[c · col_stride + j] · u_j over the region's bytes u in row order, for c < cols,
// and Σ u² to *energy where it is given (in the same pass over the bytes). Every entry
// |q| ≤ kMaxEntry (the AVX2 kernel's sums are wrong beyond).
using DotKernel = void (*)(const ByteRegion& r, const std::int8_t* q, std::size_t col_stride, int cols, std::int64_t* dots,
                           std::int64_t* energy);
void dot_portable(const ByteRegion& r, const std::int8_t* q, std::size_t col_stride, int cols, std::int64_t* dots,
                  std::int64_t* energy);

struct DotKernels {
  DotKernel dot;
  const char* name;  // "avx512-vnni", "avx2" or "portable"
};
const DotKernels& best_dot_kernels();  // the first of cpu_dot_kernels()
const DotKernels& portable_dot_kernels();
std::vector<const DotKernels*> cpu_dot_kernels();  // those this CPU runs, fastest first, portable last

}  // namespace eigenskill::detail
