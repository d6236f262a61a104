// Internal to the eigenspace module: the dense kernels the solvers share — Gaussian test
// matrices, orthonormalisation, and the large products over the k × m pattern matrix, split into
// a fixed number of chunks that run on separate threads.
#pragma once

#include <Eigen/Core>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <random>
#include <thread>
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

// A B for A k×m (row-major), B m×l: Σ over chunks of m.
template <typename RowMat, typename M>
M times(const RowMat& A, const M& B) {
  std::vector<M> part(kChunks);
  for_chunks(A.cols(), [&](int c, Index b, Index e) {
    part[static_cast<std::size_t>(c)].noalias() = A.middleCols(b, e - b) * B.middleRows(b, e - b);
  });
  M out = part[0];
  for (int c = 1; c < kChunks; ++c) out += part[static_cast<std::size_t>(c)];
  return out;
}

// Aᵀ Y for A k×m (row-major), Y k×l: chunks of the m result rows, each as (Yᵀ A_c)ᵀ — Eigen
// runs Aᵀ Y on a row-major A about 5× slower than this (measured: 600 vs 130 ms at 2000×76800).
template <typename RowMat, typename M>
M times_t(const RowMat& A, const M& Y) {
  M out(A.cols(), Y.cols());
  for_chunks(A.cols(), [&](int, Index b, Index e) {
    const M t = Y.transpose() * A.middleCols(b, e - b);
    out.middleRows(b, e - b) = t.transpose();
  });
  return out;
}

// Aᵀ Y for a float A, accumulated in double across blocks of kRows rows: each block's product is
// a float GEMM (its rounding grows with √kRows, not √k), the blocks are added in double. The
// Rayleigh–Ritz step's precision bounds the eigenvectors' (the range finder's can stay in float);
// measured at 2000 × 76,800 with block Krylov, q = 4: 3.3e-6 → 2.6e-6 rad; q = 5 then reaches 7.5e-7.
template <typename RowMat, typename M>
Eigen::MatrixXd times_t_blocked(const RowMat& A, const M& Y) {
  constexpr Index kRows = 64;
  Eigen::MatrixXd out(A.cols(), Y.cols());
  for_chunks(A.cols(), [&](int, Index b, Index e) {
    Eigen::MatrixXd acc = Eigen::MatrixXd::Zero(Y.cols(), e - b);
    M part;
    for (Index r = 0; r < A.rows(); r += kRows) {
      const Index h = std::min(kRows, A.rows() - r);
      part.noalias() = Y.middleRows(r, h).transpose() * A.block(r, b, h, e - b);
      acc += part.template cast<double>();
    }
    out.middleRows(b, e - b) = acc.transpose();
  });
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
    auto seg = sum.segment(b, e - b);
    double q = 0;
    for (Index i = 0; i < k; ++i) {
      seg += X.row(i).segment(b, e - b).transpose().template cast<double>();
      q += X.row(i).segment(b, e - b).template cast<double>().squaredNorm();
    }
    sq[static_cast<std::size_t>(c)] = q;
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
