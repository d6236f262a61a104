// The grasp experiment (§4): 343 self-viewing hand-camera images on a 7×7×7 grid over x, y, θ
// train B-spline, knn and linear controllers; the loop corrects from random starts within the
// training range and up to 1.5× beyond it.
#include <cstdio>

#include "eigenskill/experiments.hpp"
#include "workspace.hpp"

namespace eigenskill::experiments {

std::optional<OptionError> GraspOptions::check() const {
  if (trials < 1 || trials > 1000) return OptionError("GraspOptions.trials", "must be in 1..1000");
  return std::nullopt;
}

GraspSummary grasp(const GraspOptions& o, const ProgressFn& progress) {
  if (auto bad = o.check()) throw *bad;
  sim::CellOptions co;
  co.seed = o.seed;
  sim::ScenarioCell cell(sim::Scenario::grasp, co);
  const detail::Workspace ws(o.out, "grasp");
  GraspSummary s;
  // the paper's 7×7×7 grid over the whole range, and a denser one near the goal for the local
  // scenario (§6); every variant trains on the same frames
  s.data = o.quick ? ws.collect(cell, {5, 5, 5}, progress, {{{5, 5, 5}, 0.25}})
                   : ws.collect(cell, {}, progress, {{{6, 6, 6}, 0.25}});
  const Dataset data = Dataset::open(s.data);
  const int trials = o.quick ? std::min(o.trials, 3) : o.trials;
  s.training_images = static_cast<int>(data.size());
  s.tolerance = cell.spec().tolerance;
  s.units = cell.spec().units;
  TrialOptions to;
  to.servo.tolerance = s.tolerance;
  struct V {
    const char* name;
    ControllerKind kind;
    std::vector<double> scenarios;
  };
  const V all[] = {{"5 EV bspline + local 0.25", ControllerKind::bspline, {0.25}},
                   {"5 EV bspline, one model", ControllerKind::bspline, {}},
                   {"5 EV knn", ControllerKind::knn, {}},
                   {"5 EV linear", ControllerKind::linear, {}}};
  for (std::size_t vi = 0; vi < std::size(all); ++vi) {
    SkillOptions opt;
    opt.eigenspace.components = 5;
    opt.controller = all[vi].kind;
    opt.basis = {11, 7, 7, 5, 5};
    opt.scenarios = all[vi].scenarios;
    if (progress) progress({std::string("grasp: train ") + all[vi].name, vi, std::size(all)});
    const SkillModel m = SkillModel::fit(data, opt);
    GraspVariant gv{all[vi].name, ws.kept() ? ws.path("grasp_model_" + std::to_string(vi) + ".esk") : "", {}, {}};
    if (ws.kept()) m.save(gv.model);
    for (double scale : {1.0, 1.5}) {
      std::mt19937_64 rng(o.seed + 17);
      for (int t = 0; t < trials; ++t) {
        const Eigen::VectorXd start = random_start(cell.spec().range * scale, s.tolerance, rng);
        to.trace = ws.kept() && vi == 0 && scale == 1.0 && t == 0 ? ws.path("grasp_trace") : "";
        if (!to.trace.empty()) s.trace = to.trace;
        (scale == 1.0 ? gv.within : gv.beyond).push_back(run_trial(m, cell, start, to));
      }
    }
    s.variants.push_back(std::move(gv));
  }
  if (!ws.kept()) s.data.clear();
  if (ws.kept()) write(s, ws.path(""));
  return s;
}

std::string GraspSummary::full_report() const {
  std::string r;
  char line[400];
  std::string tol, un;
  for (Eigen::Index i = 0; i < tolerance.size(); ++i) {
    std::snprintf(line, sizeof line, "%s%g", i ? "/" : "", tolerance[i]);
    tol += line;
    un += (i ? "/" : "") + units[static_cast<std::size_t>(i)];
  }
  std::snprintf(line, sizeof line,
                "Grasp fine-positioning (§4): %d training images (7x7x7 over the range + 6x6x6 near the goal), tolerance %s (%s);\n"
                "  the loop stops when the predicted correction is inside the tolerance; false stops = stopped with the true\n"
                "  error outside it; refused = stopped without moving on a frame the novelty tests refused\n",
                training_images, tol.c_str(), un.c_str());
  r += line;
  std::snprintf(line, sizeof line, "  %-26s %45s %45s\n", "controller", "starts within the range", "starts up to 1.5× beyond");
  r += line;
  auto cell = [](const std::vector<TrialSummary>& t) {
    const TrialStats st = stats(t);
    char b[80];
    std::snprintf(b, sizeof b, "%.0f%% ok, %.2f steps, %d false stops, %d refused", 100 * st.success_rate(), st.mean_steps,
                  st.false_stops, st.refused);
    return std::string(b);
  };
  for (const auto& v : variants) {
    std::snprintf(line, sizeof line, "  %-26s %45s %45s\n", v.name.c_str(), cell(v.within).c_str(), cell(v.beyond).c_str());
    r += line;
  }
  return r;
}

}  // namespace eigenskill::experiments
