// Internal to the eigenspace module: the dense kernels the solvers share — Gaussian test
// matrices, orthonormalisation, and the large products over the k × m pattern matrix, split into
// a fixed number of chunks that run on separate threads.
#pragma once

#include <Eigen/Core>
#include <Eigen/QR>
#if defined(__AVX__)
#include <immintrin.h>
#endif
#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <random>
#include <thread>
#include <type_traits>
#include <utility>
#include <vector>

#include "eigenskill/error.hpp"

namespace eigenskill::detail {
using Eigen::Index;

// Standard normal matrix from a seeded engine (deterministic for a given seed and library).
template <typename M>
M gaussian(Index rows, Index cols, std::mt19937_64& rng) {
  std::normal_distribution<double> nd;
  M g(rows, cols);
  for (Index j = 0; j < cols; ++j)
    for (Index i = 0; i < rows; ++i) g(i, j) = static_cast<typename M::Scalar>(nd(rng));
  return g;
}

// Thin Q of a tall matrix (Householder QR).
template <typename M>
M orth(const M& A) {
  Eigen::HouseholderQR<M> qr(A);
  return qr.householderQ() * M::Identity(A.rows(), A.cols());
}

// Modified Gram–Schmidt in double: restores exact orthonormality, keeps the order of columns.
// A column that loses more than half its norm is swept a second time ("twice is enough"); one
// still lost in the earlier columns' span — the data's rank is exhausted, so the solver's vector
// is rounding residue of directions already found — is replaced by the unit vector e_i least
// covered by them, made orthogonal to them: a direction of eigenvalue 0. Without this, data of
// rank r < n gave n − r exact zero columns, or copies of an earlier column (constant patterns
// but one: every Xcᵀv is a multiple of the same vector, and so is what Gram–Schmidt leaves).
template <typename M>
void orthonormalise(M& A) {
  Eigen::MatrixXd D = A.template cast<double>();
  const auto sweep = [&D](Index j) {
    for (Index i = 0; i < j; ++i) D.col(j) -= D.col(i).dot(D.col(j)) * D.col(i);
    return D.col(j).norm();
  };
  for (Index j = 0; j < D.cols(); ++j) {
    double before = D.col(j).norm();
    if (!std::isfinite(before)) continue;  // left for the solver's NaN check (made())
    double nrm = sweep(j);
    if (nrm < 0.5 * before) before = nrm, nrm = sweep(j);
    if (!(nrm > 0.5 * before)) {  // (also a column of zeros, before = nrm = 0)
      Index least = 0;
      D.leftCols(j).rowwise().squaredNorm().minCoeff(&least);  // ≤ j / m: e_i keeps most of its norm
      D.col(j).setZero();
      D(least, j) = 1;
      sweep(j);
      nrm = sweep(j);
    }
    D.col(j) /= nrm;
  }
  A = D.cast<typename M::Scalar>();
}

constexpr int kChunks = 4;
// The threads the large products run on: one per core, up to kChunks.
inline int worker_threads() {
  return static_cast<int>(std::min<unsigned>(std::max(1u, std::thread::hardware_concurrency()), kChunks));
}
// Runs f(w) for w in [0, workers): f(0) on the calling thread, each other on a thread of its own.
template <typename F>
void on_threads(int workers, F&& f) {
  std::vector<std::thread> pool;
  for (int w = 1; w < workers; ++w) pool.emplace_back([&f, w] { f(w); });
  f(0);
  for (auto& t : pool) t.join();
}

// Runs f(chunk, begin, end) over kChunks fixed chunks of [0, m) on up to kChunks threads; partial
// sums are added in chunk order by the callers, so results do not depend on the number of cores.
// (Eigen's own OpenMP products were slower than one thread for these skinny shapes on 2 cores.)
template <typename F>
void for_chunks(Index m, F&& f) {
  const int workers = worker_threads();
  auto run = [&](int w) {
    for (int c = w; c < kChunks; c += workers) f(c, m * c / kChunks, m * (c + 1) / kChunks);
  };
  if (m < 4096) {
    for (int w = 0; w < workers; ++w) run(w);
    return;
  }
  on_threads(workers, run);
}

// Float products of the k×m patterns with a skinny l-column side, for the randomized and block
// Krylov solvers. Eigen packs both sides into blocks for every call (k×m times m×10 spent half its
// time packing, measured), so these kernels read X in place, once per product, with GCC vector
// types as wide as the registers the library is built for, and as many accumulators as they hold:
// a vector wider than a register is split into several, and accumulators beyond the register file
// spill (16-lane vectors on AVX2 made the projection's pass 5× slower, 12 accumulators there 2×).
namespace simd {
#if defined(__AVX512F__)
inline constexpr int kLanes = 16;      // 32 registers of 16 floats
inline constexpr int kDotColumns = 12;  // centred dots: 12 accumulators + 4
inline constexpr int kRowColumns = 12;  // dot_rows: 2 × 12 accumulators + 3
#elif defined(__AVX__)
inline constexpr int kLanes = 8;  // 16 registers of 8 floats
inline constexpr int kDotColumns = 8;
inline constexpr int kRowColumns = 6;
#else
inline constexpr int kLanes = 4;  // SSE2, NEON and the rest: registers of 4 floats (at least 16)
inline constexpr int kDotColumns = 12;
inline constexpr int kRowColumns = 6;
#endif
using FV = float __attribute__((vector_size(4 * kLanes)));
// (by reference: a vector wider than the ABI's by value changes the ABI, -Wpsabi)
inline void load(FV& v, const float* p) { std::memcpy(&v, p, sizeof v); }
inline void store(float* p, const FV& v) { std::memcpy(p, &v, sizeof v); }
inline float sum(const FV& v) {
  float s = 0;
  for (int i = 0; i < kLanes; ++i) s += v[i];
  return s;
}

// Y(i, c) += Σ_{j ∈ [b, e)} X(i, j) Q(j, c) for c < L, two rows of X at a time; X row-major
// (ldx), Q and Y column-major (ldq, ldy). The kLanes partial sums of each dot stay in a register
// across a span of kSpan columns. Q's span is first copied kLanes values × L columns at a time, so
// the inner loop reads it contiguously: Q's columns lie m floats apart, a multiple of 4 KB for
// 76,800, and L of them would share a few L1 sets.
template <int L>
void dot_rows(const float* X, Index ldx, Index k, const float* Q, Index ldq, Index b, Index e, float* Y, Index ldy) {
  constexpr Index kSpan = 8192;  // long runs of each row for the prefetcher, few sums (measured 4,096–12,800 best)
  std::vector<float> packed(static_cast<std::size_t>(kSpan * L));
  for (Index s = b; s < e; s += kSpan) {
    const Index se = std::min(e, s + kSpan), nv = (se - s) / kLanes * kLanes;
    for (Index j = 0; j < nv; j += kLanes)
      for (int c = 0; c < L; ++c)
        std::memcpy(&packed[static_cast<std::size_t>(j * L + c * kLanes)], Q + c * ldq + s + j, sizeof(FV));
    for (Index i = 0; i < k; i += 2) {
      const bool two = i + 1 < k;
      const float* x0 = X + i * ldx;
      const float* x1 = two ? x0 + ldx : x0;
      FV a0[L], a1[L];
      for (int c = 0; c < L; ++c) a0[c] = a1[c] = FV{};
      if (i + 3 < k)  // the next two rows' span, requested at once: two streams alone leave memory idle (45 → 29 ms)
        for (Index j = s; j < se; j += 16) {  // a 64-byte line
          __builtin_prefetch(x0 + 2 * ldx + j);
          __builtin_prefetch(x0 + 3 * ldx + j);
        }
      for (Index j = 0; j < nv; j += kLanes) {
        FV u, v, w;
        load(u, x0 + s + j);
        load(v, x1 + s + j);
#pragma GCC unroll 12
        for (int c = 0; c < L; ++c) {
          load(w, &packed[static_cast<std::size_t>(j * L + c * kLanes)]);
          a0[c] += u * w;
          a1[c] += v * w;
        }
      }
      for (int c = 0; c < L; ++c) {
        float t0 = sum(a0[c]), t1 = sum(a1[c]);
        for (Index j = s + nv; j < se; ++j) {
          t0 += x0[j] * Q[c * ldq + j];
          t1 += x1[j] * Q[c * ldq + j];
        }
        Y[c * ldy + i] += t0;
        if (two) Y[c * ldy + i + 1] += t1;
      }
    }
  }
}

template <int... C>
void dot_rows_n(int L, std::integer_sequence<int, C...>, const float* X, Index ldx, Index k, const float* Q, Index ldq,
                Index b, Index e, float* Y, Index ldy) {
  ((L == C + 1 ? dot_rows<C + 1>(X, ldx, k, Q, ldq, b, e, Y, ldy) : void()), ...);
}

// Y += X[:, b:e] Q[b:e, :] for any l, kRowColumns columns of Q at a time.
inline void times_span(const float* X, Index ldx, Index k, const float* Q, Index ldq, Index l, Index b, Index e, float* Y,
                       Index ldy) {
  constexpr int kCols = kRowColumns;
  for (Index c0 = 0; c0 < l; c0 += kCols) {
    const int L = static_cast<int>(std::min<Index>(kCols, l - c0));
    dot_rows_n(L, std::make_integer_sequence<int, kCols>{}, X, ldx, k, Q + c0 * ldq, ldq, b, e, Y + c0 * ldy, ldy);
  }
}

// P(j, c) += Σ_{i ∈ [r0, r1)} X(i, j) Y(i, c) for j < w: X row-major from its first column (ldx),
// Y row-major k×l, P column-major (ldp). Eight rows at a time: their kLanes values of X sit in
// registers while every column of P is loaded, gets eight multiply-adds (Y broadcast) and is stored.
inline void axpy_rows(const float* X, Index ldx, Index r0, Index r1, const float* Y, Index l, Index w, float* P, Index ldp) {
  constexpr int R = 8;
  const Index wv = w / kLanes * kLanes;
  Index i = r0;
  for (; i + R <= r1; i += R) {
    const float* y = Y + i * l;
    const float* x = X + i * ldx;
    for (Index j = 0; j < wv; j += kLanes) {
      FV xr[R];
#pragma GCC unroll 8
      for (int r = 0; r < R; ++r) load(xr[r], x + r * ldx + j);
      for (Index c = 0; c < l; ++c) {
        FV z;
        load(z, P + c * ldp + j);
#pragma GCC unroll 8
        for (int r = 0; r < R; ++r) z += xr[r] * y[r * l + c];
        store(P + c * ldp + j, z);
      }
    }
    for (Index j = wv; j < w; ++j)
      for (Index c = 0; c < l; ++c)
        for (int r = 0; r < R; ++r) P[c * ldp + j] += x[r * ldx + j] * y[r * l + c];
  }
  for (; i < r1; ++i) {
    const float* y = Y + i * l;
    const float* x = X + i * ldx;
    for (Index j = 0; j < w; ++j)
      for (Index c = 0; c < l; ++c) P[c * ldp + j] += x[j] * y[c];
  }
}

// Columns of Xᵀ Y per span of columns: the span's l × w panel (about 64 KB, cache-resident, its
// columns padded off 4 KB strides) accumulates rows [0, k) in blocks of `rows`; add(panel, ldp, w)
// takes each block's panel and flush(s, w) ends the span — the caller adds the blocks in double,
// or takes the one block of k rows as it is.
template <typename Add, typename Flush>
void times_t_spans(const float* X, Index ldx, Index k, const float* Y, Index l, Index b, Index e, Index rows, Add&& add,
                   Flush&& flush) {
  const Index span = std::max<Index>(16, 16384 / std::max<Index>(l, 1) / 16 * 16), ldp = span + 16;
  std::vector<float> panel(static_cast<std::size_t>(ldp * l));
  for (Index s = b; s < e; s += span) {
    const Index w = std::min(e, s + span) - s;
    for (Index r = 0; r < k; r += rows) {
      std::fill(panel.begin(), panel.end(), 0.0f);
      axpy_rows(X + s, ldx, r, std::min(k, r + rows), Y, l, w, panel.data(), ldp);
      add(panel.data(), ldp, w);
    }
    flush(s, w);
  }
}

// Holds vectors in registers from here on (an empty asm that "changes" them): keeps GCC from
// folding their loads into every use, or from keeping them on the stack.
__attribute__((always_inline)) inline void pin(FV& v) {
#if defined(__AVX512F__)
  __asm__("" : "+v"(v));
#elif defined(__x86_64__) || defined(__i386__)
  __asm__("" : "+x"(v));
#elif defined(__aarch64__)
  __asm__("" : "+w"(v));
#else
  (void)v;
#endif
}
__attribute__((always_inline)) inline void pin(FV& a, FV& b, FV& c) { pin(a), pin(b), pin(c); }

// The Gram matrix's register tile (centred_gram): 3 vectors of rows × kGramColumns columns of
// accumulators, the row vectors and one broadcast fill the register file. The columns are rows
// of the same packed panel (kGramColumns divides kGramRows), so it is packed once.
inline constexpr int kGramRows = 3 * kLanes;
#if defined(__AVX512F__)
inline constexpr int kGramColumns = 8;  // 24 + 3 + 1 of 32 registers
#elif defined(__FMA__) || defined(__aarch64__)
inline constexpr int kGramColumns = 4;  // 12 + 3 + 1 of 16 (or 32)
#else
inline constexpr int kGramColumns = 3;  // no fused multiply-add: each product needs a register too
// (on SSE2, 1.15–1.2× the time of Eigen's float rank update there — kept for one code path)
#endif
static_assert(kGramRows % kGramColumns == 0);

// G(i, j) += Σ_v A(i, v) B(j, v) for a kGramRows × C tile of G (column-major, ldg), C <=
// kGramColumns. A holds kGramRows rows of a panel packed kGramRows values per column v; B C rows,
// ldb values apart per column. The tile is summed in float over the panel's w columns and added
// to G in double. (Out of line, and the row vectors held in registers by an empty asm: otherwise
// GCC folds their loads into each multiply-add — 16 loads per 12 of them instead of 7 — or keeps
// them on the stack once inlined, each at about half the speed on AVX2.)
template <int C = kGramColumns>
__attribute__((noinline)) void gram_tile(const float* A, const float* B, Index ldb, Index w, double* G, Index ldg) {
  static_assert(C >= 1 && C <= kGramColumns);
  FV c[C][3];
#pragma GCC unroll 8
  for (int j = 0; j < C; ++j) c[j][0] = c[j][1] = c[j][2] = FV{};
  for (Index v = 0; v < w; ++v) {
    FV a0, a1, a2;
    load(a0, A + v * kGramRows);
    load(a1, A + v * kGramRows + kLanes);
    load(a2, A + v * kGramRows + 2 * kLanes);
    pin(a0, a1, a2);
    const float* b = B + v * ldb;
#pragma GCC unroll 8
    for (int j = 0; j < C; ++j) {
      const float t = b[j];
      c[j][0] += a0 * t;
      c[j][1] += a1 * t;
      c[j][2] += a2 * t;
    }
  }
#pragma GCC unroll 8
  for (int j = 0; j < C; ++j)
#pragma GCC unroll 3
    for (int r = 0; r < 3; ++r)
      for (int l = 0; l < kLanes; ++l) G[j * ldg + r * kLanes + l] += static_cast<double>(c[j][r][l]);
}

// Row groups [0, groups) of the centred panel X[:, p:p+w] − mean, each kGramRows rows packed
// kGramRows values per column (group g at dst + g kGramRows W); rows at or beyond k are zeros.
// A transpose: with AVX in blocks of 8 × 8 in registers (one value at a time, it took longer than
// the tiles it feeds).
inline void pack_centred(const float* X, Index ldx, Index k, const float* mean, Index p, Index w, Index groups, Index W,
                         float* dst) {
  constexpr int R = kGramRows;
  const float* mu = mean + p;
  Index done = 0;  // the columns the vector transpose packs
#if defined(__AVX__)
  static_assert(R % 8 == 0);
  done = w / 8 * 8;
  for (Index g = 0; g < groups; ++g) {
    float* d = dst + g * R * W;
    for (int r0 = 0; r0 < R; r0 += 8) {
      const float* x[8];
      int rows = 0;  // rows of the block below k
      for (int t = 0; t < 8; ++t) {
        const Index i = g * R + r0 + t;
        x[t] = i < k ? X + i * ldx + p : nullptr;
        rows += i < k;
      }
      for (Index v = 0; v < done; v += 8) {
        const __m256 mv = _mm256_loadu_ps(mu + v);
        __m256 c[8], u[8], q[8];
        for (int t = 0; t < 8; ++t) c[t] = t < rows ? _mm256_sub_ps(_mm256_loadu_ps(x[t] + v), mv) : _mm256_setzero_ps();
        for (int t = 0; t < 8; t += 2) {
          u[t] = _mm256_unpacklo_ps(c[t], c[t + 1]);
          u[t + 1] = _mm256_unpackhi_ps(c[t], c[t + 1]);
        }
        for (int t = 0; t < 8; t += 4) {
          q[t] = _mm256_shuffle_ps(u[t], u[t + 2], _MM_SHUFFLE(1, 0, 1, 0));
          q[t + 1] = _mm256_shuffle_ps(u[t], u[t + 2], _MM_SHUFFLE(3, 2, 3, 2));
          q[t + 2] = _mm256_shuffle_ps(u[t + 1], u[t + 3], _MM_SHUFFLE(1, 0, 1, 0));
          q[t + 3] = _mm256_shuffle_ps(u[t + 1], u[t + 3], _MM_SHUFFLE(3, 2, 3, 2));
        }
        for (int t = 0; t < 4; ++t) {  // columns v + t and v + t + 4
          _mm256_storeu_ps(d + (v + t) * R + r0, _mm256_permute2f128_ps(q[t], q[t + 4], 0x20));
          _mm256_storeu_ps(d + (v + t + 4) * R + r0, _mm256_permute2f128_ps(q[t], q[t + 4], 0x31));
        }
      }
    }
  }
#endif
  for (Index g = 0; g < groups; ++g)
    for (int r = 0; r < R; ++r) {
      float* d = dst + g * R * W + r;
      const Index i = g * R + r;
      for (Index v = done; v < w; ++v) d[v * R] = i < k ? X[i * ldx + p + v] - mu[v] : 0.0f;
    }
}

// (X − 1 mᵀ)(X − 1 mᵀ)ᵀ for a row-major float k×m X, in double. Panels of 256 columns are
// centred and packed (k × 256 floats, in L2), and each tile of the lower triangle is summed in
// float over the panel and added in double, so the rounding grows with the panel's 256 terms,
// not with m (2.3e-8 of ‖G‖ at 400 × 27,648 against 4.5e-8 before). The tiles, in order, are
// split into equal runs between the threads, each packing the rows its tiles read; each tile is
// made by one thread in panel order, so G does not depend on the number of cores.
inline Eigen::MatrixXd centred_gram(const float* X, Index ldx, Index k, Index m, const float* mean) {
  constexpr Index R = kGramRows, C = kGramColumns, W = 256;
  const Index ni = (k + R - 1) / R, ldg = ni * R;
  struct Tile {
    Index g, h;  // row group g (rows g R …), column tile h (columns h C …)
  };
  std::vector<Tile> tiles;
  for (Index g = 0; g < ni; ++g)
    for (Index h = 0; h < (g + 1) * (R / C); ++h) tiles.push_back({g, h});  // up to the diagonal
  Eigen::MatrixXd Gp = Eigen::MatrixXd::Zero(ldg, ldg);
  auto run = [&](std::size_t t0, std::size_t t1) {
    if (t0 >= t1) return;
    const Index groups = tiles[t1 - 1].g + 1;  // the rows of the last tile's group are the last read
    std::vector<float> P(static_cast<std::size_t>(groups * R * W));
    for (Index p = 0; p < m; p += W) {
      const Index w = std::min(W, m - p);
      pack_centred(X, ldx, k, mean, p, w, groups, W, P.data());
      for (std::size_t t = t0; t < t1; ++t) {
        const auto [g, h] = tiles[t];
        gram_tile(P.data() + g * R * W, P.data() + (h * C / R) * R * W + h * C % R, R, w, Gp.data() + h * C * ldg + g * R,
                  ldg);
      }
    }
  };
  const std::size_t workers =
      k * k * m < (Index{1} << 24) ? 1 : std::min<std::size_t>(static_cast<std::size_t>(worker_threads()), tiles.size());
  on_threads(static_cast<int>(workers), [&](int w) {
    const auto t = static_cast<std::size_t>(w);
    run(tiles.size() * t / workers, tiles.size() * (t + 1) / workers);
  });
  return Gp.topLeftCorner(k, k).selfadjointView<Eigen::Lower>();
}

// out[j] += the sum of v[j]'s lanes for j < N, in double.
template <int N>
__attribute__((always_inline)) inline void add_lane_sums(const FV* v, double* out) {
  int j = 0;
#if defined(__AVX__) && !defined(__AVX512F__)
  // eight at a time by a tree of horizontal adds (as first written — each accumulator converted to
  // double lanes and summed — the Krylov fit took 1.4× as long)
  for (; j + 8 <= N; j += 8) {
    __m256 t[4];
    for (int i = 0; i < 4; ++i) t[i] = _mm256_hadd_ps(__m256(v[j + 2 * i]), __m256(v[j + 2 * i + 1]));
    const __m256 u0 = _mm256_hadd_ps(t[0], t[1]), u1 = _mm256_hadd_ps(t[2], t[3]);
    const __m256 s8 = _mm256_add_ps(_mm256_permute2f128_ps(u0, u1, 0x20), _mm256_permute2f128_ps(u0, u1, 0x31));
    _mm256_storeu_pd(out + j, _mm256_add_pd(_mm256_loadu_pd(out + j), _mm256_cvtps_pd(_mm256_castps256_ps128(s8))));
    _mm256_storeu_pd(out + j + 4, _mm256_add_pd(_mm256_loadu_pd(out + j + 4), _mm256_cvtps_pd(_mm256_extractf128_ps(s8, 1))));
  }
  for (; j + 4 <= N; j += 4) {
    const __m256 u = _mm256_hadd_ps(_mm256_hadd_ps(__m256(v[j]), __m256(v[j + 1])), _mm256_hadd_ps(__m256(v[j + 2]), __m256(v[j + 3])));
    const __m128 s4 = _mm_add_ps(_mm256_castps256_ps128(u), _mm256_extractf128_ps(u, 1));
    _mm256_storeu_pd(out + j, _mm256_add_pd(_mm256_loadu_pd(out + j), _mm256_cvtps_pd(s4)));
  }
#endif
  for (; j < N; ++j) {
    double s = 0;
    for (int l = 0; l < kLanes; ++l) s += static_cast<double>(v[j][l]);
    out[j] += s;
  }
}

// Z(v, c) = Σ_i A(i, v) Q(i, c) for kLanczosColumns columns v of a packed panel (pack_centred:
// group g at A + g gs) against C <= kGramColumns columns of Q packed the same way (group g at
// Qp + g qs, column c at + c kGramRows), over the row groups [g0, g1) (at most kFlushGroups: 48
// terms per lane), into out (row-major kLanczosColumns × C): each product summed in float lanes,
// then in double. (Out of line, and the panel's vectors and Q's held in registers as in
// gram_tile.)
inline constexpr int kLanczosColumns = 3;
inline constexpr Index kFlushGroups = 16;
template <int C>
__attribute__((noinline)) void lanczos_z_tile(const float* A, Index gs, const float* Qp, Index qs, Index g0, Index g1,
                                              double* out) {
  constexpr int N = kLanczosColumns * C;
  static_assert(kLanczosColumns == 3 && C >= 1 && C <= kGramColumns);
  FV acc[N];
#pragma GCC unroll 24
  for (int j = 0; j < N; ++j) acc[j] = FV{};
  for (Index g = g0; g < g1; ++g)
#pragma GCC unroll 1
    for (int r = 0; r < 3; ++r) {  // (unrolled, GCC interleaved the three and spilled accumulators)
      FV a0, a1, a2;
      load(a0, A + g * gs + r * kLanes);
      load(a1, A + g * gs + kGramRows + r * kLanes);
      load(a2, A + g * gs + 2 * kGramRows + r * kLanes);
      pin(a0, a1, a2);
#pragma GCC unroll 8
      for (int c = 0; c < C; ++c) {
        FV q;
        load(q, Qp + g * qs + c * kGramRows + r * kLanes);
        pin(q);
        acc[c] += a0 * q;
        acc[C + c] += a1 * q;
        acc[2 * C + c] += a2 * q;
      }
    }
  for (int j = 0; j < N; ++j) out[j] = 0;
  add_lane_sums<N>(acc, out);
}

// f(std::integral_constant<int, n>{}) for 1 <= n <= kGramColumns: the width of a tile as a
// template argument, so a block's last columns get a tile of their own width (b = 10 on AVX-512,
// tiles of 8, spent 6/16 of the passes' multiply-adds on zero padding).
template <typename F>
void with_tile_width(Index n, F&& f) {
  [&]<int... I>(std::integer_sequence<int, I...>) {
    (void)((n == I + 1 && (f(std::integral_constant<int, I + 1>{}), true)) || ...);
  }(std::make_integer_sequence<int, kGramColumns>{});
}

// Block Krylov's passes over the centred patterns Xc = X − 1 meanᵀ of a row-major float k × m X
// (solve_krylov), each reading X once. Per panel of columns, centred and packed as for the Gram
// matrix and kept in cache between its two uses:
//   Z = Xcᵀ Q (m × b, in double) by lanczos_z_tile, and
//   W = Xc (s Z) (k × b, in double) — the next Lanczos block from the same read of X — by the
//   Gram matrix's tile, with s Z's rows as its broadcast side.
// One Lanczos step Z_j = Xcᵀ Q_j, W = Xc Z_j was two passes over X, three reads of it for b = 10
// (the product with X read it once per 6 columns of Z_j), each bound by L2: the skinny side was
// re-read from it for every two rows of X. Chunks of columns as for_chunks, their W added in chunk
// order: the result does not depend on the number of cores.
class LanczosPasses {
 public:
  // 240 columns, a multiple of the Z tile's 3 and the pack's 8. For 400 patterns the panel (392 KB)
  // stays in L2; for 2,000 (1.9 MB) in L3, as fast as the two passes (panels that fit L2 there, 48
  // columns, took 1.3× as long: each row's part too short to stream from memory). Beyond ~3,000
  // patterns the two passes are faster (5,000 × 5,000: 1.1×, 20,000 × 1,200: 1.3×).
  static constexpr Index kPanel = 240;
  static bool worth_it(Index k) { return k <= 3264; }  // a panel of at most 3 MB (136 groups of 24 rows)
  LanczosPasses(const float* X, Index ldx, Index k, Index m, const float* mean, Index b)
      : X_(X), ldx_(ldx), k_(k), m_(m), mean_(mean), groups_((k + kGramRows - 1) / kGramRows),
        bp_((b + kGramColumns - 1) / kGramColumns * kGramColumns),
        qp_(static_cast<std::size_t>(groups_ * bp_ * kGramRows)) {
    for (auto& c : chunk_) {
      c.panel.assign(static_cast<std::size_t>(groups_ * kGramRows * kPanel), 0.0f);
      c.v.assign(static_cast<std::size_t>(kPanel * bp_), 0.0f);
    }
  }
  // For cols <= b columns of Q (k × cols, column-major, ldq): Z = Xcᵀ Q into Z (m × cols,
  // column-major, ldz) and, if want_w, returns W = Xc (s Z).
  Eigen::MatrixXd run(Index cols, const double* Q, Index ldq, double* Z, Index ldz, double s, bool want_w) {
    constexpr Index R = kGramRows;
    for (Index g = 0; g < groups_; ++g)
      for (Index c = 0; c < bp_; ++c)
        for (Index r = 0; r < R; ++r) {
          const Index i = g * R + r;
          qp_[static_cast<std::size_t>((g * bp_ + c) * R + r)] = i < k_ && c < cols ? static_cast<float>(Q[c * ldq + i]) : 0.0f;
        }
    for_chunks(m_, [&](int c, Index b, Index e) { pass(chunk_[static_cast<std::size_t>(c)], b, e, cols, Z, ldz, s, want_w); });
    if (!want_w) return {};
    Eigen::MatrixXd W = chunk_[0].w;
    for (int c = 1; c < kChunks; ++c) W += chunk_[static_cast<std::size_t>(c)].w;
    return W.topLeftCorner(k_, cols);
  }

 private:
  struct Chunk {
    std::vector<float> panel, v;  // the packed panel; s Z's rows of it (w × bp, row-major)
    Eigen::MatrixXd w;            // this chunk's W (groups × 24 rows, bp columns)
  };
  void pass(Chunk& ch, Index b, Index e, Index cols, double* Z, Index ldz, double s, bool want_w) const {
    constexpr Index R = kGramRows, C = kGramColumns, T = kLanczosColumns;
    const Index gs = R * kPanel, ldw = groups_ * R;
    if (want_w) ch.w.setZero(ldw, bp_);
    double tile[T * C];
    for (Index p = b; p < e; p += kPanel) {
      const Index w = std::min(kPanel, e - p);
      pack_centred(X_, ldx_, k_, mean_, p, w, groups_, kPanel, ch.panel.data());
      // Z's sums in blocks of kFlushGroups row groups, each over all the panel's columns: the
      // block's part of Q (24 KB on AVX-512) stays in L1 instead of being read from L2 again for
      // every kLanczosColumns columns, which bound the tile by L2's bandwidth
      for (Index g0 = 0; g0 < groups_; g0 += kFlushGroups)
        for (Index v0 = 0; v0 < w; v0 += T)
          for (Index c0 = 0; c0 < cols; c0 += C)
            with_tile_width(std::min(C, cols - c0), [&](auto width) {
              constexpr int n = decltype(width)::value;
              lanczos_z_tile<n>(ch.panel.data() + v0 * R, gs, qp_.data() + c0 * R, bp_ * R, g0,
                                std::min(groups_, g0 + kFlushGroups), tile);
              for (Index t = 0; t < std::min(T, w - v0); ++t)
                for (Index c = 0; c < n; ++c) {
                  double& z = Z[(c0 + c) * ldz + p + v0 + t];
                  z = g0 == 0 ? tile[t * n + c] : z + tile[t * n + c];
                }
            });
      if (!want_w) continue;
      float* vr = ch.v.data();
      for (Index v = 0; v < w; ++v)
        for (Index c = 0; c < bp_; ++c)
          vr[v * bp_ + c] = c < cols ? static_cast<float>(s * Z[c * ldz + p + v]) : 0.0f;
      for (Index g = 0; g < groups_; ++g)
        for (Index c0 = 0; c0 < cols; c0 += C)
          with_tile_width(std::min(C, cols - c0), [&](auto width) {
            gram_tile<decltype(width)::value>(ch.panel.data() + g * gs, vr + c0, bp_, w, ch.w.data() + c0 * ldw + g * R, ldw);
          });
    }
  }
  const float* X_;
  Index ldx_, k_, m_;
  const float* mean_;
  Index groups_, bp_;
  std::vector<float> qp_;
  std::array<Chunk, kChunks> chunk_;
};
}  // namespace simd

template <typename RowMat>
constexpr bool kFloatRows = std::is_same_v<typename RowMat::Scalar, float> && bool(RowMat::IsRowMajor);
// the skinny side of the float kernels: column-major and contiguous
template <typename M>
constexpr bool kColumns = !bool(M::IsRowMajor) && int(M::InnerStrideAtCompileTime) == 1;

// (X − 1 mᵀ)(X − 1 mᵀ)ᵀ for a row-major k×m X. Float patterns: simd::centred_gram. Otherwise,
// each chunk of columns is centred panel by panel into a small reused buffer and added by a
// symmetric rank update (half the flops of a product), so the centred k×m copy — and its page
// faults — never exist.
template <typename RowMat, typename Vec>
Eigen::MatrixXd centred_gram(const RowMat& X, const Vec& mean) {
  if constexpr (kFloatRows<RowMat>) {
    return simd::centred_gram(X.data(), X.outerStride(), X.rows(), X.cols(), mean.data());
  } else {
    using T = typename RowMat::Scalar;
    using M = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>;
    constexpr Index kPanel = 256;
    std::vector<M> part(kChunks);
    for_chunks(X.cols(), [&](int c, Index b, Index e) {
      M& G = part[static_cast<std::size_t>(c)];
      G.setZero(X.rows(), X.rows());
      Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> P(X.rows(), kPanel);
      for (Index p = b; p < e; p += kPanel) {
        const Index w = std::min(kPanel, e - p);
        P.leftCols(w) = X.middleCols(p, w).rowwise() - mean.segment(p, w).transpose();
        G.template selfadjointView<Eigen::Lower>().rankUpdate(P.leftCols(w));
      }
    });
    Eigen::MatrixXd G = Eigen::MatrixXd::Zero(X.rows(), X.rows());
    for (const auto& p : part) G += p.template cast<double>();
    return G.template selfadjointView<Eigen::Lower>();
  }
}

// A B for A k×m (row-major), B m×l: Σ over chunks of m.
template <typename RowMat, typename M>
M times(const RowMat& A, const M& B) {
  std::vector<M> part(kChunks);
  for_chunks(A.cols(), [&](int c, Index b, Index e) {
    M& P = part[static_cast<std::size_t>(c)];
    if constexpr (kFloatRows<RowMat>) {
      static_assert(kColumns<M>);
      P.setZero(A.rows(), B.cols());
      simd::times_span(A.data(), A.outerStride(), A.rows(), B.data(), B.outerStride(), B.cols(), b, e, P.data(), P.outerStride());
    } else {
      P.noalias() = A.middleCols(b, e - b) * B.middleRows(b, e - b);
    }
  });
  M out = part[0];
  for (int c = 1; c < kChunks; ++c) out += part[static_cast<std::size_t>(c)];
  return out;
}

// Aᵀ Y for A k×m (row-major), Y k×l: chunks of the m result rows. (For double, as (Yᵀ A_c)ᵀ:
// Eigen runs Aᵀ Y on a row-major A about 5× slower than that.)
template <typename RowMat, typename M>
M times_t(const RowMat& A, const M& Y) {
  M out(A.cols(), Y.cols());
  if constexpr (kFloatRows<RowMat>) {
    static_assert(kColumns<M>);
    const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Yr = Y;
    const Index l = Y.cols(), ldo = out.outerStride();
    for_chunks(A.cols(), [&](int, Index b, Index e) {
      const float* p = nullptr;
      Index ldp = 0;
      simd::times_t_spans(
          A.data(), A.outerStride(), A.rows(), Yr.data(), l, b, e, A.rows(),
          [&](const float* panel, Index ld, Index) { p = panel, ldp = ld; },
          [&](Index s, Index w) {
            for (Index c = 0; c < l; ++c)
              if (p) std::copy(p + c * ldp, p + c * ldp + w, out.data() + c * ldo + s);
              else std::fill_n(out.data() + c * ldo + s, w, 0.0f);  // no rows: Xᵀ Y = 0
          });
    });
  } else {
    for_chunks(A.cols(), [&](int, Index b, Index e) {
      const M t = Y.transpose() * A.middleCols(b, e - b);
      out.middleRows(b, e - b) = t.transpose();
    });
  }
  return out;
}

// Aᵀ Y visited span by span of its rows, in double: use(chunk, s, S) gets rows [s, s + S.rows())
// of Aᵀ Y as a w × l matrix it may change. For a float A each span is summed in float over blocks
// of kRows patterns (its rounding grows with √kRows, not √k) and the blocks are added in double:
// the Rayleigh–Ritz step's precision bounds the eigenvectors' (the range finder's can stay in
// float; measured at 2000 × 76,800 with block Krylov, q = 5: 2.7e-6 rad in float, 8.4e-7 so). The
// m × l product itself is never stored (at 76,800 × 60 doubles, 37 MB of fresh pages: ~9,000 page
// faults at ~10 µs each on this VM).
template <typename RowMat, typename M, typename Use>
void times_t_spans(const RowMat& A, const M& Y, Use&& use) {
  if constexpr (!kFloatRows<RowMat>) {
    for_chunks(A.cols(), [&](int c, Index b, Index e) {
      Eigen::MatrixXd S = (Y.transpose() * A.middleCols(b, e - b)).transpose().template cast<double>();
      use(c, b, S);
    });
  } else {
    static_assert(kColumns<M>);
    constexpr Index kRows = 64;
    const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Yr = Y;
    const Index l = Y.cols();
    for_chunks(A.cols(), [&](int c, Index b, Index e) {
      Eigen::MatrixXd acc;
      simd::times_t_spans(
          A.data(), A.outerStride(), A.rows(), Yr.data(), l, b, e, kRows,
          [&](const float* p, Index ldp, Index w) {
            if (acc.rows() != w) acc.setZero(w, l);
            for (Index j = 0; j < l; ++j) {
              double* a = acc.col(j).data();
              const float* q = p + j * ldp;
              for (Index i = 0; i < w; ++i) a[i] += static_cast<double>(q[i]);
            }
          },
          [&](Index s, Index w) {
            if (acc.rows() != w) acc.setZero(w, l);  // (no rows at all: zeros)
            use(c, s, acc);
            acc.setZero();
          });
    });
  }
}

// Xcᵀ Y = Xᵀ Y − m (1ᵀ Y) for the implicitly centred patterns, m × l, summed in double as above,
// into out (m × l).
template <typename RowMat, typename M>
void centred_times_t(const RowMat& X, const Eigen::VectorXd& mean, const M& Y, Eigen::Ref<Eigen::MatrixXd> out) {
  const Eigen::RowVectorXd ysum = Y.template cast<double>().colwise().sum();
  times_t_spans(X, Y, [&](int, Index s, Eigen::MatrixXd& S) {
    out.middleRows(s, S.rows()) = S - mean.segment(s, S.rows()) * ysum;
  });
}
template <typename RowMat, typename M>
Eigen::MatrixXd centred_times_t(const RowMat& X, const Eigen::VectorXd& mean, const M& Y) {
  Eigen::MatrixXd out(X.cols(), Y.cols());
  centred_times_t(X, mean, Y, out);
  return out;
}

// Mean, total variance (trace of the covariance) and finiteness of the rows of X in one
// threaded pass over chunks of columns, accumulated in double.
struct ColumnStats {
  Eigen::VectorXd mean;
  double total_variance = 0;
  bool finite = true;
};
template <typename RowMat>
ColumnStats column_stats(const RowMat& X) {
  const Index k = X.rows();
  Eigen::VectorXd sum = Eigen::VectorXd::Zero(X.cols());
  std::vector<double> sq(kChunks, 0.0);
  for_chunks(X.cols(), [&](int c, Index b, Index e) {
    // eight rows per sweep of the chunk's sums (one sweep per row was bound by their loads and
    // stores: ~90 ms of a 2000 × 76,800 fit in a profile), squares summed per column so that the
    // loop vectorises
    constexpr Index R = 8;
    double* sm = sum.data();
    Eigen::VectorXd q = Eigen::VectorXd::Zero(e - b);
    double* qm = q.data();
    for (Index i = 0; i < k; i += R) {
      const Index h = std::min(R, k - i);
      const typename RowMat::Scalar* x[R];
      for (Index r = 0; r < h; ++r) x[r] = X.row(i + r).data();
      if (h == R) {
        for (Index j = b; j < e; ++j) {
          double s = 0, t = 0;
          for (Index r = 0; r < R; ++r) {
            const double v = static_cast<double>(x[r][j]);
            s += v;
            t += v * v;
          }
          sm[j] += s;
          qm[j - b] += t;
        }
      } else {
        for (Index r = 0; r < h; ++r)
          for (Index j = b; j < e; ++j) {
            const double v = static_cast<double>(x[r][j]);
            sm[j] += v;
            qm[j - b] += v * v;
          }
      }
    }
    sq[static_cast<std::size_t>(c)] = q.sum();
  });
  ColumnStats st;
  st.mean = sum / static_cast<double>(k);
  double q = 0;
  for (double v : sq) q += v;
  st.total_variance = (q - static_cast<double>(k) * st.mean.squaredNorm()) / static_cast<double>(k - 1);
  st.finite = std::isfinite(q) && sum.allFinite();  // NaN and Inf propagate into the sums
  return st;
}

inline void check_finite_rows(bool ok) {
  if (!ok) throw NumericalError("eigenspace: the patterns contain NaN or Inf");
}

}  // namespace eigenskill::detail
