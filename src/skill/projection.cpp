// The 8-bit projection (projection.hpp).
#include "projection.hpp"

#include <array>
#include <cmath>
#include <vector>

#include "int8_dot.hpp"

namespace eigenskill::detail {
using Eigen::Index;

QuantizedProjection::QuantizedProjection(const Eigenspace& e, int controller_components, const Preprocessor& pre) {
  const auto& opt = pre.options();
  for (std::size_t k = 0; k < opt.images.size(); ++k) {
    const auto& im = opt.images[k];
    const auto& shape = pre.input_shapes()[static_cast<std::size_t>(im.source)];
    if (im.filter != ImageFilter::none || (!im.colour && shape[2] != 1)) return;  // not a plain copy of the bytes
    const auto& b = pre.blocks()[k];
    modalities_.push_back({im.source, im.roi ? im.roi->x : 0, im.roi ? im.roi->y : 0, b.width, b.height,
                           im.colour ? shape[2] : 1, b.offset, b.size, pre.block_scale(k)});
    image_dim_ = b.offset + b.size;
  }
  if (modalities_.empty()) return;
  pre_ = pre;
  const Index N = e.components(), numeric = pre.dim() - image_dim_;
  cols_ = static_cast<int>(N + 1);
  n_ = std::min(controller_components, static_cast<int>(N));
  const auto dim = static_cast<std::size_t>(image_dim_);
  wide_.resize(static_cast<std::size_t>(n_ + 1) * dim);
  narrow_.resize(static_cast<std::size_t>(N - n_) * dim);
  col_scale_.resize(static_cast<std::size_t>(cols_));
  // Quantise column c to q = round(v / s), s = max|v| / top, and return its dequantised copy s·q
  // (the mean column first: atm_ and the mean's norm are computed from what project() will use).
  // At load time too, so float arithmetic and nearbyint (vectorised) rather than lround.
  std::vector<float> deq(dim), mean_deq(dim);
  auto quantise = [&](int c, std::vector<float>& out) {
    const bool wide = c < n_ || c == N;
    const auto col = e.basis().col(c).head(image_dim_);
    const float peak = col.cwiseAbs().maxCoeff();
    const float s = peak > 0 ? peak / static_cast<float>(wide ? kMax16 : 127) : 1.0f, inv = 1 / s;
    col_scale_[static_cast<std::size_t>(c)] = s;
    const std::size_t at = static_cast<std::size_t>(wide ? (c == N ? n_ : c) : c - n_) * dim;
    const float* v = col.data();
    if (wide) {
      std::int16_t* q = wide_.data() + at;
      for (std::size_t j = 0; j < dim; ++j) q[j] = static_cast<std::int16_t>(std::nearbyint(v[j] * inv));
      for (std::size_t j = 0; j < dim; ++j) out[j] = s * static_cast<float>(q[j]);
    } else {
      std::int8_t* q = narrow_.data() + at;
      for (std::size_t j = 0; j < dim; ++j) q[j] = static_cast<std::int8_t>(std::nearbyint(v[j] * inv));
      for (std::size_t j = 0; j < dim; ++j) out[j] = s * static_cast<float>(q[j]);
    }
  };
  quantise(static_cast<int>(N), mean_deq);
  atm_.resize(N);
  for (int c = 0; c < N; ++c) {
    quantise(c, deq);
    double dot = 0;
    for (std::size_t j = 0; j < dim; ++j) dot += static_cast<double>(deq[j]) * mean_deq[j];
    atm_[c] = dot;
  }
  mean_norm2_ = 0;
  for (std::size_t j = 0; j < dim; ++j) mean_norm2_ += static_cast<double>(mean_deq[j]) * mean_deq[j];
  numeric_rows_ = e.basis().bottomRows(numeric);
  if (numeric) {
    const Eigen::MatrixXd nr = numeric_rows_.cast<double>();
    atm_ += nr.leftCols(N).transpose() * nr.col(N);
    mean_norm2_ += nr.col(N).squaredNorm();
  }
}

bool QuantizedProjection::applies(const FrameView& frame) const noexcept {
  for (const auto& m : modalities_) {
    if (static_cast<std::size_t>(m.source) >= frame.images.size()) return false;
    const ImageView& v = frame.images[static_cast<std::size_t>(m.source)];
    if (v.sample != ImageView::Sample::u8 || v.pixel_stride != v.channels) return false;
  }
  return !modalities_.empty();
}

PatternStatus QuantizedProjection::project(const FrameView& frame, float* p, double& residual) const noexcept {
  static const DotKernels& k = best_dot_kernels();
  std::array<double, kMaxComponents + 1> r{};
  std::array<std::int64_t, kMaxComponents + 1> d{};
  const int N = cols_ - 1;
  double xx = 0;
  for (const auto& m : modalities_) {
    const ImageView& v = frame.images[static_cast<std::size_t>(m.source)];
    const ByteRegion region{v.row(m.y0) + static_cast<std::ptrdiff_t>(m.x0) * v.pixel_stride, v.row_stride, m.height,
                            m.width * m.channels};
    // d: the wide columns (0 … n−1, the mean) first, then the narrow ones (n … N−1)
    std::fill_n(d.begin(), cols_, 0);
    const auto dim = static_cast<std::size_t>(image_dim_);
    std::int64_t energy = 0;
    k.dot16(region, wide_.data() + m.offset, dim, n_ + 1, d.data(), &energy);
    if (energy == 0) return PatternStatus::no_energy;
    k.dot8(region, narrow_.data() + m.offset, dim, N - n_, d.data() + n_ + 1);
    // §3.1: the block normed to scale · sqrt(size), i.e. x = s · u
    const double s = m.scale * std::sqrt(static_cast<double>(m.size) / static_cast<double>(energy));
    for (int c = 0; c < n_; ++c) r[static_cast<std::size_t>(c)] += s * static_cast<double>(d[static_cast<std::size_t>(c)]);
    r[static_cast<std::size_t>(N)] += s * static_cast<double>(d[static_cast<std::size_t>(n_)]);
    for (int c = n_; c < N; ++c) r[static_cast<std::size_t>(c)] += s * static_cast<double>(d[static_cast<std::size_t>(c + 1)]);
    xx += s * s * static_cast<double>(energy);
  }
  for (int c = 0; c < cols_; ++c) r[static_cast<std::size_t>(c)] *= col_scale_[static_cast<std::size_t>(c)];
  if (numeric_rows_.rows()) {
    std::array<float, 1024> x{};
    if (numeric_rows_.rows() > static_cast<Index>(x.size())) return PatternStatus::missing_input;
    if (const auto s = pre_.apply_numeric(frame, x.data()); s != PatternStatus::ok) return s;
    for (Index j = 0; j < numeric_rows_.rows(); ++j) {
      const double xj = x[static_cast<std::size_t>(j)];
      xx += xj * xj;
      for (int c = 0; c < cols_; ++c) r[static_cast<std::size_t>(c)] += xj * numeric_rows_(j, c);
    }
  }
  double pp = 0;
  for (int c = 0; c < N; ++c) {
    const double pc = r[static_cast<std::size_t>(c)] - atm_[c];
    p[c] = static_cast<float>(pc);
    pp += pc * pc;
  }
  // ‖x − m‖² − ‖p‖² = xᵀx − 2 mᵀx + mᵀm − ‖p‖² (as in the float path)
  residual = std::sqrt(std::max(xx - 2 * r[static_cast<std::size_t>(N)] + mean_norm2_ - pp, 0.0));
  return PatternStatus::ok;
}

}  // namespace eigenskill::detail
