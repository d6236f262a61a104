// Image file I/O. Binary PGM/PPM are decoded here (exactly, refusing truncated files); PNG through
// libpng's simplified API and JPEG through libjpeg-turbo (both fuzzed upstream, OSS-Fuzz), each
// after its header's size is checked against the pixel cap. Files are read whole through
// util::read_file: regular files only.
#include <png.h>
#include <turbojpeg.h>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <optional>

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
struct PnmHeader {
  std::uint64_t w = 0, h = 0, maxval = 0;
  int channels = 1;
  std::size_t pixels_at = 0;  // offset of the first sample
};
PnmHeader pnm_header(std::span<const std::uint8_t> b, const std::string& name) {
  PnmHeader r;
  r.channels = b[1] == '5' ? 1 : 3;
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
  r.w = field("width", std::uint64_t{1} << 32), r.h = field("height", std::uint64_t{1} << 32);
  r.maxval = field("maximum value", 65535);
  if (r.maxval == 0) fail(name, "bad PNM header: the maximum value is 0");
  if (i >= b.size() || !std::strchr(" \t\r\n\v\f", b[i]) || !b[i]) fail(name, "bad PNM header: no whitespace before the pixels");
  r.pixels_at = i + 1;
  check_size(name, r.w, r.h);
  return r;
}

Image8 decode_pnm(std::span<const std::uint8_t> b, const std::string& name) {
  const PnmHeader hd = pnm_header(b, name);
  const std::uint64_t w = hd.w, h = hd.h, maxval = hd.maxval;
  const int channels = hd.channels;
  const std::size_t i = hd.pixels_at;
  const std::uint64_t bytes_per_sample = maxval < 256 ? 1 : 2;
  const std::uint64_t samples = w * h * static_cast<std::uint64_t>(channels), need = samples * bytes_per_sample;
  if (b.size() - i < need)
    fail(name, "truncated: " + std::to_string(b.size() - i) + " of the " + std::to_string(need) + " pixel bytes its " +
                   std::to_string(w) + "x" + std::to_string(h) + " header promises");
  Image8 img(static_cast<int>(w), static_cast<int>(h), channels);
  const std::uint8_t* s = b.data() + i;
  // samples scaled to 0..255 by MAXVAL, rounded; samples above MAXVAL are invalid PNM: clamped
  auto scale = [maxval](std::uint64_t v) { return static_cast<std::uint8_t>((std::min(v, maxval) * 255 + maxval / 2) / maxval); };
  if (maxval == 255) {
    std::memcpy(img.pixels.data(), s, samples);
  } else if (bytes_per_sample == 1) {
    std::uint8_t table[256];
    for (int v = 0; v < 256; ++v) table[v] = scale(static_cast<std::uint64_t>(v));
    for (std::uint64_t k = 0; k < samples; ++k) img.pixels[k] = table[s[k]];
  } else {
    for (std::uint64_t k = 0; k < samples; ++k) img.pixels[k] = scale(std::uint64_t{s[2 * k]} << 8 | s[2 * k + 1]);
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

// PNG: 8-bit gray or RGB out of any PNG (16-bit, palette, gray+alpha, RGBA: alpha composited on
// black by libpng). A cut-off file is refused: libpng checks the chunk CRCs, and the end chunk
// must be there.
Image8 decode_png(std::span<const std::uint8_t> b, const std::string& name) {
  static constexpr std::uint8_t kIend[4] = {'I', 'E', 'N', 'D'};
  if (std::search(b.begin() + 8, b.end(), std::begin(kIend), std::end(kIend)) == b.end())
    fail(name, "truncated PNG (no IEND chunk)");
  png_image png{};
  png.version = PNG_IMAGE_VERSION;
  if (!png_image_begin_read_from_memory(&png, b.data(), b.size()))
    fail(name, std::string("cannot decode the PNG (") + png.message + ")");
  struct Free {
    png_image* p;
    ~Free() { png_image_free(p); }
  } free_png{&png};
  check_size(name, png.width, png.height);
  const int channels = (png.format & PNG_FORMAT_FLAG_COLOR) ? 3 : 1;
  png.format = channels == 3 ? PNG_FORMAT_RGB : PNG_FORMAT_GRAY;
  Image8 img(static_cast<int>(png.width), static_cast<int>(png.height), channels);
  if (!png_image_finish_read(&png, nullptr, img.pixels.data(), static_cast<png_int_32>(png.width) * channels, nullptr))
    fail(name, std::string("cannot decode the PNG (") + png.message + ")");
  return img;
}

// JPEG: gray stays gray, the rest becomes RGB; any libjpeg warning (a cut-off scan, corrupt
// data) is an error, so a damaged file is never decoded to made-up pixels.
Image8 decode_jpeg(std::span<const std::uint8_t> b, const std::string& name) {
  if (!jpeg_complete(b)) fail(name, "truncated JPEG (no end-of-image marker after the last scan)");
  struct Handle {
    tjhandle h = tjInitDecompress();
    ~Handle() {
      if (h) tjDestroy(h);
    }
  } t;
  if (!t.h) fail(name, "cannot start the JPEG decoder");
  int w = 0, h = 0, subsampling = 0, colourspace = 0;
  if (tjDecompressHeader3(t.h, b.data(), static_cast<unsigned long>(b.size()), &w, &h, &subsampling, &colourspace) != 0)
    fail(name, std::string("cannot decode the JPEG (") + tjGetErrorStr2(t.h) + ")");
  check_size(name, static_cast<std::uint64_t>(std::max(w, 0)), static_cast<std::uint64_t>(std::max(h, 0)));
  const int channels = colourspace == TJCS_GRAY ? 1 : 3;
  Image8 img(w, h, channels);
  if (tjDecompress2(t.h, b.data(), static_cast<unsigned long>(b.size()), img.pixels.data(), w, 0, h,
                    channels == 1 ? TJPF_GRAY : TJPF_RGB, TJFLAG_STOPONWARNING) != 0)
    fail(name, std::string("cannot decode the JPEG (") + tjGetErrorStr2(t.h) + ")");
  return img;
}
}  // namespace

std::uint64_t max_image_pixels() { return max_pixels().load(std::memory_order_relaxed); }
void set_max_image_pixels(std::uint64_t pixels) { max_pixels().store(std::max<std::uint64_t>(pixels, 1)); }

namespace {
enum class Format { pnm, png, jpeg };
Format format_of(std::span<const std::uint8_t> b, const std::string& name) {
  if (b.empty()) fail(name, "empty file");
  if (b.size() >= 2 && b[0] == 'P' && (b[1] == '5' || b[1] == '6')) return Format::pnm;
  if (b.size() >= 2 && b[0] == 'P' && b[1] >= '1' && b[1] <= '4')
    fail(name, "ASCII or 1-bit PNM (P1-P4) is not read; convert it to binary PGM/PPM (P5/P6) or PNG");
  static constexpr std::uint8_t kPng[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  if (b.size() >= 8 && std::memcmp(b.data(), kPng, 8) == 0) return Format::png;
  if (b.size() >= 3 && b[0] == 0xFF && b[1] == 0xD8 && b[2] == 0xFF) return Format::jpeg;
  fail(name, "not a PNG, JPEG or binary PGM/PPM file (convert it to one of them)");
}
}  // namespace

ImageShape image_shape(std::span<const std::uint8_t> b, const std::string& name) {
  switch (format_of(b, name)) {
    case Format::pnm: {
      const PnmHeader h = pnm_header(b, name);
      return {static_cast<int>(h.w), static_cast<int>(h.h), h.channels};
    }
    case Format::png: {
      png_image png{};
      png.version = PNG_IMAGE_VERSION;
      if (!png_image_begin_read_from_memory(&png, b.data(), b.size()))
        fail(name, std::string("cannot decode the PNG (") + png.message + ")");
      const ImageShape r{static_cast<int>(std::min<png_uint_32>(png.width, 1u << 30)),
                         static_cast<int>(std::min<png_uint_32>(png.height, 1u << 30)),
                         (png.format & PNG_FORMAT_FLAG_COLOR) ? 3 : 1};
      png_image_free(&png);
      check_size(name, static_cast<std::uint64_t>(r.width), static_cast<std::uint64_t>(r.height));
      return r;
    }
    case Format::jpeg: {
      tjhandle t = tjInitDecompress();
      if (!t) fail(name, "cannot start the JPEG decoder");
      int w = 0, h = 0, subsampling = 0, colourspace = 0;
      const int rc = tjDecompressHeader3(t, b.data(), static_cast<unsigned long>(b.size()), &w, &h, &subsampling, &colourspace);
      const std::string why = rc != 0 ? tjGetErrorStr2(t) : "";
      tjDestroy(t);
      if (rc != 0) fail(name, "cannot decode the JPEG (" + why + ")");
      check_size(name, static_cast<std::uint64_t>(std::max(w, 0)), static_cast<std::uint64_t>(std::max(h, 0)));
      return {w, h, colourspace == TJCS_GRAY ? 1 : 3};
    }
  }
  fail(name, "unknown format");
}

std::string to_string(const ImageShape& s) {
  return std::to_string(s.width) + "x" + std::to_string(s.height) + (s.channels == 1 ? " gray" : s.channels == 3 ? " RGB" : " (" + std::to_string(s.channels) + " channels)");
}

Image8 decode_image(std::span<const std::uint8_t> b, const std::string& name) {
  switch (format_of(b, name)) {
    case Format::pnm: return decode_pnm(b, name);
    case Format::png: return decode_png(b, name);
    case Format::jpeg: return decode_jpeg(b, name);
  }
  fail(name, "unknown format");
}

Image8 read_image(const std::string& path) {
  // the largest file a capped image can be: 16-bit RGB PNM plus a generous header
  const std::uint64_t max_bytes = 6 * max_image_pixels() + (1u << 20);
  const std::vector<std::uint8_t> bytes = util::read_file<ImageError>(path, "image", max_bytes);
  return decode_image(bytes, path);
}

std::optional<Image8> read_image(const std::string& path, const ImageShape& expected, ImageShape& found) {
  // no encoding of a w×h×c image is larger than 16-bit PNM or an incompressible PNG/JPEG of it, ×4
  const std::uint64_t pixels = static_cast<std::uint64_t>(std::max(expected.width, 1)) * static_cast<std::uint64_t>(std::max(expected.height, 1)) *
                               static_cast<std::uint64_t>(std::max(expected.channels, 1));
  const std::vector<std::uint8_t> bytes = util::read_file<ImageError>(path, "image", 8 * pixels + (1u << 16));
  return decode_image(bytes, path, expected, found);
}

std::optional<Image8> decode_image(std::span<const std::uint8_t> bytes, const std::string& name, const ImageShape& expected,
                                   ImageShape& found) {
  found = image_shape(bytes, name);
  if (found.width != expected.width || found.height != expected.height || found.channels != expected.channels)
    return std::nullopt;
  return decode_image(bytes, name);
}

void write_image(const std::string& path, const Image8& img) {
  if (img.empty()) throw ImageError("write '" + path + "': empty image");
  if (img.pixels.size() != static_cast<std::size_t>(img.width) * img.height * img.channels || (img.channels != 1 && img.channels != 3))
    throw ImageError("write '" + path + "': the image's pixels do not match its size (gray or RGB)");
  const std::string ext = std::filesystem::path(path).extension().string();
  std::vector<std::uint8_t> out;
  if (ext == ".png") {
    png_image png{};
    png.version = PNG_IMAGE_VERSION;
    png.width = static_cast<png_uint_32>(img.width);
    png.height = static_cast<png_uint_32>(img.height);
    png.format = img.channels == 1 ? PNG_FORMAT_GRAY : PNG_FORMAT_RGB;
    png_alloc_size_t size = 0;
    const auto stride = static_cast<png_int_32>(img.width * img.channels);
    if (!png_image_write_get_memory_size(png, size, 0, img.pixels.data(), stride, nullptr))
      throw ImageError("write '" + path + "': cannot encode the PNG (" + png.message + ")");
    out.resize(size);
    if (!png_image_write_to_memory(&png, out.data(), &size, 0, img.pixels.data(), stride, nullptr))
      throw ImageError("write '" + path + "': cannot encode the PNG (" + png.message + ")");
    out.resize(size);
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
