// eigenskill/dataset.hpp — the on-disk dataset: a folder with labels.csv and image files,
// or a plain numeric CSV file. See docs/dataset-format.md.
#pragma once

#include "eigenskill/export.hpp"

#include "eigenskill/eigen.hpp"
#include <array>
#include <cstdio>
#include <functional>
#include <map>
#include <string>
#include <string_view>
#include <vector>

#include "eigenskill/error.hpp"
#include "eigenskill/frame.hpp"

namespace eigenskill {

// Reads and writes the CSV dialect of labels.csv: comma separated, first row is the header,
// no quoting, '#' starts a comment line, blank lines are skipped.
// The folder inside a dataset folder where collect records its check frames: frames at poses off
// the design (Sobol sets), never trained on (collect.hpp's Design::check_frames).
inline constexpr const char* kCheckFolder = "check";

class EIGENSKILL_EXPORT Dataset {
 public:
  // `path` is a folder holding labels.csv, or a .csv file. Throws DatasetError naming the file,
  // row and column of the first problem (bad header, non-numeric cell, wrong cell count).
  // Only a regular file is read (at most 1 GiB); a UTF-8 byte-order mark and \r\n or \r line
  // endings are accepted.
  static Dataset open(const std::string& path);
  // The same from the text of a labels.csv; image files are found relative to `root`.
  static Dataset parse_csv(std::string_view text, const std::string& name, const std::string& root);
  // A dataset held in memory (Python's numpy arrays): frames[row][column] views images the
  // caller keeps alive while the dataset is used; values is rows × numeric_columns.
  static Dataset in_memory(std::vector<std::string> image_columns, std::vector<std::vector<ImageView>> frames,
                           std::vector<std::string> numeric_columns, Eigen::MatrixXd values,
                           std::vector<std::string> default_outputs = {}, std::map<std::string, std::string> units = {});

  const std::string& root() const { return root_; }  // folder the image names are relative to
  const std::string& csv() const { return csv_; }    // the labels file
  // How many rows, in order, each part of the design holds, from a "# sets: 64,32" line (collect's
  // check frames: the whole range, then the range of each grid near the goal); empty: one part.
  const std::vector<std::size_t>& sets() const { return sets_; }
  // The check set recorded beside this dataset (root()/check with a labels.csv), or "" when none.
  std::string check_folder() const;
  // The path of frame `row`'s image in image column `column` (for checks that a file is not data).
  std::string image_path(std::size_t row, std::size_t column) const;
  std::size_t size() const { return rows_; }
  // Columns whose header starts with "image" hold file names, one image per frame each.
  const std::vector<std::string>& image_columns() const { return image_columns_; }
  const std::vector<std::string>& numeric_columns() const { return numeric_columns_; }
  // The motion columns the dataset declares with a "# outputs: dx,dy" line (may be empty).
  const std::vector<std::string>& default_outputs() const { return default_outputs_; }
  // Units declared by a "# units: dx=mm,dth=deg" line; "" for a column without one.
  std::string unit(const std::string& column) const;
  const std::map<std::string, std::string>& units() const { return units_; }
  // Index of a numeric column; throws DatasetError listing the columns when absent.
  int numeric_index(const std::string& name) const;
  // rows × columns matrix of the named numeric columns (in the given order).
  Eigen::MatrixXd numeric(const std::vector<std::string>& names) const;

  // Loads one frame: its images (all the same size as frame 0's, else DatasetError) and the
  // named numeric sensor columns. Only this frame is held in memory.
  Frame load_frame(std::size_t row, const std::vector<std::string>& sensor_columns) const;
  // The dataset of the given rows only (a local scenario's frames); shares the image files or views.
  Dataset subset(const std::vector<std::size_t>& rows) const;
  // Calls f with a view of one frame: in memory the caller's buffers, on disk the loaded images.
  void with_frame(std::size_t row, const std::vector<std::string>& sensor_columns,
                  const std::function<void(const FrameView&)>& f) const;

 private:
  std::string root_;
  std::string csv_;
  std::size_t rows_ = 0;
  std::vector<std::string> image_columns_, numeric_columns_, default_outputs_;
  std::vector<std::size_t> sets_;
  std::map<std::string, std::string> units_;
  std::vector<std::vector<std::string>> files_;  // [row][image column]
  std::vector<std::vector<ImageView>> views_;    // in memory: [row][image column]
  Eigen::MatrixXd values_;                       // rows × numeric columns
  mutable std::vector<std::array<int, 3>> shapes_;  // per image column: w, h, c of frame 0
};

// Writes a dataset folder incrementally: images as PNG next to labels.csv. The CSV is
// written to labels.csv.tmp and renamed by finish(), so an interrupted run leaves no
// half-written labels.csv. A folder that already holds a labels.csv is refused unless overwrite.
class EIGENSKILL_EXPORT DatasetWriter {
 public:
  DatasetWriter(const std::string& folder, std::vector<std::string> image_columns,
                std::vector<std::string> numeric_columns, const std::vector<std::string>& default_outputs = {},
                const std::map<std::string, std::string>& units = {}, bool overwrite = false);
  DatasetWriter(const DatasetWriter&) = delete;  // one writer per folder
  DatasetWriter& operator=(const DatasetWriter&) = delete;
  void add(const Frame& frame, const std::vector<double>& numeric);  // numeric in column order
  void finish();  // writes labels.csv (atomically); without it the folder has images but no labels
  std::size_t size() const { return rows_; }

 private:
  std::string folder_;
  std::vector<std::string> image_columns_, numeric_columns_;
  std::string csv_;  // labels.csv, written whole by finish()
  bool finished_ = false;
  std::size_t rows_ = 0;
};

}  // namespace eigenskill
