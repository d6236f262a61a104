// eigenskill/servo.hpp — the online phase as a closed loop (§3.3, Fig. 12): sense → predict →
// move, one correction step per cycle, until the pose is right.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "eigenskill/skill.hpp"

namespace eigenskill {

// A robot cell the loop can drive: the simulator implements it, a real robot could too.
class Cell {
 public:
  virtual ~Cell() = default;
  virtual Frame sense() = 0;                               // one sensor pattern at the current pose
  virtual void move(const Eigen::VectorXd& correction) = 0;  // a relative move in the model's output units
  virtual Eigen::VectorXd pose_error() const = 0;          // true displacement from the goal (same units)
};

struct ServoOptions {
  int max_steps = 20;
  Eigen::VectorXd tolerance;   // per output; success when |pose error| <= tolerance for all outputs
  double gain = 1.0;           // fraction of the predicted correction executed per step
  bool stop_on_unfamiliar = true;
  bool keep_frames = false;    // store the sensed frames in the trace (for Fig. 12 strips)
};

struct ServoStep {
  Eigen::VectorXd pose_error;  // before the move
  Eigen::VectorXd action;      // predicted correction
  Eigen::VectorXd components;
  double residual = 0;
  PredictStatus status = PredictStatus::ok;
  Frame frame;                 // only with keep_frames
};

enum class ServoOutcome { success, step_limit, unfamiliar, bad_input };
std::string to_string(ServoOutcome o);

struct ServoResult {
  ServoOutcome outcome = ServoOutcome::step_limit;
  int steps = 0;  // correction steps (moves) made
  Eigen::VectorXd final_error;
  std::vector<ServoStep> trace;
  bool success() const { return outcome == ServoOutcome::success; }
};

// Runs the loop from the cell's current pose. Throws std::invalid_argument if the tolerance
// does not have one entry per model output.
ServoResult run_servo(const SkillModel& model, Cell& cell, const ServoOptions& options);

}  // namespace eigenskill
