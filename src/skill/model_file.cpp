// The model file (docs/model-format.md): magic, version, endianness tag, a text header of
// "key value" lines and array descriptors, a binary blob of little-endian arrays, CRC-32.
//
// The loader trusts nothing: a file with a valid checksum can still lie. Every number is parsed
// whole (signed, no trailing characters, finite), every size and offset is checked with
// overflow-safe arithmetic against the file and against the other fields before anything is
// allocated, and every refusal names the file and the field.
#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <map>
#include <sstream>

#include "../util/files.hpp"
#include "../util/text.hpp"
#include "controllers.hpp"
#include "novelty.hpp"
#include "eigenskill/skill.hpp"
#include "projection.hpp"

namespace eigenskill {
static_assert(std::endian::native == std::endian::little, "eigenskill model files assume a little-endian host");

namespace {
constexpr char kMagic[8] = {'E', 'S', 'K', 'M', 'O', 'D', 'E', 'L'};
// 3: the novelty tests (N eigenvectors, two thresholds); 4: an image modality with resize (written
// only by models that use it, so every other model stays readable by a version-3 reader)
constexpr std::uint32_t kVersion = 4;
constexpr std::uint32_t kEndianTag = 0x01020304;
constexpr std::size_t kPrefix = 8 + 4 + 4 + 8;  // magic, version, endian tag, header length
constexpr std::uint64_t kMaxFileBytes = std::uint64_t{1} << 34;  // 16 GiB
constexpr int kMaxImages = 64, kMaxImageSide = 1 << 16;

std::string num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

// Comma lists in the header: "-" is the empty list; an empty item is written as "-" too.
std::string list(const std::vector<std::string>& v) {
  if (v.empty()) return "-";
  std::vector<std::string> items;
  for (const auto& x : v) items.push_back(x.empty() ? "-" : x);
  return util::join(items);
}
std::vector<std::string> unlist(const std::string& s) {
  if (s == "-") return {};
  std::vector<std::string> out = util::split(s);
  for (auto& x : out)
    if (x == "-") x.clear();
  return out;
}

class Writer {
 public:
  std::uint32_t version = 3;  // raised to the oldest format that holds what was written
  void kv(const std::string& k, const std::string& v) { header_ += k + " " + v + "\n"; }
  void kv(const std::string& k, double v) { kv(k, num(v)); }
  void kv(const std::string& k, int v) { kv(k, std::to_string(v)); }
  void kv(const std::string& k, std::size_t v) { kv(k, std::to_string(v)); }
  template <typename T>
  void array(const std::string& name, const T* data, Eigen::Index rows, Eigen::Index cols) {
    const char* dtype = std::is_same_v<T, double> ? "f64" : std::is_same_v<T, float> ? "f32" : "u8";
    while (blob_.size() % 8) blob_.push_back(0);
    header_ += "array " + name + " " + dtype + " " + std::to_string(rows) + " " + std::to_string(cols) + " " +
               std::to_string(blob_.size()) + "\n";
    const auto* p = reinterpret_cast<const std::uint8_t*>(data);
    blob_.insert(blob_.end(), p, p + static_cast<std::size_t>(rows * cols) * sizeof(T));
  }
  template <typename M>
  void matrix(const std::string& name, const M& m) {  // column-major
    const Eigen::Matrix<typename M::Scalar, Eigen::Dynamic, Eigen::Dynamic> c = m;
    array(name, c.data(), c.rows(), c.cols());
  }
  void text(const std::string& name, const std::string& s) {
    array(name, reinterpret_cast<const std::uint8_t*>(s.data()), static_cast<Eigen::Index>(s.size()), 1);
  }
  std::vector<std::uint8_t> bytes() const {
    std::vector<std::uint8_t> out(kMagic, kMagic + 8);
    auto put = [&](const void* p, std::size_t n) {
      const auto* b = static_cast<const std::uint8_t*>(p);
      out.insert(out.end(), b, b + n);
    };
    put(&version, 4);
    put(&kEndianTag, 4);
    std::string h = header_;
    while ((kPrefix + h.size()) % 8) h += '\n';
    const std::uint64_t hl = h.size();
    put(&hl, 8);
    put(h.data(), h.size());
    put(blob_.data(), blob_.size());
    const std::uint32_t crc = crc32(out.data(), out.size());
    put(&crc, 4);
    return out;
  }

 private:
  std::string header_;
  std::vector<std::uint8_t> blob_;
};

struct ArrayRef {
  std::string dtype;
  std::int64_t rows = 0, cols = 0;
  std::size_t offset = 0;  // into the whole file
  std::size_t bytes = 0;
};

class Reader {
 public:
  Reader(std::span<const std::uint8_t> b, std::string name) : b_(b), name_(std::move(name)) {
    if (b.size() < kPrefix + 4) fail("truncated (" + std::to_string(b.size()) + " bytes)");
    if (std::memcmp(b.data(), kMagic, 8) != 0) fail("not an eigenskill model (wrong magic)");
    std::uint32_t tag;
    std::uint64_t hl;
    std::memcpy(&version_, b.data() + 8, 4);
    std::memcpy(&tag, b.data() + 12, 4);
    std::memcpy(&hl, b.data() + 16, 8);
    if (tag != kEndianTag) fail("wrong byte order tag (written on a big-endian machine, or corrupt)");
    if (version_ > kVersion)
      fail("format version " + std::to_string(version_) + " is newer than this eigenskill reads (" +
           std::to_string(kVersion) + "); upgrade eigenskill");
    if (version_ == 0) fail("format version 0 is invalid (corrupt file)");
    const std::size_t body = b.size() - kPrefix - 4;  // bytes between the prefix and the CRC
    if (hl > body) fail("truncated (the header runs past the end)");
    std::uint32_t stored;
    std::memcpy(&stored, b.data() + b.size() - 4, 4);
    if (crc32(b.data(), b.size() - 4) != stored) fail("checksum mismatch: the file is corrupt or truncated");
    const std::size_t blob = kPrefix + static_cast<std::size_t>(hl), blob_end = b.size() - 4;
    const std::string header(reinterpret_cast<const char*>(b.data() + kPrefix), static_cast<std::size_t>(hl));
    std::size_t start = 0;
    while (start < header.size()) {
      std::size_t end = header.find('\n', start);
      if (end == std::string::npos) end = header.size();
      const std::string line = header.substr(start, end - start);
      start = end + 1;
      if (line.empty()) continue;
      const auto sp = line.find(' ');
      if (sp == std::string::npos || sp == 0) fail("bad header line '" + line.substr(0, 80) + "'");
      const std::string key = line.substr(0, sp), value = line.substr(sp + 1);
      if (key != "array") {
        if (!kv_.emplace(key, value).second) fail("field '" + key + "' appears twice");
        continue;
      }
      const auto f = util::split(value, ' ');
      ArrayRef r;
      std::int64_t offset = -1;
      if (f.size() != 5 || !util::parse_int(f[2], r.rows) || !util::parse_int(f[3], r.cols) ||
          !util::parse_int(f[4], offset) || r.rows < 0 || r.cols < 0 || offset < 0)
        fail("bad array line '" + line.substr(0, 80) + "' (need: array NAME DTYPE ROWS COLS OFFSET, all >= 0)");
      r.dtype = f[1];
      const std::uint64_t esize = r.dtype == "f64" ? 8 : r.dtype == "f32" ? 4 : r.dtype == "u8" ? 1 : 0;
      if (esize == 0) fail("array '" + f[0] + "' has unknown type '" + r.dtype + "' (f64, f32 or u8)");
      std::uint64_t count = 0, bytes = 0, at = 0;
      const bool overflow = __builtin_mul_overflow(static_cast<std::uint64_t>(r.rows), static_cast<std::uint64_t>(r.cols), &count) ||
                            __builtin_mul_overflow(count, esize, &bytes) ||
                            __builtin_add_overflow(static_cast<std::uint64_t>(blob), static_cast<std::uint64_t>(offset), &at);
      if (overflow || at > blob_end || bytes > blob_end - at) fail("array '" + f[0] + "' runs past the end of the file");
      if (offset % 8 != 0) fail("array '" + f[0] + "' starts at offset " + std::to_string(offset) + ", not a multiple of 8");
      r.offset = static_cast<std::size_t>(at);
      r.bytes = static_cast<std::size_t>(bytes);
      if (!arrays_.emplace(f[0], r).second) fail("array '" + f[0] + "' appears twice");
    }
    // No two arrays share a byte: an offset pointed into another array would load its values.
    std::vector<std::pair<const std::string*, const ArrayRef*>> laid;
    for (const auto& [nm, r] : arrays_)
      if (r.bytes) laid.emplace_back(&nm, &r);
    std::sort(laid.begin(), laid.end(), [](const auto& a, const auto& b) { return a.second->offset < b.second->offset; });
    for (std::size_t i = 1; i < laid.size(); ++i)
      if (laid[i].second->offset < laid[i - 1].second->offset + laid[i - 1].second->bytes)
        fail("array '" + *laid[i].first + "' overlaps array '" + *laid[i - 1].first + "'");
  }
  [[noreturn]] void fail(const std::string& why) const { throw ModelFileError("model file '" + name_ + "': " + why); }
  std::uint32_t version() const { return version_; }
  bool has(const std::string& k) const { return kv_.count(k) != 0; }
  bool has_array(const std::string& k) const { return arrays_.count(k) != 0; }
  const std::string& str(const std::string& k) const {
    const auto it = kv_.find(k);
    if (it == kv_.end()) fail("missing field '" + k + "'");
    return it->second;
  }
  std::string str_or(const std::string& k, const std::string& fallback) const { return has(k) ? str(k) : fallback; }
  double number(const std::string& k) const {
    double v = 0;
    if (!util::parse_double(str(k), v) || !std::isfinite(v)) fail("field '" + k + "': '" + str(k) + "' is not a finite number");
    return v;
  }
  double number_in(const std::string& k, double lo, double hi) const {
    const double v = number(k);
    if (!(v >= lo && v <= hi)) fail("field '" + k + "': " + str(k) + " is outside " + num(lo) + ".." + num(hi));
    return v;
  }
  std::int64_t integer(const std::string& k, std::int64_t lo, std::int64_t hi) const {
    std::int64_t v = 0;
    if (!util::parse_int(str(k), v)) fail("field '" + k + "': '" + str(k) + "' is not a whole number");
    if (v < lo || v > hi) fail("field '" + k + "': " + str(k) + " is outside " + std::to_string(lo) + ".." + std::to_string(hi));
    return v;
  }
  int count(const std::string& k, int hi) const { return static_cast<int>(integer(k, 0, hi)); }
  // The descriptor of an array of the given shape (rows or cols < 0: any) and element type.
  template <typename T>
  const ArrayRef& array(const std::string& nm, std::int64_t rows, std::int64_t cols) const {
    const auto it = arrays_.find(nm);
    if (it == arrays_.end()) fail("missing array '" + nm + "'");
    const auto& r = it->second;
    const char* want = std::is_same_v<T, double> ? "f64" : std::is_same_v<T, float> ? "f32" : "u8";
    if (r.dtype != want) fail("array '" + nm + "' has type " + r.dtype + ", expected " + want);
    if ((rows >= 0 && r.rows != rows) || (cols >= 0 && r.cols != cols))
      fail("array '" + nm + "' is " + std::to_string(r.rows) + "x" + std::to_string(r.cols) + ", expected " +
           (rows >= 0 ? std::to_string(rows) : "any") + "x" + (cols >= 0 ? std::to_string(cols) : "any"));
    return r;
  }
  // Copies an array of exactly rows × cols values (column-major) to dst; values must be finite.
  template <typename T>
  void copy_into(const std::string& nm, std::int64_t rows, std::int64_t cols, T* dst) const {
    const auto& r = array<T>(nm, rows, cols);
    const auto count = static_cast<std::size_t>(r.rows * r.cols);
    if (count) std::memcpy(dst, b_.data() + r.offset, count * sizeof(T));
    if constexpr (!std::is_same_v<T, std::uint8_t>)
      if (!Eigen::Map<const Eigen::Matrix<T, Eigen::Dynamic, 1>>(dst, static_cast<Eigen::Index>(count)).allFinite())
        fail("array '" + nm + "' contains NaN or Inf");
  }
  template <typename T>
  Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic> matrix(const std::string& nm, std::int64_t rows = -1,
                                                          std::int64_t cols = -1) const {
    const auto& r = array<T>(nm, rows, cols);
    Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic> m(r.rows, r.cols);
    util::prefault(m.data(), static_cast<std::size_t>(m.size()) * sizeof(T));  // e.g. the control vertices
    copy_into<T>(nm, r.rows, r.cols, m.data());
    return m;
  }
  template <typename T>
  Eigen::Matrix<T, Eigen::Dynamic, 1> vector(const std::string& nm, std::int64_t size = -1) const {
    return matrix<T>(nm, size, 1).col(0);
  }
  std::string text(const std::string& nm) const {
    const auto m = matrix<std::uint8_t>(nm, -1, 1);
    return {reinterpret_cast<const char*>(m.data()), static_cast<std::size_t>(m.size())};
  }

 private:
  std::span<const std::uint8_t> b_;
  std::string name_;
  std::uint32_t version_ = 0;
  std::map<std::string, std::string> kv_;
  std::map<std::string, ArrayRef> arrays_;
};

constexpr std::pair<Termination, std::string_view> kTerminations[] = {
    {Termination::converged, "converged"}, {Termination::iteration_limit, "iteration_limit"}, {Termination::completed, "completed"}};
Termination termination_of(const Reader& r, const std::string& k) {
  for (const auto& [t, name] : kTerminations)
    if (r.str(k) == name) return t;
  r.fail("field '" + k + "': '" + r.str(k) + "' is not a termination (converged, iteration_limit, completed)");
}
}  // namespace

class ModelFile {
 public:
  static std::vector<std::uint8_t> write(const SkillModel& m) {
    Writer w;
    const auto& o = m.options_;
    w.kv("format", "eigenskill-model");
    w.kv("image_columns", list(m.image_columns_));
    w.kv("inputs", list(o.inputs));
    w.kv("outputs", list(o.outputs));
    w.kv("output_units", list(m.output_units_));
    w.kv("fingerprint", std::to_string(m.fingerprint_));
    w.kv("unfamiliar_factor", o.unfamiliar_factor);
    w.kv("knot_margin", o.knot_margin);
    w.kv("order", o.order);
    w.kv("components", o.eigenspace.components);
    w.kv("controller", to_string(o.controller));
    // preprocessing (§3.1, Fig. 13)
    const auto& po = o.preprocess;  // the fitted preprocessor's options (cleared for numeric models)
    w.kv("preprocess.c", static_cast<double>(po.c));
    w.kv("preprocess.balance", po.balance ? 1 : 0);
    w.kv("preprocess.images", po.images.size());
    for (std::size_t i = 0; i < po.images.size(); ++i) {
      const auto& im = po.images[i];
      const std::string p = "preprocess.image." + std::to_string(i) + ".";
      w.kv(p + "source", im.source);
      w.kv(p + "roi", im.roi ? im.roi->str() : "-");
      w.kv(p + "colour", im.colour ? 1 : 0);
      if (im.resize_width) {
        w.kv(p + "resize", std::to_string(im.resize_width) + "x" + std::to_string(im.resize_height));
        w.version = 4;
      }
      w.kv(p + "filter", to_string(im.filter));
      w.kv(p + "weight", static_cast<double>(im.weight));
    }
    w.kv("preprocess.numeric_weight", static_cast<double>(po.numeric.weight));
    w.kv("preprocess.numeric", po.numeric.indices.size());
    w.kv("preprocess.shapes", m.pre_.input_shapes().size());
    for (std::size_t i = 0; i < m.pre_.input_shapes().size(); ++i) {
      const auto& s = m.pre_.input_shapes()[i];
      w.kv("preprocess.shape." + std::to_string(i), std::to_string(s[0]) + " " + std::to_string(s[1]) + " " + std::to_string(s[2]));
    }
    w.matrix("numeric_mean", m.pre_.numeric_mean());
    w.matrix("numeric_scale", m.pre_.numeric_scale());
    // eigenspace (§2.2)
    const auto& e = m.eigenspace_;
    const auto& es = e.summary();
    w.kv("eigenspace.solver", es.solver.empty() ? "-" : es.solver);
    w.kv("eigenspace.termination", to_string(es.termination));
    w.kv("eigenspace.message", es.message.empty() ? "-" : es.message);
    w.kv("eigenspace.passes", es.passes);
    w.kv("eigenspace.samples", static_cast<std::size_t>(e.samples()));
    w.kv("eigenspace.total_variance", e.total_variance());
    w.matrix("mean", e.mean());
    w.matrix("eigenvectors", e.eigenvectors());
    w.matrix("eigenvalues", e.eigenvalues());
    w.matrix("spectrum", e.spectrum());
    // controller (§2.3, §4.3)
    const Controller& c = *m.controller_;
    if (const auto* b = dynamic_cast<const BsplineSkillController*>(&c)) {
      const auto& bs = b->bspline();
      w.kv("bspline.inputs", bs.inputs());
      for (int j = 0; j < bs.inputs(); ++j) {
        const auto& kv = bs.knots()[static_cast<std::size_t>(j)];
        w.kv("bspline.order." + std::to_string(j), kv.order());
        w.array("knots." + std::to_string(j), kv.knots().data(), static_cast<Eigen::Index>(kv.knots().size()), 1);
      }
      w.matrix("control_vertices", bs.control_vertices());
    } else if (const auto* k = dynamic_cast<const KnnController*>(&c)) {
      w.kv("knn.neighbours", k->neighbours());
      w.matrix("knn_points", k->points());
      w.matrix("knn_values", k->values());
    } else if (const auto* l = dynamic_cast<const LinearController*>(&c)) {
      w.matrix("linear_weights", l->weights());
      w.matrix("range_lo", l->range().lo);
      w.matrix("range_hi", l->range().hi);
    }
    // how it was fitted
    const auto& s = m.summary_;
    w.kv("fit.frames", s.frames);
    w.kv("fit.method", s.controller.method.empty() ? "-" : s.controller.method);
    w.kv("fit.termination", to_string(s.controller.termination));
    w.kv("fit.message", s.controller.message.empty() ? "-" : s.controller.message);
    w.kv("fit.iterations", s.controller.cg_iterations + s.controller.epochs);
    w.kv("fit.knots_moved", s.controller.knots_moved);
    w.kv("fit.validation_folds", s.validation_folds);
    if (s.validation_frames) {  // format 4: the figures were measured on check frames
      w.kv("fit.validation_frames", s.validation_frames);
      w.version = 4;
    }
    w.matrix("training_rms", s.training_rms);
    w.matrix("validation_rms", s.validation_rms);
    w.matrix("training_projections", m.train_P_);
    w.matrix("training_outputs", m.train_Y_);
    // the novelty tests (docs/novelty.md)
    const auto& nv = m.novelty_;
    w.kv("novelty.components", nv.components);
    w.kv("novelty.folds", nv.folds);
    if (nv.check_frames) w.kv("novelty.check_frames", nv.check_frames), w.version = 4;
    w.kv("novelty.residual_threshold", nv.residual_threshold);
    w.kv("novelty.distance_threshold", nv.distance_threshold);
    w.kv("novelty.false_refusal", nv.false_refusal);
    w.kv("projection", to_string(m.projection()));
    w.kv("fit.projection_deviation", m.summary_.projection_deviation);
    w.kv("fit.projection_of_error", m.summary_.projection_of_error);
    w.kv("fit.projection_novelty_shift", m.summary_.projection_novelty_shift);
    w.matrix("novelty_projections", nv.projections);
    w.matrix("novelty_held_out", nv.held_out);
    w.text("training_report", m.training_report_);
    // local scenarios (§6): each a whole model file of its own, nested
    w.kv("scenarios", m.scenarios_.size());
    for (std::size_t i = 0; i < m.scenarios_.size(); ++i) {
      const auto& sc = m.scenarios_[i];
      const std::string p = "scenario." + std::to_string(i + 1);
      w.kv(p + ".fraction", sc.fraction);
      w.matrix(p + ".half_width", sc.half_width);
      const auto nested = write(*sc.model);
      w.array(p + ".model", nested.data(), static_cast<Eigen::Index>(nested.size()), 1);
    }
    return w.bytes();
  }

  // depth: 0 for a file, 1 for a local scenario inside one (scenarios nest one level only)
  static SkillModel read(std::span<const std::uint8_t> bytes, const std::string& name, int depth = 0) {
    const Reader r(bytes, name);
    if (r.str("format") != "eigenskill-model") r.fail("field 'format' is not eigenskill-model");
    SkillModel m;
    auto& o = m.options_;
    try {
      m.image_columns_ = unlist(r.str("image_columns"));
      o.inputs = unlist(r.str("inputs"));
      o.outputs = unlist(r.str("outputs"));
      if (o.outputs.empty()) r.fail("field 'outputs' is empty: a model has at least one output");
      if (o.inputs.size() > 1024 || m.image_columns_.size() > static_cast<std::size_t>(kMaxImages))
        r.fail("field 'inputs' or 'image_columns' lists too many columns");
      m.output_units_ = r.version() >= 2 ? unlist(r.str("output_units")) : std::vector<std::string>();
      m.output_units_.resize(o.outputs.size());
      if (!util::parse_int(r.str("fingerprint"), m.fingerprint_)) r.fail("field 'fingerprint' is not a whole number");
      o.unfamiliar_factor = r.number_in("unfamiliar_factor", 1e-12, 1e12);
      o.knot_margin = r.number_in("knot_margin", 0, 10);
      o.order = static_cast<int>(r.integer("order", 1, kMaxOrder));
      o.eigenspace.components = static_cast<int>(r.integer("components", 0, kMaxInputs));
      o.controller = controller_from_string(r.str("controller"));
      const Eigen::Index n = o.eigenspace.components, q = static_cast<Eigen::Index>(o.outputs.size());
      read_preprocessing(r, m);
      if (n > 0) read_eigenspace(r, m);
      const Eigen::Index inputs = n > 0 ? n : static_cast<Eigen::Index>(o.inputs.size());
      if (inputs < 1 || inputs > kMaxInputs) r.fail("the controller would have " + std::to_string(inputs) + " inputs (1..8)");
      read_controller(r, m, inputs, q);
      const Eigen::MatrixXd P = r.matrix<double>("training_projections", -1, inputs);
      m.train_Y_ = r.matrix<double>("training_outputs", P.rows(), q);
      m.train_P_ = P;
      if (n > 0) read_novelty(r, m, P.rows());
      m.training_report_ = r.text("training_report");
      read_summary(r, m, q);
      m.summary_.flat_components = m.flat_components();
      read_scenarios(r, m, name, depth);
    } catch (const OptionError& e) {
      r.fail(std::string("inconsistent content: ") + e.what());
    } catch (const ModelFileError&) {
      throw;
    } catch (const Error& e) {
      r.fail(std::string("inconsistent content: ") + e.what());
    }
    return m;
  }

 private:
  static void read_scenarios(const Reader& r, SkillModel& m, const std::string& name, int depth) {
    if (r.version() < 2) return;
    const int count = r.count("scenarios", depth == 0 ? 8 : 0);
    for (int i = 1; i <= count; ++i) {
      const std::string p = "scenario." + std::to_string(i);
      SkillModel::Scenario sc;
      sc.fraction = r.number_in(p + ".fraction", 1e-9, 1 - 1e-9);
      sc.half_width = r.vector<double>(p + ".half_width", static_cast<std::int64_t>(m.options_.outputs.size()));
      const auto bytes = r.matrix<std::uint8_t>(p + ".model", -1, 1);
      SkillModel sub = read(std::span<const std::uint8_t>(bytes.data(), static_cast<std::size_t>(bytes.size())),
                            name + " (scenario " + std::to_string(i) + ")", depth + 1);
      // the online call shares one Prediction between the scenarios: their shapes must agree
      if (sub.options_.outputs != m.options_.outputs || sub.image_columns_ != m.image_columns_ ||
          sub.options_.inputs != m.options_.inputs || sub.pre_.dim() != m.pre_.dim() ||
          sub.controller_->inputs() != m.controller_->inputs())
        r.fail("scenario " + std::to_string(i) + " does not share the model's outputs, inputs and shapes");
      sc.model = std::make_shared<const SkillModel>(std::move(sub));
      const Eigen::VectorXd extent = m.train_Y_.rows() > 0 ? m.train_Y_.cwiseAbs().colwise().maxCoeff().transpose().eval()
                                                           : Eigen::VectorXd::Zero(m.train_Y_.cols()).eval();  // (a file may hold no rows)
      sc.gate = SkillModel::scenario_gate(sc.half_width, extent);
      m.scenarios_.push_back(std::move(sc));
    }
  }

  static void read_preprocessing(const Reader& r, SkillModel& m) {
    auto& o = m.options_;
    PreprocessOptions po;
    po.c = static_cast<float>(r.number_in("preprocess.c", 1e-30, 1e30));
    po.balance = r.integer("preprocess.balance", 0, 1) != 0;
    po.images.clear();
    const int nshapes = r.count("preprocess.shapes", kMaxImages);
    std::vector<std::array<int, 3>> shapes;
    for (int i = 0; i < nshapes; ++i) {
      const auto f = util::split(r.str("preprocess.shape." + std::to_string(i)), ' ');
      std::array<int, 3> sh{};
      if (f.size() != 3 || !util::parse_int(f[0], sh[0]) || !util::parse_int(f[1], sh[1]) || !util::parse_int(f[2], sh[2]) ||
          sh[0] < 1 || sh[1] < 1 || sh[0] > kMaxImageSide || sh[1] > kMaxImageSide || (sh[2] != 1 && sh[2] != 3))
        r.fail("field 'preprocess.shape." + std::to_string(i) + "' is not 'W H C' with W, H in 1..65536 and C 1 or 3");
      shapes.push_back(sh);
    }
    const int nimages = r.count("preprocess.images", kMaxImages);
    for (int i = 0; i < nimages; ++i) {
      const std::string p = "preprocess.image." + std::to_string(i) + ".";
      ImageModality im;
      im.source = static_cast<int>(r.integer(p + "source", 0, nshapes - 1));
      const auto& sh = shapes[static_cast<std::size_t>(im.source)];
      if (r.str(p + "roi") != "-") {
        im.roi = Roi::parse(r.str(p + "roi"));
        if (!im.roi->inside(sh[0], sh[1]))
          r.fail("field '" + p + "roi' (" + im.roi->str() + ") is not inside the " + std::to_string(sh[0]) + "x" +
                 std::to_string(sh[1]) + " image");
      }
      im.colour = r.integer(p + "colour", 0, 1) != 0;
      if (r.has(p + "resize")) {
        const auto f = util::split(r.str(p + "resize"), 'x');
        if (f.size() != 2 || !util::parse_int(f[0], im.resize_width) || !util::parse_int(f[1], im.resize_height) ||
            im.resize_width < 1 || im.resize_height < 1 || im.resize_width > 4096 || im.resize_height > 4096)
          r.fail("field '" + p + "resize' is not 'WxH' with W, H in 1..4096");
      }
      im.filter = image_filter_from_string(r.str(p + "filter"));
      im.weight = static_cast<float>(r.number_in(p + "weight", 1e-30, 1e30));
      po.images.push_back(im);
    }
    po.numeric.weight = static_cast<float>(r.number_in("preprocess.numeric_weight", 1e-30, 1e30));
    const int numeric = r.count("preprocess.numeric", static_cast<int>(o.inputs.size()));
    for (int j = 0; j < numeric; ++j) po.numeric.indices.push_back(j);
    o.preprocess = po;
    if (o.eigenspace.components == 0) return;
    if (nimages == 0 && numeric == 0) r.fail("an eigenspace model needs an image or numeric modality");
    if (numeric != static_cast<int>(o.inputs.size())) r.fail("field 'preprocess.numeric' does not match 'inputs'");
    if (nshapes != static_cast<int>(m.image_columns_.size())) r.fail("field 'preprocess.shapes' does not match 'image_columns'");
    m.pre_ = Preprocessor::from_parts(po, shapes, r.vector<double>("numeric_mean", numeric),
                                      r.vector<double>("numeric_scale", numeric));
  }

  // The novelty tests; a version 2 file has the residual test alone, in the controller's eigenspace.
  static void read_novelty(const Reader& r, SkillModel& m, Eigen::Index k) {
    auto& nv = m.novelty_;
    nv.components = static_cast<int>(m.eigenspace_.components());
    if (r.version() < 3) {
      nv.residual_threshold = r.number_in("unfamiliar_threshold", 1e-300, 1e300);
      return;
    }
    nv.folds = static_cast<int>(r.integer("novelty.folds", 0, 100));
    if (r.has("novelty.check_frames"))
      nv.check_frames = static_cast<std::size_t>(r.integer("novelty.check_frames", 1, 1LL << 40));
    nv.residual_threshold = r.number_in("novelty.residual_threshold", 1e-300, 1e300);
    nv.distance_threshold = r.number_in("novelty.distance_threshold", 0, 1e300);
    nv.false_refusal = r.number_in("novelty.false_refusal", 0, 1);
    nv.projections = r.matrix<double>("novelty_projections", k, nv.components);
    m.novelty_rows_ = detail::distance_rows(nv.projections);
    nv.held_out = r.matrix<double>("novelty_held_out", k, 2);
    m.options_.novelty_components = nv.components;
    m.options_.novelty_folds = nv.folds;
    // written by v3 files since the fixed-point path; earlier v3 files project in float
    m.options_.projection = r.has("projection") ? projection_from_string(r.str("projection")) : Projection::float32;
    if (r.has("fit.projection_deviation")) {
      m.summary_.projection_deviation = r.number_in("fit.projection_deviation", -1, 1e300);
      m.summary_.projection_of_error = r.number_in("fit.projection_of_error", -1, 1e300);
      m.summary_.projection_novelty_shift = r.number_in("fit.projection_novelty_shift", -1, 1e300);
    }
    m.summary_.fixed_projection = m.options_.projection == Projection::fixed;
    if (m.options_.projection == Projection::fixed) {
      m.fixed_ = std::make_shared<const detail::QuantizedProjection>(m.eigenspace_, m.options_.eigenspace.components, m.pre_);
      if (m.fixed_->empty()) r.fail("field 'projection' is fixed, but the image modalities cannot be read as bytes");
    } else if (m.options_.projection != Projection::float32) {
      r.fail("field 'projection' must be fixed or float");
    }
  }

  static void read_eigenspace(const Reader& r, SkillModel& m) {
    const Eigen::Index dim = m.pre_.dim(), n_controller = m.options_.eigenspace.components;
    const Eigen::Index n = r.version() >= 3 ? r.integer("novelty.components", n_controller, kMaxComponents) : n_controller;
    EigenspaceSummary s;
    s.solver = r.str("eigenspace.solver");
    if (r.version() >= 2) {
      s.termination = termination_of(r, "eigenspace.termination");
      s.message = r.str("eigenspace.message");
      s.passes = static_cast<int>(r.integer("eigenspace.passes", 0, 1'000'000));
    }
    r.array<float>("eigenvectors", dim, n);  // the shapes first: nothing is allocated that the file does not hold
    r.array<float>("mean", dim, 1);
    Eigen::MatrixXf basis(dim, n + 1);  // [A | m], read straight into place
    util::prefault(basis.data(), static_cast<std::size_t>(basis.size()) * sizeof(float));
    r.copy_into<float>("eigenvectors", dim, n, basis.data());
    r.copy_into<float>("mean", dim, 1, basis.data() + dim * n);
    Eigen::VectorXf vals = r.vector<float>("eigenvalues", n);
    Eigen::VectorXd spectrum = r.has_array("spectrum") ? r.vector<double>("spectrum") : Eigen::VectorXd();
    if (spectrum.size() && spectrum.size() < n) r.fail("array 'spectrum' has fewer values than the eigenspace's components");
    m.eigenspace_ = Eigenspace::from_parts(std::move(basis), std::move(vals),
                                           r.number_in("eigenspace.total_variance", 0, 1e300), std::move(s),
                                           static_cast<Eigen::Index>(r.integer("eigenspace.samples", 2, 1LL << 40)),
                                           std::move(spectrum));
  }

  static void read_controller(const Reader& r, SkillModel& m, Eigen::Index inputs, Eigen::Index q) {
    switch (m.options_.controller) {
      case ControllerKind::bspline: {
        if (r.integer("bspline.inputs", 1, kMaxInputs) != inputs) r.fail("field 'bspline.inputs' does not match the components");
        std::vector<KnotVector> knots;
        std::uint64_t rules = 1;
        for (Eigen::Index j = 0; j < inputs; ++j) {
          const Eigen::VectorXd t = r.vector<double>("knots." + std::to_string(j));
          knots.emplace_back(static_cast<int>(r.integer("bspline.order." + std::to_string(j), 1, kMaxOrder)),
                             std::vector<double>(t.data(), t.data() + t.size()));
          if (__builtin_mul_overflow(rules, static_cast<std::uint64_t>(knots.back().count()), &rules))
            r.fail("the knot grid has too many rules");
        }
        // The control vertices must exist in the file before the grid is allocated.
        const auto& vr = r.array<double>("control_vertices", -1, q);
        if (static_cast<std::uint64_t>(vr.rows) != rules)
          r.fail("array 'control_vertices' has " + std::to_string(vr.rows) + " rows, the knot grid " +
                 std::to_string(rules) + " rules");
        m.controller_ = std::make_unique<BsplineSkillController>(
            BsplineController(std::move(knots), r.matrix<double>("control_vertices", vr.rows, q)));
        return;
      }
      case ControllerKind::knn: {
        const Eigen::MatrixXd P = r.matrix<double>("knn_points", -1, inputs);
        if (P.rows() < 1) r.fail("array 'knn_points' is empty");
        m.controller_ = std::make_unique<KnnController>(P, r.matrix<double>("knn_values", P.rows(), q),
                                                        static_cast<int>(r.integer("knn.neighbours", 1, KnnController::kMaxNeighbours)));
        return;
      }
      case ControllerKind::linear:
        m.controller_ = std::make_unique<LinearController>(
            r.matrix<double>("linear_weights", inputs + 1, q),
            Range{r.vector<double>("range_lo", inputs), r.vector<double>("range_hi", inputs)});
        return;
    }
  }

  static void read_summary(const Reader& r, SkillModel& m, Eigen::Index q) {
    auto& s = m.summary_;
    s.eigenspace = m.eigenspace_.summary();
    if (r.version() < 2) return;
    s.frames = static_cast<std::size_t>(r.integer("fit.frames", 0, 1LL << 40));
    s.controller.method = r.str("fit.method");
    s.controller.termination = termination_of(r, "fit.termination");
    s.controller.message = r.str("fit.message");
    (s.controller.method == "lsq" ? s.controller.cg_iterations : s.controller.epochs) =
        static_cast<int>(r.integer("fit.iterations", 0, 1LL << 30));
    s.controller.knots_moved = static_cast<int>(r.integer("fit.knots_moved", 0, 1LL << 30));
    s.validation_folds = static_cast<int>(r.integer("fit.validation_folds", 0, 100));
    s.training_rms = r.vector<double>("training_rms", q);
    if (r.has("fit.validation_frames"))
      s.validation_frames = static_cast<std::size_t>(r.integer("fit.validation_frames", 1, 1LL << 40));
    s.validation_rms = r.vector<double>("validation_rms", s.validation_folds || s.validation_frames ? q : 0);
  }
};

std::vector<std::uint8_t> serialise(const SkillModel& model) { return ModelFile::write(model); }
SkillModel deserialise(std::span<const std::uint8_t> bytes, const std::string& name) { return ModelFile::read(bytes, name); }

void SkillModel::check_save_target(const std::string& path) {
  util::check_writable_target<ModelFileError>(path, "model file");
  // an existing file is replaced only when it is a model: never the training data or an image
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NOFOLLOW | O_NONBLOCK);
  if (fd < 0) return;  // a new name
  char head[8] = {};
  const ssize_t got = ::read(fd, head, sizeof head);
  ::close(fd);
  if (got != 8 || std::memcmp(head, kMagic, 8) != 0)
    throw ModelFileError("model file '" + path + "': exists and is not an eigenskill model; remove it first or give another name");
}

void SkillModel::save(const std::string& path) const {
  if (!controller_) throw ModelFileError("model file '" + path + "': nothing to save (the model is not trained)");
  check_save_target(path);
  const auto bytes = serialise(*this);
  util::write_file_atomic<ModelFileError>(path, bytes.data(), bytes.size(), "model file");
}

SkillModel SkillModel::load(const std::string& path) {
  const util::MappedFile file = util::MappedFile::open<ModelFileError>(path, "model file", kMaxFileBytes);
  return deserialise(file.bytes(), path);
}

}  // namespace eigenskill
