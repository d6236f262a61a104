// Internal to the bspline module: the design matrix of the firing rules and the two ways of
// fitting control vertices to it (§3.2 steps 4–5): least squares and gradient descent.
#pragma once

#include <Eigen/Core>
#include <cstdio>
#include <string>
#include <vector>

#include "eigenskill/bspline.hpp"

namespace eigenskill::detail {
using Eigen::Index;

// The design matrix B (samples × rules) in compressed rows: each row holds its firing rules.
struct Design {
  Index rules = 0, samples = 0;
  int per_row = 0;
  std::vector<Index> idx;  // samples × per_row
  std::vector<double> val;
};
Design design(const BsplineController& c, const Eigen::MatrixXd& P);
Eigen::VectorXd apply(const Design& d, const Eigen::VectorXd& c);    // B c
Eigen::VectorXd apply_t(const Design& d, const Eigen::VectorXd& r);  // Bᵀ r
Eigen::VectorXd rms_of(const Design& d, const Eigen::MatrixXd& V, const Eigen::MatrixXd& Y);

// How a vertex fit stopped.
struct VertexFit {
  int iterations = 0;  // CG iterations (all outputs) or gradient-descent epochs
  Termination termination = Termination::converged;
  std::string message;
  Eigen::VectorXd smoothness;  // per output: the value used (least squares)
  bool chosen = false;         // chosen by leave-one-out cross-validation
};

// The given (not chosen) smoothness of output o: TrainingOptions::output_smoothness, else smoothness.
inline double given_smoothness(const TrainingOptions& opt, Index o) {
  return opt.output_smoothness.empty() ? opt.smoothness : opt.output_smoothness[static_cast<std::size_t>(o)];
}

// The least-squares penalty λ S, S = DᵀD + c₀ I, with λ = smoothness · tau per output.
struct Penalty {
  double tau = 0;  // trace(BᵀB) / trace(DᵀD): smoothness is scale-free in the basis
  double c0 = 0;   // 10⁻³ max diag(DᵀD)
};
inline constexpr Index kDenseChoiceMaxRules = 1500;  // the dense choice's eigendecomposition is O(R³)

// Leave-one-out cross-validation by the hat matrix's diagonal chooses the smoothness: the λ in
// [lo, hi] minimising Σ_i (e_i / (1 − H_ii))², e = r − H r, for the fit ȳ + H₀ (y − ȳ) with
// H₀ = F diag(σ / (σ + λ)) Fᵀ (F's columns orthonormal; r = y − ȳ): H = H₀ + (I − H₀) 11ᵀ / K. A pose recorded several times (a group of `repeats`) leaves with its
// repeats: e_g ← (I − H_gg)⁻¹ e_g — else a repeat would vouch for an interpolating fit. It replaced
// generalised cross-validation (Golub, Heath & Wahba 1979), which puts the mean tr H / K in place
// of every H_ii: where the samples crowd in one part of the space (a dense grid near the goal
// beside a coarse one) the leverages differ widely, and GCV chose interpolating fits whose
// validation error was 100× the training error.
double loo_choose(const Eigen::VectorXd& sigma, const Eigen::MatrixXd& F, const Eigen::VectorXd& r,
                  const std::vector<std::vector<Index>>& repeats, double lo, double hi);
// The samples of each design row recorded more than once (a pose recorded twice; groups of ≥ 2): no
// new degree of freedom, so the choice counts the distinct samples, and a repeat leaves with its pose.
std::vector<std::vector<Index>> repeat_groups(const Design& d);
Index distinct_samples(Index K, const std::vector<std::vector<Index>>& repeats);
// With fewer distinct samples than this, cross-validation cannot tell a fit from noise: with two
// (a few images, each recorded many times) every fit that reaches both leaves no degree of
// freedom, and the choice took the smoothest it could (predictions ±0.01 for targets ±1). The
// smoothness is then the given one.
inline constexpr Index kMinChoiceSamples = 10;
// The note a fit's message gets when the choice was asked for but had too few distinct samples.
std::string too_few_to_choose(Index distinct);

// min ‖B c − y‖² + λ ‖D c‖² + ρ ‖c − ȳ‖² per output column of Y (P: the samples B was built
// from), into V (rules × outputs). The solver follows the shape: a dense LDLᵀ of the R×R normal
// equations for small grids, the dual K×K form (dual_solver.cpp) when there are fewer samples
// than rules, else matrix-free conjugate gradients from V.
VertexFit least_squares(const BsplineController& c, const Design& d, const Eigen::MatrixXd& P, const Eigen::MatrixXd& Y,
                        const TrainingOptions& opt, Eigen::MatrixXd& V);
// The least-squares solver for this grid and sample count, with its estimated floating-point
// operations (the dual needs a penalty and K <= kDualMaxSamples; throws on an impossible request).
struct SolverPlan {
  LsqSolver solver = LsqSolver::cg;
  double flops = 0;
};
SolverPlan plan_least_squares(const BsplineController& c, Index samples, Index outputs, const TrainingOptions& opt);
// The whole training's estimated operations (vertex fit, times the knot search's trial fits).
double training_flops(const BsplineController& c, Index samples, Index outputs, const TrainingOptions& opt);
// The dual form (see dual_solver.cpp).
VertexFit dual_least_squares(const BsplineController& c, const Design& d, const Eigen::MatrixXd& P,
                             const Eigen::MatrixXd& Y, const Penalty& pen, const TrainingOptions& opt, Eigen::MatrixXd& V);
inline constexpr Index kDualMaxSamples = 3000;  // G is K×K dense
// A number in messages: two significant digits.
inline std::string sci(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%.2g", v);
  return b;
}
// Gradient descent on the squared error (the paper's step 5), from V.
VertexFit gradient_descent(const Design& d, const Eigen::MatrixXd& Y, const TrainingOptions& opt, Eigen::MatrixXd& V);

// Σ_o MSE_o / var_o: the knot search's objective, independent of the outputs' units.
inline double objective(const Eigen::VectorXd& rms, const Eigen::VectorXd& var) {
  return (rms.array().square() / var.array()).sum();
}

// Variable projection (§3.2 step 7): a candidate knot vector per input is scored with the
// least-squares-optimal control vertices for it — the limit step 5's gradient descent reaches.
struct KnotFit {
  BsplineController controller;  // with the candidate knots and its fitted vertices
  Design design;
  Eigen::VectorXd rms;
  double objective = 0;
};
KnotFit fit_on_knots(const BsplineController& c, const std::vector<KnotVector>& knots, const Eigen::MatrixXd& P,
                     const Eigen::MatrixXd& Y, const Eigen::VectorXd& var, const TrainingOptions& opt);

// The three stages of knot adaptation; each returns the knots it ends on and counts accepted moves.
// They only accept improvements of the objective, so the training error never rises.
std::vector<KnotVector> newnot_start(const BsplineController& c, std::vector<KnotVector> knots, double& best,
                                     const Eigen::MatrixXd& P, const Eigen::MatrixXd& Y, const Eigen::VectorXd& var,
                                     const TrainingOptions& opt, int& moves);
std::vector<KnotVector> coordinate_search(const BsplineController& c, std::vector<KnotVector> knots, double& best,
                                          const Eigen::MatrixXd& P, const Eigen::MatrixXd& Y, const Eigen::VectorXd& var,
                                          const TrainingOptions& opt, int& moves,
                                          std::vector<Eigen::VectorXd>& rms_per_pass);
std::vector<KnotVector> joint_lm(const BsplineController& c, std::vector<KnotVector> knots, const Eigen::MatrixXd& P,
                                 const Eigen::MatrixXd& Y, const Eigen::VectorXd& var, const TrainingOptions& opt,
                                 int& moves);

}  // namespace eigenskill::detail
