// eigenskill/image.hpp — images of 8-bit or float pixels, gray or colour; file I/O,
// region of interest (crop) and resize. The sensor patterns of the paper start here.
#pragma once

#include "eigenskill/export.hpp"

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "eigenskill/error.hpp"

namespace eigenskill {

// Row-major, interleaved channels (1 = gray, 3 = RGB), top row first.
template <typename T>
struct EIGENSKILL_EXPORT BasicImage {
  int width = 0;
  int height = 0;
  int channels = 0;
  std::vector<T> pixels;

  BasicImage() = default;
  BasicImage(int w, int h, int c, T fill = T{});

  bool empty() const { return pixels.empty(); }
  std::size_t size() const { return pixels.size(); }
  T& at(int x, int y, int c = 0) { return pixels[(static_cast<std::size_t>(y) * width + x) * channels + c]; }
  const T& at(int x, int y, int c = 0) const {
    return pixels[(static_cast<std::size_t>(y) * width + x) * channels + c];
  }
  bool same_shape(const BasicImage& o) const {
    return width == o.width && height == o.height && channels == o.channels;
  }
};

using Image8 = BasicImage<std::uint8_t>;
using ImageF = BasicImage<float>;

// A read-only view of pixels someone else owns — a camera buffer, a numpy array: 8-bit or float
// samples, any row and pixel stride (in bytes), the channels of a pixel next to each other.
// The online path reads frames through views, so a caller's buffer is never copied.
struct EIGENSKILL_EXPORT ImageView {
  enum class Sample : std::uint8_t { u8, f32 };
  const void* data = nullptr;
  Sample sample = Sample::u8;
  int width = 0, height = 0, channels = 0;
  std::ptrdiff_t row_stride = 0, pixel_stride = 0;

  ImageView() = default;
  ImageView(const Image8& img)  // NOLINT(google-explicit-constructor): an owning image views as itself
      : data(img.pixels.data()), width(img.width), height(img.height), channels(img.channels),
        row_stride(static_cast<std::ptrdiff_t>(img.width) * img.channels), pixel_stride(img.channels) {}
  // Contiguous rows of width × channels samples.
  static ImageView contiguous(const std::uint8_t* data, int width, int height, int channels) {
    return {data, Sample::u8, width, height, channels, static_cast<std::ptrdiff_t>(width) * channels, channels};
  }
  static ImageView contiguous(const float* data, int width, int height, int channels) {
    return {data, Sample::f32, width, height, channels,
            static_cast<std::ptrdiff_t>(width) * channels * static_cast<std::ptrdiff_t>(sizeof(float)),
            channels * static_cast<std::ptrdiff_t>(sizeof(float))};
  }
  const std::uint8_t* row(int y) const { return static_cast<const std::uint8_t*>(data) + y * row_stride; }
  bool valid() const { return data && width > 0 && height > 0 && (channels == 1 || channels == 3); }

 private:
  ImageView(const void* d, Sample s, int w, int h, int c, std::ptrdiff_t rs, std::ptrdiff_t ps)
      : data(d), sample(s), width(w), height(h), channels(c), row_stride(rs), pixel_stride(ps) {}
};

// A rectangle in pixel coordinates: x, y of the top-left corner, width, height.
struct EIGENSKILL_EXPORT Roi {
  int x = 0, y = 0, width = 0, height = 0;
  bool empty() const { return width <= 0 || height <= 0; }
  bool inside(int image_width, int image_height) const {  // in 64 bits: x + width cannot overflow
    return x >= 0 && y >= 0 && width > 0 && height > 0 && static_cast<long long>(x) + width <= image_width &&
           static_cast<long long>(y) + height <= image_height;
  }
  // A width×height rectangle centred on (cx, cy), shifted to lie inside the image.
  static Roi centred(double cx, double cy, int width, int height, int image_width, int image_height);
  // Parses "X,Y,W,H"; throws OptionError naming the text.
  static Roi parse(const std::string& text);
  std::string str() const;
};

// The largest image the decoders accept, checked from the header before any pixel is allocated.
// Default 2^26 pixels (64 megapixels, e.g. 8192 x 8192); the environment variable
// EIGENSKILL_MAX_IMAGE_PIXELS overrides it at start-up, set_max_image_pixels at run time.
EIGENSKILL_EXPORT std::uint64_t max_image_pixels();
EIGENSKILL_EXPORT void set_max_image_pixels(std::uint64_t pixels);

// Reads PNG (libpng), JPEG (libjpeg-turbo) and binary PGM/PPM as 8-bit gray or RGB; only regular
// files (a FIFO, device or folder is refused by name). PGM/PPM samples of 8 or 16 bits are scaled
// by their maximum value; a file with fewer pixel bytes than its header promises, a PNG without
// its end chunk and a JPEG with a cut-off or corrupt scan are refused. Alpha is composited on
// black. Throws ImageError naming the file.
EIGENSKILL_EXPORT Image8 read_image(const std::string& path);
EIGENSKILL_EXPORT Image8 decode_image(std::span<const std::uint8_t> bytes, const std::string& name);  // the same from memory

// The size and channels an image file's header states, without decoding its pixels.
struct EIGENSKILL_EXPORT ImageShape {
  int width = 0, height = 0, channels = 0;
};
EIGENSKILL_EXPORT ImageShape image_shape(std::span<const std::uint8_t> bytes, const std::string& name);  // throws ImageError
EIGENSKILL_EXPORT std::string to_string(const ImageShape& s);  // "192x144 gray"
// Reads an image only when its header states `expected`: else returns nullopt with what it states
// in `found`, having decoded no pixel (a request naming a huge image costs its header, not its
// pixels). The file may be at most a few times the size of such an image.
EIGENSKILL_EXPORT std::optional<Image8> read_image(const std::string& path, const ImageShape& expected, ImageShape& found);
EIGENSKILL_EXPORT std::optional<Image8> decode_image(std::span<const std::uint8_t> bytes, const std::string& name, const ImageShape& expected,
                                   ImageShape& found);  // the same from memory
// Writes by extension: .png (gray or RGB), .pgm (gray), .ppm (RGB), through a fresh temporary file
// in the target's folder renamed into place; the target must be a regular file or absent.
EIGENSKILL_EXPORT void write_image(const std::string& path, const Image8& image);

EIGENSKILL_EXPORT Image8 crop(const Image8& image, const Roi& roi);
EIGENSKILL_EXPORT ImageF crop(const ImageF& image, const Roi& roi);
// Bilinear resize (pixel centres aligned), any channel count.
EIGENSKILL_EXPORT Image8 resize(const Image8& image, int width, int height);
EIGENSKILL_EXPORT ImageF resize(const ImageF& image, int width, int height);
// ITU-R BT.601 luma of one RGB pixel — the one gray conversion of the library.
constexpr float luma(float r, float g, float b) { return 0.299f * r + 0.587f * g + 0.114f * b; }
// Luma of every pixel; a gray image is returned unchanged.
EIGENSKILL_EXPORT Image8 to_gray(const Image8& image);
EIGENSKILL_EXPORT ImageF to_float(const Image8& image);
// Clamps to [0, 255] and rounds.
EIGENSKILL_EXPORT Image8 to_8bit(const ImageF& image);
// An 8-bit copy of a view, float samples clamped to [0, 255] and rounded to nearest: the one 8-bit
// conversion of every entry point (a dataset in memory, a Python robot's frames). nullopt when a
// float sample is NaN or Inf.
EIGENSKILL_EXPORT std::optional<Image8> to_image8(const ImageView& view);
// Linear map of [min, max] to [0, 255] (for showing eigenvectors as pictures, Fig. 1c).
EIGENSKILL_EXPORT Image8 to_8bit_scaled(const ImageF& image);
// Images side by side, top-aligned, `gap` white columns between them (Fig. 12's strips); gray
// images are drawn as RGB when any image is RGB.
EIGENSKILL_EXPORT Image8 hstack(const std::vector<Image8>& images, int gap = 2);

}  // namespace eigenskill
