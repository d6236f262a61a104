// Energy normalisation (§3.1) and modality fusion (§6, Fig. 13).
#include "eigenskill/preprocess.hpp"

#include <algorithm>
#include <cmath>

#include "../util/names.hpp"

namespace eigenskill {

bool normalise_energy(std::span<const float> f, float c, std::span<float> g) {
  if (f.empty() || g.size() != f.size()) return false;
  // Eigen's vectorised float sum of squares (fixed order, so deterministic); ample for a scale.
  const double energy = Eigen::Map<const Eigen::VectorXf>(f.data(), static_cast<Eigen::Index>(f.size())).squaredNorm();
  if (!(energy > 0) || !std::isfinite(energy)) return false;
  const float s = static_cast<float>(c * std::sqrt(static_cast<double>(f.size()) / energy));
  Eigen::Map<Eigen::VectorXf>(g.data(), static_cast<Eigen::Index>(g.size())) =
      s * Eigen::Map<const Eigen::VectorXf>(f.data(), static_cast<Eigen::Index>(f.size()));
  return true;
}

namespace {
constexpr std::pair<ImageFilter, std::string_view> kFilterNames[] = {{ImageFilter::none, "none"},
                                                                     {ImageFilter::gradient, "gradient"}};
}
std::string to_string(ImageFilter f) { return util::name_of(kFilterNames, f); }
ImageFilter image_filter_from_string(const std::string& s) {
  return util::parse_name(kFilterNames, s, "ImageModality.filter");
}

std::string to_string(PatternStatus s) {
  switch (s) {
    case PatternStatus::ok: return "ok";
    case PatternStatus::wrong_size: return "the image size differs from the training images'";
    case PatternStatus::wrong_channels: return "the image's channels (gray/colour) differ from the training images'";
    case PatternStatus::missing_input: return "the frame has fewer images or sensor values than the model takes";
    case PatternStatus::no_energy: return "pattern has no energy (all-zero image)";
    case PatternStatus::not_finite: return "pattern has NaN or Inf values";
    case PatternStatus::not_finite_output:
      return "the model's correction for this frame is not finite (a damaged model file, or tables that overflow): "
             "retrain or restore the model";
  }
  return "?";
}

std::optional<OptionError> PreprocessOptions::check() const {
  if (!(c > 0) || !std::isfinite(c)) return OptionError("PreprocessOptions.c", "must be a positive finite number");
  if (images.empty() && numeric.indices.empty())
    return OptionError("PreprocessOptions.images", "no modality (need at least one image or numeric input)");
  for (const auto& m : images) {
    if (!(m.weight > 0) || !std::isfinite(m.weight))
      return OptionError("ImageModality.weight", "must be a positive finite number");
    if (m.source < 0) return OptionError("ImageModality.source", "must be >= 0");
    if ((m.resize_width == 0) != (m.resize_height == 0) || m.resize_width < 0 || m.resize_height < 0 ||
        m.resize_width > 4096 || m.resize_height > 4096)
      return OptionError("ImageModality.resize", std::to_string(m.resize_width) + "x" + std::to_string(m.resize_height) +
                                                    " is not a size WxH with W, H in 1..4096");
  }
  if (!numeric.indices.empty() && (!(numeric.weight > 0) || !std::isfinite(numeric.weight)))
    return OptionError("NumericModality.weight", "must be a positive finite number");
  return std::nullopt;
}

Preprocessor::Preprocessor(PreprocessOptions options) : options_(std::move(options)) {
  if (auto bad = options_.check()) throw *bad;
}

void Preprocessor::fit(const Frame& first, const Eigen::MatrixXd& values) {
  std::vector<ImageView> views(first.images.begin(), first.images.end());
  fit(FrameView{views, first.values}, values);
}

void Preprocessor::fit(const FrameView& first, const Eigen::MatrixXd& values) {
  shapes_.clear();
  for (const auto& img : first.images) shapes_.push_back({img.width, img.height, img.channels});
  for (const auto& m : options_.images) {
    if (m.source >= static_cast<int>(first.images.size()))
      throw OptionError("ImageModality.source", std::to_string(m.source) + " but the frame has " +
                                  std::to_string(first.images.size()) + " images");
    const auto& s = shapes_[static_cast<std::size_t>(m.source)];
    if (m.roi && !m.roi->inside(s[0], s[1]))
      throw OptionError("ImageModality.roi", m.roi->str() + " is not inside the " +
                                  std::to_string(s[0]) + "x" + std::to_string(s[1]) + " image");
  }
  const auto& idx = options_.numeric.indices;
  num_mean_.setZero(static_cast<Eigen::Index>(idx.size()));
  num_scale_.setOnes(static_cast<Eigen::Index>(idx.size()));
  for (std::size_t j = 0; j < idx.size(); ++j) {
    if (idx[j] < 0 || idx[j] >= values.cols())
      throw OptionError("NumericModality.indices", std::to_string(idx[j]) + " is out of range");
    const auto col = values.col(idx[j]);
    const double mean = col.mean();
    const double sd = values.rows() > 1 ? std::sqrt((col.array() - mean).square().sum() / (values.rows() - 1)) : 0.0;
    num_mean_[static_cast<Eigen::Index>(j)] = mean;
    num_scale_[static_cast<Eigen::Index>(j)] = sd > 1e-12 ? 1.0 / sd : 1.0;  // constant column: just centred
  }
  layout();
}

Preprocessor Preprocessor::from_parts(PreprocessOptions options, std::vector<std::array<int, 3>> shapes,
                                      Eigen::VectorXd mean, Eigen::VectorXd scale) {
  Preprocessor p(std::move(options));
  p.shapes_ = std::move(shapes);
  p.num_mean_ = std::move(mean);
  p.num_scale_ = std::move(scale);
  if (p.num_mean_.size() != static_cast<Eigen::Index>(p.options_.numeric.indices.size()) ||
      p.num_scale_.size() != p.num_mean_.size())
    throw Error("preprocess: the numeric scaling does not match the numeric inputs");
  for (const auto& m : p.options_.images)
    if (m.source >= static_cast<int>(p.shapes_.size()))
      throw Error("preprocess: image modality " + std::to_string(m.source) + " has no input shape");
  p.layout();
  return p;
}

void Preprocessor::layout() {
  blocks_.clear();
  Eigen::Index off = 0;
  for (const auto& m : options_.images) {
    const auto& s = shapes_[static_cast<std::size_t>(m.source)];
    const int w = m.resize_width ? m.resize_width : m.roi ? m.roi->width : s[0];
    const int h = m.resize_height ? m.resize_height : m.roi ? m.roi->height : s[1];
    const int c = m.colour ? s[2] : 1;
    blocks_.push_back({off, static_cast<Eigen::Index>(w) * h * c, w, h, c});
    off += blocks_.back().size;
  }
  if (!options_.numeric.indices.empty()) {
    const auto n = static_cast<Eigen::Index>(options_.numeric.indices.size());
    blocks_.push_back({off, n, static_cast<int>(n), 1, 1});
    off += n;
  }
  dim_ = off;
}

namespace {
template <typename S>
const S* pixel(const ImageView& img, int x, int y) {
  return reinterpret_cast<const S*>(img.row(y) + x * img.pixel_stride);
}

// Brightness (gray or colour) of the region into out, row-major, interleaved channels.
template <typename S>
void extract(const ImageView& img, int x0, int y0, int w, int h, bool colour, float* out) {
  const int c = img.channels;
  const bool packed = img.pixel_stride == static_cast<std::ptrdiff_t>(c * sizeof(S));
  for (int y = 0; y < h; ++y) {
    const S* row = pixel<S>(img, x0, y0 + y);
    if (packed && (colour || c == 1)) {  // the common case: contiguous samples
      for (int i = 0; i < w * (colour ? c : 1); ++i) *out++ = static_cast<float>(row[i]);
      continue;
    }
    for (int x = 0; x < w; ++x) {
      const S* p = pixel<S>(img, x0 + x, y0 + y);
      if (colour)
        for (int k = 0; k < c; ++k) *out++ = static_cast<float>(p[k]);
      else
        *out++ = c == 1 ? static_cast<float>(p[0]) : luma(static_cast<float>(p[0]), static_cast<float>(p[1]), static_cast<float>(p[2]));
    }
  }
}

template <typename S>
float gray_at(const ImageView& img, int x, int y) {
  x = x < 0 ? 0 : (x >= img.width ? img.width - 1 : x);
  y = y < 0 ? 0 : (y >= img.height ? img.height - 1 : y);
  const S* p = pixel<S>(img, x, y);
  return img.channels == 1 ? static_cast<float>(p[0])
                           : luma(static_cast<float>(p[0]), static_cast<float>(p[1]), static_cast<float>(p[2]));
}

// Sobel gradient magnitude of the gray image at (x, y) (borders replicated).
template <typename S>
float sobel_at(const ImageView& img, int x, int y) {
  const float a = gray_at<S>(img, x - 1, y - 1), b = gray_at<S>(img, x, y - 1), c = gray_at<S>(img, x + 1, y - 1);
  const float d = gray_at<S>(img, x - 1, y), f = gray_at<S>(img, x + 1, y);
  const float g = gray_at<S>(img, x - 1, y + 1), hh = gray_at<S>(img, x, y + 1), i = gray_at<S>(img, x + 1, y + 1);
  const float gx = (c + 2 * f + i) - (a + 2 * d + g), gy = (g + 2 * hh + i) - (a + 2 * b + c);
  return std::sqrt(gx * gx + gy * gy);
}

template <typename S>
void gradient(const ImageView& img, int x0, int y0, int w, int h, float* out) {
  for (int y = y0; y < y0 + h; ++y)
    for (int x = x0; x < x0 + w; ++x) *out++ = sobel_at<S>(img, x, y);
}

// The w×h region at (x0, y0) shrunk (or grown) to W×H by area averaging: each output element is
// the mean of value(x, y, k) over its footprint, a partly covered pixel weighted by the covered
// part. Allocation-free; the footprints of a 2× shrink are exactly 2×2 pixels.
template <typename Value>
void area_average(int x0, int y0, int w, int h, int W, int H, int channels, Value value, float* out) {
  const double sx = static_cast<double>(w) / W, sy = static_cast<double>(h) / H;
  const float norm = static_cast<float>(1.0 / (sx * sy));
  for (int oy = 0; oy < H; ++oy) {
    const double fy0 = oy * sy, fy1 = (oy + 1) * sy;
    const int iy0 = static_cast<int>(fy0), iy1 = std::min(h, static_cast<int>(std::ceil(fy1)));
    for (int ox = 0; ox < W; ++ox) {
      const double fx0 = ox * sx, fx1 = (ox + 1) * sx;
      const int ix0 = static_cast<int>(fx0), ix1 = std::min(w, static_cast<int>(std::ceil(fx1)));
      for (int k = 0; k < channels; ++k) {
        float sum = 0;
        for (int iy = iy0; iy < iy1; ++iy) {
          const float wy = static_cast<float>(std::min(fy1, iy + 1.0) - std::max(fy0, static_cast<double>(iy)));
          float row = 0;
          for (int ix = ix0; ix < ix1; ++ix) {
            const float wx = static_cast<float>(std::min(fx1, ix + 1.0) - std::max(fx0, static_cast<double>(ix)));
            row += wx * value(x0 + ix, y0 + iy, k);
          }
          sum += wy * row;
        }
        *out++ = sum * norm;
      }
    }
  }
}

// The modality's crop, shrunk to its resize, in its representation (gray, colour or gradient).
template <typename S>
void resized(const ImageView& img, const ImageModality& m, int W, int H, int channels, float* out) {
  const int x0 = m.roi ? m.roi->x : 0, y0 = m.roi ? m.roi->y : 0;
  const int w = m.roi ? m.roi->width : img.width, h = m.roi ? m.roi->height : img.height;
  if (m.filter == ImageFilter::gradient)
    area_average(x0, y0, w, h, W, H, 1, [&](int x, int y, int) { return sobel_at<S>(img, x, y); }, out);
  else if (channels > 1 || img.channels == 1)
    area_average(x0, y0, w, h, W, H, channels, [&](int x, int y, int k) { return static_cast<float>(pixel<S>(img, x, y)[k]); },
                 out);
  else
    area_average(x0, y0, w, h, W, H, 1, [&](int x, int y, int) { return gray_at<S>(img, x, y); }, out);
}
}  // namespace

PatternStatus Preprocessor::check(const FrameView& frame) const noexcept {
  if (frame.images.size() < shapes_.size()) return PatternStatus::missing_input;
  for (std::size_t i = 0; i < shapes_.size(); ++i) {
    const auto& img = frame.images[i];
    if (!img.data || img.width != shapes_[i][0] || img.height != shapes_[i][1]) return PatternStatus::wrong_size;
    if (img.channels != shapes_[i][2]) return PatternStatus::wrong_channels;
  }
  if (frame.values.size() < options_.numeric.indices.size()) return PatternStatus::missing_input;
  return PatternStatus::ok;
}

float Preprocessor::block_scale(std::size_t k) const {
  const float w = k < options_.images.size() ? options_.images[k].weight : options_.numeric.weight;
  return options_.c * w * (options_.balance ? 1.0f / std::sqrt(static_cast<float>(blocks_[k].size)) : 1.0f);
}

PatternStatus Preprocessor::apply_numeric(const FrameView& frame, float* out) const noexcept {
  const auto& idx = options_.numeric.indices;
  if (idx.empty()) return PatternStatus::ok;
  if (frame.values.size() < idx.size()) return PatternStatus::missing_input;
  const float scale = block_scale(blocks_.size() - 1);
  for (std::size_t j = 0; j < idx.size(); ++j) {
    const double v = frame.values[static_cast<std::size_t>(idx[j])];
    if (!std::isfinite(v)) return PatternStatus::not_finite;
    const auto jj = static_cast<Eigen::Index>(j);
    out[j] = static_cast<float>(scale * (v - num_mean_[jj]) * num_scale_[jj]);
  }
  return PatternStatus::ok;
}

PatternStatus Preprocessor::apply(const FrameView& frame, std::span<float> out) const noexcept {
  if (static_cast<Eigen::Index>(out.size()) != dim_) return PatternStatus::missing_input;
  if (const auto s = check(frame); s != PatternStatus::ok) return s;
  for (std::size_t k = 0; k < options_.images.size(); ++k) {
    const auto& m = options_.images[k];
    const auto& b = blocks_[k];
    const ImageView& img = frame.images[static_cast<std::size_t>(m.source)];
    const int x0 = m.roi ? m.roi->x : 0, y0 = m.roi ? m.roi->y : 0;
    float* dst = out.data() + b.offset;
    const bool f32 = img.sample == ImageView::Sample::f32;
    if (m.resize_width)
      f32 ? resized<float>(img, m, b.width, b.height, b.channels, dst) : resized<std::uint8_t>(img, m, b.width, b.height, b.channels, dst);
    else if (m.filter == ImageFilter::gradient)
      f32 ? gradient<float>(img, x0, y0, b.width, b.height, dst) : gradient<std::uint8_t>(img, x0, y0, b.width, b.height, dst);
    else
      f32 ? extract<float>(img, x0, y0, b.width, b.height, m.colour, dst)
          : extract<std::uint8_t>(img, x0, y0, b.width, b.height, m.colour, dst);
    std::span<float> block(dst, static_cast<std::size_t>(b.size));
    if (!normalise_energy(block, block_scale(k), block))  // all zero, or (float pixels) NaN/Inf
      return std::all_of(block.begin(), block.end(), [](float v) { return std::isfinite(v); }) ? PatternStatus::no_energy
                                                                                             : PatternStatus::not_finite;
  }
  if (!options_.numeric.indices.empty()) return apply_numeric(frame, out.data() + blocks_.back().offset);
  return PatternStatus::ok;
}

PatternStatus Preprocessor::apply(const Frame& frame, std::span<float> out) const noexcept {
  if (frame.images.size() > static_cast<std::size_t>(kMaxFrameImages)) return PatternStatus::missing_input;
  std::array<ImageView, kMaxFrameImages> views;
  for (std::size_t i = 0; i < frame.images.size(); ++i) {
    const Image8& img = frame.images[i];
    if (img.pixels.size() != static_cast<std::size_t>(img.width) * img.height * img.channels) return PatternStatus::wrong_size;
    views[i] = img;
  }
  return apply(FrameView{std::span<const ImageView>(views.data(), frame.images.size()), frame.values}, out);
}

Eigen::VectorXf Preprocessor::apply(const Frame& frame) const {
  Eigen::VectorXf out(dim_);
  const auto s = apply(frame, std::span<float>(out.data(), static_cast<std::size_t>(out.size())));
  if (s != PatternStatus::ok) throw Error("preprocess: " + to_string(s));
  return out;
}

}  // namespace eigenskill
