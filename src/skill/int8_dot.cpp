// The integer dot products (int8_dot.hpp). The VNNI kernels are compiled for AVX-512 VNNI whatever
// the library's own flags and chosen at run time, so a library built for any CPU uses them where
// present. Exactness: every partial sum is drained from its 32-bit lane before it could overflow.
#include "int8_dot.hpp"

#include <algorithm>

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define EIGENSKILL_HAVE_VNNI_KERNEL 1
#endif

namespace eigenskill::detail {
namespace {
// Bytes a 32-bit sum may take before it is drained: n · 255 · |q|max < 2^31 for one sum; a VNNI
// lane holds 1/16 of the products, so it may take 16 times more.
template <typename Q>
constexpr int kSegment = std::is_same_v<Q, std::int8_t> ? 65536 : 2048;  // 255·127·65536, 255·4095·2048 < 2^31
template <typename Q>
constexpr int kLaneSegment = 16 * kSegment<Q>;

template <typename Q>
void dot_loop(const ByteRegion& r, const Q* q, std::size_t col_stride, int cols, std::int64_t* dots) {
  for (int y = 0; y < r.rows; ++y) {
    const std::uint8_t* u = r.data + y * r.row_stride;
    const std::size_t at = static_cast<std::size_t>(y) * static_cast<std::size_t>(r.row_bytes);
    for (int c = 0; c < cols; ++c) {
      const Q* qc = q + static_cast<std::size_t>(c) * col_stride + at;
      for (int j0 = 0; j0 < r.row_bytes; j0 += kSegment<Q>) {
        std::int32_t s = 0;
        for (int j = j0; j < std::min(r.row_bytes, j0 + kSegment<Q>); ++j) s += static_cast<std::int32_t>(u[j]) * qc[j];
        dots[c] += s;
      }
    }
  }
}
}  // namespace

void dot_portable(const ByteRegion& r, const std::int8_t* q, std::size_t s, int cols, std::int64_t* dots) {
  dot_loop(r, q, s, cols, dots);
}
void dot_portable(const ByteRegion& r, const std::int16_t* q, std::size_t s, int cols, std::int64_t* dots) {
  dot_loop(r, q, s, cols, dots);
}
std::int64_t energy_portable(const ByteRegion& r) {
  std::int64_t e = 0;
  for (int y = 0; y < r.rows; ++y) {
    const std::uint8_t* u = r.data + y * r.row_stride;
    for (int j = 0; j < r.row_bytes; ++j) e += u[j] * u[j];
  }
  return e;
}

#ifdef EIGENSKILL_HAVE_VNNI_KERNEL
namespace {
#define VNNI __attribute__((target("avx512f,avx512bw,avx512vl,avx512vnni")))

// (GCC 12's _mm512_reduce_add_epi32 warns falsely under a target attribute: sum a stored copy.)
VNNI inline std::int64_t lanes_sum(__m512i v) {
  alignas(64) std::int32_t t[16];
  _mm512_store_si512(t, v);
  std::int64_t s = 0;
  for (const std::int32_t x : t) s += x;
  return s;
}

template <int G>
VNNI inline void drain(__m512i* acc, std::int64_t* dots) {
  for (int k = 0; k < G; ++k) {
    dots[k] += lanes_sum(acc[k]);
    acc[k] = _mm512_setzero_si512();
  }
}

// 64 pixels (8-bit) × 64 entries (8-bit) of G columns: one VPDPBUSD each (16 lanes, 4 products).
template <int G>
VNNI inline void step8(__m512i* acc, const std::uint8_t* u, const std::int8_t* q, std::size_t stride, __mmask64 m) {
  const __m512i U = _mm512_maskz_loadu_epi8(m, u);
  for (int k = 0; k < G; ++k) acc[k] = _mm512_dpbusd_epi32(acc[k], U, _mm512_maskz_loadu_epi8(m, q + k * stride));
}
// 32 pixels widened to 16 bits × 32 entries (16-bit) of G columns: one VPDPWSSD each (2 products).
template <int G>
VNNI inline void step16(__m512i* acc, const std::uint8_t* u, const std::int16_t* q, std::size_t stride, __mmask32 m) {
  const __m512i U = _mm512_cvtepu8_epi16(_mm256_maskz_loadu_epi8(m, u));
  for (int k = 0; k < G; ++k) acc[k] = _mm512_dpwssd_epi32(acc[k], U, _mm512_maskz_loadu_epi16(m, q + k * stride));
}

template <int G, typename Q>
VNNI void group(const ByteRegion& r, const Q* q, std::size_t stride, std::int64_t* dots) {
  constexpr int W = std::is_same_v<Q, std::int8_t> ? 64 : 32;  // pixels per step
  __m512i acc[G];
  for (int k = 0; k < G; ++k) acc[k] = _mm512_setzero_si512();
  int since = 0;  // bytes summed since the last drain
  for (int y = 0; y < r.rows; ++y) {
    const std::uint8_t* u = r.data + y * r.row_stride;
    const Q* qy = q + static_cast<std::size_t>(y) * static_cast<std::size_t>(r.row_bytes);
    for (int j0 = 0; j0 < r.row_bytes; j0 += kLaneSegment<Q>) {
      const int end = std::min(r.row_bytes, j0 + kLaneSegment<Q>);
      if (since + (end - j0) > kLaneSegment<Q>) drain<G>(acc, dots), since = 0;
      int j = j0;
      for (; j + W <= end; j += W) {
        if constexpr (W == 64) step8<G>(acc, u + j, qy + j, stride, ~__mmask64{0});
        else step16<G>(acc, u + j, qy + j, stride, ~__mmask32{0});
      }
      if (j < end) {  // the row's tail: masked loads read nothing beyond it
        if constexpr (W == 64) step8<G>(acc, u + j, qy + j, stride, (~std::uint64_t{0}) >> (64 - (end - j)));
        else step16<G>(acc, u + j, qy + j, stride, static_cast<__mmask32>((~std::uint32_t{0}) >> (32 - (end - j))));
      }
      since += end - j0;
    }
  }
  drain<G>(acc, dots);
}

template <typename Q>
VNNI void dot_vnni(const ByteRegion& r, const Q* q, std::size_t stride, int cols, std::int64_t* dots) {
  int c = 0;
  for (; c + 8 <= cols; c += 8) group<8>(r, q + static_cast<std::size_t>(c) * stride, stride, dots + c);
  const Q* qc = q + static_cast<std::size_t>(c) * stride;
  switch (cols - c) {
    case 7: group<7>(r, qc, stride, dots + c); break;
    case 6: group<6>(r, qc, stride, dots + c); break;
    case 5: group<5>(r, qc, stride, dots + c); break;
    case 4: group<4>(r, qc, stride, dots + c); break;
    case 3: group<3>(r, qc, stride, dots + c); break;
    case 2: group<2>(r, qc, stride, dots + c); break;
    case 1: group<1>(r, qc, stride, dots + c); break;
    default: break;
  }
}

VNNI std::int64_t energy_vnni(const ByteRegion& r) {
  std::int64_t e = 0;
  for (int y = 0; y < r.rows; ++y) {
    const std::uint8_t* u = r.data + y * r.row_stride;
    __m512i acc = _mm512_setzero_si512();  // per lane ≤ 2 · 255² · row_bytes / 32 < 2^31
    int j = 0;
    for (; j + 32 <= r.row_bytes; j += 32) {
      const __m512i w = _mm512_cvtepu8_epi16(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(u + j)));
      acc = _mm512_add_epi32(acc, _mm512_madd_epi16(w, w));
    }
    std::int64_t row = lanes_sum(acc);
    for (; j < r.row_bytes; ++j) row += u[j] * u[j];
    e += row;
  }
  return e;
}
#undef VNNI
}  // namespace
#endif

const DotKernels& portable_dot_kernels() {
  static const DotKernels k{dot_portable, dot_portable, energy_portable, "portable"};
  return k;
}

const DotKernels& best_dot_kernels() {
#ifdef EIGENSKILL_HAVE_VNNI_KERNEL
  static const DotKernels vnni{dot_vnni<std::int8_t>, dot_vnni<std::int16_t>, energy_vnni, "avx512-vnni"};
  static const bool have = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
                           __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512vnni");
  if (have) return vnni;
#endif
  return portable_dot_kernels();
}

}  // namespace eigenskill::detail
