// labels.csv reading and writing (docs/dataset-format.md).
#include "eigenskill/dataset.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <filesystem>
#include <numeric>
#include <fstream>

#include "../util/files.hpp"
#include "../util/text.hpp"
#include "rows.hpp"

namespace eigenskill {
namespace fs = std::filesystem;
using util::parse_double;
using util::split;

namespace {
bool is_image_column(const std::string& name) { return name.rfind("image", 0) == 0; }

// A column name or unit is written into comma lists (labels.csv, the model header, where '-' is the
// empty list): one with a comma, a line break or a NUL byte, or '-', would read back as other names (review 2: a model that its own
// loader refused, written over a good one).
void check_name(const std::string& name, const std::string& what) {
  if (name.empty() || name == "-" || name.find_first_of(std::string(",\n\r\0", 4)) != std::string::npos ||
      name.front() == ' ' || name.back() == ' ')
    throw DatasetError("dataset (in memory): " + what + " '" + name.substr(0, 40) +
                       "' is not a usable name (non-empty, not '-', no commas, line breaks, NUL bytes or edge blanks)");
}
}  // namespace

Dataset Dataset::open(const std::string& path) {
  const bool folder = fs::is_directory(path);
  const std::string csv = folder ? (fs::path(path) / "labels.csv").string() : path;
  std::vector<std::uint8_t> bytes;
  try {
    bytes = util::read_file<DatasetError>(csv, "dataset labels", std::uint64_t{1} << 30);
  } catch (const DatasetError& e) {
    throw DatasetError(std::string(e.what()) + (folder ? " (a dataset folder needs a labels.csv)" : ""));
  }
  return parse_csv(std::string_view(reinterpret_cast<const char*>(bytes.data()), bytes.size()), csv,
                   folder ? path : fs::path(path).parent_path().string());
}

Dataset Dataset::parse_csv(std::string_view text, const std::string& name, const std::string& root) {
  Dataset d;
  d.csv_ = name;
  d.root_ = root;
  if (text.substr(0, 3) == "\xEF\xBB\xBF") text.remove_prefix(3);  // a UTF-8 byte-order mark (spreadsheets write one)
  if (text.find('\0') != std::string_view::npos)
    throw DatasetError(d.csv_ + ": contains a zero byte; a labels.csv is text (is this a binary file?)");
  // lines end in \n, \r\n or \r alone (old Mac spreadsheets)
  std::size_t at = 0;
  auto getline = [&](std::string& line) {
    if (at >= text.size()) return false;
    const std::size_t end = std::min(text.find_first_of("\r\n", at), text.size());
    line.assign(text.substr(at, end - at));
    at = end + (end < text.size() && text[end] == '\r' && end + 1 < text.size() && text[end + 1] == '\n' ? 2 : 1);
    return true;
  };
  std::string line;
  std::size_t lineno = 0;
  std::vector<std::string> header;
  std::vector<std::vector<double>> rows;
  while (getline(line)) {
    ++lineno;
    if (line.rfind("# outputs:", 0) == 0) {
      for (auto& c : split(line.substr(10)))
        if (!c.empty()) d.default_outputs_.push_back(c);
      continue;
    }
    if (line.rfind("# units:", 0) == 0) {
      for (auto& c : split(line.substr(8))) {
        const auto eq = c.find('=');
        if (eq == std::string::npos || eq == 0)
          throw DatasetError(d.csv_ + ":" + std::to_string(lineno) + ": '# units:' entry '" + c +
                             "' is not COLUMN=UNIT (e.g. dx=mm)");
        d.units_[c.substr(0, eq)] = c.substr(eq + 1);
      }
      continue;
    }
    if (line.rfind("# sets:", 0) == 0) {
      for (auto& c : split(line.substr(7))) {
        long long n = 0;
        if (!util::parse_int(c, n) || n < 1)
          throw DatasetError(d.csv_ + ":" + std::to_string(lineno) + ": '# sets:' entry '" + c + "' is not a row count >= 1");
        d.sets_.push_back(static_cast<std::size_t>(n));
      }
      continue;
    }
    if (line.find_first_not_of(" \t\r") == std::string::npos || line[0] == '#') continue;
    auto cells = split(line);
    if (header.empty()) {
      header = cells;
      for (std::size_t j = 0; j < header.size(); ++j) {
        if (header[j].empty())
          throw DatasetError(d.csv_ + ":" + std::to_string(lineno) + ": header column " + std::to_string(j + 1) +
                             " has no name");
        for (std::size_t i = 0; i < j; ++i)
          if (header[i] == header[j])
            throw DatasetError(d.csv_ + ":" + std::to_string(lineno) + ": column '" + header[j] + "' appears twice");
        (is_image_column(header[j]) ? d.image_columns_ : d.numeric_columns_).push_back(header[j]);
      }
      continue;
    }
    if (cells.size() != header.size())
      throw DatasetError(d.csv_ + ":" + std::to_string(lineno) + ": " + std::to_string(cells.size()) +
                         " cells, the header has " + std::to_string(header.size()));
    std::vector<double> vals;
    std::vector<std::string> files;
    for (std::size_t j = 0; j < cells.size(); ++j) {
      if (is_image_column(header[j])) {
        if (cells[j].empty())
          throw DatasetError(d.csv_ + ":" + std::to_string(lineno) + ": column '" + header[j] + "' names no image file");
        files.push_back(cells[j]);
        continue;
      }
      double v = 0;
      if (!parse_double(cells[j], v) || !std::isfinite(v))
        throw DatasetError(d.csv_ + ":" + std::to_string(lineno) + ": column '" + header[j] + "': '" + cells[j] +
                           (std::from_chars(cells[j].data(), cells[j].data() + cells[j].size(), v).ec ==
                                    std::errc::result_out_of_range
                                ? "' overflows a double"
                            : parse_double(cells[j], v) ? "' is NaN or Inf"
                                                        : "' is not a number") +
                           "; labels must be finite numbers");
      vals.push_back(v);
    }
    rows.push_back(std::move(vals));
    d.files_.push_back(std::move(files));
  }
  if (header.empty()) throw DatasetError(d.csv_ + ": empty file (need a header row and data rows)");
  if (rows.empty()) throw DatasetError(d.csv_ + ": header but no data rows");
  d.rows_ = rows.size();
  if (!d.sets_.empty() && std::accumulate(d.sets_.begin(), d.sets_.end(), std::size_t{0}) != d.rows_)
    d.sets_.clear();  // an interrupted collection: its parts are not all there (not a check set to state figures on)
  d.values_.resize(static_cast<Eigen::Index>(d.rows_), static_cast<Eigen::Index>(d.numeric_columns_.size()));
  for (std::size_t i = 0; i < d.rows_; ++i)
    for (std::size_t j = 0; j < d.numeric_columns_.size(); ++j)
      d.values_(static_cast<Eigen::Index>(i), static_cast<Eigen::Index>(j)) = rows[i][j];
  d.shapes_.assign(d.image_columns_.size(), {0, 0, 0});
  for (const auto& c : d.default_outputs_)
    if (std::find(d.numeric_columns_.begin(), d.numeric_columns_.end(), c) == d.numeric_columns_.end())
      throw DatasetError(d.csv_ + ": '# outputs:' names '" + c + "', which is not a numeric column");
  return d;
}

std::string Dataset::image_path(std::size_t row, std::size_t column) const {
  return (fs::path(root_) / files_.at(row).at(column)).string();
}

std::string Dataset::unit(const std::string& column) const {
  const auto it = units_.find(column);
  return it == units_.end() ? std::string() : it->second;
}

int Dataset::numeric_index(const std::string& name) const {
  for (std::size_t j = 0; j < numeric_columns_.size(); ++j)
    if (numeric_columns_[j] == name) return static_cast<int>(j);
  throw DatasetError(csv_ + ": no numeric column '" + name + "' (numeric columns: " + util::join(numeric_columns_) + ")");
}

Eigen::MatrixXd Dataset::numeric(const std::vector<std::string>& names) const {
  Eigen::MatrixXd m(values_.rows(), static_cast<Eigen::Index>(names.size()));
  for (std::size_t j = 0; j < names.size(); ++j) m.col(static_cast<Eigen::Index>(j)) = values_.col(numeric_index(names[j]));
  return m;
}

Dataset Dataset::in_memory(std::vector<std::string> image_columns, std::vector<std::vector<ImageView>> frames,
                           std::vector<std::string> numeric_columns, Eigen::MatrixXd values,
                           std::vector<std::string> default_outputs, std::map<std::string, std::string> units) {
  Dataset d;
  d.csv_ = d.root_ = "(in memory)";
  d.rows_ = image_columns.empty() ? static_cast<std::size_t>(values.rows()) : frames.size();
  if (d.rows_ == 0) throw DatasetError("dataset (in memory): no frames");
  if (static_cast<std::size_t>(values.rows()) != d.rows_ || static_cast<std::size_t>(values.cols()) != numeric_columns.size())
    throw DatasetError("dataset (in memory): " + std::to_string(values.rows()) + "x" + std::to_string(values.cols()) +
                       " values for " + std::to_string(d.rows_) + " frames and " + std::to_string(numeric_columns.size()) +
                       " numeric columns");
  if (!values.allFinite()) throw DatasetError("dataset (in memory): the values contain NaN or Inf");
  for (const auto& c : image_columns) check_name(c, "image column");
  for (const auto& c : numeric_columns) check_name(c, "column");
  for (const auto& [c, u] : units)
    if (!u.empty()) check_name(u, "unit of '" + c + "'");
  for (std::size_t j = 0; j < numeric_columns.size(); ++j)
    for (std::size_t i = 0; i < j; ++i)
      if (numeric_columns[i] == numeric_columns[j]) throw DatasetError("dataset (in memory): column '" + numeric_columns[j] + "' appears twice");
  for (const auto& c : default_outputs)
    if (std::find(numeric_columns.begin(), numeric_columns.end(), c) == numeric_columns.end())
      throw DatasetError("dataset (in memory): output '" + c + "' is not a numeric column");
  for (std::size_t r = 0; r < frames.size(); ++r) {
    if (frames[r].size() != image_columns.size())
      throw DatasetError("dataset (in memory): frame " + std::to_string(r) + " has " + std::to_string(frames[r].size()) +
                         " images, the dataset " + std::to_string(image_columns.size()) + " image columns");
    for (std::size_t c = 0; c < frames[r].size(); ++c) {
      const ImageView& v = frames[r][c];
      const ImageView& first = frames[0][c];
      if (!v.valid()) throw DatasetError("dataset (in memory): frame " + std::to_string(r) + ": not an image (need width, height > 0, 1 or 3 channels)");
      if (v.width != first.width || v.height != first.height || v.channels != first.channels)
        throw DatasetError("dataset (in memory): frame " + std::to_string(r) + " is " + std::to_string(v.width) + "x" +
                           std::to_string(v.height) + "x" + std::to_string(v.channels) + ", frame 0 is " +
                           std::to_string(first.width) + "x" + std::to_string(first.height) + "x" + std::to_string(first.channels));
    }
  }
  d.image_columns_ = std::move(image_columns);
  d.numeric_columns_ = std::move(numeric_columns);
  d.values_ = std::move(values);
  d.default_outputs_ = std::move(default_outputs);
  d.units_ = std::move(units);
  d.views_ = std::move(frames);
  d.shapes_.assign(d.image_columns_.size(), {0, 0, 0});
  return d;
}

std::string Dataset::check_folder() const {
  if (root_.empty() || views_.size()) return "";
  std::error_code ec;
  const fs::path dir = fs::path(root_) / kCheckFolder;
  return fs::is_regular_file(dir / "labels.csv", ec) ? dir.string() : "";
}

Dataset Dataset::subset(const std::vector<std::size_t>& rows) const {
  Dataset d = *this;
  d.rows_ = rows.size();
  d.sets_.clear();  // the rows of a subset are not the parts of a design
  d.values_.resize(static_cast<Eigen::Index>(rows.size()), values_.cols());
  d.files_.clear();
  d.views_.clear();
  for (std::size_t i = 0; i < rows.size(); ++i) {
    if (rows[i] >= rows_) throw DatasetError(csv_ + ": frame " + std::to_string(rows[i]) + " out of range");
    d.values_.row(static_cast<Eigen::Index>(i)) = values_.row(static_cast<Eigen::Index>(rows[i]));
    if (!files_.empty()) d.files_.push_back(files_[rows[i]]);
    if (!views_.empty()) d.views_.push_back(views_[rows[i]]);
  }
  return d;
}

void Dataset::with_frame(std::size_t row, const std::vector<std::string>& sensor_columns,
                         const std::function<void(const FrameView&)>& f) const {
  std::vector<double> values;
  for (const auto& name : sensor_columns) values.push_back(values_(static_cast<Eigen::Index>(row), numeric_index(name)));
  if (!views_.empty() || image_columns_.empty()) {
    if (row >= rows_) throw DatasetError(csv_ + ": frame " + std::to_string(row) + " out of range");
    const auto& v = views_.empty() ? std::vector<ImageView>() : views_[row];
    f(FrameView{v, values});
    return;
  }
  const Frame frame = load_frame(row, {});
  std::vector<ImageView> v(frame.images.begin(), frame.images.end());
  f(FrameView{v, values});
}

Frame Dataset::load_frame(std::size_t row, const std::vector<std::string>& sensor_columns) const {
  if (row >= rows_) throw DatasetError(csv_ + ": frame " + std::to_string(row) + " out of range");
  Frame f;
  if (!views_.empty()) {  // in memory: a copy of the viewed images
    for (const ImageView& v : views_[row]) {
      auto img = to_image8(v);
      if (!img) throw DatasetError(csv_ + ": frame " + std::to_string(row) + ": an image has NaN or Inf pixels");
      f.images.push_back(std::move(*img));
    }
    for (const auto& name : sensor_columns) f.values.push_back(values_(static_cast<Eigen::Index>(row), numeric_index(name)));
    return f;
  }
  for (std::size_t c = 0; c < image_columns_.size(); ++c) {
    const fs::path p = fs::path(root_) / files_[row][c];
    Image8 img;
    try {
      img = read_image(p.string());
    } catch (const ImageError& e) {
      throw DatasetError(csv_ + ": data row " + std::to_string(row + 1) + ": " + e.what());
    }
    auto& s = shapes_[c];
    if (s[0] == 0) {
      s = {img.width, img.height, img.channels};
    } else if (s[0] != img.width || s[1] != img.height || s[2] != img.channels) {
      throw DatasetError(csv_ + ": data row " + std::to_string(row + 1) + ": image '" + p.string() + "' is " +
                         std::to_string(img.width) + "x" + std::to_string(img.height) + "x" +
                         std::to_string(img.channels) + ", the first frame's is " + std::to_string(s[0]) + "x" +
                         std::to_string(s[1]) + "x" + std::to_string(s[2]) + " (all frames must match)");
    }
    f.images.push_back(std::move(img));
  }
  for (const auto& name : sensor_columns) f.values.push_back(values_(static_cast<Eigen::Index>(row), numeric_index(name)));
  return f;
}

DatasetWriter::DatasetWriter(const std::string& folder, std::vector<std::string> image_columns,
                             std::vector<std::string> numeric_columns, const std::vector<std::string>& default_outputs,
                             const std::map<std::string, std::string>& units, bool overwrite)
    : folder_(folder), image_columns_(std::move(image_columns)), numeric_columns_(std::move(numeric_columns)) {
  std::error_code ec;
  if (!overwrite && fs::exists(fs::path(folder_) / "labels.csv", ec))
    throw DatasetError("dataset '" + folder_ + "' already holds a dataset (labels.csv); give a new folder, or overwrite it "
                       "(sim collect --overwrite)");
  fs::create_directories(folder_, ec);
  if (ec) throw DatasetError("dataset '" + folder_ + "': cannot create folder (" + ec.message() + ")");
  for (const auto& c : image_columns_)
    if (!is_image_column(c)) throw DatasetError("dataset writer: image column '" + c + "' must start with 'image'");
  csv_ = detail::labels_header(image_columns_, numeric_columns_, default_outputs, units);
}

void DatasetWriter::add(const Frame& frame, const std::vector<double>& numeric) {
  if (finished_) throw DatasetError("dataset '" + folder_ + "': add after finish");
  if (frame.images.size() != image_columns_.size() || numeric.size() != numeric_columns_.size())
    throw DatasetError("dataset writer: frame has " + std::to_string(frame.images.size()) + " images and " +
                       std::to_string(numeric.size()) + " values, expected " + std::to_string(image_columns_.size()) +
                       " and " + std::to_string(numeric_columns_.size()));
  std::vector<std::string> files;
  for (std::size_t c = 0; c < frame.images.size(); ++c) {
    files.push_back(detail::image_file_name(image_columns_[c], rows_));
    write_image((fs::path(folder_) / files.back()).string(), frame.images[c]);
  }
  csv_ += detail::labels_row(files, numeric);
  ++rows_;
}

void DatasetWriter::finish() {
  if (finished_) return;
  util::write_file_atomic<DatasetError>((fs::path(folder_) / "labels.csv").string(), csv_.data(), csv_.size(), "dataset labels");
  finished_ = true;
}

namespace detail {
std::string labels_header(const std::vector<std::string>& image_columns, const std::vector<std::string>& numeric_columns,
                          const std::vector<std::string>& default_outputs, const std::map<std::string, std::string>& units,
                          const std::vector<std::string>& comments) {
  std::string text;
  if (!default_outputs.empty()) text += "# outputs: " + util::join(default_outputs) + "\n";
  std::vector<std::string> unit_items;
  for (const auto& [column, unit] : units) unit_items.push_back(column + "=" + unit);
  if (!unit_items.empty()) text += "# units: " + util::join(unit_items) + "\n";
  for (const auto& c : comments) text += "# " + c + "\n";
  std::vector<std::string> header = image_columns;
  header.insert(header.end(), numeric_columns.begin(), numeric_columns.end());
  return text + util::join(header) + "\n";
}

std::string image_file_name(const std::string& column, std::size_t row) {
  char number[32];
  std::snprintf(number, sizeof number, "_%05zu.png", row);
  return column + number;
}

std::string labels_row(const std::vector<std::string>& files, const std::vector<double>& numeric) {
  std::string line = util::join(files);
  char num[40];
  for (double v : numeric) {
    std::snprintf(num, sizeof num, "%.17g", v);
    line += (line.empty() ? "" : ",") + std::string(num);
  }
  return line + "\n";
}
}  // namespace detail

}  // namespace eigenskill
