// Internal to the bspline module: the design matrix of the firing rules and the two ways of
// fitting control vertices to it (§3.2 steps 4–5): least squares and gradient descent.
#pragma once

#include <Eigen/Core>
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
Eigen::VectorXd apply(const Design& d, const Eigen::VectorXd& c);  // B c
Eigen::VectorXd rms_of(const Design& d, const Eigen::MatrixXd& V, const Eigen::MatrixXd& Y);

// How a vertex fit stopped.
struct VertexFit {
  int iterations = 0;  // CG iterations (all outputs) or gradient-descent epochs
  Termination termination = Termination::converged;
  std::string message;
};

// min ‖B c − y‖² + λ ‖D c‖² + ridge ‖c − ȳ‖² per output column of Y, into V (rules × outputs;
// V's columns are the CG start). Dense LDLᵀ up to opt.dense_limit rules, else matrix-free CG.
VertexFit least_squares(const BsplineController& c, const Design& d, const Eigen::MatrixXd& Y,
                        const TrainingOptions& opt, Eigen::MatrixXd& V);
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
