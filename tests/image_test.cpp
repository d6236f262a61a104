// Image I/O, region of interest, resize.
#include "eigenskill/image.hpp"

#include <gtest/gtest-spi.h>

#include <type_traits>

#include "helpers.hpp"

using namespace eigenskill;
using namespace testing_helpers;

TEST(Image, PngAndPgmRoundTripExactly) {
  const TempDir dir("image");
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
}

TEST(Image, ErrorsNameTheFile) {
  const TempDir dir("image_err");
  expect_error<ImageError>([&] { read_image((dir / "missing.png").string()); }, "missing.png': cannot open");
  std::ofstream(dir / "junk.png") << "not an image";
  expect_error<ImageError>([&] { read_image((dir / "junk.png").string()); }, "junk.png': not a PNG, JPEG or binary PGM/PPM file");
  expect_error<ImageError>([&] { write_image((dir / "x.bmp").string(), Image8(2, 2, 1)); },
                           "x.bmp': unknown extension '.bmp' (use .png, .pgm or .ppm)");
  expect_error<ImageError>([&] { write_image((dir / "x.pgm").string(), Image8(2, 2, 3)); }, "x.pgm': .pgm needs a gray image");
  expect_error<ImageError>([&] { Image8(0, 3, 1); }, "bad shape 0x3x1");
}

TEST(Image, CropTakesTheRegion) {
  const Image8 g = texture(40, 30, 0, 0, 0);
  const Roi roi{5, 7, 10, 6};
  const Image8 c = crop(g, roi);
  ASSERT_EQ(c.width, 10);
  ASSERT_EQ(c.height, 6);
  for (int y = 0; y < 6; ++y)
    for (int x = 0; x < 10; ++x) EXPECT_EQ(c.at(x, y), g.at(x + 5, y + 7));
  expect_error<ImageError>([&] { crop(g, Roi{35, 0, 10, 5}); }, "region 35,0,10,5 is not inside the 40x30 image");
  EXPECT_EQ(Roi::parse("1,2,3,4").str(), "1,2,3,4");
  expect_error<OptionError>([&] { Roi::parse("1,2,3"); }, "roi: '1,2,3': expected X,Y,W,H");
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

// The shared scaffolding of every test file (helpers.hpp): expect_error fails each way an expected
// error can be missing, at the caller's line, and a TempDir goes with its folder.
TEST(Helpers, ExpectErrorFailsOnNothingAnotherTypeOrAnotherMessage) {
  EXPECT_EQ(expect_error<ImageError>([] { throw ImageError("image 'a.png': truncated"); }, "truncated"),
            "image 'a.png': truncated");
  EXPECT_EQ(expect_error<Error>([] { throw ImageError("image 'a.png': truncated"); }), "image 'a.png': truncated");
  EXPECT_NONFATAL_FAILURE(expect_error<ImageError>([] {}, "truncated"), "but nothing was thrown");
  EXPECT_NONFATAL_FAILURE(expect_error<ImageError>([] { throw DatasetError("t.csv: empty file"); }),
                          "expected eigenskill::ImageError, but eigenskill::DatasetError was thrown: t.csv: empty file");
  EXPECT_NONFATAL_FAILURE(expect_error<ImageError>([] { throw std::runtime_error("plain"); }), "std::runtime_error was thrown: plain");
  EXPECT_NONFATAL_FAILURE(expect_error<ImageError>([] { throw 7; }), "not a std::exception");
  EXPECT_NONFATAL_FAILURE(expect_error<ImageError>([] { throw ImageError("image 'a.png': truncated"); }, "empty"),
                          "eigenskill::ImageError thrown, but its message lacks \"empty\"");
  // the failure is reported at the caller's line and returns no message
  ::testing::TestPartResultArray results;
  int line = 0;
  std::string got = "unset";
  {
    const ::testing::ScopedFakeTestPartResultReporter reporter(&results);
    line = __LINE__ + 1;
    got = expect_error<OptionError>([] {});
  }
  ASSERT_EQ(results.size(), 1);
  EXPECT_EQ(results.GetTestPartResult(0).line_number(), line);
  EXPECT_NE(std::string(results.GetTestPartResult(0).file_name()).find("image_test.cpp"), std::string::npos);
  EXPECT_EQ(got, "");
}

TEST(Helpers, TempDirIsFreshMovableAndGoesWithItsFolder) {
  static_assert(!std::is_copy_constructible_v<TempDir> && !std::is_copy_assignable_v<TempDir>);
  static_assert(std::is_nothrow_move_constructible_v<TempDir> && std::is_nothrow_move_assignable_v<TempDir>);
  std::filesystem::path first, second;
  {
    TempDir a("helpers");
    first = a.path();
    ASSERT_TRUE(std::filesystem::is_directory(a));
    EXPECT_TRUE(std::filesystem::is_empty(a.path()));
    std::ofstream(a / "f.txt") << "x";
    std::filesystem::create_directories(a / "sub" / "deeper");
    TempDir b("helpers");
    second = b.path();
    EXPECT_NE(first, second) << "the same name twice: two folders";
    TempDir moved = std::move(a);
    EXPECT_EQ(moved.path(), first);
    EXPECT_TRUE(std::filesystem::exists(first / "f.txt")) << "a move does not remove the folder";
    moved = std::move(b);  // the folder it held goes, it takes the other
    EXPECT_FALSE(std::filesystem::exists(first));
    EXPECT_EQ(moved.string(), second.string());
  }
  EXPECT_FALSE(std::filesystem::exists(second));
}
