// The 8-bit projection (projection.hpp).
#include "projection.hpp"

#include <array>
#include <cmath>
#include <cstring>
#include <vector>

#include <Eigen/Cholesky>

#include "../eigenspace/halves.hpp"
#include "int8_dot.hpp"

namespace eigenskill::detail {
using Eigen::Index;

// Below this many table bytes a pass is too short to share with the helper thread.
constexpr Index kSharedPass = Index{1} << 17;

QuantizedProjection::QuantizedProjection(const Eigenspace& e, int controller_components, const Preprocessor& pre) {
  const auto& opt = pre.options();
  for (std::size_t k = 0; k < opt.images.size(); ++k) {
    const auto& im = opt.images[k];
    const auto& shape = pre.input_shapes()[static_cast<std::size_t>(im.source)];
    if (im.filter != ImageFilter::none || im.resize_width || (!im.colour && shape[2] != 1)) return;  // not a plain copy of the bytes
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
  bytes_.resize(static_cast<std::size_t>(byte_columns()) * dim);
  col_scale_.resize(static_cast<std::size_t>(cols_));
  // Quantise column c to q = round(v / s), s = max|v| / top; a wide q is stored as its two bytes
  // (split_wide). At load time too, so float arithmetic and nearbyint (vectorised) rather than lround.
  std::vector<float> qf(dim);
  for (int c = 0; c <= N; ++c) {
    const auto col = e.basis().col(c).head(image_dim_);
    const float peak = col.cwiseAbs().maxCoeff();
    // a peak so small that 1/s overflows (below ~1e-34: a column all but zero on the image rows)
    // is quantised as zero, not as inf or NaN cast to an integer
    const float fit = peak / static_cast<float>(wide(c) ? kMaxWide : kMaxEntry);
    const float s = fit > 0 && std::isfinite(1 / fit) ? fit : 1.0f, inv = 1 / s;
    col_scale_[static_cast<std::size_t>(c)] = s;
    const float* v = col.data();
    for (std::size_t j = 0; j < dim; ++j) qf[j] = std::nearbyint(v[j] * inv);
    std::int8_t* q = bytes_.data() + static_cast<std::size_t>(byte_column(c)) * dim;
    if (wide(c))
      for (std::size_t j = 0; j < dim; ++j) split_wide(static_cast<int>(qf[j]), q[j], q[dim + j]);
    else
      for (std::size_t j = 0; j < dim; ++j) q[j] = static_cast<std::int8_t>(qf[j]);
  }
  // The Gram matrix of what project() uses, [Ã | m̃] — the dequantised columns s·q (exact in
  // double) over the image rows, the float numeric rows — a block of rows at a time: Ãᵀm̃, ‖m̃‖²
  // and ÃᵀÃ, which differs from I by the rounding of the columns. The residual
  // ‖x − m̃‖² − ‖p‖² is a small difference of large terms; taking ‖p‖² as pᵀ(ÃᵀÃ)⁻¹p makes it the
  // exact distance from span(Ã) instead of keeping the rounding (the 8-bit novelty columns moved
  // the residuals of noise-free frames by up to 32% of their threshold, now ~1%).
  numeric_rows_ = e.basis().bottomRows(numeric);
  atm_ = Eigen::VectorXd::Zero(N);
  Eigen::MatrixXd G = Eigen::MatrixXd::Zero(N, N);
  mean_norm2_ = 0;
  constexpr std::size_t kRows = 2048;
  Eigen::MatrixXd D(static_cast<Index>(std::min(dim, kRows)), N + 1);
  using Bytes = Eigen::Map<const Eigen::Matrix<std::int8_t, Eigen::Dynamic, 1>>;
  for (std::size_t j0 = 0; j0 < dim; j0 += kRows) {
    const auto rows = static_cast<Index>(std::min(kRows, dim - j0));
    for (int c = 0; c <= N; ++c) {
      const double s = col_scale_[static_cast<std::size_t>(c)];
      const std::int8_t* q = bytes_.data() + static_cast<std::size_t>(byte_column(c)) * dim + j0;
      auto d = D.col(c).head(rows);
      if (wide(c))
        d = s * (128 * Bytes(q, rows).cast<double>() + Bytes(q + dim, rows).cast<double>());
      else
        d = s * Bytes(q, rows).cast<double>();
    }
    atm_.noalias() += D.topLeftCorner(rows, N).transpose() * D.col(N).head(rows);
    G.selfadjointView<Eigen::Lower>().rankUpdate(D.topLeftCorner(rows, N).transpose());
    mean_norm2_ += D.col(N).head(rows).squaredNorm();
  }
  if (numeric) {
    const Eigen::MatrixXd nr = numeric_rows_.cast<double>();
    atm_.noalias() += nr.leftCols(N).transpose() * nr.col(N);
    mean_norm2_ += nr.col(N).squaredNorm();
    G.selfadjointView<Eigen::Lower>().rankUpdate(nr.leftCols(N).transpose());
  }
  // ÃᵀÃ is I up to the columns' rounding, so its explicit inverse is as accurate as a solve, and
  // pᵀ(ÃᵀÃ)⁻¹p is then one vectorised N × N product instead of a forward substitution's chain of
  // dependent steps. Positive definite unless the rounding erased a column: then I.
  const Eigen::LLT<Eigen::MatrixXd> llt(G);  // reads the lower triangle, the one filled
  gram_inv_ = llt.info() == Eigen::Success ? Eigen::MatrixXd(llt.solve(Eigen::MatrixXd::Identity(N, N)))
                                           : Eigen::MatrixXd::Identity(N, N);
}

bool QuantizedProjection::applies(const FrameView& frame) const noexcept {
  for (const auto& m : modalities_) {
    if (static_cast<std::size_t>(m.source) >= frame.images.size()) return false;
    const ImageView& v = frame.images[static_cast<std::size_t>(m.source)];
    if (v.sample != ImageView::Sample::u8) return false;
  }
  return !modalities_.empty();
}

PatternStatus QuantizedProjection::project(const FrameView& frame, float* p, double& residual,
                                           std::uint8_t* scratch) const noexcept {
  static const DotKernels& k = best_dot_kernels();
  // Stack buffers sized for kMaxComponents, only their first entries used and set: zeroing all of
  // them took ~10 KB of memset per frame (3% of predict's time in a profile).
  std::array<double, kMaxComponents + 1> r;
  std::array<std::int64_t, 2 * kMaxComponents + 2> d;  // byte_columns() ≤ N + n + 2
  const int N = cols_ - 1;
  std::fill_n(r.begin(), cols_, 0.0);
  double xx = 0;
  for (const auto& m : modalities_) {
    const ImageView& v = frame.images[static_cast<std::size_t>(m.source)];
    ByteRegion region{v.row(m.y0) + static_cast<std::ptrdiff_t>(m.x0) * v.pixel_stride, v.row_stride, m.height,
                      m.width * m.channels};
    // Pixels apart (a strided numpy view) or rows apart (a region of interest, padded rows):
    // packed into scratch first, so the kernels read one contiguous row
    if (v.pixel_stride != v.channels || (m.height > 1 && region.row_stride != region.row_bytes)) {
      std::uint8_t* out = scratch + m.offset;
      for (int y = 0; y < m.height; ++y, out += region.row_bytes) {
        const std::uint8_t* row = region.data + y * region.row_stride;
        if (v.pixel_stride == v.channels) {
          std::memcpy(out, row, static_cast<std::size_t>(region.row_bytes));
          continue;
        }
        for (int x = 0; x < m.width; ++x)
          for (int ch = 0; ch < m.channels; ++ch) out[x * m.channels + ch] = row[x * v.pixel_stride + ch];
      }
      region = {scratch + m.offset, region.row_bytes, m.height, region.row_bytes};
    }
    // d: the byte columns (two per wide column), then Σ u·q per eigenspace column. Large
    // regions in two halves of rows (the second on the helper thread under set_online_threads(2));
    // the sums are exact integers, so the halves do not change them.
    const int B = byte_columns();
    std::fill_n(d.begin(), B, 0);
    std::int64_t energy = 0;
    const std::int8_t* q = bytes_.data() + m.offset;
    const auto stride = static_cast<std::size_t>(image_dim_);
    if (m.size * B < kSharedPass || region.rows < 2) {
      k.dot(region, q, stride, B, d.data(), &energy);
    } else {
      std::array<std::int64_t, 2 * kMaxComponents + 2> d1;
      std::fill_n(d1.begin(), B, 0);
      std::int64_t energy1 = 0;
      const int h0 = region.rows / 2;
      auto half = [&](int h) {
        if (h == 0) {
          k.dot({region.data, region.row_stride, h0, region.row_bytes}, q, stride, B, d.data(), &energy);
        } else {
          k.dot({region.data + h0 * region.row_stride, region.row_stride, region.rows - h0, region.row_bytes},
                q + static_cast<std::ptrdiff_t>(h0) * region.row_bytes, stride, B, d1.data(), &energy1);
        }
      };
      halves(half);
      for (int b = 0; b < B; ++b) d[static_cast<std::size_t>(b)] += d1[static_cast<std::size_t>(b)];
      energy += energy1;
    }
    if (energy == 0) return PatternStatus::no_energy;
    // §3.1: the block normed to scale · sqrt(size), i.e. x = s · u
    const double s = m.scale * std::sqrt(static_cast<double>(m.size) / static_cast<double>(energy));
    for (int c = 0; c <= N; ++c) {
      const auto b = static_cast<std::size_t>(byte_column(c));
      const std::int64_t dot = wide(c) ? 128 * d[b] + d[b + 1] : d[b];
      r[static_cast<std::size_t>(c)] += s * static_cast<double>(dot);
    }
    xx += s * s * static_cast<double>(energy);
  }
  for (int c = 0; c < cols_; ++c) r[static_cast<std::size_t>(c)] *= col_scale_[static_cast<std::size_t>(c)];
  if (numeric_rows_.rows()) {
    std::array<float, 1024> x;  // all numeric_rows_.rows() written by apply_numeric
    if (numeric_rows_.rows() > static_cast<Index>(x.size())) return PatternStatus::missing_input;
    if (const auto s = pre_.apply_numeric(frame, x.data()); s != PatternStatus::ok) return s;
    for (Index j = 0; j < numeric_rows_.rows(); ++j) {
      const double xj = x[static_cast<std::size_t>(j)];
      xx += xj * xj;
      for (int c = 0; c < cols_; ++c) r[static_cast<std::size_t>(c)] += xj * numeric_rows_(j, c);
    }
  }
  for (int c = 0; c < N; ++c) {
    r[static_cast<std::size_t>(c)] -= atm_[c];
    p[c] = static_cast<float>(r[static_cast<std::size_t>(c)]);
  }
  // pᵀ(ÃᵀÃ)⁻¹p, into a stack buffer (no allocation)
  std::array<double, kMaxComponents> g;  // all N written by the product
  const Eigen::Map<const Eigen::VectorXd> pv(r.data(), N);
  Eigen::Map<Eigen::VectorXd> gp(g.data(), N);
  gp.noalias() = gram_inv_ * pv;
  const double pp = pv.dot(gp);
  // ‖x − m̃‖² − pᵀ(ÃᵀÃ)⁻¹p = xᵀx − 2 m̃ᵀx + m̃ᵀm̃ − pp: xᵀx and m̃ᵀx are exact integer sums,
  // so the difference keeps the small residual (the float path centres x instead)
  residual = std::sqrt(std::max(xx - 2 * r[static_cast<std::size_t>(N)] + mean_norm2_ - pp, 0.0));
  return PatternStatus::ok;
}

}  // namespace eigenskill::detail
