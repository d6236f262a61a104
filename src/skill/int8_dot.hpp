// Internal: the integer dot products of the fixed-point projection — 8-bit pixels (unsigned)
// times 8-bit eigenvector entries (signed), summed exactly in integers, so every kernel (AVX-512
// VNNI, AVX2, portable) gives the same sums and the same predictions. A 16-bit column is two 8-bit
// ones (split16): Σ u·q = 256 Σ u·h + Σ u·l, so one kind of pass serves both precisions.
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

// 16-bit entries: |q| ≤ kMax16, so that both halves of the split are signed bytes.
inline constexpr int kMax16 = 32639;
// q = 256 h + l with h, l in [−128, 127] (h = ⌊(q + 128) / 256⌋), for |q| ≤ kMax16.
inline void split16(int q, std::int8_t& h, std::int8_t& l) {
  const int hi = (q + 128) >> 8;  // arithmetic shift: the floor
  h = static_cast<std::int8_t>(hi);
  l = static_cast<std::int8_t>(q - 256 * hi);
}

// dots[c] += Σ_j q[c · col_stride + j] · u_j over the region's bytes u in row order, for c < cols,
// and Σ u² to *energy where it is given (in the same pass over the bytes).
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
