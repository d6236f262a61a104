// Internal to the command: the closed-loop runs in the simulated cell.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>

#include "eigenskill/servo.hpp"
#include "eigenskill/sim.hpp"

namespace eigenskill::cli {

struct ServoArgs {
  std::string model, scenario = "grasp", start, tolerance, trace;
  int trials = 10, max_steps = 20;
  double range_scale = 0.8, noise = 0, actuation_noise = 0;
  std::uint64_t seed = 1;
};
int run_servo_command(const ServoArgs& a, bool json_out);

// One closed-loop trial from `start` (hole: contact is established first, the insertion
// verified after). Writes a Fig. 12 trace (CSV + image strip) when trace_prefix is not empty.
nlohmann::json servo_trial(const SkillModel& model, sim::ScenarioCell& cell, const Eigen::VectorXd& start,
                           const ServoOptions& options, const std::string& trace_prefix);

}  // namespace eigenskill::cli
