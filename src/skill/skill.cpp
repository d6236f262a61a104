// The cascade preprocess → eigenspace → controller (§3, Fig. 4): offline fit, online predict.
#include "eigenskill/skill.hpp"

#include <algorithm>
#include <cmath>
#include <map>
#include <numeric>
#include <random>
#include <exception>
#include <sstream>
#include <thread>

#include "../util/names.hpp"
#include "../util/text.hpp"
#include "controllers.hpp"
#include "novelty.hpp"
#include "projection.hpp"

namespace eigenskill {
using Eigen::Index;

namespace {
constexpr std::pair<ControllerKind, std::string_view> kControllerNames[] = {
    {ControllerKind::bspline, "bspline"}, {ControllerKind::knn, "knn"}, {ControllerKind::linear, "linear"}};
constexpr std::pair<PredictStatus, std::string_view> kStatusNames[] = {
    {PredictStatus::ok, "ok"},
    {PredictStatus::outside_trained_region, "outside_trained_region"},
    {PredictStatus::unfamiliar_pattern, "unfamiliar_pattern"},
    {PredictStatus::bad_input, "bad_input"}};
constexpr std::pair<Projection, std::string_view> kProjectionNames[] = {
    {Projection::automatic, "auto"}, {Projection::float32, "float"}, {Projection::fixed, "fixed"}};
const std::vector<int> kDefaultBasis = {11, 7, 7, 5, 5, 3, 3, 3};
}  // namespace

std::string to_string(Projection p) { return util::name_of(kProjectionNames, p); }
Projection projection_from_string(const std::string& s) {
  return util::parse_name(kProjectionNames, s, "SkillOptions.projection");
}

std::string to_string(ControllerKind k) { return util::name_of(kControllerNames, k); }
ControllerKind controller_from_string(const std::string& s) {
  return util::parse_name(kControllerNames, s, "SkillOptions.controller");
}
std::string to_string(PredictStatus s) { return util::name_of(kStatusNames, s); }
std::string to_string(NoveltyTest t) {
  return t == NoveltyTest::residual ? "residual" : t == NoveltyTest::distance ? "distance" : "none";
}

std::optional<OptionError> SkillOptions::check() const {
  auto bad = [](const char* field, const std::string& why) { return OptionError(std::string("SkillOptions.") + field, why); };
  if ((eigenspace.components < 0 && eigenspace.components != kAutoComponents) || eigenspace.components > kMaxInputs)
    return OptionError("EigenspaceOptions.components",
                       "must be auto (-1) or in 0.." + std::to_string(kMaxInputs) + " (the controller takes at most 8 inputs)");
  if (order < 1 || order > kMaxOrder) return bad("order", "must be in 1.." + std::to_string(kMaxOrder));
  if (basis.size() > static_cast<std::size_t>(kMaxInputs)) return bad("basis", "at most 8 counts");
  for (int b : basis)
    if (b < order || b > 10000)
      return bad("basis", "every count must be in " + std::to_string(order) + "..10000 (>= the order)");
  if (!(knot_margin >= 0 && knot_margin <= 10)) return bad("knot_margin", "must be in 0..10");
  for (const auto& d : domain)
    if (!(std::isfinite(d.lo) && std::isfinite(d.hi) && d.lo < d.hi))
      return bad("domain", "'" + d.input + "': the domain lo:hi needs finite lo < hi");
  if (auto_select && controller != ControllerKind::bspline)
    return bad("auto_select", "chooses the B-spline's eigenvectors and basis; use it with --controller bspline");
  if (knn_neighbours < 1 || knn_neighbours > 32) return bad("knn_neighbours", "must be in 1..32");
  if (!(unfamiliar_factor > 0) || !std::isfinite(unfamiliar_factor)) return bad("unfamiliar_factor", "must be a finite number > 0");
  if (novelty_components < 0 || novelty_components > kMaxComponents)
    return bad("novelty_components", "must be in 0.." + std::to_string(kMaxComponents) + " (0: the controller's n)");
  if (novelty_folds < 0 || novelty_folds == 1 || novelty_folds > 100)
    return bad("novelty_folds", "must be 0 (calibrate on the training frames) or in 2..100");
  if (validation_folds < 0 || validation_folds == 1 || validation_folds > 100)
    return bad("validation_folds", "must be 0 (none) or in 2..100");
  for (std::size_t i = 0; i < scenarios.size(); ++i)
    if (!(scenarios[i] > 0 && scenarios[i] < 1) || (i && !(scenarios[i] < scenarios[i - 1])))
      return bad("scenarios", "fractions in (0, 1), coarse to fine (decreasing), e.g. 0.25");
  if (scenarios.size() > 8) return bad("scenarios", "at most 8 local scenarios");
  for (const auto& name : scenario_outputs)
    if (std::find(outputs.begin(), outputs.end(), name) == outputs.end() && !outputs.empty())
      return bad("scenario_outputs", "'" + name + "' is not one of the outputs (" + util::join(outputs, ", ") + ")");
  if (!scenario_outputs.empty() && scenarios.empty())
    return bad("scenario_outputs", "names the outputs local scenarios narrow; give the scenarios too (e.g. --scenarios 0.15)");
  if (eigenspace.components > 0)
    if (auto e = eigenspace.check()) return e;
  if (auto e = training.check()) return e;
  return std::nullopt;
}

std::string FitSummary::validation_source() const {
  if (validation_frames) return "validation on " + std::to_string(validation_frames) + " check frames";
  return std::to_string(validation_folds) + "-fold validation";
}

std::string FitSummary::full() const {
  std::ostringstream o;
  o.precision(6);
  o << "frames        " << frames << "\n";
  if (!eigenspace.solver.empty()) o << "eigenspace    " << eigenspace.brief() << "\n";
  o << controller.full();
  o << "training RMS ";
  for (Index i = 0; i < training_rms.size(); ++i) o << " " << training_rms[i];
  o << "\n";
  if (validation_rms.size()) {
    o << validation_source() << " RMS";
    for (Index i = 0; i < validation_rms.size(); ++i) o << " " << validation_rms[i];
    o << "\n";
  }
  for (const auto& c : candidates) {
    o << (c.chosen ? "auto (chosen) " : "auto          ") << c.components << " EV, basis";
    for (std::size_t i = 0; i < c.basis.size(); ++i) o << (i ? "," : " ") << c.basis[i];
    o << ": validation RMS";
    for (Index i = 0; i < c.validation_rms.size(); ++i) o << " " << c.validation_rms[i];
    o << ", score " << c.score << "\n";
  }
  if (flat_components > 0)
    o << "warning       " << flat_components << " of the controller's components carry no variance (eigenvalue <= "
      << kFlatEigenvalue << " of the first): the training patterns vary along fewer directions; use fewer components\n";
  if (projection_deviation >= 0)
    o << "projection    " << (fixed_projection ? "fixed point" : "float") << " (fixed point moves actions by "
      << 100 * projection_deviation << "% of the range, " << 100 * projection_of_error
      << "% of the validation RMS, novelty distances by " << 100 * projection_novelty_shift << "% of the threshold"
      << (fixed_projection ? ")\n" : ": over the 1%/5%/10% limits)\n");
  return o.str();
}

namespace {
std::uint64_t fnv1a(std::uint64_t h, const void* data, std::size_t n) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
  return h;
}

// Frames of a dataset, preprocessed, as a pattern stream (streaming eigenspace fit).
class DatasetPatterns final : public PatternStream<float> {
 public:
  DatasetPatterns(const Dataset& d, const Preprocessor& p, const std::vector<std::string>& inputs, const ProgressFn& prog)
      : d_(d), p_(p), inputs_(inputs), progress_(prog) {}
  Index dim() const override { return p_.dim(); }
  void rewind() override {
    next_ = 0;
    ++pass_;
  }
  Index read(Eigen::Ref<Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> b) override {
    Index r = 0;
    for (; r < b.rows() && next_ < d_.size(); ++r, ++next_) {
      PatternStatus s = PatternStatus::ok;
      d_.with_frame(next_, inputs_, [&](const FrameView& f) {
        s = p_.apply(f, std::span<float>(b.row(r).data(), static_cast<std::size_t>(b.cols())));
      });
      if (s != PatternStatus::ok) throw DatasetError("dataset row " + std::to_string(next_ + 1) + ": " + to_string(s));
      if (progress_) progress_({"eigenspace pass " + std::to_string(pass_), next_ + 1, d_.size()});
    }
    return r;
  }

 private:
  const Dataset& d_;
  const Preprocessor& p_;
  const std::vector<std::string>& inputs_;
  const ProgressFn& progress_;
  std::size_t next_ = 0;
  int pass_ = 0;
};

using RowPatterns = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;

// Some rows of a pattern source as a stream (a novelty fold of a streaming fit).
class RowsStream final : public PatternStream<float> {
 public:
  RowsStream(const detail::PatternSource& s, const std::vector<Index>& rows, Index dim) : s_(s), rows_(rows), dim_(dim) {}
  Index dim() const override { return dim_; }
  void rewind() override { next_ = 0; }
  Index read(Eigen::Ref<RowPatterns> b) override {
    Index r = 0;
    for (; r < b.rows() && next_ < rows_.size(); ++r, ++next_) s_(rows_[next_], b.row(r).data());
    return r;
  }

 private:
  const detail::PatternSource& s_;
  const std::vector<Index>& rows_;
  Index dim_;
  std::size_t next_ = 0;
};

// The outputs to learn: as given, else the dataset's '# outputs:' line, else every numeric column
// that is not an input.
void resolve_columns(const Dataset& data, SkillOptions& opt) {
  for (const auto& c : opt.inputs) data.numeric_index(c);  // throws naming the column
  if (opt.outputs.empty()) opt.outputs = data.default_outputs();
  if (opt.outputs.empty())
    for (const auto& c : data.numeric_columns())
      if (std::find(opt.inputs.begin(), opt.inputs.end(), c) == opt.inputs.end()) opt.outputs.push_back(c);
  if (opt.outputs.empty()) throw OptionError("SkillOptions.outputs", "no output columns (every numeric column is an input)");
  for (const auto& c : opt.outputs) {
    data.numeric_index(c);
    if (std::find(opt.inputs.begin(), opt.inputs.end(), c) != opt.inputs.end())
      throw OptionError("SkillOptions.outputs", "column '" + c + "' is both an input and an output");
  }
}

// The controller's input names: the numeric input columns without PCA, else p1 … pn.
std::vector<std::string> controller_inputs(const SkillOptions& opt, Index n) {
  if (opt.eigenspace.components == 0) return opt.inputs;
  std::vector<std::string> names;
  for (Index j = 0; j < n; ++j) names.push_back("p" + std::to_string(j + 1));
  return names;
}

// Knot vectors over the training range of each component, widened by the margin (§3.2 step 3),
// or over the input's known domain.
std::vector<KnotVector> knots_for(const SkillOptions& opt, const Eigen::MatrixXd& P) {
  const int inputs = static_cast<int>(P.cols());
  const auto names = controller_inputs(opt, inputs);
  for (const auto& d : opt.domain)
    if (std::find(names.begin(), names.end(), d.input) == names.end())
      throw OptionError("SkillOptions.domain", "'" + d.input + "' is not a controller input (" + util::join(names) + ")");
  if (!opt.basis.empty() && static_cast<int>(opt.basis.size()) < inputs)
    throw OptionError("SkillOptions.basis", std::to_string(opt.basis.size()) + " counts for " + std::to_string(inputs) +
                                                " controller inputs; give one count per component");
  std::vector<KnotVector> knots;
  for (int j = 0; j < inputs; ++j) {
    const int count = opt.basis.empty() ? std::max(kDefaultBasis[static_cast<std::size_t>(j)], opt.order)
                                        : opt.basis[static_cast<std::size_t>(j)];
    double lo = P.col(j).minCoeff(), hi = P.col(j).maxCoeff();
    const auto known = std::find_if(opt.domain.begin(), opt.domain.end(),
                                    [&](const SkillOptions::InputDomain& d) { return d.input == names[static_cast<std::size_t>(j)]; });
    if (known != opt.domain.end()) {
      if (lo < known->lo || hi > known->hi)
        throw OptionError("SkillOptions.domain", "input '" + known->input + "' has training values in " + util::num(lo) + ".." +
                                                     util::num(hi) + ", outside its domain " + util::num(known->lo) + ":" +
                                                     util::num(known->hi));
      lo = known->lo, hi = known->hi;
    } else {
      const double w = std::max(hi - lo, 1e-9);
      lo -= opt.knot_margin * w;
      hi += opt.knot_margin * w;
    }
    if (opt.quantile_knots) {
      const std::vector<double> col(P.col(j).data(), P.col(j).data() + P.rows());
      knots.push_back(KnotVector::quantiles(opt.order, count, col, lo, hi));
    } else {
      knots.push_back(KnotVector::uniform(opt.order, count, lo, hi));
    }
  }
  return knots;
}

// Step 2 of §3.2 onwards: the controller on the projections. `start` (optional) gives the knots
// of a B-spline (cross-validation keeps the full fit's knots).
std::unique_ptr<Controller> fit_controller(const SkillOptions& opt, const Eigen::MatrixXd& P, const Eigen::MatrixXd& Y,
                                           TrainingSummary& summary, const BsplineController* start = nullptr) {
  switch (opt.controller) {
    case ControllerKind::bspline: {
      BsplineController c = start ? *start : BsplineController(knots_for(opt, P), static_cast<int>(Y.cols()));
      TrainingOptions t = opt.training;
      if (start) {  // a validation fold: the full fit's knots, fitted afresh (starting from the full
        // fit's vertices would carry the held-out frames into the fold's answer)
        c.control_vertices().setZero();
        t.adapt_knots = false;
      }
      summary = train(c, P, Y, t);
      return std::make_unique<BsplineSkillController>(std::move(c));
    }
    case ControllerKind::knn:
      summary = {};
      summary.method = "knn";
      summary.message = std::to_string(opt.knn_neighbours) + " neighbours over " + std::to_string(P.rows()) +
                        " training projections";
      return make_knn(P, Y, opt.knn_neighbours);
    case ControllerKind::linear:
      summary = {};
      summary.method = "linear";
      summary.termination = Termination::converged;
      summary.message = "least squares on " + std::to_string(P.cols()) + " inputs (column-pivoting QR)";
      return make_linear(P, Y);
  }
  throw Error("train: unknown controller");
}

Eigen::VectorXd rms_on(const Controller& c, const Eigen::MatrixXd& P, const Eigen::MatrixXd& Y) {
  Eigen::VectorXd sum2 = Eigen::VectorXd::Zero(Y.cols()), p(P.cols()), y(Y.cols());
  for (Index i = 0; i < P.rows(); ++i) {
    p = P.row(i).transpose();
    c.evaluate(p.data(), y.data());
    sum2 += (y - Y.row(i).transpose()).cwiseAbs2();
  }
  return (sum2 / static_cast<double>(std::max<Index>(P.rows(), 1))).cwiseSqrt();
}

// The validation folds (issue 29): frames i ≡ f (mod k), except on a grid design with an axis the
// controller's inputs barely resolve (a step along it moves them less than kWeakAxis × a step along
// the best-resolved axis: depth under a hand camera). A held-out frame's neighbours along such an
// axis are near-duplicates that stay in the fit, and the validation RMS was 10× below the error
// between the grid points; so the frames of one line along the weak axes leave together.
constexpr double kWeakAxis = 0.25;
std::vector<int> validation_folds(const Eigen::MatrixXd& P, const Eigen::MatrixXd& Y, int k) {
  std::vector<int> fold(static_cast<std::size_t>(P.rows()));
  for (Index i = 0; i < P.rows(); ++i) fold[static_cast<std::size_t>(i)] = static_cast<int>(i % k);
  const detail::GridNeighbours g = detail::grid_neighbours(Y);
  if (2 * g.framed.size() < static_cast<std::size_t>(P.rows())) return fold;
  std::vector<double> step(g.axes.size());
  for (std::size_t a = 0; a < g.axes.size(); ++a) {
    std::vector<double> d;
    for (const Index i : g.framed) d.push_back((P.row(g.next[a][static_cast<std::size_t>(i)]) - P.row(i)).norm());
    std::nth_element(d.begin(), d.begin() + static_cast<std::ptrdiff_t>(d.size() / 2), d.end());
    step[a] = d[d.size() / 2];
  }
  const double best = *std::max_element(step.begin(), step.end());
  std::vector<Index> strong;
  for (std::size_t a = 0; a < g.axes.size(); ++a)
    if (step[a] >= kWeakAxis * best) strong.push_back(g.axes[a]);
  if (strong.size() == g.axes.size()) return fold;
  std::map<std::vector<double>, int> line;  // the labels on the well-resolved axes name a line
  for (Index i = 0; i < P.rows(); ++i) {
    std::vector<double> key;
    for (const Index a : strong) key.push_back(Y(i, a));
    const int id = line.emplace(std::move(key), static_cast<int>(line.size())).first->second;
    fold[static_cast<std::size_t>(i)] = id % k;
  }
  return fold;
}

// k-fold cross-validation of the controller on the fixed eigenspace (validation_folds): the error
// to expect on frames near, but not in, the training set.
// The folds hold the full fit's chosen smoothness fixed: choosing it again in every fold (a dense
// eigendecomposition of each fold's K×K dual system) was 57% of a 3,000-frame 6-axis training
// (42 → 25 s), and the stated RMS moved by less than 0.6% on every output. The folds run on the
// cores side by side (two on this machine) when their dual systems fit in 4 GiB together. Each runs
// on a thread of its own even on one core and sums into its own slot, added in fold order: the
// figure is then bit-identical for 1, 2 or 3 workers (a fold on the main thread, whose heap lays
// out buffers differently, changed the last bit of a validation RMS).
Eigen::VectorXd cross_validate(const SkillOptions& options, const Eigen::MatrixXd& P, const Eigen::MatrixXd& Y,
                               const Controller& full, const TrainingSummary& fitted, const ProgressFn& progress) {
  SkillOptions opt = options;
  if (fitted.smoothness_chosen) {
    opt.training.choose_smoothness = false;
    opt.training.output_smoothness.assign(fitted.smoothness.data(), fitted.smoothness.data() + fitted.smoothness.size());
  }
  const int k = opt.validation_folds;
  if (k < 2 || P.rows() < 2 * k) return {};
  const std::vector<int> folds = validation_folds(P, Y, k);
  const auto* b = dynamic_cast<const BsplineSkillController*>(&full);
  std::vector<Eigen::VectorXd> sum2(static_cast<std::size_t>(k), Eigen::VectorXd::Zero(Y.cols()));
  std::vector<Index> counted(static_cast<std::size_t>(k), 0);
  std::vector<std::exception_ptr> failed(static_cast<std::size_t>(k));
  const auto run_fold = [&](int f) {
    try {
      const auto held = static_cast<Index>(std::count(folds.begin(), folds.end(), f));
      if (held == 0 || held == P.rows()) return;
      Eigen::MatrixXd Pt(P.rows() - held, P.cols()), Yt(P.rows() - held, Y.cols()), Ph(held, P.cols()), Yh(held, Y.cols());
      for (Index i = 0, t = 0, h = 0; i < P.rows(); ++i) {
        if (folds[static_cast<std::size_t>(i)] == f) {
          Ph.row(h) = P.row(i), Yh.row(h++) = Y.row(i);
        } else {
          Pt.row(t) = P.row(i), Yt.row(t++) = Y.row(i);
        }
      }
      TrainingSummary s;
      const auto c = fit_controller(opt, Pt, Yt, s, b ? &b->bspline() : nullptr);
      sum2[static_cast<std::size_t>(f)] = rms_on(*c, Ph, Yh).cwiseAbs2() * static_cast<double>(held);
      counted[static_cast<std::size_t>(f)] = held;
    } catch (...) {
      failed[static_cast<std::size_t>(f)] = std::current_exception();
    }
  };
  const double dual_bytes = 8.0 * static_cast<double>(P.rows()) * static_cast<double>(P.rows()) * static_cast<double>(Y.cols() + 2);
  const int workers = std::clamp(static_cast<int>(std::thread::hardware_concurrency()), 1,
                                 std::min(k, static_cast<int>(std::max(1.0, 4.0 * (1 << 30) / std::max(dual_bytes, 1.0)))));
  for (int first = 0; first < k; first += workers) {
    std::vector<std::thread> pool;  // every fold on a thread of its own, whatever the core count
    for (int f = first; f < std::min(k, first + workers); ++f) pool.emplace_back(run_fold, f);
    for (auto& t : pool) t.join();
    for (int f = first; f < std::min(k, first + workers); ++f)
      if (failed[static_cast<std::size_t>(f)]) std::rethrow_exception(failed[static_cast<std::size_t>(f)]);
    if (progress) progress({"validation", static_cast<std::size_t>(std::min(k, first + workers)), static_cast<std::size_t>(k)});
  }
  Eigen::VectorXd total = Eigen::VectorXd::Zero(Y.cols());
  Index all = 0;
  for (int f = 0; f < k; ++f) total += sum2[static_cast<std::size_t>(f)], all += counted[static_cast<std::size_t>(f)];
  if (all == 0) return {};
  return (total / static_cast<double>(all)).cwiseSqrt();
}

// The controller of one fit with its training summary and k-fold validation RMS.
struct ControllerFit {
  std::unique_ptr<Controller> controller;
  TrainingSummary summary;
  Eigen::VectorXd validation_rms;
};

// SkillOptions::auto_select: n and the basis counts with the least k-fold validation error; sets
// them in opt and returns the chosen candidate's fit (all: every projection column there is).
// Chosen by the folds even beside check frames: chosen by 32 check frames on the grasp grid, the
// winner's error on them was the least of 6 draws — 0.17 mm stated for 0.28 mm measured (1.6×);
// the check frames state the chosen model's figures afterwards, unbiased by the choice.
ControllerFit auto_select(SkillOptions& opt, const Eigen::MatrixXd& all, const Eigen::MatrixXd& Y, FitSummary& summary,
                          const ProgressFn& progress) {
  const bool pca = opt.eigenspace.components > 0;
  // around the default for this many outputs (kAutoComponents): 3, 5, 7 for up to 3 axes, 4, 6, 8
  // for 4, 6 and 8 for 6 — fewer components than axes cannot tell the poses apart
  const Index centre = std::clamp(Y.cols() + 2, Index{5}, Index{kMaxInputs});
  std::vector<Index> ns;
  for (const Index n : {centre - 2, centre, centre + 2})
    if (pca && n >= 1 && n <= kMaxInputs && n <= all.cols()) ns.push_back(n);
  if (ns.empty()) ns.push_back(pca ? std::min<Index>(all.cols(), kMaxInputs) : all.cols());
  const Eigen::VectorXd sd =
      ((Y.rowwise() - Y.colwise().mean()).colwise().squaredNorm() / static_cast<double>(Y.rows())).cwiseSqrt().transpose().cwiseMax(1e-300);
  std::vector<std::pair<Index, std::vector<int>>> shapes;
  for (const Index n : ns)
    for (const double scale : {1.0, 2.0 / 3.0}) {
      std::vector<int> basis;
      for (Index j = 0; j < n; ++j)
        basis.push_back(std::max(opt.order, static_cast<int>(std::lround(kDefaultBasis[static_cast<std::size_t>(j)] * scale))));
      if (shapes.empty() || shapes.back().second != basis) shapes.emplace_back(n, basis);
    }
  std::size_t best = 0;
  ControllerFit kept;
  for (std::size_t i = 0; i < shapes.size(); ++i) {
    if (progress) progress({"auto", i, shapes.size()});
    SkillOptions o = opt;
    if (pca) o.eigenspace.components = static_cast<int>(shapes[i].first);
    o.basis = shapes[i].second;
    const Eigen::MatrixXd P = all.leftCols(shapes[i].first);
    ControllerFit f;
    f.controller = fit_controller(o, P, Y, f.summary);
    f.validation_rms = cross_validate(o, P, Y, *f.controller, f.summary, {});
    if (f.validation_rms.size() == 0)
      throw OptionError("SkillOptions.auto_select", "chooses by k-fold validation: give validation_folds >= 2 and at least "
                                                    "2 × folds frames");
    const double score = (f.validation_rms.array() / sd.array()).square().sum();
    summary.candidates.push_back({static_cast<int>(shapes[i].first), o.basis, f.validation_rms, score, false});
    if (i == 0 || score < summary.candidates[best].score) best = i, kept = std::move(f);
  }
  summary.candidates[best].chosen = true;
  if (pca) opt.eigenspace.components = summary.candidates[best].components;
  opt.basis = summary.candidates[best].basis;
  return kept;
}
}  // namespace

SkillModel::SkillModel() = default;
SkillModel::~SkillModel() = default;
SkillModel::SkillModel(SkillModel&&) noexcept = default;
SkillModel& SkillModel::operator=(SkillModel&&) noexcept = default;
SkillModel::SkillModel(const SkillModel& o)
    : options_(o.options_), image_columns_(o.image_columns_), output_units_(o.output_units_), pre_(o.pre_),
      eigenspace_(o.eigenspace_), controller_(o.controller_ ? o.controller_->clone() : nullptr),
      novelty_(o.novelty_), novelty_rows_(o.novelty_rows_), train_P_(o.train_P_), train_Y_(o.train_Y_), summary_(o.summary_), training_report_(o.training_report_),
      fingerprint_(o.fingerprint_), scenarios_(o.scenarios_), fixed_(o.fixed_) {}
SkillModel& SkillModel::operator=(const SkillModel& o) {
  if (this != &o) *this = SkillModel(o);
  return *this;
}

double SkillModel::explained_variance() const {
  return has_eigenspace() ? eigenspace_.explained_variance_ratio().head(components()).sum() : 0.0;
}

const BsplineController* SkillModel::bspline() const {
  const auto* b = dynamic_cast<const BsplineSkillController*>(controller_.get());
  return b ? &b->bspline() : nullptr;
}

namespace {
// The frame with float images of whole numbers 0..255 (numpy arrays of pixel values) as the same
// frame of bytes; nullopt when a float image holds other values.
std::optional<FrameView> as_bytes(const FrameView& f, std::vector<Image8>& bytes, std::vector<ImageView>& views) {
  bytes.clear(), views.clear();
  bytes.reserve(f.images.size());  // views point into it
  for (const auto& v : f.images) {
    if (v.sample == ImageView::Sample::u8) {
      views.push_back(v);
      continue;
    }
    Image8& img = bytes.emplace_back(v.width, v.height, v.channels);
    for (int y = 0; y < v.height; ++y)
      for (int x = 0; x < v.width; ++x)
        for (int c = 0; c < v.channels; ++c) {
          const float s = reinterpret_cast<const float*>(v.row(y) + x * v.pixel_stride)[c];
          if (!(s >= 0 && s <= 255 && s == std::floor(s))) return std::nullopt;
          img.pixels[(static_cast<std::size_t>(y) * v.width + x) * v.channels + c] = static_cast<std::uint8_t>(s);
        }
    views.push_back(img);
  }
  return FrameView{std::span<const ImageView>(views.data(), views.size()), f.values};
}
}  // namespace

// Fixed point where it applies (and, for automatic, where it moves no training prediction by more
// than 1% of the model's expected error); the model remembers the choice.
void SkillModel::choose_projection(SkillModel& m, const Dataset& data, const Eigen::MatrixXd& Y) {
  auto& opt = m.options_;
  if (!m.has_eigenspace() || opt.projection == Projection::float32) {
    opt.projection = Projection::float32;
    return;
  }
  auto q = std::make_shared<const detail::QuantizedProjection>(m.eigenspace_, m.options_.eigenspace.components, m.pre_);
  if (q->empty()) {
    if (opt.projection == Projection::fixed)
      throw OptionError("SkillOptions.projection",
                        "fixed point reads the images' bytes as they are: it cannot be used with --filter gradient or with "
                        "gray patterns of colour images; use --projection float (or auto)");
    opt.projection = Projection::float32;
    return;
  }
  const Eigen::VectorXd range = (Y.colwise().maxCoeff() - Y.colwise().minCoeff()).transpose().cwiseMax(1e-300);
  Prediction pf = m.make_prediction(), pq = m.make_prediction();
  double worst = 0, novelty_shift = 0, of_error = 0;  // the largest change of an action / of a novelty distance
  const Eigen::VectorXd& expected = m.summary_.validation_rms;  // the model's own error on new frames
  bool measured = true;
  std::vector<Image8> bytes;
  std::vector<ImageView> views;
  const std::size_t k = data.size(), step = std::max<std::size_t>(1, k / 200);  // up to 200 frames, spread
  for (std::size_t i = 0; i < k && measured; i += step) {
    data.with_frame(i, opt.inputs, [&](const FrameView& f) {
      const auto fb = as_bytes(f, bytes, views);
      if (!fb || !q->applies(*fb)) {
        measured = false;
        return;
      }
      m.fixed_.reset();
      m.predict_here(*fb, pf);
      m.fixed_ = q;
      m.predict_here(*fb, pq);
    });
    if (!measured) break;
    const Eigen::ArrayXd change = (pq.action - pf.action).cwiseAbs().array();
    worst = std::max(worst, (change / range.array()).maxCoeff());
    if (expected.size() == change.size()) of_error = std::max(of_error, (change / expected.array().max(1e-300)).maxCoeff());
    novelty_shift = std::max({novelty_shift, std::abs(pq.residual - pf.residual) / m.novelty_.residual_threshold,
                              m.novelty_.distance_threshold > 0
                                  ? std::abs(pq.distance - pf.distance) / m.novelty_.distance_threshold
                                  : 0.0});
  }
  // automatic: fixed point only where its rounding moves no action by more than 1% of the output's
  // range and 5% of the model's expected error, and no novelty distance by more than 10% of its
  // threshold (noise-free data has tiny thresholds)
  if (measured) {
    m.summary_.projection_deviation = worst;
    m.summary_.projection_of_error = of_error;
    m.summary_.projection_novelty_shift = novelty_shift;
  }
  if (opt.projection == Projection::automatic &&
      !(measured && worst <= 0.01 && of_error <= 0.05 && novelty_shift <= 0.1)) {
    m.fixed_.reset();
    opt.projection = Projection::float32;
    return;
  }
  m.fixed_ = q;
  m.summary_.fixed_projection = true;
  opt.projection = Projection::fixed;
}

SkillModel SkillModel::fit(const Dataset& data, const SkillOptions& options, const ProgressFn& progress) {
  return fit_with(data, nullptr, options, progress);
}

SkillModel SkillModel::fit(const Dataset& data, const Dataset& check, const SkillOptions& options,
                           const ProgressFn& progress) {
  return fit_with(data, &check, options, progress);
}

SkillModel SkillModel::fit_with(const Dataset& data, const Dataset* check, const SkillOptions& options,
                                const ProgressFn& progress) {
  if (auto bad = options.check()) throw *bad;
  SkillModel m;
  m.options_ = options;
  auto& opt = m.options_;
  resolve_columns(data, opt);
  if (opt.eigenspace.components == SkillOptions::kAutoComponents)
    opt.eigenspace.components = std::clamp(static_cast<int>(opt.outputs.size()) + 2, 5, kMaxInputs);
  if (auto bad = opt.check()) throw *bad;  // again with the outputs known (scenario_outputs names them)
  for (const auto& c : opt.outputs) m.output_units_.push_back(data.unit(c));
  m.image_columns_ = data.image_columns();
  const auto k = static_cast<Index>(data.size());
  const int n = opt.eigenspace.components;
  const Eigen::MatrixXd values = data.numeric(opt.inputs);
  const Eigen::MatrixXd Y = data.numeric(opt.outputs);
  std::uint64_t fp = fnv1a(1469598103934665603ull, Y.data(), static_cast<std::size_t>(Y.size()) * sizeof(double));
  fp = fnv1a(fp, values.data(), static_cast<std::size_t>(values.size()) * sizeof(double));

  Eigen::MatrixXd P, Pc;  // the training frames' and the check frames' controller inputs
  if (check) {
    if (check->size() < 10)
      throw DatasetError(check->root() + ": " + std::to_string(check->size()) +
                         " check frames; a check set needs at least 10 (better 50-200) frames at poses off the design");
    if (check->image_columns() != data.image_columns())
      throw DatasetError(check->root() + ": the check frames' image columns differ from the training data's");
  }
  const Dataset* const all_check = check;
  const Eigen::MatrixXd Yall = check ? check->numeric(opt.outputs) : Eigen::MatrixXd();
  // §6: finer models on the frames near the goal, each its own eigenspace and controller
  const Eigen::VectorXd extent = Y.cwiseAbs().colwise().maxCoeff().transpose();
  Eigen::ArrayXd narrowed = Eigen::ArrayXd::Ones(extent.size());  // 1: the scenarios narrow this output
  if (!opt.scenario_outputs.empty())
    for (std::size_t j = 0; j < opt.outputs.size(); ++j)
      narrowed[static_cast<Index>(j)] = std::count(opt.scenario_outputs.begin(), opt.scenario_outputs.end(), opt.outputs[j]) ? 1.0 : 0.0;
  auto box = [&](double f) { return (extent.array() * (narrowed * f + (1 - narrowed))).eval(); };
  auto rows_within = [](const Eigen::MatrixXd& labels, const Eigen::ArrayXd& half, bool inside) {
    std::vector<std::size_t> rows;
    for (Index i = 0; i < labels.rows(); ++i)
      if ((labels.row(i).transpose().cwiseAbs().array() <= half * (1 + 1e-9)).all() == inside) rows.push_back(static_cast<std::size_t>(i));
    return rows;
  };
  const std::size_t need = std::max<std::size_t>(20, 3 * static_cast<std::size_t>(std::max(opt.eigenspace.components, 1)));
  auto add_scenarios = [&](SkillModel& into) {
    SkillOptions local = opt;
    local.scenarios.clear();
    local.scenario_outputs.clear();
    for (const double f : opt.scenarios) {
      const Eigen::ArrayXd half = box(f);
      const std::vector<std::size_t> rows = rows_within(Y, half, true);
      if (rows.size() < need)
        throw OptionError("SkillOptions.scenarios",
                          "the scenario " + std::to_string(f) + " (labels within that fraction of their extent) has " +
                              std::to_string(rows.size()) + " frames, fewer than " + std::to_string(need) +
                              "; record more near the goal (e.g. sim collect --grid 7,7,7 --grid 6,6,6@0.25)");
      if (progress) progress({"scenario " + std::to_string(f), 0, 1});
      Scenario sc;
      sc.fraction = f;
      sc.half_width = half.matrix();
      sc.gate = scenario_gate(sc.half_width, extent);
      const std::vector<std::size_t> check_rows = rows_within(Yall, half, true);  // they state its figures too
      const Dataset local_check = check_rows.size() >= 10 ? all_check->subset(check_rows) : Dataset();
      sc.model = std::make_shared<const SkillModel>(
          fit_with(data.subset(rows), check_rows.size() >= 10 ? &local_check : nullptr, local, {}));
      into.training_report_ += "scenario " + std::to_string(f) + ": " + std::to_string(rows.size()) + " frames\n" +
                            sc.model->training_report();
      into.scenarios_.push_back(std::move(sc));
    }
  };
  // The whole-range model answers outside the first scenario's box (the scenarios inside it): its
  // figures are stated on the check frames there, and each scenario's on the check frames in its box.
  // A check set of collect's holds a set over the whole range and one over the range of each grid
  // near the goal (Dataset::sets): the whole-range figures come from the first alone — with the
  // near ones they counted the easy poses near the goal too often (0.43 mm stated, 0.49 measured).
  Dataset outer_check;
  if (check) {
    const auto whole = static_cast<Index>(check->sets().size() > 1 ? check->sets()[0] : check->size());
    std::vector<std::size_t> rows(static_cast<std::size_t>(whole));
    std::iota(rows.begin(), rows.end(), std::size_t{0});
    if (!opt.scenarios.empty()) rows = rows_within(Yall.topRows(whole), box(opt.scenarios[0]), false);
    if (rows.size() < check->size() && rows.size() >= 10) outer_check = check->subset(rows), check = &outer_check;
  }
  const Eigen::MatrixXd Yc = check ? check->numeric(opt.outputs) : Eigen::MatrixXd();
  // Scenarios that narrow some outputs only: their dense frames spread the others over the whole
  // range, which the coarse model cannot resolve (it sees them as noise: on the 4-DOF plane its
  // off-grid dx RMS went 4.3 → 15.9 mm with them). The whole-range model is fitted on the frames
  // outside the first scenario's box; inside it the scenario answers.
  if (!opt.scenarios.empty() && !opt.scenario_outputs.empty() && (narrowed == 0).any()) {
    const std::vector<std::size_t> outside = rows_within(Y, box(opt.scenarios[0]), false);
    SkillOptions coarse = opt;
    coarse.scenarios.clear();
    coarse.scenario_outputs.clear();
    if (outside.size() < need)
      throw OptionError("SkillOptions.scenario_outputs", "only " + std::to_string(outside.size()) +
                                                             " frames lie outside the first scenario's range, fewer than " +
                                                             std::to_string(need) + " for the whole-range model");
    SkillModel parent = fit_with(data.subset(outside), check, coarse, progress);
    parent.options_.scenarios = opt.scenarios;
    parent.options_.scenario_outputs = opt.scenario_outputs;
    add_scenarios(parent);
    return parent;
  }
  if (n == 0 && check) Pc = check->numeric(opt.inputs);
  if (n == 0) {  // no PCA: the numeric inputs are the controller's inputs
    if (!m.image_columns_.empty())
      throw OptionError("EigenspaceOptions.components",
                        "0 (no PCA) works on numeric inputs only, but the dataset has images; give the number of "
                        "eigenvectors (e.g. 5)");
    if (opt.inputs.empty() || opt.inputs.size() > static_cast<std::size_t>(kMaxInputs))
      throw OptionError("SkillOptions.inputs", "0 components (no PCA) need 1..8 numeric input columns");
    P = values;
    opt.preprocess.images.clear();
    opt.preprocess.numeric.indices.clear();
  } else {  // §3.1: normalise, stack, eigenspace; then project every frame
    if (m.image_columns_.empty()) opt.preprocess.images.clear();
    opt.preprocess.numeric.indices.clear();
    for (std::size_t j = 0; j < opt.inputs.size(); ++j) opt.preprocess.numeric.indices.push_back(static_cast<int>(j));
    m.pre_ = Preprocessor(opt.preprocess);
    data.with_frame(0, opt.inputs, [&](const FrameView& f) { m.pre_.fit(f, values); });
    // N >= n eigenvectors: the first n feed the controller, all N the novelty tests
    EigenspaceOptions eo = opt.eigenspace;
    eo.components = detail::novelty_components(opt, k, m.pre_.dim());
    RowPatterns X;
    Eigen::MatrixXd gram;  // X's Gram matrix: the folds' are submatrices of it (fit_rows)
    detail::PatternSource source;
    if (opt.streaming) {
      source = [&](Index i, float* out) {
        PatternStatus s = PatternStatus::ok;
        data.with_frame(static_cast<std::size_t>(i), opt.inputs, [&](const FrameView& f) {
          s = m.pre_.apply(f, std::span<float>(out, static_cast<std::size_t>(m.pre_.dim())));
        });
        if (s != PatternStatus::ok) throw DatasetError(data.root() + ": dataset row " + std::to_string(i + 1) + ": " + to_string(s));
      };
      DatasetPatterns src(data, m.pre_, opt.inputs, progress);
      m.eigenspace_ = Eigenspace::fit_stream(src, eo);
    } else {
      X.resize(k, m.pre_.dim());
      for (Index i = 0; i < k; ++i) {
        PatternStatus s = PatternStatus::ok;
        data.with_frame(static_cast<std::size_t>(i), opt.inputs, [&](const FrameView& f) {
          s = m.pre_.apply(f, std::span<float>(X.row(i).data(), static_cast<std::size_t>(X.cols())));
        });
        if (s != PatternStatus::ok) throw DatasetError(data.root() + ": dataset row " + std::to_string(i + 1) + ": " + to_string(s));
        if (progress) progress({"load", static_cast<std::size_t>(i + 1), static_cast<std::size_t>(k)});
      }
      fp = fnv1a(fp, X.data(), static_cast<std::size_t>(X.size()) * sizeof(float));
      if (progress) progress({"eigenspace", 0, 1});
      std::vector<Index> all(static_cast<std::size_t>(k));
      std::iota(all.begin(), all.end(), Index{0});
      m.eigenspace_ = Eigenspace::fit_rows(X, all, eo, gram);  // fit(X), and its Gram matrix kept for the folds
      source = [&](Index i, float* out) { std::copy_n(X.row(i).data(), X.cols(), out); };
    }
    const auto fit_fold = [&](const std::vector<Index>& rows) {
      if (opt.streaming) {
        RowsStream fold(source, rows, m.pre_.dim());
        return Eigenspace::fit_stream(fold, eo);
      }
      return Eigenspace::fit_rows(X, rows, eo, gram);
    };
    m.novelty_ = detail::calibrate_novelty(m.eigenspace_, source, k, Y, opt, fit_fold, progress);
    if (check) {  // the check frames' projections and residuals; the thresholds from them
      Pc.resize(static_cast<Index>(check->size()), m.eigenspace_.components());
      Eigen::VectorXd residual(Pc.rows());
      Eigen::VectorXf x(m.pre_.dim()), p(m.eigenspace_.components());
      const Eigen::MatrixXd check_values = check->numeric(opt.inputs);
      for (Index i = 0; i < Pc.rows(); ++i) {
        PatternStatus s = PatternStatus::ok;
        check->with_frame(static_cast<std::size_t>(i), opt.inputs, [&](const FrameView& f) {
          s = m.pre_.apply(f, std::span<float>(x.data(), static_cast<std::size_t>(x.size())));
        });
        if (s != PatternStatus::ok)
          throw DatasetError(check->root() + ": check row " + std::to_string(i + 1) + ": " + to_string(s));
        residual[i] = m.eigenspace_.project(x.data(), p.data());
        Pc.row(i) = p.cast<double>().transpose();
      }
      detail::calibrate_novelty_on_check(m.novelty_, residual, Pc, m.pre_.dim(), opt);
    }
    m.novelty_rows_ = detail::distance_rows(m.novelty_.projections);
    P = m.novelty_.projections;  // all N columns: the controller takes the first n (auto_select may choose n)
    m.summary_.eigenspace = m.eigenspace_.summary();
  }
  m.fingerprint_ = fp;

  ControllerFit fit;
  if (opt.auto_select) fit = auto_select(opt, P, Y, m.summary_, progress);
  if (n > 0) P = P.leftCols(opt.eigenspace.components).eval();
  if (n > 0 && check) Pc = Pc.leftCols(opt.eigenspace.components).eval();
  if (!fit.controller) {
    if (progress) progress({"controller", 0, 1});
    fit.controller = fit_controller(opt, P, Y, fit.summary);
    if (!check) fit.validation_rms = cross_validate(opt, P, Y, *fit.controller, fit.summary, progress);
  }
  if (check) fit.validation_rms = rms_on(*fit.controller, Pc, Yc);  // measured where the promise is kept or not
  m.controller_ = std::move(fit.controller);
  m.summary_.controller = std::move(fit.summary);
  m.summary_.frames = static_cast<std::size_t>(k);
  m.summary_.training_rms = rms_on(*m.controller_, P, Y);
  m.summary_.validation_rms = std::move(fit.validation_rms);
  m.summary_.validation_folds = m.summary_.validation_rms.size() && !check ? opt.validation_folds : 0;
  m.summary_.validation_frames = check ? check->size() : 0;
  m.summary_.flat_components = m.flat_components();
  choose_projection(m, data, Y);
  m.training_report_ = m.summary_.full();
  m.train_P_ = std::move(P);
  m.train_Y_ = Y;
  add_scenarios(m);
  return m;
}

const Controller& SkillModel::controller() const {
  if (!controller_) throw Error("SkillModel: no model here (make one with SkillModel::fit or SkillModel::load)");
  return *controller_;
}

Prediction SkillModel::make_prediction() const {
  Prediction p;
  p.action.setZero(static_cast<Index>(options_.outputs.size()));
  p.components.setZero(controller_ ? controller_->inputs() : 0);
  p.pattern_.setZero(has_eigenspace() ? pre_.dim() : 0);
  Index N = eigenspace_.components();
  for (const auto& sc : scenarios_) N = std::max(N, sc.model->eigenspace_.components());  // the scenarios share this Prediction
  p.projection_.setZero(N);
  p.coarse_action_.setZero(p.action.size());
  p.coarse_components_.setZero(p.components.size());
  return p;
}

PredictStatus SkillModel::predict(const Frame& frame, Prediction& out) const noexcept {
  if (frame.status != PatternStatus::ok) {
    out.pattern = frame.status;
    return out.status = PredictStatus::bad_input;
  }
  if (frame.images.size() > static_cast<std::size_t>(kMaxFrameImages)) {
    out.pattern = PatternStatus::missing_input;
    return out.status = PredictStatus::bad_input;
  }
  std::array<ImageView, kMaxFrameImages> views;
  for (std::size_t i = 0; i < frame.images.size(); ++i) {
    const Image8& img = frame.images[i];
    if (img.pixels.size() != static_cast<std::size_t>(img.width) * img.height * img.channels) {
      out.pattern = PatternStatus::wrong_size;
      return out.status = PredictStatus::bad_input;
    }
    views[i] = img;
  }
  return predict(FrameView{std::span<const ImageView>(views.data(), frame.images.size()), frame.values}, out);
}

// §6 local scenarios: the whole-range model answers first; where its correction lies well inside a
// finer scenario's range (within 80% of it), the finer model answers instead — if it knows the
// frame (status ok). Coarse to fine, each scenario inside the one before. An output no scenario
// narrows is the finest scenario's to answer: a coarser answer holds it (0), and where the finest
// refuses the frame, so does the model (no coarser model can say how far that output is off). Such
// a whole-range model is fitted without the frames near the goal: a frame it refuses goes to the
// scenarios, the first that knows it answers.
PredictStatus SkillModel::predict(const FrameView& frame, Prediction& out) const noexcept {
  predict_here(frame, out);
  out.scenario = 0;
  const bool partial = !scenarios_.empty() && std::isinf(scenarios_.back().gate.maxCoeff());
  std::size_t first = 0;
  if (partial && out.status == PredictStatus::unfamiliar_pattern)
    for (std::size_t s = 0; s < scenarios_.size() && out.status != PredictStatus::ok; ++s)
      if (scenarios_[s].model->predict_here(frame, out) == PredictStatus::ok) out.scenario = static_cast<int>(s + 1), first = s + 1;
  for (std::size_t s = first; s < scenarios_.size(); ++s) {
    if (out.status != PredictStatus::ok && out.status != PredictStatus::outside_trained_region) break;
    if (!(out.action.array().abs() <= scenarios_[s].gate).all()) break;
    const PredictStatus keep = out.status;
    const double residual = out.residual, distance = out.distance;
    const std::uint32_t mask = out.outside_mask;
    out.coarse_action_ = out.action;
    out.coarse_components_ = out.components;
    if (scenarios_[s].model->predict_here(frame, out) == PredictStatus::ok) {
      out.scenario = static_cast<int>(s + 1);
      continue;
    }
    if (partial) {  // the finer model's answer stands: its refusal, or its clamped correction
      out.scenario = static_cast<int>(s + 1);
      return out.status;
    }
    out.action = out.coarse_action_;  // the finer model does not know the frame: keep the coarser answer
    out.components = out.coarse_components_;
    out.status = keep, out.residual = residual, out.distance = distance, out.outside_mask = mask;
    out.pattern = PatternStatus::ok, out.refused_by = NoveltyTest::none;
    break;
  }
  if (partial && out.scenario < static_cast<int>(scenarios_.size()))
    for (Index j = 0; j < out.action.size(); ++j)
      if (std::isinf(scenarios_.back().gate[j])) out.action[j] = 0;
  return out.status;
}

Eigen::ArrayXd SkillModel::scenario_gate(const Eigen::VectorXd& half_width, const Eigen::VectorXd& extent) {
  Eigen::ArrayXd g = 0.8 * half_width.array();  // well inside: the coarser answer's error stays in range
  for (Index j = 0; j < g.size(); ++j)
    if (j < extent.size() && half_width[j] >= extent[j]) g[j] = std::numeric_limits<double>::infinity();
  return g;
}

int SkillModel::flat_components() const noexcept {
  if (!has_eigenspace() || !controller_) return 0;
  const auto& ev = eigenspace_.eigenvalues();
  int flat = 0;
  for (Index j = 0; j < std::min<Index>(controller_->inputs(), ev.size()); ++j) flat += !(ev[j] > FitSummary::kFlatEigenvalue * ev[0]) ? 1 : 0;
  return flat;
}

PredictStatus SkillModel::predict_here(const FrameView& frame, Prediction& out) const noexcept {
  out.outside_mask = 0;
  out.residual = out.distance = 0;
  out.refused_by = NoveltyTest::none;
  out.pattern = PatternStatus::ok;
  const bool sized = controller_ && out.action.size() == controller_->outputs() &&
                     out.components.size() == controller_->inputs() &&
                     (!has_eigenspace() || (out.pattern_.size() == pre_.dim() &&
                                            out.projection_.size() >= eigenspace_.components()));
  if (!sized) {  // a Prediction made by another model
    out.pattern = PatternStatus::missing_input;
    return out.status = PredictStatus::bad_input;
  }
  if (has_eigenspace() && fixed_ && fixed_->applies(frame)) {  // 8-bit eigenvectors on the frame's bytes
    out.pattern = pre_.check(frame);
    // the pattern buffer (dim ≥ scratch_bytes() floats) is free on this path: scratch for strided pixels
    auto* scratch = reinterpret_cast<std::uint8_t*>(out.pattern_.data());
    if (out.pattern == PatternStatus::ok)
      out.pattern = fixed_->project(frame, out.projection_.data(), out.residual, scratch);
    if (out.pattern != PatternStatus::ok) return out.status = PredictStatus::bad_input;
    for (Index j = 0; j < out.components.size(); ++j) out.components[j] = out.projection_[j];
  } else if (has_eigenspace()) {
    out.pattern = pre_.apply(frame, std::span<float>(out.pattern_.data(), static_cast<std::size_t>(pre_.dim())));
    if (out.pattern != PatternStatus::ok) return out.status = PredictStatus::bad_input;
    out.residual = eigenspace_.project(out.pattern_.data(), out.projection_.data());
    for (Index j = 0; j < out.components.size(); ++j) out.components[j] = out.projection_[j];
  } else {
    if (frame.values.size() < static_cast<std::size_t>(out.components.size())) {
      out.pattern = PatternStatus::missing_input;
      return out.status = PredictStatus::bad_input;
    }
    for (Index j = 0; j < out.components.size(); ++j) {
      out.components[j] = frame.values[static_cast<std::size_t>(j)];
      if (!std::isfinite(out.components[j])) {
        out.pattern = PatternStatus::not_finite;
        return out.status = PredictStatus::bad_input;
      }
    }
  }
  out.outside_mask = controller_->evaluate(out.components.data(), out.action.data());
  // Finite tables can still overflow (control vertices near DBL_MAX, knots 5e-324 apart): a
  // non-finite correction is never an answer to move on, whatever the novelty tests say.
  const auto not_finite = [&] {
    out.pattern = PatternStatus::not_finite_output;
    return out.status = PredictStatus::bad_input;
  };
  if (!out.action.allFinite()) return not_finite();
  if (has_eigenspace()) {  // the novelty tests (docs/novelty.md); the larger excess names the test
    out.distance = detail::nearest_distance(novelty_rows_, novelty_.projections.cols(), out.projection_.data());
    if (!std::isfinite(out.residual) || !std::isfinite(out.distance)) return not_finite();
    const double rs = out.residual / novelty_.residual_threshold;
    const double ds = novelty_.distance_threshold > 0 ? out.distance / novelty_.distance_threshold : 0;
    if (rs > 1 || ds > 1) {
      out.refused_by = rs >= ds ? NoveltyTest::residual : NoveltyTest::distance;
      return out.status = PredictStatus::unfamiliar_pattern;
    }
  }
  return out.status = out.outside_mask ? PredictStatus::outside_trained_region : PredictStatus::ok;
}

Frame SkillModel::load_frame(const Dataset& data, std::size_t row) const {
  if (data.image_columns().size() < image_columns_.size())
    throw DatasetError("dataset '" + data.root() + "' has " + std::to_string(data.image_columns().size()) +
                       " image columns, the model needs " + std::to_string(image_columns_.size()));
  return data.load_frame(row, options_.inputs);
}

EvaluationSummary SkillModel::evaluate(const Dataset& data, const ProgressFn& progress) const {
  EvaluationSummary r;
  r.outputs = options_.outputs;
  const Eigen::MatrixXd Y = data.numeric(options_.outputs);
  const auto q = static_cast<Index>(r.outputs.size());
  Eigen::VectorXd sum2 = Eigen::VectorXd::Zero(q);
  r.max_error = Eigen::VectorXd::Zero(q);
  Prediction pred = make_prediction();
  std::size_t used = 0;
  std::vector<Eigen::VectorXd> e2;  // per frame used: the squared errors (the bootstrap below)
  if (data.image_columns().size() < image_columns_.size())
    throw DatasetError("dataset '" + data.root() + "' has " + std::to_string(data.image_columns().size()) +
                       " image columns, the model needs " + std::to_string(image_columns_.size()));
  for (std::size_t i = 0; i < data.size(); ++i) {
    PredictStatus s = PredictStatus::bad_input;
    data.with_frame(i, options_.inputs, [&](const FrameView& f) { s = predict(f, pred); });
    ++r.frames;
    if (progress) progress({"evaluate", i + 1, data.size()});
    if (s == PredictStatus::bad_input) {
      ++r.bad;
      continue;
    }
    if (s == PredictStatus::unfamiliar_pattern) ++r.unfamiliar;
    if (pred.outside_mask) ++r.outside;
    const Eigen::VectorXd e = (pred.action - Y.row(static_cast<Index>(i)).transpose()).cwiseAbs();
    sum2 += e.cwiseAbs2();
    e2.push_back(e.cwiseAbs2());
    r.max_error = r.max_error.cwiseMax(e);
    ++used;
  }
  r.rms = (sum2 / static_cast<double>(std::max<std::size_t>(used, 1))).cwiseSqrt();
  // the 5th and 95th percentiles of the RMS over resamples of the frames (with replacement)
  constexpr int kResamples = 1000;
  r.rms_low = r.rms_high = r.rms;
  if (used >= 2) {
    std::mt19937_64 rng(1);
    Eigen::MatrixXd boot(kResamples, q);
    for (int b = 0; b < kResamples; ++b) {
      Eigen::VectorXd s2 = Eigen::VectorXd::Zero(q);
      for (std::size_t t = 0; t < used; ++t) s2 += e2[static_cast<std::size_t>(rng() % used)];
      boot.row(b) = (s2 / static_cast<double>(used)).cwiseSqrt().transpose();
    }
    for (Index o = 0; o < q; ++o) {
      std::vector<double> c(boot.col(o).data(), boot.col(o).data() + kResamples);
      std::sort(c.begin(), c.end());
      r.rms_low[o] = c[kResamples / 20];
      r.rms_high[o] = c[kResamples - 1 - kResamples / 20];
    }
  }
  return r;
}

}  // namespace eigenskill
