// eigenskill/frame.hpp — one sensor pattern: everything the robot senses at one time step.
#pragma once

#include <span>
#include <vector>

#include "eigenskill/image.hpp"

namespace eigenskill {

// A frame holds the images of one time step (hand camera, more cameras) and the numeric
// sensor values (e.g. wrist force/torque) in the order the preprocessor was told.
struct Frame {
  std::vector<Image8> images;
  std::vector<double> values;
};

// The same without owning anything: views of the caller's image buffers and values (the online
// call reads frames this way; a Frame converts on the stack).
struct FrameView {
  std::span<const ImageView> images;
  std::span<const double> values;
};
inline constexpr int kMaxFrameImages = 32;  // images per frame the online call takes

}  // namespace eigenskill
