// eigenskill sim collect | view: the simulated robot cell (MuJoCo, offscreen).
#include "cell_args.hpp"

namespace eigenskill::cli {
namespace {
struct CollectArgs {
  CellArgs cell;
  std::string out;
  std::vector<std::string> grids;
  int samples = 0;
  double range_scale = 1;
  bool no_ft = false;
  bool overwrite = false;
};

void collect(const CollectArgs& a) {
  auto cell = a.cell.make();
  sim::CollectOptions co;
  co.samples = a.samples;
  co.range_scale = a.range_scale;
  for (std::size_t i = 0; i < a.grids.size(); ++i) {  // COUNTS[@SCALE]
    const auto at = a.grids[i].find('@');
    sim::CollectOptions::Grid g{split_ints(a.grids[i].substr(0, at), "--grid"), a.range_scale};
    if (at != std::string::npos) {
      const auto v = split_numbers(a.grids[i].substr(at + 1), "--grid");
      if (v.size() != 1) throw UsageError("--grid " + a.grids[i] + ": expected COUNTS@SCALE, e.g. 6,6,6@0.25");
      g.range_scale = v[0];
    }
    if (i == 0)
      co.grid = g.counts, co.range_scale = g.range_scale;
    else
      co.more_grids.push_back(g);
  }
  co.with_ft = !a.no_ft;
  co.overwrite = a.overwrite;
  co.seed = a.cell.seed;
  Progress bar("collect");
  const auto n = sim::collect(*cell, co, a.out, [&](std::size_t d, std::size_t t) { bar.update(d, t); });
  bar.done();
  fmt::print("collected {} frames ({}) → {}\n", n, a.cell.scenario, a.out);
}

struct ViewArgs {
  CellArgs cell;
  std::string out, displacement;
};

void view(const ViewArgs& a) {
  auto cell = a.cell.make();
  const auto axes = static_cast<Eigen::Index>(cell->spec().outputs.size());
  const Eigen::VectorXd d =
      a.displacement.empty() ? Eigen::VectorXd::Zero(axes) : parse_vector(a.displacement, axes, "--displacement");
  cell->set_displacement(d);
  const Frame f = cell->sense();
  write_image(a.out, f.images[0]);
  fmt::print("{} ({}x{}), wrist F/T [{:.3f}]\n", a.out, f.images[0].width, f.images[0].height, fmt::join(f.values, ", "));
}
}  // namespace

void register_sim(CLI::App* sim) {
  sim->require_subcommand(1);
  auto c = std::make_shared<CollectArgs>();
  auto* collect_cmd =
      sim->add_subcommand("collect", "record a training dataset by systematic perturbation around the goal (§4.2)");
  c->cell.add_to(collect_cmd);
  collect_cmd->add_option("--out", c->out, "dataset folder to write")->required();
  collect_cmd->add_option("--grid", c->grids,
                          "points per axis, e.g. 7,7,7 (grasp: x,y,θ) or 20,20 (hole: x,y); again with @SCALE for a denser "
                          "grid near the goal (a local scenario, §6), e.g. --grid 7,7,7 --grid 6,6,6@0.25");
  collect_cmd->add_option("--samples", c->samples, "random displacements instead of the grid");
  collect_cmd->add_option("--range-scale", c->range_scale, "scale of the displacement range (grasp ±15 mm, ±20°; hole ±4 mm)")
      ->capture_default_str();
  collect_cmd->add_flag("--no-ft", c->no_ft, "do not record the wrist force/torque columns");
  collect_cmd->add_flag("--overwrite", c->overwrite, "replace a dataset already in --out (else refused)");
  collect_cmd->callback([c] { collect(*c); });
  auto v = std::make_shared<ViewArgs>();
  auto* view_cmd = sim->add_subcommand("view", "render one hand-camera frame at a displacement");
  v->cell.add_to(view_cmd);
  view_cmd->add_option("--out", v->out, "PNG file to write")->required();
  view_cmd->add_option("--displacement", v->displacement, "displacement from the goal, e.g. 5,0,10 (mm, mm, deg)");
  view_cmd->callback([v] { view(*v); });
}

}  // namespace eigenskill::cli
