// The novelty calibration's nearest-projection search (src/skill/nearest.hpp) against the scan it
// replaces: the same double, bit for bit, for any row count, column count and scale; and a fit's
// held-out distances and thresholds as the quadratic calibration computed them.
#include "../src/skill/nearest.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>

#include "../src/skill/novelty.hpp"
#include "eigenskill/skill.hpp"
#include "helpers.hpp"

using namespace eigenskill;
using namespace testing_helpers;
using Eigen::Index;
using detail::NearestTree;

namespace {
// The scan, written out: the rows rounded to float as the distance test stores them, differences
// and squares in double, summed over j = 0 … N−1; the least over the rows.
double scan2(const Eigen::MatrixXd& P, const float* p) {
  constexpr double top = std::numeric_limits<float>::max();
  double best = INFINITY;
  for (Index i = 0; i < P.rows(); ++i) {
    double d2 = 0;
    for (Index j = 0; j < P.cols(); ++j) {
      const double d = static_cast<float>(std::clamp(P(i, j), -top, top)) - static_cast<double>(p[j]);
      d2 += d * d;
    }
    best = std::min(best, d2);
  }
  return best;
}

// The calibration's nearest other frame without folds, written out: the expression it used.
double other2(const Eigen::MatrixXd& P, Index i) {
  constexpr double top = std::numeric_limits<float>::max();
  const Eigen::MatrixXd R = P.cwiseMax(-top).cwiseMin(top).cast<float>().cast<double>();
  double best = INFINITY;
  for (Index t = 0; t < R.rows(); ++t)
    if (t != i) best = std::min(best, (R.row(t) - R.row(i)).squaredNorm());
  return best;
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// k points near a 3-dimensional manifold in N dimensions (a pose seen by N smooth sensors), as a
// skill's projections lie, plus a little noise.
Eigen::MatrixXd manifold(Index k, Index N, std::uint64_t seed, double noise = 1e-3) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> g;
  Eigen::MatrixXd A(3, N), P(k, N);
  Eigen::VectorXd b(N);
  for (Index i = 0; i < A.size(); ++i) A.data()[i] = g(rng);
  for (Index j = 0; j < N; ++j) b[j] = 3 * u(rng);
  for (Index i = 0; i < k; ++i) {
    const Eigen::RowVector3d pose(u(rng), u(rng), u(rng));
    const Eigen::RowVectorXd a = pose * A;
    for (Index j = 0; j < N; ++j) P(i, j) = std::sin(a[j] + b[j]) + 0.3 * a[j] + noise * g(rng);
  }
  return P;
}

Eigen::MatrixXd gaussian(Index k, Index N, std::uint64_t seed, double scale) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0, scale);
  Eigen::MatrixXd P(k, N);
  for (Index i = 0; i < P.size(); ++i) P.data()[i] = g(rng);
  return P;
}

// Queries: rows themselves, rows moved a little, and points far from all of them.
std::vector<Eigen::VectorXf> queries(const Eigen::MatrixXd& P, std::uint64_t seed, double scale) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0, scale);
  std::vector<Eigen::VectorXf> q;
  for (int t = 0; t < 12; ++t) {
    Eigen::VectorXf p(P.cols());
    const Index r = P.rows() ? static_cast<Index>(rng() % static_cast<std::uint64_t>(P.rows())) : 0;
    for (Index j = 0; j < P.cols(); ++j) {
      const double base = P.rows() ? P(r, j) : 0;
      p[j] = static_cast<float>(t < 4 ? base : t < 8 ? base + 0.05 * g(rng) : 10 * g(rng));
    }
    q.push_back(p);
  }
  return q;
}

void expect_scan(const Eigen::MatrixXd& P, double scale, const std::string& what) {
  const NearestTree tree(P, true);
  const Eigen::MatrixXf R = detail::distance_rows(P);
  for (const auto& p : queries(P, 99, scale)) {
    std::int64_t evaluations = 0;
    const double d2 = tree.nearest2(p.data(), evaluations);
    EXPECT_TRUE(same_bits(d2, scan2(P, p.data()))) << what << ": " << d2 << " vs " << scan2(P, p.data());
    // … and the online scan's distance, for any training set it has rows for
    if (P.rows() > 0) {
      EXPECT_TRUE(same_bits(std::sqrt(d2), detail::nearest_distance(R, P.cols(), p.data()))) << what;
    }
    EXPECT_EQ(evaluations > 0, P.rows() > 0) << what;
  }
  for (Index i = 0; i < P.rows(); i += std::max<Index>(1, P.rows() / 17)) {  // the nearest other row
    std::int64_t evaluations = 0;
    const double d2 = tree.nearest_other2(i, evaluations);
    EXPECT_TRUE(same_bits(d2, other2(P, i))) << what << ", row " << i << ": " << d2 << " vs " << other2(P, i);
  }
}
}  // namespace

TEST(NearestTree, IsTheScanBitForBitForAnyRowCountColumnCountAndScale) {
  // row counts around a leaf (32) and the scan's block (64) and not multiples of either; the
  // squares of 1e20 overflow float (not double), those of 1e-20 vanish in float
  for (const double scale : {1.0, 1e-20, 1e20})
    for (const Index k : {0, 1, 2, 3, 31, 32, 33, 63, 65, 97, 130, 1000, 4099})
      for (const Index N : {1, 2, 5, 20}) {
        const std::string what =
            std::to_string(k) + " rows, " + std::to_string(N) + " columns, scale " + std::to_string(scale);
        expect_scan(gaussian(k, N, static_cast<std::uint64_t>(k * 31 + N), scale), scale, what + " (gaussian)");
        expect_scan(scale * manifold(k, N, static_cast<std::uint64_t>(k * 37 + N)), scale, what + " (manifold)");
      }
}

TEST(NearestTree, DuplicatesAndEqualRows) {
  for (const Index N : {1, 20}) {
    // every row equal: a query at them is 0 away, and so is the nearest other row
    const Eigen::MatrixXd same = Eigen::MatrixXd::Constant(300, N, 0.25);
    expect_scan(same, 1, "all rows equal, N " + std::to_string(N));
    const NearestTree tree(same, true);
    std::int64_t evaluations = 0;
    EXPECT_EQ(tree.nearest_other2(7, evaluations), 0.0);  // a duplicate is another frame
    // each row three times, shuffled; and a few values on a coarse grid (ties in every coordinate)
    Eigen::MatrixXd P = manifold(100, N, 5);
    Eigen::MatrixXd D(300, N);
    std::vector<Index> order(300);
    std::iota(order.begin(), order.end(), Index{0});
    std::shuffle(order.begin(), order.end(), std::mt19937_64(3));
    for (Index i = 0; i < 300; ++i) D.row(i) = P.row(order[static_cast<std::size_t>(i)] % 100);
    expect_scan(D, 1, "rows three times, N " + std::to_string(N));
    const NearestTree thrice(D, true);
    for (Index i = 0; i < 300; ++i) {
      EXPECT_EQ(thrice.nearest_other2(i, evaluations), 0.0) << "row " << i;  // its two copies
    }
    expect_scan((manifold(500, N, 8) * 2).array().round().matrix() / 2, 1, "a coarse grid, N " + std::to_string(N));
  }
}

TEST(NearestTree, NoRowsNanAndValuesBeyondFloat) {
  std::int64_t evaluations = 0;
  const float p[2] = {1, 2};
  EXPECT_EQ(NearestTree(Eigen::MatrixXd(0, 2)).nearest2(p, evaluations), INFINITY);
  EXPECT_EQ(NearestTree(Eigen::MatrixXd::Ones(1, 2), true).nearest_other2(0, evaluations), INFINITY);  // no other row
  EXPECT_EQ(NearestTree(Eigen::MatrixXd::Ones(1, 2)).nearest2(p, evaluations), 1.0);
  // no coordinates: every row is at 0, as the scans have it
  const Eigen::MatrixXd none(70, 0);
  EXPECT_EQ(NearestTree(none).nearest2(p, evaluations), detail::nearest_distance(detail::distance_rows(none), 0, p));
  EXPECT_EQ(NearestTree(none, true).nearest_other2(3, evaluations), other2(none, 3));
  EXPECT_EQ(NearestTree(Eigen::MatrixXd(1, 0), true).nearest_other2(0, evaluations), INFINITY);
  // a row with NaN is never the nearest (the scan's distance to it is NaN); a query with NaN has none
  Eigen::MatrixXd P = gaussian(200, 2, 4, 1);
  P(17, 1) = NAN;
  const NearestTree tree(P, true);
  const Eigen::VectorXf at17 = P.row(17).transpose().cast<float>();
  const Eigen::MatrixXf R = detail::distance_rows(P);
  const float q[2] = {0.1f, -0.3f};
  EXPECT_TRUE(same_bits(std::sqrt(tree.nearest2(q, evaluations)), detail::nearest_distance(R, 2, q)));
  EXPECT_EQ(tree.nearest2(at17.data(), evaluations), INFINITY);
  EXPECT_EQ(tree.nearest_other2(17, evaluations), INFINITY);  // as the scan of NaN distances
  EXPECT_EQ(tree.nearest_other2(18, evaluations), other2(P, 18));
  EXPECT_EQ(detail::nearest_distance(R, 2, at17.data()), INFINITY);
  // beyond the float range the rows saturate as distance_rows stores them
  Eigen::MatrixXd big = gaussian(100, 3, 6, 1e39);
  expect_scan(big, 1e39, "values beyond float");
}

TEST(NearestTree, SkipsMostRowsOfAManifold) {
  // 3 degrees of freedom in N = 20: a search evaluates a few leaves (about 110 rows and boxes), not
  // the 20,000 rows
  const Eigen::MatrixXd all = manifold(20500, 20, 11);
  const Eigen::MatrixXd P = all.topRows(20000), Q = all.bottomRows(500);  // held-out frames of the same poses
  const NearestTree tree(P);
  std::int64_t evaluations = 0;
  for (Index i = 0; i < Q.rows(); ++i) {
    const Eigen::VectorXf q = Q.row(i).transpose().cast<float>();
    ASSERT_TRUE(same_bits(tree.nearest2(q.data(), evaluations), scan2(P, q.data()))) << "query " << i;
  }
  EXPECT_LT(static_cast<double>(evaluations) / static_cast<double>(Q.rows()), 0.01 * static_cast<double>(P.rows()));
  // and never less than the least work the calibration refuses up front by
  const double least = NearestTree::least_evaluations(P.rows(), Q.rows());
  EXPECT_GE(static_cast<double>(evaluations + tree.build_evaluations()), least);
}

namespace {
constexpr int W = 32, H = 24;

// An image dataset in memory: a texture displaced by (x, y) and turned by th at random poses.
struct Images {
  std::vector<Image8> images;
  Dataset data;
  explicit Images(int k) {
    std::mt19937_64 rng(21);
    std::uniform_real_distribution<double> u(-1, 1);
    Eigen::MatrixXd Y(k, 3);
    for (int i = 0; i < k; ++i) {
      Y.row(i) << u(rng), u(rng), u(rng);
      images.push_back(texture(W, H, 3 * Y(i, 0), 3 * Y(i, 1), 0.3 * Y(i, 2)));
    }
    std::vector<std::vector<ImageView>> views;
    for (const auto& img : images) views.push_back({ImageView(img)});
    data = Dataset::in_memory({"image"}, std::move(views), {"dx", "dy", "dth"}, -Y);
  }
};

double quantile(std::vector<double> v, double q) {  // as numpy's default (linear interpolation)
  std::sort(v.begin(), v.end());
  const double pos = q * static_cast<double>(v.size() - 1);
  const auto lo = static_cast<std::size_t>(pos);
  const auto hi = std::min(lo + 1, v.size() - 1);
  return v[lo] + (pos - static_cast<double>(lo)) * (v[hi] - v[lo]);
}

// The calibration as it was (one scan per held-out frame over its fold's projections), from the
// model's preprocessor and options, and compared with the model's.
void expect_calibration_as_before(const SkillModel& m, const Dataset& data) {
  const SkillOptions& o = m.options();
  const Novelty& nv = m.novelty();
  const auto k = static_cast<Index>(data.size());
  const Index dim = m.preprocessor().dim(), N = nv.components;
  Eigenspace::RowMatrix X(k, dim);
  for (Index i = 0; i < k; ++i)
    m.preprocessor().apply(m.load_frame(data, static_cast<std::size_t>(i)),
                           std::span<float>(X.row(i).data(), static_cast<std::size_t>(dim)));
  EigenspaceOptions eo = o.eigenspace;
  eo.components = static_cast<int>(N);
  Eigen::MatrixXd gram;
  std::vector<Index> all(static_cast<std::size_t>(k));
  std::iota(all.begin(), all.end(), Index{0});
  const Eigenspace full = Eigenspace::fit_rows(X, all, eo, gram);
  Eigen::MatrixXd held_out(k, 2);
  Eigen::VectorXf p(N);
  if (nv.folds == 0) {
    Eigen::MatrixXd P(k, N);
    for (Index i = 0; i < k; ++i) {
      held_out(i, 0) = full.project(X.row(i).data(), p.data());
      P.row(i) = p.cast<double>().transpose();
    }
    for (Index i = 0; i < k; ++i) {
      double best = INFINITY;
      for (Index t = 0; t < k; ++t)
        if (t != i) best = std::min(best, (P.row(t) - P.row(i)).squaredNorm());
      held_out(i, 1) = std::sqrt(best);
    }
  }
  for (int f = 0; f < nv.folds; ++f) {
    std::vector<Index> rows;
    for (Index i = 0; i < k; ++i)
      if (i % nv.folds != f) rows.push_back(i);
    const Eigenspace ef = Eigenspace::fit_rows(X, rows, eo, gram);
    Eigen::MatrixXd Pf(static_cast<Index>(rows.size()), N);
    for (std::size_t t = 0; t < rows.size(); ++t) {
      ef.project(X.row(rows[t]).data(), p.data());
      Pf.row(static_cast<Index>(t)) = p.cast<double>().transpose();
    }
    for (Index i = f; i < k; i += nv.folds) {
      held_out(i, 0) = ef.project(X.row(i).data(), p.data());
      held_out(i, 1) = std::sqrt(scan2(Pf, p.data()));
    }
  }
  for (Index i = 0; i < k; ++i)
    for (Index c = 0; c < 2; ++c)
      ASSERT_TRUE(same_bits(nv.held_out(i, c), held_out(i, c))) << "frame " << i << ", column " << c << ": "
                                                                 << nv.held_out(i, c) << " vs " << held_out(i, c);
  const double floor = 1e-3 * o.preprocess.c * std::sqrt(static_cast<double>(dim));
  const Eigen::VectorXd r = held_out.col(0), d = held_out.col(1);
  const auto threshold = [&](const Eigen::VectorXd& v) {
    return o.unfamiliar_factor * std::max(quantile({v.data(), v.data() + k}, 0.99), floor);
  };
  EXPECT_TRUE(same_bits(nv.residual_threshold, threshold(r)));
  EXPECT_TRUE(same_bits(nv.distance_threshold, threshold(d)));
}

SkillOptions small_options(int folds) {
  SkillOptions o;
  o.eigenspace.components = 3;
  o.novelty_components = 12;
  o.novelty_folds = folds;
  o.controller = ControllerKind::linear;
  return o;
}
}  // namespace

TEST(NoveltyCalibration, HeldOutDistancesAndThresholdsAreTheScans) {
  const Images set(163);  // folds of 33 and 32 frames: trees of 130 and 131 rows
  for (const int folds : {5, 3, 0}) {
    const SkillModel m = SkillModel::fit(set.data, small_options(folds));
    ASSERT_EQ(m.novelty().folds, folds);
    ASSERT_EQ(m.novelty().components, 12);
    SCOPED_TRACE(std::to_string(folds) + " folds");
    expect_calibration_as_before(m, set.data);
  }
}

TEST(NoveltyCalibration, MaxFlopsBoundsTheSearch) {
  const Images set(163);
  SkillOptions o = small_options(5);
  o.training.max_flops = 1e3;  // below even building the trees: refused before any work
  // an OptionError's message is its field(), ": " and the reason
  std::string what = expect_error<OptionError>([&] { SkillModel::fit(set.data, o); }, "TrainingOptions.max_flops: ");
  if (!what.empty()) {
    EXPECT_EQ(what.rfind("TrainingOptions.max_flops: ", 0), 0u) << what;
    EXPECT_NE(what.find("163 frames"), std::string::npos) << what;
    EXPECT_NE(what.find("would take at least"), std::string::npos) << what;
    EXPECT_NE(what.find("novelty components"), std::string::npos) << what;
    EXPECT_NE(what.find("raise the cap"), std::string::npos) << what;
  }
  // above the least work, below what the search does: stopped while it runs
  double least = 0;
  for (int f = 0; f < 5; ++f) {
    const Index held_out = (163 - f + 4) / 5;
    least += NearestTree::least_evaluations(163 - held_out, held_out);
  }
  o.training.max_flops = 1.5 * 3 * 12 * least;  // 3 operations per coordinate, 12 coordinates
  what = expect_error<OptionError>([&] { SkillModel::fit(set.data, o); }, "TrainingOptions.max_flops: ");
  if (!what.empty()) {
    EXPECT_EQ(what.rfind("TrainingOptions.max_flops: ", 0), 0u) << what;
    EXPECT_NE(what.find("163 frames"), std::string::npos) << what;
    EXPECT_NE(what.find("passed"), std::string::npos) << what;
  }
  o.training.max_flops = 2e12;
  EXPECT_NO_THROW(SkillModel::fit(set.data, o));
}
