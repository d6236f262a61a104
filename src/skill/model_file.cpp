// The model file (docs/model-format.md): magic, version, endianness tag, a text header of
// "key value" lines and array descriptors, a binary blob of little-endian arrays, CRC-32.
#include <bit>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <stdexcept>

#include "controllers.hpp"
#include "eigenskill/skill.hpp"

namespace eigenskill {
static_assert(std::endian::native == std::endian::little, "eigenskill model files assume a little-endian host");

namespace {
constexpr char kMagic[8] = {'E', 'S', 'K', 'M', 'O', 'D', 'E', 'L'};
constexpr std::uint32_t kVersion = 1;
constexpr std::uint32_t kEndianTag = 0x01020304;
constexpr std::size_t kPrefix = 8 + 4 + 4 + 8;  // magic, version, endian tag, header length

std::string num(double v) {
  char b[40];
  std::snprintf(b, sizeof b, "%.17g", v);
  return b;
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ",") + x;
  return s.empty() ? "-" : s;
}

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  if (s == "-") return out;
  std::string item;
  std::istringstream in(s);
  while (std::getline(in, item, ',')) out.push_back(item);
  return out;
}

class Writer {
 public:
  void kv(const std::string& k, const std::string& v) { header_ += k + " " + v + "\n"; }
  void kv(const std::string& k, double v) { kv(k, num(v)); }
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
  std::vector<std::uint8_t> bytes() const {
    std::vector<std::uint8_t> out(kMagic, kMagic + 8);
    auto put = [&](const void* p, std::size_t n) {
      const auto* b = static_cast<const std::uint8_t*>(p);
      out.insert(out.end(), b, b + n);
    };
    put(&kVersion, 4);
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
  Eigen::Index rows = 0, cols = 0;
  std::size_t offset = 0;
};

class Reader {
 public:
  Reader(const std::vector<std::uint8_t>& b, std::string name) : b_(b), name_(std::move(name)) {
    if (b.size() < kPrefix + 4) fail("truncated (" + std::to_string(b.size()) + " bytes)");
    if (std::memcmp(b.data(), kMagic, 8) != 0) fail("not an eigenskill model (wrong magic)");
    std::uint32_t version, tag;
    std::uint64_t hl;
    std::memcpy(&version, b.data() + 8, 4);
    std::memcpy(&tag, b.data() + 12, 4);
    std::memcpy(&hl, b.data() + 16, 8);
    if (tag != kEndianTag) fail("wrong byte order tag (written on a big-endian machine or corrupt)");
    if (version > kVersion)
      fail("format version " + std::to_string(version) + " is newer than this eigenskill reads (" +
           std::to_string(kVersion) + "); upgrade eigenskill");
    if (version == 0) fail("format version 0 is invalid (corrupt file)");
    if (hl > b.size() - kPrefix - 4) fail("truncated (header runs past the end)");
    std::uint32_t stored;
    std::memcpy(&stored, b.data() + b.size() - 4, 4);
    if (crc32(b.data(), b.size() - 4) != stored) fail("checksum mismatch: the file is corrupt or truncated");
    blob_ = kPrefix + hl;
    std::istringstream in(std::string(reinterpret_cast<const char*>(b.data() + kPrefix), hl));
    std::string line;
    while (std::getline(in, line)) {
      if (line.empty()) continue;
      const auto sp = line.find(' ');
      if (sp == std::string::npos) fail("bad header line '" + line + "'");
      const std::string key = line.substr(0, sp), value = line.substr(sp + 1);
      if (key == "array") {
        std::istringstream a(value);
        std::string nm;
        ArrayRef r;
        if (!(a >> nm >> r.dtype >> r.rows >> r.cols >> r.offset) || r.rows < 0 || r.cols < 0)
          fail("bad array line '" + line + "'");
        const std::size_t esize = r.dtype == "f64" ? 8 : r.dtype == "f32" ? 4 : 1;
        if (blob_ + r.offset + static_cast<std::size_t>(r.rows * r.cols) * esize > b.size() - 4)
          fail("array '" + nm + "' runs past the end of the file");
        arrays_[nm] = r;
      } else {
        kv_[key] = value;
      }
    }
  }
  [[noreturn]] void fail(const std::string& why) const { throw std::runtime_error("model file '" + name_ + "': " + why); }
  bool has(const std::string& k) const { return kv_.count(k) != 0; }
  const std::string& str(const std::string& k) const {
    const auto it = kv_.find(k);
    if (it == kv_.end()) fail("missing field '" + k + "'");
    return it->second;
  }
  double number(const std::string& k) const {
    try {
      std::size_t used = 0;
      const double v = std::stod(str(k), &used);
      return v;
    } catch (const std::logic_error&) {
      fail("field '" + k + "' is not a number");
    }
  }
  int integer(const std::string& k) const { return static_cast<int>(number(k)); }
  template <typename T>
  Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic> matrix(const std::string& nm) const {
    const auto it = arrays_.find(nm);
    if (it == arrays_.end()) fail("missing array '" + nm + "'");
    const auto& r = it->second;
    const char* want = std::is_same_v<T, double> ? "f64" : std::is_same_v<T, float> ? "f32" : "u8";
    if (r.dtype != want) fail("array '" + nm + "' has type " + r.dtype + ", expected " + want);
    Eigen::Matrix<T, Eigen::Dynamic, Eigen::Dynamic> m(r.rows, r.cols);
    if (m.size() > 0) std::memcpy(m.data(), b_.data() + blob_ + r.offset, static_cast<std::size_t>(m.size()) * sizeof(T));
    return m;
  }

 private:
  const std::vector<std::uint8_t>& b_;
  std::string name_;
  std::size_t blob_ = 0;
  std::map<std::string, std::string> kv_;
  std::map<std::string, ArrayRef> arrays_;
};
}  // namespace

std::uint32_t crc32(const std::uint8_t* data, std::size_t size) {
  static const auto table = [] {
    std::array<std::uint32_t, 256> t{};
    for (std::uint32_t i = 0; i < 256; ++i) {
      std::uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = c & 1 ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  std::uint32_t c = 0xFFFFFFFFu;
  for (std::size_t i = 0; i < size; ++i) c = table[(c ^ data[i]) & 0xFF] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

class ModelFile {
 public:
  static std::vector<std::uint8_t> write(const SkillModel& m) {
    Writer w;
    const auto& o = m.options_;
    w.kv("format", "eigenskill-model");
    w.kv("image_columns", join(m.image_columns_));
    w.kv("inputs", join(o.inputs));
    w.kv("outputs", join(o.outputs));
    w.kv("fingerprint", std::to_string(m.fingerprint_));
    w.kv("unfamiliar_threshold", m.unfamiliar_threshold_);
    w.kv("unfamiliar_factor", o.unfamiliar_factor);
    w.kv("knot_margin", o.knot_margin);
    w.kv("order", o.order);
    w.kv("components", o.eigenspace.components);
    w.kv("controller", to_string(o.controller));
    // preprocessing (§3.1, Fig. 13)
    const auto& po = m.pre_.options();
    w.kv("preprocess.c", po.c);
    w.kv("preprocess.balance", po.balance ? 1 : 0);
    w.kv("preprocess.images", static_cast<double>(po.images.size()));
    for (std::size_t i = 0; i < po.images.size(); ++i) {
      const auto& im = po.images[i];
      const std::string p = "preprocess.image." + std::to_string(i) + ".";
      w.kv(p + "source", im.source);
      w.kv(p + "roi", im.roi ? im.roi->str() : "-");
      w.kv(p + "colour", im.colour ? 1 : 0);
      w.kv(p + "filter", to_string(im.filter));
      w.kv(p + "weight", im.weight);
    }
    w.kv("preprocess.numeric_weight", po.numeric.weight);
    w.kv("preprocess.numeric", static_cast<double>(po.numeric.indices.size()));
    w.kv("preprocess.shapes", static_cast<double>(m.pre_.input_shapes().size()));
    for (std::size_t i = 0; i < m.pre_.input_shapes().size(); ++i) {
      const auto& s = m.pre_.input_shapes()[i];
      w.kv("preprocess.shape." + std::to_string(i), std::to_string(s[0]) + " " + std::to_string(s[1]) + " " + std::to_string(s[2]));
    }
    w.matrix("numeric_mean", m.pre_.numeric_mean());
    w.matrix("numeric_scale", m.pre_.numeric_scale());
    // eigenspace (§2.2)
    const auto& e = m.eigenspace_;
    w.kv("eigenspace.solver", e.solver().empty() ? "-" : e.solver());
    w.kv("eigenspace.samples", static_cast<double>(e.samples()));
    w.kv("eigenspace.total_variance", e.total_variance());
    w.matrix("mean", e.mean());
    w.matrix("eigenvectors", e.eigenvectors());
    w.matrix("eigenvalues", e.eigenvalues());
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
    w.matrix("training_projections", m.train_P_);
    w.matrix("training_outputs", m.train_Y_);
    w.matrix("training_residuals", m.train_residuals_);
    w.array("training_report", reinterpret_cast<const std::uint8_t*>(m.training_report_.data()),
            static_cast<Eigen::Index>(m.training_report_.size()), 1);
    return w.bytes();
  }

  static SkillModel read(const std::vector<std::uint8_t>& bytes, const std::string& name) {
    Reader r(bytes, name);
    if (r.str("format") != "eigenskill-model") r.fail("not an eigenskill model");
    SkillModel m;
    auto& o = m.options_;
    try {
      m.image_columns_ = split_list(r.str("image_columns"));
      o.inputs = split_list(r.str("inputs"));
      o.outputs = split_list(r.str("outputs"));
      m.fingerprint_ = std::stoull(r.str("fingerprint"));
      m.unfamiliar_threshold_ = r.number("unfamiliar_threshold");
      o.unfamiliar_factor = r.number("unfamiliar_factor");
      o.knot_margin = r.number("knot_margin");
      o.order = r.integer("order");
      o.eigenspace.components = r.integer("components");
      o.controller = controller_from_string(r.str("controller"));
      PreprocessOptions po;
      po.c = static_cast<float>(r.number("preprocess.c"));
      po.balance = r.integer("preprocess.balance") != 0;
      po.images.clear();
      for (int i = 0; i < r.integer("preprocess.images"); ++i) {
        const std::string p = "preprocess.image." + std::to_string(i) + ".";
        ImageModality im;
        im.source = r.integer(p + "source");
        if (r.str(p + "roi") != "-") im.roi = Roi::parse(r.str(p + "roi"));
        im.colour = r.integer(p + "colour") != 0;
        im.filter = image_filter_from_string(r.str(p + "filter"));
        im.weight = static_cast<float>(r.number(p + "weight"));
        po.images.push_back(im);
      }
      po.numeric.weight = static_cast<float>(r.number("preprocess.numeric_weight"));
      for (int j = 0; j < r.integer("preprocess.numeric"); ++j) po.numeric.indices.push_back(j);
      std::vector<std::array<int, 3>> shapes;
      for (int i = 0; i < r.integer("preprocess.shapes"); ++i) {
        std::istringstream s(r.str("preprocess.shape." + std::to_string(i)));
        std::array<int, 3> sh{};
        if (!(s >> sh[0] >> sh[1] >> sh[2]) || sh[0] <= 0 || sh[1] <= 0 || sh[2] <= 0) r.fail("bad image shape");
        shapes.push_back(sh);
      }
      o.preprocess = po;
      if (o.eigenspace.components > 0) {
        m.pre_ = Preprocessor::from_parts(po, shapes, r.matrix<double>("numeric_mean").col(0),
                                          r.matrix<double>("numeric_scale").col(0));
        Eigen::VectorXf mean = r.matrix<float>("mean").col(0);
        Eigen::MatrixXf vecs = r.matrix<float>("eigenvectors");
        Eigen::VectorXf vals = r.matrix<float>("eigenvalues").col(0);
        if (mean.size() != m.pre_.dim()) r.fail("eigenspace dimension does not match the preprocessing");
        m.eigenspace_ = Eigenspace::from_parts(std::move(mean), std::move(vecs), std::move(vals),
                                               r.number("eigenspace.total_variance"), r.str("eigenspace.solver"),
                                               static_cast<Eigen::Index>(r.number("eigenspace.samples")));
      }
      switch (o.controller) {
        case ControllerKind::bspline: {
          std::vector<KnotVector> knots;
          for (int j = 0; j < r.integer("bspline.inputs"); ++j) {
            const Eigen::MatrixXd t = r.matrix<double>("knots." + std::to_string(j));
            knots.emplace_back(r.integer("bspline.order." + std::to_string(j)),
                               std::vector<double>(t.data(), t.data() + t.size()));
          }
          const Eigen::MatrixXd V = r.matrix<double>("control_vertices");
          BsplineController c(std::move(knots), static_cast<int>(V.cols()));
          if (V.rows() != c.rules()) r.fail("control vertices do not match the knot grid");
          c.control_vertices() = V;
          m.controller_ = std::make_unique<BsplineSkillController>(std::move(c));
          break;
        }
        case ControllerKind::knn:
          m.controller_ = std::make_unique<KnnController>(r.matrix<double>("knn_points"), r.matrix<double>("knn_values"),
                                                          r.integer("knn.neighbours"));
          break;
        case ControllerKind::linear:
          m.controller_ = std::make_unique<LinearController>(
              r.matrix<double>("linear_weights"),
              Range{r.matrix<double>("range_lo").col(0), r.matrix<double>("range_hi").col(0)});
          break;
      }
      if (m.controller_->outputs() != static_cast<int>(o.outputs.size())) r.fail("controller outputs do not match");
      if (o.eigenspace.components > 0 && m.controller_->inputs() != m.eigenspace_.components())
        r.fail("controller inputs do not match the eigenspace");
      m.train_P_ = r.matrix<double>("training_projections");
      m.train_Y_ = r.matrix<double>("training_outputs");
      m.train_residuals_ = r.matrix<double>("training_residuals").col(0);
      const auto rep = r.matrix<std::uint8_t>("training_report");
      m.training_report_.assign(reinterpret_cast<const char*>(rep.data()), static_cast<std::size_t>(rep.size()));
    } catch (const std::invalid_argument& e) {
      r.fail(std::string("inconsistent content: ") + e.what());
    }
    return m;
  }
};

std::vector<std::uint8_t> serialise(const SkillModel& model) { return ModelFile::write(model); }
SkillModel deserialise(const std::vector<std::uint8_t>& bytes, const std::string& name) {
  return ModelFile::read(bytes, name);
}

void SkillModel::save(const std::string& path) const {
  if (!controller_) throw std::runtime_error("model: nothing to save (not trained)");
  const auto bytes = serialise(*this);
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw std::runtime_error("model file '" + path + "': cannot write (check the folder exists and is writable)");
    out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
    out.flush();
    if (!out) {
      std::filesystem::remove(tmp);
      throw std::runtime_error("model file '" + path + "': write failed (disk full?)");
    }
  }
  std::filesystem::rename(tmp, path);
}

SkillModel SkillModel::load(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error("model file '" + path + "': cannot open");
  std::vector<std::uint8_t> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  return deserialise(bytes, path);
}

}  // namespace eigenskill
