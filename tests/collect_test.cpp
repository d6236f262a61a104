// The designs of a collection (Sobol against scipy's known answers, grid order, seeds) and the
// library's recording loop on a Cell that records what it is asked.
#include "eigenskill/collect.hpp"

#include <filesystem>
#include <fstream>

#include "eigenskill/dataset.hpp"
#include "helpers.hpp"

using namespace eigenskill;
using namespace testing_helpers;

TEST(Sobol, EqualsJoeKuoAsScipyGivesIt) {
  // scipy.stats.qmc.Sobol(d=12, scramble=False).random(1024), rows times 1024 (exact)
  const std::pair<int, std::array<int, 12>> known[] = {
      {5, {896, 896, 128, 384, 896, 640, 896, 384, 384, 128, 384, 896}},
      {100, {424, 264, 792, 744, 904, 760, 24, 488, 648, 712, 472, 696}},
      {513, {515, 769, 465, 503, 981, 67, 117, 419, 899, 425, 489, 375}},
      {777, {709, 959, 167, 281, 651, 365, 195, 781, 357, 331, 763, 713}},
      {1000, {225, 99, 531, 693, 287, 929, 47, 921, 513, 71, 87, 261}},
      {1023, {1, 771, 627, 149, 191, 449, 143, 633, 353, 871, 695, 37}}};
  const Eigen::MatrixXd p = sobol_points(1024, 12, 0);  // seed 0: no shift
  for (const auto& [row, want] : known)
    for (int d = 0; d < 12; ++d) EXPECT_EQ(p(row, d) * 1024, want[static_cast<std::size_t>(d)]) << "row " << row << " dim " << d;
}

TEST(Sobol, EveryDimensionIsStratifiedWithAnyShift) {
  // the first 2^k points put exactly one point in each of 2^k equal intervals, per dimension,
  // and a digital shift keeps that; different seeds give different points
  for (std::uint64_t seed : {0, 1, 99}) {
    const Eigen::MatrixXd p = sobol_points(256, 12, seed);
    for (int d = 0; d < 12; ++d) {
      std::vector<int> bins(256, 0);
      for (int i = 0; i < 256; ++i) {
        ASSERT_GE(p(i, d), 0.0);
        ASSERT_LT(p(i, d), 1.0);
        ++bins[static_cast<std::size_t>(p(i, d) * 256)];
      }
      EXPECT_EQ(*std::min_element(bins.begin(), bins.end()), 1) << "seed " << seed << " dim " << d;
    }
  }
  EXPECT_NE(sobol_points(8, 3, 1), sobol_points(8, 3, 2));
  EXPECT_EQ(sobol_points(8, 3, 5), sobol_points(8, 3, 5));
  EXPECT_THROW(sobol_points(8, 13, 1), OptionError);
}

TEST(Design, GridOrderRandomSeedsAndRefusals) {
  const Eigen::Vector3d r(15, 10, 20);
  Design g;
  g.grid = {2, 3, 2};
  const auto poses = g.poses(r);
  ASSERT_EQ(poses.size(), 12u);
  EXPECT_EQ(poses[0], Eigen::Vector3d(-15, -10, -20));  // the last axis fastest
  EXPECT_EQ(poses[1], Eigen::Vector3d(-15, -10, 20));
  EXPECT_EQ(poses[2], Eigen::Vector3d(-15, 0, -20));
  EXPECT_EQ(poses[11], Eigen::Vector3d(15, 10, 20));
  g.more_grids = {{{2, 2, 2}, {0.25}}};
  EXPECT_EQ(g.poses(r).size(), 20u);
  EXPECT_EQ(g.poses(r)[12], Eigen::Vector3d(-3.75, -2.5, -5));
  g.more_grids = {{{2, 2, 2}, {0.2, 1, 0.5}}};  // a scale per axis: y keeps its whole range
  EXPECT_EQ(g.poses(r)[12], Eigen::Vector3d(-3, -10, -10));
  EXPECT_EQ(g.poses(r)[19], Eigen::Vector3d(3, 10, 10));
  EXPECT_NE(g.str().find("more=2,2,2@0.2,1,0.5"), std::string::npos) << g.str();
  g.more_grids = {{{2, 2, 2}, {0.2, 1}}};
  ASSERT_TRUE(g.check(3).has_value());
  EXPECT_NE(g.check(3)->what(), std::string()) << "two scales for three axes";
  EXPECT_NE(std::string(g.check(3)->what()).find("one number or one per axis (3)"), std::string::npos);
  g.more_grids = {{{2, 2, 2}, {0.25}}};
  Design about;  // a grid of about N poses: the same count on every axis
  about.kind = DesignKind::grid;
  about.samples = 125;
  EXPECT_EQ(about.poses(r).size(), 125u);
  for (DesignKind k : {DesignKind::random, DesignKind::sobol}) {
    Design d;
    d.kind = k;
    d.samples = 64;
    d.seed = 3;
    const auto a = d.poses(r), b = d.poses(r);
    ASSERT_EQ(a.size(), 64u);
    for (std::size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i], b[i]);  // reproducible from the seed
      EXPECT_TRUE((a[i].array().abs() <= r.array()).all());
    }
    d.seed = 4;
    EXPECT_NE(d.poses(r)[0], a[0]);
    d.samples = 0;
    EXPECT_THROW(d.poses(r), OptionError);  // a random or Sobol design needs its size
  }
  Design huge;  // finite range and scale whose product overflows: refused before any move
  huge.grid = {2, 2, 2};
  huge.range_scale = 10;
  EXPECT_THROW(huge.poses(Eigen::Vector3d(1e308, 1, 1)), OptionError);
  Design bad;
  bad.grid = {7, 7};
  EXPECT_THROW(bad.poses(r), OptionError);  // one count per axis
  bad.grid = {1, 7, 7};
  EXPECT_THROW(bad.poses(r), OptionError);
  EXPECT_EQ(design_kind_from_string("sobol"), DesignKind::sobol);
  EXPECT_THROW(design_kind_from_string("latin"), OptionError);
  EXPECT_EQ(pose_axes({"x", "yaw"})[1].output, "dth");
  EXPECT_THROW(pose_axes({"x", "x"}), OptionError);
  EXPECT_THROW(pose_axes({"w"}), OptionError);
}

namespace {
// A robot whose image is its pose written into pixels; it logs every move.
class Recorder final : public Cell {
 public:
  Eigen::VectorXd at = Eigen::VectorXd::Zero(2);
  std::vector<Eigen::VectorXd> moves;
  int fail_sense_at = -1, senses = 0;
  Frame sense() override {
    if (senses++ == fail_sense_at) throw Error("camera unplugged");
    Image8 img(8, 4, 1);
    for (int i = 0; i < 32; ++i) img.pixels[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(100 + at[i % 2] * 4 + i);
    return Frame{{img}, {at.sum()}};
  }
  void move(const Eigen::VectorXd& c) override {
    moves.push_back(c);
    at += c;
  }
};
}  // namespace

TEST(Collect, LabelsAreTheMovesBackAndTheRobotEndsAtTheGoal) {
  const TempDir dir("collect_lib");
  CollectPlan plan;
  plan.outputs = {"dx", "dy"};
  plan.units = {"mm", "mm"};
  plan.range = (Eigen::VectorXd(2) << 4, 2).finished();  // not a Vector2d: GCC 12 warns falsely (-Warray-bounds) with AVX-512
  plan.design.grid = {3, 2};
  plan.design.check_frames = 0;  // below: the check frames
  plan.inputs = {"s"};
  Recorder robot;
  const auto report = collect(robot, plan, dir.string());
  EXPECT_EQ(report.frames, 6u);
  EXPECT_EQ(report.goal_change, 0.0);
  EXPECT_TRUE(robot.at.isZero(1e-12));  // back at the goal
  EXPECT_EQ(robot.moves.size(), 7u);    // six poses and the return
  const Dataset d = Dataset::open(dir.string());
  const Eigen::MatrixXd y = d.numeric({"dx", "dy", "s"});
  const auto poses = plan.design.poses(plan.range);
  for (Eigen::Index i = 0; i < 6; ++i) {
    EXPECT_EQ(y.row(i).head(2).transpose(), -poses[static_cast<std::size_t>(i)]);  // the move back to the goal
    EXPECT_DOUBLE_EQ(y(i, 2), poses[static_cast<std::size_t>(i)].sum());     // sensed at that pose
  }
  EXPECT_EQ(d.unit("dx"), "mm");
  // a frame that cannot be taken: the robot is moved back, the frames before it are kept, resume goes on
  const TempDir dir2("collect_lib_fail");
  Recorder broken;
  broken.fail_sense_at = 4;  // the goal frame and three poses, then the camera goes
  // collect's own Error (the cell's, with where it stopped and what it did): no subclass to name
  expect_error<Error>([&] { collect(broken, plan, dir2.string()); },
                      "camera unplugged — at frame 3 of 6; 3 frames are on disk (continue with --resume). "
                      "The robot was moved back to the goal");
  EXPECT_TRUE(broken.at.isZero(1e-12));
  EXPECT_EQ(Dataset::open(dir2.string()).size(), 3u);
  plan.resume = true;
  Recorder again;
  const auto resumed = collect(again, plan, dir2.string());
  EXPECT_EQ(resumed.resumed_from, 3u);
  EXPECT_EQ(resumed.taken, 3u);
  std::ifstream a(dir / "labels.csv"), b(dir2 / "labels.csv");
  EXPECT_EQ(std::string(std::istreambuf_iterator<char>(a), {}), std::string(std::istreambuf_iterator<char>(b), {}));
}

TEST(Collect, CheckFramesFollowTheDesignAtSobolPosesAndResume) {
  Design grid;
  grid.grid = {10, 10};
  EXPECT_EQ(grid.check_count(99), 0u);     // a small design: none
  EXPECT_EQ(grid.check_count(343), 64u);   // 5% of the paper's grid, as a power of two, at least 64
  EXPECT_EQ(grid.check_count(2401), 128u);
  EXPECT_EQ(grid.check_count(100000), 256u);
  Design random = grid;
  random.kind = DesignKind::random, random.samples = 500;
  EXPECT_EQ(random.check_count(500), 0u);  // its folds hold out random poses already
  random.check_frames = 7;
  EXPECT_EQ(random.check_count(500), 7u);
  // a denser grid near the goal (a local scenario) gets check frames in its own box
  Design cascade = grid;
  cascade.more_grids.push_back({{10, 10}, {0.25, 1.0}});
  EXPECT_EQ(cascade.check_count(200), 96u);  // 64 over the whole box, 32 over the near one
  const Eigen::VectorXd box = (Eigen::VectorXd(2) << 8, 4).finished();
  const auto near = cascade.check_poses(box, 200);
  ASSERT_EQ(near.size(), 96u);
  double widest = 0;
  for (std::size_t i = 0; i < 64; ++i) widest = std::max(widest, std::abs(near[i][0]));
  EXPECT_GT(widest, 6.0);  // the first 64 spread over ±8
  for (std::size_t i = 64; i < 96; ++i) {
    EXPECT_LE(std::abs(near[i][0]), 2.0) << i;  // ±0.25 × 8 on x
    EXPECT_LE(std::abs(near[i][1]), 4.0) << i;  // the whole ±4 on y
  }
  grid.check_frames = -2;
  EXPECT_TRUE(grid.check(2).has_value());

  const TempDir dir("collect_check");
  CollectPlan plan;
  plan.outputs = {"dx", "dy"};
  plan.units = {"mm", "mm"};
  plan.range = (Eigen::VectorXd(2) << 4, 2).finished();
  plan.design.grid = {3, 2};
  plan.design.check_frames = 5;
  plan.inputs = {"s"};
  Recorder robot;
  const auto report = collect(robot, plan, dir.string());
  EXPECT_EQ(report.frames, 6u);
  EXPECT_EQ(report.check_frames, 5u);
  EXPECT_EQ(report.taken, 11u);
  EXPECT_TRUE(robot.at.isZero(1e-12));
  EXPECT_EQ(robot.moves.size(), 13u);  // six poses, the return, five check poses, the return
  const Dataset d = Dataset::open(dir.string());
  ASSERT_EQ(d.check_folder(), (dir / "check").string());
  const Dataset c = Dataset::open(d.check_folder());
  ASSERT_EQ(c.size(), 5u);
  // the check poses: a Sobol set in the box, none on the grid, labelled with the move back
  const auto poses = plan.design.check_poses(plan.range, 6);
  ASSERT_EQ(poses.size(), 5u);
  const Eigen::MatrixXd y = c.numeric({"dx", "dy", "s"});
  for (Eigen::Index i = 0; i < 5; ++i) {
    const auto& p = poses[static_cast<std::size_t>(i)];
    EXPECT_EQ(y.row(i).head(2).transpose(), -p);
    EXPECT_DOUBLE_EQ(y(i, 2), p.sum());
    EXPECT_LE(p.cwiseAbs().maxCoeff() / 4, 1.0);
    EXPECT_NE(std::abs(p[0]), 4.0);
  }
  EXPECT_EQ(c.default_outputs(), d.default_outputs());
  // a camera that fails in the check part: the design's frames stay, resume finishes the check set
  const TempDir dir2("collect_check_fail");
  Recorder broken;
  broken.fail_sense_at = 10;  // the goal, six poses, the return; the check goal, one pose; then the camera goes
  expect_error<Error>([&] { collect(broken, plan, dir2.string()); },
                      "the check frames (" + (dir2 / "check").string() +
                          "), after the 6 frames of the design: camera unplugged — at frame 1 of 5; 1 frames are on disk");
  EXPECT_TRUE(broken.at.isZero(1e-12));
  EXPECT_EQ(Dataset::open((dir2 / "check").string()).size(), 1u);
  plan.resume = true;
  Recorder again;
  const auto resumed = collect(again, plan, dir2.string());
  EXPECT_EQ(resumed.taken, 4u);
  EXPECT_EQ(resumed.check_frames, 5u);
  for (const char* f : {"labels.csv", "check/labels.csv"}) {
    std::ifstream a(dir / f), b(dir2 / f);
    EXPECT_EQ(std::string(std::istreambuf_iterator<char>(a), {}), std::string(std::istreambuf_iterator<char>(b), {})) << f;
  }
}
