// The eigenspace solvers (§2.2, §3.1). See eigenskill/eigenspace.hpp for the maths and references.
#include "eigenskill/eigenspace.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <random>
#include <stdexcept>
#include <thread>

namespace eigenskill {

std::string to_string(Solver s) {
  switch (s) {
    case Solver::automatic: return "auto";
    case Solver::exact: return "exact";
    case Solver::randomized: return "randomized";
    case Solver::gha: return "gha";
  }
  return "?";
}

Solver solver_from_string(const std::string& s) {
  if (s == "auto") return Solver::automatic;
  if (s == "exact" || s == "jacobi") return Solver::exact;
  if (s == "randomized") return Solver::randomized;
  if (s == "gha" || s == "perceptron") return Solver::gha;
  throw std::invalid_argument("solver '" + s + "': use auto, exact, randomized or gha");
}

std::string EigenspaceOptions::check() const {
  if (components < 1 || components > kMaxComponents) return "components must be in 1..256";
  if (oversampling < 0) return "oversampling must be >= 0";
  if (power_iterations < 0 || power_iterations > 100) return "power_iterations must be in 0..100";
  if (gha_epochs < 1) return "gha_epochs must be >= 1";
  if (gha_batch < 1) return "gha_batch must be >= 1";
  if (!(gha_rate > 0 && gha_rate < 2)) return "gha_rate must be in (0, 2)";
  return {};
}

namespace {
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

// The large products of the solvers, split over the m pattern values into a fixed number of
// chunks that run on separate threads; partial sums are added in chunk order, so the result does
// not depend on the number of cores. (Eigen's own OpenMP products were slower than one thread
// for these skinny shapes on 2 cores.)
constexpr int kChunks = 4;
template <typename F>
void for_chunks(Index m, F&& f) {
  const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
  const int workers = static_cast<int>(std::min<unsigned>(hw, kChunks));
  auto run = [&](int w) {
    for (int c = w; c < kChunks; c += workers) f(c, m * c / kChunks, m * (c + 1) / kChunks);
  };
  if (workers == 1 || m < 4096) {
    run(0);
    for (int w = 1; w < workers; ++w) run(w);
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

void check_finite_rows(bool ok) {
  if (!ok) throw std::invalid_argument("eigenspace: the patterns contain NaN or Inf");
}
}  // namespace

template <typename T>
BasicEigenspace<T> BasicEigenspace<T>::fit(const Eigen::Ref<const RowMatrix>& X, const EigenspaceOptions& opt) {
  if (auto why = opt.check(); !why.empty()) throw std::invalid_argument("eigenspace: " + why);
  const Index k = X.rows(), m = X.cols();
  if (k < 2) throw std::invalid_argument("eigenspace: need at least 2 patterns, got " + std::to_string(k));
  const Index n = opt.components;
  if (n > std::min(k - 1, m))
    throw std::invalid_argument("eigenspace: " + std::to_string(n) + " components need more than " +
                                std::to_string(std::min(k - 1, m)) + " (k−1 = " + std::to_string(k - 1) +
                                " patterns, m = " + std::to_string(m) + " values); use fewer components");
  const ColumnStats stats = column_stats(X);
  check_finite_rows(stats.finite);

  BasicEigenspace e;
  e.mean_ = stats.mean.template cast<T>();
  e.total_variance_ = stats.total_variance;

  Solver s = opt.solver;
  if (s == Solver::automatic) s = std::min(k, m) <= 1000 ? Solver::exact : Solver::randomized;
  e.solver_ = to_string(s);
  const Eigen::Matrix<T, 1, Eigen::Dynamic> mean_row = e.mean_.transpose();

  if (s == Solver::exact) {
    if (m <= k) {  // covariance m×m
      const RowMatrix Xc = X.rowwise() - mean_row;
      Eigen::MatrixXd C = (Xc.transpose() * Xc).template cast<double>();
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(C);
      e.eigenvectors_ = es.eigenvectors().rightCols(n).rowwise().reverse().template cast<T>();
      e.eigenvalues_ = (es.eigenvalues().tail(n).reverse() / static_cast<double>(k - 1)).template cast<T>();
    } else {  // Gram / snapshot matrix k×k: a_i = Xcᵀ v_i / sqrt(μ_i)
      const Eigen::MatrixXd G = centred_gram(X, e.mean_);
      Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(G);
      const Eigen::MatrixXd V = es.eigenvectors().rightCols(n).rowwise().reverse();
      const Eigen::VectorXd mu = es.eigenvalues().tail(n).reverse().cwiseMax(0.0);
      const Matrix Vt = V.template cast<T>();
      Matrix A = times_t(X, Vt);  // Xcᵀ V = Xᵀ V − m (1ᵀ V)
      A -= e.mean_ * Vt.colwise().sum();
      for (Index j = 0; j < n; ++j)
        if (mu[j] > 0) A.col(j) /= static_cast<T>(std::sqrt(mu[j]));
      orthonormalise(A);
      e.eigenvectors_ = std::move(A);
      e.eigenvalues_ = (mu / static_cast<double>(k - 1)).template cast<T>();
    }
  } else if (s == Solver::randomized) {
    // Halko et al. 2011, Alg. 4.4 on the implicitly centred Xc = X − 1 mᵀ (no copy of X).
    const Index l = std::min<Index>(n + opt.oversampling, std::min(k, m));
    std::mt19937_64 rng(opt.seed);
    const Matrix omega = gaussian<Matrix>(m, l, rng);
    auto Xc_times = [&](const Matrix& Q) -> Matrix {  // Xc Q, k×l
      Matrix Y = times(X, Q);
      Y.rowwise() -= mean_row * Q;
      return Y;
    };
    auto Xct_times = [&](const Matrix& Y) -> Matrix {  // Xcᵀ Y, m×l
      Matrix Z = times_t(X, Y);
      Z -= e.mean_ * Y.colwise().sum();
      return Z;
    };
    Matrix Qk = orth(Xc_times(omega));
    for (int it = 0; it < opt.power_iterations; ++it) Qk = orth(Xc_times(orth(Xct_times(Qk))));
    // B = Qkᵀ Xc = (Xcᵀ Qk)ᵀ; its right singular vectors via the small l×l problem B Bᵀ.
    const Eigen::MatrixXd Bt = Xct_times(Qk).template cast<double>();  // m×l
    Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(Bt.transpose() * Bt);
    const Eigen::MatrixXd U = es.eigenvectors().rightCols(n).rowwise().reverse();
    const Eigen::VectorXd s2 = es.eigenvalues().tail(n).reverse().cwiseMax(0.0);
    Eigen::MatrixXd A = Bt * U;
    for (Index j = 0; j < n; ++j)
      if (s2[j] > 0) A.col(j) /= std::sqrt(s2[j]);
    Matrix At = A.cast<T>();
    orthonormalise(At);
    e.eigenvectors_ = std::move(At);
    e.eigenvalues_ = (s2 / static_cast<double>(k - 1)).template cast<T>();
  } else {
    // Sanger's rule in mini-batches: W ← W + η/b (Yᵀ B − LT(Yᵀ Y) W), Y = B Wᵀ.
    std::mt19937_64 rng(opt.seed);
    Matrix W = orth(gaussian<Matrix>(m, n, rng)).transpose();  // n×m, rows are the estimates
    // λ1, estimated by a few power iterations on up to 256 patterns, scales the first steps.
    const Index ks = std::min<Index>(k, 256);
    const RowMatrix S = X.topRows(ks).rowwise() - mean_row;
    Vector v = gaussian<Matrix>(m, 1, rng).col(0);
    double lambda1 = 0;
    for (int it = 0; it < 20; ++it) {
      Vector w = S.transpose() * (S * v);
      lambda1 = static_cast<double>(w.norm()) / static_cast<double>(std::max<Index>(ks - 1, 1));
      if (!(lambda1 > 0)) break;
      v = w / w.norm();
    }
    if (!(lambda1 > 0)) throw std::invalid_argument("eigenspace: the patterns do not vary (all equal)");
    std::vector<Index> order(static_cast<std::size_t>(k));
    std::iota(order.begin(), order.end(), 0);
    const Index b = std::min<Index>(opt.gha_batch, k);
    RowMatrix B(b, m);
    // Each row i learns with its own step η_i = rate / v_i, v_i a running estimate of E[y_i²]
    // (→ λ_i): row i sees the data deflated by the rows above it, whose largest variance is λ_i,
    // so the step stays stable while the minor components converge as fast as the first.
    Eigen::VectorXd v_run = Eigen::VectorXd::Constant(n, lambda1);
    for (int epoch = 0; epoch < opt.gha_epochs; ++epoch) {
      std::shuffle(order.begin(), order.end(), rng);
      // The step decays to a twentieth over the epochs, so the stochastic jitter settles.
      const double decay = 1.0 / (1.0 + 19.0 * epoch / opt.gha_epochs);
      for (Index start = 0; start + b <= k; start += b) {
        for (Index r = 0; r < b; ++r) B.row(r) = X.row(order[static_cast<std::size_t>(start + r)]) - mean_row;
        const Matrix Y = B * W.transpose();                                         // b×n
        const Matrix YtY = (Y.transpose() * Y).template triangularView<Eigen::Lower>();  // LT(yyᵀ)
        const Matrix dW = Y.transpose() * B - YtY * W;
        for (Index i = 0; i < n; ++i) {
          const double y2 = static_cast<double>(Y.col(i).squaredNorm()) / static_cast<double>(b);
          v_run[i] = std::max(0.9 * v_run[i] + 0.1 * y2, 1e-9 * lambda1);
          W.row(i) += static_cast<T>(opt.gha_rate * decay / v_run[i] / static_cast<double>(b)) * dW.row(i);
        }
      }
    }
    Matrix A = W.transpose();
    orthonormalise(A);  // Gram–Schmidt in GHA order keeps a_1 as learnt
    // Eigenvalues as the variance along each direction; order descending.
    Eigen::VectorXd var = Eigen::VectorXd::Zero(n);
    for (Index i = 0; i < k; ++i) {
      const Vector p = A.transpose() * (X.row(i).transpose() - e.mean_);
      var += p.template cast<double>().cwiseAbs2();
    }
    var /= static_cast<double>(k - 1);
    std::vector<Index> idx(static_cast<std::size_t>(n));
    std::iota(idx.begin(), idx.end(), 0);
    std::stable_sort(idx.begin(), idx.end(), [&](Index a, Index c) { return var[a] > var[c]; });
    e.eigenvectors_.resize(m, n);
    e.eigenvalues_.resize(n);
    for (Index j = 0; j < n; ++j) {
      e.eigenvectors_.col(j) = A.col(idx[static_cast<std::size_t>(j)]);
      e.eigenvalues_[j] = static_cast<T>(var[idx[static_cast<std::size_t>(j)]]);
    }
  }
  e.finish(k);
  return e;
}

template <typename T>
BasicEigenspace<T> BasicEigenspace<T>::fit_stream(PatternStream<T>& src, const EigenspaceOptions& opt,
                                                  Index batch_rows) {
  if (auto why = opt.check(); !why.empty()) throw std::invalid_argument("eigenspace: " + why);
  if (batch_rows < 1) throw std::invalid_argument("eigenspace: batch_rows must be >= 1");
  const Index m = src.dim(), n = opt.components;
  const Index l = std::min<Index>(n + opt.oversampling, m);
  RowMatrix batch(batch_rows, m);
  std::mt19937_64 rng(opt.seed);
  Eigen::MatrixXd Q = gaussian<Eigen::MatrixXd>(m, l, rng);
  Eigen::VectorXd mean = Eigen::VectorXd::Zero(m);
  Eigen::MatrixXd Z(m, l);
  Index k = 0;
  double sumsq = 0;
  // One pass: Z = Σ x (xᵀ Q) and, on the first pass, the mean and Σ‖x‖². Centring afterwards:
  // Σ (x−m)(x−m)ᵀ Q = Σ x xᵀ Q − k m (mᵀ Q).
  auto pass = [&](bool first) {
    src.rewind();
    Z.setZero();
    const Matrix Qt = Q.cast<T>();
    Index rows;
    while ((rows = src.read(batch)) > 0) {
      check_finite_rows(batch.topRows(rows).allFinite());
      const auto Bk = batch.topRows(rows);
      const Matrix BQ = times(Bk, Qt);
      Z.noalias() += times_t(Bk, BQ).template cast<double>();
      if (first) {
        for (Index r = 0; r < rows; ++r) mean += Bk.row(r).transpose().template cast<double>();
        sumsq += Bk.template cast<double>().squaredNorm();
        k += rows;
      }
    }
    if (first) {
      if (k < 2) throw std::invalid_argument("eigenspace: the stream has fewer than 2 patterns");
      if (n > std::min(k - 1, m))
        throw std::invalid_argument("eigenspace: " + std::to_string(n) + " components need more patterns");
      mean /= static_cast<double>(k);
    }
    Z -= static_cast<double>(k) * mean * (mean.transpose() * Q);
  };
  Eigen::MatrixXd Qprev;
  for (int it = 0; it <= opt.power_iterations; ++it) {
    pass(it == 0);
    Qprev = Q;
    Q = orth(Z);
  }
  // Rayleigh–Ritz on the last basis: H = Qᵀ C Q with C Q = Z / (k−1).
  Eigen::MatrixXd H = Qprev.transpose() * Z;
  H = 0.5 * (H + H.transpose());
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(H);
  Eigen::MatrixXd A = Qprev * es.eigenvectors().rightCols(n).rowwise().reverse();
  BasicEigenspace e;
  e.mean_ = mean.cast<T>();
  e.eigenvectors_ = A.cast<T>();
  orthonormalise(e.eigenvectors_);
  e.eigenvalues_ = (es.eigenvalues().tail(n).reverse().cwiseMax(0.0) / static_cast<double>(k - 1)).template cast<T>();
  e.total_variance_ = (sumsq - static_cast<double>(k) * mean.squaredNorm()) / static_cast<double>(k - 1);
  e.solver_ = "streaming";
  e.finish(k);
  return e;
}

template <typename T>
BasicEigenspace<T> BasicEigenspace<T>::from_parts(Vector mean, Matrix vecs, Vector vals, double total_variance,
                                                  std::string solver, Index samples) {
  if (vecs.rows() != mean.size() || vals.size() != vecs.cols())
    throw std::invalid_argument("eigenspace: parts of inconsistent size");
  if (!mean.allFinite() || !vecs.allFinite() || !vals.allFinite())
    throw std::invalid_argument("eigenspace: parts contain NaN or Inf");
  BasicEigenspace e;
  e.mean_ = std::move(mean);
  e.eigenvectors_ = std::move(vecs);
  e.eigenvalues_ = std::move(vals);
  e.total_variance_ = total_variance;
  e.solver_ = std::move(solver);
  e.samples_ = samples;
  if (e.components() > kMaxComponents) throw std::invalid_argument("eigenspace: more than " + std::to_string(kMaxComponents) + " components");
  e.finish_basis();
  return e;
}

template <typename T>
void BasicEigenspace<T>::finish(Index k) {
  samples_ = k;
  for (Index j = 0; j < eigenvectors_.cols(); ++j) {  // sign convention: largest |component| positive
    Index imax = 0;
    eigenvectors_.col(j).cwiseAbs().maxCoeff(&imax);
    if (eigenvectors_(imax, j) < 0) eigenvectors_.col(j) = -eigenvectors_.col(j);
  }
  finish_basis();
}

template <typename T>
void BasicEigenspace<T>::finish_basis() {
  basis_.resize(mean_.size(), eigenvectors_.cols() + 1);
  basis_.leftCols(eigenvectors_.cols()) = eigenvectors_;
  basis_.col(eigenvectors_.cols()) = mean_;
  atm_ = eigenvectors_.transpose() * mean_;
  mean_norm2_ = mean_.template cast<double>().squaredNorm();
}

template <typename T>
Eigen::VectorXd BasicEigenspace<T>::explained_variance_ratio() const {
  return eigenvalues_.template cast<double>() / (total_variance_ > 0 ? total_variance_ : 1.0);
}

template <typename T>
T BasicEigenspace<T>::project(const T* x, T* p) const noexcept {
  const Index m = dim(), n = components();
  Eigen::Map<const Vector> xv(x, m);
  // r = [A | m]ᵀ x in one pass over x: p = Aᵀx − Aᵀm, and mᵀx for the residual
  // ‖x − m‖² − ‖p‖² = xᵀx − 2 mᵀx + mᵀm − ‖p‖² (A has orthonormal columns).
  T r[kMaxComponents + 1];
  Eigen::Map<Vector> rv(r, n + 1);
  rv.noalias() = basis_.transpose() * xv;
  Eigen::Map<Vector> pv(p, n);
  pv = rv.head(n) - atm_;
  const double r2 = static_cast<double>(xv.squaredNorm()) - 2.0 * static_cast<double>(r[n]) + mean_norm2_ -
                    static_cast<double>(pv.squaredNorm());
  return static_cast<T>(std::sqrt(std::max(r2, 0.0)));
}

template <typename T>
typename BasicEigenspace<T>::Vector BasicEigenspace<T>::project(const Eigen::Ref<const Vector>& x) const {
  if (x.size() != dim())
    throw std::invalid_argument("eigenspace: pattern has " + std::to_string(x.size()) + " values, the eigenspace " +
                                std::to_string(dim()));
  Vector xc = x;
  Vector p(components());
  project(xc.data(), p.data());
  return p;
}

template <typename T>
typename BasicEigenspace<T>::Matrix BasicEigenspace<T>::project_all(const Eigen::Ref<const RowMatrix>& X) const {
  if (X.cols() != dim()) throw std::invalid_argument("eigenspace: patterns have the wrong length");
  Matrix P = X * eigenvectors_;
  P.rowwise() -= atm_.transpose();
  return P;
}

template <typename T>
typename BasicEigenspace<T>::Vector BasicEigenspace<T>::reconstruct(const Eigen::Ref<const Vector>& p) const {
  if (p.size() != components()) throw std::invalid_argument("eigenspace: wrong number of components");
  return mean_ + eigenvectors_ * p;
}

template <typename T>
T BasicEigenspace<T>::residual(const Eigen::Ref<const Vector>& x) const {
  const Vector p = project(x);
  return static_cast<T>(((x - mean_) - eigenvectors_ * p).template cast<double>().norm());
}

template class BasicEigenspace<float>;
template class BasicEigenspace<double>;

double largest_principal_angle(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B) {
  if (A.rows() != B.rows()) throw std::invalid_argument("principal angle: different dimensions");
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A.transpose() * B);
  const double smin = svd.singularValues().minCoeff();
  // arccos loses accuracy near 1; use the sine of the angle via the residual of B off A.
  const Eigen::MatrixXd R = B - A * (A.transpose() * B);
  Eigen::JacobiSVD<Eigen::MatrixXd> svr(R);
  const double smax_r = svr.singularValues().maxCoeff();
  return smin > 0.7 ? std::asin(std::min(smax_r, 1.0)) : std::acos(std::clamp(smin, 0.0, 1.0));
}

}  // namespace eigenskill
