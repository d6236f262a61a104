// eigenskill/experiments.hpp — the paper's experiments, end to end, as functions that return
// result structs (Ceres' Summary style: values to read, a text report, JSON for the report tool):
//   fig3    §2.3, Fig. 3: y = sin(2πx²) learnt by gradient descent with and without knot adaptation
//   table1  §5.4, Table 1: hole search, correction steps for 3, 5 and 7 eigenvectors (+ baselines)
//   grasp   §4: grasp fine-positioning with a self-viewing hand camera, B-spline vs knn vs linear
//   dof     3, 4 and 6 axes with the defaults, each against its own stated figures (issue 29)
//   novelty the novelty tests (docs/novelty.md): genuine held-out frames vs frames no training
//           frame resembles (the wrong part, an empty scene, another colour, the camera covered, …)
// The paper's own numbers are kept once, here, as data. table1 and grasp run in the simulated
// cell (eigenskill/sim.hpp); every closed-loop trial stops on what the robot observes and is
// scored with the simulator's true pose error.
#pragma once

#include "eigenskill/export.hpp"

#include "eigenskill/eigen.hpp"
#include <array>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "eigenskill/error.hpp"
#include "eigenskill/servo.hpp"
#include "eigenskill/sim.hpp"
#include "eigenskill/skill.hpp"
#include "eigenskill/trial.hpp"

namespace eigenskill::experiments {

// ---- the paper's numbers
struct EIGENSKILL_EXPORT PaperTable1Row {
  const char* direction;
  std::array<double, 3> steps;  // 3, 5, 7 eigenvectors; NaN = "×" (could not correct)
};
inline constexpr double kCannot = __builtin_nan("");
inline constexpr PaperTable1Row kPaperTable1[] = {{"above", {5.0, 1.4, 1.09}},
                                                  {"above right", {6.86, 2.29, 1.18}},
                                                  {"below", {kCannot, 0.2, 0}},
                                                  {"to the left", {kCannot, kCannot, 3.64}},
                                                  {"above left", {4.86, 2.2, 2.7}}};
// Fig. 3 references for N = 11 (scipy.interpolate, tests/ref/bspline_ref.py): least squares on
// uniform knots, the best free-knot fit, and the zero output.
struct EIGENSKILL_EXPORT Fig3Reference {
  double lsq_uniform_rms = 5.400e-3, free_knots_rms = 1.188e-3, zero_rms = 0.6420;
};
inline constexpr Fig3Reference kFig3Reference{};

// ---- one closed-loop trial in a simulated scenario (eigenskill/trial.hpp on the simulated cell)
// From `start`: hole — contact by force first, the force check confirms the stop.
EIGENSKILL_EXPORT TrialSummary run_trial(const SkillModel& model, sim::ScenarioCell& cell, const Eigen::VectorXd& start,
                       const TrialOptions& options);

// ---- Fig. 3
struct EIGENSKILL_EXPORT Fig3Options {
  int basis = 11;
  int epochs = 2000;
  bool batch = false;
  std::vector<int> sweep = {7, 9, 11, 15, 21};
  std::optional<OptionError> check() const;
};
struct EIGENSKILL_EXPORT CurveError {
  double rms = 0, max = 0;  // on x = j/2000, j = 0..2000
};
struct EIGENSKILL_EXPORT Fig3SweepRow {
  int basis = 0;
  double lsq_uniform_rms = 0, lsq_adapted_rms = 0;
  double gain() const { return lsq_uniform_rms / lsq_adapted_rms; }
};
struct EIGENSKILL_EXPORT Fig3Summary {
  Fig3Options options;
  CurveError zero, gd_uniform, gd_adapted;  // Fig. 3 (b), (c), (d)
  CurveError lsq_uniform, lsq_adapted;      // least squares on the uniform and on (d)'s knots
  double gd_uniform_train_rms = 0, gd_adapted_train_rms = 0;
  int knots_moved = 0;
  std::vector<double> knots_uniform, knots_adapted;  // interior knots
  std::vector<Fig3SweepRow> sweep;                   // the gain of knot adaptation over N
  Eigen::MatrixXd curves;  // 501 rows: x, sin(2πx²), (b), (c), (d)
  std::string full_report() const;
};
EIGENSKILL_EXPORT Fig3Summary fig3(const Fig3Options& options);

// ---- Table 1
struct EIGENSKILL_EXPORT Table1Options {
  int trials = 6;          // start poses per direction
  double magnitude = 3.0;  // start displacement [mm]
  int train_grid = 20;     // 20×20 = 400 training images (§5.3)
  std::uint64_t seed = 1;
  std::string out;         // folder for the datasets, models and traces; empty: a private temporary folder
  bool quick = false;      // a smaller grid and two trials (tests)
  std::optional<OptionError> check() const;
};
struct EIGENSKILL_EXPORT Table1Cell {
  std::string direction;
  std::vector<TrialSummary> trials;
};
struct EIGENSKILL_EXPORT Table1Variant {
  std::string name;
  std::string model;  // its model file
  double explained_variance = 0;
  std::vector<Table1Cell> cells;  // one per direction
};
struct EIGENSKILL_EXPORT Table1Summary {
  std::string data;  // the training dataset folder
  int training_images = 0, trials_per_direction = 0;
  double start_displacement = 0;
  Eigen::VectorXd tolerance;
  std::vector<std::string> directions;
  std::vector<Table1Variant> variants;
  std::string fig12_trace;  // the trace prefix of the first 5-EV trial
  std::string full_report() const;
};
EIGENSKILL_EXPORT Table1Summary table1(const Table1Options& options, const ProgressFn& progress = {});

// ---- grasp (§4)
struct EIGENSKILL_EXPORT GraspOptions {
  int trials = 10;
  std::uint64_t seed = 1;
  std::string out;  // empty: a private temporary folder
  bool quick = false;
  // More degrees of freedom (sim::CellOptions::dof, range): beyond the paper's x, y, θ the cell
  // is recorded on its grid over the whole range (7 points per axis; 6 axes: uniform random
  // poses) and 7 eigenvectors feed the controllers (8 for 6 axes); no local scenario.
  std::vector<std::string> dof;
  std::vector<double> range;
  double stop_fraction = 1;  // ServoOptions::stop_fraction
  std::optional<OptionError> check() const;
};
struct EIGENSKILL_EXPORT GraspVariant {
  std::string name, model;
  std::vector<TrialSummary> within, beyond;  // starts within the training range, and up to 1.5× beyond
  // issue 29: the model's own figures against frames at random poses it was not trained on
  EvaluationSummary offgrid;
  Eigen::VectorXd stated_rms;   // FitSummary::validation_rms
  double stated_refusal = 0;    // Novelty::false_refusal
};
struct EIGENSKILL_EXPORT GraspSummary {
  std::string data;
  int training_images = 0;
  std::string training_poses;  // how they were recorded, e.g. "7x7x7 over the range + 6x6x6 near the goal"
  std::vector<std::string> outputs;
  Eigen::VectorXd range;
  double stop_fraction = 1;
  Eigen::VectorXd tolerance;
  std::vector<std::string> units;
  std::vector<GraspVariant> variants;
  int offgrid_frames = 0;  // random poses within the range, recorded after the trials
  std::string trace;  // the trace prefix of the first B-spline trial
  std::string full_report() const;
};
EIGENSKILL_EXPORT GraspSummary grasp(const GraspOptions& options, const ProgressFn& progress = {});

// ---- dof (issue 29): one skill per set of axes — 3 (the paper's), 4 (depth) and 6 — trained
// with the defaults on the grasp cell, each held to its own figures on poses it was not trained on.
struct EIGENSKILL_EXPORT DofOptions {
  int trials = 30;  // servo trials per case, from random starts within 0.8 of the range
  std::uint64_t seed = 1;
  std::string out;  // empty: a private temporary folder
  bool quick = false;  // smaller designs, at most 10 trials, 30 off-grid frames (tests)
  std::optional<OptionError> check() const;
};
struct EIGENSKILL_EXPORT DofCase {
  std::vector<std::string> outputs, units;
  Eigen::VectorXd range, tolerance;
  std::string design;  // the training poses, e.g. "7x7x7x7 grid"
  int training_images = 0, check_frames = 0;
  std::string validation_source;  // FitSummary::validation_source()
  EvaluationSummary offgrid;      // on random poses within the range, not trained on
  Eigen::VectorXd stated_rms;     // FitSummary::validation_rms
  double stated_refusal = 0;      // Novelty::false_refusal
  std::vector<TrialSummary> trials;
};
struct EIGENSKILL_EXPORT DofSummary {
  int offgrid_frames = 0;
  double start_fraction = 0.8;  // the starts: uniform within this × the range
  std::vector<DofCase> cases;
  std::string full_report() const;
};
EIGENSKILL_EXPORT DofSummary dof(const DofOptions& options, const ProgressFn& progress = {});

// ---- novelty (docs/novelty.md)
struct EIGENSKILL_EXPORT NoveltyOptions {
  sim::Scenario scenario = sim::Scenario::grasp;
  int genuine = 200;           // held-out frames at random poses within the training range
  int per_class = 100;         // frames per unfamiliar class
  double camera_noise = 2;     // of the genuine frames [gray levels]
  double light_jitter = 0.1;   // of the genuine frames
  int servo_runs = 3;          // closed loops per unfamiliar scene: none may move on a refused frame
  std::uint64_t seed = 1;
  std::string out;             // empty: a private temporary folder
  bool quick = false;          // a smaller grid and fewer frames (tests)
  std::optional<OptionError> check() const;
};
struct EIGENSKILL_EXPORT NoveltyClass {
  std::string name, description;
  bool genuine = false;
  std::vector<double> score;     // per frame: max(residual / its threshold, distance / its threshold); > 1 refused
  int by_residual = 0, by_distance = 0;  // refusals by each test
  double refusal_rate(double scale = 1) const;  // with both thresholds scaled by `scale`
};
struct EIGENSKILL_EXPORT NoveltySummary {
  std::string scenario, model;
  int training_images = 0;
  Novelty novelty;                     // the model's calibrated tests (without the arrays)
  std::vector<NoveltyClass> classes;   // genuine first
  int servo_runs = 0, servo_moved = 0, servo_moved_on_refused = 0;  // closed loops in the unfamiliar scenes
  // Flipped frames the tests accepted, and their mean correction error from the true pose and from
  // the mirrored pose: in a mirror-symmetric scene a mirrored view is a genuine view of another pose.
  int flipped_accepted = 0;
  double flipped_error = 0, flipped_mirrored_error = 0;
  std::vector<double> scales;          // the trade-off: threshold scale s → refusal rate of each class
  std::string full_report() const;
};
EIGENSKILL_EXPORT NoveltySummary novelty(const NoveltyOptions& options, const ProgressFn& progress = {});

// ---- JSON (what `eigenskill experiment --json` prints and `eigenskill report` reads)
EIGENSKILL_EXPORT std::string to_json(const Fig3Summary& s);
EIGENSKILL_EXPORT std::string to_json(const Table1Summary& s);
EIGENSKILL_EXPORT std::string to_json(const GraspSummary& s);
EIGENSKILL_EXPORT std::string to_json(const NoveltySummary& s);
EIGENSKILL_EXPORT std::string to_json(const DofSummary& s);
// Writes fig3.json + fig3.csv, table1.json, grasp.json or novelty.json into `folder` (created if absent).
EIGENSKILL_EXPORT void write(const Fig3Summary& s, const std::string& folder);
EIGENSKILL_EXPORT void write(const Table1Summary& s, const std::string& folder);
EIGENSKILL_EXPORT void write(const GraspSummary& s, const std::string& folder);
EIGENSKILL_EXPORT void write(const NoveltySummary& s, const std::string& folder);  // novelty.json
EIGENSKILL_EXPORT void write(const DofSummary& s, const std::string& folder);      // dof.json

}  // namespace eigenskill::experiments
