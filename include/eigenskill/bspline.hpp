// eigenskill/bspline.hpp — the second component of the paper (§2.3, §3.2, §4.3): a B-spline
// fuzzy controller. Each input (principal component p_j) is covered by B-spline basis
// functions X^j_{i,k} of order k — the linguistic terms; each rule is a tensor product of one
// term per input and has one singleton output per motion value — its control vertex. The
// output blends the firing rules:  y(p) = Σ_rules  Π_j X^j_{i_j,k}(p_j) · c_{i_1…i_n}.
// Because the basis is a partition of unity, y is a convex blend of control vertices (CMAC,
// Albus 1975; Zhang & Knoll's B-spline fuzzy controller, the paper's ref. 9).
//
// This module knows nothing of images: inputs are plain vectors.
#pragma once

#include "eigenskill/export.hpp"

#include "eigenskill/eigen.hpp"
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "eigenskill/error.hpp"

namespace eigenskill {

// A clamped knot vector for `count` basis functions of order `order` (degree order−1):
// t_0 = … = t_{k−1} = a,  interior knots,  t_count = … = t_{count+k−1} = b.
class EIGENSKILL_EXPORT KnotVector {
 public:
  KnotVector() = default;
  // From all knots; throws OptionError unless finite, non-decreasing, clamped
  // (multiplicity `order` at both ends), interior multiplicity <= order, and a < b.
  KnotVector(int order, std::vector<double> knots);
  static KnotVector uniform(int order, int count, double a, double b);
  // Interior knots at quantiles of the data, so every knot span sees about the same number of samples.
  static KnotVector quantiles(int order, int count, std::span<const double> data, double a, double b);
  static KnotVector with_interior(int order, double a, double b, std::vector<double> interior);

  int order() const { return order_; }
  int count() const { return static_cast<int>(knots_.size()) - order_; }  // basis functions
  double lower() const { return knots_.front(); }
  double upper() const { return knots_.back(); }
  const std::vector<double>& knots() const { return knots_; }
  std::vector<double> interior() const;

  // The knot span μ with t_μ <= x < t_{μ+1} (x clamped to [a, b]); basis functions μ−k+1 … μ are
  // the non-zero ones.
  int span(double x) const noexcept;
  // The `order` non-zero basis values at x (Cox–de Boor recursion, de Boor 1972), into values[0..k);
  // returns the index of the first one. x outside [a, b] is clamped.
  int basis(double x, double* values) const noexcept;
  // The same, with first derivatives.
  int basis(double x, double* values, double* derivatives) const noexcept;
  // All `count` basis values at x (tests, plots).
  std::vector<double> basis_all(double x) const;
  // The Greville abscissa of basis function i, (t_{i+1} + … + t_{i+k−1}) / (k−1): where its
  // control vertex sits when the controller is drawn (Fig. 11).
  double greville(int i) const;

 private:
  int order_ = 0;
  std::vector<double> knots_;
};

inline constexpr int kMaxInputs = 8;
inline constexpr int kMaxOrder = 6;

class EIGENSKILL_EXPORT BsplineController {
 public:
  BsplineController() = default;
  // One knot vector per input (1..8 inputs), `outputs` >= 1. Refused before allocation when the
  // control vertices would need more than `memory_cap_bytes`.
  BsplineController(std::vector<KnotVector> knots, int outputs, std::size_t memory_cap_bytes = std::size_t{1} << 30);
  // With given control vertices (rules × outputs, model loading): no zeroed grid is allocated first.
  BsplineController(std::vector<KnotVector> knots, Eigen::MatrixXd control_vertices);

  int inputs() const { return static_cast<int>(knots_.size()); }
  int outputs() const { return static_cast<int>(vertices_.cols()); }
  Eigen::Index rules() const { return vertices_.rows(); }
  const std::vector<KnotVector>& knots() const { return knots_; }
  // rules × outputs; row r is the rule whose term indices (i_1..i_n) have r = Σ i_j · stride_j,
  // with input 0 varying slowest.
  const Eigen::MatrixXd& control_vertices() const { return vertices_; }
  Eigen::MatrixXd& control_vertices() { return vertices_; }
  Eigen::Index stride(int input) const { return strides_[static_cast<std::size_t>(input)]; }
  std::vector<int> term_indices(Eigen::Index rule) const;
  Eigen::Index rule_index(const std::vector<int>& term_indices) const;
  // Replaces the knots (same counts), keeping the control vertices.
  void set_knots(std::vector<KnotVector> knots);

  // The online call: visits only the order^n firing rules, never allocates or throws. Inputs
  // outside [a_j, b_j] are clamped to it; returns the outside mask (bit j: input j was outside the
  // trained region). Non-finite inputs give NaN outputs and a full mask.
  std::uint32_t evaluate(const double* p, double* y) const noexcept;
  Eigen::VectorXd evaluate(const Eigen::VectorXd& p) const;  // throws on wrong size
  Eigen::MatrixXd evaluate_all(const Eigen::MatrixXd& P) const;  // rows are inputs

  // Firing rules and their strengths Π_j X^j(p_j) at p (order^n of each); returns their count.
  int firing(const double* p, Eigen::Index* rules, double* strengths) const noexcept;

  // The rule base in the paper's form (§4.3), with each term's support [t_i, t_{i+k}].
  std::string rules_text(const std::vector<std::string>& input_names, const std::vector<std::string>& output_names,
                         Eigen::Index max_rules = -1) const;

  static std::size_t bytes_needed(const std::vector<int>& counts, int outputs);

 private:
  Eigen::Index layout(int outputs, std::size_t cap);  // validates the grid, sets the strides, returns the rules
  std::vector<KnotVector> knots_;
  std::array<Eigen::Index, kMaxInputs> strides_{};
  Eigen::MatrixXd vertices_;  // rules × outputs (column-major: one column per output)
};

// ---- training (§3.2 steps 4–7)
enum class FitMethod { gd, lsq };
EIGENSKILL_EXPORT std::string to_string(FitMethod m);
EIGENSKILL_EXPORT FitMethod fit_method_from_string(const std::string& s);  // throws OptionError

// How the least-squares problem is solved (all reach the same minimiser):
//  dense  LDLᵀ of the R×R normal equations — small grids;
//  dual   the K×K Woodbury form with the smoothness diagonalised by DCTs — fewer samples than rules;
//  cg     matrix-free Jacobi-preconditioned conjugate gradients — anything else.
enum class LsqSolver { automatic, dense, dual, cg };
EIGENSKILL_EXPORT std::string to_string(LsqSolver s);
EIGENSKILL_EXPORT LsqSolver lsq_solver_from_string(const std::string& s);  // throws OptionError

struct EIGENSKILL_EXPORT TrainingOptions {
  FitMethod method = FitMethod::lsq;
  // Gradient descent (the paper): online per-sample LMS c_r += η e B_r(p). Because the basis is
  // a partition of unity, Σ_r B_r² <= 1, so any η in (0, 2) shrinks that sample's error.
  int epochs = 2000;
  double rate = 0.9;        // η at the first epoch
  double rate_decay = 0.0;  // η_e = η / (1 + rate_decay · e): annealing settles the LMS jitter
  bool batch = false;       // full-batch gradient descent with step 1/L instead of per-sample LMS
  double tolerance = 0.0;   // stop when the training RMS changes less than this over an epoch
  std::uint64_t seed = 1;   // order of samples in online LMS
  // Least squares: min ‖B c − y‖² + λ ‖D c‖² + ρ ‖c − ȳ‖², D = first differences of neighbouring
  // control vertices along each input, λ = smoothness · trace(BᵀB)/trace(DᵀD), ρ = 10⁻³ λ·max diag(DᵀD)
  // (a faint pull toward the mean output for rules no sample reaches).
  double smoothness = 1e-6;
  // Per output instead of `smoothness` (empty: `smoothness` for every output): a chosen fit's
  // values, held fixed in its validation folds.
  std::vector<double> output_smoothness;
  // Choose the smoothness per output by exact leave-one-out cross-validation instead (the frames
  // of one pose leave together): scale-free, from the data alone (dense and dual solvers;
  // `smoothness` is then ignored).
  bool choose_smoothness = false;
  LsqSolver lsq_solver = LsqSolver::automatic;  // automatic: the cheapest for the grid and the samples
  int dense_limit = 3000;                       // the dense solver takes at most this many rules
  int cg_max_iterations = 2000;
  double cg_tolerance = 1e-6;   // relative residual of the normal equations
  // Knot adaptation (§3.2 step 7): passes of coordinate search over the interior knots.
  bool adapt_knots = false;
  int knot_passes = 6;
  double min_knot_gap = 1e-3;  // as a fraction of the input range
  // Refuse, before any work, a training whose estimated cost (rules × samples × passes, in
  // floating-point operations) is over this: 2e12 is a few minutes on one core.
  double max_flops = 2e12;
  std::optional<OptionError> check() const;  // the first invalid field, if any
};

// What training did and why it stopped (Ceres' Solver::Summary).
struct EIGENSKILL_EXPORT TrainingSummary {
  std::string method;             // "lsq", "gd-online", "gd-batch"
  Termination termination = Termination::completed;
  std::string message;            // e.g. "CG converged: relative residual 8.1e-07 <= 1e-06"
  std::vector<Eigen::VectorXd> rms_per_pass;  // training RMS per output after each knot pass
  Eigen::VectorXd initial_rms, final_rms;
  int epochs = 0;                 // gradient-descent epochs run
  int knots_moved = 0;            // accepted knot moves
  int cg_iterations = 0;
  Eigen::VectorXd smoothness;     // least squares: per output, the value used
  bool smoothness_chosen = false;  // by generalised cross-validation
  double seconds = 0;
  std::string brief() const;
  std::string full() const;  // without the time, so equal runs give equal text
};

// Fits the control vertices (and, with adapt_knots, the interior knots) to P (samples × inputs)
// → Y (samples × outputs). Throws OptionError for bad options or sizes, Error for non-finite
// data, NumericalError when the fit produces NaN/Inf.
EIGENSKILL_EXPORT TrainingSummary train(BsplineController& c, const Eigen::MatrixXd& P, const Eigen::MatrixXd& Y,
                      const TrainingOptions& options);

// Training RMS per output.
// "11x7x7": the basis counts of the inputs, the shape of the grid of rules (inspect, messages, the report).
EIGENSKILL_EXPORT std::string grid_text(const std::vector<KnotVector>& knots);

EIGENSKILL_EXPORT Eigen::VectorXd rms_error(const BsplineController& c, const Eigen::MatrixXd& P, const Eigen::MatrixXd& Y);

}  // namespace eigenskill
