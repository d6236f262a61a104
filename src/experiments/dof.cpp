// The degrees-of-freedom experiment (issue 29): the grasp cell with 3 axes (the paper's x, y, θ), 4
// (depth too) and 6, one skill each trained with the defaults on the design a user would record,
// measured on random poses it was not trained on against what it states about itself, and servoed
// from random starts with the command line's motion limits.
#include <cstdio>

#include "eigenskill/experiments.hpp"
#include "workspace.hpp"

namespace eigenskill::experiments {

std::optional<OptionError> DofOptions::check() const {
  if (trials < 1 || trials > 1000) return OptionError("DofOptions.trials", "must be in 1..1000");
  return std::nullopt;
}

namespace {
struct Plan {
  std::vector<std::string> dof;
  std::vector<int> grid;                      // empty: random poses
  std::vector<sim::CollectOptions::Grid> more;  // a grid near the goal, for a local scenario
  int samples = 0;
  std::vector<double> scenarios;
  std::string design;
};

// 3 axes: the paper's grid with a local scenario (§6); 4: a grid over the range (the check frames
// beside it state the figures); 6: random poses (a grid of 7 per axis would be 117,649 frames).
std::vector<Plan> plans(bool quick) {
  if (quick)
    return {{{"x", "y", "theta"}, {5, 5, 5}, {{{5, 5, 5}, {0.25}}}, 0, {0.25}, "5x5x5 grid + 5x5x5 near the goal"},
            {{"x", "y", "z", "theta"}, {5, 5, 5, 5}, {}, 0, {}, "5x5x5x5 grid"},
            {{"x", "y", "z", "roll", "pitch", "theta"}, {}, {}, 500, {}, "500 random poses"}};
  return {{{"x", "y", "theta"}, {7, 7, 7}, {{{6, 6, 6}, {0.25}}}, 0, {0.25}, "7x7x7 grid + 6x6x6 near the goal"},
          {{"x", "y", "z", "theta"}, {7, 7, 7, 7}, {}, 0, {}, "7x7x7x7 grid"},
          {{"x", "y", "z", "roll", "pitch", "theta"}, {}, {}, 3000, {}, "3000 random poses"}};
}
}  // namespace

DofSummary dof(const DofOptions& o, const ProgressFn& progress) {
  if (auto bad = o.check()) throw *bad;
  DofSummary s;
  s.offgrid_frames = o.quick ? 30 : 100;
  const int trials = o.quick ? std::min(o.trials, 10) : o.trials;
  for (const Plan& p : plans(o.quick)) {
    const std::string name = "dof" + std::to_string(p.dof.size());
    const detail::Workspace ws(o.out.empty() ? "" : o.out + "/" + name, name);
    sim::CellOptions co;
    co.seed = o.seed;
    co.dof = p.dof;
    sim::ScenarioCell cell(sim::Scenario::grasp, co);
    const auto& sp = cell.spec();
    const ProgressFn stage = [&](const FitProgress& f) {
      if (progress) progress({name + ": " + f.stage, f.done, f.total});
    };
    const Dataset data = Dataset::open(ws.collect(cell, p.grid, stage, p.more, p.samples, -1));
    const std::string check_folder = data.check_folder();
    SkillOptions opt;  // the defaults
    opt.scenarios = p.scenarios;
    if (progress) progress({name + ": train", 0, 1});
    const SkillModel m = check_folder.empty() ? SkillModel::fit(data, opt, stage)
                                              : SkillModel::fit(data, Dataset::open(check_folder), opt, stage);
    if (ws.kept()) m.save(ws.path("model.esk"));
    DofCase c;
    c.outputs = sp.outputs, c.units = sp.units, c.range = sp.range, c.tolerance = sp.tolerance;
    c.design = p.design;
    c.training_images = static_cast<int>(data.size());
    c.check_frames = static_cast<int>(m.fit_summary().validation_frames);
    c.validation_source = m.fit_summary().validation_source();
    c.stated_rms = m.fit_summary().validation_rms;
    c.stated_refusal = m.novelty().false_refusal;
    // the servo as the command line runs it: moves clamped to the training range, a box of 1.5 × it
    TrialOptions to;
    to.servo.tolerance = sp.tolerance;
    to.servo.max_move = sp.range;
    to.servo.workspace = 1.5 * sp.range;
    std::mt19937_64 rng(o.seed + 17);
    for (int t = 0; t < trials; ++t) {
      if (progress) progress({name + ": servo", static_cast<std::size_t>(t), static_cast<std::size_t>(trials)});
      c.trials.push_back(run_trial(m, cell, random_start(s.start_fraction * sp.range, sp.tolerance, rng), to));
    }
    const Dataset test = Dataset::open(ws.collect_offgrid(cell, s.offgrid_frames, o.seed + 1000, stage));
    c.offgrid = m.evaluate(test);
    s.cases.push_back(std::move(c));
  }
  if (!o.out.empty()) write(s, o.out);
  return s;
}

std::string DofSummary::full_report() const {
  std::string r;
  char line[512];
  std::snprintf(line, sizeof line,
                "Degrees of freedom (issue 29): the grasp cell, one skill per set of axes, trained with the defaults;\n"
                "  RMS and refusals measured on %d frames at random poses within the range it was not trained on\n"
                "  (in brackets: what the model states — its validation RMS and false-refusal rate); servo from random\n"
                "  starts within %.1f of the range, moves clamped to the range, tolerance per axis as shown\n",
                offgrid_frames, start_fraction);
  r += line;
  for (const auto& c : cases) {
    std::string axes, rms, tol;
    for (std::size_t i = 0; i < c.outputs.size(); ++i) {
      const auto j = static_cast<Eigen::Index>(i);
      axes += (i ? "," : "") + c.outputs[i];
      char b[96];
      std::snprintf(b, sizeof b, "%s%s %.3g (%.3g)", i ? ", " : "", c.outputs[i].c_str(), c.offgrid.rms[j],
                    j < c.stated_rms.size() ? c.stated_rms[j] : 0.0);
      rms += b;
      std::snprintf(b, sizeof b, "%s%g", i ? "/" : "", c.tolerance[j]);
      tol += b;
    }
    const TrialStats st = stats(c.trials);
    char steps[16] = "–";
    if (st.successes) std::snprintf(steps, sizeof steps, "%.2f", st.mean_steps);
    std::snprintf(line, sizeof line,
                  "  %-24s %d frames (%s), stated by %s\n"
                  "    RMS %s\n"
                  "    refused %.1f%% (%.1f%%); servo %d/%d within %s in %s steps, %d false stops, %d refused\n",
                  axes.c_str(), c.training_images, c.design.c_str(), c.validation_source.c_str(), rms.c_str(),
                  100 * c.offgrid.unfamiliar_fraction(), 100 * c.stated_refusal, st.successes, st.trials, tol.c_str(), steps,
                  st.false_stops, st.refused);
    r += line;
  }
  return r;
}

}  // namespace eigenskill::experiments
