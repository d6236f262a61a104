// eigenskill servo: the closed loop in the simulated cell — sense → predict → move until the
// predicted correction is inside the tolerance (§3.3). The true pose error only scores the stop.
#include <filesystem>
#include <fstream>
#include <random>

#include "cell_args.hpp"
#include "eigenskill/experiments.hpp"

namespace eigenskill::cli {
namespace fs = std::filesystem;
namespace {
struct ServoArgs {
  CellArgs cell;
  std::string model, start, tolerance, trace;
  int trials = 10, max_steps = 20;
  double range_scale = 0.8, gain = 1.0, stop_fraction = 1.0;
  bool json = false, no_confirm = false;
};

void check_model_fits(const SkillModel& m, const sim::ScenarioSpec& sp, const std::string& scenario) {
  if (m.output_columns() != sp.outputs)
    throw UsageError("servo: the model's outputs (" + fmt::format("{}", fmt::join(m.output_columns(), ",")) + ") are not the " +
                     scenario + " scenario's (" + fmt::format("{}", fmt::join(sp.outputs, ",")) +
                     "); train on a dataset collected with --scenario " + scenario);
}

void run(const ServoArgs& a) {
  const SkillModel m = SkillModel::load(a.model);
  auto cell = a.cell.make();
  const auto& sp = cell->spec();
  check_model_fits(m, sp, a.cell.scenario);
  if (a.trials < 1) throw UsageError("--trials must be >= 1");
  experiments::TrialOptions to;
  to.servo.max_steps = a.max_steps;
  to.servo.gain = a.gain;
  to.servo.confirm = !a.no_confirm;
  to.servo.stop_fraction = a.stop_fraction;
  to.servo.tolerance = a.tolerance.empty() ? sp.tolerance : parse_vector(a.tolerance, sp.tolerance.size(), "--tolerance");
  if (auto bad = to.servo.check(sp.tolerance.size())) throw *bad;
  std::mt19937_64 rng(a.cell.seed);
  if (!a.trace.empty()) fs::create_directories(a.trace);
  const int n = a.start.empty() ? a.trials : 1;
  std::vector<experiments::TrialSummary> trials;
  Progress bar("servo");
  for (int i = 0; i < n; ++i) {
    const Eigen::VectorXd start = a.start.empty() ? experiments::random_start(sp.range * a.range_scale, to.servo.tolerance, rng)
                                                  : parse_vector(a.start, sp.range.size(), "--start");
    to.trace = a.trace.empty() ? "" : (fs::path(a.trace) / fmt::format("trial_{:03d}", i)).string();
    trials.push_back(experiments::run_trial(m, *cell, start, to));
    bar.update(static_cast<std::size_t>(i + 1), static_cast<std::size_t>(n));
  }
  bar.done();
  const auto st = experiments::stats(trials);
  nlohmann::json j{{"scenario", a.cell.scenario},
                   {"model", a.model},
                   {"outputs", m.output_columns()},
                   {"units", sp.units},
                   {"tolerance", to_json(to.servo.tolerance)},
                   {"stop_rule", "predicted correction inside the tolerance" +
                                     std::string(cell->scenario() == sim::Scenario::hole && to.servo.confirm
                                                     ? ", confirmed by the force check"
                                                     : "")},
                   {"trials", nlohmann::json::array()},
                   {"success_rate", st.success_rate()},
                   {"mean_steps_successful", st.mean_steps},
                   {"converged", st.converged},
                   {"false_stops", st.false_stops}};
  for (const auto& t : trials) j["trials"].push_back(nlohmann::json::parse(experiments::to_json(t)));
  if (!a.trace.empty()) {
    for (int i = 0; i < n; ++i) j["trials"][static_cast<std::size_t>(i)]["trace"] = fmt::format("trial_{:03d}", i);
    std::ofstream(fs::path(a.trace) / "servo.json") << j.dump(2) << "\n";
  }
  if (a.json) {
    fmt::print("{}\n", j.dump(2));
    return;
  }
  fmt::print("servo {} with {}: tolerance {} {}; stop: {}\n", a.cell.scenario, a.model,
             fmt::join(std::vector<double>(to.servo.tolerance.data(), to.servo.tolerance.data() + to.servo.tolerance.size()), "/"),
             fmt::join(sp.units, "/"), j["stop_rule"].get<std::string>());
  fmt::print("  {:>5} {:>28} {:>6} {:>28} {}\n", "trial", "start", "steps", "true error at the stop", "outcome");
  for (std::size_t i = 0; i < trials.size(); ++i) {
    const auto& t = trials[i];
    const auto& e = t.servo.true_error;
    fmt::print("  {:>5} {:>28} {:>6} {:>28} {}\n", i, fmt::format("{:.2f}", fmt::join(t.start.data(), t.start.data() + t.start.size(), ", ")),
               t.servo.steps, fmt::format("{:.2f}", fmt::join(e.data(), e.data() + e.size(), ", ")),
               t.success ? "success" : t.outcome);
  }
  fmt::print("  success {}/{}, mean correction steps {:.2f}, false stops {}\n", st.successes, n, st.mean_steps, st.false_stops);
}
}  // namespace

void register_servo(CLI::App* s) {
  auto a = std::make_shared<ServoArgs>();
  s->add_option("--model", a->model, "model file")->required();
  a->cell.add_to(s, true);
  s->add_option("--trials", a->trials, "random start displacements")->capture_default_str();
  s->add_option("--start", a->start, "one start displacement instead, e.g. 3,-2 (mm)");
  s->add_option("--range-scale", a->range_scale, "random starts within this × the training range")->capture_default_str();
  s->add_option("--tolerance", a->tolerance,
                "stop when every predicted correction is within this, per output (default grasp 0.5 mm,0.5 mm,0.5°; "
                "hole 0.3 mm,0.3 mm); the same tolerance scores the true error");
  s->add_option("--max-steps", a->max_steps, "step limit")->capture_default_str();
  s->add_option("--stop-fraction", a->stop_fraction, "stop when every predicted correction is within this × the tolerance")
      ->capture_default_str();
  s->add_option("--gain", a->gain, "fraction of the predicted correction executed per step")->capture_default_str();
  s->add_flag("--no-confirm", a->no_confirm, "hole: stop without the force check of the insertion");
  s->add_option("--trace", a->trace, "folder for per-trial traces (CSV + image strips, Fig. 12) and servo.json");
  s->add_flag("--json", a->json, "JSON output");
  s->callback([a] { run(*a); });
}

}  // namespace eigenskill::cli
