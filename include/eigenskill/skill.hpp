// eigenskill/skill.hpp — the skill model (§3, Fig. 4): the cascade
//     frame → Preprocessor → Eigenspace.project → controller → motion correction
// trained offline from a dataset recorded around the goal pose, applied online per frame.
#pragma once

#include "eigenskill/export.hpp"

#include "eigenskill/eigen.hpp"
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "eigenskill/bspline.hpp"
#include "eigenskill/dataset.hpp"
#include "eigenskill/eigenspace.hpp"
#include "eigenskill/error.hpp"
#include "eigenskill/preprocess.hpp"

namespace eigenskill {

enum class ControllerKind {
  bspline,  // the paper's B-spline fuzzy controller
  knn,      // parametric eigenspace (Murase & Nayar, the paper's ref. 5): nearest training projections
  linear,   // least squares on the components: the baseline a B-spline must beat
};
EIGENSKILL_EXPORT std::string to_string(ControllerKind k);
EIGENSKILL_EXPORT ControllerKind controller_from_string(const std::string& s);  // throws OptionError

// The online projection: float eigenvectors on the preprocessed pattern, or fixed point —
// integer sums straight over an 8-bit frame's bytes, the eigenvectors as integers with a scale per
// vector: |q| ≤ 8,255 in two bytes for the controller's n (and the mean), |q| ≤ 64 in one byte for
// the novelty tests' others (a third of the memory traffic of float).
enum class Projection {
  automatic,  // fixed where it applies and, on the training frames, moves no action by more than 1% of the
              // output's range or 5% of the model's expected error and no novelty distance by more than 10%
              // of its threshold (else float)
  float32,
  fixed,
};
EIGENSKILL_EXPORT std::string to_string(Projection p);
EIGENSKILL_EXPORT Projection projection_from_string(const std::string& s);  // throws OptionError

namespace detail {
class QuantizedProjection;
}

// Everything SkillModel::fit can be told. The defaults are the command's and Python's: both set
// these fields by name through skill_option_table() (train --NAME, SkillModel.fit(NAME=…)).
struct EIGENSKILL_EXPORT SkillOptions {
  // eigenspace.components: kAutoComponents (the default) — two more than the outputs, within 5..8
  // (the paper's 5 for its 3 axes). The patterns of a task with q axes lie on a q-dimensional
  // manifold: with fewer components than axes its poses cannot be told apart, and each axis wants
  // room (6 axes on the grasp cell: off-grid RMS about halved from 5 to 8; 4 axes: dz and dθ a
  // third lower with 6). 0: no PCA, the numeric inputs feed the controller directly.
  static constexpr int kAutoComponents = -1;
  PreprocessOptions preprocess;
  EigenspaceOptions eigenspace = [] {
    EigenspaceOptions e;
    e.components = kAutoComponents;
    return e;
  }();
  bool streaming = false;        // fit the eigenspace from disk batch by batch (data larger than memory)
  ControllerKind controller = ControllerKind::bspline;
  int order = 3;                 // §4: order 3 basis functions on every component
  std::vector<int> basis;        // basis functions per component; empty: 11,7,7,5,5,3,3,3 (Table 1's grids)
  bool quantile_knots = false;   // interior knots at data quantiles instead of uniform
  // Least squares with the smoothness chosen by leave-one-out cross-validation: image grids leave
  // many rules with little data, and the right penalty depends on the data.
  TrainingOptions training = [] {
    TrainingOptions t;
    t.smoothness = 1e-2;
    t.choose_smoothness = true;
    t.rate = 0.5;          // gradient descent: the paper's online LMS, annealed
    t.rate_decay = 0.01;
    t.knot_passes = 3;
    return t;
  }();
  double knot_margin = 0.05;     // knot range = training range widened by this fraction each side
  // The known domain of a controller input (an input column when components = 0, else p1 … pn):
  // its knot range exactly, without the margin; the training values must lie inside it.
  struct InputDomain {
    std::string input;
    double lo = 0, hi = 1;
  };
  std::vector<InputDomain> domain;
  // Choose the number of eigenvectors n (3, 5 or 7, at most the eigenvectors fitted) and the
  // basis counts (the default grid, or one about 2/3 as fine per input) by the k-fold validation
  // error, Σ over outputs of (validation RMS / the output's standard deviation)²; B-spline only.
  // Numeric models (components 0) choose the basis alone.
  bool auto_select = false;
  int knn_neighbours = 4;
  // Novelty detection (docs/novelty.md): a frame is unfamiliar when its distance from an
  // eigenspace of novelty_components eigenvectors (the first n of them feed the controller), or
  // its distance to the nearest training projection within it, exceeds unfamiliar_factor × the
  // 99th percentile of the same distances of training frames held out by novelty_folds-fold
  // cross-validation (each fold's eigenspace fitted without them).
  int novelty_components = 20;   // N (raised to n when smaller; capped by the frames per fold)
  int novelty_folds = 5;         // 0: calibrate on the training frames themselves (optimistic)
  double unfamiliar_factor = 1.0;
  int validation_folds = 5;      // k-fold cross-validation of the controller (0: none)
  Projection projection = Projection::automatic;
  // Local scenarios (§6): for each fraction f, a model of its own trained on the frames whose
  // every label lies within f × the labels' extent — finer models near the goal, chosen online
  // when the coarser model's correction falls well inside their range (e.g. {0.25}).
  std::vector<double> scenarios;
  // The outputs the local scenarios narrow (empty: all). An output not named keeps its whole range
  // in every scenario — an axis the image resolves only once the others are near the goal (the
  // depth of a hand camera looking down: a coarse model brings x, y, θ in, a fine one learns all).
  std::vector<std::string> scenario_outputs;
  std::vector<std::string> inputs;   // numeric sensor columns fed in beside the images (e.g. fx..tz)
  std::vector<std::string> outputs;  // motion columns to learn; empty: the dataset's '# outputs:', else every numeric column not in inputs
  std::optional<OptionError> check() const;  // the first invalid field, if any
};

// The options of SkillOptions by name: the one list the command line and the Python module are
// built from, so both take the same names with the same defaults.
struct EIGENSKILL_EXPORT OptionInfo {
  std::string name;           // e.g. "components", "rate_decay" (the command spells it --rate-decay)
  std::string kind;           // int, float, text, flag, ints, names, roi, float-or-auto
  std::string default_value;  // as text, from SkillOptions{}
  std::string help;
};
EIGENSKILL_EXPORT const std::vector<OptionInfo>& skill_option_table();
// Sets the named option from text ("5", "11,7,7", "true", "auto"); throws OptionError naming it.
EIGENSKILL_EXPORT void set_skill_option(SkillOptions& options, const std::string& name, const std::string& value);
EIGENSKILL_EXPORT std::string get_skill_option(const SkillOptions& options, const std::string& name);

enum class PredictStatus {
  ok,
  outside_trained_region,  // a component fell outside the knot range: the output is clamped
  unfamiliar_pattern,      // unlike anything seen in training (a novelty test refused it): do not move
  bad_input,               // wrong image size or channels, missing input, all-zero image, NaN/Inf
};
EIGENSKILL_EXPORT std::string to_string(PredictStatus s);

// Which novelty test refused a frame.
enum class NoveltyTest {
  none,
  residual,  // too far from the eigenspace (DFFS): the eigenvectors cannot describe the frame
  distance,  // inside it but far from every training projection (DIFS): a combination never seen
};
EIGENSKILL_EXPORT std::string to_string(NoveltyTest t);

// The calibrated novelty tests of a model (docs/novelty.md).
struct EIGENSKILL_EXPORT Novelty {
  int components = 0;             // N: the eigenvectors the tests look in (the first n feed the controller)
  double residual_threshold = 0;  // refuse when the distance from that eigenspace exceeds this
  double distance_threshold = 0;  // … or the distance to the nearest training projection in it (0: test off)
  double false_refusal = 0;       // held-out training frames refused at these thresholds: the rate to expect on genuine frames
  int folds = 0;                  // cross-validation folds of the calibration (0: on the training frames themselves)
  std::size_t check_frames = 0;   // > 0: the thresholds and false_refusal come from this many check frames instead
  Eigen::MatrixXd projections;    // k × N training projections (the distance test)
  Eigen::MatrixXd held_out;       // k × 2: each training frame's residual and distance with its fold held out
};
// The calibration as JSON (docs/json.md): components, folds, check_frames, the two thresholds, false_refusal.
EIGENSKILL_EXPORT std::string to_json(const Novelty& novelty);

class SkillModel;

// The result of one online prediction (ruckig's OutputParameter): sized once by
// SkillModel::make_prediction(), then filled by predict() without allocating.
class EIGENSKILL_EXPORT Prediction {
 public:
  PredictStatus status = PredictStatus::bad_input;
  PatternStatus pattern = PatternStatus::ok;  // why, when status is bad_input
  Eigen::VectorXd action;                     // motion correction per output
  Eigen::VectorXd components;                 // principal components p_1..p_n
  double residual = 0;                        // distance from the novelty eigenspace (N eigenvectors)
  double distance = 0;                        // distance to the nearest training projection in it
  NoveltyTest refused_by = NoveltyTest::none;  // set when status is unfamiliar_pattern
  std::uint32_t outside_mask = 0;             // bit j: component j outside the trained region (clamped)
  int scenario = 0;                           // the local scenario that answered (0: the whole range)

 private:
  friend class SkillModel;
  Eigen::VectorXf pattern_;     // the preprocessed frame
  Eigen::VectorXf projection_;  // the N components in the eigenspace's precision
  Eigen::VectorXd coarse_action_, coarse_components_;  // a coarser scenario's answer, kept while a finer one is tried
};

// The controller half of the cascade (a B-spline, knn or linear map from components to actions).
class EIGENSKILL_EXPORT Controller {
 public:
  virtual ~Controller() = default;
  virtual ControllerKind kind() const = 0;
  virtual int inputs() const = 0;
  virtual int outputs() const = 0;
  // The online call: returns the outside mask (bit j: input j outside the trained region).
  virtual std::uint32_t evaluate(const double* p, double* y) const noexcept = 0;
  virtual std::unique_ptr<Controller> clone() const = 0;
};

class BsplineSkillController;
EIGENSKILL_EXPORT std::unique_ptr<Controller> make_knn(const Eigen::MatrixXd& P, const Eigen::MatrixXd& Y, int neighbours);
EIGENSKILL_EXPORT std::unique_ptr<Controller> make_linear(const Eigen::MatrixXd& P, const Eigen::MatrixXd& Y);

struct EIGENSKILL_EXPORT FitProgress {
  std::string stage;  // "load", "eigenspace", "controller", "validation"
  std::size_t done = 0, total = 0;
};
using ProgressFn = std::function<void(const FitProgress&)>;

// Offline evaluation of a model on a dataset (held-out RMS and max error per output).
struct EIGENSKILL_EXPORT EvaluationSummary {
  std::vector<std::string> outputs;
  Eigen::VectorXd rms, max_error;
  // rms's 90% interval over these frames (bootstrap: 1,000 resamples, a fixed seed): how far another
  // set of as many frames may land — about ±15% for 100 frames of a heavy-tailed error
  Eigen::VectorXd rms_low, rms_high;
  std::size_t frames = 0, unfamiliar = 0, outside = 0, bad = 0;
  double unfamiliar_fraction() const { return frames ? static_cast<double>(unfamiliar) / static_cast<double>(frames) : 0.0; }
};

// How the cascade was fitted: the stages' summaries, the cross-validated error, the data.
struct EIGENSKILL_EXPORT FitSummary {
  std::size_t frames = 0;
  EigenspaceSummary eigenspace;  // empty solver when there is no eigenspace
  TrainingSummary controller;    // method "knn"/"linear" for the other controllers
  Eigen::VectorXd training_rms;  // per output, on the training frames
  Eigen::VectorXd validation_rms;  // per output, k-fold cross-validation of the controller (empty: none)
  int validation_folds = 0;
  // > 0: validation_rms was measured on this many check frames (poses off the training design, not
  // trained on), the honest figure for new poses between the training poses (issue 29)
  std::size_t validation_frames = 0;
  std::string validation_source() const;  // "5-fold validation" or "validation on 150 check frames"
  // fixed-point projection measured against the float path on up to 200 training frames (-1: not
  // measured): the largest action change as a fraction of the output's range and of its validation
  // RMS, and the largest change of a novelty distance as a fraction of its threshold
  double projection_deviation = -1, projection_of_error = -1, projection_novelty_shift = -1;
  bool fixed_projection = false;  // chosen (or asked for); else the float path
  // The controller's components of no variance (eigenvalue ≤ kFlatEigenvalue of the first): beyond
  // the patterns' rank, directions the training frames do not move along; full() warns of them
  // (a loaded model counts them again from its eigenvalues)
  static constexpr double kFlatEigenvalue = 1e-6;
  int flat_components = 0;
  // SkillOptions::auto_select: every candidate tried, with its validation RMS and score
  struct Candidate {
    int components = 0;
    std::vector<int> basis;
    Eigen::VectorXd validation_rms;
    double score = 0;
    bool chosen = false;
  };
  std::vector<Candidate> candidates;
  std::string full() const;  // text, without times: equal fits give equal text
};
// The fit as JSON (docs/json.md): what every front end reports of it (train, inspect, the report, Python).
EIGENSKILL_EXPORT std::string to_json(const FitSummary& summary);

class EIGENSKILL_EXPORT SkillModel {
 public:
  SkillModel();
  SkillModel(const SkillModel&);
  SkillModel& operator=(const SkillModel&);
  SkillModel(SkillModel&&) noexcept;
  SkillModel& operator=(SkillModel&&) noexcept;
  ~SkillModel();

  // Offline: trains the cascade from a dataset. Throws OptionError / DatasetError / Error with a
  // message naming the input and the fix.
  static SkillModel fit(const Dataset& data, const SkillOptions& options, const ProgressFn& progress = {});
  // The same, stating its figures from `check`: frames at poses off the training design (e.g. a
  // random design beside the grid), never trained on. The validation RMS is measured on them and
  // the novelty thresholds calibrated on them (99th percentiles × unfamiliar_factor), so both
  // describe new poses between the training poses — a grid's k-fold validation holds out grid
  // points whose neighbours along a weakly seen axis stay in the fit, and says too little.
  static SkillModel fit(const Dataset& data, const Dataset& check, const SkillOptions& options,
                        const ProgressFn& progress = {});

  // Online: never throws, never allocates (after make_prediction()). A FrameView reads the
  // caller's buffers in place.
  Prediction make_prediction() const;
  PredictStatus predict(const FrameView& frame, Prediction& out) const noexcept;
  PredictStatus predict(const Frame& frame, Prediction& out) const noexcept;
  // Frame loading helper matching the model's columns.
  Frame load_frame(const Dataset& data, std::size_t row) const;
  EvaluationSummary evaluate(const Dataset& data, const ProgressFn& progress = {}) const;

  // Model file (docs/model-format.md): written to a temporary name and renamed.
  void save(const std::string& path) const;
  // Throws ModelFileError unless path is a new name or an existing model file: never a folder, link,
  // FIFO, device, a name with a NUL byte, or a file of another kind (the training data, an image).
  static void check_save_target(const std::string& path);
  static SkillModel load(const std::string& path);  // throws ModelFileError naming the file and the fault

  const SkillOptions& options() const { return options_; }
  const Preprocessor& preprocessor() const { return pre_; }
  bool has_eigenspace() const { return eigenspace_.components() > 0; }
  // The eigenspace of N = novelty().components eigenvectors; the first n feed the controller.
  const Eigenspace& eigenspace() const { return eigenspace_; }
  bool trained() const noexcept { return controller_ != nullptr; }  // fitted or loaded (a default-made model is not)
  const Controller& controller() const;  // throws Error on a model that is not trained
  const BsplineController* bspline() const;  // null unless the controller is a B-spline
  const std::vector<std::string>& image_columns() const { return image_columns_; }
  const std::vector<std::string>& input_columns() const { return options_.inputs; }
  const std::vector<std::string>& output_columns() const { return options_.outputs; }
  const std::vector<std::string>& output_units() const { return output_units_; }  // "" where unknown
  int components() const { return controller_ ? controller_->inputs() : 0; }  // n: the controller's inputs
  Projection projection() const { return fixed_ ? Projection::fixed : Projection::float32; }  // the one in use
  double explained_variance() const;  // of the patterns' variance, by the controller's n eigenvectors
  const Novelty& novelty() const { return novelty_; }
  const Eigen::MatrixXd& training_projections() const { return train_P_; }  // k × n (for figures)
  const Eigen::MatrixXd& training_outputs() const { return train_Y_; }
  const FitSummary& fit_summary() const { return summary_; }
  const std::string& training_report() const { return training_report_; }  // fit_summary().full() when fitted
  std::uint64_t data_fingerprint() const { return fingerprint_; }

  // The local scenarios (§6), coarse to fine; this model itself is scenario 0, the whole range.
  struct Scenario {
    double fraction = 1;         // of the labels' extent
    Eigen::VectorXd half_width;  // per output: the scenario's range is ±half_width [output units]
    // It answers when every |coarser correction| ≤ gate: 0.8 × half_width on the outputs it narrows,
    // no bound on the others (their whole range is in it).
    Eigen::ArrayXd gate;
    std::shared_ptr<const SkillModel> model;
  };
  const std::vector<Scenario>& scenarios() const { return scenarios_; }

 private:
  friend class ModelFile;
  static SkillModel fit_with(const Dataset& data, const Dataset* check, const SkillOptions& options,
                             const ProgressFn& progress);
  SkillOptions options_;
  std::vector<std::string> image_columns_, output_units_;
  Preprocessor pre_;
  Eigenspace eigenspace_;
  std::unique_ptr<Controller> controller_;
  Novelty novelty_;
  Eigen::MatrixXf novelty_rows_;  // novelty_.projections as the distance test reads them (detail::distance_rows)
  Eigen::MatrixXd train_P_, train_Y_;
  FitSummary summary_;
  std::string training_report_;
  std::uint64_t fingerprint_ = 0;
  std::vector<Scenario> scenarios_;
  std::shared_ptr<const detail::QuantizedProjection> fixed_;  // set when the projection is fixed point
  PredictStatus predict_here(const FrameView& frame, Prediction& out) const noexcept;  // this model alone
  static void choose_projection(SkillModel& m, const Dataset& data, const Eigen::MatrixXd& Y);
  int flat_components() const noexcept;  // FitSummary::flat_components, from the eigenvalues
  // Scenario::gate from its half widths and the labels' extent (an output it does not narrow has the whole extent)
  static Eigen::ArrayXd scenario_gate(const Eigen::VectorXd& half_width, const Eigen::VectorXd& extent);
};

// The B-spline controller inside a skill model.
class EIGENSKILL_EXPORT BsplineSkillController final : public Controller {
 public:
  explicit BsplineSkillController(BsplineController c) : c_(std::move(c)) {}
  ControllerKind kind() const override { return ControllerKind::bspline; }
  int inputs() const override { return c_.inputs(); }
  int outputs() const override { return c_.outputs(); }
  std::uint32_t evaluate(const double* p, double* y) const noexcept override { return c_.evaluate(p, y); }
  std::unique_ptr<Controller> clone() const override { return std::make_unique<BsplineSkillController>(*this); }
  const BsplineController& bspline() const { return c_; }

 private:
  BsplineController c_;
};

// Model file I/O, exposed for tests of its error paths.
EIGENSKILL_EXPORT std::vector<std::uint8_t> serialise(const SkillModel& model);
EIGENSKILL_EXPORT SkillModel deserialise(std::span<const std::uint8_t> bytes, const std::string& name);
EIGENSKILL_EXPORT std::uint32_t crc32(const std::uint8_t* data, std::size_t size);

}  // namespace eigenskill
