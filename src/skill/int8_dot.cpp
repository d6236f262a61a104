// The integer dot products (int8_dot.hpp). The VNNI kernels are compiled for AVX-512 VNNI whatever
// the library's own flags and chosen at run time, so a library built for any CPU uses them where
// present. Exactness: every partial sum is drained from its 32-bit lane before it could overflow.
#include "int8_dot.hpp"

#include <algorithm>
#include <utility>

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define EIGENSKILL_HAVE_VNNI_KERNEL 1
#endif

namespace eigenskill::detail {
namespace {
// Bytes a 32-bit sum may take before it is drained: n · 255 · |q|max < 2^31 for one sum. A VNNI
// lane takes 1/16 of each full step's products, so it may take 16 times more, counted in whole
// steps: a row's masked tail puts all its bytes in the first lanes (kernels count it as a step).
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
void dot_portable(const ByteRegion& r, const std::int16_t* q, std::size_t s, int cols, std::int64_t* dots,
                  std::int64_t* energy) {
  dot_loop(r, q, s, cols, dots);
  if (!energy) return;
  std::int64_t e = 0;
  for (int y = 0; y < r.rows; ++y) {
    const std::uint8_t* u = r.data + y * r.row_stride;
    for (int j = 0; j < r.row_bytes; ++j) e += u[j] * u[j];
  }
  *energy += e;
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
// 32 pixels widened to 16 bits × 32 entries (16-bit) of G columns: one VPDPWSSD each (2 products);
// with E, one more for Σ u² (per lane ≤ 2 · 255² per step, 1,024 steps per lane segment: 1.3e8).
template <int G, bool E>
VNNI inline void step16(__m512i* acc, const std::uint8_t* u, const std::int16_t* q, std::size_t stride, __mmask32 m) {
  const __m512i U = _mm512_cvtepu8_epi16(_mm256_maskz_loadu_epi8(m, u));
  for (int k = 0; k < G; ++k) acc[k] = _mm512_dpwssd_epi32(acc[k], U, _mm512_maskz_loadu_epi16(m, q + k * stride));
  if constexpr (E) acc[G] = _mm512_dpwssd_epi32(acc[G], U, U);
}

// G columns in one pass over the region (and with E, the energy in dots[G]).
template <int G, typename Q, bool E = false>
VNNI void group(const ByteRegion& r, const Q* q, std::size_t stride, std::int64_t* dots) {
  constexpr int W = std::is_same_v<Q, std::int8_t> ? 64 : 32;  // pixels per step
  constexpr int A = G + (E ? 1 : 0);
  __m512i acc[A];
  for (int k = 0; k < A; ++k) acc[k] = _mm512_setzero_si512();
  int since = 0;  // bytes summed since the last drain, in whole steps of W
  for (int y = 0; y < r.rows; ++y) {
    const std::uint8_t* u = r.data + y * r.row_stride;
    const Q* qy = q + static_cast<std::size_t>(y) * static_cast<std::size_t>(r.row_bytes);
    for (int j0 = 0; j0 < r.row_bytes; j0 += kLaneSegment<Q>) {
      const int end = std::min(r.row_bytes, j0 + kLaneSegment<Q>);
      const int taken = (end - j0 + W - 1) / W * W;
      if (since + taken > kLaneSegment<Q>) drain<A>(acc, dots), since = 0;
      int j = j0;
      for (; j + W <= end; j += W) {
        if constexpr (W == 64) step8<G>(acc, u + j, qy + j, stride, ~__mmask64{0});
        else step16<G, E>(acc, u + j, qy + j, stride, ~__mmask32{0});
      }
      if (j < end) {  // the row's tail: masked loads read nothing beyond it
        if constexpr (W == 64) step8<G>(acc, u + j, qy + j, stride, (~std::uint64_t{0}) >> (64 - (end - j)));
        else step16<G, E>(acc, u + j, qy + j, stride, static_cast<__mmask32>((~std::uint32_t{0}) >> (32 - (end - j))));
      }
      since += taken;
    }
  }
  drain<A>(acc, dots);
}

// Up to kMaxGroup columns per pass (8-bit: 16 accumulators; 16-bit: 8), the rest by a group of
// their own count; with E the first group also carries the energy (it may then have no columns).
template <typename Q>
constexpr int kMaxGroup = std::is_same_v<Q, std::int8_t> ? 16 : 8;
template <typename Q, bool E, int... C>
VNNI void group_of(int g, std::integer_sequence<int, C...>, const ByteRegion& r, const Q* q, std::size_t stride,
                   std::int64_t* dots) {
  constexpr int first = E ? 0 : 1;
  ((g == C + first ? group<C + first, Q, E>(r, q, stride, dots) : void()), ...);
}

template <typename Q>
VNNI void dots_vnni(const ByteRegion& r, const Q* q, std::size_t stride, int cols, std::int64_t* dots,
                    std::int64_t* energy) {
  constexpr int M = kMaxGroup<Q>;
  int c = 0;
  if (energy) {  // the bytes are read once for both
    std::int64_t d[M + 1] = {};
    const int g = std::min(M, cols);
    group_of<Q, true>(g, std::make_integer_sequence<int, M + 1>{}, r, q, stride, d);
    for (int k = 0; k < g; ++k) dots[k] += d[k];
    *energy += d[g];
    c = g;
  }
  for (; c < cols; c += M)
    group_of<Q, false>(std::min(M, cols - c), std::make_integer_sequence<int, M>{}, r,
                       q + static_cast<std::size_t>(c) * stride, stride, dots + c);
}

VNNI void dot8_vnni(const ByteRegion& r, const std::int8_t* q, std::size_t stride, int cols, std::int64_t* dots) {
  dots_vnni(r, q, stride, cols, dots, nullptr);
}
VNNI void dot16_vnni(const ByteRegion& r, const std::int16_t* q, std::size_t stride, int cols, std::int64_t* dots,
                     std::int64_t* energy) {
  dots_vnni(r, q, stride, cols, dots, energy);
}
#undef VNNI
}  // namespace
#endif

const DotKernels& portable_dot_kernels() {
  static const DotKernels k{dot_portable, dot_portable, "portable"};
  return k;
}

const DotKernels& best_dot_kernels() {
#ifdef EIGENSKILL_HAVE_VNNI_KERNEL
  static const DotKernels vnni{dot8_vnni, dot16_vnni, "avx512-vnni"};
  static const bool have = __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
                           __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512vnni");
  if (have) return vnni;
#endif
  return portable_dot_kernels();
}

}  // namespace eigenskill::detail
