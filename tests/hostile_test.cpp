// Hostile input (issue 13): crafted model files with a valid checksum, broken images and CSVs.
// Every input is refused with an eigenskill error naming it, or loads to something that works;
// never a signal, an out-of-bounds read (the ASan build runs these too) or a NaN action.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "eigenskill/dataset.hpp"
#include "eigenskill/image.hpp"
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
  for (const auto& f : files_in(kCorpus / "model")) {
    const Parts base = split(slurp(f));
    for (std::size_t at = 0; at < base.blob.size(); at += 7)
      for (const std::uint8_t mask : {0x01, 0x80, 0xFF}) {
        Parts p = base;
        p.blob[at] ^= mask;
        load_and_use(join(p));
      }
  }
}

TEST(HostileModel, RegressionFilesAreRefusedOrLoad) {
  for (const auto& f : files_in(kHostile / "model")) load_and_use(slurp(f));
}

TEST(HostileImage, TruncatedOversizedAndOddFilesAreRefusedByName) {
  auto refusal = [](const std::vector<std::uint8_t>& b) {
    try {
      decode_image(b, "odd.img");
    } catch (const ImageError& e) {
      EXPECT_NE(std::string(e.what()).find("odd.img"), std::string::npos);
      return std::string(e.what());
    }
    return std::string();
  };
  auto bytes = [](const std::string& s) { return std::vector<std::uint8_t>(s.begin(), s.end()); };
  std::vector<std::uint8_t> ok = bytes("P5\n# comment\n4 3\n255\n");
  for (int i = 0; i < 12; ++i) ok.push_back(static_cast<std::uint8_t>(20 * i));
  EXPECT_EQ(refusal(ok), "");
  EXPECT_EQ(decode_image(ok, "ok").pixels[11], 220);
  auto half = ok;
  half.resize(half.size() - 6);
  EXPECT_NE(refusal(half).find("truncated: 6 of the 12 pixel bytes"), std::string::npos);
  EXPECT_NE(refusal(bytes("P5\n4 3\n255\n")).find("truncated"), std::string::npos);
  EXPECT_NE(refusal(bytes("P5\n40000 40000\n255\n")).find("over the limit"), std::string::npos);
  EXPECT_NE(refusal(bytes("P5\n99999999999999999999 2\n255\n")).find("header"), std::string::npos);
  EXPECT_NE(refusal(bytes("P5\n0 2\n255\n")).find("empty"), std::string::npos);
  EXPECT_NE(refusal(bytes("P5\n2 2\n0\n    ")).find("maximum value is 0"), std::string::npos);
  EXPECT_NE(refusal(bytes("P2\n2 2\n255\n1 2 3 4\n")).find("ASCII"), std::string::npos);
  EXPECT_NE(refusal({}).find("empty file"), std::string::npos);
  EXPECT_NE(refusal(bytes("not an image at all")).find("not a PNG, JPEG"), std::string::npos);
  // 16-bit samples keep their value scaled to 8 bits: 65535 → 255, 32896 → 128
  const std::vector<std::uint8_t> p16 = {'P', '5', ' ', '2', ' ', '1', ' ', '6', '5', '5', '3', '5', ' ', 0xFF, 0xFF, 0x80, 0x80};
  const Image8 w = decode_image(p16, "p16");
  EXPECT_EQ(w.pixels, (std::vector<std::uint8_t>{255, 128}));
  // the cap is configurable
  const std::uint64_t cap = max_image_pixels();
  set_max_image_pixels(11);
  EXPECT_NE(refusal(ok).find("EIGENSKILL_MAX_IMAGE_PIXELS"), std::string::npos);
  set_max_image_pixels(cap);
  // every cut of the seed images (PNG, JPEG, BMP, PNM) is refused or decodes to a whole image
  for (const auto& f : files_in(kCorpus / "image")) {
    const auto b = slurp(f);
    EXPECT_EQ(refusal(b), "") << f;
    for (std::size_t cut = 0; cut < b.size(); cut += std::max<std::size_t>(1, b.size() / 40)) {
      const std::vector<std::uint8_t> t(b.begin(), b.begin() + static_cast<std::ptrdiff_t>(cut));
      try {
        const Image8 img = decode_image(t, "cut");
        EXPECT_EQ(img.pixels.size(), static_cast<std::size_t>(img.width) * img.height * img.channels);
      } catch (const ImageError&) {
      }
    }
    if (f.extension() == ".jpg") {
      EXPECT_NE(refusal(std::vector<std::uint8_t>(b.begin(), b.end() - 4)), "") << f;
    }
    if (f.extension() == ".pgm" || f.extension() == ".ppm" || f.extension() == ".png") {
      EXPECT_NE(refusal(std::vector<std::uint8_t>(b.begin(), b.end() - 5)), "") << f;
    }
  }
  for (const auto& f : files_in(kHostile / "image")) refusal(slurp(f));
}

TEST(HostileImage, OnlyRegularFilesAreRead) {
  const auto dir = temp_dir("hostile_files");
  auto message = [](const fs::path& p) {
    try {
      read_image(p.string());
    } catch (const ImageError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message(dir).find("folder"), std::string::npos);
  EXPECT_NE(message("/dev/zero").find("not a regular file"), std::string::npos);
  const fs::path fifo = dir / "pipe.pgm";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  EXPECT_NE(message(fifo).find("not a regular file"), std::string::npos);  // and does not block
  EXPECT_NE(message(dir / "absent.png").find("absent.png"), std::string::npos);
  fs::remove_all(dir);
}

TEST(HostileImage, WritesNeverFollowAPlantedLinkOrLeaveTemporaries) {
  const auto dir = temp_dir("hostile_write");
  std::ofstream(dir / "victim") << "precious";
  fs::create_symlink(dir / "victim", dir / "out.png");
  EXPECT_THROW(write_image((dir / "out.png").string(), Image8(4, 3, 1)), ImageError);
  std::ifstream in(dir / "victim");
  std::string content;
  in >> content;
  EXPECT_EQ(content, "precious");
  fs::create_directory(dir / "folder.png");
  EXPECT_THROW(write_image((dir / "folder.png").string(), Image8(4, 3, 1)), ImageError);
  write_image((dir / "fine.pgm").string(), Image8(4, 3, 1));
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir)) files += e.path().filename().string().rfind('.', 0) == 0;
  EXPECT_EQ(files, 0u) << "a temporary file was left behind";
  fs::remove_all(dir);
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
  auto message = [&](const std::string& s) {
    try {
      parse(s);
    } catch (const DatasetError& e) {
      return std::string(e.what());
    }
    return std::string();
  };
  EXPECT_NE(message("x,y\n1,1e999\n").find("overflows"), std::string::npos);
  EXPECT_NE(message("x,y\n1,nan\n").find("t.csv:2"), std::string::npos);
  EXPECT_NE(message("x,y\n1,1257U\n").find("not a number"), std::string::npos);
  EXPECT_NE(message(std::string("x,y\n1,2\0\n", 9)).find("zero byte"), std::string::npos);
  EXPECT_NE(message("x,x\n1,2\n").find("twice"), std::string::npos);
  EXPECT_NE(message("").find("empty"), std::string::npos);
  auto text = [](const fs::path& f) {
    const auto b = slurp(f);
    return std::string(b.begin(), b.end());
  };
  for (const auto& f : files_in(kCorpus / "csv")) EXPECT_EQ(message(text(f)), "") << f;
  for (const auto& f : files_in(kHostile / "csv")) message(text(f));
}
