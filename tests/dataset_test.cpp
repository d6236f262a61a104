// labels.csv reading, writing, and its error messages.
#include "eigenskill/dataset.hpp"

#include <source_location>
#include <string_view>

#include "helpers.hpp"

using namespace eigenskill;
using namespace testing_helpers;

TEST(Dataset, WriterAndReaderRoundTrip) {
  const TempDir dir("dataset");
  DatasetWriter w(dir.string(), {"image"}, {"dx", "dy", "fz"});
  for (int i = 0; i < 5; ++i) w.add(Frame{{texture(16, 12, i, 0, 0)}, {}}, {i * 0.5, -i * 1.0, 9.81});
  EXPECT_FALSE(std::filesystem::exists(dir / "labels.csv"));  // only after finish
  w.finish();
  const Dataset d = Dataset::open(dir.string());
  EXPECT_EQ(d.size(), 5u);
  EXPECT_EQ(d.image_columns(), std::vector<std::string>{"image"});
  EXPECT_EQ(d.numeric_columns(), (std::vector<std::string>{"dx", "dy", "fz"}));
  const Eigen::MatrixXd v = d.numeric({"dy", "dx"});
  EXPECT_EQ(v(3, 0), -3.0);
  EXPECT_EQ(v(3, 1), 1.5);
  const Frame f = d.load_frame(2, {"fz"});
  EXPECT_EQ(f.images[0].pixels, texture(16, 12, 2, 0, 0).pixels);
  EXPECT_EQ(f.values, std::vector<double>{9.81});
}

TEST(Dataset, PlainNumericCsv) {
  const TempDir dir("csv");
  std::ofstream(dir / "f.csv") << "# a comment\nx1,x2,y\n0,1,2\n\n1.5,2,3.25\n";
  const Dataset d = Dataset::open((dir / "f.csv").string());
  EXPECT_EQ(d.size(), 2u);
  EXPECT_TRUE(d.image_columns().empty());
  EXPECT_EQ(d.numeric({"y"})(1, 0), 3.25);
}

TEST(Dataset, ErrorsNameFileRowAndColumn) {
  const TempDir dir("csv_err");
  auto write = [&](const std::string& text) { std::ofstream(dir / "labels.csv") << text; };
  // Dataset::open(dir) must be refused with a DatasetError saying why
  auto refused = [&](std::string_view why, std::source_location at = std::source_location::current()) {
    return expect_error<DatasetError>([&] { Dataset::open(dir.string()); }, why, at);
  };
  write("x,y\n1,2\n3,abc\n");
  refused("labels.csv:3: column 'y': 'abc' is not a number");
  write("x,y\n1,2,3\n");
  refused("labels.csv:2: 3 cells, the header has 2");
  write("x,,y\n1,2,3\n");
  refused("labels.csv:1: header column 2 has no name");
  write("x,x\n1,2\n");
  refused("labels.csv:1: column 'x' appears twice");
  write("x,y\n");
  refused("labels.csv: header but no data rows");
  write("");
  refused("labels.csv: empty file");
  write("x,y\n1,nan\n");
  refused("labels.csv:2: column 'y': 'nan' is NaN or Inf; labels must be finite numbers");
  expect_error<DatasetError>([&] { Dataset::open((dir / "nowhere").string()); }, "nowhere': cannot open");
  // image problems: missing file, different sizes
  write_image((dir / "a.png").string(), texture(8, 8, 0, 0, 0));
  write_image((dir / "b.png").string(), texture(9, 8, 0, 0, 0));
  write("image,x\na.png,1\nb.png,2\nc.png,3\n");
  const Dataset d = Dataset::open(dir.string());
  d.load_frame(0, {});
  expect_error<DatasetError>([&] { d.load_frame(1, {}); },
                             "data row 2: image '" + (dir / "b.png").string() + "' is 9x8x1, the first frame's is 8x8x1");
  expect_error<DatasetError>([&] { d.load_frame(2, {}); }, "data row 3: image '" + (dir / "c.png").string() + "': cannot open");
  expect_error<DatasetError>([&] { d.numeric_index("z"); }, "no numeric column 'z' (numeric columns: x)");
}

TEST(Dataset, TheSetsLineCountsTheRowsOfEachPartAndSurvivesOnlyWhole) {
  const std::string two_sets = "# sets: 2,1\nx,y\n1,1\n2,2\n3,3\n";
  EXPECT_EQ(Dataset::parse_csv(two_sets, "t.csv", ".").sets(), (std::vector<std::size_t>{2, 1}));
  // an interrupted collection (fewer rows than its parts): no parts to state figures on
  EXPECT_TRUE(Dataset::parse_csv("# sets: 2,2\nx,y\n1,1\n2,2\n3,3\n", "t.csv", ".").sets().empty());
  EXPECT_TRUE(Dataset::parse_csv(two_sets, "t.csv", ".").subset({0, 2}).sets().empty());
  expect_error<DatasetError>([&] { Dataset::parse_csv("# sets: 2,x\nx,y\n1,1\n", "t.csv", "."); },
                             "t.csv:1: '# sets:' entry 'x' is not a row count >= 1");
}

TEST(Dataset, DeclaredOutputsComeFromTheOutputsLine) {
  const TempDir dir("dataset_outputs");
  DatasetWriter w(dir.string(), {"image"}, {"dx", "fz"}, {"dx"});
  w.add(Frame{{texture(8, 8, 0, 0, 0)}, {}}, {1, 2});
  w.finish();
  EXPECT_EQ(Dataset::open(dir.string()).default_outputs(), std::vector<std::string>{"dx"});
  std::ofstream(dir / "labels.csv") << "# outputs: dq\nimage,dx\nimage_00000.png,1\n";
  expect_error<DatasetError>([&] { Dataset::open(dir.string()); }, "'# outputs:' names 'dq', which is not a numeric column");
}
