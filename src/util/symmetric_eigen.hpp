// Internal: the eigenvalues of a symmetric matrix with only the eigenvector data a caller uses —
// the eigenvectors of the largest eigenvalues and/or the projections Uᵀ W — without forming all
// of U. Householder tridiagonalisation S = Q T Qᵀ, then the implicit symmetric QR iteration on T
// (Wilkinson shift, Golub & Van Loan Alg. 8.3.3). Its Givens rotations (T = Z Λ Zᵀ, Z their
// product) are applied to Qᵀ W as they are made, and kept to build the wanted columns of Z
// afterwards: O(1) per rotation and wanted vector, where accumulating all of Z (Eigen's
// SelfAdjointEigenSolver) costs O(n) per rotation — most of its time on the 320–400 square
// matrices of training. (Many vectors of a large matrix: Z is accumulated as Eigen does.)
#pragma once

#include <Eigen/Core>

namespace eigenskill::detail {

struct SymmetricEigen {
  Eigen::VectorXd values;     // all n eigenvalues, ascending
  Eigen::MatrixXd vectors;    // the eigenvectors of the `top` largest, ascending (U's last columns)
  Eigen::MatrixXd projected;  // Uᵀ W, its rows in the order of `values`
  bool converged = false;
};

// S symmetric (its lower triangle is read), top ≤ n, W n × c (c may be 0).
SymmetricEigen symmetric_eigen(const Eigen::MatrixXd& S, Eigen::Index top, const Eigen::MatrixXd& W = {});

}  // namespace eigenskill::detail
