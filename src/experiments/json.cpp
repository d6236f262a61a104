// The experiments' results as JSON: what `eigenskill experiment --json` prints and what
// `eigenskill report` reads back from an experiment folder.
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "eigenskill/experiments.hpp"
#include "../util/json_text.hpp"

namespace eigenskill::experiments {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {
json vec(const Eigen::VectorXd& v) { return std::vector<double>(v.data(), v.data() + v.size()); }
json curve(const CurveError& e) { return {{"rms", e.rms}, {"max", e.max}}; }
json nan_is_null(double v) { return std::isnan(v) ? json(nullptr) : json(v); }

json trial(const TrialSummary& t) { return json::parse(eigenskill::to_json(t)); }

json group(const std::vector<TrialSummary>& trials) {
  const TrialStats st = stats(trials);
  double err = 0;
  json runs = json::array();
  for (const auto& t : trials) {
    runs.push_back(trial(t));
    if (t.servo.true_error.size()) err += t.servo.true_error.norm();
  }
  return {{"trials", st.trials},        {"success_rate", st.success_rate()},
          {"mean_steps", st.mean_steps}, {"converged", st.converged},
          {"false_stops", st.false_stops}, {"refused", st.refused}, {"mean_final_error", trials.empty() ? 0.0 : err / trials.size()},
          {"runs", runs}};
}

void save(const json& j, const std::string& folder, const std::string& file) {
  std::error_code ec;
  fs::create_directories(folder, ec);
  std::ofstream out(fs::path(folder) / file);
  out << util::json_text(j, 2) << "\n";
  if (!out) throw Error("experiment: cannot write " + (fs::path(folder) / file).string());
}

json fig3_json(const Fig3Summary& s) {
  json sweep = json::array();
  for (const auto& r : s.sweep)
    sweep.push_back({{"basis", r.basis}, {"lsq_uniform_rms", r.lsq_uniform_rms}, {"lsq_adapted_rms", r.lsq_adapted_rms},
                     {"gain", r.gain()}});
  json c = curve(s.gd_uniform), d = curve(s.gd_adapted);
  c["train_rms"] = s.gd_uniform_train_rms;
  d["train_rms"] = s.gd_adapted_train_rms;
  d["knots_moved"] = s.knots_moved;
  return {{"experiment", "fig3"},
          {"basis", s.options.basis},
          {"order", 3},
          {"epochs", s.options.epochs},
          {"gradient_descent", s.options.batch ? "batch" : "online LMS, annealed step"},
          {"reference_scipy_n11",
           {{"lsq_uniform_rms", kFig3Reference.lsq_uniform_rms},
            {"lsq_free_knots_rms", kFig3Reference.free_knots_rms},
            {"zero_rms", kFig3Reference.zero_rms}}},
          {"b_zero", curve(s.zero)},
          {"c_gd", c},
          {"d_gd_adapt", d},
          {"lsq_uniform", curve(s.lsq_uniform)},
          {"lsq_final_knots", curve(s.lsq_adapted)},
          {"knots_uniform", s.knots_uniform},
          {"knots_adapted", s.knots_adapted},
          {"sweep", sweep}};
}

json table1_json(const Table1Summary& s) {
  json variants = json::array();
  for (const auto& v : s.variants) {
    json cells = json::array();
    std::vector<TrialSummary> every;
    for (const auto& c : v.cells) {
      json g = group(c.trials);
      g["direction"] = c.direction;
      cells.push_back(g);
      every.insert(every.end(), c.trials.begin(), c.trials.end());
    }
    json all = group(every);
    all.erase("runs");
    variants.push_back({{"name", v.name}, {"model", v.model}, {"explained_variance", v.explained_variance},
                        {"cells", cells}, {"all", all}});
  }
  json paper = json::array();
  for (const auto& p : kPaperTable1)
    paper.push_back({{"direction", p.direction},
                     {"steps", {nan_is_null(p.steps[0]), nan_is_null(p.steps[1]), nan_is_null(p.steps[2])}}});
  return {{"experiment", "table1"},
          {"data", s.data},
          {"training_images", s.training_images},
          {"start_displacement_mm", s.start_displacement},
          {"trials_per_direction", s.trials_per_direction},
          {"tolerance_mm", vec(s.tolerance)},
          {"directions", s.directions},
          {"variants", variants},
          {"paper", paper},
          {"paper_columns", {"3 EV", "5 EV", "7 EV"}},
          {"fig12_trace", s.fig12_trace}};
}

json grasp_json(const GraspSummary& s) {
  json variants = json::array();
  for (const auto& v : s.variants)
    variants.push_back({{"name", v.name}, {"model", v.model}, {"within_range", group(v.within)},
                        {"beyond_range_1_5x", group(v.beyond)},
                        {"offgrid", {{"frames", v.offgrid.frames}, {"rms", vec(v.offgrid.rms)}, {"stated_rms", vec(v.stated_rms)},
                                     {"refused", v.offgrid.unfamiliar_fraction()},
                                     {"stated_refused", v.stated_refusal}}}});
  return {{"experiment", "grasp"},  {"data", s.data},         {"training_images", s.training_images},
          {"training_poses", s.training_poses}, {"outputs", s.outputs}, {"range", vec(s.range)},
          {"stop_fraction", s.stop_fraction},
          {"tolerance", vec(s.tolerance)}, {"units", s.units}, {"variants", variants},
          {"trace", s.trace}};
}

json dof_json(const DofSummary& s) {
  json cases = json::array();
  for (const auto& c : s.cases)
    cases.push_back({{"outputs", c.outputs},
                     {"units", c.units},
                     {"range", vec(c.range)},
                     {"tolerance", vec(c.tolerance)},
                     {"design", c.design},
                     {"training_images", c.training_images},
                     {"check_frames", c.check_frames},
                     {"validation_source", c.validation_source},
                     {"offgrid", {{"frames", c.offgrid.frames}, {"rms", vec(c.offgrid.rms)}, {"stated_rms", vec(c.stated_rms)},
                                  {"refused", c.offgrid.unfamiliar_fraction()}, {"stated_refused", c.stated_refusal}}},
                     {"servo", group(c.trials)}});
  return {{"experiment", "dof"}, {"offgrid_frames", s.offgrid_frames}, {"start_fraction", s.start_fraction}, {"cases", cases}};
}

json novelty_json(const NoveltySummary& s) {
  json classes = json::array();
  for (const auto& c : s.classes) {
    json curve = json::array();
    for (double sc : s.scales) curve.push_back(c.refusal_rate(sc));
    json scores = json::array();
    for (double v : c.score) scores.push_back(std::isfinite(v) ? json(v) : json(nullptr));  // null: bad input
    classes.push_back({{"name", c.name},
                       {"description", c.description},
                       {"genuine", c.genuine},
                       {"frames", c.score.size()},
                       {"refusal_rate", c.refusal_rate()},
                       {"by_residual", c.by_residual},
                       {"by_distance", c.by_distance},
                       {"refusal_curve", curve},
                       {"scores", scores}});
  }
  return {{"experiment", "novelty"},
          {"scenario", s.scenario},
          {"model", s.model},
          {"training_images", s.training_images},
          {"novelty", json::parse(to_json(s.novelty))},
          {"classes", classes},
          {"scales", s.scales},
          {"servo", {{"runs", s.servo_runs}, {"moved", s.servo_moved}, {"moved_on_refused", s.servo_moved_on_refused}}},
          {"flipped_accepted",
           {{"frames", s.flipped_accepted},
            {"error_from_true_pose", s.flipped_error},
            {"error_from_mirrored_pose", s.flipped_mirrored_error}}}};
}
}  // namespace

std::string to_json(const Fig3Summary& s) { return util::json_text(fig3_json(s), 2); }
std::string to_json(const Table1Summary& s) { return util::json_text(table1_json(s), 2); }
std::string to_json(const GraspSummary& s) { return util::json_text(grasp_json(s), 2); }
std::string to_json(const NoveltySummary& s) { return util::json_text(novelty_json(s), 2); }
std::string to_json(const DofSummary& s) { return util::json_text(dof_json(s), 2); }
void write(const Fig3Summary& s, const std::string& folder) {
  save(fig3_json(s), folder, "fig3.json");
  std::ofstream csv(fs::path(folder) / "fig3.csv");
  csv << "x,true,b_zero,c_gd,d_gd_adapt\n";
  csv.precision(10);
  for (Eigen::Index i = 0; i < s.curves.rows(); ++i)
    csv << s.curves(i, 0) << "," << s.curves(i, 1) << "," << s.curves(i, 2) << "," << s.curves(i, 3) << ","
        << s.curves(i, 4) << "\n";
  if (!csv) throw Error("experiment fig3: cannot write " + (fs::path(folder) / "fig3.csv").string());
}
void write(const Table1Summary& s, const std::string& folder) { save(table1_json(s), folder, "table1.json"); }
void write(const GraspSummary& s, const std::string& folder) { save(grasp_json(s), folder, "grasp.json"); }
void write(const NoveltySummary& s, const std::string& folder) { save(novelty_json(s), folder, "novelty.json"); }
void write(const DofSummary& s, const std::string& folder) { save(dof_json(s), folder, "dof.json"); }

}  // namespace eigenskill::experiments
