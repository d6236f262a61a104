// Hostile input (issue 13): crafted model files with a valid checksum, broken images and CSVs.
// Every input is refused with an eigenskill error naming it, or loads to something that works;
// never a signal, an out-of-bounds read (the ASan build runs these too) or a NaN action.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <optional>
#include <source_location>
#include <sstream>
#include <string_view>

#include "eigenskill/dataset.hpp"
#include "eigenskill/image.hpp"
#include "eigenskill/servo.hpp"
#include "eigenskill/skill.hpp"
#include "helpers.hpp"

using namespace eigenskill;
using namespace testing_helpers;
namespace fs = std::filesystem;

namespace {
std::vector<std::uint8_t> slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// A model file split into its header lines and its blob (docs/model-format.md), and put back
// together with the header length and the CRC made right: what a crafted file looks like.
struct Parts {
  std::vector<std::uint8_t> prefix;  // magic, version, endian tag
  std::vector<std::string> lines;
  std::vector<std::uint8_t> blob;
};
Parts split(const std::vector<std::uint8_t>& b) {
  Parts p;
  p.prefix.assign(b.begin(), b.begin() + 16);
  std::uint64_t hl = 0;
  std::memcpy(&hl, b.data() + 16, 8);
  std::istringstream h(std::string(reinterpret_cast<const char*>(b.data() + 24), hl));
  for (std::string line; std::getline(h, line);)
    if (!line.empty()) p.lines.push_back(line);
  p.blob.assign(b.begin() + 24 + static_cast<std::ptrdiff_t>(hl), b.end() - 4);
  return p;
}
std::vector<std::uint8_t> join(const Parts& p) {
  std::string h;
  for (const auto& l : p.lines) h += l + "\n";
  while ((24 + h.size()) % 8) h += '\n';
  std::vector<std::uint8_t> out = p.prefix;
  const std::uint64_t hl = h.size();
  out.insert(out.end(), reinterpret_cast<const std::uint8_t*>(&hl), reinterpret_cast<const std::uint8_t*>(&hl) + 8);
  out.insert(out.end(), h.begin(), h.end());
  out.insert(out.end(), p.blob.begin(), p.blob.end());
  const std::uint32_t crc = crc32(out.data(), out.size());
  out.insert(out.end(), reinterpret_cast<const std::uint8_t*>(&crc), reinterpret_cast<const std::uint8_t*>(&crc) + 4);
  return out;
}

// Loads bytes; a loaded model must predict a frame of its own shapes to a finite action or a
// refusal. Returns "loaded" or the refusal message (which must name the file).
std::string load_and_use(const std::vector<std::uint8_t>& bytes) {
  try {
    const SkillModel m = deserialise(bytes, "crafted.esk");
    Frame f;
    for (const auto& s : m.preprocessor().input_shapes()) {
      if (static_cast<std::int64_t>(s[0]) * s[1] > (1 << 22)) return "loaded";  // a legitimately huge input
      Image8 img(s[0], s[1], s[2]);
      for (std::size_t i = 0; i < img.pixels.size(); ++i) img.pixels[i] = static_cast<std::uint8_t>(i * 37 + 11);
      f.images.push_back(std::move(img));
    }
    f.values.assign(m.input_columns().size(), 0.25);
    Prediction p = m.make_prediction();
    const PredictStatus s = m.predict(f, p);
    if (s == PredictStatus::ok || s == PredictStatus::outside_trained_region) {
      EXPECT_TRUE(p.action.allFinite()) << "a loaded crafted model predicted a non-finite action";
    }
    return "loaded";
  } catch (const ModelFileError& e) {
    EXPECT_NE(std::string(e.what()).find("crafted.esk"), std::string::npos) << e.what();
    return e.what();
  }
}

std::vector<fs::path> files_in(const fs::path& dir) {
  std::vector<fs::path> out;
  if (fs::is_directory(dir))
    for (const auto& e : fs::directory_iterator(dir))
      if (e.is_regular_file()) out.push_back(e.path());
  std::sort(out.begin(), out.end());
  return out;
}
const fs::path kCorpus = fs::path(EIGENSKILL_SOURCE_DIR) / "fuzz" / "corpus";
const fs::path kHostile = fs::path(EIGENSKILL_SOURCE_DIR) / "tests" / "data" / "hostile";
}  // namespace

TEST(HostileModel, TheSeedModelsLoadAndPredict) {
  const auto models = files_in(kCorpus / "model");
  ASSERT_GE(models.size(), 4u);
  for (const auto& f : models) EXPECT_EQ(load_and_use(slurp(f)), "loaded") << f;
}

// The review's catalogue: every header value set to 0, −1, 1e9, 2^31, 2^64−1, NaN, Inf, text,
// trailing junk; every array descriptor's type, shape and offset edited the same way; every
// line dropped, duplicated and swapped with the next — all with the checksum made right.
TEST(HostileModel, CraftedHeadersWithAValidChecksumNeverCrash) {
  const std::vector<std::string> values = {"0",   "-1",  "1e9", "2147483648", "18446744073709551615",
                                           "nan", "inf", "-inf", "text",      "1257U", "-0", "", "1e-320"};
  for (const auto& f : files_in(kCorpus / "model")) {
    const Parts base = split(slurp(f));
    ASSERT_EQ(join(base), slurp(f)) << "split/join must round-trip " << f;
    std::size_t refused = 0, loaded = 0;
    auto run = [&](const Parts& p) { (load_and_use(join(p)) == "loaded" ? loaded : refused)++; };
    for (std::size_t i = 0; i < base.lines.size(); ++i) {
      const std::string& line = base.lines[i];
      const auto sp = line.find(' ');
      std::vector<std::string> fields;
      std::istringstream ls(line);
      for (std::string w; ls >> w;) fields.push_back(w);
      if (fields.size() >= 2 && fields[0] == "array") {
        for (std::size_t k = 2; k < fields.size(); ++k)  // type, rows, cols, offset
          for (const auto& v : k == 2 ? std::vector<std::string>{"f32", "f64", "u8", "i64"} : values) {
            auto w = fields;
            w[k] = v;
            std::string edited;
            for (const auto& x : w) edited += (edited.empty() ? "" : " ") + x;
            Parts p = base;
            p.lines[i] = edited;
            run(p);
          }
      } else if (sp != std::string::npos) {
        for (const auto& v : values) {
          Parts p = base;
          p.lines[i] = line.substr(0, sp + 1) + v;
          run(p);
        }
      }
      Parts dropped = base;
      dropped.lines.erase(dropped.lines.begin() + static_cast<std::ptrdiff_t>(i));
      run(dropped);
      Parts duplicated = base;
      duplicated.lines.insert(duplicated.lines.begin() + static_cast<std::ptrdiff_t>(i), line);
      run(duplicated);
      if (i + 1 < base.lines.size()) {
        Parts swapped = base;
        std::swap(swapped.lines[i], swapped.lines[i + 1]);
        run(swapped);
      }
    }
    EXPECT_GT(refused, 100u) << f;  // the catalogue is mostly refusals …
    EXPECT_GT(loaded, 0u) << f;     // … but harmless edits (a message text, a swap) still load
  }
}

TEST(HostileModel, BlobBitFlipsWithAValidChecksumNeverCrash) {
  std::size_t refused = 0, loaded = 0;
  for (const auto& f : files_in(kCorpus / "model")) {
    const Parts base = split(slurp(f));
    for (std::size_t at = 0; at < base.blob.size(); at += 7)
      for (const std::uint8_t mask : {0x01, 0x80, 0xFF}) {
        Parts p = base;
        p.blob[at] ^= mask;
        (load_and_use(join(p)) == "loaded" ? loaded : refused)++;
      }
  }
  // both ways were taken: flips the loader's checks catch, and flipped models that had to predict
  EXPECT_GT(refused, 0u);
  EXPECT_GT(loaded, 0u);
}

TEST(HostileModel, RegressionFilesAreRefusedOrLoad) {
  const auto files = files_in(kHostile / "model");
  ASSERT_GE(files.size(), 2u) << "the regression folder is empty: the loop would pass without a file";
  // each file's outcome: "loaded" (and predicted a finite action or a refusal) or why it is refused
  const std::map<std::string, std::string> outcome = {
      {"dbl_max_control_vertices.esk", "loaded"},
      {"overlapping_arrays.esk", "model file 'crafted.esk': array 'eigenvalues' overlaps array 'eigenvectors'"}};
  EXPECT_EQ(files.size(), outcome.size()) << "a regression file without its outcome below (or one missing)";
  for (const auto& f : files) {
    const auto o = outcome.find(f.filename().string());
    if (o == outcome.end()) {
      ADD_FAILURE() << "no outcome stated for " << f;
      continue;
    }
    EXPECT_EQ(load_and_use(slurp(f)), o->second) << f;
  }
}

TEST(HostileImage, TruncatedOversizedAndOddFilesAreRefusedByName) {
  // b must be refused with an ImageError that names the file ("odd.img") and says why
  auto refused = [](const std::vector<std::uint8_t>& b, std::string_view why,
                    std::source_location at = std::source_location::current()) {
    const std::string m = expect_error<ImageError>([&] { decode_image(b, "odd.img"); }, why, at);
    if (!m.empty()) {
      EXPECT_NE(m.find("odd.img"), std::string::npos) << "line " << at.line() << ": " << m;
    }
    return m;
  };
  auto bytes = [](const std::string& s) { return std::vector<std::uint8_t>(s.begin(), s.end()); };
  std::vector<std::uint8_t> ok = bytes("P5\n# comment\n4 3\n255\n");
  for (int i = 0; i < 12; ++i) ok.push_back(static_cast<std::uint8_t>(20 * i));
  EXPECT_EQ(decode_image(ok, "odd.img").pixels[11], 220);
  auto half = ok;
  half.resize(half.size() - 6);
  refused(half, "truncated: 6 of the 12 pixel bytes");
  refused(bytes("P5\n4 3\n255\n"), "truncated: 0 of the 12 pixel bytes its 4x3 header promises");
  refused(bytes("P5\n40000 40000\n255\n"), "40000x40000 pixels is over the limit");
  refused(bytes("P5\n99999999999999999999 2\n255\n"), "bad PNM header: the width is over");
  refused(bytes("P5\n0 2\n255\n"), "empty image (0x2)");
  refused(bytes("P5\n2 2\n0\n    "), "bad PNM header: the maximum value is 0");
  refused(bytes("P2\n2 2\n255\n1 2 3 4\n"), "ASCII or 1-bit PNM (P1-P4) is not read");
  refused({}, "empty file");
  refused(bytes("not an image at all"), "not a PNG, JPEG");
  // 16-bit samples keep their value scaled to 8 bits: 65535 → 255, 32896 → 128
  const std::vector<std::uint8_t> p16 = {'P', '5', ' ', '2', ' ', '1', ' ', '6', '5', '5', '3', '5', ' ', 0xFF, 0xFF, 0x80, 0x80};
  const Image8 w = decode_image(p16, "p16");
  EXPECT_EQ(w.pixels, (std::vector<std::uint8_t>{255, 128}));
  // the cap is configurable
  const std::uint64_t cap = max_image_pixels();
  set_max_image_pixels(11);
  refused(ok, "4x3 pixels is over the limit of 11 (set EIGENSKILL_MAX_IMAGE_PIXELS");
  set_max_image_pixels(cap);
  // every cut of the seed images (PNG, JPEG, BMP, PNM) is refused or decodes to a whole image
  const auto seeds = files_in(kCorpus / "image");
  ASSERT_GE(seeds.size(), 4u) << "the seed folder is empty: the loop would pass without a file";
  for (const auto& f : seeds) {
    SCOPED_TRACE(f.string());
    const auto b = slurp(f);
    EXPECT_NO_THROW(decode_image(b, "odd.img"));
    std::size_t cut_refused = 0;
    for (std::size_t cut = 0; cut < b.size(); cut += std::max<std::size_t>(1, b.size() / 40)) {
      const std::vector<std::uint8_t> t(b.begin(), b.begin() + static_cast<std::ptrdiff_t>(cut));
      try {
        const Image8 img = decode_image(t, "cut");
        EXPECT_EQ(img.pixels.size(), static_cast<std::size_t>(img.width) * img.height * img.channels);
      } catch (const ImageError& e) {
        EXPECT_NE(std::string(e.what()).find("cut"), std::string::npos) << cut << " bytes: " << e.what();
        ++cut_refused;
      }
    }
    EXPECT_GT(cut_refused, 0u) << "not even the empty cut was refused";
    if (f.extension() == ".jpg") refused(std::vector<std::uint8_t>(b.begin(), b.end() - 4), "truncated JPEG (no end-of-image marker");
    if (f.extension() == ".png") refused(std::vector<std::uint8_t>(b.begin(), b.end() - 5), "truncated PNG (no IEND chunk)");
    if (f.extension() == ".pgm" || f.extension() == ".ppm")
      refused(std::vector<std::uint8_t>(b.begin(), b.end() - 5), "pixel bytes its 7x5 header promises");
  }
  // the regression files, each refused for its own reason
  const std::map<std::string, std::string> why = {
      {"header_40000x40000.pgm", "40000x40000 pixels is over the limit"},
      {"stb_jpeg_huffman_overflow.jpg", "cannot decode the JPEG (Bogus Huffman table definition)"},
      {"truncated.jpg", "truncated JPEG (no end-of-image marker"},
      {"truncated.pgm", "truncated: 1000 of the 3072 pixel bytes its 64x48 header promises"},
      {"truncated.png", "truncated PNG (no IEND chunk)"}};
  const auto hostile = files_in(kHostile / "image");
  EXPECT_EQ(hostile.size(), why.size()) << "a regression file without its reason below (or one missing)";
  for (const auto& f : hostile) {
    SCOPED_TRACE(f.string());
    const auto w = why.find(f.filename().string());
    if (w == why.end()) {
      ADD_FAILURE() << "no reason stated for " << f;
      continue;
    }
    refused(slurp(f), w->second);
  }
}

TEST(HostileImage, OnlyRegularFilesAreRead) {
  const TempDir dir("hostile_files");
  expect_error<ImageError>([&] { read_image(dir.string()); }, "is a folder, not a file");
  expect_error<ImageError>([&] { read_image("/dev/zero"); }, "'/dev/zero': not a regular file");
  const fs::path fifo = dir / "pipe.pgm";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  expect_error<ImageError>([&] { read_image(fifo.string()); }, "pipe.pgm': not a regular file");  // and does not block
  expect_error<ImageError>([&] { read_image((dir / "absent.png").string()); }, "absent.png': cannot open");
}

TEST(HostileImage, WritesNeverFollowAPlantedLinkOrLeaveTemporaries) {
  const TempDir dir("hostile_write");
  std::ofstream(dir / "victim") << "precious";
  fs::create_symlink(dir / "victim", dir / "out.png");
  expect_error<ImageError>([&] { write_image((dir / "out.png").string(), Image8(4, 3, 1)); }, "out.png': is a symbolic link");
  std::ifstream in(dir / "victim");
  std::string content;
  in >> content;
  EXPECT_EQ(content, "precious");
  fs::create_directory(dir / "folder.png");
  expect_error<ImageError>([&] { write_image((dir / "folder.png").string(), Image8(4, 3, 1)); }, "folder.png': is a folder");
  write_image((dir / "fine.pgm").string(), Image8(4, 3, 1));
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir)) files += e.path().filename().string().rfind('.', 0) == 0;
  EXPECT_EQ(files, 0u) << "a temporary file was left behind";
}

TEST(HostileCsv, ByteOrderMarkLineEndingsAndOverflow) {
  auto parse = [](const std::string& s) { return Dataset::parse_csv(s, "t.csv", "."); };
  for (const std::string& text : {std::string("\xEF\xBB\xBFx,y\n1,2\n3,4\n"), std::string("x,y\r\n1,2\r\n3,4\r\n"),
                                  std::string("x,y\r1,2\r3,4\r"), std::string("x,y\n1,2\n3,4")}) {
    const Dataset d = parse(text);
    ASSERT_EQ(d.numeric_columns(), (std::vector<std::string>{"x", "y"})) << text;
    ASSERT_EQ(d.size(), 2u);
    EXPECT_EQ(d.numeric({"y"})(1, 0), 4);
  }
  auto refused = [&](const std::string& s, std::string_view why, std::source_location at = std::source_location::current()) {
    expect_error<DatasetError>([&] { parse(s); }, why, at);
  };
  refused("x,y\n1,1e999\n", "t.csv:2: column 'y': '1e999' overflows a double");
  refused("x,y\n1,nan\n", "t.csv:2: column 'y': 'nan' is NaN or Inf");
  refused("x,y\n1,1257U\n", "t.csv:2: column 'y': '1257U' is not a number");
  refused(std::string("x,y\n1,2\0\n", 9), "t.csv: contains a zero byte");
  refused("x,x\n1,2\n", "t.csv:1: column 'x' appears twice");
  refused("", "t.csv: empty file");
  auto text = [](const fs::path& f) {
    const auto b = slurp(f);
    return std::string(b.begin(), b.end());
  };
  const auto seeds = files_in(kCorpus / "csv");
  ASSERT_FALSE(seeds.empty()) << "the seed folder is empty: the loop would pass without a file";
  for (const auto& f : seeds) EXPECT_NO_THROW(parse(text(f))) << f;
  // the regression file: a value past DBL_MAX
  const auto hostile = files_in(kHostile / "csv");
  ASSERT_EQ(hostile, std::vector<fs::path>{kHostile / "csv" / "overflow.csv"}) << "a regression file without its reason below";
  refused(text(hostile[0]), "t.csv:2: column 'y': '1e999' overflows a double");
}

namespace {
// The blob bytes of array `name` in p (empty span when absent).
struct ArrayAt {
  std::string dtype;
  std::size_t offset = 0, count = 0;
};
std::optional<ArrayAt> find_array(const Parts& p, const std::string& name) {
  for (const auto& line : p.lines) {
    std::istringstream ls(line);
    std::string tag, nm, dtype;
    std::size_t rows = 0, cols = 0, offset = 0;
    if (ls >> tag >> nm >> dtype >> rows >> cols >> offset && tag == "array" && nm == name) return ArrayAt{dtype, offset, rows * cols};
  }
  return std::nullopt;
}
void set_header(Parts& p, const std::string& key, const std::string& value) {
  for (auto& line : p.lines)
    if (line.rfind(key + " ", 0) == 0) line = key + " " + value;
}
}  // namespace

// Review 2, fault 1: tables of finite but huge numbers (control vertices, knn values, linear
// weights at ±DBL_MAX) and knots 5e-324 apart, with the checksum made right and the novelty
// thresholds opened wide so nothing else refuses the frame: the action overflows to Inf or NaN.
// It must never come back as ok or outside_trained_region, and the servo loop must never move.
TEST(HostileModel, HugeFiniteTablesNeverGiveANonFiniteMove) {
  constexpr double big = std::numeric_limits<double>::max();
  std::size_t tried = 0, non_finite_refused = 0;
  for (const auto& f : files_in(kCorpus / "model")) {
    const Parts base = split(slurp(f));
    std::vector<Parts> crafted;
    for (const std::string name : {"control_vertices", "knn_values", "linear_weights"}) {
      const auto a = find_array(base, name);
      if (!a) continue;
      for (const double sign : {1.0, -1.0}) {
        Parts p = base;
        for (std::size_t i = 0; i < a->count; ++i) {
          const double v = (i % 2 ? -sign : sign) * big;
          std::memcpy(p.blob.data() + a->offset + 8 * i, &v, 8);
        }
        crafted.push_back(std::move(p));
      }
    }
    for (int j = 0; j < 8; ++j) {  // knots packed 5e-324 apart from the first
      const auto a = find_array(base, "knots." + std::to_string(j));
      if (!a) continue;
      Parts p = base;
      double first = 0;
      std::memcpy(&first, p.blob.data() + a->offset, 8);
      for (std::size_t i = 1; i < a->count; ++i) {
        const double v = std::nextafter(first, big) + static_cast<double>(i - 1) * 5e-324;
        std::memcpy(p.blob.data() + a->offset + 8 * i, &v, 8);
      }
      crafted.push_back(std::move(p));
    }
    for (auto& p : crafted) {
      set_header(p, "novelty.residual_threshold", "1e300");
      set_header(p, "novelty.distance_threshold", "1e300");
      const auto bytes = join(p);
      ++tried;
      std::optional<SkillModel> m;
      try {
        m = deserialise(bytes, "crafted.esk");
      } catch (const ModelFileError&) {
        continue;  // refused whole: fine
      }
      Frame frame;
      for (const auto& s : m->preprocessor().input_shapes()) {
        Image8 img(s[0], s[1], s[2]);
        for (std::size_t i = 0; i < img.pixels.size(); ++i) img.pixels[i] = static_cast<std::uint8_t>(i * 37 + 11);
        frame.images.push_back(std::move(img));
      }
      frame.values.assign(m->input_columns().size(), 0.25);
      Prediction pr = m->make_prediction();
      const PredictStatus s = m->predict(frame, pr);
      if (s == PredictStatus::ok || s == PredictStatus::outside_trained_region) {
        EXPECT_TRUE(pr.action.allFinite()) << f << ": " << to_string(s) << " with a non-finite action";
      }
      if (s == PredictStatus::bad_input && pr.pattern == PatternStatus::not_finite_output) ++non_finite_refused;
      // the loop: a cell that records every move it is asked for
      struct Recorder final : Cell {
        Frame frame;
        std::vector<Eigen::VectorXd> moves;
        Frame sense() override { return frame; }
        void move(const Eigen::VectorXd& c) override { moves.push_back(c); }
      } cell;
      cell.frame = frame;
      ServoOptions o;
      o.tolerance = Eigen::VectorXd::Constant(static_cast<Eigen::Index>(m->output_columns().size()), 1e-9);
      o.max_steps = 3;
      const ServoSummary r = run_servo(*m, cell, o);
      ASSERT_FALSE(r.trace.empty()) << f;
      EXPECT_EQ(r.trace.front().status, s) << f << ": the loop saw another status than predict";
      EXPECT_EQ(static_cast<std::size_t>(r.steps), cell.moves.size()) << f;
      if (s == PredictStatus::bad_input) {
        EXPECT_EQ(r.reason, StopReason::bad_input) << f << ": " << to_string(r.reason);
        EXPECT_TRUE(cell.moves.empty()) << f << ": the loop moved on a refused frame";
      }
      for (const auto& mv : cell.moves) EXPECT_TRUE(mv.allFinite()) << f << ": the loop sent a non-finite move";
    }
  }
  EXPECT_GE(tried, 10u);
  EXPECT_GE(non_finite_refused, 4u) << "the crafted tables should overflow and be refused as not_finite_output";
}

// Review 2, fault 11: the format says every array starts at a multiple of 8 and arrays do not
// overlap; an offset moved onto another array (or off the grid) changes what loads.
TEST(HostileModel, MisalignedOrOverlappingArraysAreRefused) {
  for (const auto& f : files_in(kCorpus / "model")) {
    const Parts base = split(slurp(f));
    std::size_t edits = 0;
    for (std::size_t i = 0; i < base.lines.size(); ++i) {
      std::istringstream ls(base.lines[i]);
      std::string tag, nm, dtype;
      std::size_t rows = 0, cols = 0, offset = 0;
      if (!(ls >> tag >> nm >> dtype >> rows >> cols >> offset) || tag != "array" || rows * cols == 0) continue;
      for (const std::size_t moved : {offset + 4, offset + 1, offset >= 8 ? offset - 8 : offset + 8}) {
        Parts p = base;
        p.lines[i] = "array " + nm + " " + dtype + " " + std::to_string(rows) + " " + std::to_string(cols) + " " + std::to_string(moved);
        SCOPED_TRACE(f.string() + ": array " + nm + " moved to offset " + std::to_string(moved));
        const std::string msg = expect_error<ModelFileError>([&] { deserialise(join(p), "crafted.esk"); }, "model file 'crafted.esk': array '");
        if (!msg.empty()) {
          EXPECT_NE(msg.find("'" + nm + "'"), std::string::npos) << "the moved array is not named: " << msg;
          EXPECT_TRUE(msg.find("multiple of 8") != std::string::npos || msg.find("overlaps") != std::string::npos ||
                      msg.find("past the end") != std::string::npos)
              << msg;
        }
        ++edits;
      }
    }
    EXPECT_GT(edits, 10u) << f;
  }
}

namespace {
SkillModel small_numeric_model(const fs::path& dir) {
  {
    std::ofstream f(dir / "f.csv");
    f << "x,y\n";
    for (int i = 0; i < 50; ++i) f << i / 49.0 << "," << std::sin(3 * i / 49.0) << "\n";
  }
  SkillOptions o;
  o.eigenspace.components = 0;
  o.inputs = {"x"};
  o.basis = {7};
  return SkillModel::fit(Dataset::open((dir / "f.csv").string()), o);
}
}  // namespace

// Review 2, fault 9: a model is written only to a new name or over a model file — never through a
// FIFO or device (which once blocked for ever), never over the training data or an image.
TEST(HostileFiles, ModelsAreSavedOnlyToANewNameOrOverAModel) {
  const TempDir dir("hostile_save");
  const SkillModel m = small_numeric_model(dir);
  const std::string csv = (dir / "f.csv").string();
  const auto before = slurp(csv);
  expect_error<ModelFileError>([&] { m.save(csv); }, "f.csv': exists and is not an eigenskill model");
  EXPECT_EQ(slurp(csv), before) << "the data file was replaced";
  const fs::path fifo = dir / "pipe.esk";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  expect_error<ModelFileError>([&] { m.save(fifo.string()); }, "pipe.esk': exists and is not a regular file");  // and does not block
  expect_error<ModelFileError>([&] { SkillModel::check_save_target(fifo.string()); }, "pipe.esk': exists and is not a regular file");
  expect_error<ModelFileError>([&] { m.save("/dev/null"); }, "'/dev/null': exists and is not a regular file");
  const std::string nul = (dir / "m.esk").string() + std::string(1, '\0') + "x";
  expect_error<ModelFileError>([&] { m.save(nul); }, "m.esk…': the name contains a NUL byte");
  EXPECT_FALSE(fs::exists(dir / "m.esk")) << "a name with a NUL byte was truncated";
  // a new name, then over the model it wrote; a name with a comma or a newline is a fine name
  for (const std::string name : {"m.esk", "a,b.esk", "line\nbreak.esk"}) {
    m.save((dir / name).string());
    m.save((dir / name).string());
    EXPECT_EQ(SkillModel::load((dir / name).string()).output_columns(), m.output_columns()) << name;
  }
  expect_error<ModelFileError>([&] { SkillModel::load(nul); }, "m.esk…': the name contains a NUL byte");
}

// A writer killed between its temporary and the rename leaves `.NAME.eigenskill-XXXXXX`; the next write to
// the same target removes it — but never a temporary a live writer still holds.
TEST(HostileFiles, StaleTemporariesAreRemovedByTheNextWrite) {
  const TempDir dir("hostile_stale");
  const SkillModel m = small_numeric_model(dir);
  std::ofstream(dir / ".m.esk.eigenskill-Ab3dE9") << "left by a writer that was killed";
  std::ofstream(dir / ".m.esk.eigenskill-live01") << "held by a live writer";
  std::ofstream(dir / ".other.esk.eigenskill-Zz9yY8") << "another target's";
  std::ofstream(dir / ".m.esk.backup") << "the user's own file";
  const int held = ::open((dir / ".m.esk.eigenskill-live01").c_str(), O_RDONLY);
  ASSERT_GE(held, 0);
  ASSERT_EQ(::flock(held, LOCK_EX), 0);
  m.save((dir / "m.esk").string());
  EXPECT_FALSE(fs::exists(dir / ".m.esk.eigenskill-Ab3dE9"));
  EXPECT_TRUE(fs::exists(dir / ".m.esk.eigenskill-live01"));
  EXPECT_TRUE(fs::exists(dir / ".other.esk.eigenskill-Zz9yY8"));
  EXPECT_TRUE(fs::exists(dir / ".m.esk.backup")) << "a file of the user's was taken for a temporary";
  ::close(held);
}

// A model whose own path contains "(scenario" is an ordinary model (the nesting limit once looked
// at the file name).
TEST(HostileFiles, AnyPathLoadsIncludingScenarioLikeNames) {
  const TempDir dir("hostile_names");
  {
    std::ofstream f(dir / "f.csv");
    f << "x,y\n";
    for (int i = 0; i < 200; ++i) f << i / 199.0 - 0.5 << "," << (i / 199.0 - 0.5) * 2 << "\n";
  }
  SkillOptions o;
  o.eigenspace.components = 0;
  o.inputs = {"x"};
  o.basis = {7};
  o.scenarios = {0.25};
  const SkillModel m = SkillModel::fit(Dataset::open((dir / "f.csv").string()), o);
  ASSERT_EQ(m.scenarios().size(), 1u);
  const std::string path = (dir / "grasp (scenario 1).esk").string();
  m.save(path);
  EXPECT_EQ(SkillModel::load(path).scenarios().size(), 1u);
}
