// The eigenspace (§2.2, §3.1): options, the solver dispatch, and the online projection.
// The solvers themselves live one per file (exact.cpp, randomized.cpp, gha.cpp, streaming.cpp).
#include "eigenskill/eigenspace.hpp"

#include <Eigen/SVD>
#include <cstring>
#include <utility>

#include "../util/names.hpp"
#include "halves.hpp"
#include "kernels.hpp"
#include "solvers.hpp"

namespace eigenskill {
using detail::Index;

namespace {
constexpr std::pair<Solver, std::string_view> kSolverNames[] = {
    {Solver::automatic, "auto"}, {Solver::exact, "exact"}, {Solver::jacobi, "jacobi"},
    {Solver::randomized, "randomized"}, {Solver::krylov, "krylov"}, {Solver::gha, "gha"}, {Solver::gha, "perceptron"}};
constexpr std::pair<Termination, std::string_view> kTerminationNames[] = {
    {Termination::converged, "converged"}, {Termination::iteration_limit, "iteration_limit"},
    {Termination::completed, "completed"}};
}  // namespace

std::string to_string(Solver s) { return util::name_of(kSolverNames, s); }
Solver solver_from_string(const std::string& s) { return util::parse_name(kSolverNames, s, "EigenspaceOptions.solver"); }
std::string to_string(Termination t) { return util::name_of(kTerminationNames, t); }

std::optional<OptionError> EigenspaceOptions::check() const {
  auto bad = [](const char* field, const std::string& why) { return OptionError(std::string("EigenspaceOptions.") + field, why); };
  if (components < 1 || components > kMaxComponents) return bad("components", "must be in 1..256");
  if (oversampling < 0 || oversampling > 1000) return bad("oversampling", "must be in 0..1000");
  if (power_iterations < 0 || power_iterations > 100) return bad("power_iterations", "must be in 0..100");
  if (krylov_iterations < 0 || krylov_iterations > 100) return bad("krylov_iterations", "must be in 0..100");
  if (gha_epochs < 1 || gha_epochs > 100000) return bad("gha_epochs", "must be in 1..100000");
  if (gha_batch < 1) return bad("gha_batch", "must be >= 1");
  if (!(gha_rate > 0 && gha_rate < 2)) return bad("gha_rate", "must be in (0, 2)");
  if (jacobi_sweeps < 1 || jacobi_sweeps > 1000) return bad("jacobi_sweeps", "must be in 1..1000");
  return std::nullopt;
}

std::string EigenspaceSummary::brief() const {
  return solver + ": " + to_string(termination) + " (" + message + "), " + std::to_string(passes) + " passes over the patterns";
}

namespace {
// Refuses k patterns of m values too few for n components.
void check_sizes(Index k, Index m, Index n) {
  if (k < 2) throw OptionError("eigenspace", "need at least 2 patterns, got " + std::to_string(k));
  if (n > std::min(k - 1, m))
    throw OptionError("EigenspaceOptions.components",
                      std::to_string(n) + " components need more than " + std::to_string(std::min(k - 1, m)) +
                          " (k−1 = " + std::to_string(k - 1) + " patterns, m = " + std::to_string(m) +
                          " values); use fewer components");
}

// The solver fit() runs on k patterns of m values. automatic: exact up to 1,000 patterns (or
// values); beyond, block Krylov — at 2,000 × 76,800 it is faster than the power-iteration range
// finder and 6× more accurate (bench/compare.sh)
Solver resolved(Solver s, Index k, Index m) {
  return s != Solver::automatic ? s : std::min(k, m) <= 1000 ? Solver::exact : Solver::krylov;
}
}  // namespace

template <typename T>
BasicEigenspace<T> BasicEigenspace<T>::fit(const Eigen::Ref<const RowMatrix>& X, const EigenspaceOptions& opt) {
  if (auto bad = opt.check()) throw *bad;
  const Index k = X.rows(), m = X.cols();
  check_sizes(k, m, opt.components);
  const detail::ColumnStats stats = detail::column_stats(X);
  detail::check_finite_rows(stats.finite);
  detail::SolverOutput<T> out;
  switch (resolved(opt.solver, k, m)) {
    case Solver::automatic:
    case Solver::exact: out = detail::solve_exact<T>(X, stats.mean, opt); break;
    case Solver::jacobi: out = detail::solve_jacobi<T>(X, stats.mean, opt); break;
    case Solver::randomized: out = detail::solve_randomized<T>(X, stats.mean, opt); break;
    case Solver::krylov: out = detail::solve_krylov<T>(X, stats.mean, stats.total_variance, opt); break;
    case Solver::gha: out = detail::solve_gha<T>(X, stats.mean, opt); break;
  }
  return made(std::move(out), stats.mean, stats.total_variance, k);
}

template <typename T>
BasicEigenspace<T> BasicEigenspace<T>::fit_rows(const Eigen::Ref<const RowMatrix>& X, const std::vector<Index>& rows,
                                                const EigenspaceOptions& opt, Eigen::MatrixXd& gram) {
  if (auto bad = opt.check()) throw *bad;
  const Index k = X.rows(), m = X.cols(), ks = static_cast<Index>(rows.size());
  bool all = ks == k;  // rows 0 … k−1: X itself, no copy, and fit()'s answer bit for bit
  for (Index t = 0; t < ks; ++t) {
    const Index r = rows[static_cast<std::size_t>(t)];
    if (r < 0 || r >= k)
      throw OptionError("eigenspace", "fit_rows: row " + std::to_string(r) + " is not one of the " + std::to_string(k) + " patterns");
    all = all && r == t;
  }
  RowMatrix copy;
  if (!all) {
    copy.resize(ks, m);
    for (Index t = 0; t < ks; ++t) copy.row(t) = X.row(rows[static_cast<std::size_t>(t)]);
  }
  const Eigen::Ref<const RowMatrix> Xs = all ? X : Eigen::Ref<const RowMatrix>(copy);
  if (!(m > std::max(k, ks) && resolved(opt.solver, k, m) == Solver::exact && resolved(opt.solver, ks, m) == Solver::exact))
    return fit(Xs, opt);
  check_sizes(ks, m, opt.components);
  const detail::ColumnStats stats = detail::column_stats(Xs);
  detail::check_finite_rows(stats.finite);
  if (gram.rows() != k || gram.cols() != k) {
    const detail::ColumnStats st = all ? stats : detail::column_stats(X);
    detail::check_finite_rows(st.finite);
    gram = detail::centred_gram(X, Vector(st.mean.template cast<T>()));
  }
  // The subset's rows centred on X's mean, re-centred on their own: J S J with J = I − 11ᵀ/ks
  Eigen::MatrixXd S;
  if (!all) {
    const std::vector<Index> at(rows.begin(), rows.end());
    S = gram(at, at);
    const Eigen::VectorXd r = S.rowwise().mean();
    S = ((S.colwise() - r).rowwise() - r.transpose()).array() + r.mean();
  }
  const Eigen::MatrixXd& G = all ? gram : S;
  // a `gram` made for other patterns of the same count shows on its diagonal: ‖x_t − m‖² for the
  // subset's first, middle and last pattern, in double (the float Gram matrix is within ~1e-6)
  const double typical = G.trace() / static_cast<double>(ks);
  bool same = std::isfinite(typical);
  for (const Index t : {Index{0}, ks / 2, ks - 1}) {
    const double want = (Xs.row(t).template cast<double>() - stats.mean.transpose()).squaredNorm();
    same = same && std::abs(G(t, t) - want) <= 1e-3 * (want + typical) + 1e-300;
  }
  if (!same)
    throw OptionError("eigenspace", "fit_rows: `gram` is not the Gram matrix of these patterns (made for another X?); pass an "
                "empty matrix for each new X");
  return made(detail::solve_exact_gram<T>(Xs, stats.mean, G, opt), stats.mean, stats.total_variance, ks);
}

template <typename T>
BasicEigenspace<T> BasicEigenspace<T>::made(detail::SolverOutput<T> out, const Eigen::VectorXd& mean, double total_variance,
                                            Index k) {
  if (!out.vectors.allFinite() || !out.spectrum.allFinite())
    throw NumericalError("eigenspace: the " + out.summary.solver + " solver produced NaN or Inf");
  BasicEigenspace e;
  e.total_variance_ = total_variance;
  e.eigenvalues_ = out.values.template cast<T>();
  e.spectrum_ = std::move(out.spectrum);
  e.summary_ = std::move(out.summary);
  e.finish(std::move(out.vectors), mean.template cast<T>(), k);
  return e;
}

template <typename T>
BasicEigenspace<T> BasicEigenspace<T>::from_parts(Matrix basis, Vector vals, double total_variance, EigenspaceSummary summary,
                                                  Index samples, Eigen::VectorXd spectrum) {
  if (basis.cols() < 1 || vals.size() != basis.cols() - 1)
    throw Error("eigenspace: the basis and the eigenvalues have inconsistent sizes");
  if (!basis.allFinite() || !vals.allFinite() || !spectrum.allFinite() || !std::isfinite(total_variance))
    throw Error("eigenspace: NaN or Inf in the mean, eigenvectors, eigenvalues or variance");
  if (basis.cols() - 1 > kMaxComponents) throw Error("eigenspace: more than " + std::to_string(kMaxComponents) + " components");
  BasicEigenspace e;
  e.basis_ = std::move(basis);
  e.eigenvalues_ = std::move(vals);
  e.spectrum_ = spectrum.size() ? std::move(spectrum) : e.eigenvalues_.template cast<double>().eval();
  e.total_variance_ = total_variance;
  e.summary_ = std::move(summary);
  e.samples_ = samples;
  e.finish_basis();
  return e;
}

template <typename T>
void BasicEigenspace<T>::finish(Matrix vectors, const Vector& mean, Index k) {
  samples_ = k;
  for (Index j = 0; j < vectors.cols(); ++j) {  // sign convention: largest |component| positive
    Index imax = 0;
    vectors.col(j).cwiseAbs().maxCoeff(&imax);
    if (vectors(imax, j) < 0) vectors.col(j) = -vectors.col(j);
  }
  basis_.resize(mean.size(), vectors.cols() + 1);
  basis_.leftCols(vectors.cols()) = vectors;
  basis_.col(vectors.cols()) = mean;
  finish_basis();
}

template <typename T>
void BasicEigenspace<T>::finish_basis() {
  atm_ = eigenvectors().transpose() * mean();
  mean_norm2_ = mean().template cast<double>().squaredNorm();
}

template <typename T>
Eigen::VectorXd BasicEigenspace<T>::explained_variance_ratio() const {
  return eigenvalues_.template cast<double>() / (total_variance_ > 0 ? total_variance_ : 1.0);
}

template <typename T>
Eigen::VectorXd BasicEigenspace<T>::cumulative_explained_variance() const {
  Eigen::VectorXd c = spectrum_ / (total_variance_ > 0 ? total_variance_ : 1.0);
  for (Index i = 1; i < c.size(); ++i) c[i] += c[i - 1];
  return c;
}

namespace {
// Aᵀ(x − m) and ‖x − m‖² for float patterns in one pass over x per block of up to kDotColumns
// columns: each vector of x − m is formed once and multiplied into every column's accumulator
// (Eigen's product reads x once per 4 columns). Centred before the sums: the residual
// ‖x − m‖² − ‖p‖² is small beside ‖x‖² ~ dim, and xᵀx − 2mᵀx + mᵀm summed in float lanes lost it
// to rounding (on noise-free frames the residual came out anywhere between 0 and 1.5× its value).
using detail::simd::FV;
using detail::simd::kDotColumns;
using detail::simd::kLanes;

// Float lanes over blocks of kSpan values, the blocks added in double: a lane then sums
// kSpan / kLanes terms (64 to 256) instead of m / kLanes, so ‖x − m‖² − ‖p‖² keeps a small
// residual beside a large ‖x − m‖ (measured at 27,648 values with 16 lanes: errors up to
// 4.6e-7 ‖x − m‖² with whole-pattern float lanes, ≤ 2.6e-8 ‖x − m‖² so). The double sums cost a
// few additions per block.
constexpr Index kSpan = 64 * 16;

inline void add_lanes(double* d, const FV& v) {
  for (int i = 0; i < kLanes; ++i) d[i] += static_cast<double>(v[i]);
}

// Over the values [j0, j1): j0 a multiple of kSpan, j1 too or m (the last one takes the tail).
template <int C>
void centred_dots(const float* x, const float* mean, const float* cols, Index stride, Index j0, Index j1, Index m,
                  bool with_dd, double* out, double& dd) {
  double accd[C][kLanes] = {}, sqd[kLanes] = {};
  const Index v1 = std::min(j1, m / kLanes * kLanes);
  for (Index s0 = j0; s0 < v1; s0 += kSpan) {
    FV acc[C], sq{};
    for (auto& a : acc) a = FV{};
    const Index s1 = std::min(v1, s0 + kSpan);
    for (Index j = s0; j < s1; j += kLanes) {
      FV xv, mv, a;
      detail::simd::load(xv, x + j);
      detail::simd::load(mv, mean + j);
      xv -= mv;
#pragma GCC unroll 12
      for (int c = 0; c < C; ++c) {
        detail::simd::load(a, cols + c * stride + j);
        acc[c] += a * xv;
      }
      if (with_dd) sq += xv * xv;
    }
    for (int c = 0; c < C; ++c) add_lanes(accd[c], acc[c]);
    if (with_dd) add_lanes(sqd, sq);
  }
  const Index t0 = std::max(j0, v1);
  for (int c = 0; c < C; ++c) {
    double s = 0;
    for (Index j = t0; j < j1; ++j) s += static_cast<double>(cols[c * stride + j]) * (x[j] - mean[j]);
    for (const double v : accd[c]) s += v;
    out[c] = s;
  }
  if (with_dd) {
    double s = 0;
    for (Index j = t0; j < j1; ++j) s += static_cast<double>(x[j] - mean[j]) * (x[j] - mean[j]);
    for (const double v : sqd) s += v;
    dd = s;
  }
}

template <int... C>
void centred_dots_n(int n, std::integer_sequence<int, C...>, const float* x, const float* mean, const float* cols,
                    Index stride, Index j0, Index j1, Index m, bool with_dd, double* out, double& dd) {
  ((n == C + 1 ? centred_dots<C + 1>(x, mean, cols, stride, j0, j1, m, with_dd, out, dd) : void()), ...);
}

// Below this many eigenvector values a pass is too short to share with the helper thread.
constexpr Index kSharedPass = Index{1} << 16;

// The centred dots of x's values [j0, j1) with every column, and their ‖x − m‖².
void centred_pass(const float* x, const float* basis, Index m, Index cols, Index j0, Index j1, double* p, double& dd) {
  const float* mean = basis + cols * m;
  if (cols == 0) {
    dd = 0;
    for (Index j = j0; j < j1; ++j) dd += static_cast<double>(x[j] - mean[j]) * (x[j] - mean[j]);
  }
  for (Index c0 = 0; c0 < cols; c0 += kDotColumns) {
    const int n = static_cast<int>(std::min<Index>(kDotColumns, cols - c0));
    centred_dots_n(n, std::make_integer_sequence<int, kDotColumns>{}, x, mean, basis + c0 * m, m, j0, j1, m, c0 == 0,
                   p + c0, dd);
  }
}

// p = Aᵀ(x − m) (cols values) and ‖x − m‖²; basis is [A | m], column-major. A long pass in two
// halves of x (detail::halves: the second on the helper thread when set_online_threads(2) is in
// effect), always the same halves, added in order: the bits do not depend on the setting.
void centred_products(const float* x, const float* basis, Index m, Index cols, double* p, double& dd) {
  if (m * cols < kSharedPass) return centred_pass(x, basis, m, cols, 0, m, p, dd);
  const Index split = m / 2 / kSpan * kSpan;
  double part[2][kMaxComponents], part_dd[2];
  auto half = [&](int h) { centred_pass(x, basis, m, cols, h ? split : 0, h ? m : split, part[h], part_dd[h]); };
  detail::halves(half);
  for (Index c = 0; c < cols; ++c) p[c] = part[0][c] + part[1][c];
  dd = part_dd[0] + part_dd[1];
}
}  // namespace

template <typename T>
T BasicEigenspace<T>::project(const T* x, T* p) const noexcept {
  const Index m = dim(), n = components();
  // the residual ‖x − m‖² − ‖p‖² (A has orthonormal columns)
  double r2 = 0;
  if constexpr (std::is_same_v<T, float>) {
    double r[kMaxComponents], dd = 0;
    centred_products(x, basis_.data(), m, n, r, dd);
    r2 = dd;
    for (Index c = 0; c < n; ++c) {
      p[c] = static_cast<T>(r[c]);
      r2 -= r[c] * r[c];
    }
  } else {  // in double, xᵀx − 2mᵀx + mᵀm keeps the residual: [A | m]ᵀx in one product
    double r[kMaxComponents + 1];
    Eigen::Map<const Vector> xv(x, m);
    Eigen::Map<Eigen::VectorXd>(r, n + 1).noalias() = basis_.transpose() * xv;
    r2 = xv.squaredNorm() - 2.0 * r[n] + mean_norm2_;
    for (Index c = 0; c < n; ++c) {
      const double pc = r[c] - static_cast<double>(atm_[c]);
      p[c] = static_cast<T>(pc);
      r2 -= pc * pc;
    }
  }
  return static_cast<T>(std::sqrt(std::max(r2, 0.0)));
}

template <typename T>
typename BasicEigenspace<T>::Vector BasicEigenspace<T>::project(const Eigen::Ref<const Vector>& x) const {
  if (x.size() != dim())
    throw OptionError("eigenspace", "a pattern of " + std::to_string(x.size()) + " values, the eigenspace has " +
                std::to_string(dim()));
  Vector xc = x;
  Vector p(components());
  project(xc.data(), p.data());
  return p;
}

template <typename T>
typename BasicEigenspace<T>::Matrix BasicEigenspace<T>::project_all(const Eigen::Ref<const RowMatrix>& X) const {
  if (X.cols() != dim())
    throw OptionError("eigenspace", "patterns of " + std::to_string(X.cols()) + " values, the eigenspace has " +
                std::to_string(dim()));
  Matrix P = X * eigenvectors();
  P.rowwise() -= atm_.transpose();
  return P;
}

template <typename T>
typename BasicEigenspace<T>::Vector BasicEigenspace<T>::reconstruct(const Eigen::Ref<const Vector>& p) const {
  if (p.size() != components())
    throw OptionError("eigenspace", std::to_string(p.size()) + " components, the eigenspace has " +
                std::to_string(components()));
  return mean() + eigenvectors() * p;
}

template <typename T>
T BasicEigenspace<T>::residual(const Eigen::Ref<const Vector>& x) const {
  const Vector p = project(x);
  return static_cast<T>(((x - mean()) - eigenvectors() * p).template cast<double>().norm());
}

template class BasicEigenspace<float>;
template class BasicEigenspace<double>;

double largest_principal_angle(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B) {
  if (A.rows() != B.rows()) throw OptionError("principal angle", "the bases have different dimensions");
  Eigen::JacobiSVD<Eigen::MatrixXd> svd(A.transpose() * B);
  const double smin = svd.singularValues().minCoeff();
  // arccos loses accuracy near 1; use the sine of the angle via the residual of B off A.
  const Eigen::MatrixXd R = B - A * (A.transpose() * B);
  Eigen::JacobiSVD<Eigen::MatrixXd> svr(R);
  const double smax_r = svr.singularValues().maxCoeff();
  return smin > 0.7 ? std::asin(std::min(smax_r, 1.0)) : std::acos(std::clamp(smin, 0.0, 1.0));
}

}  // namespace eigenskill
