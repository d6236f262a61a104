// The integer dot products (int8_dot.hpp). The AVX-512 VNNI and AVX2 kernels are compiled for their
// instructions whatever the library's own flags and chosen at run time, so a library built for any
// x86-64 CPU uses them where present. Exactness: every partial sum is drained from its 32-bit lane
// before it could overflow.
#include "int8_dot.hpp"

#include <algorithm>
#include <cstdint>
#include <limits>
#include <type_traits>
#include <utility>
#include <vector>

#if defined(__x86_64__) && defined(__GNUC__)
#include <immintrin.h>
#define EIGENSKILL_X86_KERNELS 1
#endif

namespace eigenskill::detail {
namespace {
// Bytes a 32-bit sum may take before it is drained: n · 255 · 128 < 2^31 for one sum (n = 65,536:
// 2.139e9). A VNNI lane takes 1/16 of each full step's products, so it may take 16 times more,
// counted in whole steps: a row's masked tail puts all its bytes in the first lanes (kernels count
// it as a step).
constexpr int kSegment = 65536;
constexpr int kLaneSegment = 16 * kSegment;

// Rows that follow each other without a gap (a whole frame, an ROI as wide as the image) as one
// long row: the kernels then pay their per-row work once, not per row (BM_ProjectFixedPoint/0,
// 144 rows of 192 bytes: 2.74 → 2.62 µs median).
ByteRegion flattened(const ByteRegion& r) {
  const auto bytes = static_cast<std::int64_t>(r.rows) * r.row_bytes;
  // (a margin of a segment below INT_MAX: the kernels' segment counters run past the row's end)
  if (r.rows <= 1 || r.row_stride != r.row_bytes || bytes > std::numeric_limits<int>::max() - kLaneSegment) return r;
  return {r.data, static_cast<std::ptrdiff_t>(bytes), 1, static_cast<int>(bytes)};
}

// Up to kMaxGroup columns per pass, the passes balanced (27 columns: 7 + 7 + 7 + 6); with energy
// the first group also carries it (it may then have no columns). More columns per pass read the
// pixels fewer times, but they stay in L1: with the accumulators in registers, 14 per pass measured
// the same as 8 in predict (within 3%). group(g, E, q, out) sums g columns from q into out[0, g)
// and, with E, two sums into out[g], out[g + 1] with Σ u² = the first + 128 × the second (VNNI:
// Σ u(u − 128) and Σ u; AVX2: Σ u² and 0).
constexpr int kMaxGroup = 8;
template <typename Group>
void in_passes(const std::int8_t* q, std::size_t stride, int cols, std::int64_t* dots, std::int64_t* energy,
               Group&& group) {
  constexpr int M = kMaxGroup;
  int passes = (cols + M - 1) / M, c = 0;
  if (energy) {  // the bytes are read once for both
    std::int64_t d[M + 2] = {};
    const int g = passes ? (cols + passes - 1) / passes : 0;
    group(g, std::true_type{}, q, d);
    for (int k = 0; k < g; ++k) dots[k] += d[k];
    *energy += d[g] + 128 * d[g + 1];
    c = g;
    passes -= passes ? 1 : 0;
  }
  for (; c < cols; --passes) {
    const int g = (cols - c + passes - 1) / passes;
    group(g, std::false_type{}, q + static_cast<std::size_t>(c) * stride, dots + c);
    c += g;
  }
}
}  // namespace

void dot_portable(const ByteRegion& region, const std::int8_t* q, std::size_t col_stride, int cols, std::int64_t* dots,
                  std::int64_t* energy) {
  const ByteRegion r = flattened(region);
  std::int64_t e = 0;
  for (int y = 0; y < r.rows; ++y) {
    const std::uint8_t* u = r.data + y * r.row_stride;
    const std::size_t at = static_cast<std::size_t>(y) * static_cast<std::size_t>(r.row_bytes);
    for (int c = 0; c < cols; ++c) {
      const std::int8_t* qc = q + static_cast<std::size_t>(c) * col_stride + at;
      for (int j0 = 0; j0 < r.row_bytes; j0 += kSegment) {
        std::int32_t s = 0;
        for (int j = j0; j < std::min(r.row_bytes, j0 + kSegment); ++j) s += static_cast<std::int32_t>(u[j]) * qc[j];
        dots[c] += s;
      }
    }
    if (energy)
      for (int j = 0; j < r.row_bytes; ++j) e += u[j] * u[j];
  }
  if (energy) *energy += e;
}

#ifdef EIGENSKILL_X86_KERNELS
namespace {
#define VNNI __attribute__((target("avx512f,avx512bw,avx512vl,avx512vnni")))

// (GCC 12's _mm512_reduce_add_epi32 and the extract/convert intrinsics warn falsely under a target
// attribute: sum a stored copy.)
VNNI inline std::int64_t lanes_sum(__m512i v) {
  alignas(64) std::int32_t t[16];
  _mm512_store_si512(t, v);
  std::int64_t s = 0;
  for (const std::int32_t x : t) s += x;
  return s;
}

template <int A>
VNNI inline void drain(__m512i* acc, std::int64_t* dots) {
  for (int k = 0; k < A; ++k) {
    dots[k] += lanes_sum(acc[k]);
    acc[k] = _mm512_setzero_si512();
  }
}

// 64 pixels × 64 entries of G columns: one VPDPBUSD each (16 lanes, 4 products). With E, Σ u² as
// Σ u·(u − 128) + 128 Σ u — u − 128 is u ^ 0x80 read as a signed byte — in two more VPDPBUSD
// instead of a pass with the pixels widened to 16 bits (per lane ≤ 4 · 255 · 127 per step, inside
// the drain's bound; a masked byte is u = 0, so it adds 0 · (−128)).
// (A masked load may read any memory as far as GCC knows, so the accumulators are kept in memory
// around it: full steps load unmasked, and only the tail pays that, once.)
VNNI inline __m512i load(const void* p, const __mmask64* tail) {
  return tail ? _mm512_maskz_loadu_epi8(*tail, p) : _mm512_loadu_si512(p);
}

template <int G, bool E, int A>
VNNI inline void step(__m512i (&acc)[A], const std::uint8_t* u, const std::int8_t* q, std::size_t stride,
                      const __mmask64* tail) {
  const __m512i U = load(u, tail);
#pragma GCC unroll 16
  for (int k = 0; k < G; ++k) acc[k] = _mm512_dpbusd_epi32(acc[k], U, load(q + k * stride, tail));
  if constexpr (E) {
    acc[G] = _mm512_dpbusd_epi32(acc[G], U, _mm512_xor_si512(U, _mm512_set1_epi8(static_cast<char>(0x80))));
    acc[G + 1] = _mm512_dpbusd_epi32(acc[G + 1], U, _mm512_set1_epi8(1));
  }
}

// The steps over `bytes` contiguous bytes, the accumulators copied in and out. A function of its
// own, so the copy stays in registers: inlined into the pass, GCC kept the accumulators in memory
// across its loops and stored each one in every step (BM_ProjectFixedPoint took 1.2–1.3× as long;
// a whole frame is read as one row, so one call per pass).
template <int G, bool E>
VNNI __attribute__((noinline)) void run(__m512i* acc, const std::uint8_t* u, const std::int8_t* q, std::size_t stride,
                                        int bytes) {
  constexpr int W = 64;  // pixels per step
  constexpr int A = G + (E ? 2 : 0);
  __m512i a[A];
  for (int k = 0; k < A; ++k) a[k] = acc[k];
  int j = 0;
  for (; j + W <= bytes; j += W) step<G, E>(a, u + j, q + j, stride, nullptr);
  if (j < bytes) {  // the tail: masked loads read nothing beyond it
    const __mmask64 tail = (~std::uint64_t{0}) >> (64 - (bytes - j));
    step<G, E>(a, u + j, q + j, stride, &tail);
  }
  for (int k = 0; k < A; ++k) acc[k] = a[k];
}

// G columns in one pass over the region (and with E, Σ u(u − 128) and Σ u in dots[G], dots[G + 1]).
template <int G, bool E>
VNNI void group(const ByteRegion& r, const std::int8_t* q, std::size_t stride, std::int64_t* dots) {
  constexpr int W = 64;
  constexpr int A = G + (E ? 2 : 0);
  __m512i acc[A];
  for (int k = 0; k < A; ++k) acc[k] = _mm512_setzero_si512();
  int since = 0;  // bytes summed since the last drain, in whole steps of W
  for (int y = 0; y < r.rows; ++y) {
    const std::uint8_t* u = r.data + y * r.row_stride;
    const std::int8_t* qy = q + static_cast<std::size_t>(y) * static_cast<std::size_t>(r.row_bytes);
    for (int j0 = 0; j0 < r.row_bytes; j0 += kLaneSegment) {
      const int end = std::min(r.row_bytes, j0 + kLaneSegment);
      const int taken = (end - j0 + W - 1) / W * W;
      if (since + taken > kLaneSegment) drain<A>(acc, dots), since = 0;
      run<G, E>(acc, u + j0, qy + j0, stride, end - j0);
      since += taken;
    }
  }
  drain<A>(acc, dots);
}

template <bool E, int... C>
VNNI void group_of(int g, std::integer_sequence<int, C...>, const ByteRegion& r, const std::int8_t* q,
                   std::size_t stride, std::int64_t* dots) {
  constexpr int first = E ? 0 : 1;
  ((g == C + first ? group<C + first, E>(r, q, stride, dots) : void()), ...);
}

void dot_vnni(const ByteRegion& region, const std::int8_t* q, std::size_t stride, int cols, std::int64_t* dots,
              std::int64_t* energy) {
  const ByteRegion r = flattened(region);
  in_passes(q, stride, cols, dots, energy, [&](int g, auto e, const std::int8_t* qg, std::int64_t* out) {
    constexpr bool E = decltype(e)::value;
    group_of<E>(g, std::make_integer_sequence<int, kMaxGroup + (E ? 1 : 0)>{}, r, qg, stride, out);
  });
}
#undef VNNI

// AVX2 without VNNI: VPMADDUBSW multiplies the pixels by the entries and sums pairs in 16 bits,
// exact for |q| ≤ kMaxEntry (int8_dot.hpp); VPMADDWD by ones sums those pairs into 32 bits.
namespace avx2 {
#define AVX2 __attribute__((target("avx2")))

AVX2 inline std::int64_t lanes_sum(__m256i v) {
  alignas(32) std::int32_t t[8];
  _mm256_store_si256(reinterpret_cast<__m256i*>(t), v);
  std::int64_t s = 0;
  for (const std::int32_t x : t) s += x;
  return s;
}

// 32 pixels per step: a lane takes 4 products of ≤ 255 · 64, so 16,384 steps (512 KB) fit in
// 31 bits before a drain. Σ u² from the pixels widened to 16 bits, in two accumulators (one per
// half of the step): a lane takes 2 · 255² per step, 16,384 steps 2,130,739,200 < 2³¹.
constexpr int kStep = 32, kDrainSteps = 16384;

// `steps` steps of 32 bytes, the accumulators copied in and out (kept in registers, as run above).
template <int G, bool E>
AVX2 __attribute__((noinline)) void run(__m256i* acc, const std::uint8_t* u, const std::int8_t* q, std::size_t stride,
                                        int steps) {
  constexpr int A = G + (E ? 2 : 0);
  const __m256i ones = _mm256_set1_epi16(1);
  __m256i a[A];
  for (int k = 0; k < A; ++k) a[k] = acc[k];
  for (int s = 0; s < steps; ++s) {
    const __m256i U = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(u + s * kStep));
#pragma GCC unroll 16
    for (int k = 0; k < G; ++k) {
      const __m256i Q = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(q + k * stride + s * kStep));
      a[k] = _mm256_add_epi32(a[k], _mm256_madd_epi16(_mm256_maddubs_epi16(U, Q), ones));
    }
    if constexpr (E) {
      const __m256i u0 = _mm256_cvtepu8_epi16(_mm256_castsi256_si128(U));
      const __m256i u1 = _mm256_cvtepu8_epi16(_mm256_extracti128_si256(U, 1));
      a[G] = _mm256_add_epi32(a[G], _mm256_madd_epi16(u0, u0));
      a[G + 1] = _mm256_add_epi32(a[G + 1], _mm256_madd_epi16(u1, u1));
    }
  }
  for (int k = 0; k < A; ++k) acc[k] = a[k];
}

// The lanes into dots, both Σ u² accumulators (k ≥ G) into dots[G].
template <int G, int A>
AVX2 inline void drain(__m256i* acc, std::int64_t* dots) {
  for (int k = 0; k < A; ++k) {
    dots[std::min(k, G)] += lanes_sum(acc[k]);
    acc[k] = _mm256_setzero_si256();
  }
}

// G columns in one pass over the region, as group above (with E: Σ u² in dots[G], 0 in
// dots[G + 1]); a row's last bytes short of a step are summed one by one.
template <int G, bool E>
AVX2 void group(const ByteRegion& r, const std::int8_t* q, std::size_t stride, std::int64_t* dots) {
  constexpr int A = G + (E ? 2 : 0);
  __m256i acc[A];
  for (int k = 0; k < A; ++k) acc[k] = _mm256_setzero_si256();
  int since = 0;  // steps since the last drain
  for (int y = 0; y < r.rows; ++y) {
    const std::uint8_t* u = r.data + y * r.row_stride;
    const std::int8_t* qy = q + static_cast<std::size_t>(y) * static_cast<std::size_t>(r.row_bytes);
    const int steps = r.row_bytes / kStep;
    for (int s0 = 0; s0 < steps; s0 += kDrainSteps) {
      const int n = std::min(steps - s0, kDrainSteps);
      if (since + n > kDrainSteps) drain<G, A>(acc, dots), since = 0;
      run<G, E>(acc, u + s0 * kStep, qy + s0 * kStep, stride, n);
      since += n;
    }
    for (int j = steps * kStep; j < r.row_bytes; ++j) {
      for (int k = 0; k < G; ++k) dots[k] += u[j] * qy[k * stride + j];
      if constexpr (E) dots[G] += u[j] * u[j];
    }
  }
  drain<G, A>(acc, dots);
}

template <bool E, int... C>
AVX2 void group_of(int g, std::integer_sequence<int, C...>, const ByteRegion& r, const std::int8_t* q,
                   std::size_t stride, std::int64_t* dots) {
  constexpr int first = E ? 0 : 1;
  ((g == C + first ? group<C + first, E>(r, q, stride, dots) : void()), ...);
}
#undef AVX2
}  // namespace avx2

void dot_avx2(const ByteRegion& region, const std::int8_t* q, std::size_t stride, int cols, std::int64_t* dots,
              std::int64_t* energy) {
  const ByteRegion r = flattened(region);
  in_passes(q, stride, cols, dots, energy, [&](int g, auto e, const std::int8_t* qg, std::int64_t* out) {
    constexpr bool E = decltype(e)::value;
    avx2::group_of<E>(g, std::make_integer_sequence<int, kMaxGroup + (E ? 1 : 0)>{}, r, qg, stride, out);
  });
}
}  // namespace
#endif

const DotKernels& portable_dot_kernels() {
  static const DotKernels k{dot_portable, "portable"};
  return k;
}

std::vector<const DotKernels*> cpu_dot_kernels() {
  std::vector<const DotKernels*> all;
#ifdef EIGENSKILL_X86_KERNELS
  static const DotKernels vnni{dot_vnni, "avx512-vnni"}, avx2{dot_avx2, "avx2"};
  if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vl") &&
      __builtin_cpu_supports("avx512vnni"))
    all.push_back(&vnni);
  if (__builtin_cpu_supports("avx2")) all.push_back(&avx2);
#endif
  all.push_back(&portable_dot_kernels());
  return all;
}

const DotKernels& best_dot_kernels() {
  static const DotKernels& best = *cpu_dot_kernels().front();
  return best;
}

}  // namespace eigenskill::detail
