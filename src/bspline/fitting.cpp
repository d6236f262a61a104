// Fitting the control vertices (§3.2 steps 4–5): the design matrix of the firing rules, least
// squares with a smoothness penalty, and the paper's gradient descent.
#include "fitting.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numeric>
#include <random>

namespace eigenskill::detail {

Design design(const BsplineController& c, const Eigen::MatrixXd& P) {
  Design d;
  d.rules = c.rules();
  d.samples = P.rows();
  d.per_row = 1;
  for (const auto& k : c.knots()) d.per_row *= k.order();
  d.idx.resize(static_cast<std::size_t>(P.rows() * d.per_row));
  d.val.resize(d.idx.size());
  Eigen::VectorXd p(P.cols());
  for (Index i = 0; i < P.rows(); ++i) {
    p = P.row(i).transpose();
    c.firing(p.data(), &d.idx[static_cast<std::size_t>(i * d.per_row)], &d.val[static_cast<std::size_t>(i * d.per_row)]);
  }
  return d;
}

Eigen::VectorXd apply(const Design& d, const Eigen::VectorXd& c) {
  Eigen::VectorXd y(d.samples);
  for (Index i = 0; i < d.samples; ++i) {
    double s = 0;
    for (int t = 0; t < d.per_row; ++t) {
      const auto at = static_cast<std::size_t>(i * d.per_row + t);
      s += d.val[at] * c[d.idx[at]];
    }
    y[i] = s;
  }
  return y;
}

Eigen::VectorXd apply_t(const Design& d, const Eigen::VectorXd& r) {
  Eigen::VectorXd g = Eigen::VectorXd::Zero(d.rules);
  for (Index i = 0; i < r.size(); ++i)
    for (int t = 0; t < d.per_row; ++t) {
      const auto at = static_cast<std::size_t>(i * d.per_row + t);
      g[d.idx[at]] += d.val[at] * r[i];
    }
  return g;
}

namespace {

// Neighbouring-vertex differences along every input: D c, with Dᵀ D applied matrix-free.
struct Smoothness {
  const BsplineController& c;
  // Visits every pair of neighbouring rules (r, r + stride_j) along input j, without divisions.
  template <typename F>
  void for_pairs(F&& f) const {
    const Index rules = c.rules();
    for (int j = 0; j < c.inputs(); ++j) {
      const Index st = c.stride(j), n = c.knots()[static_cast<std::size_t>(j)].count();
      for (Index outer = 0; outer < rules; outer += st * n)
        for (Index i = 0; i + 1 < n; ++i)
          for (Index r = outer + i * st, end = r + st; r < end; ++r) f(r, r + st);
    }
  }
  Eigen::VectorXd apply_dtd(const Eigen::VectorXd& x) const {
    Eigen::VectorXd out = Eigen::VectorXd::Zero(x.size());
    for_pairs([&](Index a, Index b) {
      const double diff = x[b] - x[a];
      out[a] -= diff;
      out[b] += diff;
    });
    return out;
  }
  Eigen::VectorXd diagonal() const {
    Eigen::VectorXd dg = Eigen::VectorXd::Zero(c.rules());
    for_pairs([&](Index a, Index b) {
      dg[a] += 1;
      dg[b] += 1;
    });
    return dg;
  }
};
}  // namespace

Eigen::VectorXd rms_of(const Design& d, const Eigen::MatrixXd& V, const Eigen::MatrixXd& Y) {
  Eigen::VectorXd r(Y.cols());
  for (Index o = 0; o < Y.cols(); ++o)
    r[o] = std::sqrt((apply(d, V.col(o)) - Y.col(o)).squaredNorm() / static_cast<double>(Y.rows()));
  return r;
}

double loo_choose(const Eigen::VectorXd& sigma, const Eigen::MatrixXd& F, const Eigen::VectorXd& r,
                  const std::vector<std::vector<Index>>& repeats, double lo, double hi) {
  const Index K = F.rows();
  const Eigen::MatrixXd F2 = F.array().square().matrix();
  const Eigen::VectorXd t = F.transpose() * r;
  std::vector<char> in_group(static_cast<std::size_t>(K), 0);
  std::vector<Eigen::MatrixXd> Fg;  // each group's rows of F (the same for every λ)
  for (const auto& g : repeats) {
    Fg.emplace_back(static_cast<Index>(g.size()), F.cols());
    for (std::size_t a = 0; a < g.size(); ++a) in_group[static_cast<std::size_t>(g[a])] = 1, Fg.back().row(static_cast<Index>(a)) = F.row(g[a]);
  }
  // The fit is ȳ + H (y − ȳ): its hat matrix H + (I − H) 11ᵀ / K, whose diagonal is H_ii + (1 − (H1)_i) / K.
  const Eigen::VectorXd ones_t = F.transpose() * Eigen::VectorXd::Ones(K);
  const double inv_K = 1.0 / static_cast<double>(K);
  // The score of each column of H (the hat matrix's eigenvalues σ / (σ + λ), one λ per column): a
  // batch of λ is three products of K × m by m × λs, not passes over F per λ.
  auto loo = [&](const Eigen::MatrixXd& H) {
    const Eigen::MatrixXd E = (-(F * (H.array().colwise() * t.array()).matrix())).colwise() + r;
    const Eigen::MatrixXd L = F2 * H;
    const Eigen::MatrixXd H1 = F * (H.array().colwise() * ones_t.array()).matrix();
    Eigen::VectorXd s(H.cols());
    for (Index c = 0; c < H.cols(); ++c) {
      double sum = 0;
      for (Index i = 0; i < K && std::isfinite(sum); ++i) {
        if (in_group[static_cast<std::size_t>(i)]) continue;
        const double d = 1 - L(i, c) - (1 - H1(i, c)) * inv_K;
        sum += d > 1e-9 ? (E(i, c) / d) * (E(i, c) / d) : std::numeric_limits<double>::infinity();
      }
      // a pose recorded m times leaves with its repeats: e_g ← (I − H_gg)⁻¹ e_g
      for (std::size_t gi = 0; gi < repeats.size() && std::isfinite(sum); ++gi) {
        const auto& g = repeats[gi];
        const auto m = static_cast<Index>(g.size());
        Eigen::VectorXd eg(m), ug(m);
        for (Index a = 0; a < m; ++a) {
          const Index i = g[static_cast<std::size_t>(a)];
          eg[a] = E(i, c), ug[a] = (1 - H1(i, c)) * inv_K;
        }
        Eigen::MatrixXd I_H = -(Fg[gi] * H.col(c).asDiagonal() * Fg[gi].transpose());
        I_H.colwise() -= ug;
        I_H.diagonal().array() += 1;
        Eigen::FullPivLU<Eigen::MatrixXd> f(I_H);
        f.setThreshold(1e-9);
        sum += f.isInvertible() ? f.solve(eg).squaredNorm() : std::numeric_limits<double>::infinity();
      }
      s[c] = sum * inv_K;
    }
    return s;
  };
  auto hat = [&](const std::vector<double>& xs) {
    Eigen::MatrixXd H(sigma.size(), static_cast<Index>(xs.size()));
    for (std::size_t c = 0; c < xs.size(); ++c) H.col(static_cast<Index>(c)) = sigma.array() / (sigma.array() + std::pow(10.0, xs[c]));
    return H;
  };
  // a grid of 1/8 decades, then one of 1/64 decade around its best point: each one batch
  auto best_of = [&](const std::vector<double>& xs) {
    const Eigen::VectorXd f = loo(hat(xs));
    Index best = 0;
    for (Index c = 1; c < f.size(); ++c)
      if (f[c] < f[best]) best = c;
    return xs[static_cast<std::size_t>(best)];
  };
  std::vector<double> xs;
  for (double x = std::log10(lo); x <= std::log10(hi) + 1e-9; x += 0.125) xs.push_back(x);
  const double x0 = best_of(xs);
  std::vector<double> fine;
  for (int i = -8; i <= 8; ++i) fine.push_back(std::clamp(x0 + i / 64.0, xs.front(), xs.back()));
  return std::pow(10.0, best_of(fine));
}

std::string too_few_to_choose(Index distinct) {
  return " (only " + std::to_string(distinct) + " distinct samples, too few for leave-one-out to choose it: it needs " +
         std::to_string(kMinChoiceSamples) + "; set it, or record more poses)";
}

std::vector<std::vector<Index>> repeat_groups(const Design& d) {
  using Row = std::pair<std::pair<std::vector<Index>, std::vector<double>>, Index>;
  std::vector<Row> rows(static_cast<std::size_t>(d.samples));
  for (Index i = 0; i < d.samples; ++i) {
    const auto at = static_cast<std::ptrdiff_t>(i * d.per_row), end = at + d.per_row;
    rows[static_cast<std::size_t>(i)] = {{{d.idx.begin() + at, d.idx.begin() + end}, {d.val.begin() + at, d.val.begin() + end}}, i};
  }
  std::sort(rows.begin(), rows.end());
  std::vector<std::vector<Index>> groups;
  for (std::size_t i = 0, j; i < rows.size(); i = j) {
    for (j = i + 1; j < rows.size() && rows[j].first == rows[i].first; ++j) {}
    if (j - i < 2) continue;
    groups.emplace_back();
    for (std::size_t k = i; k < j; ++k) groups.back().push_back(rows[k].second);
  }
  return groups;
}

Index distinct_samples(Index K, const std::vector<std::vector<Index>>& repeats) {
  for (const auto& g : repeats) K -= static_cast<Index>(g.size()) - 1;
  return K;
}

namespace {
std::string smoothness_text(const VertexFit& f) {
  std::string s = f.chosen ? "smoothness chosen by leave-one-out:" : "smoothness";
  for (Index o = 0; o < f.smoothness.size(); ++o) s += " " + sci(f.smoothness[o]);
  return s;
}

// Dense normal equations (A + λ_o S) u = Bᵀ r_o, A = BᵀB, S = DᵀD + c₀ I, per output.
VertexFit dense_least_squares(const BsplineController& c, const Design& d, const Eigen::MatrixXd& Y, const Penalty& pen,
                              const TrainingOptions& opt, Eigen::MatrixXd& V) {
  const Index R = d.rules, K = Y.rows(), q = Y.cols();
  const Smoothness sm{c};
  Eigen::MatrixXd A = Eigen::MatrixXd::Zero(R, R);
  for (Index i = 0; i < K; ++i)
    for (int a = 0; a < d.per_row; ++a) {
      const auto ia = static_cast<std::size_t>(i * d.per_row + a);
      for (int b = 0; b < d.per_row; ++b) {
        const auto ib = static_cast<std::size_t>(i * d.per_row + b);
        A(d.idx[ia], d.idx[ib]) += d.val[ia] * d.val[ib];
      }
    }
  Eigen::MatrixXd S = Eigen::MatrixXd::Zero(R, R);
  sm.for_pairs([&](Index a, Index b) { S(a, a) += 1, S(b, b) += 1, S(a, b) -= 1, S(b, a) -= 1; });
  S.diagonal().array() += pen.c0;
  const Eigen::RowVectorXd ybar = Y.colwise().mean();
  const Eigen::MatrixXd R0 = Y.rowwise() - ybar;
  Eigen::MatrixXd rhs(R, q);
  for (Index o = 0; o < q; ++o) rhs.col(o) = apply_t(d, R0.col(o));
  VertexFit fit;
  fit.smoothness.resize(q);
  for (Index o = 0; o < q; ++o) fit.smoothness[o] = given_smoothness(opt, o);
  const bool can_choose = opt.choose_smoothness && R <= kDenseChoiceMaxRules;
  const auto repeats = can_choose ? repeat_groups(d) : std::vector<std::vector<Index>>();
  const Index distinct = distinct_samples(K, repeats);
  if (can_choose && distinct >= kMinChoiceSamples) {  // simultaneous diagonalisation: A v = σ S v through S = L Lᵀ
    const Eigen::LLT<Eigen::MatrixXd> Ls(S);
    const Eigen::MatrixXd Linv_A = Ls.matrixL().solve(A);
    const Eigen::MatrixXd C = Ls.matrixL().solve(Linv_A.transpose());  // L⁻¹ A L⁻ᵀ (A symmetric)
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(0.5 * (C + C.transpose()));
    if (es.info() != Eigen::Success) throw NumericalError("train: the eigen solver failed on the normal equations");
    const Eigen::VectorXd sigma = es.eigenvalues().cwiseMax(0.0);
    // the hat matrix's eigenbasis F = B L⁻ᵀ U Σ^(-1/2) (K × R, orthonormal where σ > 0)
    const Eigen::MatrixXd M = Ls.matrixU().solve(es.eigenvectors());
    Eigen::MatrixXd F = Eigen::MatrixXd::Zero(K, R);
    for (Index i = 0; i < R; ++i)
      if (sigma[i] > 1e-300) F.col(i) = apply(d, M.col(i)) / std::sqrt(sigma[i]);
    for (Index o = 0; o < q; ++o) {
      const double lambda = loo_choose(sigma, F, R0.col(o), repeats, 1e-8 * pen.tau, 1e4 * pen.tau);
      fit.smoothness[o] = lambda / pen.tau;
      const Eigen::VectorXd z = es.eigenvectors().transpose() * Ls.matrixL().solve(rhs.col(o));
      const Eigen::VectorXd u = Ls.matrixU().solve(es.eigenvectors() * (z.array() / (sigma.array() + lambda)).matrix());
      V.col(o) = u.array() + ybar[o];
    }
    fit.chosen = true;
    fit.message = "dense generalised eigendecomposition of the " + std::to_string(R) + "-rule normal equations, " +
                  smoothness_text(fit);
    return fit;
  }
  // one factorisation per distinct smoothness (one for all outputs, unless given per output)
  bool ldlt_used = false;
  for (Index o = 0; o < q; ++o) {
    bool done = false;
    for (Index e = 0; e < o && !done; ++e) done = fit.smoothness[e] == fit.smoothness[o];
    if (done) continue;
    std::vector<Index> cols;
    for (Index e = o; e < q; ++e)
      if (fit.smoothness[e] == fit.smoothness[o]) cols.push_back(e);
    const double lambda = fit.smoothness[o] * pen.tau;
    Eigen::MatrixXd N = A;
    N += lambda * S;
    Eigen::MatrixXd b(R, static_cast<Index>(cols.size())), x;
    for (std::size_t t = 0; t < cols.size(); ++t) b.col(static_cast<Index>(t)) = rhs.col(cols[t]);
    if (lambda > 0) {  // positive definite (the c₀ I term): Cholesky in place
      Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>> llt(N);
      if (llt.info() != Eigen::Success)
        throw NumericalError("train: the Cholesky factorisation of the " + std::to_string(R) + "-rule normal equations failed");
      x = llt.solve(b);
    } else {  // no smoothness: semi-definite where rules see no sample
      const Eigen::LDLT<Eigen::MatrixXd> ldlt(N);
      if (ldlt.info() != Eigen::Success)
        throw NumericalError("train: the LDLT factorisation of the " + std::to_string(R) + "-rule normal equations failed");
      x = ldlt.solve(b);
      ldlt_used = true;
    }
    for (std::size_t t = 0; t < cols.size(); ++t) V.col(cols[t]) = x.col(static_cast<Index>(t));
  }
  V.rowwise() += ybar;
  fit.message = std::string("dense ") + (ldlt_used ? "LDLT" : "Cholesky") + " of the " + std::to_string(R) +
                "-rule normal equations, " + smoothness_text(fit) +
                (!opt.choose_smoothness ? ""
                 : can_choose           ? too_few_to_choose(distinct)
                                        : " (too many rules to choose it; set it, or use fewer basis functions)");
  return fit;
}

// Matrix-free Jacobi-preconditioned conjugate gradients on the normal equations (CGNR) per output.
VertexFit cg_least_squares(const BsplineController& c, const Design& d, const Eigen::MatrixXd& Y, const Penalty& pen,
                           const TrainingOptions& opt, Eigen::MatrixXd& V) {
  const Index R = d.rules, K = Y.rows();
  const Smoothness sm{c};
  const Eigen::VectorXd ddiag = sm.diagonal();
  Eigen::VectorXd bdiag = Eigen::VectorXd::Zero(R);
  for (std::size_t at = 0; at < d.idx.size(); ++at) bdiag[d.idx[at]] += d.val[at] * d.val[at];
  const Eigen::RowVectorXd ybar = Y.colwise().mean();
  VertexFit fit;
  fit.smoothness.resize(Y.cols());
  double worst = 0;
  for (Index o = 0; o < Y.cols(); ++o) {
    fit.smoothness[o] = given_smoothness(opt, o);
    const double lambda = fit.smoothness[o] * pen.tau, ridge = lambda * pen.c0;
    const Eigen::VectorXd precond = ((bdiag + lambda * ddiag).array() + ridge).cwiseMax(1e-300).inverse().matrix();
    auto normal = [&](const Eigen::VectorXd& x) {
      return Eigen::VectorXd(apply_t(d, apply(d, x)) + lambda * sm.apply_dtd(x) + ridge * x);
    };
    Eigen::VectorXd x = V.col(o);
    if (x.isZero()) x.setConstant(ybar[o]);  // a fresh controller starts at the mean output
    const Eigen::VectorXd b = apply_t(d, Y.col(o)) + Eigen::VectorXd::Constant(R, ridge * ybar[o]);
    Eigen::VectorXd r = b - normal(x);
    Eigen::VectorXd z = precond.cwiseProduct(r), p = z;
    double rz = r.dot(z);
    const double bnorm = std::max(b.norm(), 1e-300);
    int it = 0;
    for (; it < opt.cg_max_iterations && r.norm() > opt.cg_tolerance * bnorm; ++it) {
      const Eigen::VectorXd Ap = normal(p);
      const double alpha = rz / p.dot(Ap);
      x += alpha * p;
      r -= alpha * Ap;
      z = precond.cwiseProduct(r);
      const double rz_new = r.dot(z);
      p = z + (rz_new / rz) * p;
      rz = rz_new;
    }
    fit.iterations += it;
    worst = std::max(worst, r.norm() / bnorm);
    V.col(o) = x;
  }
  (void)K;
  fit.termination = worst <= opt.cg_tolerance ? Termination::converged : Termination::iteration_limit;
  fit.message = std::string("CG ") +
                (fit.termination == Termination::converged ? "converged"
                                                           : "hit its cap of " + std::to_string(opt.cg_max_iterations) + " iterations") +
                ": relative residual " + sci(worst) + (fit.termination == Termination::converged ? " <= " : " > ") +
                sci(opt.cg_tolerance) + " on " + std::to_string(R) + " rules, " + smoothness_text(fit) +
                (opt.choose_smoothness ? " (too many samples to choose it)" : "");
  return fit;
}
}  // namespace

SolverPlan plan_least_squares(const BsplineController& c, Index samples, Index outputs, const TrainingOptions& opt) {
  const bool penalised = opt.choose_smoothness || (opt.output_smoothness.empty()
                                                       ? opt.smoothness > 0
                                                       : std::all_of(opt.output_smoothness.begin(), opt.output_smoothness.end(),
                                                                     [](double v) { return v > 0; }));
  double sum_n = 0, per_row = 1;
  for (const auto& k : c.knots()) sum_n += k.count(), per_row *= k.order();
  const double R = static_cast<double>(c.rules()), K = static_cast<double>(samples), q = static_cast<double>(outputs);
  // flop estimates: dense Cholesky (four times for the generalised eigendecomposition of the choice);
  // the dual's K×K system plus ~8 PCG iterations of mode-wise DCT products over the grid; CG's
  // iteration cap of design and difference products
  const double dense = R * R * R * (opt.choose_smoothness ? 4 : 1) / 3 + K * per_row * per_row;
  const double dual = 55 * K * K * sum_n + 3 * K * K * K + 8 * R * sum_n;
  const double dual_total = dual + 9 * 4 * R * sum_n * q;  // what the choice leaves out: it compares set-ups
  const double cg = opt.cg_max_iterations * q * (4 * K * per_row + R * (4 * static_cast<double>(c.inputs()) + 6));
  const bool dual_ok = penalised && samples <= kDualMaxSamples;
  LsqSolver solver = opt.lsq_solver;
  if (solver == LsqSolver::automatic)
    solver = dual_ok && (R > opt.dense_limit || dual < dense) ? LsqSolver::dual
             : R <= opt.dense_limit                           ? LsqSolver::dense
                                                              : LsqSolver::cg;
  if (solver == LsqSolver::dual && !dual_ok)
    throw OptionError("TrainingOptions.lsq_solver", "the dual solver needs smoothness > 0 and at most " +
                                                        std::to_string(kDualMaxSamples) + " samples");
  if (solver == LsqSolver::dense && R > opt.dense_limit)
    throw OptionError("TrainingOptions.lsq_solver", "the dense solver takes at most dense_limit = " +
                                                        std::to_string(opt.dense_limit) + " rules; the grid has " +
                                                        std::to_string(c.rules()));
  return {solver, solver == LsqSolver::dual ? dual_total : solver == LsqSolver::dense ? dense + R * R * q : cg};
}

double training_flops(const BsplineController& c, Index samples, Index outputs, const TrainingOptions& opt) {
  double per_row = 1, interior = 0;
  for (const auto& k : c.knots()) per_row *= k.order(), interior += std::max(0, k.count() - k.order());
  const double fit = opt.method == FitMethod::gd
                         ? static_cast<double>(opt.epochs) * static_cast<double>(samples) * per_row *
                               (4 * static_cast<double>(outputs) + 2 * static_cast<double>(c.inputs()))
                         : plan_least_squares(c, samples, outputs, opt).flops;
  // the knot search refits the vertices for every trial knot position (three per knot and pass)
  return fit * (opt.adapt_knots ? 1 + 3 * interior * (opt.knot_passes + 2) : 1);
}

VertexFit least_squares(const BsplineController& c, const Design& d, const Eigen::MatrixXd& P, const Eigen::MatrixXd& Y,
                        const TrainingOptions& opt, Eigen::MatrixXd& V) {
  const Index K = Y.rows();
  if (!opt.output_smoothness.empty() && opt.output_smoothness.size() != static_cast<std::size_t>(Y.cols()))
    throw OptionError("TrainingOptions.output_smoothness", std::to_string(opt.output_smoothness.size()) +
                                                               " values for " + std::to_string(Y.cols()) + " outputs");
  const Smoothness sm{c};
  const Eigen::VectorXd ddiag = sm.diagonal();
  double btb = 0;
  for (const double v : d.val) btb += v * v;
  // λ = smoothness · trace(BᵀB)/trace(DᵀD); the c₀ I term, a faint pull of every vertex toward
  // the output's mean (10⁻³ of the largest DᵀD diagonal), makes the penalty definite: rules that
  // no sample reaches tend to the mean output.
  const Penalty pen{btb / std::max(ddiag.sum(), 1.0), 1e-3 * std::max(ddiag.maxCoeff(), 1.0)};
  const LsqSolver solver = plan_least_squares(c, K, Y.cols(), opt).solver;
  if (solver == LsqSolver::dual) return dual_least_squares(c, d, P, Y, pen, opt, V);
  if (solver == LsqSolver::dense) return dense_least_squares(c, d, Y, pen, opt, V);
  if (opt.choose_smoothness && !(opt.smoothness > 0))
    throw OptionError("TrainingOptions.smoothness", "cannot be chosen for this many samples and rules; give a value");
  return cg_least_squares(c, d, Y, pen, opt, V);
}

VertexFit gradient_descent(const Design& d, const Eigen::MatrixXd& Y, const TrainingOptions& opt, Eigen::MatrixXd& V) {
  const Index K = Y.rows();
  std::vector<Index> order(static_cast<std::size_t>(K));
  std::iota(order.begin(), order.end(), 0);
  std::mt19937_64 rng(opt.seed);
  double L = 0;  // Gershgorin bound of BᵀB/K: with a partition of unity, max_r Σ_i B_r(x_i) / K
  if (opt.batch) {
    Eigen::VectorXd colsum = Eigen::VectorXd::Zero(d.rules);
    for (std::size_t at = 0; at < d.idx.size(); ++at) colsum[d.idx[at]] += d.val[at];
    L = colsum.maxCoeff() / static_cast<double>(K);
  }
  double prev = std::numeric_limits<double>::infinity();
  VertexFit fit;
  fit.termination = Termination::completed;
  int e = 0;
  for (; e < opt.epochs; ++e) {
    const double eta = opt.rate / (1.0 + opt.rate_decay * e);
    if (opt.batch) {
      for (Index o = 0; o < Y.cols(); ++o) {
        const Eigen::VectorXd r = Y.col(o) - apply(d, V.col(o));
        V.col(o) += (eta / (L * static_cast<double>(K))) * apply_t(d, r);
      }
    } else {
      std::shuffle(order.begin(), order.end(), rng);
      for (Index i : order)
        for (Index o = 0; o < Y.cols(); ++o) {
          const std::size_t row = static_cast<std::size_t>(i * d.per_row);
          double yhat = 0;
          for (int t = 0; t < d.per_row; ++t) yhat += d.val[row + t] * V(d.idx[row + t], o);
          const double err = Y(i, o) - yhat;
          for (int t = 0; t < d.per_row; ++t) V(d.idx[row + t], o) += eta * err * d.val[row + t];
        }
    }
    if (opt.tolerance > 0) {
      const double now = rms_of(d, V, Y).squaredNorm();
      if (std::abs(prev - now) < opt.tolerance * opt.tolerance) {
        ++e;
        fit.termination = Termination::converged;
        break;
      }
      prev = now;
    }
  }
  fit.iterations = e;
  fit.message = std::to_string(e) + " epochs of " + (opt.batch ? "batch gradient descent" : "online LMS") +
                (fit.termination == Termination::converged ? ", RMS change below the tolerance" : "");
  return fit;
}

KnotFit fit_on_knots(const BsplineController& c, const std::vector<KnotVector>& knots, const Eigen::MatrixXd& P,
                     const Eigen::MatrixXd& Y, const Eigen::VectorXd& var, const TrainingOptions& opt) {
  KnotFit f{c, {}, {}, 0};
  f.controller.set_knots(knots);
  f.design = design(f.controller, P);
  least_squares(f.controller, f.design, P, Y, opt, f.controller.control_vertices());
  f.rms = rms_of(f.design, f.controller.control_vertices(), Y);
  f.objective = objective(f.rms, var);
  return f;
}

}  // namespace eigenskill::detail
