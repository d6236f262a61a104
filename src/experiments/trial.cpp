// One closed-loop trial in a simulated scenario: the scenario's set-up (the start pose; the hole's
// contact by force, §5.4), then eigenskill::run_trial scored with the simulator's true pose error.
#include "eigenskill/experiments.hpp"

namespace eigenskill::experiments {

TrialSummary run_trial(const SkillModel& model, sim::ScenarioCell& cell, const Eigen::VectorXd& start,
                       const TrialOptions& o) {
  cell.set_displacement(start);
  const double force = cell.scenario() == sim::Scenario::hole ? cell.establish_contact() : 0;
  TrialSummary t = eigenskill::run_trial(model, cell, o, &cell);
  t.start = start;
  t.contact_force = force;
  return t;
}

}  // namespace eigenskill::experiments
