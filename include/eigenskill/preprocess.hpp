// eigenskill/preprocess.hpp — from a frame to the pattern vector that PCA sees.
//
// §3.1 of the paper: every image is normed to equal energy,
//     g_i(j) = c · sqrt(dim) / sqrt(Σ_k f_i(k)²) · f_i(j),
// and §6 / Fig. 13: several modalities (more images, colour channels, filtered images,
// force/torque readings) are concatenated into one input vector.
#pragma once

#include "eigenskill/export.hpp"

#include "eigenskill/eigen.hpp"
#include <array>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "eigenskill/error.hpp"
#include "eigenskill/frame.hpp"

namespace eigenskill {

// §3.1 energy normalisation of one pattern. Returns false (and leaves g untouched) when f has no
// energy or is not finite; g may alias f.
EIGENSKILL_EXPORT bool normalise_energy(std::span<const float> f, float c, std::span<float> g);

enum class ImageFilter {
  none,      // brightness
  gradient,  // Sobel gradient magnitude: robust to slow lighting changes
};
EIGENSKILL_EXPORT std::string to_string(ImageFilter f);
EIGENSKILL_EXPORT ImageFilter image_filter_from_string(const std::string& s);  // throws OptionError

// One image modality: which image of the frame, which part of it, how it is represented. The
// steps run in this order on the camera's frame as it comes: crop (roi, in the frame's pixels),
// shrink (resize, area averaging), gray or colour, filter — so an adapter sends its raw frame.
struct EIGENSKILL_EXPORT ImageModality {
  int source = 0;                // index into Frame::images
  std::optional<Roi> roi;        // §5.1 region of interest (crop) before anything else
  // Area averaging to resize_width × resize_height (0: none): each pattern element is the mean
  // over its footprint in the (cropped) frame, partial pixels weighted by their covered area;
  // a filter is computed at the frame's resolution first, then averaged the same way.
  int resize_width = 0, resize_height = 0;
  bool colour = false;           // keep R, G, B as separate inputs (Fig. 13) instead of gray
  ImageFilter filter = ImageFilter::none;
  float weight = 1.0f;
};

// Numeric sensor values (e.g. wrist force/torque): standardised with the training mean and
// standard deviation, then multiplied by c·weight so one value weighs like one normed pixel.
struct EIGENSKILL_EXPORT NumericModality {
  std::vector<int> indices;  // into Frame::values
  float weight = 1.0f;
};

struct EIGENSKILL_EXPORT PreprocessOptions {
  float c = 1.0f;  // §3.1 constant; 1 gives per-element RMS 1
  std::vector<ImageModality> images{ImageModality{}};
  NumericModality numeric;
  // Scale each modality by 1/sqrt(its size) so each contributes energy weight²·c² in total,
  // whatever its size; without it a 27,648-pixel image outweighs six F/T values by count alone.
  bool balance = false;
  std::optional<OptionError> check() const;  // the first invalid field, if any
};

EIGENSKILL_EXPORT std::string to_string(PatternStatus s);  // a sentence for messages

class EIGENSKILL_EXPORT Preprocessor {
 public:
  Preprocessor() = default;
  explicit Preprocessor(PreprocessOptions options);

  // Learns the input shapes from a first frame and the numeric scaling from training values
  // (rows = frames, columns = Frame::values). Throws OptionError naming the problem.
  void fit(const Frame& first, const Eigen::MatrixXd& training_values);
  void fit(const FrameView& first, const Eigen::MatrixXd& training_values);

  // Pattern length; valid after fit.
  Eigen::Index dim() const { return dim_; }
  const PreprocessOptions& options() const { return options_; }
  // Shape (w, h, c) expected for image source i after fit.
  const std::vector<std::array<int, 3>>& input_shapes() const { return shapes_; }
  const Eigen::VectorXd& numeric_mean() const { return num_mean_; }
  const Eigen::VectorXd& numeric_scale() const { return num_scale_; }
  // Element range [offset, offset + size) of each modality in the pattern (images first, then numeric).
  struct Block { Eigen::Index offset, size; int width, height, channels; };
  const std::vector<Block>& blocks() const { return blocks_; }

  // The frame's images and values match the fitted shapes (ok), or why not.
  PatternStatus check(const FrameView& frame) const noexcept;
  // Modality k's energy: the block is normed to c · weight (· 1/sqrt(size) when balanced) · sqrt(size).
  float block_scale(std::size_t k) const;
  // The numeric block alone (standardised sensor values) into out[0 .. its size).
  PatternStatus apply_numeric(const FrameView& frame, float* out) const noexcept;

  // The online call: never throws, never allocates. `out` must have dim() elements.
  PatternStatus apply(const FrameView& frame, std::span<float> out) const noexcept;
  PatternStatus apply(const Frame& frame, std::span<float> out) const noexcept;
  // Offline convenience: throws Error with the status in the message.
  Eigen::VectorXf apply(const Frame& frame) const;

  // Rebuilds a fitted preprocessor (model loading).
  static Preprocessor from_parts(PreprocessOptions options, std::vector<std::array<int, 3>> shapes,
                                 Eigen::VectorXd numeric_mean, Eigen::VectorXd numeric_scale);

 private:
  void layout();
  PreprocessOptions options_;
  std::vector<std::array<int, 3>> shapes_;
  std::vector<Block> blocks_;
  Eigen::VectorXd num_mean_, num_scale_;
  Eigen::Index dim_ = 0;
};

}  // namespace eigenskill
