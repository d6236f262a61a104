// Novelty calibration (docs/novelty.md). A frame unlike the training data shows in one of two
// ways: the eigenvectors cannot describe it (a large residual, the "distance from feature space"
// of Moghaddam & Pentland, 1997), or they can, but its projection lies far from every training
// projection (the "distance in feature space": a gray frame near the mean, a flipped view, the
// wrong part). Both are measured in an eigenspace of N >= n eigenvectors — n explain too little
// of the variance to tell a gray frame from a genuine one — and calibrated on frames held out of
// the eigenspace they are measured in: the training frames' own residuals are biased low.
#include "novelty.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numeric>
#include <random>

#include "nearest.hpp"

namespace eigenskill::detail {
using Eigen::Index;

namespace {
// The q-quantile (linear between order statistics) of sorted values, without the one at rank
// `skip` (sorted.size(): none skipped); 0 when none are left.
double quantile_of_sorted(const std::vector<double>& sorted, double q, std::size_t skip) {
  const std::size_t n = sorted.size() - (skip < sorted.size() ? 1 : 0);
  if (n == 0) return 0;
  const auto at = [&](std::size_t j) { return sorted[j < skip ? j : j + 1]; };
  const double pos = q * static_cast<double>(n - 1);
  const auto lo = static_cast<std::size_t>(pos);
  const auto hi = std::min(lo + 1, n - 1);
  return at(lo) + (pos - static_cast<double>(lo)) * (at(hi) - at(lo));
}
double quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return quantile_of_sorted(v, q, v.size());
}

constexpr double kQuantile = 0.99;  // thresholds: unfamiliar_factor × this quantile of held-out frames

// The nearest-projection search's share of TrainingOptions::max_flops. Its work depends on how the
// projections spread (near a pose manifold the tree skips most of them; spread over all N
// directions it visits most), so it is refused up front only when even its least work is over
// the cap, and stopped as soon as the work it has counted is.
class SearchBudget {
 public:
  static constexpr double kFlopsPerCoordinate = 3;  // a difference, a square, a sum
  SearchBudget(Index frames, Index N, int folds, double cap) : k_(frames), N_(N), cap_(cap) {
    double least = folds ? 0 : NearestTree::least_evaluations(frames, frames);
    for (int f = 0; f < folds; ++f) {  // a tree of the other folds' frames, searched for each of fold f's
      const Index held_out = (frames - f + folds - 1) / folds;
      least += NearestTree::least_evaluations(frames - held_out, held_out);
    }
    if (const double flops = flops_of(least); flops > cap_)
      refuse("would take at least " + sci(flops) + " operations, over the cap of " + sci(cap_));
  }
  // Counts `evaluations` more, after `done` of the k frames' searches; throws once over the cap.
  void spend(std::int64_t evaluations, Index done) {
    used_ += evaluations;
    const double flops = flops_of(static_cast<double>(used_));
    if (flops <= cap_) return;
    const double all = flops * static_cast<double>(k_) / static_cast<double>(std::max<Index>(done, 1));
    refuse("passed the cap of " + sci(cap_) + " operations after " + std::to_string(done) + " of them" +
           (done > 0 ? " (about " + sci(all) + " for all at that rate)" : ""));
  }

 private:
  double flops_of(double evaluations) const { return kFlopsPerCoordinate * static_cast<double>(N_) * evaluations; }
  static std::string sci(double v) {
    char b[32];
    std::snprintf(b, sizeof b, "%.1e", v);
    return b;
  }
  [[noreturn]] void refuse(const std::string& why) const {
    throw OptionError("TrainingOptions.max_flops",
                      "the novelty calibration's nearest-projection search on " + std::to_string(k_) + " frames (" +
                          std::to_string(N_) + " eigenvectors) " + why +
                          "; use fewer novelty components (SkillOptions.novelty_components) or frames, or raise the "
                          "cap");
  }
  Index k_, N_;
  double cap_;
  std::int64_t used_ = 0;
};
}  // namespace

int novelty_components(const SkillOptions& opt, Index frames, Index dim) {
  const int n = opt.eigenspace.components;
  const int folds = opt.novelty_folds;
  const Index fold_frames = folds >= 2 ? frames - (frames + folds - 1) / folds : frames;
  const Index cap = std::min<Index>({fold_frames - 1, dim, kMaxComponents});
  return static_cast<int>(std::max<Index>(n, std::min<Index>(std::max(n, opt.novelty_components), cap)));
}

Eigen::MatrixXf distance_rows(const Eigen::MatrixXd& P) {
  const Index k = P.rows(), N = P.cols(), blocks = (k + kDistanceRows - 1) / kDistanceRows;
  Eigen::MatrixXf R = Eigen::MatrixXf::Constant(kDistanceRows, blocks * N, INFINITY);
  constexpr double top = std::numeric_limits<float>::max();  // a cast beyond it is undefined
  for (Index i = 0; i < k; ++i)
    for (Index j = 0; j < N; ++j)
      R(i % kDistanceRows, i / kDistanceRows * N + j) = static_cast<float>(std::clamp(P(i, j), -top, top));
  return R;
}

double nearest_distance(const Eigen::MatrixXf& R, Index N, const float* p) noexcept {
  constexpr Index B = kDistanceRows;
  if (N == 0 || R.cols() == 0 || R.cols() % N != 0) return 0;
  // squares summed in double: in float they overflow beyond projections of ~1e19 and vanish below
  // ~1e-19 (data of any scale: preprocess.c is any positive number)
  double best = INFINITY;
  for (const float* c = R.data(); c < R.data() + R.size();) {  // a block: each row summed over the columns in order
    double d2[B] = {};
    for (Index j = 0; j < N; ++j, c += B) {
      const double pj = p[j];
      for (Index i = 0; i < B; ++i) d2[i] += (c[i] - pj) * (c[i] - pj);
    }
    for (Index i = 0; i < B; ++i) best = std::min(best, d2[i]);
  }
  return std::sqrt(best);
}

GridNeighbours grid_neighbours(const Eigen::MatrixXd& Y) {
  const Index k = Y.rows(), q = Y.cols();
  GridNeighbours g;
  for (Index a = 0; a < q; ++a)
    if (k > 0 && Y.col(a).maxCoeff() > Y.col(a).minCoeff()) g.axes.push_back(a);
  g.next.assign(g.axes.size(), std::vector<Index>(static_cast<std::size_t>(k), -1));
  std::vector<Index> order(static_cast<std::size_t>(k));
  for (std::size_t ai = 0; ai < g.axes.size(); ++ai) {
    const Index a = g.axes[ai];
    auto others_less = [&](Index i, Index j) {  // the labels on every other output, in order
      for (Index c = 0; c < q; ++c)
        if (c != a && Y(i, c) != Y(j, c)) return Y(i, c) < Y(j, c);
      return false;
    };
    std::iota(order.begin(), order.end(), Index{0});
    std::sort(order.begin(), order.end(), [&](Index i, Index j) {
      if (others_less(i, j)) return true;
      if (others_less(j, i)) return false;
      return Y(i, a) != Y(j, a) ? Y(i, a) < Y(j, a) : i < j;
    });
    auto& nb = g.next[ai];
    for (std::size_t s = 0, e; s < order.size(); s = e) {  // a run of frames on one line along axis a
      for (e = s + 1; e < order.size() && !others_less(order[s], order[e]); ++e) {}
      for (std::size_t t = s; t < e; ++t) {
        const Index i = order[t];
        std::size_t u = t + 1;
        while (u < e && Y(order[u], a) == Y(i, a)) ++u;  // the next value up (repeats skipped)
        if (u < e) {
          nb[static_cast<std::size_t>(i)] = order[u];
          continue;
        }
        std::size_t d = t;
        while (d > s && Y(order[d - 1], a) == Y(i, a)) --d;  // else the next value down
        if (d > s) nb[static_cast<std::size_t>(i)] = order[d - 1];
      }
    }
  }
  for (Index i = 0; i < k; ++i) {
    bool all = !g.axes.empty();
    for (const auto& n : g.next) all = all && n[static_cast<std::size_t>(i)] >= 0;
    if (all) g.framed.push_back(i);
  }
  return g;
}

std::vector<BetweenSample> between_sample_distances(const Eigen::MatrixXd& P, const Eigen::MatrixXd& Y, int samples) {
  const Index k = P.rows();
  const GridNeighbours g = grid_neighbours(Y);
  const auto& framed = g.framed;
  const auto& axes = g.axes;
  const auto& nb = g.next;
  if (2 * framed.size() < static_cast<std::size_t>(k)) return {};
  std::mt19937_64 rng(2029);  // fixed: the same data give the same thresholds
  std::uniform_real_distribution<double> half(0, 0.5);
  std::vector<BetweenSample> out;
  out.reserve(framed.size() * static_cast<std::size_t>(samples));
  const NearestTree tree(P);  // the nearest training projection need not be the grid point's (nuisance: a screw's turn)
  Eigen::VectorXd v(P.cols());
  // at most kMaxBetween searches (a stride through the frames): a 99th percentile needs no more,
  // and the work stays a fraction of the held-out calibration's whatever the frame count
  constexpr std::size_t kMaxBetween = 20000;
  const std::size_t stride = (framed.size() * static_cast<std::size_t>(samples) + kMaxBetween - 1) / kMaxBetween;
  for (std::size_t t = 0; t < framed.size(); t += std::max<std::size_t>(stride, 1))
    for (int s = 0; s < samples; ++s) {
      const Index i = framed[t];
      v = P.row(i).transpose();
      for (std::size_t ai = 0; ai < axes.size(); ++ai)
        v += half(rng) * (P.row(nb[ai][static_cast<std::size_t>(i)]) - P.row(i)).transpose();
      const Eigen::VectorXf q = v.cast<float>();
      std::int64_t evaluations = 0;
      out.push_back({i, std::sqrt(tree.nearest2(q.data(), evaluations))});
    }
  return out;
}

Novelty calibrate_novelty(const Eigenspace& full, const PatternSource& patterns, Index k, const Eigen::MatrixXd& labels,
                          const SkillOptions& opt,
                          const std::function<Eigenspace(const std::vector<Index>&)>& fit_fold,
                          const ProgressFn& progress) {
  Novelty nv;
  const Index N = full.components(), dim = full.dim();
  const int folds = opt.novelty_folds >= 2 && k >= 2 * opt.novelty_folds ? opt.novelty_folds : 0;
  SearchBudget budget(k, N, folds, opt.training.max_flops);  // refuses before any work
  nv.components = static_cast<int>(N);
  Eigen::VectorXf x(dim), p(N);
  // the training projections in the full eigenspace: what the distance test compares against online
  nv.projections.resize(k, N);
  for (Index i = 0; i < k; ++i) {
    patterns(i, x.data());
    full.project(x.data(), p.data());
    nv.projections.row(i) = p.cast<double>().transpose();
  }
  nv.folds = folds;
  nv.held_out.resize(k, 2);
  Index done = 0;  // frames searched
  if (folds == 0) {  // no held-out frames: the frames' own residuals, the distance to their nearest other frame
    for (Index i = 0; i < k; ++i) {
      patterns(i, x.data());
      nv.held_out(i, 0) = full.project(x.data(), p.data());
    }
    const NearestTree tree(nv.projections, true);
    budget.spend(tree.build_evaluations(), done);
    nv.held_out.col(1).setConstant(INFINITY);  // a frame with NaN (left out of the tree) has none
    for (const Index i : tree.tree_order()) {  // neighbours one after the other: their boxes and leaves stay cached
      std::int64_t evaluations = 0;
      nv.held_out(i, 1) = std::sqrt(tree.nearest_other2(i, evaluations));
      budget.spend(evaluations, ++done);
    }
  }
  for (int f = 0; f < folds; ++f) {  // fold f holds out frames i ≡ f (mod folds)
    std::vector<Index> rows;
    for (Index i = 0; i < k; ++i)
      if (i % folds != f) rows.push_back(i);
    const Eigenspace ef = fit_fold(rows);
    // the other folds' projections: the distances nearest_distance(distance_rows(Pf), N, p) gives, in k log k
    const NearestTree tree = [&] {
      Eigen::MatrixXd Pf(static_cast<Index>(rows.size()), N);
      for (std::size_t t = 0; t < rows.size(); ++t) {
        patterns(rows[t], x.data());
        ef.project(x.data(), p.data());
        Pf.row(static_cast<Index>(t)) = p.cast<double>().transpose();
      }
      return NearestTree(Pf);
    }();
    budget.spend(tree.build_evaluations(), done);
    // the held-out frames f + t·folds projected first, then searched by the leaf they fall in
    const Index held = (k - f + folds - 1) / folds;
    Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Q(held, N);
    std::vector<std::pair<Index, Index>> order;  // (leaf, t)
    for (Index t = 0; t < held; ++t) {
      patterns(f + t * folds, x.data());
      nv.held_out(f + t * folds, 0) = ef.project(x.data(), Q.row(t).data());
      order.emplace_back(tree.leaf_of(Q.row(t).data()), t);
    }
    std::sort(order.begin(), order.end());
    for (const auto& [leaf, t] : order) {
      std::int64_t evaluations = 0;
      nv.held_out(f + t * folds, 1) = std::sqrt(tree.nearest2(Q.row(t).data(), evaluations));
      budget.spend(evaluations, ++done);
    }
    if (progress) progress({"novelty calibration", static_cast<std::size_t>(f + 1), static_cast<std::size_t>(folds)});
  }
  // a floor keeps a noise-free synthetic set (all residuals 0) from refusing rounding errors
  const double floor = 1e-3 * opt.preprocess.c * std::sqrt(static_cast<double>(dim));
  const Eigen::VectorXd r = nv.held_out.col(0), d = nv.held_out.col(1);
  nv.residual_threshold = opt.unfamiliar_factor * std::max(quantile({r.data(), r.data() + k}, kQuantile), floor);
  // on a grid design, frames between the grid points too; the stated rate is theirs then (each with
  // its grid point's held-out residual), for a genuine frame comes at any pose, not at grid points
  constexpr int kBetween = 4;
  const std::vector<BetweenSample> between = between_sample_distances(nv.projections, labels, kBetween);
  std::vector<double> bd;
  for (const auto& b : between) bd.push_back(b.distance);
  nv.distance_threshold = opt.unfamiliar_factor *
                          std::max({quantile({d.data(), d.data() + k}, kQuantile), quantile(bd, kQuantile), floor});
  Index refused = 0, judged = 0;
  if (between.empty()) {
    for (Index i = 0; i < k; ++i) refused += (r[i] > nv.residual_threshold || d[i] > nv.distance_threshold) ? 1 : 0;
    judged = k;
  } else {
    for (const auto& b : between) refused += (r[b.frame] > nv.residual_threshold || b.distance > nv.distance_threshold) ? 1 : 0;
    judged = static_cast<Index>(between.size());
  }
  nv.false_refusal = static_cast<double>(refused) / static_cast<double>(std::max<Index>(judged, 1));
  return nv;
}

// The thresholds: the folds' (calibrate_novelty's, in nv), raised to the check frames' where those
// lie farther out; the stated rate: each check frame judged by the thresholds set without it (leave
// one out), a rate on frames the thresholds never saw. Set by the check frames alone, the stated
// rate was in-sample: 3.3% stated, 5.3% measured on the 4-axis grasp cell.
void calibrate_novelty_on_check(Novelty& nv, const Eigen::VectorXd& r, const Eigen::MatrixXd& Pc, Index dim,
                                const SkillOptions& opt) {
  const Index m = Pc.rows();
  if (m == 0) return;
  const NearestTree tree(nv.projections);
  Eigen::VectorXd d(m);
  const Eigen::MatrixXf Q = Pc.cast<float>();
  for (Index i = 0; i < m; ++i) {
    const Eigen::VectorXf q = Q.row(i).transpose();
    std::int64_t evaluations = 0;
    d[i] = std::sqrt(tree.nearest2(q.data(), evaluations));
  }
  const double floor = 1e-3 * opt.preprocess.c * std::sqrt(static_cast<double>(dim));  // as calibrate_novelty's
  // a test's threshold without check frame `skip` (−1: with all), from its values sorted once
  struct Test {
    std::vector<double> sorted;
    std::vector<std::size_t> rank;  // of each check frame in `sorted`
    double folds;                   // the folds' threshold
    double threshold(const SkillOptions& o, double fl, Index skip) const {
      if (sorted.size() == 1 && skip >= 0) return folds;
      const std::size_t gone = skip >= 0 ? rank[static_cast<std::size_t>(skip)] : sorted.size();
      return std::max(folds, o.unfamiliar_factor * std::max(quantile_of_sorted(sorted, kQuantile, gone), fl));
    }
  };
  const auto test = [&](const Eigen::VectorXd& v, double folds) {
    Test t{{}, std::vector<std::size_t>(static_cast<std::size_t>(m)), folds};
    std::vector<std::size_t> order(static_cast<std::size_t>(m));
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return v[static_cast<Index>(a)] < v[static_cast<Index>(b)]; });
    for (std::size_t j = 0; j < order.size(); ++j) t.sorted.push_back(v[static_cast<Index>(order[j])]), t.rank[order[j]] = j;
    return t;
  };
  const Test tr = test(r, nv.residual_threshold), td = test(d, nv.distance_threshold);
  Index refused = 0;
  for (Index i = 0; i < m; ++i)
    refused += (r[i] > tr.threshold(opt, floor, i) || d[i] > td.threshold(opt, floor, i)) ? 1 : 0;
  nv.residual_threshold = tr.threshold(opt, floor, -1);
  nv.distance_threshold = td.threshold(opt, floor, -1);
  nv.false_refusal = static_cast<double>(refused) / static_cast<double>(m);
  nv.check_frames = static_cast<std::size_t>(m);
}

}  // namespace eigenskill::detail
