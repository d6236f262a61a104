// Every result's JSON, rendered once for every front end (the command's --json, serve's info, the
// Python module, the report, the experiments); the keys are listed in docs/json.md. The renderers
// live here, beside the core and not in it: preprocess, eigenspace, bspline and skill stay Eigen and
// the standard library, and nlohmann's header-only JSON is used by this file alone (nothing is
// linked for it, and no public header includes it).
#include <nlohmann/json.hpp>

#include "eigenskill/skill.hpp"
#include "eigenskill/trial.hpp"
#include "../util/json_text.hpp"

namespace eigenskill {
namespace {
using nlohmann::json;
json vec(const Eigen::VectorXd& v) { return std::vector<double>(v.data(), v.data() + v.size()); }
}  // namespace

std::string to_json(const Novelty& n) {
  return util::json_text(json{{"components", n.components},
                              {"folds", n.folds},
                              {"check_frames", n.check_frames},
                              {"residual_threshold", n.residual_threshold},
                              {"distance_threshold", n.distance_threshold},
                              {"false_refusal", n.false_refusal}},
                         2);
}

std::string to_json(const FitSummary& s) {
  json candidates = json::array();
  for (const auto& c : s.candidates)
    candidates.push_back({{"components", c.components}, {"basis", c.basis}, {"validation_rms", vec(c.validation_rms)},
                          {"score", c.score}, {"chosen", c.chosen}});
  return util::json_text(json{{"frames", s.frames},
                              {"method", s.controller.method},
                              {"termination", to_string(s.controller.termination)},
                              {"message", s.controller.message},
                              {"smoothness", vec(s.controller.smoothness)},
                              {"training_rms", vec(s.training_rms)},
                              {"validation_rms", vec(s.validation_rms)},  // empty: not validated
                              {"validation_source", s.validation_rms.size() ? s.validation_source() : ""},
                              {"validation_folds", s.validation_folds},
                              {"validation_frames", s.validation_frames},
                              {"flat_components", s.flat_components},
                              {"eigenspace", s.eigenspace.solver.empty() ? "" : s.eigenspace.brief()},
                              {"candidates", candidates}},
                         2);
}

std::string to_json(const TrialSummary& t) {
  json j{{"start", vec(t.start)},
         {"stop", to_string(t.servo.reason)},
         {"outcome", t.outcome},
         {"steps", t.servo.steps},
         {"success", t.success},
         {"false_stop", t.false_stop},
         {"true_error", t.servo.true_error.size() ? vec(t.servo.true_error) : json(nullptr)}};
  if (t.contact_force > 0) j["contact_force"] = t.contact_force;
  if (!t.reason.empty()) j["reason"] = t.reason;
  if (t.clamped_steps()) j["clamped_steps"] = t.clamped_steps();
  if (t.servo.reason == StopReason::dry_run && !t.servo.trace.empty()) j["would_move"] = vec(t.servo.trace.back().move);
  if (!t.servo.trace.empty() && t.servo.trace.back().confirmed) j["confirmed"] = *t.servo.trace.back().confirmed;
  return util::json_text(j, 2);
}

}  // namespace eigenskill
