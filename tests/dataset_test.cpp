// labels.csv reading, writing, and its error messages.
#include "eigenskill/dataset.hpp"

#include "helpers.hpp"

using namespace eigenskill;
using namespace testing_helpers;

namespace {
std::string message_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::exception& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(Dataset, WriterAndReaderRoundTrip) {
  const auto dir = temp_dir("dataset");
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
  std::filesystem::remove_all(dir);
}

TEST(Dataset, PlainNumericCsv) {
  const auto dir = temp_dir("csv");
  std::ofstream(dir / "f.csv") << "# a comment\nx1,x2,y\n0,1,2\n\n1.5,2,3.25\n";
  const Dataset d = Dataset::open((dir / "f.csv").string());
  EXPECT_EQ(d.size(), 2u);
  EXPECT_TRUE(d.image_columns().empty());
  EXPECT_EQ(d.numeric({"y"})(1, 0), 3.25);
  std::filesystem::remove_all(dir);
}

TEST(Dataset, ErrorsNameFileRowAndColumn) {
  const auto dir = temp_dir("csv_err");
  auto write = [&](const std::string& text) { std::ofstream(dir / "labels.csv") << text; };
  write("x,y\n1,2\n3,abc\n");
  auto msg = message_of([&] { Dataset::open(dir.string()); });
  EXPECT_NE(msg.find("labels.csv:3"), std::string::npos) << msg;
  EXPECT_NE(msg.find("'y'"), std::string::npos) << msg;
  EXPECT_NE(msg.find("abc"), std::string::npos) << msg;
  write("x,y\n1,2,3\n");
  msg = message_of([&] { Dataset::open(dir.string()); });
  EXPECT_NE(msg.find("3 cells"), std::string::npos) << msg;
  write("x,,y\n1,2,3\n");
  EXPECT_NE(message_of([&] { Dataset::open(dir.string()); }).find("no name"), std::string::npos);
  write("x,x\n1,2\n");
  EXPECT_NE(message_of([&] { Dataset::open(dir.string()); }).find("twice"), std::string::npos);
  write("x,y\n");
  EXPECT_NE(message_of([&] { Dataset::open(dir.string()); }).find("no data rows"), std::string::npos);
  write("");
  EXPECT_NE(message_of([&] { Dataset::open(dir.string()); }).find("empty"), std::string::npos);
  write("x,y\n1,nan\n");
  EXPECT_NE(message_of([&] { Dataset::open(dir.string()); }).find("finite"), std::string::npos);
  EXPECT_NE(message_of([&] { Dataset::open((dir / "nowhere").string()); }).find("cannot open"), std::string::npos);
  // image problems: missing file, different sizes
  write_image((dir / "a.png").string(), texture(8, 8, 0, 0, 0));
  write_image((dir / "b.png").string(), texture(9, 8, 0, 0, 0));
  write("image,x\na.png,1\nb.png,2\nc.png,3\n");
  const Dataset d = Dataset::open(dir.string());
  d.load_frame(0, {});
  msg = message_of([&] { d.load_frame(1, {}); });
  EXPECT_NE(msg.find("b.png"), std::string::npos) << msg;
  EXPECT_NE(msg.find("first frame"), std::string::npos) << msg;
  msg = message_of([&] { d.load_frame(2, {}); });
  EXPECT_NE(msg.find("c.png"), std::string::npos) << msg;
  EXPECT_NE(message_of([&] { d.numeric_index("z"); }).find("numeric columns: x"), std::string::npos);
  std::filesystem::remove_all(dir);
}

TEST(Dataset, TheSetsLineCountsTheRowsOfEachPartAndSurvivesOnlyWhole) {
  const std::string two_sets = "# sets: 2,1\nx,y\n1,1\n2,2\n3,3\n";
  EXPECT_EQ(Dataset::parse_csv(two_sets, "t.csv", ".").sets(), (std::vector<std::size_t>{2, 1}));
  // an interrupted collection (fewer rows than its parts): no parts to state figures on
  EXPECT_TRUE(Dataset::parse_csv("# sets: 2,2\nx,y\n1,1\n2,2\n3,3\n", "t.csv", ".").sets().empty());
  EXPECT_TRUE(Dataset::parse_csv(two_sets, "t.csv", ".").subset({0, 2}).sets().empty());
  EXPECT_NE(message_of([&] { Dataset::parse_csv("# sets: 2,x\nx,y\n1,1\n", "t.csv", "."); }).find("'# sets:' entry 'x'"),
            std::string::npos);
}

TEST(Dataset, DeclaredOutputsComeFromTheOutputsLine) {
  const auto dir = temp_dir("dataset_outputs");
  DatasetWriter w(dir.string(), {"image"}, {"dx", "fz"}, {"dx"});
  w.add(Frame{{texture(8, 8, 0, 0, 0)}, {}}, {1, 2});
  w.finish();
  EXPECT_EQ(Dataset::open(dir.string()).default_outputs(), std::vector<std::string>{"dx"});
  std::ofstream(dir / "labels.csv") << "# outputs: dq\nimage,dx\nimage_00000.png,1\n";
  EXPECT_NE(message_of([&] { Dataset::open(dir.string()); }).find("'dq'"), std::string::npos);
  std::filesystem::remove_all(dir);
}
