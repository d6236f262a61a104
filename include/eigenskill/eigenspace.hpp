// eigenskill/eigenspace.hpp — the first component of the paper (§2.2): the eigenspace of the
// (normed, mean-free) sensor patterns, spanned by the n eigenvectors a_1..a_n of their
// covariance with the largest eigenvalues. p_i = a_iᵀ (x − m) is the i-th principal component.
//
// Solvers:
//  exact       eigendecomposition (Eigen's SelfAdjointEigenSolver: Householder tridiagonalisation
//              and implicit QL) of the covariance (m×m) or of the Gram/snapshot matrix (k×k),
//              whichever is smaller. The same eigenpairs as the paper's Jacobi method, faster.
//  jacobi      the paper's route (§2.2, §3.1 step 4, ref. 2): the cyclic Jacobi eigenvalue method on
//              the same small symmetric matrix; all eigenpairs, converged to machine precision.
//  randomized  Halko, Martinsson & Tropp (2011), Alg. 4.4: randomized range finder with power
//              iterations, then Rayleigh–Ritz; O(k·m·(n+p)) time, no covariance matrix.
//  gha         the paper's "perceptron" approach (§2.2, ref. 7): Sanger's generalised Hebbian
//              algorithm (1989), ΔW = η (y xᵀ − LT(y yᵀ) W). Needs no covariance matrix and finds
//              the eigenvectors already in descending order; iterative, so less accurate. Each
//              component has its own step η_i = rate / E[y_i²], annealed to a twentieth.
//  streaming   fit_stream(): block power iteration over data read batch by batch from disk;
//              memory O(m·(n+p) + batch·m), one pass per iteration.
//
// Sign convention: each eigenvector's component of largest magnitude is positive (ties: the
// first such index), so the basis does not depend on the solver or on the order of the data.
#pragma once

#include "eigenskill/export.hpp"

#include "eigenskill/eigen.hpp"
#include <chrono>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "eigenskill/error.hpp"

namespace eigenskill {
namespace detail {
template <typename T>
struct SolverOutput;
}

enum class Solver { automatic, exact, jacobi, randomized, krylov, gha };
inline constexpr int kMaxComponents = 256;  // project() keeps its result on the stack
EIGENSKILL_EXPORT std::string to_string(Solver s);
EIGENSKILL_EXPORT Solver solver_from_string(const std::string& s);  // throws OptionError

struct EIGENSKILL_EXPORT EigenspaceOptions {
  int components = 8;             // n
  Solver solver = Solver::automatic;  // automatic: exact when min(k, m) <= 1000, else krylov
  int oversampling = 10;          // randomized and streaming: extra basis vectors p
  int power_iterations = 7;       // randomized and streaming: q (7, as scikit-learn's "auto")
  int krylov_iterations = 5;      // krylov: q, the Krylov space has q + 1 blocks of n + 2 vectors
                                  // (q + 2 passes on float patterns up to 3,264 of them, else 2q + 3;
                                  // keeps m × (q + 1)(n + 2) doubles of products)
  int gha_epochs = 150;           // gha: passes over the data
  int gha_batch = 32;             // gha: patterns per update (1 = the online rule)
  double gha_rate = 0.5;          // gha: η_i·λ_i of each component (per-component adaptive step); < 1 is stable
  int jacobi_sweeps = 30;         // jacobi: at most this many cyclic sweeps
  std::uint64_t seed = 1;         // randomized, krylov, streaming and gha
  std::optional<OptionError> check() const;  // the first invalid field, if any
};

// How a fit went (Ceres' Solver::Summary): what ran, why it stopped, passes over the patterns.
struct EIGENSKILL_EXPORT EigenspaceSummary {
  std::string solver;
  Termination termination = Termination::completed;
  std::string message;
  int passes = 0;  // passes over the k × m pattern matrix (or the stream)
  std::string brief() const;
};

// Source of patterns for fit_stream: rows of `batch` are patterns.
template <typename T>
class EIGENSKILL_EXPORT PatternStream {
 public:
  virtual ~PatternStream() = default;
  virtual Eigen::Index dim() const = 0;
  virtual void rewind() = 0;
  // Fills up to batch.rows() rows, returns how many; 0 at the end of the data.
  virtual Eigen::Index read(Eigen::Ref<Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> batch) = 0;
};

template <typename T>
class EIGENSKILL_EXPORT BasicEigenspace {
 public:
  using Scalar = T;
  using Matrix = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic>;
  using RowMatrix = Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  using Vector = Eigen::Matrix<T, Eigen::Dynamic, 1>;

  BasicEigenspace() = default;

  // Rows of X are the k patterns (already normed by the preprocessor). Throws OptionError for
  // bad options or n > min(k−1, m), Error for k < 2 or non-finite data, NumericalError when the
  // eigen solver fails.
  static BasicEigenspace fit(const Eigen::Ref<const RowMatrix>& X, const EigenspaceOptions& options);
  // The eigenspace of the patterns X(rows, :), as fit() of those rows gives it to rounding, for
  // many subsets of one X (the folds of a cross-validation): give every call on one X and options
  // the same `gram`, empty at first. Where fit() takes the exact solver's Gram path for X (more
  // values than patterns), a subset's Gram matrix is a principal submatrix of X's centred Gram
  // matrix, re-centred on the subset's mean, so that is made once (into `gram`) and a subset then
  // costs its own small eigenproblem and one product; otherwise the subset's rows are fitted.
  // Throws as fit(), and Error for a row outside X, for a `gram` made for another X, and (when
  // the Gram matrix is made) for NaN or Inf in any row of X.
  static BasicEigenspace fit_rows(const Eigen::Ref<const RowMatrix>& X, const std::vector<Eigen::Index>& rows,
                                  const EigenspaceOptions& options, Eigen::MatrixXd& gram);
  static BasicEigenspace fit_stream(PatternStream<T>& source, const EigenspaceOptions& options,
                                    Eigen::Index batch_rows = 64);
  // Rebuilds a fitted eigenspace (model loading) from basis = [a_1 … a_n | m] (m × (n+1)); the
  // spectrum may be empty (then = eigenvalues).
  static BasicEigenspace from_parts(Matrix basis, Vector eigenvalues, double total_variance, EigenspaceSummary summary,
                                    Eigen::Index samples, Eigen::VectorXd spectrum = {});

  using Columns = Eigen::Block<const Matrix, Eigen::Dynamic, Eigen::Dynamic, true>;
  using Column = Eigen::Block<const Matrix, Eigen::Dynamic, 1, true>;

  Eigen::Index dim() const { return basis_.rows(); }                // m
  Eigen::Index components() const { return basis_.cols() - 1; }     // n
  Eigen::Index samples() const { return samples_; }                 // k
  Column mean() const { return basis_.col(components()); }          // m
  // m×n, columns a_i, orthonormal. Beyond the patterns' rank (fewer distinct patterns than n + 1),
  // directions orthogonal to the rest, of eigenvalue 0.
  Columns eigenvectors() const { return basis_.leftCols(components()); }
  const Matrix& basis() const { return basis_; }                    // [a_1 … a_n | m], one allocation
  const Vector& eigenvalues() const { return eigenvalues_; }        // covariance eigenvalues (÷ k−1), descending
  double total_variance() const { return total_variance_; }         // trace of the covariance
  // Every covariance eigenvalue the solver found, descending (>= n of them; the exact and Jacobi
  // solvers find all), so a user can see where to cut.
  const Eigen::VectorXd& spectrum() const { return spectrum_; }
  Eigen::VectorXd explained_variance_ratio() const;             // eigenvalues / total variance
  Eigen::VectorXd cumulative_explained_variance() const;        // of the whole spectrum
  const std::string& solver() const { return summary_.solver; }  // the solver that ran
  const EigenspaceSummary& summary() const { return summary_; }

  // p = Aᵀ (x − m); returns ‖(x − m) − A p‖, the distance of x from the eigenspace. No allocation.
  T project(const T* x, T* p) const noexcept;
  Vector project(const Eigen::Ref<const Vector>& x) const;
  // Rows of the result are the projections of the rows of X.
  Matrix project_all(const Eigen::Ref<const RowMatrix>& X) const;
  Vector reconstruct(const Eigen::Ref<const Vector>& p) const;  // m + A p
  T residual(const Eigen::Ref<const Vector>& x) const;

 private:
  // The eigenspace of a solver's output for k patterns of the given mean and total variance.
  static BasicEigenspace made(detail::SolverOutput<T> out, const Eigen::VectorXd& mean, double total_variance,
                              Eigen::Index k);
  // Takes the solver's orthonormal A and the mean: sign convention, basis, Aᵀm.
  void finish(Matrix vectors, const Vector& mean, Eigen::Index k);
  void finish_basis();
  Matrix basis_ = Matrix(0, 1);  // [A | m]: one matrix-vector product gives Aᵀx and mᵀx
  Vector eigenvalues_;
  Eigen::VectorXd spectrum_;
  Vector atm_;  // Aᵀ m
  double total_variance_ = 0, mean_norm2_ = 0;
  EigenspaceSummary summary_;
  Eigen::Index samples_ = 0;
};

using Eigenspace = BasicEigenspace<float>;
using EigenspaceD = BasicEigenspace<double>;

// Adapter: an in-memory matrix as a PatternStream (tests, small data).
template <typename T>
class EIGENSKILL_EXPORT MatrixStream final : public PatternStream<T> {
 public:
  using RowMatrix = typename BasicEigenspace<T>::RowMatrix;
  explicit MatrixStream(const RowMatrix& X) : X_(X) {}
  Eigen::Index dim() const override { return X_.cols(); }
  void rewind() override { next_ = 0; }
  Eigen::Index read(Eigen::Ref<RowMatrix> batch) override {
    const Eigen::Index r = std::min<Eigen::Index>(batch.rows(), X_.rows() - next_);
    batch.topRows(r) = X_.middleRows(next_, r);
    next_ += r;
    return r;
  }

 private:
  const RowMatrix& X_;
  Eigen::Index next_ = 0;
};

// Online parallelism (as cv::setNumThreads, process-wide). With 2, one helper thread takes the
// second half of each projection's pass over the eigenvectors (Eigenspace::project and
// SkillModel::predict on large patterns): on a machine with a core to spare, each core then reads
// its half of the eigenvectors from its own cache. Results are bit-identical to 1. The helper waits
// for work by spinning on its core for `spin` after each call (as a real-time loop's
// busy-polling), then sleeps; a caller never waits for a sleeping or busy helper — it does the
// whole pass itself — so calls further apart than `spin` gain nothing and pay a wake-up (a futex
// call). The default is 1: no helper thread. Throws OptionError unless threads is 1 or 2.
EIGENSKILL_EXPORT void set_online_threads(int threads, std::chrono::microseconds spin = std::chrono::microseconds(1000));
EIGENSKILL_EXPORT int online_threads() noexcept;

// Largest principal angle (radians) between the column spaces of two matrices with
// orthonormal columns — how the solvers are compared with each other and with scikit-learn.
EIGENSKILL_EXPORT double largest_principal_angle(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B);

}  // namespace eigenskill
