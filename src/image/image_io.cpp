// Image file I/O. Binary PGM/PPM are decoded here (exactly, refusing truncated files); the other
// formats through stb_image from memory (Debian libstb-dev), after the header's size is checked
// against the pixel cap. Files are read whole through util::read_file: regular files only.
#include <stb/stb_image.h>
#include <stb/stb_image_write.h>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <limits>
#include <memory>

#include "../util/files.hpp"
#include "../util/text.hpp"
#include "eigenskill/image.hpp"

namespace eigenskill {
namespace {
std::uint64_t initial_max_pixels() {
  std::int64_t v = 0;
  if (const char* e = std::getenv("EIGENSKILL_MAX_IMAGE_PIXELS"); e && util::parse_int(e, v) && v > 0)
    return static_cast<std::uint64_t>(v);
  return std::uint64_t{1} << 26;
}
std::atomic<std::uint64_t>& max_pixels() {
  static std::atomic<std::uint64_t> v{initial_max_pixels()};
  return v;
}

[[noreturn]] void fail(const std::string& name, const std::string& why) { throw ImageError("image '" + name + "': " + why); }

void check_size(const std::string& name, std::uint64_t w, std::uint64_t h) {
  if (w == 0 || h == 0) fail(name, "empty image (" + std::to_string(w) + "x" + std::to_string(h) + ")");
  const std::uint64_t cap = max_image_pixels();
  if (w > cap || h > cap || w * h > cap || w > (1u << 30) || h > (1u << 30))
    fail(name, std::to_string(w) + "x" + std::to_string(h) + " pixels is over the limit of " + std::to_string(cap) +
                   " (set EIGENSKILL_MAX_IMAGE_PIXELS to allow larger images)");
}

// Binary PGM (P5) / PPM (P6): "P5 W H MAXVAL" separated by whitespace and #-comments, then exactly
// one whitespace byte, then W·H·C samples of 1 byte (MAXVAL < 256) or 2 big-endian bytes.
Image8 decode_pnm(std::span<const std::uint8_t> b, const std::string& name) {
  const int channels = b[1] == '5' ? 1 : 3;
  std::size_t i = 2;
  auto field = [&](const char* what, std::uint64_t hi) {
    for (;;) {  // whitespace and comments
      while (i < b.size() && std::strchr(" \t\r\n\v\f", b[i]) && b[i]) ++i;
      if (i < b.size() && b[i] == '#') {
        while (i < b.size() && b[i] != '\n' && b[i] != '\r') ++i;
        continue;
      }
      break;
    }
    if (i >= b.size() || b[i] < '0' || b[i] > '9') fail(name, std::string("bad PNM header: no ") + what);
    std::uint64_t v = 0;
    while (i < b.size() && b[i] >= '0' && b[i] <= '9') {
      v = v * 10 + static_cast<std::uint64_t>(b[i++] - '0');
      if (v > hi) fail(name, std::string("bad PNM header: the ") + what + " is over " + std::to_string(hi));
    }
    return v;
  };
  const std::uint64_t w = field("width", std::uint64_t{1} << 32), h = field("height", std::uint64_t{1} << 32);
  const std::uint64_t maxval = field("maximum value", 65535);
  if (maxval == 0) fail(name, "bad PNM header: the maximum value is 0");
  if (i >= b.size() || !std::strchr(" \t\r\n\v\f", b[i]) || !b[i]) fail(name, "bad PNM header: no whitespace before the pixels");
  ++i;
  check_size(name, w, h);
  const std::uint64_t bytes_per_sample = maxval < 256 ? 1 : 2;
  const std::uint64_t samples = w * h * static_cast<std::uint64_t>(channels), need = samples * bytes_per_sample;
  if (b.size() - i < need)
    fail(name, "truncated: " + std::to_string(b.size() - i) + " of the " + std::to_string(need) + " pixel bytes its " +
                   std::to_string(w) + "x" + std::to_string(h) + " header promises");
  Image8 img(static_cast<int>(w), static_cast<int>(h), channels);
  const std::uint8_t* s = b.data() + i;
  for (std::uint64_t k = 0; k < samples; ++k) {
    const std::uint64_t v = bytes_per_sample == 1 ? s[k] : (std::uint64_t{s[2 * k]} << 8 | s[2 * k + 1]);
    // samples above MAXVAL are invalid PNM; clamp rather than wrap
    img.pixels[k] = static_cast<std::uint8_t>((std::min(v, maxval) * 255 + maxval / 2) / maxval);
  }
  return img;
}

// JPEG: the stb decoder fills a cut-off scan with gray instead of failing, so the end-of-image
// marker must follow the last start-of-scan (an embedded thumbnail comes before the main scans).
bool jpeg_complete(std::span<const std::uint8_t> b) {
  std::size_t last_sos = 0;
  for (std::size_t i = 2; i + 1 < b.size(); ++i)
    if (b[i] == 0xFF && b[i + 1] == 0xDA) last_sos = i;
  if (last_sos == 0) return false;
  for (std::size_t i = last_sos + 2; i + 1 < b.size(); ++i)
    if (b[i] == 0xFF && b[i + 1] == 0xD9) return true;
  return false;
}

void append(void* context, void* data, int size) {
  auto* out = static_cast<std::vector<std::uint8_t>*>(context);
  const auto* p = static_cast<const std::uint8_t*>(data);
  out->insert(out->end(), p, p + size);
}
}  // namespace

std::uint64_t max_image_pixels() { return max_pixels().load(std::memory_order_relaxed); }
void set_max_image_pixels(std::uint64_t pixels) { max_pixels().store(std::max<std::uint64_t>(pixels, 1)); }

Image8 decode_image(std::span<const std::uint8_t> b, const std::string& name) {
  if (b.empty()) fail(name, "empty file");
  if (b.size() >= 2 && b[0] == 'P' && (b[1] == '5' || b[1] == '6')) return decode_pnm(b, name);
  if (b.size() >= 2 && b[0] == 'P' && b[1] >= '1' && b[1] <= '4')
    fail(name, "ASCII or 1-bit PNM (P1-P4) is not read; convert it to binary PGM/PPM (P5/P6) or PNG");
  if (b.size() > static_cast<std::size_t>(std::numeric_limits<int>::max())) fail(name, "file too large to decode");
  const auto len = static_cast<int>(b.size());
  int w = 0, h = 0, c = 0;
  if (!stbi_info_from_memory(b.data(), len, &w, &h, &c))
    fail(name, std::string("cannot decode (") + stbi_failure_reason() + "; PNG, JPEG, BMP, binary PGM/PPM are read)");
  check_size(name, static_cast<std::uint64_t>(std::max(w, 0)), static_cast<std::uint64_t>(std::max(h, 0)));
  if (b.size() >= 2 && b[0] == 0xFF && b[1] == 0xD8 && !jpeg_complete(b))
    fail(name, "truncated JPEG (no end-of-image marker after the last scan)");
  // PNG: stb checks neither chunk CRCs nor the end chunk, so a cut-off file could decode
  static constexpr std::uint8_t kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  static constexpr std::uint8_t kIend[4] = {'I', 'E', 'N', 'D'};
  if (b.size() >= 8 && std::memcmp(b.data(), kPng, 8) == 0 &&
      std::search(b.begin() + 8, b.end(), std::begin(kIend), std::end(kIend)) == b.end())
    fail(name, "truncated PNG (no IEND chunk)");
  std::unique_ptr<unsigned char, void (*)(void*)> data(stbi_load_from_memory(b.data(), len, &w, &h, &c, 0), stbi_image_free);
  if (!data) {
    const std::string why = stbi_failure_reason();
    fail(name, why == "outofdata" ? "truncated (the image data ends early)" : "cannot decode (" + why + ")");
  }
  if (w <= 0 || h <= 0 || c < 1 || c > 4) fail(name, "empty image");
  const int out_c = c <= 2 ? 1 : 3;  // alpha is dropped
  Image8 img(w, h, out_c);
  const std::size_t n = static_cast<std::size_t>(w) * static_cast<std::size_t>(h);
  for (std::size_t i = 0; i < n; ++i)
    for (int k = 0; k < out_c; ++k) img.pixels[i * out_c + k] = data.get()[i * c + k];
  return img;
}

Image8 read_image(const std::string& path) {
  // the largest file a capped image can be: 16-bit RGB PNM plus a generous header
  const std::uint64_t max_bytes = 6 * max_image_pixels() + (1u << 20);
  const std::vector<std::uint8_t> bytes = util::read_file<ImageError>(path, "image", max_bytes);
  return decode_image(bytes, path);
}

void write_image(const std::string& path, const Image8& img) {
  if (img.empty()) throw ImageError("write '" + path + "': empty image");
  if (img.pixels.size() != static_cast<std::size_t>(img.width) * img.height * img.channels || (img.channels != 1 && img.channels != 3))
    throw ImageError("write '" + path + "': the image's pixels do not match its size (gray or RGB)");
  const std::string ext = std::filesystem::path(path).extension().string();
  std::vector<std::uint8_t> out;
  if (ext == ".png") {
    if (!stbi_write_png_to_func(append, &out, img.width, img.height, img.channels, img.pixels.data(), img.width * img.channels))
      throw ImageError("write '" + path + "': cannot encode the PNG");
  } else if (ext == ".pgm" || ext == ".ppm") {
    if ((ext == ".pgm") != (img.channels == 1))
      throw ImageError("write '" + path + "': " + ext + " needs " + (ext == ".pgm" ? "a gray" : "an RGB") + " image");
    const std::string header = std::string(img.channels == 1 ? "P5" : "P6") + "\n" + std::to_string(img.width) + " " +
                               std::to_string(img.height) + "\n255\n";
    out.assign(header.begin(), header.end());
    out.insert(out.end(), img.pixels.begin(), img.pixels.end());
  } else {
    throw ImageError("write '" + path + "': unknown extension '" + ext + "' (use .png, .pgm or .ppm)");
  }
  util::write_file_atomic<ImageError>(path, out.data(), out.size(), "image", /*durable=*/false);  // data sets: many files
}

}  // namespace eigenskill
