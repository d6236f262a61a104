// The paper's experiments: Fig. 3 (sin(2πx²) with and without knot adaptation), Table 1
// (hole search: correction steps for 3, 5, 7 eigenvectors) and the grasp experiment (§4).
#include "experiments.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>

#include "common.hpp"
#include "eigenskill/bspline.hpp"

namespace eigenskill::cli {
namespace fs = std::filesystem;
using nlohmann::json;

namespace {
double f3(double x) { return std::sin(2 * M_PI * x * x); }

struct Fig3Data {
  Eigen::MatrixXd P, Y;  // training: x_i = i/199
};
Fig3Data fig3_data() {
  Fig3Data d{Eigen::MatrixXd(200, 1), Eigen::MatrixXd(200, 1)};
  for (int i = 0; i < 200; ++i) d.P(i, 0) = i / 199.0, d.Y(i, 0) = f3(i / 199.0);
  return d;
}

// Test RMS and max error on x_j = j/2000.
json test_error(const BsplineController& c) {
  double s2 = 0, mx = 0;
  for (int j = 0; j <= 2000; ++j) {
    const double x = j / 2000.0;
    double y;
    c.evaluate(&x, &y);
    const double e = std::abs(y - f3(x));
    s2 += e * e;
    mx = std::max(mx, e);
  }
  return {{"rms", std::sqrt(s2 / 2001)}, {"max", mx}};
}

KnotVector uniform_knots(int n) {
  std::vector<double> in;  // linspace(0, 1, N−1) without its ends
  for (int i = 1; i < n - 2; ++i) in.push_back(static_cast<double>(i) / (n - 2));
  return KnotVector::with_interior(3, 0, 1, in);
}

TrainingOptions gd_options(const Fig3Options& o, bool adapt) {
  TrainingOptions t;
  t.method = FitMethod::gd;
  t.epochs = o.epochs;
  t.batch = o.batch;
  t.rate = o.batch ? 1.0 : 0.5;
  t.rate_decay = o.batch ? 0.0 : 0.01;
  t.adapt_knots = adapt;
  t.knot_passes = 8;
  return t;
}

json lsq(const KnotVector& k, const Fig3Data& d) {
  BsplineController c({k}, 1);
  TrainingOptions t;
  t.smoothness = 0;
  train(c, d.P, d.Y, t);
  return test_error(c);
}
}  // namespace

json experiment_fig3(const Fig3Options& o) {
  if (o.basis < 4 || o.basis > 200) throw UsageError("fig3: --basis must be in 4..200");
  if (o.epochs < 1) throw UsageError("fig3: --epochs must be >= 1");
  const Fig3Data d = fig3_data();
  const KnotVector k = uniform_knots(o.basis);
  json j;
  j["basis"] = o.basis;
  j["order"] = 3;
  j["epochs"] = o.epochs;
  j["gradient_descent"] = o.batch ? "batch" : "online LMS, annealed step";
  j["reference_scipy_n11"] = {{"lsq_uniform_rms", 5.400e-3}, {"lsq_free_knots_rms", 1.188e-3}, {"zero_rms", 0.6420}};
  BsplineController zero({k}, 1);
  j["b_zero"] = test_error(zero);
  BsplineController gd({k}, 1);
  const auto sc = train(gd, d.P, d.Y, gd_options(o, false));
  j["c_gd"] = test_error(gd);
  j["c_gd"]["train_rms"] = sc.final_rms[0];
  BsplineController ad({k}, 1);
  const auto sd = train(ad, d.P, d.Y, gd_options(o, true));
  j["d_gd_adapt"] = test_error(ad);
  j["d_gd_adapt"]["train_rms"] = sd.final_rms[0];
  j["d_gd_adapt"]["knots_moved"] = sd.knots_moved;
  j["lsq_uniform"] = lsq(k, d);
  j["lsq_final_knots"] = lsq(ad.knots()[0], d);
  j["knots_uniform"] = k.interior();
  j["knots_adapted"] = ad.knots()[0].interior();
  j["c_within_1pct_of_lsq"] = j["c_gd"]["rms"].get<double>() <= 1.01 * j["lsq_uniform"]["rms"].get<double>();
  json sweep = json::array();
  for (int n : o.sweep) {
    const KnotVector kn = uniform_knots(n);
    BsplineController a({kn}, 1);
    TrainingOptions t;
    t.smoothness = 0;
    t.adapt_knots = true;
    t.knot_passes = 8;
    train(a, d.P, d.Y, t);
    const double u = lsq(kn, d)["rms"], v = test_error(a)["rms"];
    sweep.push_back({{"basis", n}, {"lsq_uniform_rms", u}, {"lsq_adapted_rms", v}, {"gain", u / v}});
  }
  j["sweep"] = sweep;
  if (!o.out.empty()) {
    fs::create_directories(o.out);
    std::ofstream csv(fs::path(o.out) / "fig3.csv");
    csv << "x,true,b_zero,c_gd,d_gd_adapt\n";
    for (int i = 0; i <= 500; ++i) {
      const double x = i / 500.0;
      double yc, yd;
      gd.evaluate(&x, &yc);
      ad.evaluate(&x, &yd);
      csv << x << "," << f3(x) << ",0," << yc << "," << yd << "\n";
    }
    std::ofstream(fs::path(o.out) / "fig3.json") << j.dump(2) << "\n";
  }
  return j;
}

void print_fig3(const json& j) {
  fmt::print("Fig. 3: y = sin(2πx²), order 3, {} basis functions, {} epochs of gradient descent ({})\n",
             j["basis"].get<int>(), j["epochs"].get<int>(), j["gradient_descent"].get<std::string>());
  fmt::print("  {:<44} {:>11} {:>11}\n", "test on x = j/2000", "RMS", "max");
  auto row = [&](const char* name, const json& r) {
    fmt::print("  {:<44} {:>11.4e} {:>11.4e}\n", name, r["rms"].get<double>(), r["max"].get<double>());
  };
  row("(b) initial output, all control vertices 0", j["b_zero"]);
  row("(c) gradient descent, uniform knots", j["c_gd"]);
  row("(d) gradient descent with knot adaptation", j["d_gd_adapt"]);
  row("least squares, uniform knots", j["lsq_uniform"]);
  row("least squares, (d)'s adapted knots", j["lsq_final_knots"]);
  fmt::print("  scipy reference (N = 11): LSQ uniform 5.400e-03, best free knots 1.188e-03, zero 0.6420\n");
  fmt::print("  knot adaptation gain (least squares, uniform → adapted knots):\n");
  for (const auto& s : j["sweep"])
    fmt::print("    N = {:>2}: {:.4e} → {:.4e}  ({:.1f}×)\n", s["basis"].get<int>(), s["lsq_uniform_rms"].get<double>(),
               s["lsq_adapted_rms"].get<double>(), s["gain"].get<double>());
}

}  // namespace eigenskill::cli
