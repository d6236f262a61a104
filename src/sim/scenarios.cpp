// The paper's two scenarios on the MuJoCo cell: grasp (§4) and hole search (§5), and the
// systematic-perturbation data collection (§4.2).
#include <cmath>
#include <filesystem>
#include <map>
#include <random>

#include "eigenskill/dataset.hpp"
#include "eigenskill/sim.hpp"
#include "sim_internal.hpp"

namespace eigenskill::sim {

namespace {
// The cell's defaults per hand-pose axis (x y z roll pitch yaw; names, columns and units are
// collect.hpp's pose_axes): training range, tolerance, grid count. Ranges: §4's ±15 mm / ±20° for
// x, y, θ; depth and tilt what the hand camera sees unclipped.
struct AxisDefaults {
  double range, tolerance;
  int grid;
};
constexpr AxisDefaults kDefaults[6] = {{15, 0.5, 7}, {15, 0.5, 7}, {10, 0.5, 7}, {8, 0.5, 5}, {8, 0.5, 5}, {20, 0.5, 7}};
// The axis whose label column is `column` (dx → x, dth → theta), or nullopt.
std::optional<PoseAxis> axis_of_output(const std::string& column) {
  for (const auto& a : pose_axes({"x", "y", "z", "roll", "pitch", "theta"}))
    if (a.output == column) return a;
  return std::nullopt;
}
std::vector<std::string> default_dof(Scenario s) {
  return s == Scenario::grasp ? std::vector<std::string>{"x", "y", "theta"} : std::vector<std::string>{"x", "y"};
}
}  // namespace

std::vector<std::string> dof_of_outputs(const std::vector<std::string>& outputs) {
  std::vector<std::string> dof;
  for (const auto& o : outputs) {
    const auto a = axis_of_output(o);
    if (!a) return {};
    dof.push_back(a->name);
  }
  return dof;
}

ScenarioSpec spec(Scenario s, const std::vector<std::string>& dof_in) {
  const std::vector<std::string> dof = dof_in.empty() ? default_dof(s) : dof_in;
  if (s == Scenario::hole && dof != default_dof(s))
    throw OptionError("CellOptions.dof", "the hole scenario moves the screw's gripper in x, y only");
  ScenarioSpec p;
  std::vector<double> range, tolerance;
  for (const auto& a : pose_axes(dof, "CellOptions.dof")) {
    const auto& d = kDefaults[a.pose];
    p.outputs.push_back(a.output);
    p.units.push_back(a.unit);
    p.grid.push_back(d.grid);
    range.push_back(d.range);
    tolerance.push_back(d.tolerance);
  }
  p.range = Eigen::Map<const Eigen::VectorXd>(range.data(), static_cast<Eigen::Index>(range.size()));
  p.tolerance = Eigen::Map<const Eigen::VectorXd>(tolerance.data(), static_cast<Eigen::Index>(tolerance.size()));
  if (s == Scenario::hole) {
    p.range.setConstant(4);
    p.tolerance.setConstant(0.3);  // the 8 mm head enters the 9 mm hole: 0.5 mm radial clearance
    p.grid = {20, 20};             // 400 frames (§5.3: 200 and 400 training images)
  }
  return p;  // grasp x, y, θ: 7×7×7 = 343 frames, the paper's "about 300 training images"
}

namespace {
constexpr double kPi = 3.14159265358979323846;
constexpr double kContactRise = 0.15;  // [N] wrist force change that means contact
}  // namespace

struct ScenarioCell::Impl {
  CellOptions opt;
  std::unique_ptr<World> world;
  int moved = -1, screw = -1;  // mocap ids: the gripper that is displaced; hole: the screw's gripper
  std::array<double, 3> home{}, screw_home{};
  std::vector<int> pose_index;  // per displacement axis: its place in (x y z roll pitch yaw)
  double screw_z = 0;          // hole: the screw gripper's height after contact was established
  double nominal_z = 0;        // hole: that height found once with the head clearly beside the hole
  Eigen::Matrix<double, 6, 1> free_ft = Eigen::Matrix<double, 6, 1>::Zero();
  Roi roi;
  std::mt19937_64 noise_rng;
};

std::string builtin_scene(Scenario s) { return scene_path(to_string(s) + ".xml"); }

ScenarioCell::ScenarioCell(Scenario s, const CellOptions& options)
    : impl_(std::make_unique<Impl>()), scenario_(s), spec_(sim::spec(s, options.dof)) {
  auto& I = *impl_;
  I.opt = options;
  for (const auto& o : spec_.outputs) I.pose_index.push_back(axis_of_output(o)->pose);
  if (!options.range.empty()) {
    if (options.range.size() != spec_.outputs.size())
      throw OptionError("CellOptions.range", std::to_string(options.range.size()) + " values; give one per axis (" +
                                                 std::to_string(spec_.outputs.size()) + ")");
    for (std::size_t i = 0; i < options.range.size(); ++i) {
      if (!(options.range[i] > 0 && options.range[i] <= 1000))
        throw OptionError("CellOptions.range", "every range must be in (0, 1000] (mm or deg)");
      spec_.range[static_cast<Eigen::Index>(i)] = options.range[i];
    }
  }
  if (I.opt.camera.empty()) I.opt.camera = "handcam";
  if (I.opt.body.empty()) I.opt.body = s == Scenario::grasp ? "hand" : "slat_hand";
  if (I.opt.force_sensor.empty()) I.opt.force_sensor = "wrist_force";
  if (I.opt.torque_sensor.empty()) I.opt.torque_sensor = "wrist_torque";
  if (auto bad = I.opt.check()) throw *bad;
  const std::string scene = I.opt.scene.empty() ? builtin_scene(s) : I.opt.scene;
  I.world = std::make_unique<World>(scene, I.opt.width, I.opt.height, I.opt.shadows, I.opt.seed);
  I.noise_rng.seed(I.opt.seed ^ 0x9E3779B97F4A7C15ull);
  I.moved = I.world->mocap(I.opt.body);
  I.home = I.world->mocap_home(I.moved);
  I.world->force_torque(I.opt.force_sensor, I.opt.torque_sensor);  // fail early on missing sensors
  displacement_ = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(spec_.outputs.size()));
  if (s == Scenario::hole) {
    I.screw = I.world->mocap("screw_hand");
    I.screw_home = I.world->mocap_home(I.screw);
    // free-space reading: the screw far below the slat
    I.world->set_mocap(I.screw, I.screw_home[0], I.screw_home[1], I.screw_home[2] - 0.02, 0);
    I.world->step(300);
    I.free_ft = I.world->force_torque(I.opt.force_sensor, I.opt.torque_sensor);
    I.screw_z = I.nominal_z = I.screw_home[2];
    hole_roi();
    Eigen::VectorXd beside = Eigen::VectorXd::Zero(2);
    beside[0] = spec_.range[0];
    set_displacement(beside);
    if (establish_contact() == 0) throw SimError("sim: the screw never touched the slat (scene geometry?)");
    I.nominal_z = I.screw_z;
    displacement_.setZero();
  }
  set_displacement(displacement_);
}

ScenarioCell::~ScenarioCell() = default;

std::optional<OptionError> CellOptions::check() const {
  const double values[] = {camera_noise, light_jitter, actuation_noise, screw_turn};
  const char* names[] = {"camera_noise", "light_jitter", "actuation_noise", "screw_turn"};
  for (int i = 0; i < 4; ++i)
    if (!(values[i] >= 0) || !std::isfinite(values[i]))
      return OptionError(std::string("CellOptions.") + names[i], "must be a finite number >= 0");
  if (width < 0 || height < 0 || width > 4096 || height > 4096)
    return OptionError("CellOptions.width", "image size must be in 8..4096 (0: the scene's)");
  return std::nullopt;
}

std::optional<bool> ScenarioCell::confirm() {
  if (scenario_ != Scenario::hole) return std::nullopt;
  return screw_in_hole();
}

void ScenarioCell::set_displacement(const Eigen::VectorXd& d) {
  if (d.size() != displacement_.size())
    throw OptionError("displacement", std::to_string(d.size()) + " values; the " + to_string(scenario_) + " scenario needs " +
                                          std::to_string(displacement_.size()));
  displacement_ = d;
  auto& I = *impl_;
  std::array<double, 6> pose{};  // x y z [m], roll pitch yaw [rad] relative to the goal
  for (Eigen::Index i = 0; i < d.size(); ++i) {
    const int k = I.pose_index[static_cast<std::size_t>(i)];
    pose[static_cast<std::size_t>(k)] = k < 3 ? d[i] / 1000 : d[i] * kPi / 180;
  }
  I.world->set_mocap(I.moved, I.home[0] + pose[0], I.home[1] + pose[1], I.home[2] + pose[2], pose[5], pose[3], pose[4]);
}

void ScenarioCell::move(const Eigen::VectorXd& c) {
  if (c.size() != displacement_.size())
    throw OptionError("correction", std::to_string(c.size()) + " values; the " + to_string(scenario_) + " scenario moves " +
                                        std::to_string(displacement_.size()) + " axes");
  Eigen::VectorXd executed = c;
  if (impl_->opt.actuation_noise > 0) {
    std::normal_distribution<double> nd;
    for (Eigen::Index i = 0; i < c.size(); ++i) executed[i] *= 1 + impl_->opt.actuation_noise * nd(impl_->noise_rng);
  }
  set_displacement(displacement_ + executed);
}

Eigen::Matrix<double, 6, 1> ScenarioCell::wrist() {
  auto& I = *impl_;
  if (scenario_ == Scenario::hole) {
    I.world->step(120);  // the compliant screw settles against the slat (≈ 0.24 s)
  } else {
    I.world->forward();
  }
  return I.world->force_torque(I.opt.force_sensor, I.opt.torque_sensor);
}

Frame ScenarioCell::sense() {
  auto& I = *impl_;
  if (scenario_ == Scenario::hole) {
    std::uniform_real_distribution<double> turn(-I.opt.screw_turn, I.opt.screw_turn);
    const double th = turn(I.noise_rng) * kPi / 180;  // the screw head's slot turns (Fig. 9)
    // Retract the screw 5 mm, then press it on again at the contact height: every frame sees the
    // head freshly pressed against the slat (or risen into the hole), whatever the path before.
    I.world->set_mocap(I.screw, I.screw_home[0], I.screw_home[1], I.screw_z - 0.005, th);
    I.world->step(40);
    I.world->set_mocap(I.screw, I.screw_home[0], I.screw_home[1], I.screw_z, th);
  }
  const auto ft = wrist();
  Frame f;
  Image8 img = I.world->render(I.opt.camera, I.opt.gray, I.opt.camera_noise, I.opt.light_jitter);
  f.images.push_back(scenario_ == Scenario::hole ? crop(img, I.roi) : std::move(img));
  f.values.assign(ft.data(), ft.data() + 6);
  return f;
}

double ScenarioCell::establish_contact() {
  auto& I = *impl_;
  if (scenario_ != Scenario::hole) throw SimError("sim: establish_contact is for the hole scenario");
  // §5.4 force control: raise the screw in 0.2 mm steps from 5 mm below the known contact height
  // until the wrist force rises, then preload by 2 mm (the compliant joint presses the head on).
  const double from = (I.nominal_z == I.screw_home[2] ? I.screw_home[2] : I.nominal_z - 0.007);
  double z = from;
  for (int i = 0; i < 100; ++i, z += 0.0002) {
    I.world->set_mocap(I.screw, I.screw_home[0], I.screw_home[1], z, 0);
    I.world->step(25);
    const auto ft = I.world->force_torque(I.opt.force_sensor, I.opt.torque_sensor);
    if ((ft - I.free_ft).head<3>().norm() > kContactRise) {
      I.screw_z = z + 0.002;
      I.world->set_mocap(I.screw, I.screw_home[0], I.screw_home[1], I.screw_z, 0);
      return (wrist() - I.free_ft).head<3>().norm();
    }
  }
  // No contact: the head is (almost) under the hole and slid in; work at the known height.
  I.screw_z = I.nominal_z;
  I.world->set_mocap(I.screw, I.screw_home[0], I.screw_home[1], I.screw_z, 0);
  wrist();
  return 0;
}

bool ScenarioCell::screw_in_hole() {
  const auto ft = wrist();
  // all three force components: where the head catches on the hole's edge the contact normal is
  // horizontal, so the axial force alone would report a head beside the hole as inserted
  return (ft - impl_->free_ft).head<3>().norm() < kContactRise;
}

Roi ScenarioCell::hole_roi(int width, int height) {
  auto& I = *impl_;
  if (scenario_ != Scenario::hole) throw SimError("sim: hole_roi is for the hole scenario");
  // §5.1: at grasp time the slat lies on the black desk top, so the hole shows black.
  I.world->set_mocap(I.moved, 0.3, 0.0, 0.003, 0);
  I.world->set_mocap(I.screw, -0.5, 0, 0.1, 0);
  I.world->forward();
  const Image8 view = I.world->render(I.opt.camera, true, 0, 0);
  // The dark connected region that does not touch the border is the hole.
  std::vector<int> label(view.size(), 0);
  double best_area = 0, cx = view.width / 2.0, cy = view.height / 2.0;
  int next = 0;
  for (int y0 = 0; y0 < view.height; ++y0)
    for (int x0 = 0; x0 < view.width; ++x0) {
      const std::size_t i0 = static_cast<std::size_t>(y0) * view.width + x0;
      if (view.pixels[i0] > 25 || label[i0]) continue;
      ++next;
      std::vector<std::pair<int, int>> stack{{x0, y0}};
      label[i0] = next;
      double sx = 0, sy = 0, area = 0;
      bool border = false;
      while (!stack.empty()) {
        const auto [x, y] = stack.back();
        stack.pop_back();
        sx += x, sy += y, ++area;
        border |= x == 0 || y == 0 || x == view.width - 1 || y == view.height - 1;
        const int nb[4][2] = {{1, 0}, {-1, 0}, {0, 1}, {0, -1}};
        for (const auto& n : nb) {
          const int u = x + n[0], v = y + n[1];
          if (u < 0 || v < 0 || u >= view.width || v >= view.height) continue;
          const std::size_t j = static_cast<std::size_t>(v) * view.width + u;
          if (view.pixels[j] <= 25 && !label[j]) label[j] = next, stack.push_back({u, v});
        }
      }
      if (!border && area > best_area) best_area = area, cx = sx / area, cy = sy / area;
    }
  if (best_area < 20) throw SimError("sim: the hole was not found in the grasp-time view (no dark region)");
  I.roi = Roi::centred(cx, cy, std::min(width, view.width), std::min(height, view.height), view.width, view.height);
  // back to the assembly poses
  I.world->set_mocap(I.screw, I.screw_home[0], I.screw_home[1], I.screw_z, 0);
  set_displacement(displacement_);
  I.world->forward();
  return I.roi;
}

namespace {
// The cell as a robot that senses no F/T (collect --no-ft).
class ImagesOnly final : public Cell {
 public:
  explicit ImagesOnly(Cell& c) : c_(c) {}
  Frame sense() override {
    Frame f = c_.sense();
    f.values.clear();
    return f;
  }
  void move(const Eigen::VectorXd& d) override { c_.move(d); }

 private:
  Cell& c_;
};
}  // namespace

CollectReport collect(ScenarioCell& cell, const CollectOptions& o, const std::string& folder,
                      const std::function<void(std::size_t, std::size_t)>& progress) {
  const auto& sp = cell.spec();
  CollectPlan plan;
  plan.outputs = sp.outputs;
  plan.units = sp.units;
  plan.range = sp.range;
  plan.design = o;
  plan.default_grid = sp.grid;
  if (o.with_ft) {
    plan.inputs = {"fx", "fy", "fz", "tx", "ty", "tz"};
    for (const auto& c : plan.inputs) plan.input_units[c] = c[0] == 'f' ? "N" : "N·m";
  }
  plan.overwrite = o.overwrite;
  plan.resume = o.resume;
  if (auto bad = plan.check()) throw *bad;
  cell.set_displacement(Eigen::VectorXd::Zero(sp.range.size()));  // the operator's part: the hand at the goal
  ImagesOnly images_only(cell);
  return eigenskill::collect(o.with_ft ? static_cast<Cell&>(cell) : images_only, plan, folder, progress);
}

}  // namespace eigenskill::sim
