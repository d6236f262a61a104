// eigenskill servo: the closed loop (§3.3) — sense → predict → move until the predicted
// correction is inside the tolerance — in the simulated cell (built-in scenario or a user's MJCF
// scene) or around any robot behind the line protocol of docs/robot-adapter.md (--robot CMD).
// The loop decides from what the robot observes; a true pose error, where one is known, only
// scores the stop.
#include <filesystem>
#include <fstream>
#include <random>

#include "common.hpp"
#include "eigenskill/robot_program.hpp"
#include "eigenskill/trial.hpp"
#if EIGENSKILL_WITH_SIM
#include "cell_args.hpp"
#include "eigenskill/experiments.hpp"
#endif

namespace eigenskill::cli {
namespace fs = std::filesystem;
namespace {
struct ServoArgs {
#if EIGENSKILL_WITH_SIM
  CellArgs cell;
#endif
  std::string model, start, tolerance, trace, robot, max_move, workspace;
  int trials = 0, max_steps = 20, online_threads = 1;
  double range_scale = 0.8, gain = 1.0, stop_fraction = 1.0, robot_timeout = 30;
  bool json = false, no_confirm = false, dry_run = false, strict = false;
};

// The training range per output: the largest |label| of the training frames (a grid over ±15 mm: 15).
Eigen::VectorXd training_range(const SkillModel& m) {
  const Eigen::MatrixXd& Y = m.training_outputs();
  if (Y.rows() == 0) return Eigen::VectorXd();
  return Y.cwiseAbs().colwise().maxCoeff().transpose();
}

// --max-move / --workspace: "none", a list (one per output), or the default: scale × the training range.
Eigen::VectorXd motion_limit(const std::string& text, const SkillModel& m, double scale, const std::string& flag) {
  if (text == "none") return Eigen::VectorXd();
  if (!text.empty()) return parse_vector(text, static_cast<Eigen::Index>(m.output_columns().size()), flag);
  const Eigen::VectorXd range = training_range(m);
  if (range.size() && (range.array() > 0).all()) return scale * range;
  return Eigen::VectorXd();  // a model without a spread of labels: no default limit
}

#if EIGENSKILL_WITH_SIM
void check_model_fits(const SkillModel& m, const sim::ScenarioSpec& sp, const std::string& scenario) {
  if (m.output_columns() != sp.outputs)
    throw UsageError("servo: the model's outputs (" + fmt::format("{}", fmt::join(m.output_columns(), ",")) + ") are not the " +
                     scenario + " scenario's (" + fmt::format("{}", fmt::join(sp.outputs, ",")) +
                     "); train on a dataset collected with --scenario " + scenario);
}
#endif

// A tolerance below what the model expects to get wrong on new frames (its cross-validated RMS) is a
// request it cannot meet: stops inside it are partly luck (issue 29: 7 false stops in 30 without a word).
// Near the goal, where a stop is decided, the finest local scenario (§6) answers: its error is the one that counts.
void check_tolerance(const ServoArgs& a, const SkillModel& m, const Eigen::VectorXd& tolerance) {
  const SkillModel* near = &m;
  std::string where;
  double finest = 1;
  for (const auto& sc : m.scenarios())
    if (sc.model && sc.model->fit_summary().validation_rms.size() == tolerance.size() && sc.fraction < finest)
      near = sc.model.get(), finest = sc.fraction, where = fmt::format(" near the goal (its local scenario {:g})", sc.fraction);
  const Eigen::VectorXd& expected = near->fit_summary().validation_rms;
  if (expected.size() != tolerance.size()) return;  // a model without cross-validation
  for (Eigen::Index j = 0; j < tolerance.size(); ++j) {
    if (!(tolerance[j] < expected[j])) continue;
    const auto& name = m.output_columns()[static_cast<std::size_t>(j)];
    const auto& unit = m.output_units()[static_cast<std::size_t>(j)];
    const std::string why = fmt::format(
        "the tolerance for {} ({:.3g} {}) is below the model's expected error for it{} ({:.3g} {}, its {} "
        "RMS): a stop inside it may be false; loosen --tolerance, lower --stop-fraction (now {:g}) so the loop "
        "stops only on smaller predictions, or retrain with more frames",
        name, tolerance[j], unit, where, expected[j], unit, near->fit_summary().validation_source(), a.stop_fraction);
    if (a.strict) throw UsageError("servo --strict: " + why);
    info("servo: warning: {}\n", why);
  }
}

ServoOptions servo_options(const ServoArgs& a, const SkillModel& m, const Eigen::VectorXd& tolerance) {
  check_tolerance(a, m, tolerance);
  ServoOptions o;
  o.max_move = motion_limit(a.max_move, m, 1.0, "--max-move");
  o.workspace = motion_limit(a.workspace, m, 1.5, "--workspace");
  o.dry_run = a.dry_run;
  o.max_steps = a.max_steps;
  o.gain = a.gain;
  o.confirm = !a.no_confirm;
  o.stop_fraction = a.stop_fraction;
  o.tolerance = tolerance;
  if (auto bad = o.check(tolerance.size())) throw *bad;
  return o;
}

std::string trace_prefix(const ServoArgs& a, int i) {
  return a.trace.empty() ? "" : (fs::path(a.trace) / fmt::format("trial_{:03d}", i)).string();
}

#if EIGENSKILL_WITH_SIM
// Trials in the simulated cell, from random starts (or --start).
std::vector<TrialSummary> in_simulation(ServoArgs a, const SkillModel& m, ServoOptions& so,
                                                     std::vector<std::string>& units, std::string& rule) {
  if (a.cell.dof.empty() && a.cell.scenario == "grasp")  // the axes the model corrects
    a.cell.dof = util::join(sim::dof_of_outputs(m.output_columns()));
  auto cell = a.cell.make();
  const auto& sp = cell->spec();
  check_model_fits(m, sp, a.cell.scenario);
  TrialOptions to;
  to.servo = servo_options(a, m, a.tolerance.empty() ? sp.tolerance : parse_vector(a.tolerance, sp.tolerance.size(), "--tolerance"));
  so = to.servo;
  units = sp.units;
  rule = std::string("predicted correction inside the tolerance") +
         (cell->scenario() == sim::Scenario::hole && so.confirm ? ", confirmed by the force check" : "");
  std::mt19937_64 rng(a.cell.seed);
  const int n = !a.start.empty() ? 1 : a.trials ? a.trials : 10;
  std::vector<TrialSummary> trials;
  Progress bar("servo");
  for (int i = 0; i < n; ++i) {
    const Eigen::VectorXd start = a.start.empty() ? random_start(sp.range * a.range_scale, so.tolerance, rng)
                                                  : parse_vector(a.start, sp.range.size(), "--start");
    to.trace = trace_prefix(a, i);
    trials.push_back(experiments::run_trial(m, *cell, start, to));
    bar.update(static_cast<std::size_t>(i + 1), static_cast<std::size_t>(n));
  }
  return trials;
}
#endif

// Trials around a robot program; it sets each trial up itself ("start N").
std::vector<TrialSummary> with_robot(const ServoArgs& a, const SkillModel& m, ServoOptions& so,
                                                  std::vector<std::string>& units, std::string& rule,
                                                  std::string& session_error) {
  if (a.tolerance.empty())
    throw UsageError("servo --robot: give --tolerance, one value per output (" + fmt::format("{}", fmt::join(m.output_columns(), ",")) +
                     ")");
  so = servo_options(a, m, parse_vector(a.tolerance, static_cast<Eigen::Index>(m.output_columns().size()), "--tolerance"));
  units = m.output_units();
  rule = "predicted correction inside the tolerance" + std::string(so.confirm ? " (confirmed where the robot can check)" : "");
  std::vector<TrialSummary> trials;
  // every finished trial is kept (and its trace written) whatever happens to the robot program later
  try {
    RobotProgram robot(a.robot, m, a.robot_timeout);
    const int n = a.trials ? a.trials : 1;
    for (int i = 0; i < n; ++i) {
      robot.start(i);
      TrialSummary t = run_trial(m, robot, {so, trace_prefix(a, i)}, robot.knows_truth() ? &robot : nullptr);
      if (t.servo.reason == StopReason::bad_input && !robot.last_refusal().empty()) t.reason = robot.last_refusal();
      trials.push_back(std::move(t));
    }
  } catch (const Error& e) {
    session_error = e.what();
  }
  return trials;
}

std::string joined(const Eigen::VectorXd& v) {
  return v.size() ? fmt::format("{:.2f}", fmt::join(v.data(), v.data() + v.size(), ", ")) : "–";
}

void run(const ServoArgs& a) {
#if !EIGENSKILL_WITH_SIM
  if (a.robot.empty())
    throw UsageError("servo: this eigenskill was built without the simulator (-DEIGENSKILL_SIM=OFF): drive your robot with --robot CMD");
#endif
  set_online_threads(a.online_threads);
  const SkillModel m = SkillModel::load(a.model);
  if (a.trials < 0) throw UsageError("--trials must be >= 1");
  if (!a.trace.empty()) fs::create_directories(a.trace);
  ServoOptions so;
  std::vector<std::string> units;
  std::string rule;
  std::string session_error;
#if EIGENSKILL_WITH_SIM
  const auto trials = a.robot.empty() ? in_simulation(a, m, so, units, rule) : with_robot(a, m, so, units, rule, session_error);
#else
  const auto trials = with_robot(a, m, so, units, rule, session_error);
#endif
  const auto st = stats(trials);
#if EIGENSKILL_WITH_SIM
  const std::string scenario = a.robot.empty() ? a.cell.scenario : "robot";
#else
  const std::string scenario = "robot";
#endif
  nlohmann::json j{{"scenario", scenario},
                   {"model", a.model},
                   {"outputs", m.output_columns()},
                   {"units", units},
                   {"tolerance", to_json(so.tolerance)},
                   {"stop_rule", rule},
                   {"trials", nlohmann::json::array()},
                   {"success_rate", st.success_rate()},
                   {"mean_steps_successful", st.mean_steps},
                   {"converged", st.converged},
                   {"false_stops", st.false_stops},
                   {"max_move", so.max_move.size() ? to_json(so.max_move) : nlohmann::json(nullptr)},
                   {"workspace", so.workspace.size() ? to_json(so.workspace) : nlohmann::json(nullptr)}};
  if (!session_error.empty()) j["session_error"] = session_error;  // the trials before it are kept
  for (std::size_t i = 0; i < trials.size(); ++i) {
    auto t = nlohmann::json::parse(to_json(trials[i]));
    if (!a.trace.empty()) t["trace"] = fmt::format("trial_{:03d}", i);
    j["trials"].push_back(t);
  }
  if (!a.trace.empty()) std::ofstream(fs::path(a.trace) / "servo.json") << util::json_text(j, 2) << "\n";
  // 0 only when every trial converged (docs/robot-adapter.md)
  exit_code() = !session_error.empty() ? kExitSession : st.converged < static_cast<int>(trials.size()) || trials.empty() ? kExitRefused : kExitOk;
  if (a.dry_run) exit_code() = session_error.empty() ? kExitOk : kExitSession;
  if (!session_error.empty()) fmt::print(stderr, "eigenskill servo: {} (the {} finished trial(s) are reported)\n", session_error, trials.size());
  if (a.json) {
    fmt::print("{}\n", util::json_text(j, 2));
    return;
  }
  fmt::print("servo {} with {}: tolerance {} {}; stop: {}\n", j["scenario"].get<std::string>(), a.model,
             fmt::join(std::vector<double>(so.tolerance.data(), so.tolerance.data() + so.tolerance.size()), "/"),
             fmt::join(units, "/"), rule);
  if (trials.empty()) {  // the session failed before a trial finished: no empty table
    fmt::print("  no trial finished\n");
    return;
  }
  fmt::print("  {:>5} {:>28} {:>6} {:>28} {}\n", "trial", "start", "steps", "true error at the stop", "outcome");
  for (std::size_t i = 0; i < trials.size(); ++i) {
    const auto& t = trials[i];
    fmt::print("  {:>5} {:>28} {:>6} {:>28} {}{}{}\n", i, joined(t.start), t.servo.steps, joined(t.servo.true_error),
               t.success ? "success" : t.outcome, t.reason.empty() ? "" : ": " + t.reason,
               t.clamped_steps() ? fmt::format(" ({} step(s) clamped to --max-move)", t.clamped_steps()) : "");
    if (a.dry_run && !t.servo.trace.empty())
      fmt::print("         would move {} (not sent: --dry-run)\n", joined(t.servo.trace.back().move));
  }
  if (a.dry_run) {  // nothing moved, so nothing converged: say what was done instead of "success 0/N"
    fmt::print("  dry run: {} prediction(s), no move sent\n", trials.size());
    return;
  }
  fmt::print("  success {}/{}, mean correction steps {}, false stops {}\n", st.successes, trials.size(),
             st.successes ? fmt::format("{:.2f}", st.mean_steps) : "– (none succeeded)",
             st.false_stops);
}
}  // namespace

void register_servo(CLI::App* s) {
  auto a = std::make_shared<ServoArgs>();
  s->add_option("--model", a->model, "model file")->required();
#if EIGENSKILL_WITH_SIM
  a->cell.add_to(s, true);
#endif
  s->add_option("--robot", a->robot,
                "run the loop around your robot: the program CMD speaks the line protocol of docs/robot-adapter.md "
                "(sense → image paths [+ values], move → done); e.g. --robot 'python3 my_adapter.py'");
  s->add_option("--robot-timeout", a->robot_timeout, "seconds to wait for each answer of the robot program")->capture_default_str();
  s->add_option("--trials", a->trials, "trials (simulation: random starts, default 10; robot: 'start N' each, default 1)");
  s->add_option("--start", a->start, "simulation: one start displacement instead, e.g. 3,-2 (mm)");
  s->add_option("--range-scale", a->range_scale, "simulation: random starts within this × the training range")->capture_default_str();
  s->add_option("--tolerance", a->tolerance,
                "the loop stops when every predicted correction is within this, per output (simulation default: grasp "
                "0.5 mm,0.5 mm,0.5°, hole 0.3 mm,0.3 mm; required with --robot); the same tolerance scores the true error");
  s->add_option("--stop-fraction", a->stop_fraction, "stop when every predicted correction is within this × the tolerance")
      ->capture_default_str();
  s->add_option("--max-steps", a->max_steps, "step limit")->capture_default_str();
  s->add_option("--gain", a->gain, "fraction of the predicted correction executed per step")->capture_default_str();
  s->add_flag("--no-confirm", a->no_confirm, "stop without the cell's own check (hole: the force check of the insertion)");
  s->add_option("--max-move", a->max_move,
                "the largest move per step, per output: a larger prediction is executed clamped to it and the clamp "
                "reported (default: the training range, the largest correction the model was taught; 'none': no limit)");
  s->add_option("--workspace", a->workspace,
                "a box around each trial's start, per output: a move that would take the trial outside it is not sent "
                "and the trial stops (default: 1.5 × the training range; 'none': no box)");
  s->add_flag("--dry-run", a->dry_run, "sense and predict once per trial and print the move; never send one");
  s->add_flag("--strict", a->strict,
              "refuse a tolerance below the model's expected error (its validation RMS) instead of warning");
  s->add_option("--trace", a->trace, "folder for per-trial traces (CSV + image strips, Fig. 12) and servo.json");
  s->add_flag("--json", a->json, "JSON output");
  s->add_option("--online-threads", a->online_threads,
                "threads per prediction: 1, or 2 to split each projection with a helper thread (same answers, bit for bit)")
      ->capture_default_str();
  s->callback([a] { run(*a); });
}

}  // namespace eigenskill::cli
