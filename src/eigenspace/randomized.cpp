// The randomized solver: Halko, Martinsson & Tropp (2011), Alg. 4.4 (randomized range finder
// with q power iterations) and Alg. 5.1 (Rayleigh–Ritz), on the implicitly centred patterns
// Xc = X − 1 mᵀ, so no centred copy of X and no covariance matrix is ever formed.
#include <Eigen/Eigenvalues>

#include "kernels.hpp"
#include "solvers.hpp"

namespace eigenskill::detail {

template <typename T>
SolverOutput<T> solve_randomized(const Eigen::Ref<const RowMat<T>>& X, const Eigen::VectorXd& mean,
                                 const EigenspaceOptions& o) {
  using Matrix = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>;
  const Index k = X.rows(), m = X.cols(), n = o.components;
  const Index l = std::min<Index>(n + o.oversampling, std::min(k, m));
  const Eigen::Matrix<T, Eigen::Dynamic, 1> mean_t = mean.cast<T>();
  const Eigen::Matrix<T, 1, Eigen::Dynamic> mean_row = mean_t.transpose();
  std::mt19937_64 rng(o.seed);
  const Matrix omega = gaussian<Matrix>(m, l, rng);
  auto Xc_times = [&](const Matrix& Q) -> Matrix {  // Xc Q, k×l
    Matrix Y = times(X, Q);
    Y.rowwise() -= mean_row * Q;
    return Y;
  };
  auto Xct_times = [&](const Matrix& Y) -> Matrix {  // Xcᵀ Y, m×l
    Matrix Z = times_t(X, Y);
    Z -= mean_t * Y.colwise().sum();
    return Z;
  };
  Matrix Qk = orth(Xc_times(omega));
  for (int it = 0; it < o.power_iterations; ++it) Qk = orth(Xc_times(orth(Xct_times(Qk))));
  // B = Qkᵀ Xc = (Xcᵀ Qk)ᵀ; its right singular vectors via the small l×l problem B Bᵀ.
  const Eigen::MatrixXd Bt = Xct_times(Qk).template cast<double>();  // m×l
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Bt.transpose() * Bt);
  if (es.info() != Eigen::Success) throw NumericalError("eigenspace: the Rayleigh–Ritz eigen solver did not converge");
  const Eigen::VectorXd s2 = es.eigenvalues().reverse().cwiseMax(0.0);
  const Eigen::MatrixXd U = es.eigenvectors().rightCols(n).rowwise().reverse();
  Eigen::MatrixXd A = Bt * U;
  for (Index j = 0; j < n; ++j)
    if (s2[j] > 0) A.col(j) /= std::sqrt(s2[j]);
  SolverOutput<T> out;
  out.vectors = A.cast<T>();
  orthonormalise(out.vectors);
  out.spectrum = s2 / static_cast<double>(k - 1);
  out.values = out.spectrum.head(n);
  out.summary = {"randomized", Termination::completed,
                 "range finder with " + std::to_string(l) + " vectors, " + std::to_string(o.power_iterations) +
                     " power iterations",
                 2 * o.power_iterations + 2};
  return out;
}

template SolverOutput<float> solve_randomized(const Eigen::Ref<const RowMat<float>>&, const Eigen::VectorXd&,
                                              const EigenspaceOptions&);
template SolverOutput<double> solve_randomized(const Eigen::Ref<const RowMat<double>>&, const Eigen::VectorXd&,
                                               const EigenspaceOptions&);

}  // namespace eigenskill::detail
