// eigenskill experiment fig3 | table1 | grasp | dof | novelty: the paper's experiments end to end,
// 3, 4 and 6 axes against their own stated figures, and the novelty tests against frames no
// training frame resembles.
#include "../util/text.hpp"
#include "common.hpp"
#include "eigenskill/experiments.hpp"

namespace eigenskill::cli {
namespace {
struct ExperimentArgs {
  std::string which, out;
  experiments::Fig3Options fig3;
  int trials = 6;
  std::string scenario = "grasp", dof, range;
  double stop_fraction = 1;
  std::uint64_t seed = 1;
  bool quick = false, json = false, trials_given = false;
};

void run(const ExperimentArgs& a) {
  std::string json, text;
  Progress bar("experiment " + a.which);
  if (a.which == "fig3") {
    const auto s = experiments::fig3(a.fig3);
    if (!a.out.empty()) experiments::write(s, a.out);
    json = experiments::to_json(s), text = s.full_report();
  } else if (a.which == "table1") {
    experiments::Table1Options o;
    o.trials = a.trials, o.seed = a.seed, o.out = a.out, o.quick = a.quick;
    const auto s = experiments::table1(o, bar.fn());
    json = experiments::to_json(s), text = s.full_report();
  } else if (a.which == "novelty") {
    experiments::NoveltyOptions o;
    o.scenario = sim::scenario_from_string(a.scenario), o.seed = a.seed, o.out = a.out, o.quick = a.quick;
    const auto s = experiments::novelty(o, bar.fn());
    json = experiments::to_json(s), text = s.full_report();
  } else if (a.which == "dof") {
    experiments::DofOptions o;
    o.seed = a.seed, o.out = a.out, o.quick = a.quick;
    if (a.trials_given) o.trials = a.trials;
    const auto s = experiments::dof(o, bar.fn());
    json = experiments::to_json(s), text = s.full_report();
  } else {
    experiments::GraspOptions o;
    o.trials = a.trials, o.seed = a.seed, o.out = a.out, o.quick = a.quick, o.stop_fraction = a.stop_fraction;
    if (!a.dof.empty()) o.dof = util::split(a.dof);
    if (!a.range.empty()) o.range = split_numbers(a.range, "--range");
    const auto s = experiments::grasp(o, bar.fn());
    json = experiments::to_json(s), text = s.full_report();
  }
  bar.done();
  fmt::print("{}\n", a.json ? json : text);
}
}  // namespace

void register_experiment(CLI::App* s) {
  auto a = std::make_shared<ExperimentArgs>();
  s->add_option("name", a->which, "fig3, table1, grasp, dof (3, 4 and 6 axes against their own stated figures) or novelty")
      ->required()
      ->check(CLI::IsMember({"fig3", "table1", "grasp", "dof", "novelty"}));
  s->add_flag("--json", a->json, "JSON output");
  s->add_option("--out", a->out, "folder for the results (JSON, CSV, datasets, models); default: a private temporary folder");
  s->add_option("--basis", a->fig3.basis, "fig3: basis functions")->capture_default_str();
  s->add_option("--epochs", a->fig3.epochs, "fig3: gradient-descent epochs")->capture_default_str();
  s->add_flag("--batch", a->fig3.batch, "fig3: batch gradient descent instead of online LMS");
  auto* trials = s->add_option("--trials", a->trials,
                               "table1: trials per start direction; grasp: trials per start range; dof: trials per case (default 30)")
                     ->capture_default_str();
  s->add_option("--scenario", a->scenario, "novelty: grasp or hole")->capture_default_str()->check(CLI::IsMember({"grasp", "hole"}));
  s->add_option("--seed", a->seed, "table1/grasp/dof/novelty: seed")->capture_default_str();
  s->add_option("--dof", a->dof, "grasp: the axes corrected, any of x,y,z,roll,pitch,theta (default x,y,theta, the paper's)");
  s->add_option("--range", a->range, "grasp: the training range ±R per axis (default x, y 15 mm, z 10 mm, roll, pitch 8 deg, theta 20 deg)");
  s->add_option("--stop-fraction", a->stop_fraction, "grasp: stop when every predicted correction is within this × the tolerance")
      ->capture_default_str();
  s->add_flag("--quick", a->quick, "table1/grasp/dof/novelty: smaller training grids and fewer trials");
  s->callback([a, trials] {
    a->trials_given = trials->count() > 0;
    run(*a);
  });
}

}  // namespace eigenskill::cli
