// The cascade: fit → save → load → predict, controllers compared, diagnostics, model-file faults.
#include "eigenskill/skill.hpp"

#include <cmath>
#include <cstring>
#include <fstream>
#include <limits>
#include <numeric>
#include <source_location>
#include <string_view>

#include "../src/skill/novelty.hpp"
#include "eigenskill/servo.hpp"
#include "helpers.hpp"

using namespace eigenskill;
using namespace testing_helpers;

namespace {
constexpr int W = 48, H = 36;

// Images of a texture displaced by (x, y) pixels and rotated by th; the label is the motion back.
void make_dataset(const std::filesystem::path& dir, int n, std::uint64_t seed, bool grid) {
  DatasetWriter w(dir.string(), {"image"}, {"dx", "dy", "dth"});
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1);
  const int g = grid ? static_cast<int>(std::round(std::cbrt(n))) : 0;
  for (int i = 0; i < n; ++i) {
    double x, y, th;
    if (grid) {
      x = -1 + 2.0 * (i / (g * g)) / (g - 1), y = -1 + 2.0 * ((i / g) % g) / (g - 1), th = -1 + 2.0 * (i % g) / (g - 1);
    } else {
      x = 0.9 * u(rng), y = 0.9 * u(rng), th = 0.9 * u(rng);
    }
    w.add(Frame{{texture(W, H, 4 * x, 4 * y, 0.3 * th)}, {}}, {-x, -y, -th});
  }
  w.finish();
}

struct Fixture : ::testing::Test {
  static void SetUpTestSuite() {
    dir = new TempDir("skill");
    make_dataset(*dir / "train", 343, 1, true);
    make_dataset(*dir / "test", 60, 2, false);
  }
  static void TearDownTestSuite() {
    delete dir;
    dir = nullptr;
  }
  static SkillOptions options(ControllerKind kind, int n = 3) {
    SkillOptions o;
    o.eigenspace.components = n;
    o.controller = kind;
    o.basis = {7, 7, 7, 5, 5};
    return o;
  }
  static TempDir* dir;
};
TempDir* Fixture::dir = nullptr;
}  // namespace

TEST_F(Fixture, BsplineBeatsKnnAndLinearOnHeldOutData) {
  const Dataset train = Dataset::open((*dir / "train").string());
  const Dataset test = Dataset::open((*dir / "test").string());
  double rms[3];
  for (auto kind : {ControllerKind::bspline, ControllerKind::knn, ControllerKind::linear}) {
    const SkillModel m = SkillModel::fit(train, options(kind));
    const auto r = m.evaluate(test);
    EXPECT_EQ(r.outputs, (std::vector<std::string>{"dx", "dy", "dth"}));
    EXPECT_EQ(r.unfamiliar, 0u) << to_string(kind);
    rms[static_cast<int>(kind)] = r.rms.norm();
  }
  EXPECT_LT(rms[0], rms[1]) << "bspline " << rms[0] << " knn " << rms[1];
  EXPECT_LT(rms[0], rms[2]) << "bspline " << rms[0] << " linear " << rms[2];
  EXPECT_LT(rms[0], 0.1);  // of a label range of ±0.9
}

// ---- one property battery, run against every controller of the cascade
class EveryController : public Fixture, public ::testing::WithParamInterface<ControllerKind> {};

TEST_P(EveryController, CloneEqualsTheOriginal) {
  const SkillModel m = SkillModel::fit(Dataset::open((*dir / "train").string()), options(GetParam()));
  const auto clone = m.controller().clone();
  EXPECT_EQ(clone->kind(), GetParam());
  EXPECT_EQ(clone->inputs(), m.controller().inputs());
  EXPECT_EQ(clone->outputs(), m.controller().outputs());
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-3, 3);
  double p[3], a[3], b[3];
  for (int t = 0; t < 50; ++t) {
    for (double& v : p) v = u(rng);
    EXPECT_EQ(m.controller().evaluate(p, a), clone->evaluate(p, b));
    for (int o = 0; o < 3; ++o) EXPECT_EQ(a[o], b[o]);
  }
}

TEST_P(EveryController, EvaluateIsNoexceptAndReportsInputsOutsideTheTrainedRegion) {
  const SkillModel m = SkillModel::fit(Dataset::open((*dir / "train").string()), options(GetParam()));
  const Controller& c = m.controller();
  double y[3];
  static_assert(noexcept(c.evaluate(nullptr, y)), "the online call must not throw");
  const Eigen::MatrixXd& P = m.training_projections();
  for (int j = 0; j < c.inputs(); ++j) {
    Eigen::VectorXd p = P.colwise().mean().transpose();  // inside the trained region
    EXPECT_EQ(c.evaluate(p.data(), y), 0u);
    p[j] = P.col(j).maxCoeff() + 10 * (P.col(j).maxCoeff() - P.col(j).minCoeff());
    EXPECT_EQ(c.evaluate(p.data(), y), 1u << j) << "component " << j;
    for (int o = 0; o < 3; ++o) EXPECT_TRUE(std::isfinite(y[o]));
  }
}

TEST_P(EveryController, SaveLoadPredictIsBitIdentical) {
  const Dataset train = Dataset::open((*dir / "train").string());
  const Dataset test = Dataset::open((*dir / "test").string());
  const SkillModel m = SkillModel::fit(train, options(GetParam()));
  const std::string path = (*dir / ("m_" + to_string(GetParam()) + ".esk")).string();
  m.save(path);
  for (const auto& f : std::filesystem::directory_iterator(*dir))  // no temporary left behind
    EXPECT_EQ(f.path().filename().string().find(".m_"), std::string::npos) << f.path();
  const SkillModel l = SkillModel::load(path);
  Prediction a = m.make_prediction(), b = l.make_prediction();
  for (std::size_t i = 0; i < test.size(); ++i) {
    const Frame f = m.load_frame(test, i);
    ASSERT_EQ(m.predict(f, a), l.predict(f, b));
    EXPECT_TRUE((a.action.array() == b.action.array()).all()) << to_string(GetParam()) << " row " << i;
    EXPECT_EQ(a.residual, b.residual);
    EXPECT_EQ(a.outside_mask, b.outside_mask);
  }
  EXPECT_EQ(l.data_fingerprint(), m.data_fingerprint());
  EXPECT_EQ(l.training_report(), m.training_report());
  EXPECT_EQ(l.fit_summary().validation_rms, m.fit_summary().validation_rms);
  EXPECT_EQ(serialise(l), serialise(m));  // what is loaded is what was saved, field for field
}

INSTANTIATE_TEST_SUITE_P(Controllers, EveryController,
                         ::testing::Values(ControllerKind::bspline, ControllerKind::knn, ControllerKind::linear),
                         [](const ::testing::TestParamInfo<ControllerKind>& p) { return to_string(p.param); });

TEST_F(Fixture, SameDataSameModelBytes) {
  const Dataset train = Dataset::open((*dir / "train").string());
  SkillOptions o = options(ControllerKind::bspline);
  o.eigenspace.solver = Solver::randomized;
  EXPECT_EQ(serialise(SkillModel::fit(train, o)), serialise(SkillModel::fit(train, o)));
}

TEST_F(Fixture, UnfamiliarAndBadPatternsAreFlagged) {
  const Dataset train = Dataset::open((*dir / "train").string());
  const SkillModel m = SkillModel::fit(train, options(ControllerKind::bspline));
  Prediction p = m.make_prediction();
  Image8 other(W, H, 1);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) other.at(x, y) = static_cast<std::uint8_t>(((x / 6 + y / 6) % 2) ? 230 : 20);
  EXPECT_EQ(m.predict(Frame{{other}, {}}, p), PredictStatus::unfamiliar_pattern);
  EXPECT_TRUE(p.residual > m.novelty().residual_threshold || p.distance > m.novelty().distance_threshold);
  EXPECT_NE(p.refused_by, NoveltyTest::none);
  EXPECT_EQ(m.predict(Frame{{texture(W, H, 1, 1, 0.1)}, {}}, p), PredictStatus::ok);
  EXPECT_EQ(m.predict(Frame{{Image8(W + 1, H, 1, 100)}, {}}, p), PredictStatus::bad_input);
  EXPECT_EQ(p.pattern, PatternStatus::wrong_size);
  EXPECT_EQ(m.predict(Frame{{Image8(W, H, 1, 0)}, {}}, p), PredictStatus::bad_input);
  EXPECT_EQ(p.pattern, PatternStatus::no_energy);
  // far outside the training displacements: the components leave the trained region and the
  // pattern leaves the eigenspace — refused as unfamiliar
  EXPECT_EQ(m.predict(Frame{{texture(W, H, 14, -14, 0.9)}, {}}, p), PredictStatus::unfamiliar_pattern);
}

TEST_F(Fixture, CorruptModelFilesAreRefusedWithAReason) {
  const Dataset train = Dataset::open((*dir / "train").string());
  const auto bytes = serialise(SkillModel::fit(train, options(ControllerKind::linear)));
  // b must be refused with a ModelFileError that names the file ("m.esk") and says why
  auto refused = [](const std::vector<std::uint8_t>& b, std::string_view why,
                    std::source_location at = std::source_location::current()) {
    const std::string m = expect_error<ModelFileError>([&] { deserialise(b, "m.esk"); }, why, at);
    if (!m.empty()) {
      EXPECT_NE(m.find("m.esk"), std::string::npos) << "line " << at.line() << ": " << m;
    }
  };
  EXPECT_NO_THROW(deserialise(bytes, "m.esk"));
  auto wrong_magic = bytes;
  wrong_magic[0] = 'X';
  refused(wrong_magic, "not an eigenskill model (wrong magic)");
  auto newer = bytes;
  newer[8] = 9;
  refused(newer, "format version 9 is newer than this eigenskill reads (4); upgrade eigenskill");
  auto truncated = bytes;
  truncated.resize(bytes.size() / 2);
  refused(truncated, "checksum mismatch: the file is corrupt or truncated");
  refused(std::vector<std::uint8_t>(bytes.begin(), bytes.begin() + 10), "truncated (10 bytes)");
  for (std::size_t at : {std::size_t{40}, bytes.size() / 2, bytes.size() - 10}) {
    SCOPED_TRACE("bit flipped at " + std::to_string(at));
    auto flipped = bytes;
    flipped[at] ^= 0x10;
    refused(flipped, "checksum mismatch");
  }
  expect_error<ModelFileError>([&] { SkillModel::load((*dir / "absent.esk").string()); }, "absent.esk': cannot open");
}

TEST_F(Fixture, BadTrainingRequestsAreRefused) {
  const Dataset train = Dataset::open((*dir / "train").string());
  SkillOptions o = options(ControllerKind::bspline);
  o.outputs = {"dx", "nope"};
  expect_error<DatasetError>([&] { SkillModel::fit(train, o); }, "no numeric column 'nope' (numeric columns: dx,dy,dth)");
  o = options(ControllerKind::bspline);
  o.basis = {7, 7};
  expect_error<OptionError>([&] { SkillModel::fit(train, o); }, "SkillOptions.basis: 2 counts for 3 controller inputs");
  o = options(ControllerKind::bspline, 0);
  expect_error<OptionError>([&] { SkillModel::fit(train, o); },  // images need PCA
                            "EigenspaceOptions.components: 0 (no PCA) works on numeric inputs only, but the dataset has images");
  o = options(ControllerKind::bspline, 9);
  expect_error<OptionError>([&] { SkillModel::fit(train, o); }, "EigenspaceOptions.components: must be auto (-1) or in 0..8");
  o = options(ControllerKind::bspline);
  o.inputs = {"dx"};
  o.outputs = {"dx"};
  expect_error<OptionError>([&] { SkillModel::fit(train, o); }, "SkillOptions.outputs: column 'dx' is both an input and an output");
}

TEST(SkillNumeric, PlainCsvWithoutPca) {
  const TempDir dir("skill_csv");
  {
    std::ofstream f(dir / "f.csv");
    f << "x1,x2,y\n";
    for (int i = 0; i < 20; ++i)
      for (int j = 0; j < 20; ++j) f << i / 19.0 << "," << j / 19.0 << "," << std::sin(3 * i / 19.0) + j / 19.0 << "\n";
  }
  const Dataset d = Dataset::open((dir / "f.csv").string());
  SkillOptions o;
  o.eigenspace.components = 0;
  o.inputs = {"x1", "x2"};
  o.basis = {9, 4};
  const SkillModel m = SkillModel::fit(d, o);
  EXPECT_EQ(m.output_columns(), std::vector<std::string>{"y"});
  const auto r = m.evaluate(d);
  EXPECT_LT(r.rms[0], 2e-3);
  m.save((dir / "m.esk").string());
  const SkillModel l = SkillModel::load((dir / "m.esk").string());
  EXPECT_EQ(l.evaluate(d).rms[0], r.rms[0]);
}

// §6 local scenarios that narrow some outputs only (scenario_outputs): the fine model takes the
// frames near the goal in dx with every dz, its range is ±(0.2, 1) and it answers whatever the
// coarse dz — where a scenario narrowing both would leave a large dz to the coarse model. The
// whole-range model is fitted on the frames outside the fine range, and its answers hold dz (0):
// dz is the fine model's to answer.
TEST(SkillNumeric, ScenarioOutputsNarrowOnlyTheNamedOutputs) {
  const TempDir dir("skill_scenario_outputs");
  {
    std::ofstream f(dir / "f.csv");
    f << "x,z,dx,dz\n";
    auto row = [&](double x, double z) { f << x << "," << z << "," << -x << "," << -z << "\n"; };
    for (int i = 0; i <= 8; ++i)
      for (int j = 0; j <= 8; ++j) row(-1 + i / 4.0, -1 + j / 4.0);  // the whole range: x = 0 is in dx's ±0.2
    for (int i = 0; i <= 4; ++i)
      for (int j = 0; j <= 40; ++j) row(-0.2 + i / 10.0, -1 + j / 20.0);  // dense near the goal in x, every z
  }
  const Dataset d = Dataset::open((dir / "f.csv").string());
  SkillOptions o;
  o.eigenspace.components = 0;
  o.inputs = {"x", "z"};
  o.basis = {5, 5};
  o.scenarios = {0.2};
  o.scenario_outputs = {"dx"};
  const SkillModel m = SkillModel::fit(d, o);
  ASSERT_EQ(m.scenarios().size(), 1u);
  const auto& sc = m.scenarios()[0];
  EXPECT_NEAR(sc.half_width[0], 0.2, 1e-12);
  EXPECT_NEAR(sc.half_width[1], 1.0, 1e-12);
  EXPECT_EQ(sc.model->fit_summary().frames, 9u + 205u);
  EXPECT_NEAR(sc.gate[0], 0.16, 1e-12);
  EXPECT_TRUE(std::isinf(sc.gate[1]));
  const std::vector<double> near_x_far_z = {0.05, 0.9};
  Prediction p = m.make_prediction();
  EXPECT_EQ(m.predict(Frame{{}, near_x_far_z}, p), PredictStatus::ok);
  EXPECT_EQ(p.scenario, 1) << "dz is not narrowed: the fine model answers at any depth";
  EXPECT_NEAR(p.action[1], -0.9, 0.05);
  EXPECT_EQ(m.fit_summary().frames, 81u - 9u) << "the whole-range model: the frames outside the fine range";
  Prediction far = m.make_prediction();
  EXPECT_EQ(m.predict(Frame{{}, {0.9, 0.5}}, far), PredictStatus::ok);
  EXPECT_EQ(far.scenario, 0);
  EXPECT_NEAR(far.action[0], -0.9, 0.05);
  EXPECT_EQ(far.action[1], 0.0) << "the coarse answer holds dz";
  m.save((dir / "m.esk").string());
  const SkillModel l = SkillModel::load((dir / "m.esk").string());
  ASSERT_EQ(l.scenarios().size(), 1u);
  EXPECT_TRUE(std::isinf(l.scenarios()[0].gate[1]));
  Prediction q = l.make_prediction();
  l.predict(Frame{{}, near_x_far_z}, q);
  EXPECT_EQ(q.scenario, 1);
  EXPECT_EQ(q.action, p.action);

  o.scenario_outputs.clear();  // both narrowed: the fine model has x and z within ±0.2 only
  const SkillModel both = SkillModel::fit(d, o);
  Prediction r = both.make_prediction();
  both.predict(Frame{{}, near_x_far_z}, r);
  EXPECT_EQ(r.scenario, 0);
  EXPECT_EQ(both.fit_summary().frames, 81u + 205u) << "scenarios that narrow every output: the whole-range model takes all";
  o.scenario_outputs = {"dq"};
  expect_error<OptionError>([&] { SkillModel::fit(d, o); }, "'dq' is not one of the outputs (dx, dz)");
}

namespace {
// 400 noisy samples (σ 0.05) of a smooth function of (x1, x2) on [0, 1]², and 4,000 exact ones.
void write_smooth_csv(const std::filesystem::path& file, int n, double noise, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> e(0, noise > 0 ? noise : 1);
  std::ofstream f(file);
  f.precision(17);
  f << "x1,x2,y\n";
  for (int i = 0; i < n; ++i) {
    const double a = u(rng), b = u(rng);
    f << a << "," << b << "," << std::sin(2 * M_PI * a) * std::cos(M_PI * b) + 0.5 * b * b + (noise > 0 ? e(rng) : 0) << "\n";
  }
}
}  // namespace

// #14: the default least squares (smoothness by leave-one-out, knots over the data range) on a plain
// numeric 7×7 fit comes within 10% of the best test RMS any smoothness gives on that grid
// (found by a scan of 14 values on the exact test set); with the known domain too.
TEST(SkillNumeric, DefaultSmoothnessIsNearTheBestForTheGrid) {
  const TempDir dir("skill_gcv");
  write_smooth_csv(dir / "train.csv", 400, 0.05, 3);
  write_smooth_csv(dir / "test.csv", 4000, 0, 4);
  const Dataset train = Dataset::open((dir / "train.csv").string()), test = Dataset::open((dir / "test.csv").string());
  for (const bool domain : {false, true}) {
    SkillOptions o;
    o.eigenspace.components = 0;
    o.inputs = {"x1", "x2"};
    o.basis = {7, 7};
    if (domain) o.domain = {{"x1", 0, 1}, {"x2", 0, 1}};
    const double by_default = SkillModel::fit(train, o).evaluate(test).rms[0];
    double best = std::numeric_limits<double>::infinity();
    o.training.choose_smoothness = false;
    for (const double sm : {0.0, 1e-6, 1e-5, 1e-4, 3e-4, 1e-3, 2e-3, 3e-3, 5e-3, 1e-2, 2e-2, 3e-2, 1e-1, 1.0})
      o.training.smoothness = sm, best = std::min(best, SkillModel::fit(train, o).evaluate(test).rms[0]);
    EXPECT_LT(by_default, 1.10 * best) << (domain ? "with" : "without") << " the domain";
    EXPECT_GT(by_default, 0.999 * best);  // the scan picked on the test set itself: the default cannot be clearly better
  }
}

// --domain: the knots span exactly the given range; training values outside it and unknown
// inputs are refused by name.
TEST(SkillNumeric, KnownDomainSetsTheKnotRange) {
  const TempDir dir("skill_domain");
  write_smooth_csv(dir / "train.csv", 200, 0.0, 5);
  const Dataset d = Dataset::open((dir / "train.csv").string());
  SkillOptions o;
  o.eigenspace.components = 0;
  o.inputs = {"x1", "x2"};
  o.basis = {6, 5};
  o.domain = {{"x2", -1, 2}};
  const SkillModel m = SkillModel::fit(d, o);
  const auto& b = dynamic_cast<const BsplineSkillController&>(m.controller()).bspline();
  EXPECT_EQ(b.knots()[1].knots().front(), -1.0);
  EXPECT_EQ(b.knots()[1].knots().back(), 2.0);
  EXPECT_LT(b.knots()[0].knots().front(), 0.0);  // x1: the data range widened by the margin
  EXPECT_GT(b.knots()[0].knots().front(), -0.06);
  o.domain = {{"x2", 0.2, 1}};  // the data reach below 0.2
  const std::string outside =
      expect_error<OptionError>([&] { SkillModel::fit(d, o); }, "SkillOptions.domain: input 'x2' has training values in ");
  EXPECT_NE(outside.find("outside its domain 0.2:1"), std::string::npos) << outside;
  o.domain = {{"x3", 0, 1}};
  expect_error<OptionError>([&] { SkillModel::fit(d, o); }, "SkillOptions.domain: 'x3' is not a controller input (x1,x2)");
  o.domain = {{"x1", 1, 0}};
  EXPECT_TRUE(o.check().has_value());
  expect_error<OptionError>([&] { set_skill_option(o, "domain", "x1=0"); }, "domain: 'x1=0' is not NAME=LO:HI");
  set_skill_option(o, "domain", "x1=0:1,x2=-1:2");
  EXPECT_EQ(get_skill_option(o, "domain"), "x1=0:1,x2=-1:2");
}

// --auto: every candidate is tried and scored by its own k-fold validation error; the one kept
// is the best of them, and the model is the one a plain fit with that choice gives.
TEST_F(Fixture, AutoSelectKeepsTheCandidateWithTheLeastValidationError) {
  make_dataset(*dir / "auto", 125, 3, true);  // small, and few folds: this runs under the sanitizers too
  const Dataset train = Dataset::open((*dir / "auto").string());
  SkillOptions o;
  o.auto_select = true;
  o.validation_folds = 3;
  o.novelty_folds = 0;
  const SkillModel m = SkillModel::fit(train, o);
  const auto& c = m.fit_summary().candidates;
  ASSERT_EQ(c.size(), 6u);  // n = 3, 5, 7, each with the default grid and one 2/3 as fine
  int chosen = -1;
  for (std::size_t i = 0; i < c.size(); ++i) {
    if (c[i].chosen) chosen = static_cast<int>(i);
    EXPECT_EQ(c[i].validation_rms.size(), 3);
  }
  ASSERT_GE(chosen, 0);
  for (const auto& x : c) EXPECT_LE(c[static_cast<std::size_t>(chosen)].score, x.score);
  EXPECT_EQ(m.components(), c[static_cast<std::size_t>(chosen)].components);
  SkillOptions plain;
  plain.validation_folds = 3;
  plain.novelty_folds = 0;
  plain.eigenspace.components = c[static_cast<std::size_t>(chosen)].components;
  plain.basis = c[static_cast<std::size_t>(chosen)].basis;
  const SkillModel p = SkillModel::fit(train, plain);
  EXPECT_EQ(p.fit_summary().validation_rms, m.fit_summary().validation_rms);
  o.controller = ControllerKind::knn;
  expect_error<OptionError>([&] { SkillModel::fit(train, o); },
                            "SkillOptions.auto_select: chooses the B-spline's eigenvectors and basis; use it with --controller bspline");
}

namespace {
// A cell whose sensor is the texture camera of the fixture: the pose is (x, y, th) in label units.
class TextureCell final : public Cell, public GroundTruth {
 public:
  explicit TextureCell(Eigen::Vector3d pose) : pose_(std::move(pose)) {}
  Frame sense() override {
    ++senses;
    return Frame{{texture(W, H, 4 * pose_[0], 4 * pose_[1], 0.3 * pose_[2])}, {}};
  }
  void move(const Eigen::VectorXd& c) override {
    ++moves;
    pose_ += c;
  }
  Eigen::VectorXd pose_error() const override { return pose_; }
  int senses = 0, moves = 0;

 private:
  Eigen::Vector3d pose_;
};
}  // namespace

TEST_F(Fixture, ServoLoopStopsOnThePredictedCorrection) {
  const Dataset train = Dataset::open((*dir / "train").string());
  const SkillModel m = SkillModel::fit(train, options(ControllerKind::bspline));
  ServoOptions so;
  so.tolerance = Eigen::Vector3d::Constant(0.05);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-0.8, 0.8);
  int ok = 0;
  for (int t = 0; t < 10; ++t) {
    TextureCell cell(Eigen::Vector3d(u(rng), u(rng), u(rng)));
    const ServoSummary r = run_servo(m, cell, so, &cell);
    EXPECT_EQ(cell.moves, r.steps);  // the loop's count of correction steps is what the robot did
    EXPECT_EQ(cell.senses, static_cast<int>(r.trace.size()));
    if (r.converged()) {  // the stop rule: the last prediction inside the tolerance, and no move on it
      EXPECT_LE((r.trace.back().action.array().abs() - so.tolerance.array()).maxCoeff(), 0.0);
      EXPECT_FALSE(r.trace.back().moved);
      EXPECT_EQ(r.true_error, cell.pose_error());
    }
    ok += r.converged() && r.truly_within(so.tolerance);
  }
  EXPECT_GE(ok, 9);
  // a frame unlike the training data stops the loop before any move
  class Covered final : public Cell {
   public:
    Frame sense() override {
      Image8 checker(W, H, 1);
      for (int y = 0; y < H; ++y)
        for (int x = 0; x < W; ++x) checker.at(x, y) = ((x / 6 + y / 6) % 2) ? 230 : 20;
      return Frame{{checker}, {}};
    }
    void move(const Eigen::VectorXd&) override { ++moves; }
    int moves = 0;
  } covered;
  const ServoSummary r = run_servo(m, covered, so);
  EXPECT_EQ(r.reason, StopReason::unfamiliar);
  EXPECT_EQ(covered.moves, 0);
  EXPECT_EQ(r.true_error.size(), 0);  // no ground truth given: nothing to score
  ServoOptions bad = so;
  bad.tolerance = Eigen::VectorXd::Constant(2, 0.1);
  TextureCell cell(Eigen::Vector3d::Zero());
  expect_error<OptionError>([&] { run_servo(m, cell, bad); }, "ServoOptions.tolerance: 2 values for a model with 3 outputs");
}

TEST_F(Fixture, ServoLoopNeverMovesOnARefusedFrame) {
  const SkillModel m = SkillModel::fit(Dataset::open((*dir / "train").string()), options(ControllerKind::bspline));
  ServoOptions so;
  so.tolerance = Eigen::Vector3d::Constant(1e-6);  // never reached: only the refusal can stop the loop early
  // genuine frames for two moves, then the camera is covered (a uniform gray frame)
  class CoveredLater final : public Cell {
   public:
    Frame sense() override {
      if (sensed++ < 2) return Frame{{texture(W, H, 2.0, -1.0, 0.1)}, {}};
      return Frame{{Image8(W, H, 1, 128)}, {}};
    }
    void move(const Eigen::VectorXd&) override { ++moves; }
    int sensed = 0, moves = 0;
  } cell;
  const ServoSummary r = run_servo(m, cell, so);
  EXPECT_EQ(r.reason, StopReason::unfamiliar);
  EXPECT_EQ(cell.moves, 2);
  ASSERT_EQ(r.trace.size(), 3u);
  EXPECT_EQ(r.trace.back().status, PredictStatus::unfamiliar_pattern);
  EXPECT_FALSE(r.trace.back().moved);
  for (const auto& st : r.trace) EXPECT_EQ(st.moved, st.status != PredictStatus::unfamiliar_pattern);
}

TEST_F(Fixture, NoveltyTestsAreCalibratedOnHeldOutFrames) {
  const Dataset train = Dataset::open((*dir / "train").string());
  SkillOptions o = options(ControllerKind::bspline);
  o.novelty_components = 12;
  o.projection = Projection::float32;  // the distances below are compared with float projections
  const SkillModel m = SkillModel::fit(train, o);
  const Novelty& nv = m.novelty();
  ASSERT_EQ(nv.components, 12);
  EXPECT_EQ(m.eigenspace().components(), 12);
  EXPECT_EQ(m.components(), 3);
  EXPECT_EQ(nv.folds, 5);
  // the controller sees the same first n eigenvectors as a fit with n alone
  SkillOptions small = o;
  small.novelty_components = 0;
  const SkillModel s = SkillModel::fit(train, small);
  EXPECT_EQ(s.eigenspace().components(), 3);
  EXPECT_LE(largest_principal_angle(m.eigenspace().eigenvectors().leftCols(3).cast<double>(),
                                    s.eigenspace().eigenvectors().cast<double>()), 1e-4);
  // on this grid design the stated false-refusal rate is the share of frames between the grid
  // points beyond a threshold (each with its grid point's held-out residual)
  const auto k = nv.held_out.rows();
  ASSERT_EQ(k, static_cast<Eigen::Index>(train.size()));
  const auto between = detail::between_sample_distances(nv.projections, train.numeric(m.output_columns()), 4);
  ASSERT_EQ(between.size(), 4 * train.size()) << "every frame of a full grid has a neighbour on each axis";
  int beyond = 0, held_beyond = 0;
  for (const auto& b : between) beyond += nv.held_out(b.frame, 0) > nv.residual_threshold || b.distance > nv.distance_threshold;
  for (Eigen::Index i = 0; i < k; ++i) held_beyond += nv.held_out(i, 1) > nv.distance_threshold;
  EXPECT_DOUBLE_EQ(nv.false_refusal, static_cast<double>(beyond) / static_cast<double>(between.size()));
  EXPECT_LE(nv.false_refusal, 0.02 + 2.0 / k);  // two tests at their (interpolated) 99th percentiles
  EXPECT_LE(held_beyond, 0.01 * k + 1) << "the grid points themselves stay accepted";
  // held out, a frame lies farther from the eigenspace than it does inside the fit that saw it
  Prediction p = m.make_prediction();
  std::vector<double> own;
  for (std::size_t i = 0; i < train.size(); ++i) {
    ASSERT_NE(m.predict(m.load_frame(train, i), p), PredictStatus::bad_input);
    own.push_back(p.residual);
    EXPECT_NEAR(p.distance, 0.0, 1e-3);  // a training frame is its own nearest training projection
  }
  EXPECT_GT(nv.held_out.col(0).mean(), std::accumulate(own.begin(), own.end(), 0.0) / own.size());
  // online, the distance is the brute-force nearest training projection
  const Frame f = Frame{{texture(W, H, 1.3, -2.1, 0.05)}, {}};
  m.predict(f, p);
  double best = INFINITY;
  const Eigen::VectorXf q = [&] {
    Eigen::VectorXf x(m.preprocessor().dim());
    m.preprocessor().apply(f, std::span<float>(x.data(), static_cast<std::size_t>(x.size())));
    return m.eigenspace().project(x);
  }();
  for (Eigen::Index i = 0; i < k; ++i) best = std::min(best, (nv.projections.row(i).transpose() - q.cast<double>()).norm());
  EXPECT_NEAR(p.distance, best, 1e-6 * (1 + best));
  EXPECT_EQ(p.status, PredictStatus::ok);
}

// #29: a grid whose third axis the camera barely resolves (a turn of 0.01 rad over the range, as
// depth seen from above): a held-out grid point keeps its near-duplicate neighbours along that axis,
// and thresholds from held-out frames alone refused most frames at poses between the grid points.
// Calibrated between the samples too, random off-grid poses are accepted at about the stated rate,
// a checkerboard (another scene) is still refused, and the stated validation error is not 10× low.
TEST(Novelty, FramesBetweenGridPointsAreAcceptedAtTheStatedRate) {
  const TempDir dir("skill_between");
  auto write = [&](const std::string& name, bool grid) {
    DatasetWriter w((dir / name).string(), {"image"}, {"dx", "dy", "dz"});
    std::mt19937_64 rng(name == "train" ? 1 : 2);
    std::uniform_real_distribution<double> u(-0.95, 0.95);
    for (int i = 0; i < (grid ? 7 * 7 * 5 : 150); ++i) {
      const double x = grid ? -1 + (i / 35) / 3.0 : u(rng), y = grid ? -1 + ((i / 5) % 7) / 3.0 : u(rng),
                   z = grid ? -1 + (i % 5) / 2.0 : u(rng);
      w.add(Frame{{texture(W, H, 4 * x, 4 * y, 0.01 * z)}, {}}, {-x, -y, -z});
    }
    w.finish();
  };
  write("train", true);
  write("test", false);
  SkillOptions o;
  o.eigenspace.components = 3;
  o.basis = {7, 7, 5};
  const SkillModel m = SkillModel::fit(Dataset::open((dir / "train").string()), o);
  const Dataset test = Dataset::open((dir / "test").string());
  Prediction p = m.make_prediction();
  int refused = 0;
  for (std::size_t i = 0; i < test.size(); ++i) refused += m.predict(m.load_frame(test, i), p) == PredictStatus::unfamiliar_pattern;
  const double measured = static_cast<double>(refused) / static_cast<double>(test.size());
  EXPECT_LE(measured, m.novelty().false_refusal + 0.03) << refused << " of " << test.size() << " refused";
  // the validation folds keep a line along the barely resolved axis together, so the stated error is
  // not the near-duplicates' (it was 1/10 of the error between the grid points)
  const auto test_rms = m.evaluate(test).rms;
  const auto& stated = m.fit_summary().validation_rms;
  ASSERT_EQ(stated.size(), 3);
  for (int j = 0; j < 2; ++j) EXPECT_LT(test_rms[j], 3 * stated[j]) << "output " << j << ": stated " << stated[j];
  Image8 other(W, H, 1);
  for (int y = 0; y < H; ++y)
    for (int x = 0; x < W; ++x) other.at(x, y) = static_cast<std::uint8_t>(((x / 6 + y / 6) % 2) ? 230 : 20);
  EXPECT_EQ(m.predict(Frame{{other}, {}}, p), PredictStatus::unfamiliar_pattern);
}

// The cascade of docs/robot-adapter.md on images: a coarse 7×7×5 grid and a fine 5×5×5 one near
// the goal in x, y with every z, where z barely changes the image (as depth under a hand camera).
// The fine model answers near the goal whatever z is; far from it the coarse model answers and holds
// dz (0); another scene is refused; the answers survive save and load.
TEST(SkillImages, APartialCascadeAnswersNearTheGoalAtAnyDepth) {
  const TempDir dir("skill_cascade");
  {
    DatasetWriter w((dir / "train").string(), {"image"}, {"dx", "dy", "dz"});
    auto add = [&](double x, double y, double z) { w.add(Frame{{texture(W, H, 4 * x, 4 * y, 0.01 * z)}, {}}, {-x, -y, -z}); };
    for (int i = 0; i < 7 * 7 * 5; ++i) add(-1 + (i / 35) / 3.0, -1 + ((i / 5) % 7) / 3.0, -1 + (i % 5) / 2.0);
    for (int i = 0; i < 5 * 5 * 5; ++i) add(-0.2 + (i / 25) / 10.0, -0.2 + ((i / 5) % 5) / 10.0, -1 + (i % 5) / 2.0);
    w.finish();
  }
  SkillOptions o;
  o.eigenspace.components = 3;
  o.basis = {7, 7, 5};
  o.scenarios = {0.2};
  o.scenario_outputs = {"dx", "dy"};
  const SkillModel m = SkillModel::fit(Dataset::open((dir / "train").string()), o);
  ASSERT_EQ(m.scenarios().size(), 1u);
  EXPECT_EQ(m.fit_summary().frames, 7u * 7u * 5u - 5u) << "the whole-range model: the frames outside the fine range";
  m.save((dir / "m.esk").string());
  const SkillModel l = SkillModel::load((dir / "m.esk").string());
  for (const SkillModel* model : {&m, &l}) {
    Prediction p = model->make_prediction();
    for (const double z : {-0.9, 0.0, 0.7}) {
      EXPECT_EQ(model->predict(Frame{{texture(W, H, 4 * 0.07, 4 * -0.05, 0.01 * z)}, {}}, p), PredictStatus::ok) << z;
      EXPECT_EQ(p.scenario, 1) << "near the goal in x, y at z " << z;
      EXPECT_NEAR(p.action[0], -0.07, 0.05);
    }
    EXPECT_EQ(model->predict(Frame{{texture(W, H, 4 * 0.8, 4 * 0.6, 0.01 * 0.3)}, {}}, p), PredictStatus::ok);
    EXPECT_EQ(p.scenario, 0);
    EXPECT_NEAR(p.action[0], -0.8, 0.2);
    EXPECT_EQ(p.action[2], 0.0) << "the coarse answer holds dz";
    Image8 other(W, H, 1);
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) other.at(x, y) = static_cast<std::uint8_t>(((x / 6 + y / 6) % 2) ? 230 : 20);
    EXPECT_EQ(model->predict(Frame{{other}, {}}, p), PredictStatus::unfamiliar_pattern);
  }
}

// Between the samples of a grid, closed form: projections equal to the poses (a linear camera) on
// a 4 × 3 grid, steps 2 and 1: a pose u ∈ [0, ½]² of a step towards the neighbours has its own
// grid point nearest, at distance ‖(2u₁, u₂)‖ — every sample within ½‖(2, 1)‖ and above 0; a
// random design has no grid neighbours, and no samples.
TEST(Novelty, BetweenSampleDistancesOnALinearGrid) {
  Eigen::MatrixXd Y(12, 2);
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 3; ++j) Y.row(i * 3 + j) << 2.0 * i, 1.0 * j;
  const auto b = detail::between_sample_distances(Y, Y, 5);
  ASSERT_EQ(b.size(), 60u);
  for (const auto& s : b) {
    EXPECT_GT(s.distance, 0);
    EXPECT_LE(s.distance, 0.5 * std::sqrt(5.0) + 1e-6);
  }
  EXPECT_EQ(b.front().frame, 0);
  EXPECT_EQ(b.back().frame, 11);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::MatrixXd R(40, 3);
  for (Eigen::Index i = 0; i < R.size(); ++i) R.data()[i] = u(rng);
  EXPECT_TRUE(detail::between_sample_distances(R, R, 4).empty());
}

TEST(Novelty, NearestDistanceIsTheBruteForceMinimumForAnyRowCount) {
  // the distance test's blocks of 64 rows padded with +inf: row counts around a block, every
  // column count, the nearest row anywhere (also in the last, partial block)
  // and at any scale (the squares of projections of 1e20 overflow float, those of 1e-25 vanish)
  std::mt19937_64 rng(12);
  std::normal_distribution<double> g0(0, 3);
  for (const double scale : {1.0, 1e20, 1e-25}) {
    for (const Eigen::Index k : {1, 2, 63, 64, 65, 130, 400})
      for (const Eigen::Index N : {1, 5, 20}) {
        const auto g = [&](std::mt19937_64& r) { return scale * g0(r); };
        Eigen::MatrixXd P(k, N);
        for (Eigen::Index i = 0; i < P.size(); ++i) P.data()[i] = g(rng);
        const Eigen::MatrixXf R = detail::distance_rows(P);
        for (int t = 0; t < 5; ++t) {
          Eigen::VectorXf p(N);
          const Eigen::Index near = static_cast<Eigen::Index>(rng() % static_cast<std::uint64_t>(k));
          for (Eigen::Index j = 0; j < N; ++j) p[j] = static_cast<float>(t == 0 ? P(near, j) : P(near, j) + 0.1 * g(rng));
          const double best = std::sqrt((P.rowwise() - p.cast<double>().transpose()).rowwise().squaredNorm().minCoeff());
          EXPECT_NEAR(detail::nearest_distance(R, N, p.data()), best, 1e-5 * (scale + best)) << k << " rows, " << N << " columns, scale " << scale;
        }
      }
  }
  const float p[1] = {1};
  EXPECT_EQ(detail::nearest_distance(detail::distance_rows(Eigen::MatrixXd(0, 1)), 1, p), 0.0);  // no training projections
}

TEST_F(Fixture, AFrameInsideTheEigenspaceButFarFromTrainingIsRefusedByDistance) {
  // The case: a frame the eigenspace describes exactly (no residual) that no training
  // frame looks like — the mean plus a long step along the last novelty eigenvector, sized so the
  // preprocessor's energy normalisation leaves it as it is. The residual test alone would act on it.
  const Dataset train = Dataset::open((*dir / "train").string());
  const SkillModel m = SkillModel::fit(train, options(ControllerKind::bspline));
  const auto& e = m.eigenspace();
  Eigen::VectorXf x(m.preprocessor().dim());
  m.preprocessor().apply(m.load_frame(train, 0), std::span<float>(x.data(), static_cast<std::size_t>(x.size())));
  const double energy = x.squaredNorm(), am = e.eigenvectors().col(e.components() - 1).dot(e.mean());
  const double step = -am + std::sqrt(am * am - e.mean().squaredNorm() + energy);  // ‖m + step·a‖² = energy
  const Eigen::VectorXf frame = e.mean() + static_cast<float>(step) * e.eigenvectors().col(e.components() - 1);
  const ImageView view = ImageView::contiguous(frame.data(), W, H, 1);
  Prediction p = m.make_prediction();
  EXPECT_EQ(m.predict(FrameView{std::span<const ImageView>(&view, 1), {}}, p), PredictStatus::unfamiliar_pattern);
  EXPECT_LT(p.residual, m.novelty().residual_threshold);
  EXPECT_EQ(p.refused_by, NoveltyTest::distance);
  EXPECT_GT(p.distance, m.novelty().distance_threshold);
}

TEST_F(Fixture, Int8ProjectionAgreesWithFloat) {
  const Dataset train = Dataset::open((*dir / "train").string());
  const Dataset test = Dataset::open((*dir / "test").string());
  SkillOptions o = options(ControllerKind::bspline);
  o.projection = Projection::float32;
  const SkillModel f = SkillModel::fit(train, o);
  o.projection = Projection::fixed;
  const SkillModel q = SkillModel::fit(train, o);
  ASSERT_EQ(q.projection(), Projection::fixed);
  ASSERT_EQ(f.projection(), Projection::float32);
  EXPECT_GE(q.fit_summary().projection_deviation, 0.0);
  // the same eigenspace and controller; only the online projection differs
  EXPECT_EQ(f.eigenspace().basis(), q.eigenspace().basis());
  const SkillModel loaded = [&] {
    const auto path = (*dir / "int8.esk").string();
    q.save(path);
    return SkillModel::load(path);
  }();
  EXPECT_EQ(loaded.projection(), Projection::fixed);
  Prediction pf = f.make_prediction(), pq = q.make_prediction(), pl = loaded.make_prediction();
  const double range = 1.8;  // the labels span ±0.9
  for (std::size_t i = 0; i < test.size(); ++i) {
    const Frame fr = f.load_frame(test, i);
    f.predict(fr, pf);
    q.predict(fr, pq);
    loaded.predict(fr, pl);
    EXPECT_EQ(pq.action, pl.action);  // the quantisation is rebuilt identically on load
    // the same pixels every other byte of a wider buffer (a strided numpy view): the same answer
    std::vector<std::uint8_t> wide(2 * fr.images[0].pixels.size());
    for (std::size_t j = 0; j < fr.images[0].pixels.size(); ++j) wide[2 * j] = fr.images[0].pixels[j];
    ImageView sv = ImageView::contiguous(wide.data(), W, H, 1);
    sv.row_stride *= 2;
    sv.pixel_stride = 2;
    Prediction ps = q.make_prediction();
    q.predict(FrameView{std::span<const ImageView>(&sv, 1), {}}, ps);
    EXPECT_EQ(ps.action, pq.action);
    EXPECT_EQ(ps.residual, pq.residual);
    // rows apart (padded rows, as a region of interest has): the same answer
    std::vector<std::uint8_t> padded(static_cast<std::size_t>(W + 7) * H);
    for (int y = 0; y < H; ++y)
      std::copy_n(fr.images[0].pixels.data() + static_cast<std::size_t>(y) * W, W, padded.data() + static_cast<std::size_t>(y) * (W + 7));
    ImageView pv = ImageView::contiguous(padded.data(), W, H, 1);
    pv.row_stride = W + 7;
    q.predict(FrameView{std::span<const ImageView>(&pv, 1), {}}, ps);
    EXPECT_EQ(ps.action, pq.action);
    EXPECT_EQ(ps.residual, pq.residual);
    // documented tolerance: components within 1% of the float components' spread, actions within 1% of the range
    EXPECT_LE((pq.components - pf.components).cwiseAbs().maxCoeff(), 0.01 * pf.components.cwiseAbs().maxCoeff() + 1e-3);
    EXPECT_LE((pq.action - pf.action).cwiseAbs().maxCoeff(), 0.01 * range) << "frame " << i;
    // the novelty distances too: 17 of the 20 eigenvectors are 8-bit, yet the residuals of these
    // noise-free frames (~0.1–0.4, threshold ~0.4) stay within 3% of the threshold — the residual
    // is taken off the quantised columns' own span (their Gram matrix; without it the 8-bit
    // columns' rounding moved them by up to 32% here, and the automatic choice kept float)
    EXPECT_NEAR(pq.residual, pf.residual, 0.03 * q.novelty().residual_threshold) << "frame " << i;
    EXPECT_NEAR(pq.distance, pf.distance, 0.03 * q.novelty().distance_threshold) << "frame " << i;
  }
  o.projection = Projection::automatic;
  const SkillModel a = SkillModel::fit(train, o);
  EXPECT_EQ(a.projection(), Projection::fixed);
  EXPECT_LE(a.fit_summary().projection_novelty_shift, 0.1);
  // a float frame is projected the float way
  const Frame fr = f.load_frame(test, 0);
  std::vector<float> fl(fr.images[0].pixels.begin(), fr.images[0].pixels.end());
  const ImageView fv = ImageView::contiguous(fl.data(), W, H, 1);
  q.predict(FrameView{std::span<const ImageView>(&fv, 1), {}}, pq);
  f.predict(fr, pf);
  EXPECT_EQ(pq.action, pf.action);
  // explicit int8 where bytes cannot be read as they are: refused with the fix
  SkillOptions g = o;
  g.projection = Projection::fixed;
  g.preprocess.images[0].filter = ImageFilter::gradient;
  expect_error<OptionError>([&] { SkillModel::fit(train, g); },
                            "SkillOptions.projection: fixed point reads the images' bytes as they are: it cannot be used with --filter gradient");
}

TEST_F(Fixture, StreamingFitMatchesTheInMemoryFit) {
  const Dataset train = Dataset::open((*dir / "train").string());
  SkillOptions o = options(ControllerKind::linear);
  const SkillModel a = SkillModel::fit(train, o);
  o.streaming = true;  // frames are read from disk batch by batch, pass after pass
  const SkillModel b = SkillModel::fit(train, o);
  EXPECT_EQ(b.eigenspace().solver(), "streaming");
  EXPECT_LE(largest_principal_angle(a.eigenspace().eigenvectors().cast<double>(), b.eigenspace().eigenvectors().cast<double>()), 1e-3);
  EXPECT_NEAR(a.eigenspace().total_variance(), b.eigenspace().total_variance(), 1e-4 * a.eigenspace().total_variance());
  const Dataset test = Dataset::open((*dir / "test").string());
  EXPECT_NEAR(a.evaluate(test).rms.norm(), b.evaluate(test).rms.norm(), 1e-3);
}

TEST(ModelFile, Crc32MatchesTheStandardAndABytewiseReference) {
  const std::string check = "123456789";  // the CRC-32 check value (zlib.crc32)
  EXPECT_EQ(crc32(reinterpret_cast<const std::uint8_t*>(check.data()), check.size()), 0xCBF43926u);
  auto bytewise = [](const std::vector<std::uint8_t>& d) {
    std::uint32_t c = 0xFFFFFFFFu;
    for (std::uint8_t b : d) {
      c ^= b;
      for (int k = 0; k < 8; ++k) c = c & 1 ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    }
    return ~c;
  };
  std::mt19937_64 rng(8);
  for (std::size_t n : {0, 1, 7, 8, 15, 16, 63, 64, 65, 127, 128, 129, 200, 1000, 4099}) {
    std::vector<std::uint8_t> d(n);
    for (auto& b : d) b = static_cast<std::uint8_t>(rng());
    EXPECT_EQ(crc32(d.data(), d.size()), bytewise(d)) << n << " bytes";
  }
}

// set_online_threads(2) on frames large enough to share (256×192: the fixed-point tables and the
// float eigenvectors both above the split's thresholds): the same actions, residuals and
// distances as one thread, to the bit, for both projections.
TEST(SkillThreads, TwoOnlineThreadsPredictTheBitsOfOne) {
  struct Reset {
    ~Reset() { set_online_threads(1); }
  } reset;
  constexpr int BW = 256, BH = 192;
  const TempDir dir("threads");
  {
    DatasetWriter w(dir.string(), {"image"}, {"dx", "dy"});
    for (int i = 0; i < 36; ++i) {
      const double x = -1 + (i / 6) / 2.5, y = -1 + (i % 6) / 2.5;
      w.add(Frame{{texture(BW, BH, 8 * x, 8 * y, 0)}, {}}, {-x, -y});
    }
    w.finish();
  }
  const Dataset train = Dataset::open(dir.string());
  for (const Projection projection : {Projection::fixed, Projection::float32}) {
    SkillOptions o;
    o.eigenspace.components = 3;
    o.basis = {5, 5, 5};
    o.projection = projection;
    const SkillModel m = SkillModel::fit(train, o);
    ASSERT_EQ(m.projection(), projection);
    std::vector<Frame> frames;
    for (int i = 0; i < 12; ++i) frames.push_back(Frame{{texture(BW, BH, 1.2 * i - 7, 4 - 0.8 * i, 0.01 * i)}, {}});
    set_online_threads(1);
    std::vector<Prediction> want;
    for (const Frame& f : frames) {
      want.push_back(m.make_prediction());
      m.predict(f, want.back());
    }
    set_online_threads(2);
    Prediction p = m.make_prediction();
    for (int round = 0; round < 3; ++round)
      for (std::size_t i = 0; i < frames.size(); ++i) {
        EXPECT_EQ(m.predict(frames[i], p), want[i].status);
        EXPECT_EQ(p.action, want[i].action) << i;
        EXPECT_EQ(p.components, want[i].components) << i;
        EXPECT_EQ(p.residual, want[i].residual) << i;
        EXPECT_EQ(p.distance, want[i].distance) << i;
      }
    set_online_threads(1);
  }
}

// Frames of two distinct images span one direction: a controller on 3 components gets 2 of no
// variance, which the fit summary counts and warns of; frames that vary along 3 or more get none.
TEST(SkillFit, WarnsOfControllerComponentsWithoutVariance) {
  const TempDir dir("flat");
  {
    DatasetWriter w(dir.string(), {"image"}, {"dx"});
    for (int i = 0; i < 30; ++i) w.add(Frame{{texture(64, 48, i % 2 ? 4.0 : -4.0, 0, 0)}, {}}, {i % 2 ? 1.0 : -1.0});
    w.finish();
  }
  SkillOptions o;
  o.eigenspace.components = 3;
  o.novelty_components = 3;
  o.basis = {5, 5, 5};
  const SkillModel flat = SkillModel::fit(Dataset::open(dir.string()), o);
  EXPECT_EQ(flat.fit_summary().flat_components, 2);
  EXPECT_NE(flat.fit_summary().full().find("carry no variance"), std::string::npos);
  const std::string file = (dir / "m.eskill").string();
  flat.save(file);
  EXPECT_EQ(SkillModel::load(file).fit_summary().flat_components, 2);  // counted again at load
  const TempDir varied_dir("varied");
  {
    DatasetWriter w(varied_dir.string(), {"image"}, {"dx"});
    for (int i = 0; i < 30; ++i) w.add(Frame{{texture(64, 48, -4 + 0.3 * i, 2 - 0.1 * i, 0.02 * i)}, {}}, {0.1 * i});
    w.finish();
  }
  const SkillModel varied = SkillModel::fit(Dataset::open(varied_dir.string()), o);
  EXPECT_EQ(varied.fit_summary().flat_components, 0);
  EXPECT_EQ(varied.fit_summary().full().find("carry no variance"), std::string::npos);
}

TEST_F(Fixture, AModelCarriesItsResizeAndTakesTheCamerasFrame) {
  // train on 48×36 frames shrunk to 24×18 (the area mean itself: preprocess_test); the model
  // states both sizes, saves as format 4 and, loaded again, predicts the raw frame bit for bit
  const Dataset train = Dataset::open((*dir / "train").string());
  SkillOptions o = options(ControllerKind::bspline);
  set_skill_option(o, "resize", "24x18");
  const SkillModel m = SkillModel::fit(train, o);
  EXPECT_EQ(m.preprocessor().input_shapes()[0], (std::array<int, 3>{W, H, 1}));
  EXPECT_EQ(m.eigenspace().dim(), 24 * 18);
  const auto path = (*dir / "resized.esk").string();
  m.save(path);
  std::ifstream f(path, std::ios::binary);
  char head[12];
  f.read(head, 12);
  std::uint32_t version = 0;
  std::memcpy(&version, head + 8, 4);
  EXPECT_EQ(version, 4u);  // only a model that uses the new field needs the new format
  const SkillModel back = SkillModel::load(path);
  EXPECT_EQ(back.preprocessor().options().images[0].resize_width, 24);
  const Frame raw = train.load_frame(17, {});
  Prediction a = m.make_prediction(), b = back.make_prediction();
  EXPECT_EQ(m.predict(raw, a), back.predict(raw, b));
  EXPECT_EQ(a.action, b.action);
  // a frame of another size is refused, not resized on the fly
  EXPECT_EQ(m.predict(Frame{{Image8(24, 18, 1, 100)}, {}}, a), PredictStatus::bad_input);
  SkillOptions plain = options(ControllerKind::bspline);
  const auto plain_path = (*dir / "plain.esk").string();
  SkillModel::fit(train, plain).save(plain_path);
  std::ifstream g(plain_path, std::ios::binary);
  g.read(head, 12);
  std::memcpy(&version, head + 8, 4);
  EXPECT_EQ(version, 3u);
}

TEST_F(Fixture, ACheckSetStatesTheFiguresTheModelKeepsOnIt) {
  // trained on the grid, its figures stated from 60 frames at random poses it never saw: the
  // validation RMS is the RMS of its predictions there, the false-refusal rate the share it refuses
  const Dataset train = Dataset::open((*dir / "train").string());
  make_dataset(*dir / "check", 60, 3, false);
  const Dataset check = Dataset::open((*dir / "check").string());
  SkillOptions o = options(ControllerKind::bspline);
  set_skill_option(o, "projection", "float");
  const SkillModel m = SkillModel::fit(train, check, o);
  EXPECT_EQ(m.fit_summary().validation_frames, 60u);
  EXPECT_EQ(m.fit_summary().validation_folds, 0);
  EXPECT_EQ(m.novelty().check_frames, 60u);
  Eigen::Vector3d sum2 = Eigen::Vector3d::Zero();
  int refused = 0;
  Prediction p = m.make_prediction();
  const Eigen::MatrixXd y = check.numeric({"dx", "dy", "dth"});
  std::vector<double> r, d;
  for (std::size_t i = 0; i < check.size(); ++i) {
    const PredictStatus s = m.predict(check.load_frame(i, {}), p);
    refused += s == PredictStatus::unfamiliar_pattern;
    r.push_back(p.residual), d.push_back(p.distance);
    sum2 += (p.action - y.row(static_cast<Eigen::Index>(i)).transpose()).cwiseAbs2();  // (a refused frame's action is still computed)
  }
  const Eigen::Vector3d rms = (sum2 / 60.0).cwiseSqrt();
  for (int j = 0; j < 3; ++j) EXPECT_NEAR(m.fit_summary().validation_rms[j], rms[j], 1e-6 * rms[j]) << j;
  // evaluate's RMS on the same frames, with its 90% bootstrap interval around it, the same every time
  const EvaluationSummary ev = m.evaluate(check), again = m.evaluate(check);
  for (int j = 0; j < 3; ++j) {
    EXPECT_NEAR(ev.rms[j], rms[j], 1e-9 * rms[j]) << j;
    EXPECT_LT(ev.rms_low[j], ev.rms[j]) << j;
    EXPECT_GT(ev.rms_high[j], ev.rms[j]) << j;
    EXPECT_GT(ev.rms_low[j], 0.5 * ev.rms[j]) << j;  // 60 frames: within tens of percent, not a factor
    EXPECT_LT(ev.rms_high[j], 1.5 * ev.rms[j]) << j;
  }
  EXPECT_EQ(ev.rms_low, again.rms_low);
  EXPECT_EQ(ev.rms_high, again.rms_high);
  EXPECT_LE(refused, 2);  // the 99th percentiles: at most one frame per test beyond its threshold
  // the stated rate, brute force: each check frame against the thresholds set without it — the
  // folds' (the same fit without the check set), raised to the 99th percentile of the other 59
  const Novelty folds = SkillModel::fit(train, o).novelty();
  const auto q99 = [](std::vector<double> v, std::size_t skip) {
    v.erase(v.begin() + static_cast<std::ptrdiff_t>(skip));
    std::sort(v.begin(), v.end());
    const double pos = 0.99 * static_cast<double>(v.size() - 1);
    const auto lo = static_cast<std::size_t>(pos);
    return v[lo] + (pos - static_cast<double>(lo)) * (v[std::min(lo + 1, v.size() - 1)] - v[lo]);
  };
  int loo = 0;
  for (std::size_t i = 0; i < 60; ++i)
    loo += r[i] > std::max(folds.residual_threshold, q99(r, i)) || d[i] > std::max(folds.distance_threshold, q99(d, i));
  EXPECT_DOUBLE_EQ(m.novelty().false_refusal, loo / 60.0);
  EXPECT_GE(loo, refused);  // never below the in-sample share
  // kept by the model file (format 4), and a check set of other columns is refused
  const auto path = (*dir / "checked.esk").string();
  m.save(path);
  const SkillModel back = SkillModel::load(path);
  EXPECT_EQ(back.fit_summary().validation_frames, 60u);
  EXPECT_EQ(back.novelty().check_frames, 60u);
  EXPECT_EQ(back.fit_summary().validation_rms, m.fit_summary().validation_rms);
  EXPECT_EQ(back.novelty().distance_threshold, m.novelty().distance_threshold);
  // --auto with a check set chooses by the folds, as without one (chosen by a few check frames the
  // least of the candidates' errors on them is biased low), and states the chosen one on the check frames
  SkillOptions a = o;
  a.auto_select = true;
  const SkillModel chosen = SkillModel::fit(train, check, a), folds_only = SkillModel::fit(train, a);
  const auto& cands = chosen.fit_summary().candidates;
  ASSERT_FALSE(cands.empty());
  ASSERT_EQ(cands.size(), folds_only.fit_summary().candidates.size());
  for (std::size_t i = 0; i < cands.size(); ++i) {
    EXPECT_EQ(cands[i].score, folds_only.fit_summary().candidates[i].score);
    EXPECT_EQ(cands[i].chosen, folds_only.fit_summary().candidates[i].chosen);
    if (!cands[i].chosen) continue;
    for (const auto& other : cands) EXPECT_LE(cands[i].score, other.score);
  }
  Eigen::Vector3d chosen2 = Eigen::Vector3d::Zero();
  Prediction q = chosen.make_prediction();
  for (std::size_t i = 0; i < check.size(); ++i) {
    chosen.predict(check.load_frame(i, {}), q);
    chosen2 += (q.action - y.row(static_cast<Eigen::Index>(i)).transpose()).cwiseAbs2();
  }
  for (int j = 0; j < 3; ++j)
    EXPECT_NEAR(chosen.fit_summary().validation_rms[j], std::sqrt(chosen2[j] / 60.0), 1e-6 * std::sqrt(chosen2[j] / 60.0)) << j;
  // a check set in parts (collect's: the whole range, then near the goal): the figures from the first
  {
    std::ifstream in(*dir / "check" / "labels.csv");
    const std::string text((std::istreambuf_iterator<char>(in)), {});
    std::ofstream(*dir / "check" / "labels.csv") << "# sets: 40,20\n" << text;
    const SkillModel parts = SkillModel::fit(train, Dataset::open((*dir / "check").string()), o);
    EXPECT_EQ(parts.fit_summary().validation_frames, 40u);
    EXPECT_EQ(parts.novelty().check_frames, 40u);
    std::ofstream(*dir / "check" / "labels.csv") << text;
  }
  make_dataset(*dir / "tiny", 5, 4, false);
  expect_error<DatasetError>([&] { SkillModel::fit(train, Dataset::open((*dir / "tiny").string()), o); },
                             "tiny: 5 check frames; a check set needs at least 10");
}
