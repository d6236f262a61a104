// CRC-32 (IEEE 802.3, reflected, as zlib.crc32) of the model file. Where the CPU has carry-less
// multiplication (PCLMULQDQ), 64-byte blocks are folded into four 128-bit accumulators (Gopal et
// al., "Fast CRC Computation for Generic Polynomials Using PCLMULQDQ", Intel 2009) and the last
// 16-byte accumulator is finished by table; elsewhere slicing by 8 (Kounavis & Berry 2008).
#include <array>
#include <cstring>

#include "eigenskill/skill.hpp"

#if defined(__x86_64__)
#include <immintrin.h>
#endif

namespace eigenskill {
namespace {
using Table = std::array<std::array<std::uint32_t, 256>, 8>;
const Table& tables() {
  static const Table t = [] {
    Table t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = c & 1 ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[0][i] = c;
    }
    for (std::uint32_t i = 0; i < 256; ++i)
      for (int s = 1; s < 8; ++s) t[s][i] = (t[s - 1][i] >> 8) ^ t[0][t[s - 1][i] & 0xFF];
    return t;
  }();
  return t;
}

// The register update without the initial and final inversion.
std::uint32_t update(std::uint32_t c, const std::uint8_t* data, std::size_t size) {
  const Table& t = tables();
  std::size_t i = 0;
  for (; i + 8 <= size; i += 8) {
    std::uint32_t lo, hi;
    std::memcpy(&lo, data + i, 4);
    std::memcpy(&hi, data + i + 4, 4);
    lo ^= c;
    c = t[7][lo & 0xFF] ^ t[6][(lo >> 8) & 0xFF] ^ t[5][(lo >> 16) & 0xFF] ^ t[4][lo >> 24] ^ t[3][hi & 0xFF] ^
        t[2][(hi >> 8) & 0xFF] ^ t[1][(hi >> 16) & 0xFF] ^ t[0][hi >> 24];
  }
  for (; i < size; ++i) c = t[0][(c ^ data[i]) & 0xFF] ^ (c >> 8);
  return c;
}

#if defined(__x86_64__)
// x·x^D mod P for a 128-bit accumulator x, as the product of its halves with the reflected
// constants (x^(D±32) mod P)' << 1 — D = 512 for the four-way loop, D = 128 to merge.
__attribute__((target("pclmul,sse2"))) inline __m128i fold(__m128i x, __m128i k, __m128i next) {
  return _mm_xor_si128(_mm_xor_si128(_mm_clmulepi64_si128(x, k, 0x00), _mm_clmulepi64_si128(x, k, 0x11)), next);
}

__attribute__((target("pclmul,sse2"))) std::uint32_t folded(const std::uint8_t* d, std::size_t n) {
  const __m128i k512 = _mm_set_epi64x(0x1c6e41596, 0x154442bd4);
  const __m128i k128 = _mm_set_epi64x(0x0ccaa009e, 0x1751997d0);
  auto load = [d](std::size_t at) { return _mm_loadu_si128(reinterpret_cast<const __m128i*>(d + at)); };
  __m128i x0 = _mm_xor_si128(load(0), _mm_cvtsi32_si128(-1)), x1 = load(16), x2 = load(32), x3 = load(48);
  std::size_t i = 64;
  for (; i + 64 <= n; i += 64) {
    x0 = fold(x0, k512, load(i));
    x1 = fold(x1, k512, load(i + 16));
    x2 = fold(x2, k512, load(i + 32));
    x3 = fold(x3, k512, load(i + 48));
  }
  __m128i x = fold(fold(fold(x0, k128, x1), k128, x2), k128, x3);
  for (; i + 16 <= n; i += 16) x = fold(x, k128, load(i));
  std::uint8_t rest[16];
  _mm_storeu_si128(reinterpret_cast<__m128i*>(rest), x);
  return ~update(update(0, rest, 16), d + i, n - i);
}
#endif
}  // namespace

std::uint32_t crc32(const std::uint8_t* data, std::size_t size) {
#if defined(__x86_64__)
  static const bool pclmul = __builtin_cpu_supports("pclmul");
  if (pclmul && size >= 64) return folded(data, size);
#endif
  return ~update(~0u, data, size);
}

}  // namespace eigenskill
