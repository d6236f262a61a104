// The symmetric eigensolver (symmetric_eigen.hpp). The QR step and its deflation test follow
// Eigen's SelfAdjointEigenSolver (tridiagonal_qr_step), so the eigenvalues are those it finds.
#include "symmetric_eigen.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/Jacobi>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <vector>

namespace eigenskill::detail {
using Eigen::Index;

namespace {
struct Rotation {
  Index k;  // acts on coordinates k, k + 1
  double c, s;
};

// One implicit QR step with a Wilkinson shift on the unreduced block [start, end] of T (diagonal
// d, subdiagonal e). Each rotation J (Z ← Z J) is applied to w (Zᵀ w ← Jᵀ Zᵀ w), and kept or
// applied to zmat (Z itself).
void qr_step(Eigen::VectorXd& d, Eigen::VectorXd& e, Index start, Index end, Eigen::MatrixXd& w,
             std::vector<Rotation>* kept, Eigen::MatrixXd* zmat) {
  const double td = (d[end - 1] - d[end]) * 0.5, ee = e[end - 1];
  double mu = d[end];
  if (td == 0) {
    mu -= std::abs(ee);
  } else if (ee != 0) {
    const double e2 = ee * ee, h = std::hypot(td, ee);
    mu -= e2 == 0 ? ee / ((td + (td > 0 ? h : -h)) / ee) : e2 / (td + (td > 0 ? h : -h));
  }
  double x = d[start] - mu, z = e[start];
  for (Index k = start; k < end && z != 0; ++k) {
    Eigen::JacobiRotation<double> rot;
    rot.makeGivens(x, z);
    const double c = rot.c(), s = rot.s();
    // T = Jᵀ T J
    const double sdk = s * d[k] + c * e[k], dkp1 = s * e[k] + c * d[k + 1];
    d[k] = c * (c * d[k] - s * e[k]) - s * (c * e[k] - s * d[k + 1]);
    d[k + 1] = s * sdk + c * dkp1;
    e[k] = c * sdk - s * dkp1;
    if (k > start) e[k - 1] = c * e[k - 1] - s * z;
    x = e[k];  // chasing the bulge
    if (k < end - 1) {
      z = -s * e[k + 1];
      e[k + 1] = c * e[k + 1];
    }
    if (w.cols()) w.applyOnTheLeft(k, k + 1, rot.adjoint());
    if (kept) kept->push_back({k, c, s});
    if (zmat) zmat->applyOnTheRight(k, k + 1, rot);
  }
}
}  // namespace

SymmetricEigen symmetric_eigen(const Eigen::MatrixXd& S, Index top, const Eigen::MatrixXd& W) {
  const Index n = S.rows();
  SymmetricEigen out;
  top = std::clamp<Index>(top, 0, n);
  const Eigen::MatrixXd lower = S.triangularView<Eigen::Lower>();
  if (!lower.allFinite()) return out;  // NaN or Inf: not converged (and no iterations on them)
  if (n == 0) {
    out.converged = true;
    out.vectors.resize(0, top);
    out.projected.resize(0, W.cols());
    return out;
  }
  // scaled to unit max entry against overflow and underflow, as Eigen does
  const double scale = lower.cwiseAbs().maxCoeff();
  const double f = scale > 0 && std::isfinite(scale) ? scale : 1.0;
  const Eigen::MatrixXd Ss = S / f;
  const Eigen::Tridiagonalization<Eigen::MatrixXd> tri(Ss);
  Eigen::VectorXd d = tri.diagonal(), e = tri.subDiagonal();
  Eigen::MatrixXd w;
  if (W.cols()) w = tri.matrixQ().adjoint() * W;
  // About n² rotations are made, 24 bytes each: kept where few vectors are wanted of a matrix up
  // to 4,096 square (≤ ~400 MB; the exact fit of 2,000 × 76,800: 7.9 s, 13.7 s with Z formed);
  // otherwise Z is accumulated as Eigen does (8n² bytes).
  const bool replay = top > 0 && n <= 4096 && 4 * top < n;
  std::vector<Rotation> rotations;
  std::vector<Rotation>* kept = replay ? &rotations : nullptr;
  Eigen::MatrixXd z;
  if (top > 0 && !replay) z = Eigen::MatrixXd::Identity(n, n);
  const double tiny = std::numeric_limits<double>::min(), inv_eps = 1 / std::numeric_limits<double>::epsilon();
  const Index max_iterations = 30 * n;
  Index iterations = 0, start = 0, end = n - 1;
  while (end > 0) {
    for (Index i = start; i < end; ++i) {  // deflate |e_i| <= ε sqrt(|d_i| + |d_i+1|)
      const double se = inv_eps * e[i];
      if (std::abs(e[i]) < tiny || se * se <= std::abs(d[i]) + std::abs(d[i + 1])) e[i] = 0;
    }
    while (end > 0 && e[end - 1] == 0) --end;  // the largest unreduced block at the end
    if (end <= 0) break;
    if (++iterations > max_iterations) break;
    start = end - 1;
    while (start > 0 && e[start - 1] != 0) --start;
    qr_step(d, e, start, end, w, kept, z.size() ? &z : nullptr);
  }
  out.converged = iterations <= max_iterations && d.allFinite();
  std::vector<Index> order(static_cast<std::size_t>(n));
  std::iota(order.begin(), order.end(), Index{0});
  std::stable_sort(order.begin(), order.end(), [&](Index a, Index b) { return d[a] < d[b]; });
  out.values.resize(n);
  out.projected.resize(n, W.cols());
  for (Index i = 0; i < n; ++i) {
    const Index o = order[static_cast<std::size_t>(i)];
    out.values[i] = d[o] * f;
    if (W.cols()) out.projected.row(i) = w.row(o);
  }
  // Z E for the wanted columns E of the identity: Z = J_1 ⋯ J_R, applied last to first
  Eigen::MatrixXd ze = Eigen::MatrixXd::Zero(n, top);
  for (Index j = 0; j < top; ++j) {
    const Index o = order[static_cast<std::size_t>(n - top + j)];
    if (replay)
      ze(o, j) = 1;
    else
      ze.col(j) = z.col(o);
  }
  for (auto r = rotations.rbegin(); r != rotations.rend(); ++r)
    ze.applyOnTheLeft(r->k, r->k + 1, Eigen::JacobiRotation<double>(r->c, r->s));
  out.vectors = tri.matrixQ() * ze;
  return out;
}

}  // namespace eigenskill::detail
