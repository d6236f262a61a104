// The simulated cell: determinism, labels, force/torque, and a trained controller that servos home.
#include "eigenskill/sim.hpp"

#include "eigenskill/servo.hpp"
#include "eigenskill/skill.hpp"
#include "helpers.hpp"

using namespace eigenskill;
using namespace eigenskill::sim;
using namespace testing_helpers;

TEST(Sim, SameSeedRendersTheSameImageBitForBit) {
  CellOptions o;
  o.camera_noise = 3;
  o.light_jitter = 0.1;
  o.seed = 5;
  Eigen::VectorXd d(3);
  d << 4, -3, 7;
  std::vector<std::uint8_t> first;
  for (int run = 0; run < 2; ++run) {
    ScenarioCell cell(Scenario::grasp, o);
    cell.set_displacement(d);
    const Frame f = cell.sense();
    ASSERT_EQ(f.images.size(), 1u);
    EXPECT_EQ(f.images[0].width, 192);
    EXPECT_EQ(f.images[0].height, 144);
    if (run == 0)
      first = f.images[0].pixels;
    else
      EXPECT_EQ(f.images[0].pixels, first);
  }
  // a different pose gives a different image
  ScenarioCell cell(Scenario::grasp, o);
  const Frame g = cell.sense();
  EXPECT_NE(g.images[0].pixels, first);
}

TEST(Sim, ForceTorqueIsTheFingersWeightInFreeSpaceAndRisesOnContact) {
  ScenarioCell grasp(Scenario::grasp, {});
  const auto ft = grasp.wrist();
  EXPECT_NEAR(ft.head<3>().norm(), 0.12 * 9.81, 1e-3);  // palm + two fingers: 0.12 kg
  EXPECT_NEAR(ft.tail<3>().norm(), 0.0, 1e-9);          // weight along the sensor axis: no torque
  ScenarioCell hole(Scenario::hole, {});
  Eigen::VectorXd d(2);
  d << 3, 0;
  hole.set_displacement(d);
  const double contact = hole.establish_contact();
  EXPECT_GT(contact, 0.5);  // the compliant screw is pressed against the slat
  EXPECT_FALSE(hole.screw_in_hole());
  hole.set_displacement(Eigen::VectorXd::Zero(2));
  EXPECT_TRUE(hole.screw_in_hole());  // aligned: the head rises into the hole, the force vanishes
}

TEST(Sim, HoleRoiIsFoundAroundTheHole) {
  ScenarioCell hole(Scenario::hole, {});
  const Roi r = hole.hole_roi();
  EXPECT_EQ(r.width, 111);
  EXPECT_EQ(r.height, 103);
  const Frame f = hole.sense();
  EXPECT_EQ(f.images[0].width, 111);  // the frames are the region of interest
  // the hole is dark-rimmed and the slat bright: the ROI centre is darker than its corners
  const auto& im = f.images[0];
  EXPECT_LT(im.at(55, 51), im.at(3, 3));
}

TEST(Sim, LabelsAgreeWithTheCommandedPoses) {
  const TempDir dir("sim_collect");
  ScenarioCell cell(Scenario::grasp, {});
  CollectOptions c;
  c.grid = {2, 3, 2};
  EXPECT_EQ(collect(cell, c, dir.string()).frames, 12u);
  const Dataset d = Dataset::open(dir.string());
  EXPECT_EQ(d.default_outputs(), (std::vector<std::string>{"dx", "dy", "dth"}));
  const Eigen::MatrixXd y = d.numeric({"dx", "dy", "dth"});
  // grid order: θ fastest, then y, then x; label = the move back = −displacement
  EXPECT_DOUBLE_EQ(y(0, 0), 15);
  EXPECT_DOUBLE_EQ(y(0, 1), 15);
  EXPECT_DOUBLE_EQ(y(0, 2), 20);
  EXPECT_DOUBLE_EQ(y(3, 1), 0);
  EXPECT_DOUBLE_EQ(y(11, 0), -15);
  EXPECT_DOUBLE_EQ(y(11, 2), -20);
  // the recorded frame is the one rendered at that pose
  cell.set_displacement(-y.row(4).transpose());
  EXPECT_EQ(d.load_frame(4, {}).images[0].pixels, cell.sense().images[0].pixels);
  EXPECT_NEAR(d.numeric({"fz"})(0, 0), 0.12 * 9.81, 1e-3);
}

TEST(Sim, BadScenesAndOptionsAreRefused) {
  CellOptions o;
  o.scene = "/nonexistent.xml";
  EXPECT_THROW(ScenarioCell(Scenario::grasp, o), SimError);
  o = {};
  o.camera = "nocam";
  ScenarioCell cell(Scenario::grasp, o);
  EXPECT_THROW(cell.sense(), SimError);
  o = {};
  o.body = "cube";  // not a mocap body
  EXPECT_THROW(ScenarioCell(Scenario::grasp, o), SimError);
  EXPECT_THROW(scenario_from_string("weld"), OptionError);
  ScenarioCell g(Scenario::grasp, {});
  EXPECT_THROW(g.set_displacement(Eigen::VectorXd::Zero(2)), OptionError);
}

// More degrees of freedom (#14): the axes, their units and ranges; refusals name the option.
TEST(Sim, AxesBeyondThePapersAreDescribedAndChecked) {
  const ScenarioSpec s4 = spec(Scenario::grasp, {"x", "y", "z", "theta"});
  EXPECT_EQ(s4.outputs, (std::vector<std::string>{"dx", "dy", "dz", "dth"}));
  EXPECT_EQ(s4.units, (std::vector<std::string>{"mm", "mm", "mm", "deg"}));
  EXPECT_EQ(s4.range.size(), 4);
  EXPECT_DOUBLE_EQ(s4.range[2], 10);
  EXPECT_EQ(spec(Scenario::grasp).outputs, (std::vector<std::string>{"dx", "dy", "dth"}));  // the paper's
  EXPECT_EQ(spec(Scenario::grasp, {"yaw"}).outputs, (std::vector<std::string>{"dth"}));
  EXPECT_EQ(dof_of_outputs({"dx", "dz", "droll", "dpitch", "dth"}),
            (std::vector<std::string>{"x", "z", "roll", "pitch", "theta"}));
  EXPECT_TRUE(dof_of_outputs({"dx", "force"}).empty());
  for (const auto& bad : std::vector<std::vector<std::string>>{{"x", "q"}, {"x", "x"}, {"theta", "yaw"}})
    EXPECT_THROW(spec(Scenario::grasp, bad), OptionError);
  EXPECT_THROW(spec(Scenario::hole, {"x", "y", "z"}), OptionError);
  CellOptions o;
  o.dof = {"x", "z"};
  o.range = {5, 8};
  ScenarioCell cell(Scenario::grasp, o);
  EXPECT_DOUBLE_EQ(cell.spec().range[1], 8);
  EXPECT_THROW(cell.set_displacement(Eigen::VectorXd::Zero(3)), OptionError);
  o.range = {5};
  EXPECT_THROW(ScenarioCell(Scenario::grasp, o), OptionError);
  o.range = {5, -1};
  EXPECT_THROW(ScenarioCell(Scenario::grasp, o), OptionError);
}

// Depth is observable in the self-viewing camera: the fingers ride with the camera, the part
// below grows as the hand comes down (counted as the red cube's pixels in colour frames).
TEST(Sim, DepthShowsAsThePartsScale) {
  CellOptions o;
  o.dof = {"z"};
  o.gray = false;
  ScenarioCell cell(Scenario::grasp, o);
  auto cube_pixels = [&](double dz) {
    cell.set_displacement(Eigen::VectorXd::Constant(1, dz));
    const Image8 im = cell.sense().images[0];
    int n = 0;
    for (int y = 0; y < im.height; ++y)
      for (int x = 0; x < im.width; ++x) n += im.at(x, y, 0) > 120 && im.at(x, y, 1) < 60 && im.at(x, y, 2) < 60;
    return n;
  };
  const int low = cube_pixels(-10), mid = cube_pixels(0), high = cube_pixels(10);
  EXPECT_GT(mid, 200);
  // apparent area ∝ 1 / distance² (the fingers hide part of it): 12–16% per 10 mm here, 5% asserted
  EXPECT_GT(low, mid * 1.05);
  EXPECT_GT(mid, high * 1.05);
  // roll and pitch turn the view: a tilted hand sees a different image, and the same pose the same
  o.dof = {"roll", "pitch"};
  o.gray = true;
  ScenarioCell tilt(Scenario::grasp, o);
  const auto at = [&](double r, double p) {
    tilt.set_displacement((Eigen::VectorXd(2) << r, p).finished());
    return tilt.sense().images[0].pixels;
  };
  const auto level = at(0, 0);
  EXPECT_NE(at(4, 0), level);
  EXPECT_NE(at(0, 4), level);
  EXPECT_NE(at(4, 0), at(0, 4));
  EXPECT_EQ(at(0, 0), level);
}

// The loop stops on what the robot observes — the predicted correction inside the tolerance,
// confirmed by the force check — and the simulator's true error scores every stop.
TEST(Sim, ObservableStopOnTheHoleCellAgreesWithTheTruth) {
  const TempDir dir("sim_servo");
  ScenarioCell cell(Scenario::hole, {});
  CollectOptions c;
  c.grid = {14, 14};
  collect(cell, c, dir.string());
  SkillOptions so;
  so.eigenspace.components = 5;
  so.basis = {11, 7, 7, 5, 5};
  const SkillModel m = SkillModel::fit(Dataset::open(dir.string()), so);
  ServoOptions sv;
  sv.tolerance = cell.spec().tolerance;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-3.5, 3.5);
  int ok = 0, false_stops = 0;
  for (int t = 0; t < 6; ++t) {
    Eigen::VectorXd start(2);
    start << u(rng), u(rng);
    cell.set_displacement(start);
    cell.establish_contact();
    const ServoSummary r = run_servo(m, cell, sv, &cell);
    ASSERT_EQ(r.true_error.size(), 2);
    if (r.converged()) {
      EXPECT_EQ(r.trace.back().confirmed, std::optional<bool>(true));  // the force check confirmed the stop
      EXPECT_FALSE(r.trace.back().moved);
      EXPECT_TRUE(cell.screw_in_hole());
    }
    false_stops += r.false_stop(sv.tolerance);
    ok += r.converged() && r.truly_within(sv.tolerance);
  }
  EXPECT_GE(ok, 5);
  EXPECT_EQ(false_stops, 0);
}
