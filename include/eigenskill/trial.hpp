// eigenskill/trial.hpp — one closed-loop trial on any Cell (a simulated cell, a robot program,
// your own class), scored where a GroundTruth is known: the loop stops on what the robot observes
// (§3.3); the true pose error only says whether that stop was right.
#pragma once

#include "eigenskill/export.hpp"

#include "eigenskill/eigen.hpp"
#include <random>
#include <string>
#include <vector>

#include "eigenskill/servo.hpp"

namespace eigenskill {

struct EIGENSKILL_EXPORT TrialOptions {
  ServoOptions servo;
  std::string trace;  // file prefix for a Fig. 12 trace (PREFIX.csv + PREFIX_strip.png); empty: none
};

struct EIGENSKILL_EXPORT TrialSummary {
  Eigen::VectorXd start;     // displacement from the goal where known [model units]; empty otherwise
  double contact_force = 0;  // hole: the force that established contact before the loop (§5.4) [N]
  ServoSummary servo;
  // Converged, and within the tolerance by the ground truth where there is one.
  bool success = false;
  bool false_stop = false;   // converged with the true error out of tolerance
  std::string outcome;       // the stop reason, or "false_stop"
  std::string reason;        // why a bad_input stop could not use the frame
  int clamped_steps() const {  // moves limited to ServoOptions::max_move
    int n = 0;
    for (const auto& s : servo.trace) n += s.clamped ? 1 : 0;
    return n;
  }
};

// The loop from the cell's current pose, scored with `truth` when given; writes the trace when
// options.trace is set. Exceptions of the cell pass through (the caller keeps earlier trials).
EIGENSKILL_EXPORT TrialSummary run_trial(const SkillModel& model, Cell& cell, const TrialOptions& options,
                       const GroundTruth* truth = nullptr);

// Uniform random start within ±range, outside the tolerance box.
EIGENSKILL_EXPORT Eigen::VectorXd random_start(const Eigen::VectorXd& range, const Eigen::VectorXd& tolerance, std::mt19937_64& rng);

// Success counts over trials.
struct EIGENSKILL_EXPORT TrialStats {
  int trials = 0, successes = 0, converged = 0, false_stops = 0;
  int refused = 0;  // stopped without moving on: a frame the novelty tests refused
  double mean_steps = -1;  // over successful trials; -1 when there is none
  double success_rate() const { return trials ? static_cast<double>(successes) / trials : 0; }
};
EIGENSKILL_EXPORT TrialStats stats(const std::vector<TrialSummary>& trials);

// One trial as a JSON object (docs/json.md): start, stop, outcome, steps, success, false_stop,
// true_error, and where they apply contact_force, reason, clamped_steps, would_move, confirmed.
EIGENSKILL_EXPORT std::string to_json(const TrialSummary& trial);

}  // namespace eigenskill
