// The streaming solver: block power iteration over patterns read batch by batch (data larger
// than memory). Each pass computes Z = Σ x (xᵀ Q) and, on the first pass, the mean and Σ‖x‖²;
// centring afterwards: Σ (x−m)(x−m)ᵀ Q = Σ x xᵀ Q − k m (mᵀ Q). Memory O(m·(n+p) + batch·m).
#include <Eigen/Eigenvalues>

#include "eigenskill/eigenspace.hpp"
#include "kernels.hpp"

namespace eigenskill {
using detail::Index;

template <typename T>
BasicEigenspace<T> BasicEigenspace<T>::fit_stream(PatternStream<T>& src, const EigenspaceOptions& opt, Index batch_rows) {
  if (auto bad = opt.check()) throw *bad;
  if (batch_rows < 1) throw OptionError("fit_stream.batch_rows", "must be >= 1");
  const Index m = src.dim(), n = opt.components;
  const Index l = std::min<Index>(n + opt.oversampling, m);
  RowMatrix batch(batch_rows, m);
  std::mt19937_64 rng(opt.seed);
  Eigen::MatrixXd Q = detail::gaussian<Eigen::MatrixXd>(m, l, rng);
  Eigen::VectorXd mean = Eigen::VectorXd::Zero(m);
  Eigen::MatrixXd Z(m, l);
  Index k = 0;
  double sumsq = 0;
  auto pass = [&](bool first) {
    src.rewind();
    Z.setZero();
    const Matrix Qt = Q.cast<T>();
    Index rows;
    while ((rows = src.read(batch)) > 0) {
      detail::check_finite_rows(batch.topRows(rows).allFinite());
      const auto Bk = batch.topRows(rows);
      const Matrix BQ = detail::times(Bk, Qt);
      Z.noalias() += detail::times_t(Bk, BQ).template cast<double>();
      if (first) {
        for (Index r = 0; r < rows; ++r) mean += Bk.row(r).transpose().template cast<double>();
        sumsq += Bk.template cast<double>().squaredNorm();
        k += rows;
      }
    }
    if (first) {
      if (k < 2) throw OptionError("eigenspace", "the stream has fewer than 2 patterns");
      if (n > std::min(k - 1, m))
        throw OptionError("EigenspaceOptions.components", std::to_string(n) + " components need more than " +
                                                              std::to_string(k) + " patterns");
      mean /= static_cast<double>(k);
    }
    Z -= static_cast<double>(k) * mean * (mean.transpose() * Q);
  };
  Eigen::MatrixXd Qprev;
  for (int it = 0; it <= opt.power_iterations; ++it) {
    pass(it == 0);
    Qprev = Q;
    Q = detail::orth(Z);
  }
  // Rayleigh–Ritz on the last basis: H = Qᵀ C Q with C Q = Z / (k−1).
  Eigen::MatrixXd H = Qprev.transpose() * Z;
  H = 0.5 * (H + H.transpose());
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(H);
  if (es.info() != Eigen::Success) throw NumericalError("eigenspace: the Rayleigh–Ritz eigen solver did not converge");
  BasicEigenspace e;
  Matrix A = (Qprev * es.eigenvectors().rightCols(n).rowwise().reverse()).cast<T>();
  detail::orthonormalise(A);
  e.spectrum_ = es.eigenvalues().reverse().cwiseMax(0.0) / static_cast<double>(k - 1);
  e.eigenvalues_ = e.spectrum_.head(n).template cast<T>();
  e.total_variance_ = (sumsq - static_cast<double>(k) * mean.squaredNorm()) / static_cast<double>(k - 1);
  e.summary_ = {"streaming", Termination::completed,
                "block power iteration with " + std::to_string(l) + " vectors, " +
                    std::to_string(opt.power_iterations + 1) + " passes over the stream",
                opt.power_iterations + 1};
  e.finish(std::move(A), mean.cast<T>(), k);
  return e;
}

template BasicEigenspace<float> BasicEigenspace<float>::fit_stream(PatternStream<float>&, const EigenspaceOptions&, Index);
template BasicEigenspace<double> BasicEigenspace<double>::fit_stream(PatternStream<double>&, const EigenspaceOptions&,
                                                                     Index);
}  // namespace eigenskill
