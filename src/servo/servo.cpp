// The closed servo loop: correction steps until the true pose error is inside tolerance.
#include "eigenskill/servo.hpp"

#include <stdexcept>

namespace eigenskill {

std::string to_string(ServoOutcome o) {
  switch (o) {
    case ServoOutcome::success: return "success";
    case ServoOutcome::step_limit: return "step_limit";
    case ServoOutcome::unfamiliar: return "unfamiliar";
    case ServoOutcome::bad_input: return "bad_input";
  }
  return "?";
}

ServoResult run_servo(const SkillModel& model, Cell& cell, const ServoOptions& opt) {
  const auto q = static_cast<Eigen::Index>(model.output_columns().size());
  if (opt.tolerance.size() != q)
    throw std::invalid_argument("servo: tolerance has " + std::to_string(opt.tolerance.size()) + " entries, the model " +
                                std::to_string(q) + " outputs");
  if (!(opt.gain > 0 && opt.gain <= 2)) throw std::invalid_argument("servo: gain must be in (0, 2]");
  ServoResult r;
  Prediction pred = model.make_prediction();
  for (;;) {
    const Eigen::VectorXd err = cell.pose_error();
    if ((err.cwiseAbs().array() <= opt.tolerance.array()).all()) {
      r.outcome = ServoOutcome::success;
      break;
    }
    if (r.steps >= opt.max_steps) {
      r.outcome = ServoOutcome::step_limit;
      break;
    }
    Frame f = cell.sense();
    const auto status = model.predict(f, pred);
    ServoStep step{err, pred.action, pred.components, pred.residual, status, {}};
    if (opt.keep_frames) step.frame = std::move(f);
    r.trace.push_back(std::move(step));
    if (status == PredictStatus::bad_input) {
      r.outcome = ServoOutcome::bad_input;
      break;
    }
    if (status == PredictStatus::unfamiliar_pattern && opt.stop_on_unfamiliar) {
      r.outcome = ServoOutcome::unfamiliar;  // do not move on a pattern unlike the training data
      break;
    }
    cell.move(opt.gain * pred.action);
    ++r.steps;
  }
  r.final_error = cell.pose_error();
  return r;
}

}  // namespace eigenskill
