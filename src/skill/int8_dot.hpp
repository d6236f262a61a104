// Internal: the integer dot products of the fixed-point projection — 8-bit pixels (unsigned)
// times 8- or 16-bit eigenvector entries (signed), summed exactly in integers, so every kernel
// (AVX-512 VNNI, portable) gives the same sums and the same predictions.
#pragma once

#include <cstddef>
#include <cstdint>

namespace eigenskill::detail {

// A region of an 8-bit image: `rows` rows of `row_bytes` bytes, `row_stride` bytes apart.
struct ByteRegion {
  const std::uint8_t* data = nullptr;
  std::ptrdiff_t row_stride = 0;
  int rows = 0, row_bytes = 0;
};

// 16-bit entries are limited to ±kMax16 so that the sums fit the kernels' 32-bit lanes.
inline constexpr int kMax16 = 4095;

// dots[c] += Σ_j q[c · col_stride + j] · u_j over the region's bytes u in row order, for c < cols;
// the 16-bit kernel also adds Σ u² to *energy where it is given (in the same pass over the bytes).
using DotKernel8 = void (*)(const ByteRegion& r, const std::int8_t* q, std::size_t col_stride, int cols, std::int64_t* dots);
using DotKernel16 = void (*)(const ByteRegion& r, const std::int16_t* q, std::size_t col_stride, int cols, std::int64_t* dots,
                             std::int64_t* energy);
void dot_portable(const ByteRegion& r, const std::int8_t* q, std::size_t col_stride, int cols, std::int64_t* dots);
void dot_portable(const ByteRegion& r, const std::int16_t* q, std::size_t col_stride, int cols, std::int64_t* dots,
                  std::int64_t* energy);

struct DotKernels {
  DotKernel8 dot8;
  DotKernel16 dot16;
  const char* name;  // "avx512-vnni" or "portable"
};
const DotKernels& best_dot_kernels();  // AVX-512 VNNI where the CPU has it, else the portable ones
const DotKernels& portable_dot_kernels();

}  // namespace eigenskill::detail
