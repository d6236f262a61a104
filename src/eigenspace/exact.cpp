// The exact solvers (§3.1 step 4): an eigendecomposition of the small symmetric matrix — the
// covariance (m×m) when m <= k, else the Gram/snapshot matrix (k×k), whose eigenvectors v_i give
// a_i = Xcᵀ v_i / sqrt(μ_i) (Sirovich 1987). `exact` decomposes it by the symmetric QR iteration
// (symmetric_eigen.hpp), `jacobi` with the cyclic Jacobi method the paper names (ref. 2).
#include <Eigen/Eigenvalues>
#include <Eigen/Jacobi>

#include "../util/symmetric_eigen.hpp"
#include "kernels.hpp"
#include "solvers.hpp"

namespace eigenskill::detail {
namespace {

// Eigenvalues of a symmetric matrix, ascending, and eigenvectors (at least those of the n largest:
// the last columns).
struct Decomposition {
  Eigen::VectorXd values;
  Eigen::MatrixXd vectors;
  Termination termination = Termination::converged;
  std::string message;
};

// All eigenvalues and the n eigenvectors of the largest (symmetric_eigen.hpp: the others are never
// formed, which was most of Eigen's SelfAdjointEigenSolver's time).
Decomposition self_adjoint(const Eigen::MatrixXd& S, Index n) {
  SymmetricEigen r = symmetric_eigen(S, n);
  if (!r.converged)
    throw NumericalError("eigenspace: the eigen solver did not converge on the " + std::to_string(S.rows()) + "x" +
                         std::to_string(S.rows()) + " matrix (non-finite patterns?)");
  return {std::move(r.values), std::move(r.vectors), Termination::converged,
          "symmetric QR: all eigenvalues of the " + std::to_string(S.rows()) + "x" + std::to_string(S.rows()) +
              " matrix, the eigenvectors of the " + std::to_string(n) + " largest"};
}

// Cyclic Jacobi (Golub & Van Loan, Alg. 8.5.3): rotate away each off-diagonal entry in turn until
// the off-diagonal mass is at rounding level. All eigenpairs; O(s³) per sweep.
Decomposition cyclic_jacobi(Eigen::MatrixXd A, int max_sweeps) {
  const Index s = A.rows();
  Eigen::MatrixXd V = Eigen::MatrixXd::Identity(s, s);
  const double scale = std::max(A.norm(), 1e-300);
  int sweep = 0;
  double off = 0;
  for (; sweep < max_sweeps; ++sweep) {
    off = std::sqrt(std::max(A.squaredNorm() - A.diagonal().squaredNorm(), 0.0));
    if (off <= 1e-15 * scale) break;
    for (Index p = 0; p < s - 1; ++p)
      for (Index q = p + 1; q < s; ++q) {
        if (std::abs(A(p, q)) <= 1e-300) continue;
        Eigen::JacobiRotation<double> J;
        J.makeJacobi(A, p, q);  // zeroes A(p, q) of the 2×2 symmetric block
        A.applyOnTheLeft(p, q, J.adjoint());
        A.applyOnTheRight(p, q, J);
        V.applyOnTheRight(p, q, J);
      }
  }
  Decomposition d;
  std::vector<Index> order(static_cast<std::size_t>(s));
  for (Index i = 0; i < s; ++i) order[static_cast<std::size_t>(i)] = i;
  std::stable_sort(order.begin(), order.end(), [&](Index a, Index b) { return A(a, a) < A(b, b); });
  d.values.resize(s);
  d.vectors.resize(s, s);
  for (Index i = 0; i < s; ++i) {
    d.values[i] = A(order[static_cast<std::size_t>(i)], order[static_cast<std::size_t>(i)]);
    d.vectors.col(i) = V.col(order[static_cast<std::size_t>(i)]);
  }
  d.termination = sweep < max_sweeps ? Termination::converged : Termination::iteration_limit;
  d.message = "cyclic Jacobi: " + std::to_string(sweep) + " sweeps on the " + std::to_string(s) + "x" +
              std::to_string(s) + " matrix" +
              (sweep < max_sweeps ? "" : ", off-diagonal norm " + std::to_string(off / scale) + " of the matrix's");
  return d;
}

// The Gram / snapshot path for X's centred k×k Gram matrix G: a_i = Xcᵀ v_i / sqrt(μ_i).
template <typename T, typename Decompose>
SolverOutput<T> from_gram(const Eigen::Ref<const RowMat<T>>& X, const Eigen::VectorXd& mean, const Eigen::MatrixXd& G,
                          const EigenspaceOptions& o, const std::string& name, Decompose decompose) {
  const Index k = X.rows(), n = o.components;
  const Decomposition d = decompose(G);
  const Eigen::MatrixXd V = d.vectors.rightCols(n).rowwise().reverse();
  const Eigen::VectorXd mu = d.values.tail(n).reverse().cwiseMax(0.0);
  // Xcᵀ V, summed in double
  Eigen::MatrixXd A = centred_times_t(X, mean, Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>(V.template cast<T>()));
  for (Index j = 0; j < n; ++j)
    if (mu[j] > 0) A.col(j) /= std::sqrt(mu[j]);
  SolverOutput<T> out;
  out.vectors = A.cast<T>();
  orthonormalise(out.vectors);
  // The Gram matrix of k centred patterns has rank <= k−1: its smallest eigenvalue is rounding.
  out.spectrum = d.values.reverse().head(k - 1).cwiseMax(0.0) / static_cast<double>(k - 1);
  out.values = out.spectrum.head(n);
  out.summary = {name, d.termination, d.message, 2};
  return out;
}

template <typename T, typename Decompose>
SolverOutput<T> via_small_matrix(const Eigen::Ref<const RowMat<T>>& X, const Eigen::VectorXd& mean,
                                 const EigenspaceOptions& o, const std::string& name, Decompose decompose) {
  const Index k = X.rows(), m = X.cols(), n = o.components;
  const Eigen::Matrix<T, Eigen::Dynamic, 1> mean_t = mean.cast<T>();
  if (m > k) return from_gram<T>(X, mean, centred_gram(X, mean_t), o, name, decompose);
  // covariance m×m
  const RowMat<T> Xc = X.rowwise() - mean_t.transpose();
  const Decomposition d = decompose((Xc.transpose() * Xc).template cast<double>().eval());
  SolverOutput<T> out;
  out.vectors = d.vectors.rightCols(n).rowwise().reverse().template cast<T>();
  out.spectrum = d.values.reverse().cwiseMax(0.0) / static_cast<double>(k - 1);
  out.values = out.spectrum.head(n);
  out.summary = {name, d.termination, d.message, 1};
  return out;
}
}  // namespace

template <typename T>
SolverOutput<T> solve_exact(const Eigen::Ref<const RowMat<T>>& X, const Eigen::VectorXd& mean, const EigenspaceOptions& o) {
  return via_small_matrix<T>(X, mean, o, "exact", [&](const Eigen::MatrixXd& S) { return self_adjoint(S, o.components); });
}

template <typename T>
SolverOutput<T> solve_exact_gram(const Eigen::Ref<const RowMat<T>>& X, const Eigen::VectorXd& mean, const Eigen::MatrixXd& G,
                                 const EigenspaceOptions& o) {
  return from_gram<T>(X, mean, G, o, "exact", [&](const Eigen::MatrixXd& S) { return self_adjoint(S, o.components); });
}

template <typename T>
SolverOutput<T> solve_jacobi(const Eigen::Ref<const RowMat<T>>& X, const Eigen::VectorXd& mean, const EigenspaceOptions& o) {
  return via_small_matrix<T>(X, mean, o, "jacobi",
                             [&](const Eigen::MatrixXd& S) { return cyclic_jacobi(S, o.jacobi_sweeps); });
}

template SolverOutput<float> solve_exact(const Eigen::Ref<const RowMat<float>>&, const Eigen::VectorXd&, const EigenspaceOptions&);
template SolverOutput<double> solve_exact(const Eigen::Ref<const RowMat<double>>&, const Eigen::VectorXd&, const EigenspaceOptions&);
template SolverOutput<float> solve_exact_gram(const Eigen::Ref<const RowMat<float>>&, const Eigen::VectorXd&,
                                              const Eigen::MatrixXd&, const EigenspaceOptions&);
template SolverOutput<double> solve_exact_gram(const Eigen::Ref<const RowMat<double>>&, const Eigen::VectorXd&,
                                               const Eigen::MatrixXd&, const EigenspaceOptions&);
template SolverOutput<float> solve_jacobi(const Eigen::Ref<const RowMat<float>>&, const Eigen::VectorXd&, const EigenspaceOptions&);
template SolverOutput<double> solve_jacobi(const Eigen::Ref<const RowMat<double>>&, const Eigen::VectorXd&, const EigenspaceOptions&);

}  // namespace eigenskill::detail
