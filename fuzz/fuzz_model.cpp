// libFuzzer target: the model loader (docs/model-format.md), then one predict on a frame of the
// shapes the model claims. Any exception other than eigenskill::Error is a finding, as is any
// sanitizer report. The CRC is recomputed over the mutated bytes so that mutations reach the parser
// (a crafted file can always carry a valid checksum).
#include <cstdint>
#include <cstring>
#include <vector>

#include "eigenskill/skill.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::vector<std::uint8_t> b(data, data + size);
  if (b.size() >= 4 && (b.back() & 1)) {  // half the inputs with a fixed-up checksum
    const std::uint32_t crc = eigenskill::crc32(b.data(), b.size() - 4);
    std::memcpy(b.data() + b.size() - 4, &crc, 4);
  }
  try {
    const eigenskill::SkillModel m = eigenskill::deserialise(b, "fuzz");
    eigenskill::Frame f;
    for (const auto& s : m.preprocessor().input_shapes()) {
      if (static_cast<std::int64_t>(s[0]) * s[1] * s[2] > (1 << 22)) return 0;  // legitimately large: not fuzzed
      eigenskill::Image8 img(s[0], s[1], s[2]);
      for (std::size_t i = 0; i < img.pixels.size(); ++i) img.pixels[i] = static_cast<std::uint8_t>(i * 37 + 11);
      f.images.push_back(std::move(img));
    }
    f.values.assign(m.input_columns().size(), 0.5);
    eigenskill::Prediction p = m.make_prediction();
    m.predict(f, p);
    (void)eigenskill::serialise(m);
  } catch (const eigenskill::Error&) {
  }
  return 0;
}
