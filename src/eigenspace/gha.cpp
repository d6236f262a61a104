// The paper's "perceptron" approach (§2.2, ref. 7): Sanger's generalised Hebbian algorithm (1989)
// in mini-batches, W ← W + η/b (Yᵀ B − LT(Yᵀ Y) W) with Y = B Wᵀ. Row i of W converges to a_i:
// it sees the data deflated by the rows above it, so the eigenvectors come out in descending order.
#include <numeric>

#include "kernels.hpp"
#include "solvers.hpp"

namespace eigenskill::detail {

template <typename T>
SolverOutput<T> solve_gha(const Eigen::Ref<const RowMat<T>>& X, const Eigen::VectorXd& mean, const EigenspaceOptions& o) {
  using Matrix = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>;
  using Vector = Eigen::Matrix<T, Eigen::Dynamic, 1>;
  const Index k = X.rows(), m = X.cols(), n = o.components;
  const Vector mean_t = mean.cast<T>();
  const Eigen::Matrix<T, 1, Eigen::Dynamic> mean_row = mean_t.transpose();
  std::mt19937_64 rng(o.seed);
  Matrix W = orth(gaussian<Matrix>(m, n, rng)).transpose();  // n×m, rows are the estimates
  // λ1, estimated by a few power iterations on up to 256 patterns, scales the first steps.
  const Index ks = std::min<Index>(k, 256);
  const RowMat<T> S = X.topRows(ks).rowwise() - mean_row;
  Vector v = gaussian<Matrix>(m, 1, rng).col(0);
  double lambda1 = 0;
  for (int it = 0; it < 20; ++it) {
    Vector w = S.transpose() * (S * v);
    lambda1 = static_cast<double>(w.norm()) / static_cast<double>(std::max<Index>(ks - 1, 1));
    if (!(lambda1 > 0)) break;
    v = w / w.norm();
  }
  if (!(lambda1 > 0)) throw NumericalError("eigenspace: the patterns do not vary (all equal)");
  std::vector<Index> order(static_cast<std::size_t>(k));
  std::iota(order.begin(), order.end(), 0);
  const Index b = std::min<Index>(o.gha_batch, k);
  RowMat<T> B(b, m);
  // Each row i learns with its own step η_i = rate / v_i, v_i a running estimate of E[y_i²]
  // (→ λ_i): row i sees the data deflated by the rows above it, whose largest variance is λ_i,
  // so the step stays stable while the minor components converge as fast as the first.
  Eigen::VectorXd v_run = Eigen::VectorXd::Constant(n, lambda1);
  for (int epoch = 0; epoch < o.gha_epochs; ++epoch) {
    std::shuffle(order.begin(), order.end(), rng);
    // The step decays to a twentieth over the epochs, so the stochastic jitter settles.
    const double decay = 1.0 / (1.0 + 19.0 * epoch / o.gha_epochs);
    for (Index start = 0; start + b <= k; start += b) {
      for (Index r = 0; r < b; ++r) B.row(r) = X.row(order[static_cast<std::size_t>(start + r)]) - mean_row;
      const Matrix Y = B * W.transpose();                                               // b×n
      const Matrix YtY = (Y.transpose() * Y).template triangularView<Eigen::Lower>();  // LT(yyᵀ)
      const Matrix dW = Y.transpose() * B - YtY * W;
      for (Index i = 0; i < n; ++i) {
        const double y2 = static_cast<double>(Y.col(i).squaredNorm()) / static_cast<double>(b);
        v_run[i] = std::max(0.9 * v_run[i] + 0.1 * y2, 1e-9 * lambda1);
        W.row(i) += static_cast<T>(o.gha_rate * decay / v_run[i] / static_cast<double>(b)) * dW.row(i);
      }
    }
  }
  Matrix A = W.transpose();
  orthonormalise(A);  // Gram–Schmidt in GHA order keeps a_1 as learnt
  // Eigenvalues as the variance along each direction; order descending.
  Eigen::VectorXd var = Eigen::VectorXd::Zero(n);
  for (Index i = 0; i < k; ++i) {
    const Vector p = A.transpose() * (X.row(i).transpose() - mean_t);
    var += p.template cast<double>().cwiseAbs2();
  }
  var /= static_cast<double>(k - 1);
  std::vector<Index> idx(static_cast<std::size_t>(n));
  std::iota(idx.begin(), idx.end(), 0);
  std::stable_sort(idx.begin(), idx.end(), [&](Index a, Index c) { return var[a] > var[c]; });
  SolverOutput<T> out;
  out.vectors.resize(m, n);
  out.values.resize(n);
  for (Index j = 0; j < n; ++j) {
    out.vectors.col(j) = A.col(idx[static_cast<std::size_t>(j)]);
    out.values[j] = var[idx[static_cast<std::size_t>(j)]];
  }
  out.spectrum = out.values;
  out.summary = {"gha", Termination::completed,
                 "Sanger's rule: " + std::to_string(o.gha_epochs) + " epochs in batches of " + std::to_string(b),
                 o.gha_epochs + 2};
  return out;
}

template SolverOutput<float> solve_gha(const Eigen::Ref<const RowMat<float>>&, const Eigen::VectorXd&, const EigenspaceOptions&);
template SolverOutput<double> solve_gha(const Eigen::Ref<const RowMat<double>>&, const Eigen::VectorXd&, const EigenspaceOptions&);

}  // namespace eigenskill::detail
