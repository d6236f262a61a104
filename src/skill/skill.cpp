// The cascade preprocess → eigenspace → controller (§3, Fig. 4): offline fit, online predict.
#include "eigenskill/skill.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "controllers.hpp"

namespace eigenskill {

std::string to_string(ControllerKind k) {
  switch (k) {
    case ControllerKind::bspline: return "bspline";
    case ControllerKind::knn: return "knn";
    case ControllerKind::linear: return "linear";
  }
  return "?";
}

ControllerKind controller_from_string(const std::string& s) {
  if (s == "bspline") return ControllerKind::bspline;
  if (s == "knn") return ControllerKind::knn;
  if (s == "linear") return ControllerKind::linear;
  throw std::invalid_argument("controller '" + s + "': use bspline, knn or linear");
}

std::string to_string(PredictStatus s) {
  switch (s) {
    case PredictStatus::ok: return "ok";
    case PredictStatus::outside_trained_region: return "outside_trained_region";
    case PredictStatus::unfamiliar_pattern: return "unfamiliar_pattern";
    case PredictStatus::bad_input: return "bad_input";
  }
  return "?";
}

std::string SkillOptions::check() const {
  if (eigenspace.components < 0 || eigenspace.components > kMaxInputs)
    return "components must be in 0.." + std::to_string(kMaxInputs) + " (the controller takes at most 8 inputs)";
  if (order < 1 || order > kMaxOrder) return "order must be in 1.." + std::to_string(kMaxOrder);
  for (int b : basis)
    if (b < order) return "every basis count must be >= the order (" + std::to_string(order) + ")";
  if (!(knot_margin >= 0)) return "knot margin must be >= 0";
  if (!(unfamiliar_factor > 0)) return "unfamiliar factor must be > 0";
  if (eigenspace.components > 0) {
    if (auto why = eigenspace.check(); !why.empty()) return why;
  }
  return {};
}

namespace {
const std::vector<int> kDefaultBasis = {11, 7, 7, 5, 5, 3, 3, 3};

std::uint64_t fnv1a(std::uint64_t h, const void* data, std::size_t n) {
  const auto* p = static_cast<const unsigned char*>(data);
  for (std::size_t i = 0; i < n; ++i) h = (h ^ p[i]) * 1099511628211ull;
  return h;
}

double quantile(Eigen::VectorXd v, double q) {
  if (v.size() == 0) return 0;
  std::sort(v.data(), v.data() + v.size());
  const double pos = q * (v.size() - 1);
  const auto lo = static_cast<Eigen::Index>(pos);
  const auto hi = std::min<Eigen::Index>(lo + 1, v.size() - 1);
  return v[lo] + (pos - lo) * (v[hi] - v[lo]);
}

// Frames of a dataset, preprocessed, as a pattern stream (streaming eigenspace fit).
class DatasetPatterns final : public PatternStream<float> {
 public:
  DatasetPatterns(const Dataset& d, const Preprocessor& p, const std::vector<std::string>& inputs, const ProgressFn& prog)
      : d_(d), p_(p), inputs_(inputs), progress_(prog) {}
  Eigen::Index dim() const override { return p_.dim(); }
  void rewind() override { next_ = 0; ++pass_; }
  Eigen::Index read(Eigen::Ref<Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>> b) override {
    Eigen::Index r = 0;
    for (; r < b.rows() && next_ < d_.size(); ++r, ++next_) {
      const Frame f = d_.load_frame(next_, inputs_);
      const auto s = p_.apply(f, std::span<float>(b.row(r).data(), static_cast<std::size_t>(b.cols())));
      if (s != PatternStatus::ok)
        throw std::invalid_argument("dataset row " + std::to_string(next_ + 1) + ": " + to_string(s));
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
}  // namespace

SkillModel::SkillModel() = default;
SkillModel::~SkillModel() = default;
SkillModel::SkillModel(SkillModel&&) noexcept = default;
SkillModel& SkillModel::operator=(SkillModel&&) noexcept = default;
SkillModel::SkillModel(const SkillModel& o)
    : options_(o.options_), image_columns_(o.image_columns_), pre_(o.pre_), eigenspace_(o.eigenspace_),
      controller_(o.controller_ ? o.controller_->clone() : nullptr), unfamiliar_threshold_(o.unfamiliar_threshold_),
      train_P_(o.train_P_), train_Y_(o.train_Y_), train_residuals_(o.train_residuals_),
      training_report_(o.training_report_), fingerprint_(o.fingerprint_) {}
SkillModel& SkillModel::operator=(const SkillModel& o) {
  if (this != &o) *this = SkillModel(o);
  return *this;
}

const BsplineController* SkillModel::bspline() const {
  const auto* b = dynamic_cast<const BsplineSkillController*>(controller_.get());
  return b ? &b->bspline() : nullptr;
}

SkillModel SkillModel::fit(const Dataset& data, const SkillOptions& options, const ProgressFn& progress) {
  if (auto why = options.check(); !why.empty()) throw std::invalid_argument("train: " + why);
  SkillModel m;
  m.options_ = options;
  auto& opt = m.options_;
  for (const auto& c : opt.inputs) data.numeric_index(c);  // throws naming the column
  if (opt.outputs.empty()) opt.outputs = data.default_outputs();
  if (opt.outputs.empty())
    for (const auto& c : data.numeric_columns())
      if (std::find(opt.inputs.begin(), opt.inputs.end(), c) == opt.inputs.end()) opt.outputs.push_back(c);
  if (opt.outputs.empty()) throw std::invalid_argument("train: no output columns (every numeric column is an input)");
  for (const auto& c : opt.outputs) {
    data.numeric_index(c);
    if (std::find(opt.inputs.begin(), opt.inputs.end(), c) != opt.inputs.end())
      throw std::invalid_argument("train: column '" + c + "' is both an input and an output");
  }
  m.image_columns_ = data.image_columns();
  const auto k = static_cast<Eigen::Index>(data.size());
  const int n = opt.eigenspace.components;
  const Eigen::MatrixXd values = data.numeric(opt.inputs);
  const Eigen::MatrixXd Y = data.numeric(opt.outputs);
  std::uint64_t fp = fnv1a(1469598103934665603ull, Y.data(), static_cast<std::size_t>(Y.size()) * sizeof(double));
  fp = fnv1a(fp, values.data(), static_cast<std::size_t>(values.size()) * sizeof(double));

  Eigen::MatrixXd P;
  if (n == 0) {  // no PCA: the numeric inputs are the controller's inputs
    if (!m.image_columns_.empty())
      throw std::invalid_argument("train: --components 0 works on numeric inputs only, but the dataset has images; "
                                  "give the number of eigenvectors (e.g. --components 5)");
    if (opt.inputs.empty() || opt.inputs.size() > static_cast<std::size_t>(kMaxInputs))
      throw std::invalid_argument("train: --components 0 needs 1..8 --inputs columns");
    P = values;
    opt.preprocess.images.clear();
    opt.preprocess.numeric.indices.clear();
  } else {
    if (m.image_columns_.empty()) opt.preprocess.images.clear();
    opt.preprocess.numeric.indices.clear();
    for (std::size_t j = 0; j < opt.inputs.size(); ++j) opt.preprocess.numeric.indices.push_back(static_cast<int>(j));
    m.pre_ = Preprocessor(opt.preprocess);
    m.pre_.fit(data.load_frame(0, opt.inputs), values);
    Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> X;
    if (opt.streaming) {
      DatasetPatterns src(data, m.pre_, opt.inputs, progress);
      m.eigenspace_ = Eigenspace::fit_stream(src, opt.eigenspace);
    } else {
      X.resize(k, m.pre_.dim());
      for (Eigen::Index i = 0; i < k; ++i) {
        const Frame f = data.load_frame(static_cast<std::size_t>(i), opt.inputs);
        const auto s = m.pre_.apply(f, std::span<float>(X.row(i).data(), static_cast<std::size_t>(X.cols())));
        if (s != PatternStatus::ok)
          throw std::invalid_argument("train: dataset row " + std::to_string(i + 1) + ": " + to_string(s));
        if (progress) progress({"load", static_cast<std::size_t>(i + 1), static_cast<std::size_t>(k)});
      }
      fp = fnv1a(fp, X.data(), static_cast<std::size_t>(X.size()) * sizeof(float));
      if (progress) progress({"eigenspace", 0, 1});
      m.eigenspace_ = Eigenspace::fit(X, opt.eigenspace);
    }
    P.resize(k, n);
    m.train_residuals_.resize(k);
    Eigen::VectorXf pattern(m.pre_.dim()), p(n);
    for (Eigen::Index i = 0; i < k; ++i) {
      if (opt.streaming) {
        m.pre_.apply(data.load_frame(static_cast<std::size_t>(i), opt.inputs),
                     std::span<float>(pattern.data(), static_cast<std::size_t>(pattern.size())));
      } else {
        pattern = X.row(i).transpose();
      }
      m.train_residuals_[i] = m.eigenspace_.project(pattern.data(), p.data());
      P.row(i) = p.cast<double>().transpose();
    }
    // A pattern much farther from the eigenspace than the training patterns were is unfamiliar.
    const double floor = 1e-3 * opt.preprocess.c * std::sqrt(static_cast<double>(m.pre_.dim()));
    m.unfamiliar_threshold_ = opt.unfamiliar_factor * std::max(quantile(m.train_residuals_, 0.99), floor);
  }
  m.fingerprint_ = fp;

  if (progress) progress({"controller", 0, 1});
  std::ostringstream report;
  const int inputs = static_cast<int>(P.cols());
  switch (opt.controller) {
    case ControllerKind::bspline: {
      if (!opt.basis.empty() && static_cast<int>(opt.basis.size()) < inputs)
        throw std::invalid_argument("train: --basis gives " + std::to_string(opt.basis.size()) + " counts for " +
                                    std::to_string(inputs) + " controller inputs");
      std::vector<KnotVector> knots;
      for (int j = 0; j < inputs; ++j) {
        const int count = opt.basis.empty() ? std::max(kDefaultBasis[static_cast<std::size_t>(j)], opt.order)
                                            : opt.basis[static_cast<std::size_t>(j)];
        double lo = P.col(j).minCoeff(), hi = P.col(j).maxCoeff();
        const double w = std::max(hi - lo, 1e-9);
        lo -= opt.knot_margin * w;
        hi += opt.knot_margin * w;
        if (opt.quantile_knots) {
          std::vector<double> col(P.col(j).data(), P.col(j).data() + P.rows());
          knots.push_back(KnotVector::quantiles(opt.order, count, col, lo, hi));
        } else {
          knots.push_back(KnotVector::uniform(opt.order, count, lo, hi));
        }
      }
      BsplineController c(std::move(knots), static_cast<int>(Y.cols()));
      const auto summary = train(c, P, Y, opt.training);
      report << summary.full();
      m.controller_ = std::make_unique<BsplineSkillController>(std::move(c));
      break;
    }
    case ControllerKind::knn:
      m.controller_ = make_knn(P, Y, opt.knn_neighbours);
      report << "knn: " << opt.knn_neighbours << " neighbours over " << P.rows() << " training projections\n";
      break;
    case ControllerKind::linear:
      m.controller_ = make_linear(P, Y);
      report << "linear least squares on " << inputs << " inputs\n";
      break;
  }
  m.training_report_ = report.str();
  m.train_P_ = std::move(P);
  m.train_Y_ = Y;
  return m;
}

Prediction SkillModel::make_prediction() const {
  Prediction p;
  p.action.setZero(static_cast<Eigen::Index>(options_.outputs.size()));
  p.components.setZero(controller_ ? controller_->inputs() : 0);
  p.pattern_buffer.setZero(has_eigenspace() ? pre_.dim() : 0);
  p.projection_buffer.setZero(eigenspace_.components());
  return p;
}

PredictStatus SkillModel::predict(const Frame& frame, Prediction& out) const noexcept {
  out.outside_mask = 0;
  out.residual = 0;
  out.pattern = PatternStatus::ok;
  if (!controller_ || out.action.size() != controller_->outputs() || out.components.size() != controller_->inputs()) {
    out.pattern = PatternStatus::bad_shape;
    return out.status = PredictStatus::bad_input;
  }
  if (has_eigenspace()) {
    if (out.pattern_buffer.size() != pre_.dim() || out.projection_buffer.size() != eigenspace_.components()) {
      out.pattern = PatternStatus::bad_shape;
      return out.status = PredictStatus::bad_input;
    }
    out.pattern = pre_.apply(frame, std::span<float>(out.pattern_buffer.data(), static_cast<std::size_t>(pre_.dim())));
    if (out.pattern != PatternStatus::ok) return out.status = PredictStatus::bad_input;
    out.residual = eigenspace_.project(out.pattern_buffer.data(), out.projection_buffer.data());
    for (Eigen::Index j = 0; j < out.components.size(); ++j) out.components[j] = out.projection_buffer[j];
  } else {
    if (frame.values.size() < static_cast<std::size_t>(out.components.size())) {
      out.pattern = PatternStatus::bad_shape;
      return out.status = PredictStatus::bad_input;
    }
    for (Eigen::Index j = 0; j < out.components.size(); ++j) {
      out.components[j] = frame.values[static_cast<std::size_t>(j)];
      if (!std::isfinite(out.components[j])) {
        out.pattern = PatternStatus::not_finite;
        return out.status = PredictStatus::bad_input;
      }
    }
  }
  out.outside_mask = controller_->evaluate(out.components.data(), out.action.data());
  if (has_eigenspace() && out.residual > unfamiliar_threshold_) return out.status = PredictStatus::unfamiliar_pattern;
  return out.status = out.outside_mask ? PredictStatus::outside_trained_region : PredictStatus::ok;
}

Frame SkillModel::load_frame(const Dataset& data, std::size_t row) const {
  if (data.image_columns().size() < image_columns_.size())
    throw DatasetError("dataset '" + data.root() + "' has " + std::to_string(data.image_columns().size()) +
                       " image columns, the model needs " + std::to_string(image_columns_.size()));
  return data.load_frame(row, options_.inputs);
}

EvaluationReport SkillModel::evaluate(const Dataset& data, const ProgressFn& progress) const {
  EvaluationReport r;
  r.outputs = options_.outputs;
  const Eigen::MatrixXd Y = data.numeric(options_.outputs);
  const Eigen::MatrixXd inputs = data.numeric(options_.inputs);
  const auto q = static_cast<Eigen::Index>(r.outputs.size());
  Eigen::VectorXd sum2 = Eigen::VectorXd::Zero(q);
  r.max_error = Eigen::VectorXd::Zero(q);
  Prediction pred = make_prediction();
  std::size_t used = 0;
  for (std::size_t i = 0; i < data.size(); ++i) {
    Frame g;
    if (has_eigenspace()) {
      g = load_frame(data, i);
    } else {
      for (Eigen::Index j = 0; j < inputs.cols(); ++j) g.values.push_back(inputs(static_cast<Eigen::Index>(i), j));
    }
    const auto s = predict(g, pred);
    ++r.frames;
    if (s == PredictStatus::bad_input) {
      ++r.bad;
      continue;
    }
    if (s == PredictStatus::unfamiliar_pattern) ++r.unfamiliar;
    if (pred.outside_mask) ++r.outside;
    const Eigen::VectorXd e = (pred.action - Y.row(static_cast<Eigen::Index>(i)).transpose()).cwiseAbs();
    sum2 += e.cwiseAbs2();
    r.max_error = r.max_error.cwiseMax(e);
    ++used;
    if (progress) progress({"evaluate", i + 1, data.size()});
  }
  r.rms = (sum2 / static_cast<double>(std::max<std::size_t>(used, 1))).cwiseSqrt();
  return r;
}

}  // namespace eigenskill
