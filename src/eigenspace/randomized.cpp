// The randomized solvers: Halko, Martinsson & Tropp (2011), Alg. 4.4 (randomized range finder
// with q power iterations) and Alg. 5.1 (Rayleigh–Ritz), and block Krylov (Musco & Musco 2015),
// on the implicitly centred patterns Xc = X − 1 mᵀ, so no centred copy of X and no covariance
// matrix is ever formed.
#include <Eigen/Eigenvalues>

#include "kernels.hpp"
#include "solvers.hpp"

namespace eigenskill::detail {

namespace {
// Products with the implicitly centred patterns Xc = X − 1 mᵀ.
template <typename T>
struct Centred {
  using Matrix = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>;
  const Eigen::Ref<const RowMat<T>>& X;
  Eigen::Matrix<T, Eigen::Dynamic, 1> mean;
  Matrix times(const Matrix& Q) const {  // Xc Q, k×l
    Matrix Y = detail::times(X, Q);
    Y.rowwise() -= mean.transpose() * Q;
    return Y;
  }
  Matrix times_t(const Matrix& Y) const {  // Xcᵀ Y, m×l
    Matrix Z = detail::times_t(X, Y);
    const Eigen::Matrix<T, 1, Eigen::Dynamic> ysum = Y.colwise().sum();  // evaluated once, not per row of Z
    Z.noalias() -= mean * ysum;
    return Z;
  }
};

// Rayleigh–Ritz on the orthonormal k×l basis Q of (most of) Xc's range (HMT Alg. 5.1): the right
// singular vectors of B = Qᵀ Xc through the small l×l problem B Bᵀ = U Σ² Uᵀ, then the
// eigenvectors Xcᵀ (Q U) Σ⁻¹. Two passes over X, both summed in double (times_t_spans): the first
// adds B Bᵀ span by span, the second makes the n eigenvectors, so B itself (m × l) is never stored.
template <typename T>
SolverOutput<T> rayleigh_ritz(const Centred<T>& xc, const typename Centred<T>::Matrix& Q, Index n, Index k) {
  const Index l = Q.cols();
  const Eigen::VectorXd mean = xc.mean.template cast<double>();
  const Eigen::RowVectorXd qsum = Q.template cast<double>().colwise().sum();  // Xcᵀ Q = Xᵀ Q − m (1ᵀ Q)
  std::vector<Eigen::MatrixXd> part(kChunks, Eigen::MatrixXd::Zero(l, l));
  times_t_spans(xc.X, Q, [&](int c, Index s, Eigen::MatrixXd& S) {
    S.noalias() -= mean.segment(s, S.rows()) * qsum;
    part[static_cast<std::size_t>(c)].noalias() += S.transpose() * S;
  });
  Eigen::MatrixXd BBt = part[0];
  for (int c = 1; c < kChunks; ++c) BBt += part[static_cast<std::size_t>(c)];
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(BBt);
  if (es.info() != Eigen::Success) throw NumericalError("eigenspace: the Rayleigh–Ritz eigen solver did not converge");
  const Eigen::VectorXd s2 = es.eigenvalues().reverse().cwiseMax(0.0);
  const Eigen::MatrixXd U = es.eigenvectors().rightCols(n).rowwise().reverse();
  const typename Centred<T>::Matrix W = (Q.template cast<double>() * U).template cast<T>();  // unit columns
  Eigen::MatrixXd A = centred_times_t(xc.X, mean, W);
  for (Index j = 0; j < n; ++j)
    if (s2[j] > 0) A.col(j) /= std::sqrt(s2[j]);  // in double: W's columns stay of unit norm whatever the scale
  SolverOutput<T> out;
  out.vectors = A.cast<T>();
  orthonormalise(out.vectors);
  out.spectrum = s2 / static_cast<double>(k - 1);
  out.values = out.spectrum.head(n);
  return out;
}
}  // namespace

template <typename T>
SolverOutput<T> solve_randomized(const Eigen::Ref<const RowMat<T>>& X, const Eigen::VectorXd& mean,
                                 const EigenspaceOptions& o) {
  using Matrix = typename Centred<T>::Matrix;
  const Index k = X.rows(), m = X.cols(), n = o.components;
  const Index l = std::min<Index>(n + o.oversampling, std::min(k, m));
  const Centred<T> xc{X, mean.cast<T>()};
  std::mt19937_64 rng(o.seed);
  const Matrix omega = gaussian<Matrix>(m, l, rng);
  Matrix Qk = orth(xc.times(omega));
  for (int it = 0; it < o.power_iterations; ++it) Qk = orth(xc.times(orth(xc.times_t(Qk))));
  SolverOutput<T> out = rayleigh_ritz(xc, Qk, n, k);
  out.summary = {"randomized", Termination::completed,
                 "range finder with " + std::to_string(l) + " vectors, " + std::to_string(o.power_iterations) +
                     " power iterations",
                 2 * o.power_iterations + 2};
  return out;
}

// Block Krylov (Musco & Musco 2015, Alg. 2): the Rayleigh–Ritz basis is the whole Krylov space
// [Xc Ω, (Xc Xcᵀ) Xc Ω, …, (Xc Xcᵀ)^q Xc Ω] of q + 1 blocks of b = n + 2 vectors, not only its last
// block: the power iterations' earlier blocks are kept instead of thrown away, so a few narrow
// passes reach the accuracy that power iteration needs many wide ones for. Each block is
// orthonormalised as it is made (the span is unchanged, the numbers stay bounded).
template <typename T>
SolverOutput<T> solve_krylov(const Eigen::Ref<const RowMat<T>>& X, const Eigen::VectorXd& mean, const EigenspaceOptions& o) {
  using Matrix = typename Centred<T>::Matrix;
  const Index k = X.rows(), m = X.cols(), n = o.components, r = std::min(k, m);
  const Index b = std::min<Index>(n + 2, r);
  const int q = static_cast<int>(std::min<Index>(o.krylov_iterations, std::max<Index>(r / b - 1, 0)));
  const Centred<T> xc{X, mean.cast<T>()};
  std::mt19937_64 rng(o.seed);
  Matrix block = orth(xc.times(gaussian<Matrix>(m, b, rng)));
  Matrix K(k, b * (q + 1));
  K.leftCols(b) = block;
  for (int it = 1; it <= q; ++it) {
    block = orth(xc.times(orth(xc.times_t(block))));
    K.middleCols(it * b, b) = block;
  }
  SolverOutput<T> out = rayleigh_ritz(xc, orth(K), n, k);
  out.summary = {"krylov", Termination::completed,
                 "block Krylov space of " + std::to_string(q + 1) + " blocks of " + std::to_string(b) + " vectors",
                 2 * q + 2};
  return out;
}

template SolverOutput<float> solve_randomized(const Eigen::Ref<const RowMat<float>>&, const Eigen::VectorXd&,
                                              const EigenspaceOptions&);
template SolverOutput<double> solve_randomized(const Eigen::Ref<const RowMat<double>>&, const Eigen::VectorXd&,
                                               const EigenspaceOptions&);
template SolverOutput<float> solve_krylov(const Eigen::Ref<const RowMat<float>>&, const Eigen::VectorXd&,
                                          const EigenspaceOptions&);
template SolverOutput<double> solve_krylov(const Eigen::Ref<const RowMat<double>>&, const Eigen::VectorXd&,
                                           const EigenspaceOptions&);

}  // namespace eigenskill::detail
