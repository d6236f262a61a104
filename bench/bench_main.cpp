// Speed goals of the issues (medians are what the notes quote): eigenspace fits, projection,
// controller evaluation and training, and the online predict of the whole cascade.
#include <benchmark/benchmark.h>

#include <cmath>
#include <filesystem>
#include <random>
#include <vector>

#include "data.hpp"
#include "frames.hpp"
#include "eigenskill/bspline.hpp"
#include "eigenskill/eigenspace.hpp"
#include "eigenskill/preprocess.hpp"
#include "eigenskill/skill.hpp"
#include "../src/skill/nearest.hpp"
#include "../src/skill/novelty.hpp"
#include "../src/skill/projection.hpp"

using namespace eigenskill;

namespace {
const RowMatrixF& patterns(int k, int /*m*/) {
  static RowMatrixF small = bench_patterns(400, 192 * 144);
  static RowMatrixF large;
  if (k == 400) return small;
  if (large.size() == 0) large = bench_patterns(2000, 320 * 240);
  return large;
}

void BM_Fit(benchmark::State& st, Solver solver, int k, int m, int q = -1) {
  const RowMatrixF& X = patterns(k, m);
  EigenspaceOptions o;
  o.components = 8;
  o.solver = solver;
  if (q >= 0) (solver == Solver::krylov ? o.krylov_iterations : o.power_iterations) = q;
  Eigenspace e;
  for (auto _ : st) {
    e = Eigenspace::fit(X, o);
    benchmark::DoNotOptimize(e.eigenvalues().data());
  }
  // accuracy: largest principal angle to the exact eigenspace computed in double precision
  EigenspaceOptions x = o;
  x.solver = Solver::exact;
  const EigenspaceD::RowMatrix Xd = X.cast<double>();
  const EigenspaceD ref = EigenspaceD::fit(Xd, x);
  st.counters["angle_rad"] = largest_principal_angle(ref.eigenvectors(), e.eigenvectors().cast<double>());
}
BENCHMARK_CAPTURE(BM_Fit, exact_400x27648, Solver::exact, 400, 27648)->Unit(benchmark::kMillisecond)->MinTime(2);
BENCHMARK_CAPTURE(BM_Fit, randomized_400x27648, Solver::randomized, 400, 27648)->Unit(benchmark::kMillisecond)->MinTime(2);
BENCHMARK_CAPTURE(BM_Fit, gha_400x27648, Solver::gha, 400, 27648)->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK_CAPTURE(BM_Fit, exact_2000x76800, Solver::exact, 2000, 76800)->Unit(benchmark::kMillisecond)->Iterations(3);
BENCHMARK_CAPTURE(BM_Fit, randomized_2000x76800, Solver::randomized, 2000, 76800)->Unit(benchmark::kMillisecond)->Iterations(5);
BENCHMARK_CAPTURE(BM_Fit, randomized_q10_2000x76800, Solver::randomized, 2000, 76800, 10)->Unit(benchmark::kMillisecond)->Iterations(5);
BENCHMARK_CAPTURE(BM_Fit, krylov_400x27648, Solver::krylov, 400, 27648)->Unit(benchmark::kMillisecond)->MinTime(2);
BENCHMARK_CAPTURE(BM_Fit, krylov_2000x76800, Solver::krylov, 2000, 76800)->Unit(benchmark::kMillisecond)->Iterations(5);
BENCHMARK_CAPTURE(BM_Fit, krylov_q4_2000x76800, Solver::krylov, 2000, 76800, 4)->Unit(benchmark::kMillisecond)->Iterations(5);

Eigenspace fitted_small() {
  EigenspaceOptions o;
  o.components = 8;
  o.solver = Solver::randomized;
  return Eigenspace::fit(patterns(400, 27648), o);
}

// set_online_threads for one benchmark (Arg "threads": 2 = a helper thread takes half of each pass)
struct OnlineThreads {
  explicit OnlineThreads(std::int64_t n) { eigenskill::set_online_threads(static_cast<int>(n)); }
  ~OnlineThreads() { eigenskill::set_online_threads(1); }
  OnlineThreads(const OnlineThreads&) = delete;
  OnlineThreads& operator=(const OnlineThreads&) = delete;
};

void BM_ProjectFloat(benchmark::State& st) {
  const OnlineThreads threads(st.range(0));
  const Eigenspace e = fitted_small();
  const Eigen::VectorXf x = patterns(400, 27648).row(7).transpose();
  Eigen::VectorXf p(8);
  for (auto _ : st) {
    benchmark::DoNotOptimize(e.project(x.data(), p.data()));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_ProjectFloat)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMicrosecond);

// One 8-bit 192×144 frame and the default preprocessor fitted to it.
struct ByteFrame {
  Image8 img{192, 144, 1};
  Preprocessor pre{PreprocessOptions{}};
  ByteFrame() {
    std::mt19937 rng(3);
    for (auto& v : img.pixels) v = static_cast<std::uint8_t>(rng() % 200 + 20);
    pre.fit(Frame{{img}, {}}, Eigen::MatrixXd(1, 0));
  }
};

void BM_Project8bitWithNormalisation(benchmark::State& st) {
  const Eigenspace e = fitted_small();
  const ByteFrame b;
  const Preprocessor& pre = b.pre;
  const Frame f{{b.img}, {}};
  Eigen::VectorXf buf(pre.dim()), p(8);
  for (auto _ : st) {
    pre.apply(f, std::span<float>(buf.data(), static_cast<std::size_t>(buf.size())));
    benchmark::DoNotOptimize(e.project(buf.data(), p.data()));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_Project8bitWithNormalisation)->Unit(benchmark::kMicrosecond);

// The reduced-precision path alone: the fixed-point projection of the same frame, read straight
// from its bytes (8 eigenvectors and the mean; Arg: how many eigenvectors are 16-bit, the rest 8-bit).
void BM_ProjectFixedPoint(benchmark::State& st) {
  const OnlineThreads threads(st.range(1));
  const Eigenspace e = fitted_small();
  const ByteFrame b;
  const eigenskill::detail::QuantizedProjection q(e, static_cast<int>(st.range(0)), b.pre);
  const ImageView view = b.img;
  const FrameView f{std::span<const ImageView>(&view, 1), {}};
  float p[8];
  double residual = 0;
  std::vector<std::uint8_t> scratch(q.scratch_bytes());
  for (auto _ : st) {
    benchmark::DoNotOptimize(q.project(f, p, residual, scratch.data()));
    benchmark::ClobberMemory();
  }
}
BENCHMARK(BM_ProjectFixedPoint)
    ->ArgNames({"wide", "threads"})
    ->Args({8, 1})
    ->Args({0, 1})
    ->Args({0, 2})
    ->Unit(benchmark::kMicrosecond);

std::vector<KnotVector> grid(const std::vector<int>& counts) {
  std::vector<KnotVector> k;
  for (int c : counts) k.push_back(KnotVector::uniform(3, c, -1, 1));
  return k;
}
// the paper's 3 components, the default 5, an 8-input grid, and the default for 6 outputs (8 components)
const std::vector<std::vector<int>> kGrids = {{11, 7, 7}, {11, 7, 7, 5, 5}, {11, 5, 7, 7, 5, 5, 3, 3}, {11, 7, 7, 5, 5, 3, 3, 3}};

void BM_ControllerEvaluate(benchmark::State& st) {
  const auto& counts = kGrids[static_cast<std::size_t>(st.range(0))];
  BsplineController c(grid(counts), st.range(0) == 3 ? 6 : 3);
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> u(-1, 1);
  for (Eigen::Index i = 0; i < c.control_vertices().size(); ++i) c.control_vertices().data()[i] = u(rng);
  std::vector<double> pts(1024 * counts.size());
  for (double& v : pts) v = u(rng);
  double y[6];
  std::size_t i = 0;
  for (auto _ : st) {
    c.evaluate(&pts[(i++ % 1024) * counts.size()], y);
    benchmark::DoNotOptimize(y);
  }
  st.SetLabel(std::to_string(c.rules()) + " rules, " + std::to_string(c.outputs()) + " outputs");
}
BENCHMARK(BM_ControllerEvaluate)->DenseRange(0, 3)->Unit(benchmark::kMicrosecond);

void training_data(std::size_t inputs, Eigen::MatrixXd& P, Eigen::MatrixXd& Y) {
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> u(-1, 1);
  P.resize(400, static_cast<Eigen::Index>(inputs));
  Y.resize(400, 3);
  for (Eigen::Index i = 0; i < P.size(); ++i) P.data()[i] = u(rng);
  for (Eigen::Index i = 0; i < 400; ++i)
    for (int o = 0; o < 3; ++o) Y(i, o) = std::sin(2 * P(i, 0) + o) * std::cos(P(i, 1)) + 0.3 * P(i, 2);
}

void BM_TrainLeastSquares(benchmark::State& st) {
  const auto& counts = kGrids[static_cast<std::size_t>(st.range(0))];
  Eigen::MatrixXd P, Y;
  training_data(counts.size(), P, Y);
  TrainingOptions o;
  o.smoothness = 1e-2;
  for (auto _ : st) {
    BsplineController c(grid(counts), 3);
    const auto s = train(c, P, Y, o);
    benchmark::DoNotOptimize(s.final_rms.data());
    st.SetLabel(std::to_string(c.rules()) + " rules, " + std::to_string(s.cg_iterations) + " CG iterations");
  }
}
BENCHMARK(BM_TrainLeastSquares)->DenseRange(0, 2)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_TrainGradientDescent2000(benchmark::State& st) {
  const auto& counts = kGrids[static_cast<std::size_t>(st.range(0))];
  Eigen::MatrixXd P, Y;
  training_data(counts.size(), P, Y);
  TrainingOptions o;
  o.method = FitMethod::gd;
  o.epochs = 2000;
  for (auto _ : st) {
    BsplineController c(grid(counts), 3);
    benchmark::DoNotOptimize(train(c, P, Y, o).final_rms.data());
  }
}
BENCHMARK(BM_TrainGradientDescent2000)->DenseRange(0, 2)->Unit(benchmark::kMillisecond)->Iterations(1);

// The cascade on a 400-frame image dataset written to a temp folder.
const std::string& skill_dataset() {
  static const std::string dir = [] {
    const std::string d = "/tmp/eigenskill_bench_dataset";
    std::filesystem::remove_all(d);  // the same frames each run (a second run found the first's folder)
    DatasetWriter w(d, {"image"}, {"dx", "dy", "dth"});
    std::mt19937_64 rng(4);
    std::uniform_real_distribution<double> u(-1, 1);
    for (int i = 0; i < 400; ++i) {
      const double x = u(rng), y = u(rng), th = u(rng);
      w.add(Frame{{bench_frame(x, y, th)}, {}}, {-x, -y, -th});
    }
    w.finish();
    return d;
  }();
  return dir;
}

SkillOptions skill_options() {
  SkillOptions o;
  o.eigenspace.components = 5;
  o.basis = {11, 7, 7, 5, 5};
  return o;
}

void BM_SkillTrain400Frames(benchmark::State& st) {
  const Dataset d = Dataset::open(skill_dataset());
  for (auto _ : st) benchmark::DoNotOptimize(SkillModel::fit(d, skill_options()).novelty().residual_threshold);
}
BENCHMARK(BM_SkillTrain400Frames)->Unit(benchmark::kMillisecond)->Iterations(3);

// The novelty calibration's nearest-projection search (issue 31): k projections in N = 20 near a
// 3-DOF manifold (a pose seen by 20 smooth sensors, a little noise), 5 folds, each fold's frames
// searched among the other folds' as calibrate_novelty does it (tree built, queries in leaf
// order) — or by the scan it replaced (brute: 1, distance_rows + nearest_distance).
void BM_NoveltySearch(benchmark::State& st) {
  using Index = Eigen::Index;
  const Index k = st.range(0), N = 20;
  const bool brute = st.range(1) != 0;
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1, 1);
  std::normal_distribution<double> g;
  Eigen::MatrixXd A(3, N), P(k, N);
  for (Index i = 0; i < A.size(); ++i) A.data()[i] = g(rng);
  for (Index i = 0; i < k; ++i) {
    const Eigen::RowVectorXd a = Eigen::RowVector3d(u(rng), u(rng), u(rng)) * A;
    for (Index j = 0; j < N; ++j) P(i, j) = std::sin(a[j] + j) + 0.3 * a[j] + 1e-3 * g(rng);
  }
  constexpr int folds = 5;
  std::int64_t evaluations = 0;
  for (auto _ : st) {
    double sum = 0;
    for (int f = 0; f < folds; ++f) {
      const Index held = (k - f + folds - 1) / folds;
      Eigen::MatrixXd Pf(k - held, N);
      Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> Q(held, N);
      for (Index i = 0, t = 0; i < k; ++i)
        if (i % folds != f) Pf.row(t++) = P.row(i);
      for (Index t = 0; t < held; ++t) Q.row(t) = P.row(f + t * folds).cast<float>();
      if (brute) {
        const Eigen::MatrixXf R = detail::distance_rows(Pf);
        for (Index t = 0; t < held; ++t) sum += detail::nearest_distance(R, N, Q.row(t).data());
        continue;
      }
      const detail::NearestTree tree(Pf);
      std::vector<std::pair<Index, Index>> order;
      for (Index t = 0; t < held; ++t) order.emplace_back(tree.leaf_of(Q.row(t).data()), t);
      std::sort(order.begin(), order.end());
      for (const auto& [leaf, t] : order) sum += std::sqrt(tree.nearest2(Q.row(t).data(), evaluations));
    }
    benchmark::DoNotOptimize(sum);
  }
  if (!brute) st.counters["evaluations_per_frame"] = static_cast<double>(evaluations) / static_cast<double>(st.iterations() * k);
}
BENCHMARK(BM_NoveltySearch)->ArgNames({"k", "brute"})->Args({10000, 0})->Args({10000, 1})->Args({100000, 0})
    ->Args({1000000, 0})->Unit(benchmark::kMillisecond);
BENCHMARK(BM_NoveltySearch)->ArgNames({"k", "brute"})->Args({100000, 1})->Unit(benchmark::kMillisecond)->Iterations(1);

// predict of one 8-bit frame: preprocess, project (float or fixed point), novelty tests, controller.
void BM_SkillPredict(benchmark::State& st, Projection projection, int novelty_components = 20, int threads = 1,
                     int components = 5) {
  const OnlineThreads online(threads);
  const Dataset d = Dataset::open(skill_dataset());
  SkillOptions o = skill_options();
  o.projection = projection;
  o.novelty_components = novelty_components;
  if (components != 5) o.eigenspace.components = components, o.basis = {};  // the default basis counts for n
  const SkillModel m = SkillModel::fit(d, o);
  const Frame f = m.load_frame(d, 17);
  Prediction p = m.make_prediction();
  for (auto _ : st) {
    benchmark::DoNotOptimize(m.predict(f, p));
    benchmark::ClobberMemory();
  }
  st.SetLabel(std::string(to_string(m.projection())) + ", " + std::to_string(m.components()) + " components");
  st.counters["of_range"] = m.fit_summary().projection_deviation;
  st.counters["of_error"] = m.fit_summary().projection_of_error;
  st.counters["novelty_shift"] = m.fit_summary().projection_novelty_shift;
}
BENCHMARK_CAPTURE(BM_SkillPredict, float, Projection::float32)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_SkillPredict, fixed, Projection::fixed)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_SkillPredict, auto, Projection::automatic)->Unit(benchmark::kMicrosecond);
// 8 components, the default for 6 outputs (11x7x7x5x5x3x3x3 rules)
BENCHMARK_CAPTURE(BM_SkillPredict, auto_8components, Projection::automatic, 20, 1, 8)->Unit(benchmark::kMicrosecond);
// the cost of the novelty eigenvectors: the distance test in the controller's 5-eigenvector space
BENCHMARK_CAPTURE(BM_SkillPredict, fixed_novelty5, Projection::fixed, 5)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_SkillPredict, float_novelty5, Projection::float32, 5)->Unit(benchmark::kMicrosecond);
// with a helper thread (set_online_threads(2)): each core reads half of the tables
BENCHMARK_CAPTURE(BM_SkillPredict, auto_2threads, Projection::automatic, 20, 2)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_SkillPredict, fixed_novelty5_2threads, Projection::fixed, 5, 2)->Unit(benchmark::kMicrosecond);
BENCHMARK_CAPTURE(BM_SkillPredict, float_2threads, Projection::float32, 20, 2)->Unit(benchmark::kMicrosecond);

// STREAM-like read bandwidth (sum of a float array) from L2-sized and memory-sized buffers: the
// bound for the projection (885 KB of eigenvectors) and for the large fits (X read once per pass).
void BM_ReadBandwidth(benchmark::State& st) {
  const auto n = static_cast<std::size_t>(st.range(0)) / sizeof(float);
  std::vector<float> a(n, 1.0f);
  for (auto _ : st) {
    Eigen::Map<const Eigen::VectorXf> v(a.data(), static_cast<Eigen::Index>(n));
    benchmark::DoNotOptimize(v.sum());
  }
  st.SetBytesProcessed(static_cast<std::int64_t>(st.iterations()) * static_cast<std::int64_t>(n * sizeof(float)));
}
BENCHMARK(BM_ReadBandwidth)->Arg(885 * 1024)->Arg(256 << 20)->Unit(benchmark::kMicrosecond);

// STREAM triad a = b + s·c on memory-sized arrays (two reads, one write per element).
void BM_StreamTriad(benchmark::State& st) {
  const std::size_t n = (64u << 20) / sizeof(float);
  std::vector<float> a(n), b(n, 1.0f), c(n, 2.0f);
  for (auto _ : st) {
    Eigen::Map<Eigen::VectorXf>(a.data(), static_cast<Eigen::Index>(n)) =
        Eigen::Map<const Eigen::VectorXf>(b.data(), static_cast<Eigen::Index>(n)) +
        3.0f * Eigen::Map<const Eigen::VectorXf>(c.data(), static_cast<Eigen::Index>(n));
    benchmark::ClobberMemory();
  }
  st.SetBytesProcessed(static_cast<std::int64_t>(st.iterations()) * static_cast<std::int64_t>(3 * n * sizeof(float)));
}
BENCHMARK(BM_StreamTriad)->Unit(benchmark::kMillisecond);
}  // namespace

BENCHMARK_MAIN();
