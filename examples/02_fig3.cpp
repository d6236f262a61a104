// 02 — Fig. 3: a B-spline fuzzy controller learns y = sin(2πx²) by gradient descent, with and
// without knot adaptation; the curves go to a CSV and matplotlib draws them.
// usage: 02_fig3 [OUT.png]
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <eigenskill/bspline.hpp>
#include <fstream>
#include <string>

using namespace eigenskill;

int main(int argc, char** argv) {
  const std::string out = argc > 1 ? argv[1] : "02_fig3.png";
  Eigen::MatrixXd P(200, 1), Y(200, 1);
  for (int i = 0; i < 200; ++i) P(i, 0) = i / 199.0, Y(i, 0) = std::sin(2 * M_PI * P(i, 0) * P(i, 0));
  const KnotVector uniform = KnotVector::uniform(3, 11, 0, 1);
  TrainingOptions gd;
  gd.method = FitMethod::gd;  // §3.2: control vertices by gradient descent, 2000 epochs
  gd.epochs = 2000;
  gd.rate = 0.5;
  gd.rate_decay = 0.01;
  BsplineController fixed({uniform}, 1), adapted({uniform}, 1);
  const auto a = train(fixed, P, Y, gd);
  gd.adapt_knots = true;  // §3.2 step 7
  const auto b = train(adapted, P, Y, gd);
  std::printf("fixed knots:   %s\nadapted knots: %s\n", a.brief().c_str(), b.brief().c_str());
  const std::string csv = out + ".csv";
  std::ofstream f(csv);
  f << "x,true,fixed,adapted\n";
  for (int i = 0; i <= 400; ++i) {
    const double x = i / 400.0;
    double y1, y2;
    fixed.evaluate(&x, &y1);
    adapted.evaluate(&x, &y2);
    f << x << "," << std::sin(2 * M_PI * x * x) << "," << y1 << "," << y2 << "\n";
  }
  f.close();
  const std::string cmd = "/usr/bin/python3 -c \"import matplotlib; matplotlib.use('Agg'); import matplotlib.pyplot as p, numpy as n;"
                          "d=n.genfromtxt('" + csv + "',delimiter=',',names=True); p.figure(figsize=(6,3));"
                          "p.plot(d['x'],d['true'],lw=3,c='#bbb',label='sin(2 pi x^2)'); p.plot(d['x'],d['fixed'],label='fixed knots');"
                          "p.plot(d['x'],d['adapted'],label='knot adaptation'); p.legend(); p.savefig('" + out + "',dpi=100)\"";
  if (std::system(cmd.c_str()) != 0) {
    std::fprintf(stderr, "02_fig3: matplotlib (python3-matplotlib) is needed for the picture; the curves are in %s\n", csv.c_str());
    return 1;
  }
  std::printf("wrote %s\n", out.c_str());
  return 0;
}
