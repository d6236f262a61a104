// Internal to the eigenspace module: one function per solver (see eigenskill/eigenspace.hpp).
// Each returns orthonormal eigenvectors in descending order of their eigenvalues; the caller
// applies the sign convention and builds the projection basis.
#pragma once

#include <Eigen/Core>

#include "eigenskill/eigenspace.hpp"

namespace eigenskill::detail {

template <typename T>
using RowMat = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

template <typename T>
struct SolverOutput {
  Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic> vectors;  // m × n
  Eigen::VectorXd values;    // n covariance eigenvalues (÷ k−1), descending
  Eigen::VectorXd spectrum;  // every eigenvalue the solver found, descending (>= n)
  EigenspaceSummary summary;
};

// X: k × m patterns; mean: their column mean.
template <typename T>
SolverOutput<T> solve_exact(const Eigen::Ref<const RowMat<T>>& X, const Eigen::VectorXd& mean, const EigenspaceOptions& o);
// The exact solver's Gram path on G, X's centred Gram matrix (m > k).
template <typename T>
SolverOutput<T> solve_exact_gram(const Eigen::Ref<const RowMat<T>>& X, const Eigen::VectorXd& mean, const Eigen::MatrixXd& G,
                                 const EigenspaceOptions& o);
template <typename T>
SolverOutput<T> solve_jacobi(const Eigen::Ref<const RowMat<T>>& X, const Eigen::VectorXd& mean, const EigenspaceOptions& o);
template <typename T>
SolverOutput<T> solve_randomized(const Eigen::Ref<const RowMat<T>>& X, const Eigen::VectorXd& mean,
                                 const EigenspaceOptions& o);
template <typename T>
SolverOutput<T> solve_krylov(const Eigen::Ref<const RowMat<T>>& X, const Eigen::VectorXd& mean, double total_variance,
                             const EigenspaceOptions& o);
template <typename T>
SolverOutput<T> solve_gha(const Eigen::Ref<const RowMat<T>>& X, const Eigen::VectorXd& mean, const EigenspaceOptions& o);

}  // namespace eigenskill::detail
