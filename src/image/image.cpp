// Image geometry: region of interest, resize, colour conversion.
#include "eigenskill/image.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

namespace eigenskill {

template <typename T>
BasicImage<T>::BasicImage(int w, int h, int c, T fill) : width(w), height(h), channels(c) {
  if (w <= 0 || h <= 0 || (c != 1 && c != 3))
    throw ImageError("image: bad shape " + std::to_string(w) + "x" + std::to_string(h) + "x" + std::to_string(c) +
                     " (need positive width/height and 1 or 3 channels)");
  pixels.assign(static_cast<std::size_t>(w) * h * c, fill);
}
template struct BasicImage<std::uint8_t>;
template struct BasicImage<float>;

Roi Roi::centred(double cx, double cy, int w, int h, int iw, int ih) {
  if (w > iw || h > ih)
    throw ImageError("roi: " + std::to_string(w) + "x" + std::to_string(h) + " does not fit the " +
                     std::to_string(iw) + "x" + std::to_string(ih) + " image");
  Roi r;
  r.width = w;
  r.height = h;
  r.x = std::clamp(static_cast<int>(std::lround(cx - w / 2.0)), 0, iw - w);
  r.y = std::clamp(static_cast<int>(std::lround(cy - h / 2.0)), 0, ih - h);
  return r;
}

Roi Roi::parse(const std::string& text) {
  Roi r;
  char c1 = 0, c2 = 0, c3 = 0;
  std::istringstream in(text);
  if (!(in >> r.x >> c1 >> r.y >> c2 >> r.width >> c3 >> r.height) || c1 != ',' || c2 != ',' || c3 != ',' ||
      !in.eof() || r.empty() || r.x < 0 || r.y < 0)
    throw OptionError("roi", "'" + text + "': expected X,Y,W,H with X,Y >= 0 and W,H > 0");
  return r;
}

std::string Roi::str() const {
  return std::to_string(x) + "," + std::to_string(y) + "," + std::to_string(width) + "," + std::to_string(height);
}

namespace {
template <typename T>
BasicImage<T> crop_impl(const BasicImage<T>& img, const Roi& roi) {
  if (!roi.inside(img.width, img.height))
    throw ImageError("crop: region " + roi.str() + " is not inside the " + std::to_string(img.width) + "x" +
                     std::to_string(img.height) + " image");
  BasicImage<T> out(roi.width, roi.height, img.channels);
  const std::size_t row = static_cast<std::size_t>(roi.width) * img.channels;
  for (int y = 0; y < roi.height; ++y)
    std::copy_n(&img.at(roi.x, roi.y + y), row, &out.at(0, y));
  return out;
}

template <typename T>
BasicImage<T> resize_impl(const BasicImage<T>& img, int w, int h) {
  if (img.empty()) throw ImageError("resize: empty image");
  if (w <= 0 || h <= 0) throw ImageError("resize: target size must be positive");
  BasicImage<T> out(w, h, img.channels);
  const double sx = static_cast<double>(img.width) / w, sy = static_cast<double>(img.height) / h;
  for (int y = 0; y < h; ++y) {
    const double fy = std::clamp((y + 0.5) * sy - 0.5, 0.0, img.height - 1.0);
    const int y0 = static_cast<int>(fy), y1 = std::min(y0 + 1, img.height - 1);
    const double wy = fy - y0;
    for (int x = 0; x < w; ++x) {
      const double fx = std::clamp((x + 0.5) * sx - 0.5, 0.0, img.width - 1.0);
      const int x0 = static_cast<int>(fx), x1 = std::min(x0 + 1, img.width - 1);
      const double wx = fx - x0;
      for (int c = 0; c < img.channels; ++c) {
        const double v = (1 - wy) * ((1 - wx) * img.at(x0, y0, c) + wx * img.at(x1, y0, c)) +
                         wy * ((1 - wx) * img.at(x0, y1, c) + wx * img.at(x1, y1, c));
        if constexpr (std::is_same_v<T, float>)
          out.at(x, y, c) = static_cast<float>(v);
        else
          out.at(x, y, c) = static_cast<T>(std::clamp(std::lround(v), 0L, 255L));
      }
    }
  }
  return out;
}
}  // namespace

Image8 crop(const Image8& image, const Roi& roi) { return crop_impl(image, roi); }
ImageF crop(const ImageF& image, const Roi& roi) { return crop_impl(image, roi); }
Image8 resize(const Image8& image, int w, int h) { return resize_impl(image, w, h); }
ImageF resize(const ImageF& image, int w, int h) { return resize_impl(image, w, h); }

Image8 to_gray(const Image8& img) {
  if (img.channels == 1) return img;
  Image8 out(img.width, img.height, 1);
  for (std::size_t i = 0, n = out.size(); i < n; ++i) {
    const auto* p = &img.pixels[3 * i];
    out.pixels[i] = static_cast<std::uint8_t>(std::lround(luma(p[0], p[1], p[2])));
  }
  return out;
}

namespace {
// The same shape, every pixel mapped by f.
template <typename To, typename From, typename F>
BasicImage<To> convert(const BasicImage<From>& img, F f) {
  BasicImage<To> out;
  out.width = img.width;
  out.height = img.height;
  out.channels = img.channels;
  out.pixels.resize(img.size());
  std::transform(img.pixels.begin(), img.pixels.end(), out.pixels.begin(), f);
  return out;
}
}  // namespace

ImageF to_float(const Image8& img) {
  return convert<float>(img, [](std::uint8_t v) { return static_cast<float>(v); });
}

Image8 to_8bit(const ImageF& img) {
  return convert<std::uint8_t>(img, [](float v) { return static_cast<std::uint8_t>(std::clamp(std::lround(v), 0L, 255L)); });
}

std::optional<Image8> to_image8(const ImageView& v) {
  Image8 out(v.width, v.height, v.channels);
  for (int y = 0; y < v.height; ++y)
    for (int x = 0; x < v.width; ++x) {
      const std::uint8_t* p = v.row(y) + x * v.pixel_stride;
      for (int c = 0; c < v.channels; ++c) {
        if (v.sample == ImageView::Sample::u8) {
          out.at(x, y, c) = p[c];
          continue;
        }
        const float f = reinterpret_cast<const float*>(p)[c];
        if (!std::isfinite(f)) return std::nullopt;
        out.at(x, y, c) = static_cast<std::uint8_t>(std::clamp(std::lround(f), 0L, 255L));
      }
    }
  return out;
}

Image8 to_8bit_scaled(const ImageF& img) {
  if (img.empty()) throw ImageError("to_8bit_scaled: empty image");
  const auto [lo, hi] = std::minmax_element(img.pixels.begin(), img.pixels.end());
  const float span = *hi - *lo;
  ImageF scaled = img;
  for (float& v : scaled.pixels) v = span > 0 ? 255.f * (v - *lo) / span : 128.f;
  return to_8bit(scaled);
}

Image8 hstack(const std::vector<Image8>& images, int gap) {
  if (images.empty()) throw ImageError("hstack: no images");
  int w = 0, h = 0, c = 1;
  for (const auto& im : images) {
    if (im.empty()) throw ImageError("hstack: an image is empty");
    w += im.width;
    h = std::max(h, im.height);
    c = std::max(c, im.channels);
  }
  w += gap * static_cast<int>(images.size() - 1);
  Image8 out(w, h, c, 255);
  int x0 = 0;
  for (const auto& im : images) {
    for (int y = 0; y < im.height; ++y)
      for (int x = 0; x < im.width; ++x)
        for (int k = 0; k < c; ++k) out.at(x0 + x, y, k) = im.at(x, y, im.channels == 1 ? 0 : k);
    x0 += im.width + gap;
  }
  return out;
}

}  // namespace eigenskill
