// Closed-loop runs in the simulated cell: `servo`, `experiment table1` (§5.4) and `experiment grasp` (§4).
#include "sim_commands.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>

#include "common.hpp"
#include "experiments.hpp"

namespace eigenskill::cli {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {
// Side-by-side strip of the frames the loop saw (Fig. 12).
void write_strip(const std::string& path, const std::vector<ServoStep>& trace) {
  if (trace.empty() || trace[0].frame.images.empty()) return;
  const Image8& f0 = trace[0].frame.images[0];
  Image8 strip(static_cast<int>(f0.width * trace.size() + 2 * (trace.size() - 1)), f0.height, f0.channels, 255);
  for (std::size_t i = 0; i < trace.size(); ++i) {
    const Image8& f = trace[i].frame.images[0];
    for (int y = 0; y < f.height; ++y)
      for (int x = 0; x < f.width; ++x)
        for (int c = 0; c < f.channels; ++c) strip.at(static_cast<int>(i) * (f.width + 2) + x, y, c) = f.at(x, y, c);
  }
  write_image(path, strip);
}

Eigen::VectorXd parse_vector(const std::string& s, Eigen::Index n, const std::string& what) {
  const auto v = split_numbers(s, what);
  if (static_cast<Eigen::Index>(v.size()) != n)
    throw UsageError(what + " needs " + std::to_string(n) + " values, got " + std::to_string(v.size()));
  return Eigen::Map<const Eigen::VectorXd>(v.data(), n);
}

void check_model_fits(const SkillModel& m, const sim::ScenarioSpec& sp, const std::string& scenario) {
  if (m.output_columns() != sp.outputs)
    throw UsageError("servo: the model's outputs (" + fmt::format("{}", fmt::join(m.output_columns(), ",")) +
                     ") are not the " + scenario + " scenario's (" + fmt::format("{}", fmt::join(sp.outputs, ",")) +
                     "); train on a dataset collected with --scenario " + scenario);
}

Eigen::VectorXd random_start(const Eigen::VectorXd& range, const Eigen::VectorXd& tol, std::mt19937_64& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::VectorXd d(range.size());
  do {
    for (Eigen::Index i = 0; i < d.size(); ++i) d[i] = range[i] * u(rng);
  } while ((d.cwiseAbs().array() <= tol.array()).all());
  return d;
}
}  // namespace

json servo_trial(const SkillModel& m, sim::ScenarioCell& cell, const Eigen::VectorXd& start, const ServoOptions& so,
                 const std::string& trace_prefix) {
  cell.set_displacement(start);
  json t;
  t["start"] = to_json(start);
  if (cell.scenario() == sim::Scenario::hole) t["contact_force"] = cell.establish_contact();
  ServoOptions o = so;
  o.keep_frames = !trace_prefix.empty();
  const ServoResult r = run_servo(m, cell, o);
  t["outcome"] = to_string(r.outcome);
  t["steps"] = r.steps;
  t["final_error"] = to_json(r.final_error);
  bool ok = r.success();
  if (cell.scenario() == sim::Scenario::hole && ok) {
    t["screw_in_hole"] = cell.screw_in_hole();  // §5.4: force/torque verifies the insertion
    ok = t["screw_in_hole"].get<bool>();
    if (!ok) t["outcome"] = "not_inserted";
  }
  t["success"] = ok;
  if (!trace_prefix.empty()) {
    std::ofstream csv(trace_prefix + ".csv");
    csv << "step,status,residual";
    for (const auto& n : m.output_columns()) csv << ",error_" << n;
    for (const auto& n : m.output_columns()) csv << ",action_" << n;
    csv << "\n";
    for (std::size_t i = 0; i < r.trace.size(); ++i) {
      const auto& s = r.trace[i];
      csv << i << "," << to_string(s.status) << "," << s.residual;
      for (Eigen::Index k = 0; k < s.pose_error.size(); ++k) csv << "," << s.pose_error[k];
      for (Eigen::Index k = 0; k < s.action.size(); ++k) csv << "," << s.action[k];
      csv << "\n";
    }
    csv << r.trace.size() << ",final,0";
    for (Eigen::Index k = 0; k < r.final_error.size(); ++k) csv << "," << r.final_error[k];
    for (Eigen::Index k = 0; k < r.final_error.size(); ++k) csv << ",0";
    csv << "\n";
    write_strip(trace_prefix + "_strip.png", r.trace);
    t["trace"] = trace_prefix + ".csv";
  }
  return t;
}

int run_servo_command(const ServoArgs& a, bool json_out) {
  const SkillModel m = SkillModel::load(a.model);
  sim::CellOptions co;
  co.camera_noise = a.noise;
  co.actuation_noise = a.actuation_noise;
  co.seed = a.seed;
  const auto scenario = sim::scenario_from_string(a.scenario);
  sim::ScenarioCell cell(scenario, co);
  check_model_fits(m, cell.spec(), a.scenario);
  if (a.trials < 1 || a.max_steps < 1) throw UsageError("servo: --trials and --max-steps must be >= 1");
  ServoOptions so;
  so.max_steps = a.max_steps;
  so.tolerance = a.tolerance.empty() ? cell.spec().tolerance : parse_vector(a.tolerance, cell.spec().tolerance.size(), "--tolerance");
  std::mt19937_64 rng(a.seed);
  if (!a.trace.empty()) fs::create_directories(a.trace);
  json trials = json::array();
  const int n = a.start.empty() ? a.trials : 1;
  Progress bar("servo");
  for (int i = 0; i < n; ++i) {
    const Eigen::VectorXd start = a.start.empty() ? random_start(cell.spec().range * a.range_scale, so.tolerance, rng)
                                                  : parse_vector(a.start, cell.spec().range.size(), "--start");
    trials.push_back(servo_trial(m, cell, start, so, a.trace.empty() ? "" : (fs::path(a.trace) / fmt::format("trial_{:03d}", i)).string()));
    bar.update(static_cast<std::size_t>(i + 1), static_cast<std::size_t>(n));
  }
  bar.done();
  int ok = 0;
  double steps = 0;
  for (const auto& t : trials)
    if (t["success"].get<bool>()) ++ok, steps += t["steps"].get<int>();
  json j{{"scenario", a.scenario}, {"model", a.model}, {"tolerance", to_json(so.tolerance)}, {"trials", trials},
         {"success_rate", static_cast<double>(ok) / n}, {"mean_steps_successful", ok ? steps / ok : 0.0}};
  if (json_out) {
    fmt::print("{}\n", j.dump(2));
    return 0;
  }
  const auto& sp = cell.spec();
  fmt::print("servo {} with {}: tolerance {} {}\n", a.scenario, a.model, fmt::join(std::vector<double>(so.tolerance.data(), so.tolerance.data() + so.tolerance.size()), "/"),
             fmt::join(sp.units, "/"));
  fmt::print("  {:>5} {:>28} {:>6} {:>28} {}\n", "trial", "start", "steps", "final error", "outcome");
  for (std::size_t i = 0; i < trials.size(); ++i) {
    const auto& t = trials[i];
    fmt::print("  {:>5} {:>28} {:>6} {:>28} {}\n", i, fmt::format("{:.2f}", fmt::join(t["start"].get<std::vector<double>>(), ", ")),
               t["steps"].get<int>(), fmt::format("{:.2f}", fmt::join(t["final_error"].get<std::vector<double>>(), ", ")),
               t["outcome"].get<std::string>());
  }
  fmt::print("  success {}/{}, mean correction steps {:.2f}\n", ok, n, j["mean_steps_successful"].get<double>());
  return 0;
}

// ---- Table 1
namespace {
struct Row {
  std::string name;
  Eigen::Vector2d direction;  // unit vector: x right, y above (away from the camera, up in the image)
};
const std::vector<Row> kDirections = {
    {"above", {0, 1}},       {"above right", {M_SQRT1_2, M_SQRT1_2}}, {"right", {1, 0}},
    {"below right", {M_SQRT1_2, -M_SQRT1_2}}, {"below", {0, -1}},     {"below left", {-M_SQRT1_2, -M_SQRT1_2}},
    {"to the left", {-1, 0}}, {"above left", {-M_SQRT1_2, M_SQRT1_2}}};

struct Variant {
  std::string name;
  SkillOptions options;
};

SkillOptions hole_options(int n, std::vector<int> basis, ControllerKind kind = ControllerKind::bspline) {
  SkillOptions o;
  o.eigenspace.components = n;
  o.basis = std::move(basis);
  o.controller = kind;
  o.outputs = {"dx", "dy"};
  return o;
}
}  // namespace

namespace {
// An experiment's output folder (a temp folder when none is given) and its training data,
// recorded in `cell` on `grid` (empty: the scenario's grid) with a progress bar.
std::string experiment_data(sim::ScenarioCell& cell, std::string& out, const std::string& name,
                            std::vector<int> grid) {
  if (out.empty()) out = (fs::temp_directory_path() / ("eigenskill_" + name)).string();
  fs::create_directories(out);
  const std::string data_dir = (fs::path(out) / (to_string(cell.scenario()) + "_data")).string();
  Progress bar(name + ": collect");
  sim::CollectOptions c;
  c.grid = std::move(grid);
  sim::collect(cell, c, data_dir, [&](std::size_t d, std::size_t t) { bar.update(d, t); });
  return data_dir;
}
}  // namespace

json experiment_table1(const Table1Options& o) {
  sim::CellOptions co;
  co.seed = o.seed;
  sim::ScenarioCell cell(sim::Scenario::hole, co);
  const int g = o.quick ? 12 : o.train_grid;
  const int trials = o.quick ? std::min(o.trials, 2) : o.trials;
  std::string out = o.out;
  const std::string data_dir = experiment_data(cell, out, "table1", {g, g});
  info("table1: {} training images ({}x{} grid over ±4 mm) in {}\n", g * g, g, g, data_dir);
  const Dataset data = Dataset::open(data_dir);
  // The paper lists eight factors for seven eigenvectors (11×5×7×7×5×5×3×3); seven are used:
  // the 5-eigenvector grid 11×7×7×5×5 extended by 3×3, dropping the stray second factor.
  std::vector<Variant> variants = {
      {"3 EV bspline 11x7x7", hole_options(3, {11, 7, 7})},
      {"5 EV bspline 11x7x7x5x5", hole_options(5, {11, 7, 7, 5, 5})},
      {"7 EV bspline 11x7x7x5x5x3x3", hole_options(7, {11, 7, 7, 5, 5, 3, 3})},
      {"5 EV knn", hole_options(5, {}, ControllerKind::knn)},
      {"5 EV linear", hole_options(5, {}, ControllerKind::linear)},
  };
  SkillOptions fused = hole_options(5, {11, 7, 7, 5, 5});
  fused.inputs = {"fx", "fy", "fz", "tx", "ty", "tz"};
  fused.preprocess.balance = true;           // image and F/T each carry the same energy
  fused.preprocess.numeric.weight = 0.5f;
  variants.push_back({"5 EV bspline image+F/T", fused});
  ServoOptions so;
  so.tolerance = cell.spec().tolerance;
  so.max_steps = 20;
  json result;
  result["training_images"] = g * g;
  result["start_displacement_mm"] = o.magnitude;
  result["trials_per_direction"] = trials;
  result["tolerance_mm"] = to_json(so.tolerance);
  result["directions"] = json::array();
  for (const auto& d : kDirections) result["directions"].push_back(d.name);
  result["variants"] = json::array();
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> jitter(-0.3, 0.3);
  for (const auto& v : variants) {
    Progress bar("table1: " + v.name);
    const SkillModel m = SkillModel::fit(data, v.options);
    const std::string model_path = (fs::path(out) / (fmt::format("model_{}.esk", result["variants"].size()))).string();
    m.save(model_path);
    json vj{{"name", v.name}, {"model", model_path}, {"cells", json::array()}};
    if (m.has_eigenspace()) vj["explained_variance"] = m.eigenspace().explained_variance_ratio().sum();
    std::size_t done = 0;
    for (std::size_t di = 0; di < kDirections.size(); ++di) {
      int ok = 0;
      double steps = 0;
      json runs = json::array();
      for (int t = 0; t < trials; ++t) {
        Eigen::VectorXd start = o.magnitude * kDirections[di].direction;
        start[0] += jitter(rng);
        start[1] += jitter(rng);
        const std::string trace = (vj["cells"].empty() && di == 0 && t == 0 && result["variants"].size() == 2)
                                      ? (fs::path(out) / "fig12_trace").string()
                                      : "";
        const json r = servo_trial(m, cell, start, so, trace);
        if (r["success"].get<bool>()) ++ok, steps += r["steps"].get<int>();
        runs.push_back({{"steps", r["steps"]}, {"outcome", r["outcome"]}});
        bar.update(++done, kDirections.size() * static_cast<std::size_t>(trials));
      }
      vj["cells"].push_back({{"direction", kDirections[di].name},
                             {"success_rate", static_cast<double>(ok) / trials},
                             {"mean_steps", ok ? steps / ok : -1.0},
                             {"runs", runs}});
    }
    result["variants"].push_back(vj);
  }
  result["paper"] = {{"above", {5.0, 1.4, 1.09}}, {"above right", {6.86, 2.29, 1.18}}, {"below", {nullptr, 0.2, 0}},
                     {"to the left", {nullptr, nullptr, 3.64}}, {"above left", {4.86, 2.2, 2.7}}};
  std::ofstream(fs::path(out) / "table1.json") << result.dump(2) << "\n";
  return result;
}

void print_table1(const json& j) {
  fmt::print("Table 1: required correction steps in the slat plane (hole search, start {:.1f} mm away, tolerance {} mm,\n"
             "         {} training images, {} trials per direction; × = fewer than half the trials succeeded)\n",
             j["start_displacement_mm"].get<double>(), j["tolerance_mm"][0].get<double>(), j["training_images"].get<int>(),
             j["trials_per_direction"].get<int>());
  fmt::print("  {:<14}", "displacement");
  for (const auto& v : j["variants"]) fmt::print(" {:>16}", v["name"].get<std::string>().substr(0, 16));
  fmt::print("\n");
  for (std::size_t d = 0; d < j["directions"].size(); ++d) {
    fmt::print("  {:<14}", j["directions"][d].get<std::string>());
    for (const auto& v : j["variants"]) {
      const auto& c = v["cells"][d];
      const double rate = c["success_rate"], steps = c["mean_steps"];
      fmt::print(" {:>16}", rate < 0.5 ? fmt::format("× ({:.0f}%)", 100 * rate) : fmt::format("{:.2f} ({:.0f}%)", steps, 100 * rate));
    }
    fmt::print("\n");
  }
  fmt::print("  {:<14}", "all");
  for (const auto& v : j["variants"]) {
    double s = 0, r = 0;
    int n = 0;
    for (const auto& c : v["cells"]) {
      r += c["success_rate"].get<double>();
      if (c["mean_steps"].get<double>() >= 0) s += c["mean_steps"].get<double>(), ++n;
    }
    fmt::print(" {:>16}", fmt::format("{:.2f} ({:.0f}%)", n ? s / n : 0.0, 100 * r / v["cells"].size()));
  }
  fmt::print("\n  paper (3 / 5 / 7 EV): above 5.0/1.4/1.09, above right 6.86/2.29/1.18, below ×/0.2/0, left ×/×/3.64, "
             "above left 4.86/2.2/2.7\n");
}

// ---- grasp (§4)
json experiment_grasp(const GraspOptions& o) {
  sim::CellOptions co;
  co.seed = o.seed;
  sim::ScenarioCell cell(sim::Scenario::grasp, co);
  std::string out = o.out;
  const std::string data_dir = experiment_data(cell, out, "grasp", o.quick ? std::vector<int>{5, 5, 5} : std::vector<int>{});
  const Dataset data = Dataset::open(data_dir);
  const int trials = o.quick ? std::min(o.trials, 3) : o.trials;
  ServoOptions so;
  so.tolerance = cell.spec().tolerance;
  json result{{"training_images", data.size()}, {"tolerance", to_json(so.tolerance)}, {"units", cell.spec().units},
              {"variants", json::array()}};
  struct V {
    std::string name;
    ControllerKind kind;
  };
  for (const V& v : {V{"5 EV bspline 11x7x7x5x5", ControllerKind::bspline}, V{"5 EV knn", ControllerKind::knn},
                     V{"5 EV linear", ControllerKind::linear}}) {
    SkillOptions opt;
    opt.eigenspace.components = 5;
    opt.controller = v.kind;
    opt.basis = {11, 7, 7, 5, 5};
    const SkillModel m = SkillModel::fit(data, opt);
    const std::string model_path = (fs::path(out) / fmt::format("grasp_model_{}.esk", result["variants"].size())).string();
    m.save(model_path);
    json vj{{"name", v.name}, {"model", model_path}};
    for (double scale : {1.0, 1.5}) {
      std::mt19937_64 rng(o.seed + 17);
      int ok = 0;
      double steps = 0, err = 0;
      for (int t = 0; t < trials; ++t) {
        const Eigen::VectorXd start = random_start(cell.spec().range * scale, so.tolerance, rng);
        const std::string trace = (result["variants"].empty() && scale == 1.0 && t == 0) ? (fs::path(out) / "grasp_trace").string() : "";
        const json r = servo_trial(m, cell, start, so, trace);
        if (r["success"].get<bool>()) ++ok, steps += r["steps"].get<int>();
        err += Eigen::Map<const Eigen::VectorXd>(r["final_error"].get<std::vector<double>>().data(), 3).norm();
      }
      vj[scale == 1.0 ? "within_range" : "beyond_range_1_5x"] = {
          {"success_rate", static_cast<double>(ok) / trials}, {"mean_steps", ok ? steps / ok : -1.0}, {"mean_final_error", err / trials}};
    }
    result["variants"].push_back(vj);
  }
  std::ofstream(fs::path(out) / "grasp.json") << result.dump(2) << "\n";
  return result;
}

void print_grasp(const json& j) {
  fmt::print("Grasp fine-positioning (§4): {} training images, tolerance {} ({})\n", j["training_images"].get<int>(),
             fmt::join(j["tolerance"].get<std::vector<double>>(), "/"), fmt::join(j["units"].get<std::vector<std::string>>(), "/"));
  fmt::print("  {:<26} {:>26} {:>26}\n", "controller", "starts within the range", "starts up to 1.5× beyond");
  for (const auto& v : j["variants"]) {
    auto cell = [](const json& c) {
      return fmt::format("{:.0f}% ok, {:.2f} steps", 100 * c["success_rate"].get<double>(), c["mean_steps"].get<double>());
    };
    fmt::print("  {:<26} {:>26} {:>26}\n", v["name"].get<std::string>(), cell(v["within_range"]), cell(v["beyond_range_1_5x"]));
  }
}

}  // namespace eigenskill::cli
