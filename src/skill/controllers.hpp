// Internal: the comparison controllers of the cascade (knn, linear); see skill.hpp.
#pragma once

#include "eigenskill/skill.hpp"

namespace eigenskill {

// Training range of the components: inputs outside it are reported (outside mask).
struct Range {
  Eigen::VectorXd lo, hi;
  std::uint32_t outside(const double* p) const noexcept {
    std::uint32_t m = 0;
    for (Eigen::Index j = 0; j < lo.size(); ++j)
      if (!(p[j] >= lo[j] && p[j] <= hi[j])) m |= 1u << j;
    return m;
  }
};

class KnnController final : public Controller {
 public:
  static constexpr int kMaxNeighbours = 32;
  KnnController(Eigen::MatrixXd P, Eigen::MatrixXd Y, int neighbours);
  ControllerKind kind() const override { return ControllerKind::knn; }
  int inputs() const override { return static_cast<int>(P_.cols()); }
  int outputs() const override { return static_cast<int>(Y_.cols()); }
  std::uint32_t evaluate(const double* p, double* y) const noexcept override;
  std::unique_ptr<Controller> clone() const override { return std::make_unique<KnnController>(*this); }
  const Eigen::MatrixXd& points() const { return P_; }
  const Eigen::MatrixXd& values() const { return Y_; }
  int neighbours() const { return k_; }

 private:
  Eigen::MatrixXd P_, Y_;
  int k_;
  Range range_;
};

class LinearController final : public Controller {
 public:
  LinearController(Eigen::MatrixXd W, Range range) : W_(std::move(W)), range_(std::move(range)) {}
  static LinearController fit(const Eigen::MatrixXd& P, const Eigen::MatrixXd& Y);
  ControllerKind kind() const override { return ControllerKind::linear; }
  int inputs() const override { return static_cast<int>(W_.rows()) - 1; }
  int outputs() const override { return static_cast<int>(W_.cols()); }
  std::uint32_t evaluate(const double* p, double* y) const noexcept override;
  std::unique_ptr<Controller> clone() const override { return std::make_unique<LinearController>(*this); }
  const Eigen::MatrixXd& weights() const { return W_; }  // (1 + n) × outputs, row 0 the offset
  const Range& range() const { return range_; }

 private:
  Eigen::MatrixXd W_;
  Range range_;
};

Range range_of(const Eigen::MatrixXd& P);

}  // namespace eigenskill
