// Image I/O, region of interest, resize.
#include "eigenskill/image.hpp"

#include "helpers.hpp"

using namespace eigenskill;
using namespace testing_helpers;

TEST(Image, PngAndPgmRoundTripExactly) {
  const auto dir = temp_dir("image");
  const Image8 g = texture(37, 23, 1, 2, 0.3);
  write_image((dir / "g.png").string(), g);
  write_image((dir / "g.pgm").string(), g);
  for (const char* f : {"g.png", "g.pgm"}) {
    const Image8 r = read_image((dir / f).string());
    EXPECT_TRUE(r.same_shape(g)) << f;
    EXPECT_EQ(r.pixels, g.pixels) << f;
  }
  Image8 rgb(5, 4, 3);
  for (std::size_t i = 0; i < rgb.size(); ++i) rgb.pixels[i] = static_cast<std::uint8_t>(i * 7);
  write_image((dir / "c.png").string(), rgb);
  write_image((dir / "c.ppm").string(), rgb);
  EXPECT_EQ(read_image((dir / "c.png").string()).pixels, rgb.pixels);
  EXPECT_EQ(read_image((dir / "c.ppm").string()).pixels, rgb.pixels);
  EXPECT_FALSE(std::filesystem::exists(dir / "c.png.tmp"));
  std::filesystem::remove_all(dir);
}

TEST(Image, ErrorsNameTheFile) {
  const auto dir = temp_dir("image_err");
  try {
    read_image((dir / "missing.png").string());
    FAIL();
  } catch (const ImageError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.png"), std::string::npos);
  }
  std::ofstream(dir / "junk.png") << "not an image";
  EXPECT_THROW(read_image((dir / "junk.png").string()), ImageError);
  EXPECT_THROW(write_image((dir / "x.bmp").string(), Image8(2, 2, 1)), ImageError);
  EXPECT_THROW(write_image((dir / "x.pgm").string(), Image8(2, 2, 3)), ImageError);
  EXPECT_THROW(Image8(0, 3, 1), ImageError);
  std::filesystem::remove_all(dir);
}

TEST(Image, CropTakesTheRegion) {
  const Image8 g = texture(40, 30, 0, 0, 0);
  const Roi roi{5, 7, 10, 6};
  const Image8 c = crop(g, roi);
  ASSERT_EQ(c.width, 10);
  ASSERT_EQ(c.height, 6);
  for (int y = 0; y < 6; ++y)
    for (int x = 0; x < 10; ++x) EXPECT_EQ(c.at(x, y), g.at(x + 5, y + 7));
  EXPECT_THROW(crop(g, Roi{35, 0, 10, 5}), ImageError);
  EXPECT_EQ(Roi::parse("1,2,3,4").str(), "1,2,3,4");
  EXPECT_THROW(Roi::parse("1,2,3"), OptionError);
  const Roi r = Roi::centred(2, 2, 10, 8, 40, 30);  // shifted inside
  EXPECT_EQ(r.x, 0);
  EXPECT_EQ(r.y, 0);
}

TEST(Image, ResizeKeepsConstantsAndLinearRamps) {
  ImageF ramp(8, 4, 1);
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 8; ++x) ramp.at(x, y) = static_cast<float>(x);
  const ImageF same = resize(ramp, 8, 4);
  EXPECT_EQ(same.pixels, ramp.pixels);
  const ImageF up = resize(ramp, 16, 8);
  // interior pixel centres map linearly: x' = (x + 0.5)/2 − 0.5
  for (int x = 2; x < 14; ++x) EXPECT_NEAR(up.at(x, 3), (x + 0.5) / 2 - 0.5, 1e-5);
  const Image8 c(9, 9, 3, 77);
  const Image8 d = resize(c, 4, 5);
  for (auto v : d.pixels) EXPECT_EQ(v, 77);
  const Image8 gray = to_gray(Image8(2, 2, 3, 100));
  EXPECT_EQ(gray.channels, 1);
  EXPECT_EQ(gray.pixels[0], 100);
}
