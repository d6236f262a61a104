// Knot adaptation (§3.2 step 7, Fig. 3d): move the interior knots to where the function needs
// them. Three stages, each accepting only improvements of the variable-projection objective:
// de Boor's NEWNOT start (one input), coordinate search per knot, joint Levenberg–Marquardt.
#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>

#include "fitting.hpp"

namespace eigenskill::detail {
namespace {
// Interior knots made feasible: inside (a, b), sorted, at least `gap` apart.
std::vector<double> feasible(std::vector<double> in, double a, double b, double gap) {
  const auto m = static_cast<double>(in.size());
  for (std::size_t q = 0; q < in.size(); ++q) in[q] = std::clamp(in[q], a + gap * (q + 1), b - gap * (m - q));
  std::sort(in.begin(), in.end());
  for (std::size_t q = 1; q < in.size(); ++q) in[q] = std::max(in[q], in[q - 1] + gap);
  return in;
}

// |D^k f| density of the fitted spline on each non-empty span, from the jumps of its (k−1)-th
// derivative between neighbouring spans (de Boor 1978, ch. XII), ρ = |D^k f|^(1/k).
std::vector<double> newnot_density(const BsplineController& fit, const Eigen::VectorXd& var, std::vector<double>& mid) {
  const KnotVector& kv = fit.knots()[0];
  const auto& t = kv.knots();
  const int k = kv.order(), n = kv.count();
  std::vector<double> dk1;
  Eigen::VectorXd y(fit.outputs());
  for (int sp = k - 1; sp < n; ++sp) {
    const double lo = t[static_cast<std::size_t>(sp)], hi = t[static_cast<std::size_t>(sp + 1)];
    if (!(hi > lo)) continue;
    const double h = (hi - lo) / (k + 1);
    double d = 0;
    for (Index o = 0; o < fit.outputs(); ++o) {
      double diff = 0, binom = 1;
      for (int i = 0; i < k; ++i) {  // (k−1)-th difference: Σ (−1)^(k−1−i) C(k−1, i) s(lo + (i+1) h)
        const double x = lo + (i + 1) * h;
        fit.evaluate(&x, y.data());
        diff += ((k - 1 - i) % 2 ? -1.0 : 1.0) * binom * y[o];
        binom = binom * (k - 1 - i) / (i + 1);
      }
      d += std::abs(diff) / std::pow(h, k - 1) / std::sqrt(var[o]);
    }
    mid.push_back(0.5 * (lo + hi));
    dk1.push_back(d);
  }
  std::vector<double> rho(mid.size());
  for (std::size_t i = 0; i < mid.size(); ++i) {
    const std::size_t a = i == 0 ? 0 : i - 1, b = i + 1 == mid.size() ? i : i + 1;
    const double jump = std::abs(dk1[b] - dk1[a]) / std::max(mid[b] - mid[a], 1e-300);
    rho[i] = std::pow(jump + 1e-12, 1.0 / k);
  }
  return rho;
}
}  // namespace

// One input: knots that equidistribute ρ (NEWNOT). It finds the basin that local search alone
// misses — Fig. 3's denser knots where sin(2πx²) oscillates faster.
std::vector<KnotVector> newnot_start(const BsplineController& c, std::vector<KnotVector> knots, double& best,
                                     const Eigen::MatrixXd& P, const Eigen::MatrixXd& Y, const Eigen::VectorXd& var,
                                     const TrainingOptions& opt, int& moves) {
  if (knots.size() != 1 || knots[0].order() < 2 || knots[0].interior().empty()) return knots;
  std::vector<KnotVector> trial = knots;
  for (int round = 0; round < 6; ++round) {
    const KnotFit fit = fit_on_knots(c, trial, P, Y, var, opt);
    std::vector<double> mid;
    const std::vector<double> rho = newnot_density(fit.controller, var, mid);
    if (mid.size() < 2) break;
    const auto& t = trial[0].knots();
    const int k = trial[0].order(), n = trial[0].count();
    // new interior knots at equal shares of ∫ρ over the spans
    std::vector<double> edges = {t.front()}, mass = {0.0};
    for (std::size_t i = 0, sp = 0; sp + 1 < t.size(); ++sp) {
      if (!(t[sp + 1] > t[sp])) continue;
      edges.push_back(t[sp + 1]);
      mass.push_back(mass.back() + rho[i++] * (t[sp + 1] - t[sp]));
    }
    std::vector<double> in;
    for (int q = 1; q <= n - k; ++q) {
      const double target = mass.back() * q / (n - k + 1);
      const auto it = std::lower_bound(mass.begin(), mass.end(), target);
      const auto e = static_cast<std::size_t>(std::max<std::ptrdiff_t>(1, it - mass.begin()));
      const double fr = (target - mass[e - 1]) / std::max(mass[e] - mass[e - 1], 1e-300);
      in.push_back(edges[e - 1] + fr * (edges[e] - edges[e - 1]));
    }
    const double a = t.front(), b = t.back();
    trial[0] = KnotVector::with_interior(k, a, b, feasible(in, a, b, opt.min_knot_gap * (b - a)));
    const double f = fit_on_knots(c, trial, P, Y, var, opt).objective;
    if (f < best) best = f, knots = trial, ++moves;
  }
  return knots;
}

// Each interior knot in turn: a coarse scan of its feasible interval, then golden-section
// refinement around the best scan point.
std::vector<KnotVector> coordinate_search(const BsplineController& c, std::vector<KnotVector> knots, double& best,
                                          const Eigen::MatrixXd& P, const Eigen::MatrixXd& Y, const Eigen::VectorXd& var,
                                          const TrainingOptions& opt, int& moves,
                                          std::vector<Eigen::VectorXd>& rms_per_pass) {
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
          return fit_on_knots(c, trial, P, Y, var, opt).objective;
        };
        constexpr int kScan = 7;
        double best_t = in[q], best_f = best;
        for (int i = 0; i < kScan; ++i) {
          const double t = lo + (hi - lo) * i / (kScan - 1), f = at(t);
          if (f < best_f) best_f = f, best_t = t;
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
        if (best_f < best * (1 - 1e-12)) {
          in[q] = best_t;
          knots[j] = KnotVector::with_interior(k, a, b, in);
          best = best_f;
          ++moves;
          moved = true;
        }
      }
    }
    rms_per_pass.push_back(fit_on_knots(c, knots, P, Y, var, opt).rms);
    if (!moved) break;
  }
  return knots;
}

// All interior knots at once: Levenberg–Marquardt on the residual r(t) = (B(t) c*(t) − y)/sqrt(K var)
// with a forward-difference Jacobian. The coordinate search finds the basin; this settles the
// knots jointly.
std::vector<KnotVector> joint_lm(const BsplineController& c, std::vector<KnotVector> knots, const Eigen::MatrixXd& P,
                                 const Eigen::MatrixXd& Y, const Eigen::VectorXd& var, const TrainingOptions& opt,
                                 int& moves) {
  struct Slot {
    std::size_t input, index;
  };
  std::vector<Slot> slots;
  for (std::size_t j = 0; j < knots.size(); ++j)
    for (std::size_t q = 0; q < knots[j].interior().size(); ++q) slots.push_back({j, q});
  if (slots.empty()) return knots;
  auto residuals = [&](const std::vector<KnotVector>& kv) {
    const KnotFit f = fit_on_knots(c, kv, P, Y, var, opt);
    Eigen::VectorXd r(Y.size());
    for (Index o = 0; o < Y.cols(); ++o)
      r.segment(o * Y.rows(), Y.rows()) = (apply(f.design, f.controller.control_vertices().col(o)) - Y.col(o)) /
                                          std::sqrt(var[o] * static_cast<double>(Y.rows()));
    return r;
  };
  auto with = [&](const Eigen::VectorXd& t) {  // knots from a parameter vector, made feasible
    std::vector<KnotVector> kv = knots;
    std::size_t at = 0;
    for (std::size_t j = 0; j < knots.size(); ++j) {
      const double a = knots[j].lower(), b = knots[j].upper();
      std::vector<double> in = knots[j].interior();
      for (double& x : in) x = t[static_cast<Index>(at++)];
      kv[j] = KnotVector::with_interior(knots[j].order(), a, b, feasible(in, a, b, opt.min_knot_gap * (b - a)));
    }
    return kv;
  };
  auto parameters = [&](const std::vector<KnotVector>& kv) {
    Eigen::VectorXd t(static_cast<Index>(slots.size()));
    for (std::size_t i = 0; i < slots.size(); ++i) t[static_cast<Index>(i)] = kv[slots[i].input].interior()[slots[i].index];
    return t;
  };
  Eigen::VectorXd t = parameters(knots);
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
      const auto kv = with(t - M.ldlt().solve(g));
      const Eigen::VectorXd rn = residuals(kv);
      const double fn = rn.squaredNorm();
      if (fn < f * (1 - 1e-12)) {
        t = parameters(kv);
        knots = kv;
        r = rn;
        improved = true;
        const bool small = f - fn < 1e-9 * f;
        f = fn;
        mu = small ? 1e13 : std::max(mu / 3, 1e-9);  // a negligible gain ends the search
        ++moves;
      } else {
        mu *= 4;
      }
    }
    if (!improved) break;
  }
  return knots;
}

}  // namespace eigenskill::detail
