// eigenskill/sim.hpp — the simulated robot cell: MuJoCo 2.2 rendered offscreen on the CPU
// (OSMesa). Scenarios of the paper: `grasp` (§4, a self-viewing hand camera over a Baufix
// cube; displacements x, y, θ) and `hole` (§5, two grippers: the slat's hand camera looks
// through the hole at the screw head; displacements x, y; wrist force/torque on contact).
// A user scene (MJCF) can be used instead by naming its camera, moved body and sensors.
#pragma once

#include "eigenskill/export.hpp"

#include "eigenskill/eigen.hpp"
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "eigenskill/cell.hpp"
#include "eigenskill/collect.hpp"
#include "eigenskill/error.hpp"
#include "eigenskill/frame.hpp"
#include "eigenskill/image.hpp"

namespace eigenskill::sim {

enum class Scenario { grasp, hole };
EIGENSKILL_EXPORT std::string to_string(Scenario s);
EIGENSKILL_EXPORT Scenario scenario_from_string(const std::string& s);  // throws OptionError

struct EIGENSKILL_EXPORT CellOptions {
  std::string scene;          // MJCF file; empty: the scenario's built-in scene
  std::string camera;         // empty: "handcam"
  std::string body;           // mocap body the robot moves; empty: the scenario's gripper
  std::string force_sensor;   // empty: "wrist_force"
  std::string torque_sensor;  // empty: "wrist_torque"
  int width = 0, height = 0;  // 0: the scene's offscreen size
  bool gray = true;           // hand-camera image as gray (false: RGB)
  double camera_noise = 0;    // standard deviation of Gaussian pixel noise [gray levels]
  double light_jitter = 0;    // relative random change of the lights per frame
  double actuation_noise = 0; // relative error of each executed move (per axis)
  double screw_turn = 20;     // hole: the screw head turns at random within ±this [deg] per frame
  bool shadows = true;
  std::uint64_t seed = 1;
  // grasp: the axes the gripper is displaced and corrected along, any of x, y, z [mm] and
  // roll, pitch, theta (= yaw) [deg], in the goal pose's hand frame (x right, y forward, z up;
  // the hand camera rides on the hand, so z shows as the part's scale in the image). Empty: the
  // scenario's (grasp x, y, theta as in §4; hole x, y, the only axes it has).
  std::vector<std::string> dof;
  // The training range ±range per axis, in the axes' units (empty: the axis defaults, x, y ±15 mm,
  // z ±10 mm, roll, pitch ±8°, theta ±20°; hole ±4 mm).
  std::vector<double> range;
  std::optional<OptionError> check() const;
};

// The displacement space of a scenario: names, units, training ranges, default tolerances.
struct EIGENSKILL_EXPORT ScenarioSpec {
  std::vector<std::string> outputs;  // motion columns: the move back to the goal
  std::vector<std::string> units;
  Eigen::VectorXd range;             // training displacements are within ±range
  Eigen::VectorXd tolerance;         // servo success
  std::vector<int> grid;             // default collect grid per axis
};
EIGENSKILL_EXPORT ScenarioSpec spec(Scenario s, const std::vector<std::string>& dof = {});  // throws OptionError for bad dof
// The axes a model's output columns correct (dx → x, dth → theta, …); empty when a column is
// not one of the cell's (d + axis name).
EIGENSKILL_EXPORT std::vector<std::string> dof_of_outputs(const std::vector<std::string>& outputs);
EIGENSKILL_EXPORT std::string builtin_scene(Scenario s);  // the path of the scenario's built-in MJCF scene

// A robot cell of one scenario. Displacements and moves are in the spec's units (mm, deg)
// in the world frame; the move that returns to the goal is −displacement. Throws SimError for a
// scene it cannot load or render, OptionError for bad options.
class EIGENSKILL_EXPORT ScenarioCell : public Cell, public GroundTruth {
 public:
  ScenarioCell(Scenario s, const CellOptions& options);
  ~ScenarioCell() override;
  ScenarioCell(const ScenarioCell&) = delete;
  ScenarioCell& operator=(const ScenarioCell&) = delete;

  Scenario scenario() const { return scenario_; }
  const ScenarioSpec& spec() const { return spec_; }
  // Places the gripper at goal + displacement (exact, no actuation noise).
  void set_displacement(const Eigen::VectorXd& d);
  Eigen::VectorXd displacement() const { return displacement_; }

  Frame sense() override;  // image (+ the 6 wrist F/T values fx fy fz [N], tx ty tz [N m])
  void move(const Eigen::VectorXd& correction) override;
  // hole: the force check of §5.4 (screw_in_hole); grasp: no check of its own.
  std::optional<bool> confirm() override;
  Eigen::VectorXd pose_error() const override { return displacement_; }

  // Wrist force/torque after the physics settled at the current pose.
  Eigen::Matrix<double, 6, 1> wrist();
  // hole (§5.4): contact is established by raising the screw until the wrist force rises;
  // then it is pressed on with a small preload. Returns the contact force [N], 0 when the head
  // met no resistance (it is under the hole already) and the known contact height is used.
  double establish_contact();
  // hole (§5.4): after fine positioning — does the screw head sit in the hole? (it has risen
  // into the hole and the spring is relaxed: the contact force has vanished)
  bool screw_in_hole();
  // hole (§5.1): the region of interest around the hole, found where the hole showed the
  // black desk top at grasp time; fixed afterwards because the slat stays in the gripper.
  Roi hole_roi(int width = 111, int height = 103);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  Scenario scenario_;
  ScenarioSpec spec_;
  Eigen::VectorXd displacement_;
};

// The design of a collection (collect.hpp: grid, random or Sobol; more grids near the goal) and
// what the simulated cell records of each frame.
struct EIGENSKILL_EXPORT CollectOptions : Design {
  bool with_ft = true;     // write the wrist F/T columns fx..tz
  bool overwrite = false;  // replace a dataset already in the folder (else refused)
  bool resume = false;     // continue an interrupted collection in the folder
};

// §4.2 on the simulated cell: the cell is placed at the goal, then eigenskill::collect moves it
// through the design exactly as it moves a robot through the adapter protocol (so both write
// the same dataset for the same design, bit for bit). Writes a dataset folder (labels.csv +
// PNGs). progress(done, total) is called after each frame.
EIGENSKILL_EXPORT CollectReport collect(ScenarioCell& cell, const CollectOptions& options, const std::string& folder,
                      const std::function<void(std::size_t, std::size_t)>& progress = {});

}  // namespace eigenskill::sim
