// Internal to the command: the options that make a simulated cell, shared by `sim collect`,
// `sim view` and `servo`.
#pragma once

#include <memory>

#include "common.hpp"
#include "../util/text.hpp"
#include "eigenskill/sim.hpp"

namespace eigenskill::cli {

struct CellArgs {
  std::string scenario = "grasp", scene, camera, body, force_sensor, torque_sensor, dof, range;
  double noise = 0, light = 0, turn = 20, actuation_noise = 0;
  bool rgb = false;
  std::uint64_t seed = 1;

  void add_to(CLI::App* s, bool actuation = false) {
    s->add_option("--scenario", scenario, "grasp (§4) or hole (§5)")->capture_default_str();
    s->add_option("--dof", dof,
                  "grasp: the axes displaced and corrected, any of x,y,z [mm] and roll,pitch,theta [deg] in the goal "
                  "pose's hand frame (default x,y,theta, the paper's; servo: the model's outputs)");
    s->add_option("--range", range,
                  "the training range ±R per axis, comma separated in the axes' units (default: x, y 15 mm, z 10 mm, "
                  "roll, pitch 8 deg, theta 20 deg; hole 4 mm)");
    s->add_option("--scene", scene, "your own MJCF scene instead of the built-in one (name --camera, --body, sensors)");
    s->add_option("--camera", camera, "camera name in the scene (default handcam)");
    s->add_option("--body", body, "mocap body the robot moves (default: the scenario's gripper)");
    s->add_option("--force-sensor", force_sensor, "force sensor name in the scene (default wrist_force)");
    s->add_option("--torque-sensor", torque_sensor, "torque sensor name in the scene (default wrist_torque)");
    s->add_option("--noise", noise, "camera noise: Gaussian σ in gray levels")->capture_default_str();
    s->add_option("--light-jitter", light, "relative random change of the lights per frame")->capture_default_str();
    s->add_option("--screw-turn", turn, "hole: the screw head turns at random within ±this many degrees")->capture_default_str();
    if (actuation) s->add_option("--actuation-noise", actuation_noise, "relative error of each executed move")->capture_default_str();
    s->add_flag("--rgb", rgb, "colour images instead of gray");
    s->add_option("--seed", seed, "seed of noise and random displacements")->capture_default_str();
  }
  std::unique_ptr<sim::ScenarioCell> make() const {
    sim::CellOptions co;
    co.scene = scene;
    co.camera = camera;
    co.body = body;
    co.force_sensor = force_sensor;
    co.torque_sensor = torque_sensor;
    co.camera_noise = noise;
    co.light_jitter = light;
    co.screw_turn = turn;
    co.actuation_noise = actuation_noise;
    co.gray = !rgb;
    co.seed = seed;
    if (!dof.empty()) co.dof = util::split(dof);
    if (!range.empty()) {
      co.range = split_numbers(range, "--range");
    }
    return std::make_unique<sim::ScenarioCell>(sim::scenario_from_string(scenario), co);
  }
};

}  // namespace eigenskill::cli
