// The randomized solvers: Halko, Martinsson & Tropp (2011), Alg. 4.4 (randomized range finder
// with q power iterations) and Alg. 5.1 (Rayleigh–Ritz), and block Krylov (Musco & Musco 2015),
// on the implicitly centred patterns Xc = X − 1 mᵀ, so no centred copy of X and no covariance
// matrix is ever formed.
#include <Eigen/Eigenvalues>
#include <optional>

#include "../util/files.hpp"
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

// Appends the columns of W to the orthonormal columns Q[:, :filled], each made orthonormal to all
// before it in double: Gram–Schmidt, repeated while a pass cancels more than half of what is left
// ("twice is enough", Parlett). A column that cancels to nothing, or to 1e-10 of itself — the
// Krylov space is exhausted at the data's rank, and exactly representable data can leave exact
// zeros — is replaced by a random direction, so the basis stays orthonormal; Rayleigh–Ritz over it
// stays exact, the direction only adds nothing.
void append_orthonormal(Eigen::MatrixXd& Q, Index filled, const Eigen::MatrixXd& W, std::mt19937_64& rng) {
  std::normal_distribution<double> nd;
  for (Index c = 0; c < W.cols(); ++c) {
    const auto P = Q.leftCols(filled + c);
    Eigen::VectorXd v = W.col(c);
    // to the size of one: the products grow or shrink with the square of the data's scale, and
    // norm() over- or underflows beyond ~1e±154 (every column then looked cancelled)
    if (const double big = v.cwiseAbs().maxCoeff(); big > 0) v /= big;
    for (int attempt = 0;; ++attempt) {
      const double start = v.norm();
      double left = start;
      for (int pass = 0; pass < 5 && left > 0; ++pass) {
        v -= P * (P.transpose() * v);
        const double now = v.norm();
        const bool settled = now > 0.5 * left;
        left = now;
        if (settled) break;
      }
      if (left > 1e-10 * start) break;
      // a random direction keeps √(1 − (filled + c)/k) of itself (filled + c < l ≤ min(k, m)):
      // three failures in a row mean the basis is not orthonormal
      if (attempt == 3) throw NumericalError("eigenspace: the Krylov basis could not be extended");
      for (Index i = 0; i < v.size(); ++i) v[i] = nd(rng);
    }
    Q.col(filled + c) = v / v.norm();
  }
}

// B = Qᵀ Xc for an orthonormal k × l basis Q, kept as Z = Bᵀ (m × l, in double): a fresh multi-MB
// buffer, so on huge pages (a page fault per 4 KB cost ~10 µs each on this VM).
struct Products {
  std::vector<double, util::HugePageAllocator<double>> buffer;
  Eigen::Map<Eigen::MatrixXd> Z;
  Products(Index m, Index l) : buffer(static_cast<std::size_t>(m * l)), Z(buffer.data(), m, l) {}
  Products(const Products&) = delete;  // Z points into this buffer
};

// Rayleigh–Ritz (HMT Alg. 5.1): the right singular vectors of B through the small l × l problem
// B Bᵀ = Zᵀ Z = U Σ² Uᵀ (summed over fixed chunks of rows, in order), then the eigenvectors
// Z U Σ⁻¹ — from the stored products, with no further pass over X.
template <typename T>
SolverOutput<T> rayleigh_ritz(const Eigen::Map<Eigen::MatrixXd>& Z, Index n, Index k) {
  const Index l = Z.cols();
  std::vector<Eigen::MatrixXd> part(kChunks);
  for_chunks(Z.rows(), [&](int c, Index s, Index e) {
    Eigen::MatrixXd& G = part[static_cast<std::size_t>(c)];
    G.setZero(l, l);
    G.selfadjointView<Eigen::Lower>().rankUpdate(Z.middleRows(s, e - s).transpose());
  });
  Eigen::MatrixXd BBt = part[0];
  for (int c = 1; c < kChunks; ++c) BBt += part[static_cast<std::size_t>(c)];
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(BBt.selfadjointView<Eigen::Lower>());
  if (es.info() != Eigen::Success) throw NumericalError("eigenspace: the Rayleigh–Ritz eigen solver did not converge");
  const Eigen::VectorXd s2 = es.eigenvalues().reverse().cwiseMax(0.0);
  Eigen::MatrixXd A = Z * es.eigenvectors().rightCols(n).rowwise().reverse();
  for (Index j = 0; j < n; ++j)
    if (s2[j] > 0) A.col(j) /= std::sqrt(s2[j]);  // in double: U's columns are of unit norm whatever the scale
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
  Products B(m, l);
  centred_times_t(X, mean, Qk, B.Z);
  SolverOutput<T> out = rayleigh_ritz<T>(B.Z, n, k);
  out.summary = {"randomized", Termination::completed,
                 "range finder with " + std::to_string(l) + " vectors, " + std::to_string(o.power_iterations) +
                     " power iterations",
                 2 * o.power_iterations + 2};
  return out;
}

// Block Krylov (Musco & Musco 2015, Alg. 2): the Rayleigh–Ritz basis is the whole Krylov space
// [Xc Π, (Xc Xcᵀ) Xc Π, …, (Xc Xcᵀ)^q Xc Π] of q + 1 blocks of b = n + 2 vectors, not only its last
// block: the power iterations' earlier blocks are kept instead of thrown away, so a few narrow
// passes reach the accuracy that power iteration needs many wide ones for. The random start is
// Π = Xcᵀ Ω for an orthonormalised Gaussian k × b Ω: drawn from k b numbers rather than m b (the
// normal numbers of a 27,648 × 10 Π took 5% of that fit, on one thread), and one power of Xc Xcᵀ
// further along, for the same passes over float patterns (below).
// The space is built as block Lanczos with full reorthogonalisation: each new block is made
// orthogonal to all earlier ones before Xcᵀ is applied to it, so the basis Q is orthonormal as it
// grows and the iteration's own products Z_j = Xcᵀ Q_j are the columns of B = Xcᵀ Q. Rayleigh–Ritz
// then needs no pass of its own over X: B Bᵀ = Zᵀ Z and the eigenvectors are Z U Σ⁻¹. (Building
// each block orthonormal only within itself, as before, made the products unusable there — the
// blocks converge onto each other.) On float patterns each step Z_j, Xc Z_j is one pass over X
// (LanczosPasses, up to ~3,000 patterns), q + 2 in all; otherwise two.
template <typename T>
SolverOutput<T> solve_krylov(const Eigen::Ref<const RowMat<T>>& X, const Eigen::VectorXd& mean, double total_variance,
                             const EigenspaceOptions& o) {
  using Matrix = typename Centred<T>::Matrix;
  const Index k = X.rows(), m = X.cols(), n = o.components, r = std::min(k, m);
  const Index b = std::min<Index>(n + 2, r);
  // q iterations, as asked, unless the space fills all r dimensions sooner: the last block is then
  // cut to what is left (counting whole blocks only left b ≤ r < 2b with no iteration at all)
  const int q = static_cast<int>(std::min<Index>(o.krylov_iterations, (r - 1) / b));
  const Index l = std::min(b * (q + 1), r);
  std::mt19937_64 rng(o.seed);
  Eigen::MatrixXd Q(k, l);  // the orthonormal basis, block by block, in double
  Products B(m, l);         // (its first block holds Π until Z_0 replaces it)
  Eigen::MatrixXd omega(k, b);
  append_orthonormal(omega, 0, gaussian<Eigen::MatrixXd>(k, b, rng), rng);
  const Eigen::VectorXf mean_f = mean.cast<float>();
  std::optional<simd::LanczosPasses> passes;
  if constexpr (std::is_same_v<T, float>)
    if (simd::LanczosPasses::worth_it(k)) passes.emplace(X.data(), X.outerStride(), k, m, mean_f.data(), b);
  // one pass: Xc Z_j from Z_j scaled by 1/‖Xc‖_F (|Z_j| ≤ ‖Xc‖₂ ≤ ‖Xc‖_F, Q_j and Ω orthonormal),
  // so the float product stays in range whatever the data's scale
  const double fro2 = static_cast<double>(k - 1) * total_variance;
  const double s = fro2 > 0 && std::isfinite(fro2) ? 1.0 / std::sqrt(fro2) : 1.0;
  // Z_j = Xcᵀ Q_j (j ≥ 0; Π for j = −1) into its columns of B and, but for the last, the next
  // block W = Xc Z_j, orthonormal to Q_0 … Q_j
  auto step = [&](int j) {
    const Index at = std::max(j, 0) * b, w = j < 0 ? b : std::min(b, l - at);
    const double* Qj = j < 0 ? omega.data() : Q.col(at).data();
    Eigen::Map<Eigen::MatrixXd> Zj(B.Z.col(at).data(), m, w);
    Eigen::MatrixXd W;
    if (passes) {
      W = passes->run(w, Qj, k, Zj.data(), m, s, j < q);
    } else {
      // two passes
      centred_times_t(X, mean, Matrix(Eigen::Map<const Eigen::MatrixXd>(Qj, k, w).template cast<T>()), Zj);
      if (j == q) return;
      // Xc Z_j from Z_j with its columns scaled to at most one: the span is the same, the
      // numbers stay in range whatever the data's scale
      const Eigen::VectorXd big = Zj.cwiseAbs().colwise().maxCoeff().transpose();
      const Eigen::VectorXd inv = (big.array() > 0).select(big.cwiseInverse(), 1.0);
      const Centred<T> xc{X, mean.cast<T>()};
      W = xc.times(Matrix((Zj * inv.asDiagonal()).template cast<T>())).template cast<double>();
    }
    if (j == q) return;
    const Index filled = j < 0 ? 0 : at + w;
    append_orthonormal(Q, filled, W.leftCols(std::min(b, l - filled)), rng);
  };
  for (int j = -1; j <= q; ++j) step(j);
  SolverOutput<T> out = rayleigh_ritz<T>(B.Z, n, k);
  out.summary = {"krylov", Termination::completed,
                 "block Krylov space of " + std::to_string(l) + " vectors in " + std::to_string(q + 1) + " blocks of " +
                     std::to_string(b) + (l < b * (q + 1) ? " (the last cut to " + std::to_string(l - q * b) + ")" : ""),
                 passes ? q + 2 : 2 * q + 3};
  return out;
}

template SolverOutput<float> solve_randomized(const Eigen::Ref<const RowMat<float>>&, const Eigen::VectorXd&,
                                              const EigenspaceOptions&);
template SolverOutput<double> solve_randomized(const Eigen::Ref<const RowMat<double>>&, const Eigen::VectorXd&,
                                               const EigenspaceOptions&);
template SolverOutput<float> solve_krylov(const Eigen::Ref<const RowMat<float>>&, const Eigen::VectorXd&, double,
                                          const EigenspaceOptions&);
template SolverOutput<double> solve_krylov(const Eigen::Ref<const RowMat<double>>&, const Eigen::VectorXd&, double,
                                           const EigenspaceOptions&);

}  // namespace eigenskill::detail
