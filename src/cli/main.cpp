// The eigenskill command: sim collect, train, predict, evaluate, inspect, servo, experiment, report.
#include <CLI/CLI.hpp>
#include <filesystem>
#include <fstream>
#include <iostream>

#include "common.hpp"
#include "eigenskill/dataset.hpp"
#include "eigenskill/skill.hpp"
#include "experiments.hpp"
#include "report.hpp"
#include "eigenskill/sim.hpp"
#include "sim_commands.hpp"

namespace es = eigenskill;
using namespace eigenskill::cli;
using nlohmann::json;

namespace {

es::ProgressFn progress_to(Progress& bar) {
  return [&bar](const es::FitProgress& p) { bar.update(p.done, p.total, p.stage); };
}

// ---- train
struct TrainArgs {
  std::string data, out, controller = "bspline", solver = "auto", fit = "lsq", basis, inputs, outputs, roi, filter = "none";
  int components = 5, order = 3, epochs = 2000, knot_passes = 3, neighbours = 4, power_iterations = 7, gha_epochs = 150;
  double rate = 0.5, rate_decay = 0.01, smoothness = 1e-2, c = 1.0, input_weight = 1.0, margin = 0.05, unfamiliar = 2.0;
  bool adapt_knots = false, quantile_knots = false, colour = false, balance = false, streaming = false, batch = false,
       json_out = false;
  std::uint64_t seed = 1;
};

es::SkillOptions skill_options(const TrainArgs& a) {
  es::SkillOptions o;
  o.eigenspace.components = a.components;
  o.eigenspace.solver = es::solver_from_string(a.solver);
  o.eigenspace.seed = a.seed;
  o.eigenspace.power_iterations = a.power_iterations;
  o.eigenspace.gha_epochs = a.gha_epochs;
  o.streaming = a.streaming;
  o.controller = es::controller_from_string(a.controller);
  o.order = a.order;
  if (!a.basis.empty()) o.basis = split_ints(a.basis, "--basis");
  o.quantile_knots = a.quantile_knots;
  o.knot_margin = a.margin;
  o.knn_neighbours = a.neighbours;
  o.unfamiliar_factor = a.unfamiliar;
  o.inputs = split_names(a.inputs);
  o.outputs = split_names(a.outputs);
  if (a.fit != "gd" && a.fit != "lsq") throw UsageError("--fit '" + a.fit + "': use gd or lsq");
  o.training.method = a.fit == "gd" ? es::FitMethod::gd : es::FitMethod::lsq;
  o.training.epochs = a.epochs;
  o.training.rate = a.rate;
  o.training.rate_decay = a.rate_decay;
  o.training.batch = a.batch;
  o.training.smoothness = a.smoothness;
  o.training.adapt_knots = a.adapt_knots;
  o.training.knot_passes = a.knot_passes;
  o.training.seed = a.seed;
  o.preprocess.c = static_cast<float>(a.c);
  o.preprocess.balance = a.balance;
  o.preprocess.images[0].colour = a.colour;
  o.preprocess.images[0].filter = es::image_filter_from_string(a.filter);
  if (!a.roi.empty()) o.preprocess.images[0].roi = es::Roi::parse(a.roi);
  o.preprocess.numeric.weight = static_cast<float>(a.input_weight);
  return o;
}

void add_train_options(CLI::App* s, TrainArgs& a) {
  s->add_option("--components,-n", a.components, "eigenvectors n (0: no PCA, numeric inputs straight to the controller)")
      ->capture_default_str();
  s->add_option("--controller", a.controller, "bspline (the paper's), knn (parametric eigenspace) or linear")
      ->capture_default_str();
  s->add_option("--order", a.order, "order of the B-spline basis functions (3 = quadratic, §4)")->capture_default_str();
  s->add_option("--basis", a.basis, "basis functions per component, e.g. 11,7,7 (default 11,7,7,5,5,3,3,3)");
  s->add_option("--solver", a.solver, "eigenspace solver: auto, exact (Jacobi/covariance), randomized, gha (perceptron)")
      ->capture_default_str();
  s->add_flag("--streaming", a.streaming, "fit the eigenspace from disk batch by batch (data larger than memory)");
  s->add_option("--fit", a.fit, "control vertices by gd (gradient descent, §3.2) or lsq (least squares)")->capture_default_str();
  s->add_flag("--adapt-knots", a.adapt_knots, "move the interior knots to reduce the error (§3.2 step 7)");
  s->add_option("--knot-passes", a.knot_passes, "passes of knot adaptation")->capture_default_str();
  s->add_flag("--quantile-knots", a.quantile_knots, "interior knots at the quantiles of the training projections");
  s->add_option("--epochs", a.epochs, "gradient-descent epochs")->capture_default_str();
  s->add_option("--rate", a.rate, "gradient-descent step η in (0, 2)")->capture_default_str();
  s->add_option("--rate-decay", a.rate_decay, "η_e = η / (1 + decay·e)")->capture_default_str();
  s->add_flag("--batch", a.batch, "full-batch gradient descent instead of per-sample LMS");
  s->add_option("--smoothness", a.smoothness, "least-squares penalty on neighbouring control-vertex differences")
      ->capture_default_str();
  s->add_option("--inputs", a.inputs, "numeric sensor columns fed in beside the images, e.g. fx,fy,fz,tx,ty,tz");
  s->add_option("--outputs", a.outputs, "motion columns to learn (default: the dataset's '# outputs:' line)");
  s->add_option("--input-weight", a.input_weight, "weight of the numeric inputs against the image (§6 fusion)")
      ->capture_default_str();
  s->add_option("--roi", a.roi, "region of interest X,Y,W,H cropped from the image (§5.1)");
  s->add_option("--filter", a.filter, "image representation: none (brightness) or gradient (Sobel)")->capture_default_str();
  s->add_flag("--colour", a.colour, "keep R, G, B as separate inputs (Fig. 13)");
  s->add_flag("--balance", a.balance, "give each modality the same total energy");
  s->add_option("--c", a.c, "energy normalisation constant c (§3.1)")->capture_default_str();
  s->add_option("--knot-margin", a.margin, "knot range = training range widened by this fraction")->capture_default_str();
  s->add_option("--neighbours", a.neighbours, "knn: neighbours")->capture_default_str();
  s->add_option("--unfamiliar-factor", a.unfamiliar, "unfamiliar when the residual exceeds this × the 99th percentile of training")
      ->capture_default_str();
  s->add_option("--power-iterations", a.power_iterations, "randomized/streaming solver: power iterations")->capture_default_str();
  s->add_option("--gha-epochs", a.gha_epochs, "gha solver: epochs")->capture_default_str();
  s->add_option("--seed", a.seed, "seed of the randomized solvers and of gradient descent")->capture_default_str();
}

int run_train(const TrainArgs& a) {
  const es::Dataset data = es::Dataset::open(a.data);
  Progress bar("train");
  const es::SkillModel m = es::SkillModel::fit(data, skill_options(a), progress_to(bar));
  bar.done();
  m.save(a.out);
  json j;
  j["model"] = a.out;
  j["frames"] = data.size();
  j["outputs"] = m.output_columns();
  j["controller"] = es::to_string(m.controller().kind());
  if (m.has_eigenspace()) {
    j["solver"] = m.eigenspace().solver();
    j["components"] = m.eigenspace().components();
    j["explained_variance"] = to_json(m.eigenspace().explained_variance_ratio());
    j["pattern_size"] = m.eigenspace().dim();
  }
  const es::EvaluationReport r = m.evaluate(data);
  j["training_rms"] = to_json(r.rms);
  if (a.json_out) {
    fmt::print("{}\n", j.dump(2));
  } else {
    fmt::print("trained {} on {} frames → {}\n", es::to_string(m.controller().kind()), data.size(), a.out);
    if (m.has_eigenspace())
      fmt::print("  eigenspace: {} of {} values, solver {}, explained variance {:.1f}%\n", m.eigenspace().components(),
                 m.eigenspace().dim(), m.eigenspace().solver(), 100 * m.eigenspace().explained_variance_ratio().sum());
    for (std::size_t i = 0; i < r.outputs.size(); ++i)
      fmt::print("  training RMS {:<6} {:.4g}\n", r.outputs[i], r.rms[static_cast<Eigen::Index>(i)]);
  }
  return 0;
}

// ---- predict
int run_predict(const std::string& model, const std::vector<std::string>& images, const std::string& values, bool js) {
  const es::SkillModel m = es::SkillModel::load(model);
  es::Prediction p = m.make_prediction();
  const auto nimg = m.image_columns().size();
  if (nimg == 0 && images.empty() && values.empty()) throw UsageError("predict: give --values for a numeric model");
  if (nimg > 0 && (images.empty() || images.size() % nimg))
    throw UsageError("predict: the model takes " + std::to_string(nimg) + " image(s) per frame; got " +
                     std::to_string(images.size()));
  const std::vector<double> vals = split_numbers(values, "--values");
  json out = json::array();
  const std::size_t frames = nimg ? images.size() / nimg : 1;
  for (std::size_t f = 0; f < frames; ++f) {
    es::Frame frame;
    for (std::size_t i = 0; i < nimg; ++i) frame.images.push_back(es::read_image(images[f * nimg + i]));
    frame.values = vals;
    const auto s = m.predict(frame, p);
    json j;
    if (nimg) j["image"] = images[f * nimg];
    j["status"] = es::to_string(s);
    if (s == es::PredictStatus::bad_input) j["reason"] = es::to_string(p.pattern);
    for (std::size_t o = 0; o < m.output_columns().size(); ++o) j["action"][m.output_columns()[o]] = p.action[static_cast<Eigen::Index>(o)];
    j["components"] = to_json(p.components);
    if (m.has_eigenspace()) {
      j["residual"] = p.residual;
      j["unfamiliar_threshold"] = m.unfamiliar_threshold();
    }
    j["outside_knot_range"] = p.outside_mask != 0;
    out.push_back(j);
  }
  if (js) {
    fmt::print("{}\n", out.dump(2));
  } else {
    for (const auto& j : out) {
      fmt::print("{}{}:", j.contains("image") ? j["image"].get<std::string>() : "values", "");
      if (j["status"] != "bad_input")
        for (auto& [k, v] : j["action"].items()) fmt::print(" {}={:.4g}", k, v.get<double>());
      fmt::print("  [{}", j["status"].get<std::string>());
      if (j.contains("reason")) fmt::print(": {}", j["reason"].get<std::string>());
      if (j.contains("residual")) fmt::print(", residual {:.3g} of {:.3g}", j["residual"].get<double>(), j["unfamiliar_threshold"].get<double>());
      fmt::print("]\n");
    }
  }
  return 0;
}

// ---- evaluate
int run_evaluate(const std::string& model, const std::string& data_path, bool js) {
  const es::SkillModel m = es::SkillModel::load(model);
  const es::Dataset data = es::Dataset::open(data_path);
  Progress bar("evaluate");
  const es::EvaluationReport r = m.evaluate(data, progress_to(bar));
  bar.done();
  json j;
  j["frames"] = r.frames;
  for (std::size_t i = 0; i < r.outputs.size(); ++i)
    j["outputs"][r.outputs[i]] = {{"rms", r.rms[static_cast<Eigen::Index>(i)]}, {"max", r.max_error[static_cast<Eigen::Index>(i)]}};
  j["unfamiliar_fraction"] = r.frames ? static_cast<double>(r.unfamiliar) / r.frames : 0.0;
  j["outside_fraction"] = r.frames ? static_cast<double>(r.outside) / r.frames : 0.0;
  j["bad_frames"] = r.bad;
  if (js) {
    fmt::print("{}\n", j.dump(2));
  } else {
    fmt::print("{} frames of {}\n", r.frames, data_path);
    fmt::print("  {:<8} {:>10} {:>10}\n", "output", "RMS", "max");
    for (std::size_t i = 0; i < r.outputs.size(); ++i)
      fmt::print("  {:<8} {:>10.4g} {:>10.4g}\n", r.outputs[i], r.rms[static_cast<Eigen::Index>(i)],
                 r.max_error[static_cast<Eigen::Index>(i)]);
    fmt::print("  unfamiliar {:.1f}%, outside the knot range {:.1f}%, bad frames {}\n",
               100 * j["unfamiliar_fraction"].get<double>(), 100 * j["outside_fraction"].get<double>(), r.bad);
  }
  return 0;
}

// ---- inspect
int run_inspect(const std::string& model, bool rules, long max_rules, bool js) {
  const es::SkillModel m = es::SkillModel::load(model);
  json j;
  j["controller"] = es::to_string(m.controller().kind());
  j["outputs"] = m.output_columns();
  j["inputs"] = m.input_columns();
  j["images"] = m.image_columns();
  j["fingerprint"] = fmt::format("{:016x}", m.data_fingerprint());
  if (m.has_eigenspace()) {
    const auto& e = m.eigenspace();
    j["eigenspace"] = {{"components", e.components()}, {"dim", e.dim()}, {"samples", e.samples()},
                       {"solver", e.solver()}, {"eigenvalues", to_json(e.eigenvalues().cast<double>())},
                       {"explained_variance_ratio", to_json(e.explained_variance_ratio())},
                       {"unfamiliar_threshold", m.unfamiliar_threshold()}};
  }
  std::vector<std::string> in_names;
  for (int i = 0; i < m.controller().inputs(); ++i)
    in_names.push_back(m.has_eigenspace() ? "p" + std::to_string(i + 1) : m.input_columns()[static_cast<std::size_t>(i)]);
  if (const auto* b = m.bspline()) {
    std::string grid;
    json knots = json::array();
    for (const auto& k : b->knots()) {
      grid += (grid.empty() ? "" : "x") + std::to_string(k.count());
      knots.push_back({{"order", k.order()}, {"knots", k.knots()}});
    }
    j["grid"] = grid;
    j["rules"] = b->rules();
    j["knots"] = knots;
    if (rules) j["rule_text"] = b->rules_text(in_names, m.output_columns(), max_rules);
  }
  if (js) {
    fmt::print("{}\n", j.dump(2));
    return 0;
  }
  fmt::print("model {}: {} controller, outputs {}\n", model, j["controller"].get<std::string>(), fmt::join(m.output_columns(), ","));
  if (m.has_eigenspace()) {
    const auto& e = m.eigenspace();
    fmt::print("eigenspace: {} eigenvectors of {} values from {} patterns (solver {})\n", e.components(), e.dim(),
               e.samples(), e.solver());
    const auto r = e.explained_variance_ratio();
    double cum = 0;
    for (Eigen::Index i = 0; i < e.components(); ++i) {
      cum += r[i];
      fmt::print("  a{:<2} eigenvalue {:>11.5g}  explained {:>5.1f}%  cumulative {:>5.1f}%\n", i + 1, e.eigenvalues()[i],
                 100 * r[i], 100 * cum);
    }
    fmt::print("unfamiliar when the residual exceeds {:.4g}\n", m.unfamiliar_threshold());
  }
  if (const auto* b = m.bspline()) {
    fmt::print("B-spline grid {} = {} rules\n", j["grid"].get<std::string>(), b->rules());
    for (std::size_t i = 0; i < b->knots().size(); ++i) {
      const auto& k = b->knots()[i];
      fmt::print("  {} order {} knots [{:.4g}]\n", in_names[i], k.order(), fmt::join(k.knots(), ", "));
    }
    if (rules) fmt::print("{}", b->rules_text(in_names, m.output_columns(), max_rules));
  }
  fmt::print("{}", m.training_report());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"eigenskill — learn a sensor-based manipulation skill without hand-eye calibration:\n"
               "PCA of raw sensor patterns + an adaptive B-spline fuzzy controller."};
  app.set_version_flag("--version", std::string("eigenskill ") + EIGENSKILL_VERSION);
  app.add_flag("--quiet,-q", quiet(), "no progress bars or informational lines");
  app.require_subcommand(1);
  app.fallthrough();  // --quiet also after the subcommand
  bool js = false;

  // sim
  auto* sim = app.add_subcommand("sim", "the simulated robot cell (MuJoCo, offscreen)");
  sim->require_subcommand(1);
  auto* collect = sim->add_subcommand("collect", "record a training dataset by systematic perturbation around the goal (§4.2)");
  std::string scenario = "grasp", out, grid, scene, camera, body, force_sensor, torque_sensor;
  int samples = 0;
  double range_scale = 1, noise = 0, light = 0, turn = 20;
  bool no_ft = false, rgb = false;
  std::uint64_t seed = 1;
  auto add_cell = [&](CLI::App* s) {
    s->add_option("--scenario", scenario, "grasp (§4) or hole (§5)")->capture_default_str();
    s->add_option("--scene", scene, "your own MJCF scene instead of the built-in one");
    s->add_option("--camera", camera, "camera name in the scene (default handcam)");
    s->add_option("--body", body, "mocap body the robot moves (default: the scenario's gripper)");
    s->add_option("--force-sensor", force_sensor, "force sensor name in the scene (default wrist_force)");
    s->add_option("--torque-sensor", torque_sensor, "torque sensor name in the scene (default wrist_torque)");
    s->add_option("--noise", noise, "camera noise: Gaussian σ in gray levels")->capture_default_str();
    s->add_option("--light-jitter", light, "relative random change of the lights per frame")->capture_default_str();
    s->add_option("--screw-turn", turn, "hole: the screw head turns at random within ±this many degrees")->capture_default_str();
    s->add_flag("--rgb", rgb, "colour images instead of gray");
    s->add_option("--seed", seed, "seed of noise and random displacements")->capture_default_str();
  };
  add_cell(collect);
  collect->add_option("--out", out, "dataset folder to write")->required();
  collect->add_option("--grid", grid, "points per axis, e.g. 7,7,7 (grasp: x,y,θ) or 20,20 (hole: x,y)");
  collect->add_option("--samples", samples, "random displacements instead of the grid");
  collect->add_option("--range-scale", range_scale, "scale of the displacement range (grasp ±15 mm, ±20°; hole ±4 mm)")
      ->capture_default_str();
  collect->add_flag("--no-ft", no_ft, "do not record the wrist force/torque columns");
  auto make_cell = [&]() {
    es::sim::CellOptions co;
    co.scene = scene;
    co.camera = camera;
    co.body = body;
    co.force_sensor = force_sensor;
    co.torque_sensor = torque_sensor;
    co.camera_noise = noise;
    co.light_jitter = light;
    co.screw_turn = turn;
    co.gray = !rgb;
    co.seed = seed;
    return std::make_unique<es::sim::ScenarioCell>(es::sim::scenario_from_string(scenario), co);
  };
  collect->callback([&] {
    auto cell = make_cell();
    es::sim::CollectOptions co;
    if (!grid.empty()) co.grid = split_ints(grid, "--grid");
    co.samples = samples;
    co.range_scale = range_scale;
    co.with_ft = !no_ft;
    co.seed = seed;
    Progress bar("collect");
    const auto n = es::sim::collect(*cell, co, out, [&](std::size_t d, std::size_t t) { bar.update(d, t); });
    bar.done();
    fmt::print("collected {} frames ({}) → {}\n", n, scenario, out);
  });
  auto* view = sim->add_subcommand("view", "render one hand-camera frame at a displacement");
  std::string displacement;
  add_cell(view);
  view->add_option("--out", out, "PNG file to write")->required();
  view->add_option("--displacement", displacement, "displacement from the goal, e.g. 5,0,10 (mm, mm, deg)");
  view->callback([&] {
    auto cell = make_cell();
    Eigen::VectorXd d = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(cell->spec().outputs.size()));
    const auto v = split_numbers(displacement, "--displacement");
    if (!v.empty() && v.size() != static_cast<std::size_t>(d.size()))
      throw UsageError("--displacement needs " + std::to_string(d.size()) + " values");
    for (std::size_t i = 0; i < v.size(); ++i) d[static_cast<Eigen::Index>(i)] = v[i];
    cell->set_displacement(d);
    const es::Frame f = cell->sense();
    es::write_image(out, f.images[0]);
    fmt::print("{} ({}x{}), wrist F/T [{:.3f}]\n", out, f.images[0].width, f.images[0].height, fmt::join(f.values, ", "));
  });

  // train
  TrainArgs ta;
  auto* train = app.add_subcommand("train", "fit the cascade preprocess → eigenspace → controller on a dataset");
  train->add_option("--data", ta.data, "dataset folder (labels.csv + images) or a numeric CSV file")->required();
  train->add_option("--out", ta.out, "model file to write")->required();
  add_train_options(train, ta);
  train->add_flag("--json", ta.json_out, "print the summary as JSON");
  train->callback([&] { run_train(ta); });

  // predict
  std::string model, values;
  std::vector<std::string> images;
  auto* predict = app.add_subcommand("predict", "motion correction for each image, with diagnostics");
  predict->add_option("--model", model, "model file")->required();
  predict->add_option("images", images, "image files (one frame each)");
  predict->add_option("--values", values, "numeric inputs of the frame (numeric models, or sensor inputs)");
  predict->add_flag("--json", js, "JSON output");
  predict->callback([&] { run_predict(model, images, values, js); });

  // evaluate
  std::string data;
  auto* evaluate = app.add_subcommand("evaluate", "held-out RMS and max error per output");
  evaluate->add_option("--model", model, "model file")->required();
  evaluate->add_option("--data", data, "dataset folder or CSV file")->required();
  evaluate->add_flag("--json", js, "JSON output");
  evaluate->callback([&] { run_evaluate(model, data, js); });

  // inspect
  bool rules = false;
  long max_rules = 50;
  auto* inspect = app.add_subcommand("inspect", "eigenvalues, explained variance, grid, knots and fuzzy rules");
  inspect->add_option("--model", model, "model file")->required();
  inspect->add_flag("--rules", rules, "print the fuzzy rules (IF p1 IS X1_i AND … THEN …)");
  inspect->add_option("--max-rules", max_rules, "at most this many rules (-1: all)")->capture_default_str();
  inspect->add_flag("--json", js, "JSON output");
  inspect->callback([&] { run_inspect(model, rules, max_rules, js); });

  // servo
  ServoArgs sa;
  auto* servo = app.add_subcommand("servo", "closed loop in the simulated cell: sense → predict → move until the pose is right");
  servo->add_option("--model", sa.model, "model file")->required();
  servo->add_option("--scenario", sa.scenario, "grasp or hole")->capture_default_str();
  servo->add_option("--trials", sa.trials, "random start displacements")->capture_default_str();
  servo->add_option("--start", sa.start, "one start displacement instead, e.g. 3,-2 (mm)");
  servo->add_option("--range-scale", sa.range_scale, "random starts within this × the training range")->capture_default_str();
  servo->add_option("--tolerance", sa.tolerance, "success tolerance per output (default grasp 0.5 mm,0.5 mm,0.5°; hole 0.3 mm,0.3 mm)");
  servo->add_option("--max-steps", sa.max_steps, "step limit")->capture_default_str();
  servo->add_option("--trace", sa.trace, "folder for per-trial traces (CSV + image strips, Fig. 12)");
  servo->add_option("--seed", sa.seed, "seed of start poses and noise")->capture_default_str();
  servo->add_option("--noise", sa.noise, "camera noise σ")->capture_default_str();
  servo->add_option("--actuation-noise", sa.actuation_noise, "relative error of each executed move")->capture_default_str();
  servo->add_flag("--json", js, "JSON output");
  servo->callback([&] { run_servo_command(sa, js); });

  // experiment
  std::string which, exp_out;
  Fig3Options f3;
  Table1Options t1;
  GraspOptions gr;
  bool quick = false;
  auto* exp = app.add_subcommand("experiment", "the paper's experiments end to end: fig3, table1, grasp");
  exp->add_option("name", which, "fig3, table1 or grasp")->required()->check(CLI::IsMember({"fig3", "table1", "grasp"}));
  exp->add_flag("--json", js, "JSON output");
  exp->add_option("--out", exp_out, "folder for the results (JSON, CSV, datasets, models)");
  exp->add_option("--basis", f3.basis, "fig3: basis functions")->capture_default_str();
  exp->add_option("--epochs", f3.epochs, "fig3: gradient-descent epochs")->capture_default_str();
  exp->add_flag("--batch", f3.batch, "fig3: batch gradient descent instead of online LMS");
  exp->add_option("--trials", t1.trials, "table1/grasp: trials per start direction")->capture_default_str();
  exp->add_option("--seed", t1.seed, "table1/grasp: seed")->capture_default_str();
  exp->add_flag("--quick", quick, "table1/grasp: smaller training grids and fewer trials");
  exp->callback([&] {
    json j;
    if (which == "fig3") {
      f3.out = exp_out;
      j = experiment_fig3(f3);
      if (!js) print_fig3(j);
    } else if (which == "table1") {
      t1.out = exp_out;
      t1.quick = quick;
      j = experiment_table1(t1);
      if (!js) print_table1(j);
    } else {
      gr.out = exp_out;
      gr.quick = quick;
      gr.trials = t1.trials;
      gr.seed = t1.seed;
      j = experiment_grasp(gr);
      if (!js) print_grasp(j);
    }
    if (js) fmt::print("{}\n", j.dump(2));
  });

  // report
  ReportArgs ra;
  auto* report = app.add_subcommand("report", "figures like the paper's and an index.html");
  report->add_option("--out", ra.out, "report folder")->required();
  report->add_option("--model", ra.models, "model file(s) (eigenspace, projections, control surface)");
  report->add_option("--experiments", ra.experiments, "folder(s) written by 'experiment … --out'");
  report->callback([&] { run_report(ra); });

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "eigenskill: " << e.what() << " (see --help)\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << "eigenskill: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
