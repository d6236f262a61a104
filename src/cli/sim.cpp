// eigenskill sim collect | view: the simulated robot cell (MuJoCo, offscreen).
#include "cell_args.hpp"
#include "design_args.hpp"

namespace eigenskill::cli {
namespace {
struct CollectArgs {
  CellArgs cell;
  DesignArgs design;
  std::string out;
  bool no_ft = false;
};

void collect(const CollectArgs& a) {
  auto cell = a.cell.make();
  sim::CollectOptions co;
  static_cast<Design&>(co) = a.design.make();
  co.seed = a.cell.seed;
  co.with_ft = !a.no_ft;
  co.overwrite = a.design.overwrite;
  co.resume = a.design.resume;
  Progress bar("collect");
  const auto r = sim::collect(*cell, co, a.out, [&](std::size_t d, std::size_t t) { bar.update(d, t); });
  bar.done();
  fmt::print("collected {} frames ({}) → {}{}\n", r.frames, a.cell.scenario, a.out,
             r.check_frames ? fmt::format(" + {} check frames → {}/{}", r.check_frames, a.out, kCheckFolder) : "");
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
      sim->add_subcommand("collect", "record a training dataset by systematic perturbation around the goal (§4.2): the same code path as collect --robot");
  c->cell.add_to(collect_cmd);
  collect_cmd->add_option("--out", c->out, "dataset folder to write")->required();
  c->design.add_to(collect_cmd, false);  // the cell's --seed seeds the design too
  collect_cmd->add_flag("--no-ft", c->no_ft, "do not record the wrist force/torque columns");
  collect_cmd->callback([c] { collect(*c); });
  auto v = std::make_shared<ViewArgs>();
  auto* view_cmd = sim->add_subcommand("view", "render one hand-camera frame at a displacement");
  v->cell.add_to(view_cmd);
  view_cmd->add_option("--out", v->out, "PNG file to write")->required();
  view_cmd->add_option("--displacement", v->displacement, "displacement from the goal, e.g. 5,0,10 (mm, mm, deg)");
  view_cmd->callback([v] { view(*v); });
}

}  // namespace eigenskill::cli
