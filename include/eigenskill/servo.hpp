// eigenskill/servo.hpp — the online phase as a closed loop (§3.3, Fig. 12): sense → predict →
// move, one correction step per cycle, until the *predicted* correction is inside the tolerance.
// The loop decides only from what a robot can observe; where a simulator knows the true pose
// error, it is recorded to score the stop (a false stop: stopped although the true error was out
// of tolerance), never to make it.
#pragma once

#include "eigenskill/export.hpp"

#include "eigenskill/eigen.hpp"
#include <optional>
#include <string>
#include <vector>

#include "eigenskill/cell.hpp"
#include "eigenskill/skill.hpp"

namespace eigenskill {

struct EIGENSKILL_EXPORT ServoOptions {
  Eigen::VectorXd tolerance;  // per output [model units]: the pose error that is good enough
  // Stop when every |predicted correction| is within stop_fraction × tolerance: the margin absorbs
  // the prediction's own error, so a stop is inside the tolerance although the robot cannot see it.
  double stop_fraction = 1.0;
  int max_steps = 20;         // at most this many correction steps (moves)
  double gain = 1.0;          // fraction of the predicted correction executed per step
  bool confirm = true;        // ask the cell to confirm a stop (e.g. the hole's force check) when it can
  bool keep_frames = false;   // keep the sensed frames in the trace (Fig. 12 strips)
  // Motion limits, per output [model units] (empty: none). A predicted correction beyond
  // ±max_move is executed clamped to it (the step is marked `clamped`); a move that would take the
  // sum of the trial's moves outside ±workspace — a box around the pose the trial started from —
  // is not sent, and the trial stops (StopReason::workspace). A wrong model then cannot lunge, nor
  // walk away further than the box.
  Eigen::VectorXd max_move, workspace;
  bool dry_run = false;       // sense and predict once, record the move it would make, never send it
  std::optional<OptionError> check(Eigen::Index outputs) const;
};

enum class StopReason {
  converged,      // the predicted correction was inside the tolerance (and the cell confirmed, if it checks)
  step_limit,     // max_steps moves made without converging
  unfamiliar,     // a pattern unlike the training data: stopped without moving
  bad_input,      // a frame the model cannot use (wrong size, missing input, all-zero): stopped without moving
  workspace,      // the next move would leave the workspace box: stopped without making it
  dry_run,        // ServoOptions::dry_run: one prediction, no move
};
EIGENSKILL_EXPORT std::string to_string(StopReason r);

struct EIGENSKILL_EXPORT ServoStep {
  PredictStatus status = PredictStatus::ok;
  PatternStatus pattern = PatternStatus::ok;  // why, when the status is bad_input
  Eigen::VectorXd action;      // predicted correction (moved by gain × action unless the loop stopped here)
  Eigen::VectorXd components;  // principal components p_1..p_n
  double residual = 0;
  bool moved = false;
  bool clamped = false;        // the move was limited to ±max_move
  Eigen::VectorXd move;        // what was (or, on a dry run, would have been) sent to the cell
  std::optional<bool> confirmed;  // the cell's check, when the prediction was inside the tolerance
  Eigen::VectorXd true_error;     // before this step's move; empty unless a GroundTruth was given
  Frame frame;                    // only with keep_frames
};

struct EIGENSKILL_EXPORT ServoSummary {
  StopReason reason = StopReason::step_limit;
  int steps = 0;                    // correction steps (moves) made
  std::vector<ServoStep> trace;     // one entry per sense → predict cycle
  Eigen::VectorXd true_error;       // at the stop; empty unless a GroundTruth was given
  bool converged() const { return reason == StopReason::converged; }
  // Scoring with the ground truth (false when there is none).
  bool truly_within(const Eigen::VectorXd& tolerance) const;
  bool false_stop(const Eigen::VectorXd& tolerance) const { return converged() && true_error.size() && !truly_within(tolerance); }
};

// Writes a Fig. 12 trace: PREFIX.csv (one row per cycle: step, status, residual, moved, the true
// error before the step where known, the predicted correction) and, when the frames were kept,
// PREFIX_strip.png (the frames side by side, 2 px apart). Throws Error when it cannot write.
EIGENSKILL_EXPORT void write_trace(const ServoSummary& s, const std::vector<std::string>& outputs, const std::string& prefix);

// Runs the loop from the cell's current pose. Throws OptionError for bad options (e.g. a
// tolerance without one entry per model output); exceptions of the cell pass through.
EIGENSKILL_EXPORT ServoSummary run_servo(const SkillModel& model, Cell& cell, const ServoOptions& options,
                       const GroundTruth* truth = nullptr);

}  // namespace eigenskill
