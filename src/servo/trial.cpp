// One closed-loop trial on any cell, and its scoring (eigenskill/trial.hpp).
#include "eigenskill/trial.hpp"

namespace eigenskill {

TrialSummary run_trial(const SkillModel& model, Cell& cell, const TrialOptions& o, const GroundTruth* truth) {
  TrialSummary t;
  if (truth) t.start = truth->pose_error();
  ServoOptions so = o.servo;
  so.keep_frames = !o.trace.empty();
  t.servo = run_servo(model, cell, so, truth);
  t.false_stop = t.servo.false_stop(so.tolerance);
  t.success = t.servo.converged() && (!truth || t.servo.truly_within(so.tolerance));
  t.outcome = t.false_stop ? "false_stop" : to_string(t.servo.reason);
  if (t.servo.reason == StopReason::bad_input && !t.servo.trace.empty()) t.reason = to_string(t.servo.trace.back().pattern);
  if (!o.trace.empty()) write_trace(t.servo, model.output_columns(), o.trace);
  return t;
}

Eigen::VectorXd random_start(const Eigen::VectorXd& range, const Eigen::VectorXd& tol, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::VectorXd d(range.size());
  do {
    for (Eigen::Index i = 0; i < d.size(); ++i) d[i] = range[i] * u(rng);
  } while ((d.cwiseAbs().array() <= tol.array()).all());
  return d;
}

TrialStats stats(const std::vector<TrialSummary>& trials) {
  TrialStats s;
  double steps = 0;
  for (const auto& t : trials) {
    ++s.trials;
    s.converged += t.servo.converged();
    s.false_stops += t.false_stop;
    s.refused += t.servo.reason == StopReason::unfamiliar;
    if (t.success) ++s.successes, steps += t.servo.steps;
  }
  if (s.successes) s.mean_steps = steps / s.successes;
  return s;
}

}  // namespace eigenskill
