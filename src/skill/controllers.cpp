// The knn and linear controllers the B-spline controller is measured against.
#include "controllers.hpp"

#include <Eigen/QR>
#include <algorithm>
#include <cmath>

namespace eigenskill {

Range range_of(const Eigen::MatrixXd& P) { return {P.colwise().minCoeff().transpose(), P.colwise().maxCoeff().transpose()}; }

KnnController::KnnController(Eigen::MatrixXd P, Eigen::MatrixXd Y, int neighbours)
    : P_(std::move(P)), Y_(std::move(Y)), k_(neighbours) {
  if (P_.rows() != Y_.rows() || P_.rows() < 1) throw Error("knn: need matching, non-empty samples");
  if (k_ < 1 || k_ > kMaxNeighbours)
    throw OptionError("SkillOptions.knn_neighbours", "must be in 1.." + std::to_string(kMaxNeighbours));
  k_ = std::min<int>(k_, static_cast<int>(P_.rows()));
  range_ = range_of(P_);
}

std::uint32_t KnnController::evaluate(const double* p, double* y) const noexcept {
  double best_d[kMaxNeighbours];
  Eigen::Index best_i[kMaxNeighbours];
  int have = 0;
  const Eigen::Index n = P_.cols();
  for (Eigen::Index i = 0; i < P_.rows(); ++i) {
    double d = 0;
    for (Eigen::Index j = 0; j < n; ++j) {
      const double t = P_(i, j) - p[j];
      d += t * t;
    }
    if (have == k_ && d >= best_d[have - 1]) continue;
    int pos = have < k_ ? have++ : have - 1;  // insertion into the sorted short list
    while (pos > 0 && best_d[pos - 1] > d) {
      best_d[pos] = best_d[pos - 1];
      best_i[pos] = best_i[pos - 1];
      --pos;
    }
    best_d[pos] = d;
    best_i[pos] = i;
  }
  // Inverse-distance weights; an exact hit takes its own value.
  double wsum = 0;
  for (Eigen::Index o = 0; o < Y_.cols(); ++o) y[o] = 0;
  for (int t = 0; t < have; ++t) {
    const double w = 1.0 / (std::sqrt(best_d[t]) + 1e-12);
    wsum += w;
    for (Eigen::Index o = 0; o < Y_.cols(); ++o) y[o] += w * Y_(best_i[t], o);
  }
  for (Eigen::Index o = 0; o < Y_.cols(); ++o) y[o] /= wsum;
  return range_.outside(p);
}

LinearController LinearController::fit(const Eigen::MatrixXd& P, const Eigen::MatrixXd& Y) {
  if (P.rows() != Y.rows() || P.rows() <= P.cols()) throw Error("linear: need more samples than inputs");
  Eigen::MatrixXd A(P.rows(), P.cols() + 1);
  A.col(0).setOnes();
  A.rightCols(P.cols()) = P;
  Eigen::MatrixXd W = A.colPivHouseholderQr().solve(Y);
  return LinearController(std::move(W), range_of(P));
}

std::uint32_t LinearController::evaluate(const double* p, double* y) const noexcept {
  for (Eigen::Index o = 0; o < W_.cols(); ++o) {
    double s = W_(0, o);
    for (Eigen::Index j = 1; j < W_.rows(); ++j) s += W_(j, o) * p[j - 1];
    y[o] = s;
  }
  return range_.outside(p);
}

std::unique_ptr<Controller> make_knn(const Eigen::MatrixXd& P, const Eigen::MatrixXd& Y, int neighbours) {
  return std::make_unique<KnnController>(P, Y, neighbours);
}
std::unique_ptr<Controller> make_linear(const Eigen::MatrixXd& P, const Eigen::MatrixXd& Y) {
  return std::make_unique<LinearController>(LinearController::fit(P, Y));
}

}  // namespace eigenskill
