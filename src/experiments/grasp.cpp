// The grasp experiment (§4): 343 self-viewing hand-camera images on a 7×7×7 grid over x, y, θ
// train B-spline, knn and linear controllers; the loop corrects from random starts within the
// training range and up to 1.5× beyond it.
#include <cstdio>

#include "eigenskill/experiments.hpp"
#include "workspace.hpp"

namespace eigenskill::experiments {

std::optional<OptionError> GraspOptions::check() const {
  if (trials < 1 || trials > 1000) return OptionError("GraspOptions.trials", "must be in 1..1000");
  if (!(stop_fraction > 0 && stop_fraction <= 1)) return OptionError("GraspOptions.stop_fraction", "must be in (0, 1]");
  return std::nullopt;
}

GraspSummary grasp(const GraspOptions& o, const ProgressFn& progress) {
  if (auto bad = o.check()) throw *bad;
  sim::CellOptions co;
  co.seed = o.seed;
  co.dof = o.dof;
  co.range = o.range;
  sim::ScenarioCell cell(sim::Scenario::grasp, co);
  const detail::Workspace ws(o.out, "grasp");
  GraspSummary s;
  const std::size_t axes = cell.spec().outputs.size();
  const bool paper = cell.spec().outputs == sim::spec(sim::Scenario::grasp).outputs;
  // the paper's 7×7×7 grid over the whole range, and a denser one near the goal for the local
  // scenario (§6); every variant trains on the same frames. More axes: 7 per axis over the range
  // (6 axes: 4,000 random poses, a grid would be 117,649); no local scenario — its eigenspace,
  // fitted on the ±25% region alone, hardly sees depth (validation RMS of dz 3.4 mm on ±2.5 mm).
  if (paper) {
    s.data = o.quick ? ws.collect(cell, {5, 5, 5}, progress, {{{5, 5, 5}, {0.25}}}, 0, -1)
                     : ws.collect(cell, {}, progress, {{{6, 6, 6}, {0.25}}}, 0, -1);
    s.training_poses = o.quick ? "5x5x5 over the range + 5x5x5 near the goal" : "7x7x7 over the range + 6x6x6 near the goal";
  } else if (axes <= 5) {
    const std::vector<int> grid(axes, o.quick ? 4 : 7);
    s.data = ws.collect(cell, grid, progress, {}, 0, -1);
    s.training_poses = std::string(o.quick ? "4" : "7") + " per axis over the range";
  } else {
    s.data = ws.collect(cell, {}, progress, {}, o.quick ? 500 : 4000, -1);
    s.training_poses = o.quick ? "500 random poses" : "4000 random poses";
  }
  const Dataset data = Dataset::open(s.data);
  // the models state their figures on the check frames collect records beside a grid (collect.hpp)
  const std::optional<Dataset> check =
      data.check_folder().empty() ? std::nullopt : std::optional<Dataset>(Dataset::open(data.check_folder()));
  if (check) s.training_poses += ", " + std::to_string(check->size()) + " check frames";
  const int trials = o.quick ? std::min(o.trials, 3) : o.trials;
  s.training_images = static_cast<int>(data.size());
  s.tolerance = cell.spec().tolerance;
  s.units = cell.spec().units;
  s.outputs = cell.spec().outputs;
  s.range = cell.spec().range;
  s.stop_fraction = o.stop_fraction;
  TrialOptions to;
  to.servo.tolerance = s.tolerance;
  to.servo.stop_fraction = o.stop_fraction;
  struct V {
    std::string name;
    ControllerKind kind;
    std::vector<double> scenarios;
    bool automatic = false;
  };
  const int n = paper ? 5 : axes <= 5 ? 7 : 8;
  const std::vector<int> basis = paper ? std::vector<int>{11, 7, 7, 5, 5}
                                 : n == 7 ? std::vector<int>{11, 7, 7, 5, 5, 3, 3}
                                          : std::vector<int>{9, 7, 5, 5, 5, 3, 3, 3};
  const std::string ev = std::to_string(n) + " EV ";
  std::vector<V> all;
  std::vector<SkillModel> models;
  if (paper) all.push_back({ev + "bspline + local 0.25", ControllerKind::bspline, {0.25}});
  all.push_back({ev + (paper ? "bspline, one model" : "bspline"), ControllerKind::bspline, {}});
  if (paper) {  // #14: n and the basis chosen by validation error (SkillOptions::auto_select)
    all.push_back({"auto bspline + local 0.25", ControllerKind::bspline, {0.25}, true});
    all.push_back({"auto bspline, one model", ControllerKind::bspline, {}, true});
  }
  all.push_back({ev + "knn", ControllerKind::knn, {}});
  all.push_back({ev + "linear", ControllerKind::linear, {}});
  for (std::size_t vi = 0; vi < std::size(all); ++vi) {
    SkillOptions opt;
    opt.eigenspace.components = n;
    opt.controller = all[vi].kind;
    opt.basis = basis;
    opt.scenarios = all[vi].scenarios;
    opt.auto_select = all[vi].automatic;
    if (progress) progress({"grasp: train " + all[vi].name, vi, all.size()});
    SkillModel m = check ? SkillModel::fit(data, *check, opt) : SkillModel::fit(data, opt);
    GraspVariant gv;
    gv.name = all[vi].name;
    gv.model = ws.kept() ? ws.path("grasp_model_" + std::to_string(vi) + ".esk") : "";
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
    models.push_back(std::move(m));
  }
  // after the trials (their starts and frames stay as they were): poses of another seed
  const std::string offgrid = ws.collect_offgrid(cell, o.quick ? 30 : 100, o.seed + 1000, progress);
  const Dataset test = Dataset::open(offgrid);
  s.offgrid_frames = static_cast<int>(test.size());
  for (std::size_t vi = 0; vi < models.size(); ++vi) {
    auto& v = s.variants[vi];
    v.offgrid = models[vi].evaluate(test);
    v.stated_rms = models[vi].fit_summary().validation_rms;
    v.stated_refusal = models[vi].has_eigenspace() ? models[vi].novelty().false_refusal : 0;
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
  std::string axes, rng;
  for (std::size_t i = 0; i < outputs.size(); ++i) {
    axes += (i ? "," : "") + outputs[i];
    std::snprintf(line, sizeof line, "%s±%g", i ? "/" : "", range[static_cast<Eigen::Index>(i)]);
    rng += line;
  }
  std::snprintf(line, sizeof line,
                "Grasp fine-positioning (§4), corrections %s over %s (%s): %d training images (%s), tolerance %s;\n"
                "  the loop stops when the predicted correction is inside %sthe tolerance; false stops = stopped with the true\n"
                "  error outside it; refused = stopped without moving on a frame the novelty tests refused\n",
                axes.c_str(), rng.c_str(), un.c_str(), training_images, training_poses.c_str(), tol.c_str(),
                stop_fraction == 1 ? "" : (std::to_string(stop_fraction).substr(0, 4) + " × ").c_str());
  r += line;
  std::snprintf(line, sizeof line, "  %-26s %45s %45s\n", "controller", "starts within the range", "starts up to 1.5× beyond");
  r += line;
  auto cell = [](const std::vector<TrialSummary>& t) {
    const TrialStats st = stats(t);
    char b[80];
    char steps[16] = "–";
    if (st.successes) std::snprintf(steps, sizeof steps, "%.2f", st.mean_steps);
    std::snprintf(b, sizeof b, "%.0f%% ok, %s steps, %d false stops, %d refused", 100 * st.success_rate(), steps,
                  st.false_stops, st.refused);
    return std::string(b);
  };
  for (const auto& v : variants) {
    std::snprintf(line, sizeof line, "  %-26s %45s %45s\n", v.name.c_str(), cell(v.within).c_str(), cell(v.beyond).c_str());
    r += line;
  }
  if (offgrid_frames == 0) return r;
  std::snprintf(line, sizeof line,
                "  the models' own figures on %d frames at random poses within the range, not trained on: RMS per output\n"
                "  measured (stated: validation), and the share refused as unfamiliar measured (stated)\n",
                offgrid_frames);
  r += line;
  for (const auto& v : variants) {
    std::string cols;
    for (Eigen::Index j = 0; j < v.offgrid.rms.size(); ++j) {
      char b[64];
      if (j < v.stated_rms.size())
        std::snprintf(b, sizeof b, " %s %.3g (%.3g)", outputs[static_cast<std::size_t>(j)].c_str(), v.offgrid.rms[j], v.stated_rms[j]);
      else
        std::snprintf(b, sizeof b, " %s %.3g", outputs[static_cast<std::size_t>(j)].c_str(), v.offgrid.rms[j]);
      cols += b;
    }
    std::snprintf(line, sizeof line, "  %-26s%s; refused %.1f%% (%.1f%%)\n", v.name.c_str(), cols.c_str(), 100 * v.offgrid.unfamiliar_fraction(),
                  100 * v.stated_refusal);
    r += line;
  }
  return r;
}

}  // namespace eigenskill::experiments
