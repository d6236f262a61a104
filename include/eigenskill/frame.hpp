// eigenskill/frame.hpp — one sensor pattern: everything the robot senses at one time step.
#pragma once

#include "eigenskill/export.hpp"

#include <span>
#include <vector>

#include "eigenskill/image.hpp"

namespace eigenskill {

// Why a frame cannot be used (PredictStatus::bad_input); the sentences are to_string's in preprocess.hpp.
enum class PatternStatus {
  ok,
  wrong_size,      // an image's width or height differs from the training images'
  wrong_channels,  // gray where the training images were colour, or the reverse
  missing_input,   // fewer images or sensor values than the model takes
  no_energy,       // an all-zero image: §3.1's normalisation is undefined
  not_finite,      // a NaN or Inf sensor value
  not_finite_output,  // the model's correction (or a novelty distance) came out NaN or Inf: a damaged
                      // model file or tables that overflow; never moved on
};

// A frame holds the images of one time step (hand camera, more cameras) and the numeric
// sensor values (e.g. wrist force/torque) in the order the preprocessor was told.
struct EIGENSKILL_EXPORT Frame {
  std::vector<Image8> images;
  std::vector<double> values;
  // Not ok: the source could not make this frame (a float image with NaN pixels, an image file of
  // another size than the model takes): predict answers bad_input with this reason, so a robot
  // loop stops on it as on any bad frame.
  PatternStatus status = PatternStatus::ok;
};

// The same without owning anything: views of the caller's image buffers and values (the online
// call reads frames this way; a Frame converts on the stack).
struct EIGENSKILL_EXPORT FrameView {
  std::span<const ImageView> images;
  std::span<const double> values;
};
inline constexpr int kMaxFrameImages = 32;  // images per frame the online call takes

}  // namespace eigenskill
