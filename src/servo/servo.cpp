// The closed servo loop (§3.3): correction steps until the predicted correction is inside the
// tolerance, optionally confirmed by the cell's own check.
#include "eigenskill/servo.hpp"

#include <cmath>
#include <fstream>

#include "../util/names.hpp"

namespace eigenskill {

namespace {
constexpr std::pair<StopReason, std::string_view> kStopNames[] = {{StopReason::converged, "converged"},
                                                                  {StopReason::step_limit, "step_limit"},
                                                                  {StopReason::unfamiliar, "unfamiliar"},
                                                                  {StopReason::bad_input, "bad_input"},
                                                                  {StopReason::workspace, "workspace"},
                                                                  {StopReason::dry_run, "dry_run"}};
bool within(const Eigen::VectorXd& v, const Eigen::VectorXd& tol) { return (v.cwiseAbs().array() <= tol.array()).all(); }
}  // namespace

std::string to_string(StopReason r) { return util::name_of(kStopNames, r); }

std::optional<OptionError> ServoOptions::check(Eigen::Index outputs) const {
  if (tolerance.size() != outputs)
    return OptionError("ServoOptions.tolerance", std::to_string(tolerance.size()) + " values for a model with " +
                                                     std::to_string(outputs) + " outputs; give one per output");
  if (!tolerance.allFinite() || (tolerance.array() <= 0).any())
    return OptionError("ServoOptions.tolerance", "every value must be a finite number > 0");
  if (max_steps < 0 || max_steps > 100000) return OptionError("ServoOptions.max_steps", "must be in 0..100000");
  if (!(gain > 0 && gain <= 2)) return OptionError("ServoOptions.gain", "must be in (0, 2]");
  if (!(stop_fraction > 0 && stop_fraction <= 1)) return OptionError("ServoOptions.stop_fraction", "must be in (0, 1]");
  for (const auto& [v, name] : {std::pair{&max_move, "ServoOptions.max_move"}, std::pair{&workspace, "ServoOptions.workspace"}}) {
    if (v->size() == 0) continue;
    if (v->size() != outputs)
      return OptionError(name, std::to_string(v->size()) + " values for a model with " + std::to_string(outputs) + " outputs; give one per output");
    if (!v->allFinite() || (v->array() <= 0).any()) return OptionError(name, "every value must be a finite number > 0");
  }
  return std::nullopt;
}

bool ServoSummary::truly_within(const Eigen::VectorXd& tolerance) const {
  return true_error.size() == tolerance.size() && within(true_error, tolerance);
}

ServoSummary run_servo(const SkillModel& model, Cell& cell, const ServoOptions& opt, const GroundTruth* truth) {
  if (auto bad = opt.check(static_cast<Eigen::Index>(model.output_columns().size()))) throw *bad;
  ServoSummary r;
  Prediction pred = model.make_prediction();
  Eigen::VectorXd travelled = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(model.output_columns().size()));
  for (;;) {
    ServoStep step;
    if (truth) step.true_error = truth->pose_error();
    Frame f = cell.sense();
    step.status = model.predict(f, pred);
    step.pattern = pred.pattern;
    step.action = pred.action;
    step.components = pred.components;
    step.residual = pred.residual;
    if (opt.keep_frames) step.frame = std::move(f);
    const auto stop = [&](StopReason why) {
      r.trace.push_back(std::move(step));
      r.reason = why;
    };
    if (step.status != PredictStatus::bad_input && !step.action.allFinite()) {  // a Cell is never sent NaN or Inf
      step.status = PredictStatus::bad_input;
      step.pattern = PatternStatus::not_finite_output;
    }
    if (step.status == PredictStatus::bad_input) {
      stop(StopReason::bad_input);
      break;
    }
    if (step.status == PredictStatus::unfamiliar_pattern) {  // never move on a pattern unlike the training data
      stop(StopReason::unfamiliar);
      break;
    }
    if (within(step.action, opt.stop_fraction * opt.tolerance)) {
      step.confirmed = opt.confirm ? cell.confirm() : std::nullopt;
      if (step.confirmed.value_or(true)) {
        stop(StopReason::converged);
        break;
      }
      // the cell's own check says no: keep correcting
    }
    if (r.steps >= opt.max_steps) {
      stop(StopReason::step_limit);
      break;
    }
    step.move = opt.gain * step.action;
    if (opt.max_move.size()) {
      const Eigen::VectorXd limited = step.move.cwiseMax(-opt.max_move).cwiseMin(opt.max_move);
      step.clamped = limited != step.move;
      step.move = limited;
    }
    if (opt.dry_run) {
      stop(StopReason::dry_run);
      break;
    }
    if (opt.workspace.size() && ((travelled + step.move).cwiseAbs().array() > opt.workspace.array()).any()) {
      stop(StopReason::workspace);
      break;
    }
    cell.move(step.move);
    travelled += step.move;
    step.moved = true;
    ++r.steps;
    r.trace.push_back(std::move(step));
  }
  if (truth) r.true_error = truth->pose_error();
  return r;
}

void write_trace(const ServoSummary& s, const std::vector<std::string>& outputs, const std::string& prefix) {
  const std::string csv = prefix + ".csv";
  std::ofstream out(csv);
  if (!out) throw Error("servo trace '" + csv + "': cannot write");
  const bool truth = !s.trace.empty() && s.trace[0].true_error.size() > 0;
  out << "step,status,residual,moved,clamped";
  if (truth)
    for (const auto& n : outputs) out << ",error_" << n;
  for (const auto& n : outputs) out << ",action_" << n;
  for (const auto& n : outputs) out << ",move_" << n;
  out << "\n";
  out.precision(9);
  for (std::size_t i = 0; i < s.trace.size(); ++i) {
    const auto& t = s.trace[i];
    out << i << "," << to_string(t.status) << "," << t.residual << "," << (t.moved ? 1 : 0) << "," << (t.clamped ? 1 : 0);
    for (Eigen::Index k = 0; truth && k < t.true_error.size(); ++k) out << "," << t.true_error[k];
    for (Eigen::Index k = 0; k < t.action.size(); ++k) out << "," << t.action[k];
    for (Eigen::Index k = 0; k < t.action.size(); ++k) out << "," << (k < t.move.size() ? t.move[k] : 0.0);
    out << "\n";
  }
  if (!out) throw Error("servo trace '" + csv + "': write failed");
  std::vector<Image8> frames;
  for (const auto& t : s.trace)
    if (!t.frame.images.empty()) frames.push_back(t.frame.images[0]);
  if (frames.size() == s.trace.size() && !frames.empty()) write_image(prefix + "_strip.png", hstack(frames, 2));
}

}  // namespace eigenskill
