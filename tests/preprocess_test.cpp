// §3.1 energy normalisation and Fig. 13 modality fusion.
#include "eigenskill/preprocess.hpp"

#include "helpers.hpp"

using namespace eigenskill;
using namespace testing_helpers;

TEST(Preprocess, EnergyNormalisationIsThePapersFormula) {
  const std::vector<float> f = {1, 2, 3, 4, 0, 2};
  std::vector<float> g(6);
  ASSERT_TRUE(normalise_energy(f, 2.0f, g));
  double e = 0;
  for (float v : f) e += v * v;
  for (std::size_t j = 0; j < f.size(); ++j) EXPECT_NEAR(g[j], 2.0 * std::sqrt(6.0) / std::sqrt(e) * f[j], 1e-6);
  double ge = 0;
  for (float v : g) ge += v * v;
  EXPECT_NEAR(ge, 4.0 * 6, 1e-4);  // energy c²·dim
  // brightness scaling does not change the normed pattern
  std::vector<float> f3(f), g3(6);
  for (float& v : f3) v *= 3.7f;
  ASSERT_TRUE(normalise_energy(f3, 2.0f, g3));
  for (std::size_t j = 0; j < f.size(); ++j) EXPECT_NEAR(g3[j], g[j], 1e-5);
}

TEST(Preprocess, AllZeroAndNonFiniteAreErrorsNotNaN) {
  std::vector<float> z(10, 0.0f), g(10, 5.0f);
  EXPECT_FALSE(normalise_energy(z, 1, g));
  EXPECT_EQ(g[0], 5.0f);
  z[2] = std::numeric_limits<float>::infinity();
  EXPECT_FALSE(normalise_energy(z, 1, g));
  Preprocessor p{PreprocessOptions{}};
  Frame f{{Image8(8, 6, 1, 10)}, {}};
  p.fit(f, Eigen::MatrixXd(1, 0));
  Frame zero{{Image8(8, 6, 1, 0)}, {}};
  std::vector<float> out(static_cast<std::size_t>(p.dim()));
  EXPECT_EQ(p.apply(zero, out), PatternStatus::no_energy);
  expect_error<Error>([&] { p.apply(zero); }, "pattern has no energy (all-zero image)");
  Frame wrong{{Image8(9, 6, 1, 10)}, {}};
  EXPECT_EQ(p.apply(wrong, out), PatternStatus::wrong_size);
  EXPECT_EQ(p.apply(Frame{{Image8(8, 6, 3, 10)}, {}}, out), PatternStatus::wrong_channels);  // same size, RGB
  EXPECT_EQ(p.apply(Frame{}, out), PatternStatus::missing_input);
}

TEST(Preprocess, FusionLaysOutModalitiesWithWeights) {
  PreprocessOptions o;
  o.c = 1;
  ImageModality gray;  // whole image, gray
  ImageModality roi_colour;
  roi_colour.roi = Roi{2, 1, 4, 3};
  roi_colour.colour = true;
  roi_colour.weight = 2;
  ImageModality grad;
  grad.filter = ImageFilter::gradient;
  o.images = {gray, roi_colour, grad};
  o.numeric.indices = {0, 1};
  o.numeric.weight = 0.5f;
  Preprocessor p(o);
  Image8 rgb(8, 5, 3);
  for (std::size_t i = 0; i < rgb.size(); ++i) rgb.pixels[i] = static_cast<std::uint8_t>(20 + (i * 37) % 200);
  Eigen::MatrixXd vals(3, 2);
  vals << 1, 10, 2, 20, 3, 30;  // mean 2, 20; sd 1, 10
  p.fit(Frame{{rgb}, {2, 20}}, vals);
  ASSERT_EQ(p.blocks().size(), 4u);
  EXPECT_EQ(p.dim(), 40 + 36 + 40 + 2);
  const Eigen::VectorXf x = p.apply(Frame{{rgb}, {3, 0}});
  auto energy = [&](int b) { return x.segment(p.blocks()[b].offset, p.blocks()[b].size).squaredNorm(); };
  EXPECT_NEAR(energy(0), 40.0, 1e-3);
  EXPECT_NEAR(energy(1), 4.0 * 36, 1e-2);  // weight² · c² · dim
  EXPECT_NEAR(energy(2), 40.0, 1e-3);
  EXPECT_NEAR(x[x.size() - 2], 0.5 * (3 - 2) / 1.0, 1e-6);   // standardised × weight
  EXPECT_NEAR(x[x.size() - 1], 0.5 * (0 - 20) / 10.0, 1e-6);
  // the colour block is the ROI, interleaved channels
  EXPECT_NEAR(x[40] / x[41], static_cast<float>(rgb.at(2, 1, 0)) / rgb.at(2, 1, 1), 1e-4);
  // balance: every modality ends with energy weight² c²
  o.balance = true;
  Preprocessor b(o);
  b.fit(Frame{{rgb}, {2, 20}}, vals);
  const Eigen::VectorXf xb = b.apply(Frame{{rgb}, {3, 0}});
  EXPECT_NEAR(xb.segment(0, 40).squaredNorm(), 1.0, 1e-4);
  EXPECT_NEAR(xb.segment(40, 36).squaredNorm(), 4.0, 1e-4);
  // NaN in a numeric input
  std::vector<float> out(static_cast<std::size_t>(b.dim()));
  EXPECT_EQ(b.apply(Frame{{rgb}, {std::nan(""), 0}}, out), PatternStatus::not_finite);
}

TEST(Preprocess, GradientOfARampIsConstantInside) {
  Image8 ramp(10, 6, 1);
  for (int y = 0; y < 6; ++y)
    for (int x = 0; x < 10; ++x) ramp.at(x, y) = static_cast<std::uint8_t>(10 + 5 * x);
  PreprocessOptions o;
  o.images[0].filter = ImageFilter::gradient;
  o.c = 1;
  Preprocessor p(o);
  p.fit(Frame{{ramp}, {}}, Eigen::MatrixXd(1, 0));
  const Eigen::VectorXf g = p.apply(Frame{{ramp}, {}});
  for (int y = 1; y < 5; ++y)
    for (int x = 1; x < 9; ++x) EXPECT_NEAR(g[y * 10 + x], g[10 + 1], 1e-5);  // Sobel of a ramp: 8·slope everywhere inside
}

TEST(Preprocess, BadOptionsAreRefused) {
  PreprocessOptions o;
  o.c = 0;
  EXPECT_THROW(Preprocessor{o}, OptionError);
  PreprocessOptions r;
  r.images[0].roi = Roi{5, 5, 10, 10};
  Preprocessor p(r);
  EXPECT_THROW(p.fit(Frame{{Image8(8, 8, 1, 3)}, {}}, Eigen::MatrixXd(1, 0)), OptionError);
  EXPECT_THROW(image_filter_from_string("sharpen"), OptionError);
}

// A view of someone else's buffer — strided, or float — gives the same pattern as the owned image.
TEST(Preprocess, ViewsOfStridedAndFloatBuffersGiveTheSamePattern) {
  const Image8 img = texture(20, 15, 1, -1, 0.2);
  Preprocessor p{PreprocessOptions{}};
  p.fit(Frame{{img}, {}}, Eigen::MatrixXd(1, 0));
  std::vector<float> want(static_cast<std::size_t>(p.dim())), got(want.size());
  ASSERT_EQ(p.apply(Frame{{img}, {}}, want), PatternStatus::ok);
  // every other column of a buffer twice as wide, with padded rows
  std::vector<std::uint8_t> wide(static_cast<std::size_t>(15 * 48), 7);
  for (int y = 0; y < 15; ++y)
    for (int x = 0; x < 20; ++x) wide[static_cast<std::size_t>(y * 48 + 2 * x)] = img.at(x, y);
  ImageView strided = ImageView::contiguous(wide.data(), 20, 15, 1);
  strided.row_stride = 48;
  strided.pixel_stride = 2;
  ASSERT_EQ(p.apply(FrameView{std::span<const ImageView>(&strided, 1), {}}, got), PatternStatus::ok);
  EXPECT_EQ(got, want);
  // float samples of the same values
  std::vector<float> f(img.pixels.begin(), img.pixels.end());
  const ImageView fv = ImageView::contiguous(f.data(), 20, 15, 1);
  ASSERT_EQ(p.apply(FrameView{std::span<const ImageView>(&fv, 1), {}}, got), PatternStatus::ok);
  EXPECT_EQ(got, want);
  f[17] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(p.apply(FrameView{std::span<const ImageView>(&fv, 1), {}}, got), PatternStatus::not_finite);
  std::fill(f.begin(), f.end(), 0.0f);
  EXPECT_EQ(p.apply(FrameView{std::span<const ImageView>(&fv, 1), {}}, got), PatternStatus::no_energy);
}

namespace {
// The pattern a preprocessor with one image modality m makes of frame f (fitted on f).
Eigen::VectorXf pattern_of(const ImageModality& m, const Frame& f) {
  PreprocessOptions o;
  o.images = {m};
  Preprocessor p(o);
  p.fit(f, Eigen::MatrixXd(1, 0));
  return p.apply(f);
}
Eigen::VectorXf normed(std::vector<float> v) {
  std::vector<float> g(v.size());
  EXPECT_TRUE(normalise_energy(v, 1.0f, g));
  return Eigen::Map<Eigen::VectorXf>(g.data(), static_cast<Eigen::Index>(g.size()));
}
}  // namespace

TEST(Preprocess, ResizeIsTheAreaMeanOverEachFootprint) {
  // 2x shrink: the mean of each 2×2 block
  Image8 img(4, 2, 1);
  img.pixels = {10, 20, 30, 40, 50, 60, 70, 90};
  ImageModality m;
  m.resize_width = 2, m.resize_height = 1;
  const Eigen::VectorXf p = pattern_of(m, Frame{{img}, {}});
  ASSERT_EQ(p.size(), 2);
  EXPECT_TRUE(p.isApprox(normed({(10 + 20 + 50 + 60) / 4.0f, (30 + 40 + 70 + 90) / 4.0f}), 1e-6f));
  // 3 → 2: the middle pixel is split in halves between the two footprints of 1.5 pixels
  Image8 row(3, 1, 1);
  row.pixels = {30, 60, 120};
  m.resize_width = 2, m.resize_height = 1;
  EXPECT_TRUE(pattern_of(m, Frame{{row}, {}}).isApprox(normed({(30 + 0.5f * 60) / 1.5f, (0.5f * 60 + 120) / 1.5f}), 1e-6f));
  // the crop comes first (in the frame's pixels), then the shrink
  Image8 big(6, 4, 1, 0);
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 6; ++x) big.pixels[static_cast<std::size_t>(y * 6 + x)] = static_cast<std::uint8_t>(1 + x + 10 * y);
  m.roi = Roi{2, 0, 4, 2};
  m.resize_width = 2, m.resize_height = 1;
  EXPECT_TRUE(pattern_of(m, Frame{{big}, {}}).isApprox(normed({(3 + 4 + 13 + 14) / 4.0f, (5 + 6 + 15 + 16) / 4.0f}), 1e-6f));
  // colour → gray commutes with the (linear) average: gray of the means = mean of the grays
  Image8 rgb(4, 2, 3);
  for (std::size_t i = 0; i < rgb.pixels.size(); ++i) rgb.pixels[i] = static_cast<std::uint8_t>(17 * i % 251);
  ImageModality c;
  c.resize_width = 2, c.resize_height = 1;
  const Eigen::VectorXf gray = pattern_of(c, Frame{{rgb}, {}});
  std::vector<float> lumas;
  for (int bx = 0; bx < 2; ++bx) {
    float s = 0;
    for (int y = 0; y < 2; ++y)
      for (int x = 2 * bx; x < 2 * bx + 2; ++x) {
        const auto* q = &rgb.pixels[static_cast<std::size_t>((y * 4 + x) * 3)];
        s += luma(q[0], q[1], q[2]);
      }
    lumas.push_back(s / 4);
  }
  EXPECT_TRUE(gray.isApprox(normed(lumas), 1e-5f));
  c.colour = true;  // colour kept: three values per element
  EXPECT_EQ(pattern_of(c, Frame{{rgb}, {}}).size(), 6);
  // an identity resize changes nothing; a filter is computed at full resolution, then averaged
  ImageModality same;
  same.resize_width = 6, same.resize_height = 4;
  EXPECT_TRUE(pattern_of(same, Frame{{big}, {}}).isApprox(pattern_of(ImageModality{}, Frame{{big}, {}}), 1e-6f));
  ImageModality g;
  g.filter = ImageFilter::gradient;
  const Eigen::VectorXf full = pattern_of(g, Frame{{big}, {}});  // 6×4 normed gradient magnitudes
  g.resize_width = 3, g.resize_height = 2;
  std::vector<float> means;
  for (int by = 0; by < 2; ++by)
    for (int bx = 0; bx < 3; ++bx)
      means.push_back((full[by * 12 + 2 * bx] + full[by * 12 + 2 * bx + 1] + full[by * 12 + 6 + 2 * bx] + full[by * 12 + 7 + 2 * bx]) / 4);
  EXPECT_TRUE(pattern_of(g, Frame{{big}, {}}).isApprox(normed(means), 1e-5f));
  // sizes are checked
  PreprocessOptions bad;
  bad.images[0].resize_width = 10;  // no height
  EXPECT_TRUE(bad.check().has_value());
  bad.images[0].resize_height = 5000;
  EXPECT_TRUE(bad.check().has_value());
}
