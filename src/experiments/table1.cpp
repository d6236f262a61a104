// Table 1 (§5.4): the hole search. 400 region-of-interest images on a 20×20 grid over ±4 mm
// train each controller; from starts 3 mm away in eight directions, the loop corrects until the
// predicted correction is inside the tolerance and the force check finds the head in the hole.
#include <cmath>
#include <cstdio>

#include "eigenskill/experiments.hpp"
#include "workspace.hpp"

namespace eigenskill::experiments {
namespace {
struct Direction {
  const char* name;
  double x, y;  // unit vector: x right, y above (away from the camera, up in the image)
};
constexpr double kDiag = 0.70710678118654752;
constexpr Direction kDirections[] = {{"above", 0, 1},           {"above right", kDiag, kDiag},
                                     {"right", 1, 0},           {"below right", kDiag, -kDiag},
                                     {"below", 0, -1},          {"below left", -kDiag, -kDiag},
                                     {"to the left", -1, 0},    {"above left", -kDiag, kDiag}};

SkillOptions hole_options(int n, std::vector<int> basis, ControllerKind kind = ControllerKind::bspline) {
  SkillOptions o;
  o.eigenspace.components = n;
  o.basis = std::move(basis);
  o.controller = kind;
  o.outputs = {"dx", "dy"};
  return o;
}

struct Variant {
  std::string name;
  SkillOptions options;
};
std::vector<Variant> variants() {
  // The paper lists eight factors for seven eigenvectors (11×5×7×7×5×5×3×3); seven are used:
  // the 5-eigenvector grid 11×7×7×5×5 extended by 3×3, dropping the stray second factor.
  std::vector<Variant> v = {
      {"3 EV bspline 11x7x7", hole_options(3, {11, 7, 7})},
      {"5 EV bspline 11x7x7x5x5", hole_options(5, {11, 7, 7, 5, 5})},
      {"7 EV bspline 11x7x7x5x5x3x3", hole_options(7, {11, 7, 7, 5, 5, 3, 3})},
      {"5 EV knn", hole_options(5, {}, ControllerKind::knn)},
      {"5 EV linear", hole_options(5, {}, ControllerKind::linear)},
  };
  SkillOptions automatic = hole_options(5, {});  // #14: n and the basis chosen by validation error
  automatic.auto_select = true;
  v.push_back({"auto bspline", automatic});
  SkillOptions fused = hole_options(5, {11, 7, 7, 5, 5});  // §6, Fig. 13: image + wrist F/T
  fused.inputs = {"fx", "fy", "fz", "tx", "ty", "tz"};
  fused.preprocess.balance = true;  // image and F/T each carry the same energy
  fused.preprocess.numeric.weight = 0.5f;
  v.push_back({"5 EV bspline image+F/T", fused});
  return v;
}
}  // namespace

std::optional<OptionError> Table1Options::check() const {
  if (trials < 1 || trials > 1000) return OptionError("Table1Options.trials", "must be in 1..1000");
  if (!(magnitude > 0 && magnitude <= 4)) return OptionError("Table1Options.magnitude", "must be in (0, 4] mm");
  if (train_grid < 4 || train_grid > 200) return OptionError("Table1Options.train_grid", "must be in 4..200");
  return std::nullopt;
}

Table1Summary table1(const Table1Options& o, const ProgressFn& progress) {
  if (auto bad = o.check()) throw *bad;
  sim::CellOptions co;
  co.seed = o.seed;
  sim::ScenarioCell cell(sim::Scenario::hole, co);
  const int g = o.quick ? 12 : o.train_grid;
  const int trials = o.quick ? std::min(o.trials, 2) : o.trials;
  const detail::Workspace ws(o.out, "table1");
  Table1Summary s;
  s.data = ws.collect(cell, {g, g}, progress);
  const Dataset data = Dataset::open(s.data);
  s.training_images = g * g;
  s.start_displacement = o.magnitude;
  s.trials_per_direction = trials;
  s.tolerance = cell.spec().tolerance;
  for (const auto& d : kDirections) s.directions.push_back(d.name);
  TrialOptions to;
  to.servo.tolerance = s.tolerance;
  to.servo.max_steps = 20;
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> jitter(-0.3, 0.3);
  const auto all = variants();
  for (std::size_t vi = 0; vi < all.size(); ++vi) {
    const auto& v = all[vi];
    if (progress) progress({"table1: train " + v.name, vi, all.size()});
    const SkillModel m = SkillModel::fit(data, v.options);
    Table1Variant tv{v.name, ws.kept() ? ws.path("model_" + std::to_string(vi) + ".esk") : "", 0, {}};
    if (ws.kept()) m.save(tv.model);
    if (m.has_eigenspace()) tv.explained_variance = m.explained_variance();
    for (std::size_t di = 0; di < std::size(kDirections); ++di) {
      Table1Cell cellrow{kDirections[di].name, {}};
      for (int t = 0; t < trials; ++t) {
        Eigen::VectorXd start(2);
        start << o.magnitude * kDirections[di].x + jitter(rng), o.magnitude * kDirections[di].y + jitter(rng);
        to.trace = ws.kept() && vi == 1 && di == 0 && t == 0 ? ws.path("fig12_trace") : "";
        if (!to.trace.empty()) s.fig12_trace = to.trace;
        cellrow.trials.push_back(run_trial(m, cell, start, to));
        if (progress)
          progress({"table1: " + v.name, di * static_cast<std::size_t>(trials) + static_cast<std::size_t>(t) + 1,
                    std::size(kDirections) * static_cast<std::size_t>(trials)});
      }
      tv.cells.push_back(std::move(cellrow));
    }
    s.variants.push_back(std::move(tv));
  }
  if (!ws.kept()) s.data.clear();
  if (ws.kept()) write(s, ws.path(""));
  return s;
}

std::string Table1Summary::full_report() const {
  std::string r;
  char line[400];
  std::snprintf(line, sizeof line,
                "Table 1: required correction steps in the slat plane (hole search, start %.1f mm away, tolerance %.2g mm,\n"
                "         %d training images, %d trials per direction; the loop stops when the predicted correction is\n"
                "         inside the tolerance and the force check finds the head in the hole; × = fewer than half succeeded)\n",
                start_displacement, tolerance.size() ? tolerance[0] : 0.0, training_images, trials_per_direction);
  r += line;
  std::snprintf(line, sizeof line, "  %-14s", "displacement");
  r += line;
  for (const auto& v : variants) {
    std::snprintf(line, sizeof line, " %16.16s", v.name.c_str());
    r += line;
  }
  r += "\n";
  auto cell_text = [](const TrialStats& st) {
    char b[40];
    if (st.success_rate() < 0.5)
      std::snprintf(b, sizeof b, "× (%.0f%%)", 100 * st.success_rate());
    else
      std::snprintf(b, sizeof b, "%.2f (%.0f%%)", st.mean_steps, 100 * st.success_rate());
    return std::string(b);
  };
  for (std::size_t d = 0; d < directions.size(); ++d) {
    std::snprintf(line, sizeof line, "  %-14s", directions[d].c_str());
    r += line;
    for (const auto& v : variants) {
      std::snprintf(line, sizeof line, " %16s", cell_text(stats(v.cells[d].trials)).c_str());
      r += line;
    }
    r += "\n";
  }
  std::snprintf(line, sizeof line, "  %-14s", "all");
  r += line;
  std::string false_stops = "  false stops   ";
  for (const auto& v : variants) {
    std::vector<TrialSummary> every;
    for (const auto& c : v.cells) every.insert(every.end(), c.trials.begin(), c.trials.end());
    const TrialStats st = stats(every);
    std::snprintf(line, sizeof line, " %16s", cell_text(st).c_str());
    r += line;
    std::snprintf(line, sizeof line, " %16s", (std::to_string(st.false_stops) + "/" + std::to_string(st.trials)).c_str());
    false_stops += line;
  }
  r += "\n" + false_stops + "\n  paper (3 / 5 / 7 EV):";
  for (const auto& p : kPaperTable1) {
    r += std::string(" ") + p.direction + " ";
    for (int i = 0; i < 3; ++i) {
      if (std::isnan(p.steps[static_cast<std::size_t>(i)])) {
        r += "×";
      } else {
        std::snprintf(line, sizeof line, "%g", p.steps[static_cast<std::size_t>(i)]);
        r += line;
      }
      r += i < 2 ? "/" : ",";
    }
  }
  r.back() = '\n';
  return r;
}

}  // namespace eigenskill::experiments
