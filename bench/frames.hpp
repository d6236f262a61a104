// The skill benchmarks' camera frames (bench_main and serve_roundtrip).
#pragma once

#include <cmath>

#include "eigenskill/image.hpp"

// A 192×144 frame of the skill benchmarks: a textured blob displaced by (x, y) and turned by th.
inline eigenskill::Image8 bench_frame(double x, double y, double th) {
  eigenskill::Image8 img(192, 144, 1);
  for (int r = 0; r < 144; ++r)
    for (int c = 0; c < 192; ++c) {
      const double a = (c - 96 - 10 * x) * std::cos(0.3 * th) + (r - 72 - 10 * y) * std::sin(0.3 * th);
      const double b = -(c - 96 - 10 * x) * std::sin(0.3 * th) + (r - 72 - 10 * y) * std::cos(0.3 * th);
      img.at(c, r) = static_cast<std::uint8_t>(90 + 120 * std::exp(-(a * a / 800 + b * b / 200)) + 10 * std::sin(0.2 * c));
    }
  return img;
}
