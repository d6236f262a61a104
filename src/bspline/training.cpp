// Training of the control vertices (§3.2 steps 4–6) and knot adaptation (step 7).
#include <Eigen/Cholesky>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <random>
#include <sstream>
#include <stdexcept>

#include "eigenskill/bspline.hpp"

namespace eigenskill {
using Eigen::Index;

namespace {
// The design matrix B (samples × rules) in compressed rows: each row has the firing rules.
struct Design {
  Index rules = 0;
  int per_row = 0;
  std::vector<Index> idx;     // samples × per_row
  std::vector<double> val;
};

Design design(const BsplineController& c, const Eigen::MatrixXd& P) {
  Design d;
  d.rules = c.rules();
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

// y = B c for one output column.
Eigen::VectorXd apply(const Design& d, const Eigen::VectorXd& c, Index samples) {
  Eigen::VectorXd y(samples);
  for (Index i = 0; i < samples; ++i) {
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

// Neighbouring-vertex differences along every input: D c, with Dᵀ D applied matrix-free.
struct Smoothness {
  std::vector<int> counts;
  std::vector<Index> strides;
  // Visits every pair of neighbouring rules (r, r + stride_j) along input j, without divisions.
  template <typename F>
  void for_pairs(Index rules, F&& f) const {
    for (std::size_t j = 0; j < counts.size(); ++j) {
      const Index st = strides[j], n = counts[j];
      for (Index outer = 0; outer < rules; outer += st * n)
        for (Index i = 0; i + 1 < n; ++i)
          for (Index r = outer + i * st, end = r + st; r < end; ++r) f(r, r + st);
    }
  }
  Eigen::VectorXd apply_dtd(const Eigen::VectorXd& c) const {
    Eigen::VectorXd out = Eigen::VectorXd::Zero(c.size());
    for_pairs(c.size(), [&](Index a, Index b) {
      const double diff = c[b] - c[a];
      out[a] -= diff;
      out[b] += diff;
    });
    return out;
  }
  Eigen::VectorXd diag_dtd(Index rules) const {
    Eigen::VectorXd dg = Eigen::VectorXd::Zero(rules);
    for_pairs(rules, [&](Index a, Index b) {
      dg[a] += 1;
      dg[b] += 1;
    });
    return dg;
  }
};

Smoothness smoothness_of(const BsplineController& c) {
  Smoothness s;
  Index stride = 1;
  s.strides.resize(c.knots().size());
  for (int j = c.inputs() - 1; j >= 0; --j) {
    s.strides[static_cast<std::size_t>(j)] = stride;
    stride *= c.knots()[static_cast<std::size_t>(j)].count();
  }
  for (const auto& k : c.knots()) s.counts.push_back(k.count());
  return s;
}

Eigen::VectorXd rms_of(const Design& d, const Eigen::MatrixXd& V, const Eigen::MatrixXd& Y) {
  Eigen::VectorXd r(Y.cols());
  for (Index o = 0; o < Y.cols(); ++o)
    r[o] = std::sqrt((apply(d, V.col(o), Y.rows()) - Y.col(o)).squaredNorm() / static_cast<double>(Y.rows()));
  return r;
}

// Least squares for all outputs: (BᵀB + λ DᵀD) c = Bᵀ y. Returns CG iterations (0 when dense).
int least_squares(const BsplineController& c, const Design& d, const Eigen::MatrixXd& Y, const TrainingOptions& opt,
                  Eigen::MatrixXd& V) {
  const Index R = d.rules, K = Y.rows();
  const Smoothness sm = smoothness_of(c);
  const Eigen::VectorXd ddiag = sm.diag_dtd(R);
  Eigen::VectorXd bdiag = Eigen::VectorXd::Zero(R);
  for (std::size_t at = 0; at < d.idx.size(); ++at) bdiag[d.idx[at]] += d.val[at] * d.val[at];
  const double lambda = opt.smoothness * bdiag.sum() / std::max(ddiag.sum(), 1.0);
  // A faint pull of every vertex towards the output's mean (10⁻³ of the smoothness weight) bounds
  // the condition number, so conjugate gradients converge on large, mostly empty grids; rules with
  // data are governed by the data, rules far from any data tend to the mean output.
  const double ridge = 1e-3 * lambda * ddiag.maxCoeff();
  const Eigen::RowVectorXd ybar = Y.colwise().mean();
  if (R <= opt.dense_limit) {
    Eigen::MatrixXd N = Eigen::MatrixXd::Zero(R, R);
    Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(R, Y.cols());
    for (Index i = 0; i < K; ++i)
      for (int a = 0; a < d.per_row; ++a) {
        const auto ia = static_cast<std::size_t>(i * d.per_row + a);
        rhs.row(d.idx[ia]) += d.val[ia] * Y.row(i);
        for (int b = 0; b < d.per_row; ++b) {
          const auto ib = static_cast<std::size_t>(i * d.per_row + b);
          N(d.idx[ia], d.idx[ib]) += d.val[ia] * d.val[ib];
        }
      }
    if (lambda > 0)
      for (Index r = 0; r < R; ++r) {
        Eigen::VectorXd e = Eigen::VectorXd::Unit(R, r);
        N.col(r) += lambda * sm.apply_dtd(e);
      }
    N.diagonal().array() += ridge;
    rhs.rowwise() += ridge * ybar;
    Eigen::LDLT<Eigen::MatrixXd> ldlt(N);
    V = ldlt.solve(rhs);
    return 0;
  }
  // Matrix-free preconditioned conjugate gradients on the normal equations (CGNR) per output.
  const Eigen::VectorXd precond = ((bdiag + lambda * ddiag).array() + ridge).cwiseMax(1e-300).inverse().matrix();
  auto normal = [&](const Eigen::VectorXd& x) {
    return Eigen::VectorXd(apply_t(d, apply(d, x, K)) + lambda * sm.apply_dtd(x) + ridge * x);
  };
  int total = 0;
  for (Index o = 0; o < Y.cols(); ++o) {
    Eigen::VectorXd x = V.col(o);
    if (x.isZero()) x.setConstant(ybar[o]);  // a fresh controller starts at the mean output
    const Eigen::VectorXd b = apply_t(d, Y.col(o)) + Eigen::VectorXd::Constant(R, ridge * ybar[o]);
    Eigen::VectorXd r = b - normal(x);
    Eigen::VectorXd z = precond.cwiseProduct(r), p = z;
    double rz = r.dot(z);
    const double bnorm = std::max(b.norm(), 1e-300);
    for (int it = 0; it < opt.cg_max_iterations && r.norm() > opt.cg_tolerance * bnorm; ++it, ++total) {
      const Eigen::VectorXd Ap = normal(p);
      const double alpha = rz / p.dot(Ap);
      x += alpha * p;
      r -= alpha * Ap;
      z = precond.cwiseProduct(r);
      const double rz_new = r.dot(z);
      p = z + (rz_new / rz) * p;
      rz = rz_new;
    }
    V.col(o) = x;
  }
  return total;
}

// Gradient descent on the squared error (§3.2 step 5). Returns epochs run.
int gradient_descent(const Design& d, const Eigen::MatrixXd& Y, const TrainingOptions& opt, Eigen::MatrixXd& V) {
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
  int e = 0;
  for (; e < opt.epochs; ++e) {
    const double eta = opt.rate / (1.0 + opt.rate_decay * e);
    if (opt.batch) {
      for (Index o = 0; o < Y.cols(); ++o) {
        const Eigen::VectorXd r = Y.col(o) - apply(d, V.col(o), K);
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
        break;
      }
      prev = now;
    }
  }
  return e;
}

// Σ_o MSE_o / var_o: the knot search's objective, independent of the outputs' units.
double objective(const Eigen::VectorXd& rms, const Eigen::VectorXd& var) {
  return (rms.array().square() / var.array()).sum();
}
}  // namespace

Eigen::VectorXd rms_error(const BsplineController& c, const Eigen::MatrixXd& P, const Eigen::MatrixXd& Y) {
  if (P.rows() != Y.rows() || P.cols() != c.inputs() || Y.cols() != c.outputs())
    throw std::invalid_argument("rms_error: sizes do not match the controller");
  return rms_of(design(c, P), c.control_vertices(), Y);
}

TrainingSummary train(BsplineController& c, const Eigen::MatrixXd& P, const Eigen::MatrixXd& Y,
                      const TrainingOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  if (P.rows() != Y.rows())
    throw std::invalid_argument("train: " + std::to_string(P.rows()) + " input rows but " + std::to_string(Y.rows()) +
                                " output rows");
  if (P.rows() < 1) throw std::invalid_argument("train: no samples");
  if (P.cols() != c.inputs() || Y.cols() != c.outputs())
    throw std::invalid_argument("train: data have " + std::to_string(P.cols()) + " inputs and " +
                                std::to_string(Y.cols()) + " outputs, the controller " + std::to_string(c.inputs()) +
                                " and " + std::to_string(c.outputs()));
  if (!P.allFinite() || !Y.allFinite()) throw std::invalid_argument("train: the samples contain NaN or Inf");
  if (opt.method == FitMethod::gd && !(opt.rate > 0 && opt.rate < 2))
    throw std::invalid_argument("train: gradient-descent rate must be in (0, 2)");
  if (opt.epochs < 0 || opt.smoothness < 0 || opt.knot_passes < 0 || !(opt.min_knot_gap > 0 && opt.min_knot_gap < 0.5))
    throw std::invalid_argument("train: epochs, smoothness and knot passes must be >= 0, min_knot_gap in (0, 0.5)");

  TrainingSummary s;
  s.method = opt.method == FitMethod::gd ? (opt.batch ? "gd-batch" : "gd-online") : "lsq";
  Design d = design(c, P);
  s.initial_rms = rms_of(d, c.control_vertices(), Y);
  Eigen::VectorXd var = (Y.rowwise() - Y.colwise().mean()).colwise().squaredNorm() / static_cast<double>(Y.rows());
  var = var.cwiseMax(1e-300);

  auto fit = [&](const Design& dd, Eigen::MatrixXd& V) {
    if (opt.method == FitMethod::lsq) {
      s.cg_iterations += least_squares(c, dd, Y, opt, V);
    } else {
      s.epochs += gradient_descent(dd, Y, opt, V);
    }
  };

  const std::vector<KnotVector> start_knots = c.knots();
  const Eigen::MatrixXd start_vertices = c.control_vertices();
  if (opt.adapt_knots) {
    // Variable projection: a trial knot position is scored by the least-squares-optimal control
    // vertices for it — the limit that step 5's gradient descent converges to.
    const TrainingOptions& inner = opt;
    auto score = [&](const std::vector<KnotVector>& knots) {
      BsplineController trial = c;
      trial.set_knots(knots);
      Design dd = design(trial, P);
      Eigen::MatrixXd V = trial.control_vertices();
      least_squares(trial, dd, Y, inner, V);
      return objective(rms_of(dd, V, Y), var);
    };
    std::vector<KnotVector> knots = c.knots();
    double best = score(knots);
    // One input: start from de Boor's knot placement (NEWNOT, de Boor 1978, ch. XII): knots that
    // equidistribute |D^k f|^(1/k), estimated from the jumps of the fitted spline's (k−1)-th
    // derivative. It finds the basin that local search alone misses (Fig. 3: denser knots where
    // sin(2πx²) oscillates faster).
    if (knots.size() == 1 && knots[0].order() >= 2 && !knots[0].interior().empty()) {
      std::vector<KnotVector> trial = knots;
      for (int round = 0; round < 6; ++round) {
        BsplineController fitc = c;
        fitc.set_knots(trial);
        const Design dd = design(fitc, P);
        Eigen::MatrixXd V = fitc.control_vertices();
        least_squares(fitc, dd, Y, inner, V);
        fitc.control_vertices() = V;
        const auto& t = trial[0].knots();
        const int k = trial[0].order(), n = trial[0].count();
        // (k−1)-th derivative per non-empty span, from k−1-th differences of k points inside it
        std::vector<double> mid, dk1;
        for (int sp = k - 1; sp < n; ++sp) {
          const double lo = t[static_cast<std::size_t>(sp)], hi = t[static_cast<std::size_t>(sp + 1)];
          if (!(hi > lo)) continue;
          const double h = (hi - lo) / (k + 1);
          double d = 0;
          for (Index o = 0; o < Y.cols(); ++o) {
            double diff = 0, binom = 1;
            for (int i = 0; i < k; ++i) {  // Σ (−1)^(k−1−i) C(k−1, i) s(lo + (i+1) h)
              const double x = lo + (i + 1) * h;
              Eigen::VectorXd y(Y.cols());
              fitc.evaluate(&x, y.data());
              diff += ((k - 1 - i) % 2 ? -1.0 : 1.0) * binom * y[o];
              binom = binom * (k - 1 - i) / (i + 1);
            }
            d += std::abs(diff) / std::pow(h, k - 1) / std::sqrt(var[o]);
          }
          mid.push_back(0.5 * (lo + hi));
          dk1.push_back(d);
        }
        if (mid.size() < 2) break;
        // |D^k f| on each span from the jumps to its neighbours; density ρ = |D^k f|^(1/k)
        std::vector<double> rho(mid.size());
        for (std::size_t i = 0; i < mid.size(); ++i) {
          const std::size_t a = i == 0 ? 0 : i - 1, b = i + 1 == mid.size() ? i : i + 1;
          const double jump = std::abs(dk1[b] - dk1[a]) / std::max(mid[b] - mid[a], 1e-300);
          rho[i] = std::pow(jump + 1e-12, 1.0 / k);
        }
        // new interior knots at equal shares of ∫ρ over the spans
        std::vector<double> edges = {t.front()}, mass = {0.0};
        for (std::size_t i = 0, sp = 0; sp + 1 < t.size(); ++sp) {
          if (!(t[sp + 1] > t[sp])) continue;
          edges.push_back(t[sp + 1]);
          mass.push_back(mass.back() + rho[i++] * (t[sp + 1] - t[sp]));
        }
        const int nint = n - k;
        std::vector<double> in;
        for (int q = 1; q <= nint; ++q) {
          const double target = mass.back() * q / (nint + 1);
          const auto it = std::lower_bound(mass.begin(), mass.end(), target);
          const auto e = static_cast<std::size_t>(std::max<std::ptrdiff_t>(1, it - mass.begin()));
          const double fr = (target - mass[e - 1]) / std::max(mass[e] - mass[e - 1], 1e-300);
          in.push_back(edges[e - 1] + fr * (edges[e] - edges[e - 1]));
        }
        const double a = t.front(), b = t.back(), gap = opt.min_knot_gap * (b - a);
        for (std::size_t q = 0; q < in.size(); ++q) in[q] = std::clamp(in[q], a + gap * (q + 1), b - gap * (in.size() - q));
        for (std::size_t q = 1; q < in.size(); ++q) in[q] = std::max(in[q], in[q - 1] + gap);
        trial[0] = KnotVector::with_interior(k, a, b, in);
        const double f = score(trial);
        if (f < best) best = f, knots = trial, ++s.knots_moved;
      }
    }
    for (int pass = 0; pass < opt.knot_passes; ++pass) {
      bool moved = false;
      for (std::size_t j = 0; j < knots.size(); ++j) {
        const int k = knots[j].order();
        const double a = knots[j].lower(), b = knots[j].upper(), gap = opt.min_knot_gap * (b - a);
        std::vector<double> in = knots[j].interior();
        for (std::size_t q = 0; q < in.size(); ++q) {
          const double lo = (q == 0 ? a : in[q - 1]) + gap, hi = (q + 1 == in.size() ? b : in[q + 1]) - gap;
          if (!(lo < hi)) continue;
          auto at = [&](double t) {
            std::vector<double> trial_in = in;
            trial_in[q] = t;
            std::vector<KnotVector> trial = knots;
            trial[j] = KnotVector::with_interior(k, a, b, trial_in);
            return score(trial);
          };
          // Coarse scan, then golden-section refinement around the best scan point.
          constexpr int kScan = 7;
          double best_t = in[q], best_f = best;
          double ts[kScan], fs[kScan];
          for (int i = 0; i < kScan; ++i) {
            ts[i] = lo + (hi - lo) * i / (kScan - 1);
            fs[i] = at(ts[i]);
            if (fs[i] < best_f) best_f = fs[i], best_t = ts[i];
          }
          double l = std::max(lo, best_t - (hi - lo) / (kScan - 1)), h = std::min(hi, best_t + (hi - lo) / (kScan - 1));
          const double g = 0.5 * (std::sqrt(5.0) - 1);
          double x1 = h - g * (h - l), x2 = l + g * (h - l), f1 = at(x1), f2 = at(x2);
          for (int it = 0; it < 8; ++it) {
            if (f1 < f2) {
              h = x2, x2 = x1, f2 = f1, x1 = h - g * (h - l), f1 = at(x1);
            } else {
              l = x1, x1 = x2, f1 = f2, x2 = l + g * (h - l), f2 = at(x2);
            }
          }
          if (f1 < best_f) best_f = f1, best_t = x1;
          if (f2 < best_f) best_f = f2, best_t = x2;
          if (best_f < best * (1 - 1e-12)) {  // accept only improvements: the RMS never rises
            in[q] = best_t;
            knots[j] = KnotVector::with_interior(k, a, b, in);
            best = best_f;
            ++s.knots_moved;
            moved = true;
          }
        }
      }
      {
        BsplineController trial = c;
        trial.set_knots(knots);
        const Design dd = design(trial, P);
        Eigen::MatrixXd V = trial.control_vertices();
        least_squares(trial, dd, Y, inner, V);
        s.rms_per_pass.push_back(rms_of(dd, V, Y));
      }
      if (!moved) break;
    }
    // Joint refinement of all interior knots: Levenberg–Marquardt on the variable-projection
    // residual r(t) = (B(t) c*(t) − y)/sqrt(K var), Jacobian by forward differences. The coordinate
    // search above finds the basin; this settles the knots jointly. Only improving steps are taken.
    auto residuals = [&](const std::vector<KnotVector>& kv) {
      BsplineController trial = c;
      trial.set_knots(kv);
      const Design dd = design(trial, P);
      Eigen::MatrixXd V = trial.control_vertices();
      least_squares(trial, dd, Y, inner, V);
      Eigen::VectorXd r(Y.size());
      for (Index o = 0; o < Y.cols(); ++o)
        r.segment(o * Y.rows(), Y.rows()) =
            (apply(dd, V.col(o), Y.rows()) - Y.col(o)) / std::sqrt(var[o] * static_cast<double>(Y.rows()));
      return r;
    };
    struct Slot { std::size_t input, index; };
    std::vector<Slot> slots;
    for (std::size_t j = 0; j < knots.size(); ++j)
      for (std::size_t q = 0; q < knots[j].interior().size(); ++q) slots.push_back({j, q});
    auto with = [&](const Eigen::VectorXd& t) {  // knots from a parameter vector, projected to be feasible
      std::vector<KnotVector> kv = knots;
      std::size_t at = 0;
      for (std::size_t j = 0; j < knots.size(); ++j) {
        const double a = knots[j].lower(), b = knots[j].upper(), gap = opt.min_knot_gap * (b - a);
        std::vector<double> in = knots[j].interior();
        const auto m = static_cast<double>(in.size());
        for (std::size_t q = 0; q < in.size(); ++q, ++at)
          in[q] = std::clamp(t[static_cast<Index>(at)], a + gap * (q + 1), b - gap * (m - q));
        std::sort(in.begin(), in.end());
        for (std::size_t q = 1; q < in.size(); ++q) in[q] = std::max(in[q], in[q - 1] + gap);
        kv[j] = KnotVector::with_interior(knots[j].order(), a, b, in);
      }
      return kv;
    };
    if (!slots.empty()) {
      Eigen::VectorXd t(static_cast<Index>(slots.size()));
      for (std::size_t i = 0; i < slots.size(); ++i) t[static_cast<Index>(i)] = knots[slots[i].input].interior()[slots[i].index];
      Eigen::VectorXd r = residuals(knots);
      double f = r.squaredNorm(), mu = 1e-3;
      for (int it = 0; it < opt.knot_passes * 10 && mu < 1e12; ++it) {
        Eigen::MatrixXd J(r.size(), t.size());
        for (Index i = 0; i < t.size(); ++i) {
          const auto& kv = knots[slots[static_cast<std::size_t>(i)].input];
          const double h = 1e-7 * (kv.upper() - kv.lower());
          Eigen::VectorXd tp = t;
          tp[i] += h;
          J.col(i) = (residuals(with(tp)) - r) / h;
        }
        const Eigen::MatrixXd A = J.transpose() * J;
        const Eigen::VectorXd g = J.transpose() * r;
        bool improved = false;
        for (int tries = 0; tries < 12 && !improved; ++tries) {
          Eigen::MatrixXd M = A;
          M.diagonal() += mu * A.diagonal() + Eigen::VectorXd::Constant(t.size(), 1e-12 * (A.diagonal().maxCoeff() + 1e-300));
          const Eigen::VectorXd step = -M.ldlt().solve(g);
          const auto kv = with(t + step);
          const Eigen::VectorXd rn = residuals(kv);
          if (rn.squaredNorm() < f * (1 - 1e-12)) {
            for (std::size_t i = 0; i < slots.size(); ++i) t[static_cast<Index>(i)] = kv[slots[i].input].interior()[slots[i].index];
            knots = kv;
            r = rn;
            const double fn = rn.squaredNorm();
            improved = fn < f;
            const bool small = f - fn < 1e-9 * f;
            f = fn;
            mu = std::max(mu / 3, 1e-9);
            ++s.knots_moved;
            if (small) mu = 1e13;  // converged
          } else {
            mu *= 4;
          }
        }
        if (!improved) break;
      }
    }
    c.set_knots(knots);
    d = design(c, P);
  }
  // Steps 4–5 on the final knots: initialise (keep the given vertices) and fit.
  Eigen::MatrixXd V = c.control_vertices();
  fit(d, V);
  Eigen::VectorXd final_rms = rms_of(d, V, Y);
  if (opt.adapt_knots && objective(final_rms, var) > objective(s.initial_rms, var)) {
    c.set_knots(start_knots);  // never end worse than the start
    V = start_vertices;
    final_rms = s.initial_rms;
  }
  c.control_vertices() = V;
  s.final_rms = final_rms;
  s.rms_per_pass.push_back(final_rms);
  s.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return s;
}

std::string TrainingSummary::brief() const {
  std::ostringstream o;
  o.precision(4);
  o << method << ": RMS";
  for (Index i = 0; i < final_rms.size(); ++i) o << " " << final_rms[i];
  o << " (from";
  for (Index i = 0; i < initial_rms.size(); ++i) o << " " << initial_rms[i];
  o << ")";
  if (epochs) o << ", " << epochs << " epochs";
  if (knots_moved) o << ", " << knots_moved << " knot moves";
  if (cg_iterations) o << ", " << cg_iterations << " CG iterations";
  o << ", " << seconds << " s";
  return o.str();
}

std::string TrainingSummary::full() const {
  std::ostringstream o;
  o.precision(6);
  o << "method        " << method << "\n";
  o << "epochs        " << epochs << "\n";
  o << "knots moved   " << knots_moved << "\n";
  o << "CG iterations " << cg_iterations << "\n";
  o << "initial RMS  ";
  for (Index i = 0; i < initial_rms.size(); ++i) o << " " << initial_rms[i];
  o << "\n";
  for (std::size_t p = 0; p < rms_per_pass.size(); ++p) {
    o << "pass " << p + 1 << " RMS   ";
    for (Index i = 0; i < rms_per_pass[p].size(); ++i) o << " " << rms_per_pass[p][i];
    o << "\n";
  }
  return o.str();
}

}  // namespace eigenskill
