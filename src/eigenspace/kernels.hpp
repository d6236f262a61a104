// Internal to the eigenspace module: the dense kernels the solvers share — Gaussian test
// matrices, orthonormalisation, and the large products over the k × m pattern matrix, split into
// a fixed number of chunks that run on separate threads.
#pragma once

#include <Eigen/Core>
#include <Eigen/QR>
#include <algorithm>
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
template <typename M>
void orthonormalise(M& A) {
  Eigen::MatrixXd D = A.template cast<double>();
  for (Index j = 0; j < D.cols(); ++j) {
    for (Index i = 0; i < j; ++i) D.col(j) -= D.col(i).dot(D.col(j)) * D.col(i);
    const double nrm = D.col(j).norm();
    if (nrm > 0) D.col(j) /= nrm;
  }
  A = D.cast<typename M::Scalar>();
}

// Runs f(chunk, begin, end) over kChunks fixed chunks of [0, m) on up to kChunks threads; partial
// sums are added in chunk order by the callers, so results do not depend on the number of cores.
// (Eigen's own OpenMP products were slower than one thread for these skinny shapes on 2 cores.)
constexpr int kChunks = 4;
template <typename F>
void for_chunks(Index m, F&& f) {
  const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
  const int workers = static_cast<int>(std::min<unsigned>(hw, kChunks));
  auto run = [&](int w) {
    for (int c = w; c < kChunks; c += workers) f(c, m * c / kChunks, m * (c + 1) / kChunks);
  };
  if (workers == 1 || m < 4096) {
    for (int w = 0; w < workers; ++w) run(w);
    return;
  }
  std::vector<std::thread> pool;
  for (int w = 1; w < workers; ++w) pool.emplace_back(run, w);
  run(0);
  for (auto& t : pool) t.join();
}

// (X − 1 mᵀ)(X − 1 mᵀ)ᵀ for a row-major k×m X: each chunk of columns is centred panel by panel
// into a small reused buffer and added by a symmetric rank update (half the flops of a product),
// so the centred k×m copy — and its page faults — never exist.
template <typename RowMat, typename Vec>
Eigen::MatrixXd centred_gram(const RowMat& X, const Vec& mean) {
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
}  // namespace simd

template <typename RowMat>
constexpr bool kFloatRows = std::is_same_v<typename RowMat::Scalar, float> && bool(RowMat::IsRowMajor);
// the skinny side of the float kernels: column-major and contiguous
template <typename M>
constexpr bool kColumns = !bool(M::IsRowMajor) && int(M::InnerStrideAtCompileTime) == 1;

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
  if (!ok) throw Error("eigenspace: the patterns contain NaN or Inf");
}

}  // namespace eigenskill::detail
