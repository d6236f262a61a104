// Internal: the projection p = Aᵀ(x − m) in fixed point, read straight from 8-bit frames. The
// energy normalisation of §3.1 is a scale per modality, so Aᵀx = Σ_k s_k · A_kᵀu_k with u_k the
// modality's raw bytes: one integer dot product per eigenvector over the bytes (int8_dot.hpp), no
// pattern vector. The controller's n eigenvectors and the mean are wide (a ≈ scale · q,
// |q| ≤ 8,255, their rounding far below the model's error; summed as two byte columns), the
// novelty tests' other N − n single bytes (|q| ≤ 64: their thresholds are coarse); each column has
// its own scale. The numeric sensor rows stay in float.
#pragma once

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "eigenskill/eigenspace.hpp"
#include "eigenskill/preprocess.hpp"
#include "../util/files.hpp"

namespace eigenskill::detail {

class QuantizedProjection {
 public:
  QuantizedProjection() = default;
  // Empty unless every image modality reads bytes as they are (no filter; gray only from
  // 1-channel images).
  QuantizedProjection(const Eigenspace& e, int controller_components, const Preprocessor& pre);
  bool empty() const { return cols_ == 0; }
  // The frame's images are 8-bit (the frame's shapes checked before).
  bool applies(const FrameView& frame) const noexcept;
  // The N components into p; returns the residual. no_energy / not_finite as the preprocessor.
  // Images whose pixels or rows lie apart are packed into scratch first (scratch_bytes() of it).
  PatternStatus project(const FrameView& frame, float* p, double& residual, std::uint8_t* scratch) const noexcept;
  std::size_t scratch_bytes() const noexcept { return static_cast<std::size_t>(image_dim_); }

 private:
  struct Modality {
    int source = 0, x0 = 0, y0 = 0, width = 0, height = 0, channels = 1;
    Eigen::Index offset = 0, size = 0;
    double scale = 1;  // the preprocessor's block scale
  };
  std::vector<Modality> modalities_;
  Eigen::Index image_dim_ = 0;
  int cols_ = 0;                    // N + 1: the eigenvectors, then the mean
  int n_ = 0;                       // the controller's eigenvectors
  // The tables, a column of image_dim_ bytes each: the wide columns (0 … n−1, then the mean) as
  // their high and low bytes, then the single-byte ones (n … N−1). Filled once at load: huge pages.
  std::vector<std::int8_t, util::HugePageAllocator<std::int8_t>> bytes_;
  int byte_columns() const noexcept { return 2 * (n_ + 1) + (cols_ - 1 - n_); }
  bool wide(int c) const noexcept { return c < n_ || c == cols_ - 1; }  // eigenspace column c is wide
  int byte_column(int c) const noexcept {  // the first byte column of eigenspace column c (N: the mean)
    return c < n_ ? 2 * c : c == cols_ - 1 ? 2 * n_ : 2 * (n_ + 1) + (c - n_);
  }
  std::vector<double> col_scale_;   // per column (in the eigenspace's order)
  Eigen::MatrixXf numeric_rows_;    // the numeric block's rows of [A | m]
  Preprocessor pre_;                // for the numeric block (standardisation)
  Eigen::VectorXd atm_;             // Ãᵀm̃, with the quantised columns
  double mean_norm2_ = 0;           // ‖m̃‖²
  Eigen::MatrixXd gram_inv_;        // (ÃᵀÃ)⁻¹ (N × N)
};

}  // namespace eigenskill::detail
