// Fig. 3 (§2.3): y = sin(2πx²) on [0, 1] by a B-spline fuzzy controller of order 3 —
// (b) the initial output 0, (c) 2000 epochs of gradient descent on uniform knots, (d) the same
// with knot adaptation — plus the least-squares references and the gain of knot adaptation over N.
#include <cmath>
#include <cstdio>

#include "eigenskill/bspline.hpp"
#include "eigenskill/experiments.hpp"

namespace eigenskill::experiments {
namespace {
double target(double x) { return std::sin(2 * M_PI * x * x); }

struct Samples {
  Eigen::MatrixXd P, Y;  // training: x_i = i/199
};
Samples samples() {
  Samples d{Eigen::MatrixXd(200, 1), Eigen::MatrixXd(200, 1)};
  for (int i = 0; i < 200; ++i) d.P(i, 0) = i / 199.0, d.Y(i, 0) = target(i / 199.0);
  return d;
}

CurveError test_error(const BsplineController& c) {
  double s2 = 0, mx = 0;
  for (int j = 0; j <= 2000; ++j) {
    const double x = j / 2000.0;
    double y;
    c.evaluate(&x, &y);
    const double e = std::abs(y - target(x));
    s2 += e * e;
    mx = std::max(mx, e);
  }
  return {std::sqrt(s2 / 2001), mx};
}

KnotVector uniform_knots(int n) {
  std::vector<double> in;  // linspace(0, 1, N−1) without its ends, as scipy's reference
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

// Least squares without smoothness on the given knots (optionally adapting them).
BsplineController lsq(const KnotVector& k, const Samples& d, bool adapt) {
  BsplineController c({k}, 1);
  TrainingOptions t;
  t.smoothness = 0;
  t.adapt_knots = adapt;
  t.knot_passes = 8;
  train(c, d.P, d.Y, t);
  return c;
}
}  // namespace

std::optional<OptionError> Fig3Options::check() const {
  if (basis < 4 || basis > 200) return OptionError("Fig3Options.basis", "must be in 4..200");
  if (epochs < 1 || epochs > 1'000'000) return OptionError("Fig3Options.epochs", "must be in 1..1000000");
  for (int n : sweep)
    if (n < 4 || n > 200) return OptionError("Fig3Options.sweep", "every count must be in 4..200");
  return std::nullopt;
}

Fig3Summary fig3(const Fig3Options& o) {
  if (auto bad = o.check()) throw *bad;
  const Samples d = samples();
  const KnotVector k = uniform_knots(o.basis);
  Fig3Summary s;
  s.options = o;
  const BsplineController zero({k}, 1);
  s.zero = test_error(zero);
  BsplineController gd({k}, 1), ad({k}, 1);
  s.gd_uniform_train_rms = train(gd, d.P, d.Y, gd_options(o, false)).final_rms[0];
  s.gd_uniform = test_error(gd);
  const TrainingSummary sd = train(ad, d.P, d.Y, gd_options(o, true));
  s.gd_adapted_train_rms = sd.final_rms[0];
  s.knots_moved = sd.knots_moved;
  s.gd_adapted = test_error(ad);
  s.lsq_uniform = test_error(lsq(k, d, false));
  s.lsq_adapted = test_error(lsq(ad.knots()[0], d, false));
  s.knots_uniform = k.interior();
  s.knots_adapted = ad.knots()[0].interior();
  for (int n : o.sweep) {
    const KnotVector kn = uniform_knots(n);
    s.sweep.push_back({n, test_error(lsq(kn, d, false)).rms, test_error(lsq(kn, d, true)).rms});
  }
  s.curves.resize(501, 5);
  for (int i = 0; i <= 500; ++i) {
    const double x = i / 500.0;
    double yc, yd;
    gd.evaluate(&x, &yc);
    ad.evaluate(&x, &yd);
    s.curves.row(i) << x, target(x), 0.0, yc, yd;
  }
  return s;
}

std::string Fig3Summary::full_report() const {
  std::string r;
  char line[200];
  std::snprintf(line, sizeof line, "Fig. 3: y = sin(2πx²), order 3, %d basis functions, %d epochs of gradient descent (%s)\n",
                options.basis, options.epochs, options.batch ? "batch" : "online LMS, annealed step");
  r += line;
  std::snprintf(line, sizeof line, "  %-44s %11s %11s\n", "test on x = j/2000", "RMS", "max");
  r += line;
  auto row = [&](const char* name, const CurveError& e) {
    std::snprintf(line, sizeof line, "  %-44s %11.4e %11.4e\n", name, e.rms, e.max);
    r += line;
  };
  row("(b) initial output, all control vertices 0", zero);
  row("(c) gradient descent, uniform knots", gd_uniform);
  row("(d) gradient descent with knot adaptation", gd_adapted);
  row("least squares, uniform knots", lsq_uniform);
  row("least squares, (d)'s adapted knots", lsq_adapted);
  std::snprintf(line, sizeof line, "  scipy reference (N = 11): LSQ uniform %.3e, best free knots %.3e, zero %.4f\n",
                kFig3Reference.lsq_uniform_rms, kFig3Reference.free_knots_rms, kFig3Reference.zero_rms);
  r += line;
  r += "  knot adaptation gain (least squares, uniform → adapted knots):\n";
  for (const auto& s : sweep) {
    std::snprintf(line, sizeof line, "    N = %2d: %.4e → %.4e  (%.1f×)\n", s.basis, s.lsq_uniform_rms, s.lsq_adapted_rms,
                  s.gain());
    r += line;
  }
  return r;
}

}  // namespace eigenskill::experiments
