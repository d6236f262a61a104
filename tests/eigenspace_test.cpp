// Eigenspace: every solver against scikit-learn and numpy, and the invariants.
#include "eigenskill/eigenspace.hpp"

#include <Eigen/QR>
#include <atomic>
#include <numeric>
#include <random>
#include <thread>
#include <type_traits>

#include "../src/eigenspace/kernels.hpp"
#include "../src/util/symmetric_eigen.hpp"
#include <Eigen/Eigenvalues>
#include "helpers.hpp"

using namespace eigenskill;
using namespace testing_helpers;
using RowMatrixD = EigenspaceD::RowMatrix;

namespace {
struct Reference {
  Eigen::MatrixXd sk_vecs, sk_vals, np_vecs, np_vals;
};

Reference reference(const Eigen::MatrixXd& X, int n, const std::string& name) {
  const TempDir dir(name);
  write_matrix(dir / "X.bin", X);
  run_python("pca_ref.py", (dir / "X.bin").string() + " " + std::to_string(n) + " " + dir.string());
  return Reference{read_matrix(dir / "sk_vecs.bin"), read_matrix(dir / "sk_vals.bin"), read_matrix(dir / "np_vecs.bin"),
                   read_matrix(dir / "np_vals.bin")};
}

EigenspaceOptions with(Solver s, int n) {
  EigenspaceOptions o;
  o.solver = s;
  o.components = n;
  return o;
}

// The shapes under test: m > k (Gram route) and m < k (covariance route).
struct Shape {
  int k, m;
};
class EigenspaceVsReference : public ::testing::TestWithParam<Shape> {};
}  // namespace

TEST_P(EigenspaceVsReference, ExactMatchesScikitLearnAndNumpy) {
  const auto [k, m] = GetParam();
  const Eigen::MatrixXd X = spectrum_data(k, m, 7);
  const Reference ref = reference(X, 8, "exact" + std::to_string(m));
  const RowMatrixD Xr = X;
  for (Solver s : {Solver::exact, Solver::jacobi}) {
  const auto e = EigenspaceD::fit(Xr, with(s, 8));
  EXPECT_EQ(e.solver(), to_string(s));
  EXPECT_LE(largest_principal_angle(e.eigenvectors(), ref.sk_vecs), 1e-6);
  EXPECT_LE(largest_principal_angle(e.eigenvectors(), ref.np_vecs), 1e-6);
  for (int j = 0; j < 8; ++j) {
    EXPECT_NEAR(e.eigenvalues()[j], ref.sk_vals(j, 0), 1e-6 * ref.sk_vals(j, 0)) << j;
    EXPECT_NEAR(e.eigenvalues()[j], ref.np_vals(j, 0), 1e-6 * ref.np_vals(j, 0)) << j;
    // each single eigenvector, not just the subspace, agrees up to sign
    EXPECT_NEAR(std::abs(e.eigenvectors().col(j).dot(ref.sk_vecs.col(j))), 1.0, 1e-9) << j;
  }
  }
}

TEST_P(EigenspaceVsReference, RandomizedStreamingAndGhaWithinTheirTolerances) {
  const auto [k, m] = GetParam();
  const Eigen::MatrixXd X = spectrum_data(k, m, 11);
  const Reference ref = reference(X, 8, "approx" + std::to_string(m));
  const RowMatrixD Xr = X;
  const auto r = EigenspaceD::fit(Xr, with(Solver::randomized, 8));
  EXPECT_EQ(r.solver(), "randomized");
  EXPECT_LE(largest_principal_angle(r.eigenvectors(), ref.sk_vecs), 1e-3);
  MatrixStream<double> stream(Xr);
  const auto s = EigenspaceD::fit_stream(stream, with(Solver::automatic, 8), 37);
  EXPECT_EQ(s.solver(), "streaming");
  EXPECT_LE(largest_principal_angle(s.eigenvectors(), ref.sk_vecs), 1e-3);
  EXPECT_NEAR(s.total_variance(), r.total_variance(), 1e-9 * r.total_variance());
  const auto g = EigenspaceD::fit(Xr, with(Solver::gha, 8));  // documented default: 150 epochs
  EXPECT_EQ(g.solver(), "gha");
  EXPECT_LE(largest_principal_angle(g.eigenvectors(), ref.sk_vecs), 1e-2);
  for (int j = 0; j < 8; ++j) EXPECT_NEAR(g.eigenvalues()[j], ref.sk_vals(j, 0), 0.02 * ref.sk_vals(j, 0)) << j;
}

INSTANTIATE_TEST_SUITE_P(Shapes, EigenspaceVsReference, ::testing::Values(Shape{300, 500}, Shape{400, 60}),
                         [](const ::testing::TestParamInfo<Shape>& p) {
                           return "k" + std::to_string(p.param.k) + "_m" + std::to_string(p.param.m);
                         });

// ---- one property battery, run against every solver (manif style)
namespace {
struct SolverCase {
  std::string name;  // exact, jacobi, randomized, gha, streaming
  double angle;      // largest principal angle to the exact eigenspace it must reach [rad]
  double values;     // relative eigenvalue agreement with the exact solver
};
EigenspaceD fit_with(const std::string& solver, const RowMatrixD& X, int n) {
  if (solver == "streaming") {
    MatrixStream<double> stream(X);
    return EigenspaceD::fit_stream(stream, with(Solver::automatic, n), 37);
  }
  return EigenspaceD::fit(X, with(solver_from_string(solver), n));
}
class EverySolver : public ::testing::TestWithParam<SolverCase> {};
}  // namespace

TEST_P(EverySolver, OrthonormalDescendingSignConventionAndSummary) {
  const RowMatrixD X = spectrum_data(200, 120, 3);
  const auto e = fit_with(GetParam().name, X, 6);
  EXPECT_EQ(e.solver(), GetParam().name);
  const Eigen::MatrixXd G = e.eigenvectors().transpose() * e.eigenvectors();
  EXPECT_LE((G - Eigen::MatrixXd::Identity(6, 6)).cwiseAbs().maxCoeff(), 1e-12);
  for (int j = 1; j < 6; ++j) EXPECT_GE(e.eigenvalues()[j - 1], e.eigenvalues()[j]);
  for (int j = 0; j < 6; ++j) {
    Eigen::Index i = 0;
    e.eigenvectors().col(j).cwiseAbs().maxCoeff(&i);
    EXPECT_GT(e.eigenvectors()(i, j), 0) << "largest component of a_" << j + 1 << " must be positive";
  }
  // the spectrum holds at least the n kept eigenvalues, descending, and begins with them
  ASSERT_GE(e.spectrum().size(), 6);
  EXPECT_LE((e.spectrum().head(6) - e.eigenvalues()).cwiseAbs().maxCoeff(), 1e-12 * e.eigenvalues()[0]);
  for (Eigen::Index j = 1; j < e.spectrum().size(); ++j) EXPECT_GE(e.spectrum()[j - 1], e.spectrum()[j]);
  EXPECT_LE(e.cumulative_explained_variance().tail(1)[0], 1 + 1e-9);
  EXPECT_GT(e.summary().passes, 0);
  EXPECT_FALSE(e.summary().message.empty());
}

TEST_P(EverySolver, AgreesWithTheExactSolver) {
  const RowMatrixD X = spectrum_data(300, 500, 11);
  const auto exact = EigenspaceD::fit(X, with(Solver::exact, 8));
  const auto e = fit_with(GetParam().name, X, 8);
  EXPECT_LE(largest_principal_angle(e.eigenvectors(), exact.eigenvectors()), GetParam().angle);
  for (int j = 0; j < 8; ++j)
    EXPECT_NEAR(e.eigenvalues()[j], exact.eigenvalues()[j], GetParam().values * exact.eigenvalues()[j]) << j;
  EXPECT_NEAR(e.total_variance(), exact.total_variance(), 1e-9 * exact.total_variance());
}

TEST_P(EverySolver, SameSeedSameBitsAndOrderOfDataDoesNotMatter) {
  const RowMatrixD X = spectrum_data(150, 80, 5);
  const auto a = fit_with(GetParam().name, X, 5), b = fit_with(GetParam().name, X, 5);
  EXPECT_TRUE((a.eigenvectors().array() == b.eigenvectors().array()).all());
  EXPECT_TRUE((a.eigenvalues().array() == b.eigenvalues().array()).all());
  // the sign convention makes the basis independent of the order of the patterns
  std::vector<int> perm(150);
  std::iota(perm.begin(), perm.end(), 0);
  std::mt19937_64 rng(9);
  std::shuffle(perm.begin(), perm.end(), rng);
  RowMatrixD Xp(150, 80);
  for (int i = 0; i < 150; ++i) Xp.row(i) = X.row(perm[static_cast<std::size_t>(i)]);
  const auto c = fit_with(GetParam().name, Xp, 5);
  EXPECT_LE((a.eigenvectors() - c.eigenvectors()).cwiseAbs().maxCoeff(), 2 * GetParam().angle + 1e-7);
}

// Data of lower rank than the space asked for: 50 patterns, all 3 but one that is 4 (rank 1), and
// 50 equal patterns (rank 0), in double and in float. Every solver must still give n orthonormal
// columns, the first the data's direction; a training pattern's residual must be 0 (GHA, which
// learns from the variance, refuses equal patterns instead). (They gave
// copies of the first column: every Xcᵀv is a multiple of the same vector, and so was what
// Gram–Schmidt left of it; the residual of pattern 7 then came out 2/3 of its distance from the
// mean instead of 0. A column of exact zeros fails the same checks.)
template <typename T>
void check_rank_deficient(const SolverCase& c, int rank) {
  const std::string& solver = c.name;
  using Space = BasicEigenspace<T>;
  const int k = 50, m = 300, n = 3;
  typename Space::RowMatrix X = Space::RowMatrix::Constant(k, m, T(3));
  if (rank == 1) X.row(7).array() += T(1);
  Space e;
  if (solver == "streaming") {
    MatrixStream<T> stream(X);
    e = Space::fit_stream(stream, with(Solver::automatic, n), 37);
  } else {
    e = Space::fit(X, with(solver_from_string(solver), n));
  }
  const Eigen::MatrixXd A = e.eigenvectors().template cast<double>();
  const bool f32 = std::is_same_v<T, float>;
  const double tol = f32 ? 1e-6 : 1e-12;
  const std::string what = solver + (std::is_same_v<T, float> ? " float" : " double") + " rank " + std::to_string(rank);
  EXPECT_LE((A.transpose() * A - Eigen::MatrixXd::Identity(n, n)).cwiseAbs().maxCoeff(), tol) << what;
  if (rank == 1) {  // a_1 = 1/√m (sign convention), to the solver's accuracy
    EXPECT_NEAR(A.col(0).sum() / std::sqrt(double(m)), 1.0, std::max(tol, c.angle * c.angle)) << what;
  }
  // 0 beyond the rank, to rounding of a pattern's squared norm (‖x‖² ≈ 9m = 2,700: float streaming,
  // which sums squares, came to 1.1e-3 on SSE2) or the solver's accuracy (λ₁ ≈ 6)
  const double value_tol = std::max((f32 ? 1e-6 : 1e-14) * 9 * m, 6 * c.angle * c.angle);
  for (int j = rank; j < n; ++j) EXPECT_LE(std::abs(double(e.eigenvalues()[j])), value_tol) << what << " λ" << j + 1;
  for (const int i : {0, 7}) {  // ‖x − m‖ ≤ √m
    const typename Space::Vector x = X.row(i).transpose();
    EXPECT_LE(double(e.residual(x)), std::max(f32 ? 1e-5 : 1e-12, c.angle) * std::sqrt(double(m))) << what << " pattern " << i;
  }
}

TEST_P(EverySolver, OrthonormalOnDataOfLowerRankThanTheSpace) {
  check_rank_deficient<double>(GetParam(), 1);
  check_rank_deficient<float>(GetParam(), 1);
  if (GetParam().name == "gha") {
    const RowMatrixD X = RowMatrixD::Constant(50, 300, 3.0);
    expect_error<NumericalError>([&] { EigenspaceD::fit(X, with(Solver::gha, 3)); }, "eigenspace: the patterns do not vary (all equal)");
    return;
  }
  check_rank_deficient<double>(GetParam(), 0);
  check_rank_deficient<float>(GetParam(), 0);
}

namespace {
const std::vector<SolverCase> kSolvers = {SolverCase{"exact", 1e-9, 1e-9},      SolverCase{"jacobi", 1e-8, 1e-9},
                                          SolverCase{"randomized", 1e-3, 1e-3}, SolverCase{"krylov", 1e-7, 1e-9},
                                          SolverCase{"streaming", 1e-3, 1e-3},  SolverCase{"gha", 1e-2, 0.02}};
}  // namespace
INSTANTIATE_TEST_SUITE_P(Solvers, EverySolver, ::testing::ValuesIn(kSolvers),
                         [](const ::testing::TestParamInfo<SolverCase>& p) { return p.param.name; });

// The battery in both scalars, for every solver: the models run in float (Eigenspace), the
// battery above in double. Against the double exact eigenspace: orthonormal, descending, the sign
// convention, the subspace and eigenvalues to the solver's accuracy (or float's, whichever is
// coarser), and project / reconstruct / residual consistent with one another.
namespace {
template <typename T>
BasicEigenspace<T> fit_as(const std::string& solver, const typename BasicEigenspace<T>::RowMatrix& X, int n) {
  if (solver == "streaming") {
    MatrixStream<T> stream(X);
    return BasicEigenspace<T>::fit_stream(stream, with(Solver::automatic, n), 37);
  }
  return BasicEigenspace<T>::fit(X, with(solver_from_string(solver), n));
}
template <typename T>
class EveryScalar : public ::testing::Test {};
using Scalars = ::testing::Types<double, float>;
class ScalarName {
 public:
  template <typename T>
  static std::string GetName(int) {
    return std::is_same_v<T, float> ? "float" : "double";
  }
};
}  // namespace
TYPED_TEST_SUITE(EveryScalar, Scalars, ScalarName);

TYPED_TEST(EveryScalar, EverySolverHoldsTheBatteryAndProjectsConsistently) {
  using T = TypeParam;
  using Space = BasicEigenspace<T>;
  constexpr bool f32 = std::is_same_v<T, float>;
  constexpr int n = 8;
  const double unit = f32 ? 1e-5 : 1e-12;  // rounding of products of unit vectors
  const double rel = f32 ? 1e-5 : 1e-9;    // relative rounding of a projection or residual
  const RowMatrixD Xd = spectrum_data(300, 500, 11);
  const typename Space::RowMatrix X = Xd.template cast<T>();
  const auto exact = EigenspaceD::fit(Xd, with(Solver::exact, n));
  for (const SolverCase& c : kSolvers) {
    SCOPED_TRACE(c.name);
    const Space e = fit_as<T>(c.name, X, n);
    EXPECT_EQ(e.solver(), c.name);
    const Eigen::MatrixXd A = e.eigenvectors().template cast<double>();
    ASSERT_EQ(A.cols(), n);
    EXPECT_LE((A.transpose() * A - Eigen::MatrixXd::Identity(n, n)).cwiseAbs().maxCoeff(), unit);
    for (int j = 0; j < n; ++j) {
      if (j > 0) {
        EXPECT_GE(e.eigenvalues()[j - 1], e.eigenvalues()[j]) << j;
      }
      Eigen::Index i = 0;
      A.col(j).cwiseAbs().maxCoeff(&i);
      EXPECT_GT(A(i, j), 0) << "largest component of a_" << j + 1 << " must be positive";
    }
    const double angle = largest_principal_angle(A, exact.eigenvectors());
    const double values =
        (e.eigenvalues().template cast<double>() - exact.eigenvalues()).cwiseQuotient(exact.eigenvalues()).cwiseAbs().maxCoeff();
    EXPECT_LE(angle, std::max(c.angle, f32 ? 1e-5 : 0.0));  // float: 5e-7 rad at most here
    EXPECT_LE(values, std::max(c.values, f32 ? 1e-5 : 0.0));
    std::mt19937_64 rng(1);
    std::normal_distribution<double> nd;
    for (int t = 0; t < 5; ++t) {
      typename Space::Vector x = X.row(t).transpose();
      for (Eigen::Index i = 0; i < x.size(); ++i) x[i] += static_cast<T>(nd(rng));  // off the eigenspace
      const typename Space::Vector p = e.project(x);
      const double direct = (x.template cast<double>() - e.reconstruct(p).template cast<double>()).norm();
      typename Space::Vector p2(n);
      const double fast = e.project(x.data(), p2.data());
      EXPECT_NEAR(fast, direct, rel * (1 + direct)) << t;
      EXPECT_NEAR(double(e.residual(x)), direct, rel * (1 + direct)) << t;
      EXPECT_LE((p - p2).template cast<double>().cwiseAbs().maxCoeff(), rel * (1 + p.template cast<double>().norm())) << t;
      // a point of the eigenspace has no residual and projects back onto p
      const typename Space::Vector y = e.reconstruct(p);
      EXPECT_LE(double(e.residual(y)), rel * (1 + y.template cast<double>().norm())) << t;
      EXPECT_LE((e.project(y) - p).template cast<double>().cwiseAbs().maxCoeff(), rel * (1 + p.template cast<double>().norm())) << t;
    }
    const auto P = e.project_all(X);
    const typename Space::Vector p3 = e.project(typename Space::Vector(X.row(3).transpose()));
    EXPECT_LE((P.row(3).transpose().template cast<double>() - p3.template cast<double>()).cwiseAbs().maxCoeff(),
              rel * (1 + p3.template cast<double>().norm()));
  }
}

TEST(Eigenspace, ProjectReconstructResidualConsistent) {
  const RowMatrixD X = spectrum_data(100, 70, 8);
  const auto e = EigenspaceD::fit(X, with(Solver::exact, 5));
  std::mt19937_64 rng(1);
  std::normal_distribution<double> nd;
  for (int t = 0; t < 5; ++t) {
    Eigen::VectorXd x = X.row(t).transpose();
    for (int i = 0; i < x.size(); ++i) x[i] += nd(rng);  // off the eigenspace
    const Eigen::VectorXd p = e.project(x);
    const double direct = (x - e.reconstruct(p)).norm();
    Eigen::VectorXd p2(5);
    const double fast = e.project(x.data(), p2.data());
    EXPECT_NEAR(fast, direct, 1e-9 * (1 + direct));
    EXPECT_NEAR(e.residual(x), direct, 1e-9 * (1 + direct));
    EXPECT_LE((p - p2).cwiseAbs().maxCoeff(), 1e-12);
    // a point of the eigenspace has zero residual and reconstructs exactly
    const Eigen::VectorXd y = e.reconstruct(p);
    EXPECT_NEAR(e.residual(y), 0.0, 1e-9);
    EXPECT_LE((e.project(y) - p).cwiseAbs().maxCoeff(), 1e-9);
  }
  // project_all agrees with project
  const Eigen::MatrixXd P = e.project_all(X);
  EXPECT_LE((P.row(3).transpose() - e.project(X.row(3).transpose())).cwiseAbs().maxCoeff(), 1e-10);
}

TEST(Eigenspace, FloatAgreesWithDouble) {
  const RowMatrixD X = spectrum_data(120, 300, 4);
  const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Xf = X.cast<float>();
  const auto d = EigenspaceD::fit(X, with(Solver::exact, 6));
  const auto f = Eigenspace::fit(Xf, with(Solver::exact, 6));
  EXPECT_LE(largest_principal_angle(d.eigenvectors(), f.eigenvectors().cast<double>()), 1e-3);
  const Eigen::MatrixXf G = f.eigenvectors().transpose() * f.eigenvectors();
  EXPECT_LE((G - Eigen::MatrixXf::Identity(6, 6)).cwiseAbs().maxCoeff(), 1e-5f);
}

// The float solvers end to end on the threaded products (m ≥ 4,096): exact, randomized and block
// Krylov against the double exact eigenspace, each within its own accuracy.
TEST(Eigenspace, FloatSolversOnTheThreadedProductsAgreeWithDouble) {
  const RowMatrixD X = spectrum_data(150, 5003, 6);
  const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Xf = X.cast<float>();
  const auto d = EigenspaceD::fit(X, with(Solver::exact, 6));
  const std::pair<Solver, double> cases[] = {{Solver::exact, 1e-4}, {Solver::krylov, 1e-4}, {Solver::randomized, 1e-3}};
  for (const auto& [s, tol] : cases) {
    const auto f = Eigenspace::fit(Xf, with(s, 6));
    EXPECT_LE(largest_principal_angle(d.eigenvectors(), f.eigenvectors().cast<double>()), tol) << to_string(s);
    EXPECT_NEAR(f.eigenvalues()[0] / d.eigenvalues()[0], 1.0, 1e-4) << to_string(s);
  }
}

// Float block Krylov makes each step in one pass over the patterns up to 3,264 of them
// (LanczosPasses::worth_it) and in two beyond: both sides of the threshold against double exact.
TEST(Eigenspace, FloatKrylovAgreesWithDoubleOnBothSidesOfItsOnePassThreshold) {
  for (const int k : {3264, 3265}) {
    ASSERT_EQ(detail::simd::LanczosPasses::worth_it(k), k == 3264);
    const RowMatrixD X = spectrum_data(k, 50, 23);
    const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Xf = X.cast<float>();
    const auto d = EigenspaceD::fit(X, with(Solver::exact, 5));
    const auto f = Eigenspace::fit(Xf, with(Solver::krylov, 5));
    EXPECT_LE(largest_principal_angle(d.eigenvectors(), f.eigenvectors().cast<double>()), 1e-4) << k;
    EXPECT_NEAR(f.eigenvalues()[0] / d.eigenvalues()[0], 1.0, 1e-4) << k;
    EXPECT_EQ(f.summary().passes, k == 3264 ? 5 + 2 : 2 * 5 + 3) << k;  // q = 5: one pass per step, or two
  }
}

// Block Krylov builds its basis as block Lanczos and takes Rayleigh–Ritz from its own products
// (B = Xcᵀ Q made block by block): on data of rank 4 with a space of 6 blocks of 5 vectors, the
// space runs out after the first block and the later blocks are made of rounding residue. They
// must still be orthogonal to the rest, or the Ritz vectors take their noise: the eigenvectors,
// eigenvalues and the zero tail of the spectrum against the exact solver, in double and (threaded
// products, m ≥ 4,096) in float.
TEST(Eigenspace, KrylovOnDataOfLowerRankThanItsSpaceMatchesExact) {
  for (const int m : {300, 5003}) {
    std::mt19937_64 rng(21);
    std::normal_distribution<double> nd;
    const int k = 120, rank = 4;
    Eigen::MatrixXd Z(k, rank), V(rank, m);
    for (int i = 0; i < Z.size(); ++i) Z.data()[i] = nd(rng) * (1.0 + 3.0 * (i % rank));
    for (int i = 0; i < V.size(); ++i) V.data()[i] = nd(rng);
    RowMatrixD X = Z * V;
    X.array() += 2.0;  // off the origin: the products are centred implicitly
    const auto ref = EigenspaceD::fit(X, with(Solver::exact, 3));
    const auto d = EigenspaceD::fit(X, with(Solver::krylov, 3));
    EXPECT_LE(largest_principal_angle(ref.eigenvectors(), d.eigenvectors()), 1e-9) << m;
    EXPECT_LE((d.eigenvalues() - ref.eigenvalues()).cwiseAbs().maxCoeff(), 1e-9 * ref.eigenvalues()[0]) << m;
    EXPECT_LE((d.eigenvectors().transpose() * d.eigenvectors() - Eigen::MatrixXd::Identity(3, 3)).cwiseAbs().maxCoeff(), 1e-12);
    ASSERT_EQ(d.spectrum().size(), 30) << "6 blocks of n + 2 vectors";
    EXPECT_NEAR(d.spectrum()[3], ref.spectrum()[3], 1e-9 * ref.eigenvalues()[0]) << m;  // the 4th, outside the fit
    EXPECT_LE(d.spectrum().tail(26).cwiseAbs().maxCoeff(), 1e-9 * ref.eigenvalues()[0]) << m;  // beyond the rank: 0
    const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Xf = X.cast<float>();
    const auto f = Eigenspace::fit(Xf, with(Solver::krylov, 3));
    EXPECT_TRUE(f.eigenvectors().allFinite());
    EXPECT_LE(largest_principal_angle(ref.eigenvectors(), f.eigenvectors().cast<double>()), 1e-5) << m;
    EXPECT_LE(f.spectrum().tail(26).cwiseAbs().maxCoeff(), 1e-5 * ref.eigenvalues()[0]) << m;
    // exactly representable data of rank 1 (one pattern differs by 1): the products cancel to exact
    // zeros, which an orthonormalisation of the block alone turns into copies of earlier blocks
    // (this eigenvalue came out 561 instead of 100: the direction counted 5.6 times)
    Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> one =
        Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>::Constant(50, m, 3.0f);
    one.row(7).array() += 1.0f;
    const auto g = Eigenspace::fit(one, with(Solver::krylov, 3));
    EXPECT_NEAR(g.eigenvalues()[0], 0.98 * m / 49.0, 1e-5 * m) << m;  // ‖Xc‖²/(k − 1), Xc = (e₇ − 1/50) 1ᵀ
    EXPECT_LE(g.spectrum().tail(29).cwiseAbs().maxCoeff(), 1e-6 * m) << m;
  }
}

// Block Krylov at the edges of double's range and of its own space. Its products grow with the
// square of the data's scale: at 1e±150 their norms over- or underflowed, every new column looked
// cancelled and was replaced by a random one (1.43 rad from exact). And a space that fills all
// min(k, m) dimensions in less than two whole blocks — 2,000 × 19 with blocks of 10 — got no
// iteration at all (1.42 rad): its last block is now cut to what is left, which makes it exact.
TEST(Eigenspace, KrylovHoldsAtAnyScaleAndWhenItsSpaceFillsTheData) {
  const RowMatrixD X = spectrum_data(120, 700, 13);
  const auto ref = EigenspaceD::fit(X, with(Solver::exact, 6));
  for (const double scale : {1e-150, 1e-90, 1.0, 1e90, 1e150}) {
    const RowMatrixD Xs = X * scale;
    const auto e = EigenspaceD::fit(Xs, with(Solver::krylov, 6));
    EXPECT_LE(largest_principal_angle(ref.eigenvectors(), e.eigenvectors()), 1e-9) << scale;
    EXPECT_NEAR(e.eigenvalues()[0] / (ref.eigenvalues()[0] * scale * scale), 1.0, 1e-12) << scale;
  }
  for (const auto& [k, m] : {std::pair{2000, 19}, std::pair{12, 900}}) {
    const RowMatrixD Y = spectrum_data(k, m, 17);
    const auto exact = EigenspaceD::fit(Y, with(Solver::exact, 8));
    const auto e = EigenspaceD::fit(Y, with(Solver::krylov, 8));
    EXPECT_EQ(e.spectrum().size(), std::min(k, m)) << k << "×" << m << ": the space is all of the data's";
    EXPECT_LE(largest_principal_angle(exact.eigenvectors(), e.eigenvectors()), 1e-9) << k << "×" << m;
    EXPECT_LE((e.eigenvalues() - exact.eigenvalues()).cwiseAbs().maxCoeff(), 1e-10 * exact.eigenvalues()[0]);
  }
}

// The float projection's fused kernel (one pass over x per block of up to 8 or 12 columns, 4 to 16
// values at a time) against the same products in double: every block count (up to 21 columns:
// n + 1 with the novelty tests' 20 eigenvectors) and lengths that are not multiples of 16.
TEST(Eigenspace, FloatProjectionMatchesDoubleProducts) {
  for (const int dim : {700, 1013}) {
    for (const int n : {1, 5, 11, 12, 20}) {
      const RowMatrixD X = spectrum_data(60, dim, 3);
      const Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Xf = X.cast<float>();
      const auto e = Eigenspace::fit(Xf, with(Solver::exact, n));
      const Eigen::VectorXf x = Xf.row(9).transpose() + Eigen::VectorXf::Constant(dim, 0.25f);  // off the eigenspace
      Eigen::VectorXf p(n);
      const float residual = e.project(x.data(), p.data());
      const Eigen::MatrixXd A = e.eigenvectors().cast<double>();
      const Eigen::VectorXd c = x.cast<double>() - e.mean().cast<double>();
      const Eigen::VectorXd want = A.transpose() * c;
      const double scale = c.norm();
      EXPECT_LE((p.cast<double>() - want).cwiseAbs().maxCoeff(), 1e-5 * scale) << dim << " " << n;
      EXPECT_NEAR(residual, (c - A * want).norm(), 1e-3 * scale) << dim << " " << n;
    }
  }
}

// The residual of a pattern near the mean but far from the origin — an energy-normalised image:
// ‖x‖² ~ dim, ‖x − m‖ ≈ 2 or 67, the residual 0.03 … 3 — against its construction
// x = m + A p₀ + ε u, u ⟂ A. Summing xᵀx − 2mᵀx + mᵀm in float lanes left errors of ~1e-3 … 0.1
// in r² (the residual of a noise-free training frame came out anywhere between 0 and 1.5× its
// value); centred but summed in float over the whole pattern, up to 4.6e-7 ‖x − m‖²; with the
// lanes added in double per block, ≤ 2.6e-8 ‖x − m‖² here.
TEST(Eigenspace, FloatResidualOfAPatternFarFromTheOriginIsExact) {
  const int dim = 27648, n = 20, k = 120;
  std::mt19937_64 rng(11);
  std::normal_distribution<double> nd;
  // 30 directions with decaying weights, plus noise, about a mean of ~1 per value
  Eigen::MatrixXd Z(k, 30), V(30, dim), X(k, dim);
  for (int i = 0; i < Z.size(); ++i) Z.data()[i] = nd(rng) * 3.0 / (1 + i / k);
  for (auto& v : V.reshaped()) v = nd(rng) / 100;
  X = Z * V;
  for (auto& v : X.reshaped()) v += 1 + 0.01 * nd(rng);
  const auto e = Eigenspace::fit(Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>(X.cast<float>()),
                                 with(Solver::exact, n));
  const Eigen::MatrixXd A = e.eigenvectors().cast<double>();
  const Eigen::VectorXd m = e.mean().cast<double>();
  Eigen::VectorXf p(n);
  for (const double spread : {0.5, 15.0})  // ‖x − m‖ ≈ 2.2 and ≈ 67 (‖x‖ ≈ 166)
    for (const double eps : {0.03, 0.3, 3.0}) {
      Eigen::VectorXd u(dim), p0(n);
      for (auto& v : u) v = nd(rng);
      for (auto& v : p0) v = spread * nd(rng);
      u -= A * (A.transpose() * u);
      const Eigen::VectorXf x = (m + A * p0 + eps * u.normalized()).cast<float>();
      // the truth for the float pattern as given (its rounding moves the residual by ~1e-5)
      const Eigen::VectorXd c = x.cast<double>() - m, want = A.transpose() * c;
      const double truth = (c - A * want).norm();
      ASSERT_NEAR(truth, eps, 1e-3 + 1e-3 * eps);
      const double residual = e.project(x.data(), p.data());
      EXPECT_NEAR(residual * residual, truth * truth, 1e-7 * c.squaredNorm()) << spread << " " << eps;
      EXPECT_LE((p.cast<double>() - want).cwiseAbs().maxCoeff(), 1e-4 * (1 + spread)) << spread << " " << eps;
    }
}

// The float products the randomized and Krylov solvers run on (kernels.hpp): every shape's odd
// edges — row counts that leave a remainder of the 2- and 8-row blocks, widths off the 4- to 16-value
// vectors and across the threads' chunks and spans, 1 to 60 columns (beyond the 6 or 12 held in
// registers) and a pattern matrix with a row stride of its own — against the same products in double.
TEST(EigenspaceKernels, SkinnyFloatProductsMatchDoubleProducts) {
  using RowF = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  struct Case {
    int k, m, l;
  };
  for (const Case c : {Case{1, 1, 1}, Case{2, 15, 3}, Case{3, 17, 12}, Case{9, 100, 13}, Case{17, 4111, 5},
                       Case{64, 9000, 25}, Case{71, 20000, 60}, Case{130, 33, 10},
                       Case{5, 40000, 3}}) {  // (the last: two spans per thread's chunk)
    RowF storage(c.k, c.m + 5);  // the patterns are a block of it: row stride m + 5
    for (Eigen::Index i = 0; i < storage.size(); ++i) storage.data()[i] = u(rng);
    const Eigen::Ref<const RowF> X = storage.leftCols(c.m);
    Eigen::MatrixXf Q(c.m, c.l), Y(c.k, c.l);
    for (Eigen::Index i = 0; i < Q.size(); ++i) Q.data()[i] = u(rng);
    for (Eigen::Index i = 0; i < Y.size(); ++i) Y.data()[i] = u(rng);
    const Eigen::MatrixXd Xd = X.cast<double>();
    const Eigen::MatrixXd want_xq = Xd * Q.cast<double>(), want_xty = Xd.transpose() * Y.cast<double>();
    const std::string what = std::to_string(c.k) + "×" + std::to_string(c.m) + ", l " + std::to_string(c.l);
    // float sums of up to m (or k) terms of size ≤ 1: rounding ~ 1e-7 × the number of terms
    const double tol_xq = 1e-6 * c.m + 1e-6, tol_xty = 1e-6 * c.k + 1e-6;
    EXPECT_LE((detail::times(X, Q).cast<double>() - want_xq).cwiseAbs().maxCoeff(), tol_xq) << what;
    EXPECT_LE((detail::times_t(X, Y).cast<double>() - want_xty).cwiseAbs().maxCoeff(), tol_xty) << what;
    Eigen::MatrixXd spans = Eigen::MatrixXd::Constant(c.m, c.l, std::nan(""));
    Eigen::VectorXi visits = Eigen::VectorXi::Zero(c.m);
    detail::times_t_spans(X, Y, [&](int, Eigen::Index s, Eigen::MatrixXd& S) {
      ASSERT_EQ(S.cols(), c.l);
      spans.middleRows(s, S.rows()) = S;
      visits.segment(s, S.rows()).array() += 1;
    });
    EXPECT_EQ(visits.minCoeff(), 1) << what;  // every row of Xᵀ Y once
    EXPECT_EQ(visits.maxCoeff(), 1) << what;
    EXPECT_LE((spans - want_xty).cwiseAbs().maxCoeff(), tol_xty) << what;
  }
}

// The float Gram matrix of the exact solver (kernels.hpp, centred_gram): pattern counts that leave
// a remainder of the row groups and column tiles (24 and 4 with AVX2; 1 to 401), widths off the
// 8-value blocks and the 256-column panels, enough work for the threads (130 × 40,000), a row
// stride of its own and an offset the centring must remove — against the same centred values
// summed in double.
TEST(EigenspaceKernels, FloatGramMatchesTheDoubleGramOfTheCentredPatterns) {
  using RowF = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  std::mt19937 rng(11);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  struct Case {
    int k, m;
  };
  for (const Case c : {Case{1, 9}, Case{2, 3}, Case{5, 1}, Case{23, 255}, Case{24, 256}, Case{25, 257}, Case{49, 5003},
                       Case{130, 40000}, Case{401, 999}}) {
    RowF storage(c.k, c.m + 3);  // row stride m + 3
    for (Eigen::Index i = 0; i < storage.size(); ++i) storage.data()[i] = 10.0f + u(rng) * (1.0f + float(i % 7));
    const Eigen::Ref<const RowF> X = storage.leftCols(c.m);
    const Eigen::VectorXf mean = X.colwise().mean().transpose();
    // the centred values as the kernel forms them (in float), then every sum in double
    const Eigen::MatrixXd Xc = (X.rowwise() - mean.transpose()).cast<double>();
    const Eigen::MatrixXd want = Xc * Xc.transpose(), bound = Xc.cwiseAbs() * Xc.cwiseAbs().transpose();
    const Eigen::MatrixXd G = detail::centred_gram(X, mean);
    const std::string what = std::to_string(c.k) + "×" + std::to_string(c.m);
    ASSERT_EQ(G.rows(), c.k) << what;
    ASSERT_EQ(G.cols(), c.k) << what;
    EXPECT_EQ(G, G.transpose()) << what;
    // float sums of at most 256 terms, added in double: |error| ≤ 256 ε Σ|terms|
    EXPECT_LE(((G - want).cwiseAbs() - 256 * 6e-8 * bound).maxCoeff(), 1e-12) << what;
    EXPECT_EQ(G, detail::centred_gram(X, mean)) << what;  // the same bits again
  }
}

// Block Krylov's one-pass steps (kernels.hpp, LanczosPasses): Z = Xcᵀ Q and W = Xc (s Z) from one
// read of each panel — pattern counts off the 24-row groups (and the flushes to
// double every 16 of them: 401, 800), widths off the 3-column Z tiles, the 8-value blocks, the
// panels and the threads' chunks, fewer columns than the passes were made for, a row stride of
// its own and an offset the centring must remove — against the centred values in double.
TEST(EigenspaceKernels, LanczosPassesMatchTheDoubleProductsOfTheCentredPatterns) {
  using RowF = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
  std::mt19937 rng(13);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  struct Case {
    int k, m, b, cols;
  };
  for (const Case c : {Case{1, 7, 3, 3}, Case{2, 1, 1, 1}, Case{5, 241, 10, 10}, Case{23, 239, 10, 7}, Case{24, 240, 4, 4},
                       Case{25, 5003, 13, 13}, Case{130, 40000, 10, 10}, Case{401, 999, 10, 9}, Case{800, 97, 5, 5}}) {
    RowF storage(c.k, c.m + 3);  // row stride m + 3
    for (Eigen::Index i = 0; i < storage.size(); ++i) storage.data()[i] = 10.0f + u(rng) * (1.0f + float(i % 5));
    const Eigen::Ref<const RowF> X = storage.leftCols(c.m);
    const Eigen::VectorXf mean = X.colwise().mean().transpose();
    const Eigen::MatrixXd Xc = (X.rowwise() - mean.transpose()).cast<double>(), A = Xc.cwiseAbs();
    Eigen::MatrixXd Q(c.k, c.cols);
    for (Eigen::Index i = 0; i < Q.size(); ++i) Q.data()[i] = static_cast<float>(u(rng));  // exact in float
    detail::simd::LanczosPasses passes(X.data(), X.outerStride(), c.k, c.m, mean.data(), c.b);
    const std::string what = std::to_string(c.k) + "×" + std::to_string(c.m) + ", " + std::to_string(c.cols) + " of " +
                             std::to_string(c.b) + " columns";
    // float sums of at most 256 terms (W: a panel's columns; Z: 16 row groups, 48 per lane), then double
    const double eps = 256 * 6e-8;
    const double s = 0.125;
    for (const bool want_w : {true, false}) {
      Eigen::MatrixXd Z = Eigen::MatrixXd::Constant(c.m, c.cols, std::nan(""));
      const Eigen::MatrixXd W = passes.run(c.cols, Q.data(), c.k, Z.data(), c.m, s, want_w);
      const Eigen::MatrixXd want_z = Xc.transpose() * Q;
      EXPECT_LE(((Z - want_z).cwiseAbs() - eps * A.transpose() * Q.cwiseAbs()).maxCoeff(), 1e-12) << what;
      if (!want_w) {
        EXPECT_EQ(W.size(), 0) << what;
        continue;
      }
      ASSERT_EQ(W.rows(), c.k) << what;
      ASSERT_EQ(W.cols(), c.cols) << what;
      // the kernel's V is s Z rounded to float
      const Eigen::MatrixXd Vs = (s * Z).cast<float>().cast<double>();
      EXPECT_LE(((W - Xc * Vs).cwiseAbs() - eps * A * Vs.cwiseAbs()).maxCoeff(), 1e-12) << what;
      Eigen::MatrixXd Z2(c.m, c.cols);
      const Eigen::MatrixXd W2 = passes.run(c.cols, Q.data(), c.k, Z2.data(), c.m, s, true);
      EXPECT_EQ(W2, W) << what;  // the same bits again
      EXPECT_EQ(Z2, Z) << what;
    }
  }
}

TEST(Eigenspace, ExplainedVarianceSumsToOneWithAllComponents) {
  const RowMatrixD X = spectrum_data(40, 12, 2);
  const auto e = EigenspaceD::fit(X, with(Solver::exact, 12));
  EXPECT_NEAR(e.explained_variance_ratio().sum(), 1.0, 1e-10);
}

TEST(Eigenspace, BadInputIsRefusedWithAReason) {
  RowMatrixD one = spectrum_data(1, 10, 1);
  expect_error<OptionError>([&] { EigenspaceD::fit(one, with(Solver::exact, 1)); }, "eigenspace: need at least 2 patterns, got 1");
  RowMatrixD X = spectrum_data(10, 5, 1);
  expect_error<OptionError>([&] { EigenspaceD::fit(X, with(Solver::exact, 6)); }, "EigenspaceOptions.components: 6 components need more than 5 (k−1 = 9 patterns, m = 5 values); use fewer components");
  X(3, 2) = std::numeric_limits<double>::quiet_NaN();
  expect_error<NumericalError>([&] { EigenspaceD::fit(X, with(Solver::exact, 2)); }, "eigenspace: the patterns contain NaN or Inf");
  EigenspaceOptions bad = with(Solver::gha, 2);
  bad.gha_rate = 3;
  expect_error<OptionError>([&] { EigenspaceD::fit(spectrum_data(10, 5, 1), bad); }, "EigenspaceOptions.gha_rate: must be in (0, 2)");
  expect_error<OptionError>([&] { solver_from_string("jacobian-ish"); }, "EigenspaceOptions.solver: 'jacobian-ish' is not one of auto, exact");
  const auto e = EigenspaceD::fit(spectrum_data(10, 5, 1), with(Solver::exact, 2));
  expect_error<OptionError>([&] { e.project(Eigen::VectorXd::Zero(4)); }, "eigenspace: a pattern of 4 values, the eigenspace has 5");
}

// symmetric_eigen against Eigen's SelfAdjointEigenSolver and the definition S u = λ u: random,
// rank-deficient (a Gram matrix of 30 centred patterns), clustered (repeated eigenvalues),
// diagonal, scaled by 1e±150 and zero matrices, a few vectors wanted or all; the vectors
// orthonormal, Uᵀ W consistent; NaN and Inf refused.
TEST(SymmetricEigen, MatchesTheReferenceSolverAndTheDefinition) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g;
  auto random = [&](Eigen::Index r, Eigen::Index c) {
    Eigen::MatrixXd M(r, c);
    for (Eigen::Index i = 0; i < M.size(); ++i) M.data()[i] = g(rng);
    return M;
  };
  std::vector<std::pair<std::string, Eigen::MatrixXd>> cases;
  {
    const Eigen::MatrixXd A = random(120, 120);
    cases.emplace_back("random", A + A.transpose());
    Eigen::MatrixXd X = random(30, 200);
    X.rowwise() -= X.colwise().mean();
    cases.emplace_back("gram", X * X.transpose() * 40.0 / 30);  // rank 29, one eigenvalue ~0
    const Eigen::MatrixXd Q = Eigen::HouseholderQR<Eigen::MatrixXd>(random(80, 80)).householderQ();
    Eigen::VectorXd l(80);
    for (int i = 0; i < 80; ++i) l[i] = i < 40 ? 1.0 : i < 70 ? 2.0 : 5.0 + i;  // clusters
    cases.emplace_back("clustered", Q * l.asDiagonal() * Q.transpose());
    cases.emplace_back("diagonal", Eigen::VectorXd::LinSpaced(50, 3, -2).asDiagonal().toDenseMatrix());
    cases.emplace_back("huge", cases[0].second * 1e150);
    cases.emplace_back("tiny", cases[0].second * 1e-150);
    cases.emplace_back("zero", Eigen::MatrixXd::Zero(10, 10));
    cases.emplace_back("one", Eigen::MatrixXd::Constant(1, 1, -2.5));
  }
  for (const auto& [name, S] : cases) {
    for (const Eigen::Index top : {std::min<Eigen::Index>(S.rows(), 7), S.rows()}) {  // rotations replayed; Z formed
      const Eigen::Index n = S.rows();
      const Eigen::MatrixXd W = random(n, 3);
      const detail::SymmetricEigen r = detail::symmetric_eigen(S, top, W);
      ASSERT_TRUE(r.converged) << name;
      const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> ref(S);
      const double big = std::max(S.cwiseAbs().maxCoeff(), 1e-300);
      EXPECT_LE((r.values - ref.eigenvalues()).cwiseAbs().maxCoeff(), 1e-12 * n * big) << name;
      ASSERT_EQ(r.vectors.cols(), top);
      const Eigen::MatrixXd I = Eigen::MatrixXd::Identity(top, top);
      EXPECT_LE((r.vectors.transpose() * r.vectors - I).cwiseAbs().maxCoeff(), 1e-12) << name;
      for (Eigen::Index j = 0; j < top; ++j) {  // S u = λ u
        const double lambda = r.values[n - top + j];
        EXPECT_LE((S * r.vectors.col(j) - lambda * r.vectors.col(j)).norm(), 1e-12 * n * big) << name << " " << j;
      }
      // Uᵀ W: ‖Uᵀw‖ = ‖w‖ (U orthogonal), and on a simple eigenvalue the reference's projection up to sign
      for (int c = 0; c < 3; ++c)
        EXPECT_NEAR(r.projected.col(c).norm(), W.col(c).norm(), 1e-12 * W.col(c).norm()) << name;
      const Eigen::MatrixXd want = ref.eigenvectors().transpose() * W;
      for (Eigen::Index i = 0; i < n; ++i) {
        const double below = i > 0 ? r.values[i] - r.values[i - 1] : INFINITY;
        const double gap = std::min(below, i + 1 < n ? r.values[i + 1] - r.values[i] : INFINITY);
        if (gap < 1e-6 * big) continue;
        const double sign = r.projected.row(i).dot(want.row(i)) < 0 ? -1 : 1;
        EXPECT_LE((r.projected.row(i) - sign * want.row(i)).cwiseAbs().maxCoeff(), 1e-8 * W.norm())
            << name << " row " << i;
      }
    }
  }
  Eigen::MatrixXd bad = cases[0].second;
  bad(7, 3) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(detail::symmetric_eigen(bad, 4).converged);
  bad(7, 3) = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(detail::symmetric_eigen(bad, 4, Eigen::MatrixXd::Ones(120, 1)).converged);
  const detail::SymmetricEigen none = detail::symmetric_eigen(Eigen::MatrixXd(0, 0), 3);
  EXPECT_TRUE(none.converged);
  EXPECT_EQ(none.values.size(), 0);
}

// fit_rows: the folds of a cross-validation from one Gram matrix give what fitting each fold's
// rows gives, in double and float; the Gram matrix is made on the first call only; the
// covariance route (m < k) fits the rows themselves (bit-identical); a row outside X is refused.
TEST(Eigenspace, FitRowsOfFoldsMatchesFittingTheirRows) {
  const RowMatrixD X = spectrum_data(120, 400, 12);
  Eigen::MatrixXd gram;
  for (int fold = 0; fold < 3; ++fold) {
    std::vector<Eigen::Index> rows;
    for (Eigen::Index i = 0; i < X.rows(); ++i)
      if (i % 3 != fold) rows.push_back(i);
    RowMatrixD Xf(static_cast<Eigen::Index>(rows.size()), X.cols());
    for (std::size_t t = 0; t < rows.size(); ++t) Xf.row(static_cast<Eigen::Index>(t)) = X.row(rows[t]);
    const auto want = EigenspaceD::fit(Xf, with(Solver::automatic, 7));
    const auto got = EigenspaceD::fit_rows(X, rows, with(Solver::automatic, 7), gram);
    ASSERT_EQ(gram.rows(), X.rows());
    EXPECT_EQ(got.samples(), want.samples());
    EXPECT_LE(largest_principal_angle(got.eigenvectors(), want.eigenvectors()), 1e-9) << fold;
    EXPECT_LE((got.eigenvectors() - want.eigenvectors()).cwiseAbs().maxCoeff(), 1e-9) << "sign convention";
    EXPECT_LE((got.mean() - want.mean()).cwiseAbs().maxCoeff(), 1e-12);
    for (int j = 0; j < 7; ++j) EXPECT_NEAR(got.eigenvalues()[j], want.eigenvalues()[j], 1e-9 * want.eigenvalues()[0]);
    ASSERT_EQ(got.spectrum().size(), want.spectrum().size());
    EXPECT_LE((got.spectrum() - want.spectrum()).cwiseAbs().maxCoeff(), 1e-9 * want.spectrum()[0]);
    EXPECT_NEAR(got.total_variance(), want.total_variance(), 1e-10 * want.total_variance());
    // float: the Gram matrix in float products, as fit() makes it
    const Eigenspace::RowMatrix Xs = X.cast<float>(), Xfs = Xf.cast<float>();
    Eigen::MatrixXd gram_f;
    const auto wf = Eigenspace::fit(Xfs, with(Solver::automatic, 7));
    const auto gf = Eigenspace::fit_rows(Xs, rows, with(Solver::automatic, 7), gram_f);
    EXPECT_LE(largest_principal_angle(gf.eigenvectors().cast<double>(), wf.eigenvectors().cast<double>()), 1e-4) << fold;
    EXPECT_NEAR(gf.eigenvalues()[6], wf.eigenvalues()[6], 1e-4 * wf.eigenvalues()[0]);
  }
  // all rows in order: fit() bit for bit, and its Gram matrix kept
  std::vector<Eigen::Index> every(static_cast<std::size_t>(X.rows()));
  std::iota(every.begin(), every.end(), Eigen::Index{0});
  Eigen::MatrixXd fresh;
  const auto whole = EigenspaceD::fit_rows(X, every, with(Solver::automatic, 7), fresh);
  EXPECT_TRUE((whole.basis().array() == EigenspaceD::fit(X, with(Solver::automatic, 7)).basis().array()).all());
  EXPECT_LE((fresh - gram).cwiseAbs().maxCoeff(), 0.0);
  const Eigen::MatrixXd kept = gram;
  const std::vector<Eigen::Index> some = {0, 5, 9, 14, 3, 77, 100, 101, 55, 56, 57, 2};
  EigenspaceD::fit_rows(X, some, with(Solver::exact, 3), gram);
  EXPECT_TRUE((gram.array() == kept.array()).all()) << "made once, then reused";
  // m < k: the covariance route, the rows fitted as they are
  const RowMatrixD tall = spectrum_data(90, 20, 4);
  const std::vector<Eigen::Index> half = {1, 3, 5, 7, 9, 11, 13, 15, 17, 19, 21, 23, 25, 27, 29, 31, 33, 35, 37, 39,
                                          41, 43, 45, 47, 49, 51, 53, 55, 57, 59};
  RowMatrixD Th(30, 20);
  for (int t = 0; t < 30; ++t) Th.row(t) = tall.row(half[static_cast<std::size_t>(t)]);
  Eigen::MatrixXd unused;
  const auto a = EigenspaceD::fit_rows(tall, half, with(Solver::exact, 4), unused);
  const auto b = EigenspaceD::fit(Th, with(Solver::exact, 4));
  EXPECT_TRUE((a.basis().array() == b.basis().array()).all());
  EXPECT_EQ(unused.size(), 0);
  expect_error<OptionError>([&] { EigenspaceD::fit_rows(X, {0, 1, 120}, with(Solver::exact, 1), gram); }, "fit_rows: row 120 is not one of the 120 patterns");
  expect_error<OptionError>([&] { EigenspaceD::fit_rows(X, {0, -1, 2}, with(Solver::exact, 1), gram); }, "fit_rows: row -1 is not one of the 120 patterns");
  expect_error<OptionError>([&] { EigenspaceD::fit_rows(X, {4}, with(Solver::exact, 1), gram); }, "eigenspace: need at least 2 patterns, got 1");  // one pattern
  const std::string not_its_gram = "fit_rows: `gram` is not the Gram matrix of these patterns (made for another X?)";
  Eigen::MatrixXd other = gram;  // made for other patterns of the same count
  EigenspaceD::fit_rows(RowMatrixD(2 * X), every, with(Solver::exact, 2), other = Eigen::MatrixXd());
  expect_error<OptionError>([&] { EigenspaceD::fit_rows(X, some, with(Solver::exact, 2), other); }, not_its_gram);
  expect_error<OptionError>([&] { EigenspaceD::fit_rows(X, every, with(Solver::exact, 2), other); }, not_its_gram);
  const RowMatrixD reversed = X.colwise().reverse();  // the same patterns in another order
  EigenspaceD::fit_rows(reversed, every, with(Solver::exact, 2), other = Eigen::MatrixXd());
  expect_error<OptionError>([&] { EigenspaceD::fit_rows(X, some, with(Solver::exact, 2), other); }, not_its_gram);
}

// set_online_threads(2): the float projection's pass split over the caller and a helper thread
// gives the bits of the single-threaded pass — for lengths on and off the split's 1,024-value
// blocks, with the helper spinning or asleep (spin 0: every call wakes it, or runs both halves
// itself when it is late), and from several callers at once (one of them gets the helper, the
// others run both halves).
TEST(Eigenspace, TwoOnlineThreadsGiveTheBitsOfOne) {
  struct Reset {
    ~Reset() { set_online_threads(1); }
  } reset;
  EXPECT_THROW(set_online_threads(0), OptionError);
  EXPECT_THROW(set_online_threads(3), OptionError);
  EXPECT_THROW(set_online_threads(2, std::chrono::microseconds(-1)), OptionError);
  std::mt19937_64 rng(5);
  std::normal_distribution<float> nd;
  for (const int dim : {27648, 20000 + 3}) {
    const int n = dim == 27648 ? 8 : 20;
    Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> X(30, dim);
    for (auto& v : X.reshaped()) v = 1 + nd(rng);
    const auto e = Eigenspace::fit(X, with(Solver::randomized, n));
    std::vector<Eigen::VectorXf> xs(40, Eigen::VectorXf(dim));
    for (auto& x : xs)
      for (auto& v : x) v = 1 + nd(rng);
    set_online_threads(1);
    std::vector<Eigen::VectorXf> want(xs.size(), Eigen::VectorXf(n));
    std::vector<float> want_r(xs.size());
    for (std::size_t i = 0; i < xs.size(); ++i) want_r[i] = e.project(xs[i].data(), want[i].data());
    for (const auto spin : {std::chrono::microseconds(1000), std::chrono::microseconds(0)}) {
      set_online_threads(2, spin);
      EXPECT_EQ(online_threads(), 2);
      Eigen::VectorXf p(n);
      for (int round = 0; round < 5; ++round)
        for (std::size_t i = 0; i < xs.size(); ++i) {
          ASSERT_EQ(e.project(xs[i].data(), p.data()), want_r[i]) << dim << " " << i;
          ASSERT_EQ(p, want[i]) << dim << " " << i;
        }
      std::vector<std::thread> callers;
      std::atomic<int> wrong{0};
      for (int t = 0; t < 3; ++t)
        callers.emplace_back([&, t] {
          Eigen::VectorXf q(n);
          for (int round = 0; round < 20; ++round)
            for (std::size_t i = t; i < xs.size(); i += 3)
              if (e.project(xs[i].data(), q.data()) != want_r[i] || q != want[i]) ++wrong;
        });
      for (auto& c : callers) c.join();
      EXPECT_EQ(wrong.load(), 0) << dim;
    }
    set_online_threads(1);
    EXPECT_EQ(online_threads(), 1);
  }
}
