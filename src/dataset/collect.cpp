// The offline phase on any Cell (§4.2, §7): designs of displacements and the resumable recording.
#include "eigenskill/collect.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <random>

#include "../util/files.hpp"
#include "../util/names.hpp"
#include "../util/text.hpp"
#include "eigenskill/dataset.hpp"
#include "eigenskill/preprocess.hpp"
#include "rows.hpp"

namespace eigenskill {
namespace fs = std::filesystem;

namespace {
struct AxisName {
  const char *name, *output, *unit;
};
constexpr AxisName kAxes[] = {{"x", "dx", "mm"},         {"y", "dy", "mm"},          {"z", "dz", "mm"},
                              {"roll", "droll", "deg"}, {"pitch", "dpitch", "deg"}, {"theta", "dth", "deg"}};

constexpr std::pair<DesignKind, std::string_view> kDesignNames[] = {
    {DesignKind::automatic, "auto"}, {DesignKind::grid, "grid"}, {DesignKind::random, "random"}, {DesignKind::sobol, "sobol"}};

constexpr std::size_t kMaxPoses = 10'000'000;

std::optional<OptionError> check_counts(const std::vector<int>& counts, std::size_t axes, const std::string& field) {
  if (counts.size() != axes)
    return OptionError(field, std::to_string(counts.size()) + " counts; give one per axis (" + std::to_string(axes) + ")");
  std::size_t n = 1;
  for (int g : counts) {
    if (g < 2 || g > 1000) return OptionError(field, "every count must be in 2..1000");
    n *= static_cast<std::size_t>(g);
    if (n > kMaxPoses) return OptionError(field, "more than 10,000,000 poses");
  }
  return std::nullopt;
}

// §4.2: a regular grid over ±r, the last axis varying fastest.
void add_grid(std::vector<Eigen::VectorXd>& poses, const std::vector<int>& grid, const Eigen::VectorXd& r) {
  const auto axes = r.size();
  std::size_t total = 1;
  for (int g : grid) total *= static_cast<std::size_t>(g);
  for (std::size_t i = 0; i < total; ++i) {
    Eigen::VectorXd d(axes);
    std::size_t rest = i;
    for (Eigen::Index a = axes - 1; a >= 0; --a) {
      const int g = grid[static_cast<std::size_t>(a)];
      d[a] = -r[a] + 2 * r[a] * static_cast<double>(rest % static_cast<std::size_t>(g)) / (g - 1);
      rest /= static_cast<std::size_t>(g);
    }
    poses.push_back(d);
  }
}

std::string numbers(const Eigen::VectorXd& v) {
  std::vector<std::string> items;
  char b[40];
  for (Eigen::Index i = 0; i < v.size(); ++i)  // the shortest text that reads back to the same double
    items.emplace_back(b, static_cast<std::size_t>(std::to_chars(b, b + sizeof b, v[i]).ptr - b));
  return util::join(items);
}

std::string ints(const std::vector<int>& v) {
  std::vector<std::string> items;
  for (int x : v) items.push_back(std::to_string(x));
  return util::join(items);
}

double rms_difference(const Image8& a, const Image8& b) {
  if (a.width != b.width || a.height != b.height || a.channels != b.channels || a.pixels.empty()) return INFINITY;
  double s = 0;
  for (std::size_t i = 0; i < a.pixels.size(); ++i) {
    const double d = static_cast<double>(a.pixels[i]) - b.pixels[i];
    s += d * d;
  }
  return std::sqrt(s / static_cast<double>(a.pixels.size()));
}

// labels.csv opened for appending: each frame's line is written whole and synced before the next move.
class FrameLog {
 public:
  explicit FrameLog(const std::string& path) : path_(path) {
    fd_ = ::open(path.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC | O_NOFOLLOW);
    if (fd_ < 0) throw DatasetError("dataset labels '" + path + "': cannot open to append (" + std::strerror(errno) + ")");
  }
  ~FrameLog() { ::close(fd_); }
  FrameLog(const FrameLog&) = delete;
  FrameLog& operator=(const FrameLog&) = delete;
  void append(const std::string& line) const {
    for (std::size_t done = 0; done < line.size();) {
      const ssize_t w = ::write(fd_, line.data() + done, line.size() - done);
      if (w < 0 && errno == EINTR) continue;
      if (w <= 0) throw DatasetError("dataset labels '" + path_ + "': write failed (" + std::strerror(errno) + "; disk full?)");
      done += static_cast<std::size_t>(w);
    }
    if (::fsync(fd_) != 0) throw DatasetError("dataset labels '" + path_ + "': cannot sync (" + std::strerror(errno) + ")");
  }

 private:
  std::string path_;
  int fd_ = -1;
};

// The frames an interrupted collection left: complete lines only (a line cut by a power loss is
// dropped from the file), each checked against the design, so a resume neither repeats nor skips one.
std::size_t frames_on_disk(const std::string& csv, const std::string& header, const std::vector<Eigen::VectorXd>& poses,
                           const CollectPlan& plan) {
  const auto bytes = util::read_file<DatasetError>(csv, "dataset labels", std::uint64_t{1} << 30);
  std::string text(bytes.begin(), bytes.end());
  if (text.compare(0, header.size(), header) != 0)
    throw DatasetError("dataset '" + csv + "' was not collected with this design and these columns (its header lines "
                       "differ); resume with the options it was started with, or collect into a new folder");
  const std::size_t complete = text.rfind('\n') + 1;  // the header ends in '\n'
  if (complete < text.size()) {
    if (::truncate(csv.c_str(), static_cast<off_t>(complete)) != 0)
      throw DatasetError("dataset labels '" + csv + "': cannot drop the unfinished last line (" + std::strerror(errno) + ")");
    text.resize(complete);
  }
  if (text.size() == header.size()) return 0;  // stopped before its first frame
  const Dataset d = Dataset::parse_csv(text, csv, fs::path(csv).parent_path().string());
  if (d.size() > poses.size())
    throw DatasetError("dataset '" + csv + "' holds " + std::to_string(d.size()) + " frames, the design " +
                       std::to_string(poses.size()));
  const Eigen::MatrixXd labels = d.numeric(plan.outputs);
  for (std::size_t i = 0; i < d.size(); ++i) {
    if (labels.row(static_cast<Eigen::Index>(i)).transpose() != -poses[i])
      throw DatasetError("dataset '" + csv + "': frame " + std::to_string(i) + "'s label is not the design's pose " +
                         std::to_string(i) + " (an edited or foreign labels.csv)");
    for (std::size_t c = 0; c < plan.image_columns.size(); ++c)
      if (!fs::is_regular_file(d.image_path(i, c)))
        throw DatasetError("dataset '" + csv + "': frame " + std::to_string(i) + "'s image '" + d.image_path(i, c) +
                           "' is missing");
  }
  return d.size();
}
}  // namespace

std::vector<PoseAxis> pose_axes(const std::vector<std::string>& names, const std::string& field) {
  std::vector<PoseAxis> out;
  int seen = 0;
  for (const auto& n : names) {
    int k = -1;
    for (int i = 0; i < 6; ++i)
      if (n == kAxes[i].name || (n == "yaw" && i == 5)) k = i;
    if (k < 0) throw OptionError(field, "'" + n + "' is not an axis (x, y, z, roll, pitch, theta)");
    if (seen & (1 << k)) throw OptionError(field, "'" + n + "' is given twice");
    seen |= 1 << k;
    out.push_back({kAxes[k].name, kAxes[k].output, kAxes[k].unit, k});
  }
  return out;
}

std::string to_string(DesignKind k) { return util::name_of(kDesignNames, k); }
DesignKind design_kind_from_string(const std::string& s) { return util::parse_name(kDesignNames, s, "Design.kind"); }

std::optional<OptionError> Design::check(std::size_t axes) const {
  if (axes == 0) return OptionError("Design.grid", "no axes to move along");
  if (!grid.empty()) {
    if (kind == DesignKind::random || kind == DesignKind::sobol)
      return OptionError("Design.grid", "a " + to_string(kind) + " design takes --samples, not grid counts");
    if (auto bad = check_counts(grid, axes, "Design.grid")) return bad;
  }
  for (const auto& m : more_grids) {
    if (m.samples < 0 || m.samples > static_cast<int>(kMaxPoses)) return OptionError("Design.grid", "a set's samples must be in 0..10000000");
    if (m.samples == 0)
      if (auto bad = check_counts(m.counts, axes, "Design.grid")) return bad;
    if (m.scale.size() != 1 && m.scale.size() != axes)
      return OptionError("Design.grid", "a grid's range scale is one number or one per axis (" + std::to_string(axes) + ")");
    for (const double s : m.scale)
      if (!(s > 0) || !std::isfinite(s)) return OptionError("Design.grid", "a grid's range scale must be > 0");
  }
  if (samples < 0 || samples > static_cast<int>(kMaxPoses)) return OptionError("Design.samples", "must be in 0..10000000");
  if ((kind == DesignKind::random || kind == DesignKind::sobol) && samples == 0)
    return OptionError("Design.samples", "a " + to_string(kind) + " design needs the number of poses (--samples N)");
  if (kind == DesignKind::sobol && axes > 12) return OptionError("Design.kind", "a Sobol design has at most 12 axes");
  if (!(range_scale > 0) || !std::isfinite(range_scale)) return OptionError("Design.range_scale", "must be > 0");
  if (check_frames < -1 || check_frames > 100'000)
    return OptionError("Design.check_frames", "must be -1 (automatic), 0 (none) or up to 100000");
  return std::nullopt;
}

namespace {
// 5% of `poses` as a power of two (a Sobol set's balanced sizes) in least..256; none below 100 poses
std::size_t five_percent(std::size_t poses, std::size_t least) {
  if (poses < 100) return 0;
  std::size_t n = least;
  while (n < 256 && n * 20 < poses) n *= 2;
  return n;
}
std::size_t grid_poses(const std::vector<int>& counts) {
  std::size_t n = 1;
  for (int c : counts) n *= static_cast<std::size_t>(c);
  return n;
}
bool grid_design(const Design& d) { return d.kind == DesignKind::grid || (d.kind == DesignKind::automatic && d.samples == 0); }

// The check frames' design: Sobol sets, of seeds no design of the user shares — over the whole box,
// and over each more grid's box. Their even spread states an RMS more steadily than random poses:
// on the 4-axis grasp cell 6 Sobol sets of 128 gave 0.91-1.10x the dx RMS of 800 random poses;
// random sets of 120 spread 0.87-1.13x (10th-90th percentile), and one drawn came out at 0.78x.
Design check_design(const Design& d, std::size_t design_poses) {
  Design c;
  c.kind = DesignKind::sobol;
  c.seed = d.seed ^ 0x636865636b5eedULL;  // "check", seed
  c.range_scale = d.range_scale;
  c.check_frames = 0;
  if (d.check_frames >= 0 || !grid_design(d)) {
    c.samples = d.check_frames > 0 ? d.check_frames : 0;
    return c;
  }
  std::size_t more = 0;
  for (const auto& m : d.more_grids) {
    const std::size_t n = five_percent(grid_poses(m.counts), 32);
    more += grid_poses(m.counts);
    if (n) c.more_grids.push_back({{}, m.scale, static_cast<int>(n)});
  }
  c.samples = static_cast<int>(five_percent(design_poses - std::min(more, design_poses), 64));
  if (c.samples == 0) c.more_grids.clear();  // a design too small for a check set
  return c;
}
}  // namespace

std::size_t Design::check_count(std::size_t design_poses) const {
  const Design c = check_design(*this, design_poses);
  std::size_t n = static_cast<std::size_t>(c.samples);
  for (const auto& m : c.more_grids) n += static_cast<std::size_t>(m.samples);
  return n;
}

std::vector<Eigen::VectorXd> Design::check_poses(const Eigen::VectorXd& range, std::size_t design_poses) const {
  const Design c = check_design(*this, design_poses);
  return c.samples ? c.poses(range) : std::vector<Eigen::VectorXd>{};
}

Eigen::MatrixXd sobol_points(std::size_t n, std::size_t dims, std::uint64_t seed) {
  // Joe & Kuo (2008), new-joe-kuo-6.21201, dimensions 2..12: degree s, coefficients a, initial m.
  struct Primitive {
    int s, a, m[5];
  };
  constexpr Primitive kP[] = {{1, 0, {1}},          {2, 1, {1, 3}},        {3, 1, {1, 3, 1}},      {3, 2, {1, 1, 1}},
                              {4, 1, {1, 1, 3, 3}}, {4, 4, {1, 3, 5, 13}}, {5, 2, {1, 1, 5, 5, 17}}, {5, 4, {1, 1, 5, 5, 5}},
                              {5, 7, {1, 1, 7, 11, 19}}, {5, 11, {1, 1, 5, 1, 1}}, {5, 13, {1, 1, 1, 3, 11}}};
  if (dims > 12) throw OptionError("Design.kind", "a Sobol design has at most 12 axes");
  std::vector<std::array<std::uint32_t, 32>> v(dims);
  for (std::size_t d = 0; d < dims; ++d) {
    auto& V = v[d];
    if (d == 0) {
      for (int k = 0; k < 32; ++k) V[static_cast<std::size_t>(k)] = 1u << (31 - k);
      continue;
    }
    const auto& p = kP[d - 1];
    for (int k = 0; k < p.s; ++k) V[static_cast<std::size_t>(k)] = static_cast<std::uint32_t>(p.m[k]) << (31 - k);
    for (int k = p.s; k < 32; ++k) {
      std::uint32_t x = V[static_cast<std::size_t>(k - p.s)] ^ (V[static_cast<std::size_t>(k - p.s)] >> p.s);
      for (int l = 1; l < p.s; ++l)
        if ((p.a >> (p.s - 1 - l)) & 1) x ^= V[static_cast<std::size_t>(k - l)];
      V[static_cast<std::size_t>(k)] = x;
    }
  }
  // A random digital shift (XOR) from the seed keeps every net property of the sequence.
  std::vector<std::uint32_t> shift(dims, 0), x(dims, 0);
  if (seed != 0) {
    std::mt19937_64 rng(seed);
    for (auto& s : shift) s = static_cast<std::uint32_t>(rng() >> 32);
  }
  Eigen::MatrixXd out(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(dims));
  for (std::size_t i = 0; i < n; ++i) {
    if (i > 0) {  // Gray-code order: flip the direction number of the lowest zero bit of i − 1
      int c = 0;
      for (std::size_t j = i - 1; j & 1; j >>= 1) ++c;
      for (std::size_t d = 0; d < dims; ++d) x[d] ^= v[d][static_cast<std::size_t>(std::min(c, 31))];
    }
    for (std::size_t d = 0; d < dims; ++d)
      out(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(d)) = std::ldexp(static_cast<double>(x[d] ^ shift[d]), -32);
  }
  return out;
}

std::vector<Eigen::VectorXd> Design::poses(const Eigen::VectorXd& range, const std::vector<int>& default_grid) const {
  const auto axes = static_cast<std::size_t>(range.size());
  if (auto bad = check(axes)) throw *bad;
  const Eigen::VectorXd r = range * range_scale;
  std::vector<Eigen::VectorXd> poses;
  const DesignKind k = kind == DesignKind::automatic ? (samples > 0 ? DesignKind::random : DesignKind::grid) : kind;
  if (k == DesignKind::random) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> u(-1, 1);
    for (int i = 0; i < samples; ++i) {
      Eigen::VectorXd d(range.size());
      for (Eigen::Index a = 0; a < range.size(); ++a) d[a] = r[a] * u(rng);
      poses.push_back(d);
    }
  } else if (k == DesignKind::sobol) {
    const Eigen::MatrixXd u = sobol_points(static_cast<std::size_t>(samples), axes, seed);
    for (Eigen::Index i = 0; i < u.rows(); ++i) poses.push_back((r.array() * (2 * u.row(i).transpose().array() - 1)).matrix());
  } else {
    std::vector<int> g = grid.empty() ? default_grid : grid;
    if (grid.empty() && samples > 0)  // about `samples` poses: the same count on every axis
      g.assign(axes, std::max(2, static_cast<int>(std::lround(std::pow(samples, 1.0 / static_cast<double>(axes))))));
    if (auto bad = check_counts(g, axes, "Design.grid")) throw *bad;
    add_grid(poses, g, r);
  }
  for (std::size_t g = 0; g < more_grids.size(); ++g) {
    const auto& m = more_grids[g];
    const Eigen::VectorXd box = m.scale.size() == 1 ? (range * m.scale[0]).eval()
                                                    : range.cwiseProduct(Eigen::Map<const Eigen::VectorXd>(m.scale.data(), range.size()));
    if (m.samples == 0) {
      add_grid(poses, m.counts, box);
      continue;
    }
    const Eigen::MatrixXd u = sobol_points(static_cast<std::size_t>(m.samples), axes, seed + 0x9e3779b97f4a7c15ULL * (g + 1));
    for (Eigen::Index i = 0; i < u.rows(); ++i) poses.push_back((box.array() * (2 * u.row(i).transpose().array() - 1)).matrix());
  }
  if (poses.size() > kMaxPoses) throw OptionError("Design.grid", "more than 10,000,000 poses");
  // a range and a scale each finite can still overflow together: no pose may be a move to infinity
  for (const auto& p : poses)
    if (!p.allFinite())
      throw OptionError("Design.range_scale", "the range × its scale is not finite (overflow); give a smaller range");
  return poses;
}

std::string Design::str() const {
  std::string s = to_string(kind);
  if (!grid.empty()) s += " grid=" + ints(grid);
  if (samples > 0) s += " samples=" + std::to_string(samples);
  if (kind != DesignKind::grid && !(kind == DesignKind::automatic && samples == 0)) s += " seed=" + std::to_string(seed);
  if (range_scale != 1) s += " range_scale=" + numbers(Eigen::VectorXd::Constant(1, range_scale));
  for (const auto& m : more_grids)
    s += " more=" + (m.samples ? "sobol" + std::to_string(m.samples) : ints(m.counts)) + "@" + numbers(Eigen::Map<const Eigen::VectorXd>(m.scale.data(), static_cast<Eigen::Index>(m.scale.size())));
  return s;
}

std::optional<OptionError> CollectPlan::check() const {
  if (outputs.empty()) return OptionError("CollectPlan.outputs", "no output columns (the axes to move along)");
  if (units.size() != outputs.size() || range.size() != static_cast<Eigen::Index>(outputs.size()))
    return OptionError("CollectPlan.range", "give one range and one unit per axis (" + std::to_string(outputs.size()) + ")");
  for (Eigen::Index i = 0; i < range.size(); ++i)
    if (!(range[i] > 0) || !std::isfinite(range[i])) return OptionError("CollectPlan.range", "every range must be > 0");
  if (image_columns.empty() && inputs.empty())
    return OptionError("CollectPlan.image_columns", "nothing to record (no image and no numeric input)");
  if (overwrite && resume) return OptionError("CollectPlan.resume", "resume and overwrite exclude each other");
  return design.check(outputs.size());
}

CollectReport collect(Cell& cell, const CollectPlan& plan, const std::string& folder,
                      const std::function<void(std::size_t, std::size_t)>& progress, const std::function<bool()>& stop) {
  if (auto bad = plan.check()) throw *bad;
  const auto poses = plan.design.poses(plan.range, plan.default_grid);
  const std::size_t checks = plan.design.check_count(poses.size()), total = poses.size() + checks;
  std::vector<std::string> columns = plan.outputs;
  columns.insert(columns.end(), plan.inputs.begin(), plan.inputs.end());
  std::map<std::string, std::string> units = plan.input_units;
  for (std::size_t a = 0; a < plan.outputs.size(); ++a) units[plan.outputs[a]] = plan.units[a];
  std::vector<std::string> comments = {"collect: " + plan.design.str() + " range=" + numbers(plan.range) +
                                       " poses=" + std::to_string(poses.size())};
  // Sobol sets near the goal (the check frames'): the rows of each set, so that a model states its
  // whole-range figures on the first (Dataset::sets)
  if (std::any_of(plan.design.more_grids.begin(), plan.design.more_grids.end(), [](const auto& g) { return g.samples > 0; })) {
    std::size_t main = poses.size();
    std::string sets;
    for (const auto& g : plan.design.more_grids) {
      const std::size_t n = g.samples > 0 ? static_cast<std::size_t>(g.samples) : grid_poses(g.counts);
      main -= n, sets += "," + std::to_string(n);
    }
    comments.push_back("sets: " + std::to_string(main) + sets);
  }
  const std::string header = detail::labels_header(plan.image_columns, columns, plan.outputs, units, comments);
  const std::string csv = (fs::path(folder) / "labels.csv").string();
  std::error_code ec;
  const bool exists = fs::exists(csv, ec);
  CollectReport report;
  if (plan.resume && !exists)
    throw DatasetError("dataset '" + folder + "': nothing to resume (no labels.csv); start without --resume");
  if (!plan.resume && exists && !plan.overwrite)
    throw DatasetError("dataset '" + folder + "' already holds a dataset (labels.csv): continue an interrupted collection "
                       "with --resume, replace it with --overwrite, or give a new folder");
  if (plan.resume) {
    report.resumed_from = frames_on_disk(csv, header, poses, plan);
  } else {
    fs::create_directories(folder, ec);
    if (ec) throw DatasetError("dataset '" + folder + "': cannot create folder (" + ec.message() + ")");
    util::write_file_atomic<DatasetError>(csv, header.data(), header.size(), "dataset labels");
  }
  const FrameLog log(csv);
  const auto axes = static_cast<Eigen::Index>(plan.outputs.size());
  Eigen::VectorXd at = Eigen::VectorXd::Zero(axes);  // the commanded pose: the design's, exactly
  std::size_t i = report.resumed_from;
  // The frame's images and values as the plan records them, or a DatasetError naming frame `what`.
  const auto checked = [&](const Frame& f, const std::string& what, const Frame* goal) {
    if (f.status != PatternStatus::ok) throw DatasetError(what + ": " + to_string(f.status));
    if (f.images.size() != plan.image_columns.size() || f.values.size() != plan.inputs.size())
      throw DatasetError(what + " has " + std::to_string(f.images.size()) + " image(s) and " + std::to_string(f.values.size()) +
                         " value(s); the collection records " + std::to_string(plan.image_columns.size()) + " and " +
                         std::to_string(plan.inputs.size()));
    for (std::size_t c = 0; c < f.images.size(); ++c) {
      const auto& a = f.images[c];
      if (a.empty()) throw DatasetError(what + ": image " + std::to_string(c) + " is empty");
      if (goal && (a.width != goal->images[c].width || a.height != goal->images[c].height || a.channels != goal->images[c].channels))
        throw DatasetError(what + ": image " + std::to_string(c) + " is " + std::to_string(a.width) + "x" +
                           std::to_string(a.height) + "x" + std::to_string(a.channels) + ", the goal frame's was " +
                           std::to_string(goal->images[c].width) + "x" + std::to_string(goal->images[c].height) + "x" +
                           std::to_string(goal->images[c].channels) + " (every frame of a dataset has one size)");
    }
    for (double v : f.values)
      if (!std::isfinite(v)) throw DatasetError(what + ": a sensor value is NaN or Inf");
  };
  const auto where = [&](const Eigen::VectorXd& p) {
    std::vector<std::string> items;
    char b[64];
    for (Eigen::Index a = 0; a < axes; ++a)
      std::snprintf(b, sizeof b, "%s %+.3f %s", plan.outputs[static_cast<std::size_t>(a)].substr(1).c_str(), p[a],
                    plan.units[static_cast<std::size_t>(a)].c_str()),
          items.push_back(b);
    return util::join(items, ", ");
  };
  Frame goal;
  bool moving = false;
  try {
    goal = cell.sense();
    checked(goal, "the goal frame", nullptr);
    for (std::size_t c = 0; c < goal.images.size(); ++c) {
      const std::string file = (fs::path(folder) / ("goal_" + plan.image_columns[c] + ".png")).string();
      if (plan.resume && fs::exists(file, ec)) {
        if (c == 0) report.goal_change_at_resume = rms_difference(read_image(file), goal.images[0]);
      } else {
        write_image(file, goal.images[c]);
      }
    }
    for (; i < poses.size(); ++i) {
      if (stop && stop()) {
        report.interrupted = true;
        break;
      }
      moving = true;
      cell.move(poses[i] - at);  // relative: the robot's frame needs no calibration
      moving = false;
      at = poses[i];
      const Frame f = cell.sense();
      checked(f, "frame " + std::to_string(i), &goal);
      std::vector<std::string> files;
      for (std::size_t c = 0; c < f.images.size(); ++c) {
        files.push_back(detail::image_file_name(plan.image_columns[c], i));
        write_image((fs::path(folder) / files.back()).string(), f.images[c]);
      }
      std::vector<double> row(poses[i].data(), poses[i].data() + axes);
      for (auto& v : row) v = -v;  // the label: the move back to the goal
      row.insert(row.end(), f.values.begin(), f.values.end());
      log.append(detail::labels_row(files, row));
      ++report.taken;
      if (progress) progress(i + 1, total);
    }
    moving = true;
    cell.move(-at);  // back to the goal
    moving = false;
    at.setZero();
    const Frame back = cell.sense();
    report.goal_change = back.images.empty() || goal.images.empty() ? 0 : rms_difference(goal.images[0], back.images[0]);
  } catch (const std::exception& e) {
    std::string what = e.what();
    what += " — at frame " + std::to_string(i) + " of " + std::to_string(poses.size()) + "; " +
            std::to_string(i) + " frames are on disk (continue with --resume). ";
    if (moving) {
      what += "The move did not finish: the robot is at " + where(at) + " or on its way to " +
              (i < poses.size() ? where(poses[i]) : std::string("the goal")) + "; put it back at the goal by hand";
    } else if (at.isZero()) {
      what += "The robot is at the goal";
    } else {
      try {
        cell.move(-at);
        what += "The robot was moved back to the goal";
      } catch (const std::exception& back) {
        what += "It could not be moved back (" + std::string(back.what()) + "): it is at " + where(at) +
                "; put it back at the goal by hand";
      }
    }
    throw Error(what);
  }
  report.frames = i;
  if (checks == 0 || report.interrupted) return report;
  // the check frames: the same recording into folder/check (its own header guards its resume)
  CollectPlan cp = plan;
  cp.design = check_design(plan.design, poses.size());
  const std::string check_folder = (fs::path(folder) / kCheckFolder).string();
  cp.resume = plan.resume && fs::exists(fs::path(check_folder) / "labels.csv", ec);
  cp.overwrite = !cp.resume;
  CollectReport c;
  try {
    c = collect(cell, cp, check_folder, progress ? [&](std::size_t d, std::size_t) { progress(poses.size() + d, total); }
                                                 : std::function<void(std::size_t, std::size_t)>{},
                stop);
  } catch (const std::exception& e) {
    throw Error(std::string("the check frames (") + check_folder + "), after the " + std::to_string(poses.size()) +
                " frames of the design: " + e.what());
  }
  report.check_frames = c.frames;
  report.taken += c.taken;
  report.interrupted = c.interrupted;
  report.goal_change = std::max(report.goal_change, c.goal_change);
  return report;
}

}  // namespace eigenskill
