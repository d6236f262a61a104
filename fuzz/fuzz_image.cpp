// libFuzzer target: the image decoders (binary PGM/PPM here, PNG/JPEG/BMP/... through stb_image,
// compiled into this target with the fuzzer's instrumentation).
#include <cstdint>

#include "eigenskill/image.hpp"

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  eigenskill::set_max_image_pixels(1 << 22);  // keep each input's memory small
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  try {
    const eigenskill::Image8 img = eigenskill::decode_image({data, size}, "fuzz");
    if (img.pixels.size() != static_cast<std::size_t>(img.width) * img.height * img.channels) __builtin_trap();
  } catch (const eigenskill::ImageError&) {
  }
  return 0;
}
