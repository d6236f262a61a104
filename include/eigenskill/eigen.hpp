// Eigen, configured as the library was built. Eigen's memory layout (heap alignment, the
// alignment of fixed-size members) depends on the SIMD level a file is compiled for; a program
// built with other flags than the library would free Eigen's buffers the wrong way. So every
// eigenskill header pins the layout: heap buffers aligned to 64 bytes, fixed-size objects to 16,
// whatever -march the user chooses. Include eigenskill's headers before Eigen's (or define the
// two macros below on the command line, as the CMake targets do); the assertion turns a mismatch
// into a compile error instead of a crash at run time.
#pragma once

#ifndef EIGEN_MAX_ALIGN_BYTES
#define EIGEN_MAX_ALIGN_BYTES 64
#endif
#ifndef EIGEN_MAX_STATIC_ALIGN_BYTES
#define EIGEN_MAX_STATIC_ALIGN_BYTES 16
#endif
#include <Eigen/Core>

static_assert(EIGEN_MAX_ALIGN_BYTES == 64 && EIGEN_MAX_STATIC_ALIGN_BYTES == 16,
              "eigenskill: Eigen was included before eigenskill's headers with another memory layout; include "
              "eigenskill's headers first, or compile with -DEIGEN_MAX_ALIGN_BYTES=64 -DEIGEN_MAX_STATIC_ALIGN_BYTES=16");
