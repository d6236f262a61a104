// 01 — the eigenspace of an image sequence (Fig. 1): a pattern seen from a rotating viewpoint,
// energy-normalised (§3.1), its eigenvalues, reconstruction errors, and the mean and first six
// eigenvectors written as one picture.   usage: 01_eigenspace [OUT.png]
#include <cmath>
#include <cstdio>
#include <eigenskill/eigenspace.hpp>
#include <eigenskill/image.hpp>
#include <eigenskill/preprocess.hpp>

using namespace eigenskill;

int main(int argc, char** argv) {
  const std::string out = argc > 1 ? argv[1] : "01_eigenspace.png";
  constexpr int W = 64, H = 48, K = 120;
  Preprocessor pre(PreprocessOptions{});
  Eigenspace::RowMatrix X(K, W * H);
  for (int i = 0; i < K; ++i) {  // the viewing point rotates by 3° per image
    const double th = i * 3.0 * M_PI / 180;
    Image8 img(W, H, 1);
    for (int y = 0; y < H; ++y)
      for (int x = 0; x < W; ++x) {
        const double u = std::cos(th) * (x - W / 2.0) + std::sin(th) * (y - H / 2.0);
        const double v = -std::sin(th) * (x - W / 2.0) + std::cos(th) * (y - H / 2.0);
        img.at(x, y) = static_cast<std::uint8_t>(100 + 80 * std::exp(-(u * u / 200 + v * v / 40)) + 30 * (u > 8));
      }
    if (i == 0) pre.fit(Frame{{img}, {}}, Eigen::MatrixXd(1, 0));
    X.row(i) = pre.apply(Frame{{img}, {}}).transpose();
  }
  EigenspaceOptions o;
  o.components = 6;
  o.solver = Solver::exact;
  const Eigenspace e = Eigenspace::fit(X, o);
  std::printf("eigenspace of %d images of %dx%d (solver %s)\n", K, W, H, e.solver().c_str());
  const auto r = e.explained_variance_ratio();
  double cum = 0;
  for (int i = 0; i < 6; ++i) std::printf("  a%d  eigenvalue %9.4f  explained %5.1f%%  cumulative %5.1f%%\n", i + 1,
                                          e.eigenvalues()[i], 100 * r[i], 100 * (cum += r[i]));
  double worst = 0;
  for (int i = 0; i < K; ++i) worst = std::max<double>(worst, e.residual(X.row(i).transpose()) / X.row(i).norm());
  std::printf("  largest relative reconstruction error with 6 eigenvectors: %.3f\n", worst);
  // mean | a1 … a6 side by side
  std::vector<Image8> tiles;
  for (int k = 0; k < 7; ++k) {
    ImageF f(W, H, 1);
    const Eigen::VectorXf v = k == 0 ? e.mean() : Eigen::VectorXf(e.eigenvectors().col(k - 1));
    for (int p = 0; p < W * H; ++p) f.pixels[static_cast<std::size_t>(p)] = v[p];
    tiles.push_back(to_8bit_scaled(f));
  }
  write_image(out, hstack(tiles));
  std::printf("wrote %s (mean, a1 … a6)\n", out.c_str());
  return 0;
}
