// The B-spline basis and the fuzzy controller: invariants, closed forms, scipy, training.
#include "eigenskill/bspline.hpp"

#include <Eigen/Cholesky>

#include "helpers.hpp"

using namespace eigenskill;
using namespace testing_helpers;

namespace {
KnotVector random_knots(int order, int count, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(0.0, 1.0);
  // uniform interior knots, each moved by up to ±0.4 of a spacing: non-uniform, never degenerate
  const int nint = count - order;
  std::vector<double> in(static_cast<std::size_t>(nint));
  for (int i = 0; i < nint; ++i) in[static_cast<std::size_t>(i)] = -1 + 3 * (i + 1 + 0.8 * (u(rng) - 0.5)) / (nint + 1);
  return KnotVector::with_interior(order, -1.0, 2.0, in);
}

double sin2pix2(double x) { return std::sin(2 * M_PI * x * x); }
}  // namespace

TEST(Basis, PartitionOfUnityAndNonNegativeForOrders1To5) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> u(-1.0, 2.0);
  for (int order = 1; order <= 5; ++order)
    for (int trial = 0; trial < 20; ++trial) {
      const KnotVector k = random_knots(order, order + 1 + trial % 9, rng);
      for (int s = 0; s < 50; ++s) {
        const double x = s == 0 ? -1.0 : s == 1 ? 2.0 : u(rng);
        const auto all = k.basis_all(x);
        double sum = 0;
        for (double v : all) {
          EXPECT_GE(v, -1e-15);
          sum += v;
        }
        EXPECT_NEAR(sum, 1.0, 1e-12) << "order " << order << " x " << x;
      }
    }
}

TEST(Basis, ClosedFormLowOrders) {
  // order 1: indicator of [t_i, t_{i+1})
  const KnotVector k1 = KnotVector::uniform(1, 4, 0, 4);
  EXPECT_EQ(k1.basis_all(1.5), (std::vector<double>{0, 1, 0, 0}));
  // order 2: hat functions
  const KnotVector k2 = KnotVector::uniform(2, 5, 0, 4);
  const auto h = k2.basis_all(1.25);
  EXPECT_NEAR(h[1], 0.75, 1e-15);
  EXPECT_NEAR(h[2], 0.25, 1e-15);
  // order 3, the paper's: the uniform quadratic B-spline on knots 0,1,2,3
  const KnotVector k3(3, {0, 0, 0, 1, 2, 3, 4, 4, 4});
  for (double x : {0.3, 1.0, 1.7, 2.0, 2.9}) {
    const double want = x < 1 ? x * x / 2 : x < 2 ? (-2 * x * x + 6 * x - 3) / 2 : (3 - x) * (3 - x) / 2;
    EXPECT_NEAR(k3.basis_all(x)[2], want, 1e-14) << x;
  }
  EXPECT_EQ(k3.span(4.0), 5);  // right end belongs to the last span
  EXPECT_EQ(k3.basis_all(4.0).back(), 1.0);
}

TEST(Basis, MatchesScipyBSpline) {
  const TempDir dir("bspline_ref");
  const std::vector<KnotVector> cases = {KnotVector(3, {0, 0, 0, 0.1, 0.25, 0.25, 0.7, 1, 1, 1}),
                                         KnotVector(4, {-2, -2, -2, -2, -1, 0.5, 3, 3, 3, 3}),
                                         KnotVector::uniform(3, 11, 0, 1), KnotVector(5, {0, 0, 0, 0, 0, 1, 1, 1, 1, 1})};
  for (std::size_t c = 0; c < cases.size(); ++c) {
    const auto& k = cases[c];
    Eigen::MatrixXd x(41, 1);
    for (int i = 0; i <= 40; ++i) x(i, 0) = k.lower() + (k.upper() - k.lower()) * i / 40.0;
    Eigen::MatrixXd t(static_cast<Eigen::Index>(k.knots().size()), 1);
    for (std::size_t i = 0; i < k.knots().size(); ++i) t(static_cast<Eigen::Index>(i), 0) = k.knots()[i];
    write_matrix(dir / "t.bin", t);
    write_matrix(dir / "x.bin", x);
    run_python("bspline_ref.py", (dir / "t.bin").string() + " " + std::to_string(k.order()) + " " +
                                     (dir / "x.bin").string() + " " + dir.string());
    const Eigen::MatrixXd ref = read_matrix(dir / "basis.bin");
    ASSERT_EQ(ref.cols(), k.count());
    for (int i = 0; i <= 40; ++i) {
      const auto all = k.basis_all(x(i, 0));
      for (int j = 0; j < k.count(); ++j) EXPECT_NEAR(all[static_cast<std::size_t>(j)], ref(i, j), 1e-12) << c << " " << i << " " << j;
    }
  }
}

TEST(Basis, DerivativesMatchFiniteDifferences) {
  std::mt19937_64 rng(3);
  for (int order = 1; order <= 5; ++order) {
    const KnotVector k = random_knots(order, order + 4, rng);
    for (double x : {-0.77, 0.13, 0.61, 1.42}) {
      double v[kMaxOrder], d[kMaxOrder], vp[kMaxOrder], vm[kMaxOrder];
      const int f = k.basis(x, v, d);
      const double h = 1e-6;
      if (k.span(x + h) != k.span(x - h)) continue;  // a knot inside the stencil
      k.basis(x + h, vp);
      k.basis(x - h, vm);
      for (int r = 0; r < order; ++r) EXPECT_NEAR(d[r], (vp[r] - vm[r]) / (2 * h), 1e-5) << order << " " << f;
    }
  }
}

TEST(Knots, InvalidKnotVectorsAreRefused) {
  EXPECT_THROW(KnotVector(0, {0, 1}), OptionError);
  EXPECT_THROW(KnotVector(3, {0, 0, 0, 0.5, 0.4, 1, 1, 1}), OptionError);        // decreasing
  EXPECT_THROW(KnotVector(3, {0, 0, 0.1, 0.5, 1, 1, 1}), OptionError);           // not clamped
  EXPECT_THROW(KnotVector(3, {0, 0, 0, 0.5, 0.5, 0.5, 0.5, 1, 1, 1}), OptionError);  // multiplicity > order
  EXPECT_THROW(KnotVector(3, {0, 0, 0, NAN, 1, 1, 1}), OptionError);
  EXPECT_THROW(KnotVector(2, {1, 1, 1, 1}), OptionError);                          // empty range
  EXPECT_THROW(KnotVector::uniform(3, 2, 0, 1), OptionError);
  EXPECT_NO_THROW(KnotVector(3, {0, 0, 0, 0.5, 0.5, 0.5, 1, 1, 1}));                          // multiplicity = order
}

TEST(Knots, QuantileKnotsFollowTheData) {
  std::vector<double> data;
  for (int i = 0; i < 1000; ++i) data.push_back(std::pow(i / 999.0, 3));
  const auto k = KnotVector::quantiles(3, 7, data, 0, 1);
  const auto in = k.interior();
  ASSERT_EQ(in.size(), 4u);
  EXPECT_NEAR(in[1], std::pow(0.4, 3), 1e-3);
}

TEST(Controller, ReproducesAnyFunctionInItsSplineSpace) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1, 2);
  std::vector<KnotVector> knots = {random_knots(3, 6, rng), random_knots(2, 4, rng), random_knots(3, 5, rng)};
  BsplineController truth(knots, 2);
  for (Eigen::Index i = 0; i < truth.control_vertices().size(); ++i) truth.control_vertices().data()[i] = u(rng);
  Eigen::MatrixXd P(600, 3);
  for (Eigen::Index i = 0; i < P.size(); ++i) P.data()[i] = u(rng);
  const Eigen::MatrixXd Y = truth.evaluate_all(P);
  for (int dense_limit : {100000, 0}) {  // dense Cholesky and conjugate gradients
    BsplineController c(knots, 2);
    TrainingOptions o;
    o.smoothness = 0;
    o.dense_limit = dense_limit;
    o.cg_tolerance = 1e-13;
    o.cg_max_iterations = 5000;
    const auto s = train(c, P, Y, o);
    EXPECT_LE(s.final_rms.maxCoeff(), 1e-8) << dense_limit;
    Eigen::MatrixXd Pt(50, 3);
    for (Eigen::Index i = 0; i < Pt.size(); ++i) Pt.data()[i] = u(rng);
    EXPECT_LE((c.evaluate_all(Pt) - truth.evaluate_all(Pt)).cwiseAbs().maxCoeff(), 1e-7) << dense_limit;
  }
}

TEST(Controller, EvaluateIsTheExplicitTensorProductSum) {
  // Each evaluation path: mixed orders with the last input's generic taps, order 3 last (the
  // unrolled taps), eight order-3 inputs — 3^7 combinations of the leading terms, more than the
  // table holds, so the odometer — and trailing inputs whose every basis function fires (count ==
  // order), weighted as one contiguous run by a kernel: short (4), long (24, 27), and every input
  // full. firing() must list the same rules and strengths.
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<double> u(-1, 2);
  const std::vector<std::vector<std::pair<int, int>>> grids = {  // (order, count) per input
      {{3, 5}, {3, 4}, {2, 3}, {4, 6}},
      {{2, 4}, {4, 5}, {3, 3}, {3, 5}},
      {{3, 4}, {3, 3}, {3, 3}, {3, 4}, {3, 3}, {3, 3}, {3, 3}, {3, 4}},
      {{3, 5}, {2, 4}, {2, 2}},
      {{2, 3}, {3, 4}, {2, 2}, {4, 4}},
      {{3, 5}, {3, 4}, {3, 4}, {3, 3}, {3, 3}, {3, 3}},
      {{3, 3}, {2, 2}, {3, 3}, {3, 3}}};
  for (const auto& g : grids) {
    std::vector<KnotVector> knots;
    for (const auto& [order, count] : g) knots.push_back(random_knots(order, count, rng));
    const int n = static_cast<int>(knots.size());
    BsplineController c(knots, 3);
    for (Eigen::Index i = 0; i < c.control_vertices().size(); ++i) c.control_vertices().data()[i] = u(rng);
    std::size_t most = 1;  // Π k_j firing rules
    for (const auto& og : g) most *= static_cast<std::size_t>(og.first);
    std::vector<Eigen::Index> rules(most);
    std::vector<double> strengths(rules.size());
    for (int t = 0; t < 20; ++t) {
      Eigen::VectorXd p(n);
      for (int j = 0; j < n; ++j) p[j] = u(rng);
      Eigen::VectorXd want = Eigen::VectorXd::Zero(3);
      std::vector<std::vector<double>> all;
      for (int j = 0; j < n; ++j) all.push_back(knots[static_cast<std::size_t>(j)].basis_all(p[j]));
      for (Eigen::Index r = 0; r < c.rules(); ++r) {
        const auto idx = c.term_indices(r);
        double w = 1;
        for (int j = 0; j < n; ++j) w *= all[static_cast<std::size_t>(j)][static_cast<std::size_t>(idx[static_cast<std::size_t>(j)])];
        want += w * c.control_vertices().row(r).transpose();
      }
      EXPECT_LE((c.evaluate(p) - want).cwiseAbs().maxCoeff(), 1e-12) << n << " inputs";
      const int firing = c.firing(p.data(), rules.data(), strengths.data());
      Eigen::VectorXd by_rules = Eigen::VectorXd::Zero(3);
      for (int i = 0; i < firing; ++i) by_rules += strengths[static_cast<std::size_t>(i)] * c.control_vertices().row(rules[static_cast<std::size_t>(i)]).transpose();
      EXPECT_LE((by_rules - want).cwiseAbs().maxCoeff(), 1e-12) << n << " inputs";
    }
  }
}

TEST(Controller, LeastSquaresMatchesDenseNormalEquations) {
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<KnotVector> knots = {KnotVector::uniform(3, 6, 0, 1), KnotVector::uniform(3, 5, 0, 1)};
  Eigen::MatrixXd P(300, 2), Y(300, 1);
  for (int i = 0; i < 300; ++i) {
    P(i, 0) = u(rng);
    P(i, 1) = u(rng);
    Y(i, 0) = std::sin(4 * P(i, 0)) * std::cos(3 * P(i, 1)) + 0.1 * u(rng);
  }
  BsplineController c(knots, 1);
  TrainingOptions o;
  o.smoothness = 0;
  train(c, P, Y, o);
  // independent: the dense design matrix from basis_all and a Cholesky solve
  Eigen::MatrixXd B(300, 30);
  for (int i = 0; i < 300; ++i) {
    const auto b0 = knots[0].basis_all(P(i, 0)), b1 = knots[1].basis_all(P(i, 1));
    for (int a = 0; a < 6; ++a)
      for (int b = 0; b < 5; ++b) B(i, a * 5 + b) = b0[static_cast<std::size_t>(a)] * b1[static_cast<std::size_t>(b)];
  }
  const Eigen::VectorXd want = (B.transpose() * B).llt().solve(B.transpose() * Y.col(0));
  EXPECT_LE((c.control_vertices().col(0) - want).cwiseAbs().maxCoeff(), 1e-8);
}

// Every least-squares solver (dense, dual, cg) reaches the minimiser of the penalised problem,
// computed independently from the explicit design and difference matrices.
class EveryLsqSolver : public ::testing::TestWithParam<LsqSolver> {};
TEST_P(EveryLsqSolver, ReachesTheMinimiserOfThePenalisedProblem) {
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> u(0, 1);
  const std::vector<int> n = {6, 5, 4};
  std::vector<KnotVector> knots;
  for (int c : n) knots.push_back(KnotVector::uniform(3, c, 0, 1));
  const int K = 60, R = 120;  // fewer samples than rules: most rules are set by the smoothness alone
  Eigen::MatrixXd P(K, 3), Y(K, 2);
  for (int i = 0; i < K; ++i) {
    for (int j = 0; j < 3; ++j) P(i, j) = 0.8 * u(rng);  // leave part of the grid without data
    Y(i, 0) = std::sin(4 * P(i, 0)) + P(i, 1) * P(i, 2);
    Y(i, 1) = 3 + std::cos(3 * P(i, 1));
  }
  TrainingOptions o;
  o.smoothness = 1e-2;
  o.lsq_solver = GetParam();
  o.cg_max_iterations = 20000;
  o.cg_tolerance = 1e-12;
  BsplineController c(knots, 2);
  const TrainingSummary s = train(c, P, Y, o);
  EXPECT_EQ(s.termination, Termination::converged) << s.message;
  // independent: dense B, explicit first differences D, and a Cholesky solve
  Eigen::MatrixXd B = Eigen::MatrixXd::Zero(K, R);
  for (int i = 0; i < K; ++i) {
    const auto b0 = knots[0].basis_all(P(i, 0)), b1 = knots[1].basis_all(P(i, 1)), b2 = knots[2].basis_all(P(i, 2));
    for (int a = 0; a < 6; ++a)
      for (int b = 0; b < 5; ++b)
        for (int e = 0; e < 4; ++e) B(i, (a * 5 + b) * 4 + e) = b0[a] * b1[b] * b2[e];
  }
  std::vector<Eigen::RowVectorXd> rows;
  const int stride[3] = {20, 4, 1};
  for (int r = 0; r < R; ++r)
    for (int j = 0; j < 3; ++j) {
      const int idx = (r / stride[j]) % n[j];
      if (idx + 1 < n[j]) {
        Eigen::RowVectorXd d = Eigen::RowVectorXd::Zero(R);
        d[r] = -1, d[r + stride[j]] = 1;
        rows.push_back(d);
      }
    }
  Eigen::MatrixXd D(static_cast<int>(rows.size()), R);
  for (std::size_t i = 0; i < rows.size(); ++i) D.row(static_cast<int>(i)) = rows[i];
  const Eigen::MatrixXd BtB = B.transpose() * B, DtD = D.transpose() * D;
  const double lambda = o.smoothness * BtB.trace() / DtD.trace(), rho = 1e-3 * lambda * DtD.diagonal().maxCoeff();
  const Eigen::MatrixXd N = BtB + lambda * DtD + rho * Eigen::MatrixXd::Identity(R, R);
  for (int out = 0; out < 2; ++out) {
    const Eigen::VectorXd rhs = B.transpose() * Y.col(out) + rho * Y.col(out).mean() * Eigen::VectorXd::Ones(R);
    const Eigen::VectorXd want = N.llt().solve(rhs);
    EXPECT_LE((c.control_vertices().col(out) - want).cwiseAbs().maxCoeff(), 1e-7 * want.cwiseAbs().maxCoeff())
        << to_string(GetParam()) << " output " << out;
  }
}
INSTANTIATE_TEST_SUITE_P(Solvers, EveryLsqSolver, ::testing::Values(LsqSolver::dense, LsqSolver::dual, LsqSolver::cg),
                         [](const ::testing::TestParamInfo<LsqSolver>& p) { return to_string(p.param); });

// The smoothness choice (leave-one-out) on noiseless samples of a smooth function, one of them
// recorded twice (as the goal pose is in two collection grids): the repeat adds no information
// about the noise, so the chosen smoothness must stay where it was, not fall to the search's
// lower bound (an interpolating fit), in both solvers that choose it.
TEST(Controller, SmoothnessChoiceIsNotFooledByARepeatedSample) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<KnotVector> knots = {KnotVector::uniform(3, 12, 0, 1), KnotVector::uniform(3, 12, 0, 1)};
  const int K = 100;  // < 144 rules: the dual solver; > with dense_limit: the dense one
  Eigen::MatrixXd P(K + 1, 2), Y(K + 1, 1);
  for (int i = 0; i < K; ++i) {
    P(i, 0) = u(rng), P(i, 1) = u(rng);
    Y(i, 0) = std::sin(3 * P(i, 0)) * std::cos(2 * P(i, 1)) + 0.01 * (u(rng) - 0.5);
  }
  P.row(K) = P.row(7), Y.row(K) = Y.row(7);
  for (const LsqSolver solver : {LsqSolver::dual, LsqSolver::dense}) {
    TrainingOptions o;
    o.choose_smoothness = true;
    o.lsq_solver = solver;
    BsplineController once(knots, 1), twice(knots, 1);
    const TrainingSummary a = train(once, P.topRows(K), Y.topRows(K), o);
    const TrainingSummary b = train(twice, P, Y, o);
    ASSERT_TRUE(a.smoothness_chosen && b.smoothness_chosen);
    EXPECT_GT(b.smoothness[0], a.smoothness[0] / 5) << to_string(solver);
    EXPECT_LT(b.smoothness[0], a.smoothness[0] * 5) << to_string(solver);
  }
}

// The smoothness the least squares choose is the minimiser of leave-one-out cross-validation,
// computed here the slow way on crowded samples: fit without each sample (a sample recorded three times leaves with
// its repeats), predict it, over smoothness values around the chosen one — both solvers.
TEST(Controller, ChosenSmoothnessMinimisesBruteForceLeaveOneOut) {
  std::mt19937_64 rng(12);
  std::uniform_real_distribution<double> u(0, 1);
  const std::vector<KnotVector> knots = {KnotVector::uniform(3, 10, 0, 1)};
  const int K = 40;
  Eigen::MatrixXd P(K + 2, 1), Y(K + 2, 1);
  for (int i = 0; i < K; ++i)  // crowded: 28 samples in a tenth of the range (GCV, with the mean leverage, failed this)
    P(i, 0) = i < 12 ? u(rng) : 0.45 + 0.1 * u(rng), Y(i, 0) = std::sin(6 * P(i, 0)) + 0.3 * (u(rng) - 0.5);
  P.bottomRows(2).setConstant(P(3, 0)), Y.bottomRows(2).setConstant(Y(3, 0));  // sample 3, three times
  auto loo = [&](double smoothness, LsqSolver solver) {
    TrainingOptions o;
    o.smoothness = smoothness, o.lsq_solver = solver;
    double sum = 0;
    for (int i = 0; i < K; ++i) {  // (the repeats of sample 3 leave with it, and are scored with it)
      std::vector<int> keep;
      for (int j = 0; j < K + 2; ++j)
        if (j != i && !(i == 3 && j >= K)) keep.push_back(j);
      BsplineController c(knots, 1);
      train(c, P(keep, Eigen::all), Y(keep, Eigen::all), o);
      const double e = c.evaluate(P.row(i).transpose())[0] - Y(i, 0);
      sum += e * e * (i == 3 ? 3 : 1);
    }
    return sum;
  };
  for (const LsqSolver solver : {LsqSolver::dual, LsqSolver::dense}) {
    TrainingOptions o;
    o.choose_smoothness = true, o.lsq_solver = solver;
    BsplineController c(knots, 1);
    const TrainingSummary s = train(c, P, Y, o);
    ASSERT_TRUE(s.smoothness_chosen) << s.message;
    const double at = loo(s.smoothness[0], solver);
    for (const double f : {0.1, 0.5, 0.9, 1.1, 2.0, 10.0})
      EXPECT_LE(at, loo(s.smoothness[0] * f, solver) * (1 + 1e-9)) << to_string(solver) << " ×" << f;
  }
}

// Two distinct inputs, each recorded 15 times, targets ±1: cross-validation cannot judge any fit that reaches
// both (it took the smoothest, a constant: predictions within 0.01 of the mean), so the smoothness
// is the given one, the fit reproduces both targets, and the message says why. With ten distinct
// inputs on a line the choice is made again.
TEST(Controller, SmoothnessChoiceNeedsEnoughDistinctSamples) {
  const std::vector<KnotVector> knots = {KnotVector::uniform(3, 7, -1, 1)};
  for (const LsqSolver solver : {LsqSolver::dual, LsqSolver::dense}) {
    Eigen::MatrixXd P(30, 1), Y(30, 1);
    for (int i = 0; i < 30; ++i) P(i, 0) = i % 2 ? 0.8 : -0.8, Y(i, 0) = i % 2 ? 1 : -1;
    TrainingOptions o;
    o.choose_smoothness = true;
    o.smoothness = 1e-2;
    o.lsq_solver = solver;
    BsplineController c(knots, 1);
    const TrainingSummary s = train(c, P, Y, o);
    EXPECT_FALSE(s.smoothness_chosen) << to_string(solver);
    EXPECT_EQ(s.smoothness[0], 1e-2) << to_string(solver);
    EXPECT_NE(s.message.find("only 2 distinct samples"), std::string::npos) << s.message;
    for (const double x : {-0.8, 0.8}) EXPECT_NEAR(c.evaluate(Eigen::VectorXd::Constant(1, x))[0], x > 0 ? 1 : -1, 0.01);

    Eigen::MatrixXd P10(30, 1), Y10(30, 1);
    for (int i = 0; i < 30; ++i) P10(i, 0) = -0.9 + 0.2 * (i % 10), Y10(i, 0) = 0.5 * P10(i, 0);
    BsplineController c10(knots, 1);
    EXPECT_TRUE(train(c10, P10, Y10, o).smoothness_chosen) << to_string(solver);
  }
}

// The dual solver's choice works on the spectrum of its K × K system, the dense one's on the R × R
// normal equations: the same criterion, so the same smoothness and the same control vertices.
// (Two outputs and five.)
TEST(Controller, DualAndDenseChooseTheSameSmoothness) {
  for (const int outputs : {2, 5}) {
    std::mt19937_64 rng(8);
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<KnotVector> knots = {KnotVector::uniform(3, 9, 0, 1), KnotVector::uniform(3, 7, 0, 1),
                                     KnotVector::uniform(3, 5, 0, 1)};
    const int K = 150;  // < 315 rules
    Eigen::MatrixXd P(K, 3), Y(K, outputs);
    for (int i = 0; i < K; ++i) {
      for (int j = 0; j < 3; ++j) P(i, j) = u(rng);
      for (int o = 0; o < outputs; ++o)
        Y(i, o) = o % 2 ? P(i, 2) * P(i, 0) + 0.2 * (o + 1) * (u(rng) - 0.5)
                        : std::sin((3 + o) * P(i, 0)) * std::cos(2 * P(i, 1)) + 0.05 * (u(rng) - 0.5);
    }
    TrainingSummary s[2];
    BsplineController c[2] = {BsplineController(knots, outputs), BsplineController(knots, outputs)};
    const LsqSolver solvers[2] = {LsqSolver::dual, LsqSolver::dense};
    for (int k = 0; k < 2; ++k) {
      TrainingOptions o;
      o.choose_smoothness = true;
      o.lsq_solver = solvers[k];
      s[k] = train(c[k], P, Y, o);
      ASSERT_TRUE(s[k].smoothness_chosen) << s[k].message;
    }
    for (int out = 0; out < outputs; ++out) EXPECT_NEAR(s[0].smoothness[out] / s[1].smoothness[out], 1.0, 1e-3) << out;
    const double range = Y.maxCoeff() - Y.minCoeff();
    EXPECT_LT((c[0].control_vertices() - c[1].control_vertices()).cwiseAbs().maxCoeff(), 1e-6 * range) << outputs;
  }
}

TEST(Controller, GradientDescentConvergesToTheLeastSquaresSolution) {
  const KnotVector k = KnotVector::uniform(3, 8, 0, 1);
  Eigen::MatrixXd P(200, 1), Y(200, 1);
  for (int i = 0; i < 200; ++i) P(i, 0) = i / 199.0, Y(i, 0) = sin2pix2(P(i, 0));
  BsplineController lsq({k}, 1);
  TrainingOptions lo;
  lo.smoothness = 0;
  const double best = train(lsq, P, Y, lo).final_rms[0];
  for (bool batch : {false, true}) {
    BsplineController gd({k}, 1);
    TrainingOptions o;
    o.method = FitMethod::gd;
    o.batch = batch;
    o.epochs = batch ? 20000 : 3000;
    o.rate = batch ? 1.0 : 0.5;
    o.rate_decay = batch ? 0.0 : 0.01;
    const auto s = train(gd, P, Y, o);
    EXPECT_LE(s.final_rms[0], best * 1.01) << batch;
    EXPECT_LE((gd.control_vertices() - lsq.control_vertices()).cwiseAbs().maxCoeff(), 0.02) << batch;
  }
}

TEST(Controller, OnlineStepInZeroTwoNeverIncreasesThatSamplesError) {
  // one LMS step: e' = e (1 − η Σ B_r²), |1 − η Σ B_r²| < 1 for η in (0, 2) as Σ B_r² <= 1
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(0, 1);
  const std::vector<KnotVector> knots = {KnotVector::uniform(3, 7, 0, 1), KnotVector::uniform(3, 5, 0, 1)};
  for (double eta : {0.1, 1.0, 1.9}) {
    BsplineController c(knots, 1);
    for (int t = 0; t < 50; ++t) {
      Eigen::MatrixXd p(1, 2), y(1, 1);
      p << u(rng), u(rng);
      y << 5 * u(rng) - 2;
      const double before = std::abs(c.evaluate(p.row(0).transpose())[0] - y(0, 0));
      TrainingOptions o;
      o.method = FitMethod::gd;
      o.epochs = 1;
      o.rate = eta;
      train(c, p, y, o);
      const double after = std::abs(c.evaluate(p.row(0).transpose())[0] - y(0, 0));
      EXPECT_LE(after, before + 1e-12) << eta;
    }
  }
}

TEST(Controller, KnotAdaptationNeverRaisesTrainingRms) {
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> u(0, 1);
  for (int t = 0; t < 4; ++t) {
    Eigen::MatrixXd P(150, 2), Y(150, 2);
    for (int i = 0; i < 150; ++i) {
      P(i, 0) = u(rng), P(i, 1) = u(rng);
      Y(i, 0) = std::sin(6 * P(i, 0) * P(i, 0)) + P(i, 1);
      Y(i, 1) = std::exp(-10 * (P(i, 1) - 0.3) * (P(i, 1) - 0.3)) + 0.1 * u(rng);
    }
    const std::vector<KnotVector> knots = {KnotVector::uniform(3, 7, 0, 1), KnotVector::uniform(3, 6, 0, 1)};
    BsplineController plain(knots, 2), adapted(knots, 2);
    TrainingOptions o;
    const auto a = train(plain, P, Y, o);
    o.adapt_knots = true;
    o.knot_passes = 2;
    const auto b = train(adapted, P, Y, o);
    const double va = (a.final_rms.array().square() / (Y.rowwise() - Y.colwise().mean()).colwise().squaredNorm().array().transpose()).sum();
    const double vb = (b.final_rms.array().square() / (Y.rowwise() - Y.colwise().mean()).colwise().squaredNorm().array().transpose()).sum();
    EXPECT_LE(vb, va * (1 + 1e-9));
    EXPECT_GT(b.knots_moved, 0);
    // the variance-normalised training error never rises from one adaptation pass to the next
    const Eigen::ArrayXd var = (Y.rowwise() - Y.colwise().mean()).colwise().squaredNorm().transpose().array();
    for (std::size_t i = 1; i < b.rms_per_pass.size(); ++i)
      EXPECT_LE((b.rms_per_pass[i].array().square() / var).sum(),
                (b.rms_per_pass[i - 1].array().square() / var).sum() * (1 + 1e-9)) << "pass " << i;
  }
}

TEST(Controller, InputsOutsideTheKnotRangeAreClampedAndReported) {
  BsplineController c({KnotVector::uniform(3, 5, 0, 1), KnotVector::uniform(3, 5, -1, 1)}, 1);
  for (Eigen::Index i = 0; i < c.rules(); ++i) c.control_vertices()(i, 0) = static_cast<double>(i);
  double y_in[1], y_out[1];
  const double in[2] = {1.0, 0.2}, out[2] = {7.5, 0.2};
  EXPECT_EQ(c.evaluate(in, y_in), 0u);
  EXPECT_EQ(c.evaluate(out, y_out), 1u);  // bit 0: input 0 was outside the trained region
  EXPECT_DOUBLE_EQ(y_out[0], y_in[0]);  // clamped to the boundary, not extrapolated
  const double nan_in[2] = {NAN, 0};
  c.evaluate(nan_in, y_out);
  EXPECT_TRUE(std::isnan(y_out[0]));
  expect_error<OptionError>([&] { c.evaluate(Eigen::VectorXd::Zero(3)); }, "an input of 3 values, the controller takes 2");
}

TEST(Controller, OverCapGridsAndBadTrainingDataAreRefused) {
  std::vector<KnotVector> big(8, KnotVector::uniform(3, 11, 0, 1));
  expect_error<OptionError>([&] { BsplineController c(big, 3); },
                            "SkillOptions.basis: the grid 11x11x11x11x11x11x11x11 with 3 outputs needs 4906 MiB of control "
                            "vertices, over the cap of 1024 MiB; use fewer basis functions");
  // the paper's largest grid, 11×5×7×7×5×5×3×3 = 606,375 rules, fits in the default cap
  std::vector<KnotVector> paper;
  for (int n : {11, 5, 7, 7, 5, 5, 3, 3}) paper.push_back(KnotVector::uniform(3, n, 0, 1));
  BsplineController c(paper, 3);
  EXPECT_EQ(c.rules(), 606375);
  EXPECT_THROW(BsplineController(paper, 3, 1 << 20), OptionError);
  EXPECT_THROW(BsplineController({}, 1), OptionError);
  BsplineController small({KnotVector::uniform(3, 4, 0, 1)}, 1);
  Eigen::MatrixXd P(3, 1), Y(2, 1);
  P.setZero();
  Y.setZero();
  expect_error<OptionError>([&] { train(small, P, Y, {}); }, "train: 3 input rows but 2 output rows");
  Eigen::MatrixXd Yn(3, 1);
  Yn << 0, NAN, 1;
  expect_error<NumericalError>([&] { train(small, P, Yn, {}); }, "train: the samples contain NaN or Inf");
  TrainingOptions bad;
  bad.method = FitMethod::gd;
  bad.rate = 2.5;
  EXPECT_THROW(train(small, P, Eigen::MatrixXd::Zero(3, 1), bad), OptionError);
}

TEST(Controller, RuleExportInThePapersForm) {
  BsplineController c({KnotVector::uniform(3, 3, 0, 1), KnotVector::uniform(3, 4, 0, 1)}, 2);
  c.control_vertices()(5, 1) = 2.5;
  const std::string text = c.rules_text({"p1", "p2"}, {"x", "theta"});
  EXPECT_NE(text.find("IF p1 IS X1_1 AND p2 IS X2_1 THEN x IS 0 AND theta IS 2.5"), std::string::npos) << text;
  EXPECT_NE(text.find("X1_0=[0,1]"), std::string::npos) << text;
}

TEST(Fig3, LeastSquaresWithUniformKnotsMatchesTheScipyReference) {
  // The reference from an independent scipy computation (issue 3): test RMS 5.400e-3 for N = 11.
  const KnotVector k = KnotVector::with_interior(3, 0, 1, {1 / 9.0, 2 / 9.0, 3 / 9.0, 4 / 9.0, 5 / 9.0, 6 / 9.0, 7 / 9.0, 8 / 9.0});
  EXPECT_EQ(k.count(), 11);
  Eigen::MatrixXd P(200, 1), Y(200, 1);
  for (int i = 0; i < 200; ++i) P(i, 0) = i / 199.0, Y(i, 0) = sin2pix2(P(i, 0));
  BsplineController c({k}, 1);
  TrainingOptions o;
  o.smoothness = 0;
  train(c, P, Y, o);
  double s2 = 0;
  for (int j = 0; j <= 2000; ++j) {
    const double x = j / 2000.0;
    const double e = c.evaluate(Eigen::VectorXd::Constant(1, x))[0] - sin2pix2(x);
    s2 += e * e;
  }
  EXPECT_NEAR(std::sqrt(s2 / 2001), 5.400e-3, 0.005 * 5.400e-3);
}
