// eigenskill collect --robot CMD: the offline phase on a real robot (§4.2, §7) through the line
// protocol of docs/robot-adapter.md — the code path `sim collect` takes with the simulated cell.
#include "design_args.hpp"
#include "eigenskill/robot_program.hpp"

namespace eigenskill::cli {
namespace {
struct CollectArgs {
  DesignArgs design;
  std::string robot, out, dof, range, units;
  double robot_timeout = 30;
};

void run(const CollectArgs& a) {
  const auto axes = pose_axes(split_names(a.dof));
  if (axes.empty()) throw UsageError("--dof: name the axes to move along, e.g. x,y,theta");
  CollectPlan plan;
  for (const auto& x : axes) plan.outputs.push_back(x.output), plan.units.push_back(x.unit);
  if (!a.units.empty()) {
    plan.units = split_names(a.units);
    if (plan.units.size() != axes.size())
      throw UsageError("--units needs " + std::to_string(axes.size()) + " units, one per axis of --dof");
  }
  // no default range: how far a real robot may move is the operator's decision
  plan.range = parse_vector(a.range, static_cast<Eigen::Index>(axes.size()), "--range");
  plan.design = a.design.make();
  plan.default_grid.assign(axes.size(), 7);
  plan.overwrite = a.design.overwrite;
  plan.resume = a.design.resume;
  if (auto bad = plan.check()) throw *bad;
  const std::size_t poses = plan.design.poses(plan.range, plan.default_grid).size();
  const std::size_t checks = plan.design.check_count(poses), total = poses + checks;
  Progress bar("collect");
  CollectReport r;
  try {  // from here on a failure is the session's (exit 4): the frames taken are kept for --resume
    RobotProgram robot(a.robot, RobotGreeting{"collect", plan.outputs, plan.units, {}, 0}, a.robot_timeout);
    plan.image_columns.clear();
    for (std::size_t i = 0; i < robot.images(); ++i) plan.image_columns.push_back(i ? "image" + std::to_string(i + 1) : "image");
    plan.inputs = robot.inputs();
    for (std::size_t i = 0; i < robot.input_units().size(); ++i) plan.input_units[plan.inputs[i]] = robot.input_units()[i];
    info("collect: {} poses ({}){} over ±{} {}; put the robot at the goal pose\n", poses, plan.design.str(),
         checks ? fmt::format(" + {} check poses (Sobol)", checks) : "",
         fmt::join(std::vector<double>(plan.range.data(), plan.range.data() + plan.range.size()), "/"),
         fmt::join(plan.units, "/"));
    robot.goal();
    std::size_t first = 0;
    r = collect(
        robot, plan, a.out,
        [&](std::size_t done, std::size_t all) {
          if (!first) first = done;  // the time left counts this run's frames only
          bar.update(done - first + 1, all - first + 1, fmt::format("frame {}/{}", done, all));
        },
        RobotProgram::interrupted);
  } catch (const Error& e) {
    bar.done();
    fmt::print(stderr, "eigenskill collect: {}\n", e.what());
    exit_code() = kExitSession;
    return;
  }
  bar.done();
  DesignArgs::print(r, a.out);
  if (r.interrupted) {
    fmt::print(stderr, "eigenskill collect: interrupted after frame {} of {}; the robot is back at the goal. Continue with "
                       "the same command and --resume\n", r.frames + r.check_frames, total);
    exit_code() = kExitSession;
  }
}
}  // namespace

void register_collect(CLI::App* s) {
  auto a = std::make_shared<CollectArgs>();
  s->add_option("--robot", a->robot,
                "your robot: the program CMD speaks the line protocol of docs/robot-adapter.md (version 2: goal → ok, "
                "move → done, sense → image paths [+ values])")
      ->required();
  s->add_option("--out", a->out, "dataset folder to write (labels.csv, one PNG per image, goal_image.png)")->required();
  s->add_option("--dof", a->dof,
                "the axes to move along, any of x,y,z [mm], roll,pitch,theta [deg] in the hand frame of the goal pose")
      ->required();
  s->add_option("--range", a->range, "±R per axis in its unit, e.g. 15,15,20: every pose and every move stays in this box")
      ->required();
  s->add_option("--units", a->units, "other units than mm and deg, one per axis (e.g. m,m,rad): the moves are sent in them");
  a->design.add_to(s);
  s->add_option("--robot-timeout", a->robot_timeout, "seconds to wait for each answer of the robot program")->capture_default_str();
  s->callback([a] { run(*a); });
}

}  // namespace eigenskill::cli
