// Fitting the control vertices (§3.2 steps 4–5): the design matrix of the firing rules, least
// squares with a smoothness penalty, and the paper's gradient descent.
#include "fitting.hpp"

#include <Eigen/Cholesky>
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

namespace {
// g = Bᵀ r.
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

std::string sci(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2g", v);
  return b;
}
}  // namespace

Eigen::VectorXd rms_of(const Design& d, const Eigen::MatrixXd& V, const Eigen::MatrixXd& Y) {
  Eigen::VectorXd r(Y.cols());
  for (Index o = 0; o < Y.cols(); ++o)
    r[o] = std::sqrt((apply(d, V.col(o)) - Y.col(o)).squaredNorm() / static_cast<double>(Y.rows()));
  return r;
}

VertexFit least_squares(const BsplineController& c, const Design& d, const Eigen::MatrixXd& Y,
                        const TrainingOptions& opt, Eigen::MatrixXd& V) {
  const Index R = d.rules, K = Y.rows();
  const Smoothness sm{c};
  const Eigen::VectorXd ddiag = sm.diagonal();
  Eigen::VectorXd bdiag = Eigen::VectorXd::Zero(R);
  for (std::size_t at = 0; at < d.idx.size(); ++at) bdiag[d.idx[at]] += d.val[at] * d.val[at];
  const double lambda = opt.smoothness * bdiag.sum() / std::max(ddiag.sum(), 1.0);
  // A faint pull of every vertex towards the output's mean (10⁻³ of the smoothness weight) bounds
  // the condition number, so conjugate gradients converge on large, mostly empty grids; rules with
  // data are governed by the data, rules far from any data tend to the mean output.
  const double ridge = 1e-3 * lambda * ddiag.maxCoeff();
  const Eigen::RowVectorXd ybar = Y.colwise().mean();
  VertexFit fit;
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
      sm.for_pairs([&](Index a, Index b) {
        N(a, a) += lambda, N(b, b) += lambda, N(a, b) -= lambda, N(b, a) -= lambda;
      });
    N.diagonal().array() += ridge;
    rhs.rowwise() += ridge * ybar;
    Eigen::LDLT<Eigen::MatrixXd> ldlt(N);
    if (ldlt.info() != Eigen::Success)
      throw NumericalError("train: the dense LDLT factorisation of the " + std::to_string(R) + "-rule normal equations failed");
    V = ldlt.solve(rhs);
    fit.message = "dense LDLT of the " + std::to_string(R) + "-rule normal equations";
    return fit;
  }
  // Matrix-free preconditioned conjugate gradients on the normal equations (CGNR) per output.
  const Eigen::VectorXd precond = ((bdiag + lambda * ddiag).array() + ridge).cwiseMax(1e-300).inverse().matrix();
  auto normal = [&](const Eigen::VectorXd& x) {
    return Eigen::VectorXd(apply_t(d, apply(d, x)) + lambda * sm.apply_dtd(x) + ridge * x);
  };
  double worst = 0;
  for (Index o = 0; o < Y.cols(); ++o) {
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
  fit.termination = worst <= opt.cg_tolerance ? Termination::converged : Termination::iteration_limit;
  fit.message = std::string("CG ") + (fit.termination == Termination::converged ? "converged" : "hit its cap of " +
                                       std::to_string(opt.cg_max_iterations) + " iterations") +
                ": relative residual " + sci(worst) + (fit.termination == Termination::converged ? " <= " : " > ") +
                sci(opt.cg_tolerance) + " on " + std::to_string(R) + " rules";
  return fit;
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
  least_squares(f.controller, f.design, Y, opt, f.controller.control_vertices());
  f.rms = rms_of(f.design, f.controller.control_vertices(), Y);
  f.objective = objective(f.rms, var);
  return f;
}

}  // namespace eigenskill::detail
