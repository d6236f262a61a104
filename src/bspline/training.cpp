// Training the B-spline fuzzy controller (§3.2 steps 4–7): validate, fit the control vertices,
// optionally adapt the knots, and report why it stopped.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <sstream>

#include "../util/names.hpp"
#include "fitting.hpp"

namespace eigenskill {
using Eigen::Index;

namespace {
constexpr std::pair<FitMethod, std::string_view> kFitNames[] = {{FitMethod::gd, "gd"}, {FitMethod::lsq, "lsq"}};
constexpr std::pair<LsqSolver, std::string_view> kLsqNames[] = {
    {LsqSolver::automatic, "auto"}, {LsqSolver::dense, "dense"}, {LsqSolver::dual, "dual"}, {LsqSolver::cg, "cg"}};

detail::VertexFit fit_vertices(const BsplineController& c, const detail::Design& d, const Eigen::MatrixXd& P,
                               const Eigen::MatrixXd& Y, const TrainingOptions& opt, Eigen::MatrixXd& V) {
  return opt.method == FitMethod::lsq ? detail::least_squares(c, d, P, Y, opt, V) : detail::gradient_descent(d, Y, opt, V);
}
}  // namespace

std::string to_string(FitMethod m) { return util::name_of(kFitNames, m); }
FitMethod fit_method_from_string(const std::string& s) { return util::parse_name(kFitNames, s, "TrainingOptions.method"); }
std::string to_string(LsqSolver s) { return util::name_of(kLsqNames, s); }
LsqSolver lsq_solver_from_string(const std::string& s) {
  return util::parse_name(kLsqNames, s, "TrainingOptions.lsq_solver");
}

std::optional<OptionError> TrainingOptions::check() const {
  auto bad = [](const char* field, const std::string& why) { return OptionError(std::string("TrainingOptions.") + field, why); };
  if (epochs < 0 || epochs > 10'000'000) return bad("epochs", "must be in 0..10000000");
  if (method == FitMethod::gd && !(rate > 0 && rate < 2)) return bad("rate", "must be in (0, 2)");
  if (!(rate_decay >= 0) || !std::isfinite(rate_decay)) return bad("rate_decay", "must be a finite number >= 0");
  if (!(tolerance >= 0) || !std::isfinite(tolerance)) return bad("tolerance", "must be a finite number >= 0");
  if (!(smoothness >= 0) || !std::isfinite(smoothness)) return bad("smoothness", "must be a finite number >= 0");
  for (const double v : output_smoothness)
    if (!(v >= 0) || !std::isfinite(v)) return bad("output_smoothness", "every value must be a finite number >= 0");
  if (dense_limit < 0) return bad("dense_limit", "must be >= 0");
  if (cg_max_iterations < 1) return bad("cg_max_iterations", "must be >= 1");
  if (!(cg_tolerance > 0 && cg_tolerance < 1)) return bad("cg_tolerance", "must be in (0, 1)");
  if (knot_passes < 0 || knot_passes > 1000) return bad("knot_passes", "must be in 0..1000");
  if (!(min_knot_gap > 0 && min_knot_gap < 0.5)) return bad("min_knot_gap", "must be in (0, 0.5)");
  if (!(max_flops > 0) || !std::isfinite(max_flops)) return bad("max_flops", "must be a finite number > 0");
  return std::nullopt;
}

Eigen::VectorXd rms_error(const BsplineController& c, const Eigen::MatrixXd& P, const Eigen::MatrixXd& Y) {
  if (P.rows() != Y.rows() || P.cols() != c.inputs() || Y.cols() != c.outputs())
    throw OptionError("rms_error", "the sizes of P and Y do not match the controller");
  return detail::rms_of(detail::design(c, P), c.control_vertices(), Y);
}

TrainingSummary train(BsplineController& c, const Eigen::MatrixXd& P, const Eigen::MatrixXd& Y,
                      const TrainingOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  if (auto bad = opt.check()) throw *bad;
  if (P.rows() != Y.rows())
    throw OptionError("train", std::to_string(P.rows()) + " input rows but " + std::to_string(Y.rows()) + " output rows");
  if (P.rows() < 1) throw OptionError("train", "no samples");
  if (P.cols() != c.inputs() || Y.cols() != c.outputs())
    throw OptionError("train", "the data have " + std::to_string(P.cols()) + " inputs and " + std::to_string(Y.cols()) +
                " outputs, the controller " + std::to_string(c.inputs()) + " and " + std::to_string(c.outputs()));
  if (!P.allFinite() || !Y.allFinite()) throw NumericalError("train: the samples contain NaN or Inf");
  if (const double flops = detail::training_flops(c, P.rows(), Y.cols(), opt); flops > opt.max_flops) {
    const std::string grid = grid_text(c.knots());
    char b[64];
    std::snprintf(b, sizeof b, "%.1e operations, over the cap of %.1e", flops, opt.max_flops);
    throw OptionError("TrainingOptions.max_flops",
                      "training the " + grid + " grid (" + std::to_string(c.rules()) + " rules) on " +
                          std::to_string(P.rows()) + " samples would take about " + b +
                          " (minutes to hours); use fewer basis functions (SkillOptions.basis)" +
                          (opt.adapt_knots ? " or no knot adaptation" : "") + ", or raise the cap");
  }

  TrainingSummary s;
  s.method = opt.method == FitMethod::gd ? (opt.batch ? "gd-batch" : "gd-online") : "lsq";
  detail::Design d = detail::design(c, P);
  s.initial_rms = detail::rms_of(d, c.control_vertices(), Y);
  const Eigen::VectorXd var =
      ((Y.rowwise() - Y.colwise().mean()).colwise().squaredNorm() / static_cast<double>(Y.rows())).cwiseMax(1e-300);

  const std::vector<KnotVector> start_knots = c.knots();
  const Eigen::MatrixXd start_vertices = c.control_vertices();
  if (opt.adapt_knots) {  // step 7, then back to step 4 on the final knots
    double best = detail::fit_on_knots(c, c.knots(), P, Y, var, opt).objective;
    auto knots = detail::newnot_start(c, c.knots(), best, P, Y, var, opt, s.knots_moved);
    knots = detail::coordinate_search(c, std::move(knots), best, P, Y, var, opt, s.knots_moved, s.rms_per_pass);
    knots = detail::joint_lm(c, std::move(knots), P, Y, var, opt, s.knots_moved);
    c.set_knots(std::move(knots));
    d = detail::design(c, P);
  }
  // Steps 4–5 on the final knots: initialise (keep the given vertices) and fit.
  Eigen::MatrixXd V = c.control_vertices();
  const detail::VertexFit fit = fit_vertices(c, d, P, Y, opt, V);
  (opt.method == FitMethod::lsq ? s.cg_iterations : s.epochs) = fit.iterations;
  s.termination = fit.termination;
  s.message = fit.message;
  s.smoothness = fit.smoothness;
  s.smoothness_chosen = fit.chosen;
  Eigen::VectorXd final_rms = detail::rms_of(d, V, Y);
  if (!V.allFinite() || !final_rms.allFinite())
    throw NumericalError("train: the fit produced NaN or Inf control vertices (" + s.message +
                         "); check the labels' scale and the options");
  if (opt.adapt_knots && detail::objective(final_rms, var) > detail::objective(s.initial_rms, var)) {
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
  o << ", " << to_string(termination) << ", " << seconds << " s";
  return o.str();
}

std::string TrainingSummary::full() const {
  std::ostringstream o;
  o.precision(6);
  o << "method        " << method << "\n";
  o << "termination   " << to_string(termination) << ": " << message << "\n";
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
