// Image file I/O through stb_image / stb_image_write (Debian libstb-dev); PGM/PPM written directly.
#include <stb/stb_image.h>
#include <stb/stb_image_write.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <memory>

#include "eigenskill/image.hpp"

namespace eigenskill {

Image8 read_image(const std::string& path) {
  if (!std::filesystem::exists(path)) throw ImageError("image '" + path + "': no such file");
  int w = 0, h = 0, c = 0;
  std::unique_ptr<unsigned char, void (*)(void*)> data(stbi_load(path.c_str(), &w, &h, &c, 0), stbi_image_free);
  if (!data) throw ImageError("image '" + path + "': cannot decode (" + stbi_failure_reason() + ")");
  if (w <= 0 || h <= 0) throw ImageError("image '" + path + "': empty image");
  const int out_c = c <= 2 ? 1 : 3;  // alpha is dropped
  Image8 img(w, h, out_c);
  const std::size_t n = static_cast<std::size_t>(w) * h;
  for (std::size_t i = 0; i < n; ++i)
    for (int k = 0; k < out_c; ++k) img.pixels[i * out_c + k] = data.get()[i * c + k];
  return img;
}

void write_image(const std::string& path, const Image8& img) {
  if (img.empty()) throw ImageError("write '" + path + "': empty image");
  const std::filesystem::path p(path);
  const std::string ext = p.extension().string();
  const std::string tmp = path + ".tmp";
  bool ok = false;
  if (ext == ".png") {
    ok = stbi_write_png(tmp.c_str(), img.width, img.height, img.channels, img.pixels.data(),
                        img.width * img.channels) != 0;
  } else if (ext == ".pgm" || ext == ".ppm") {
    if ((ext == ".pgm") != (img.channels == 1))
      throw ImageError("write '" + path + "': " + ext + " needs " + (ext == ".pgm" ? "a gray" : "an RGB") + " image");
    std::ofstream out(tmp, std::ios::binary);
    out << (img.channels == 1 ? "P5" : "P6") << "\n" << img.width << " " << img.height << "\n255\n";
    out.write(reinterpret_cast<const char*>(img.pixels.data()), static_cast<std::streamsize>(img.size()));
    ok = static_cast<bool>(out);
  } else {
    throw ImageError("write '" + path + "': unknown extension '" + ext + "' (use .png, .pgm or .ppm)");
  }
  if (!ok) {
    std::remove(tmp.c_str());
    throw ImageError("write '" + path + "': cannot write the file");
  }
  std::filesystem::rename(tmp, p);
}

}  // namespace eigenskill
