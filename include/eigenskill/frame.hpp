// eigenskill/frame.hpp — one sensor pattern: everything the robot senses at one time step.
#pragma once

#include <vector>

#include "eigenskill/image.hpp"

namespace eigenskill {

// A frame holds the images of one time step (hand camera, more cameras) and the numeric
// sensor values (e.g. wrist force/torque) in the order the preprocessor was told.
struct Frame {
  std::vector<Image8> images;
  std::vector<double> values;
};

}  // namespace eigenskill
