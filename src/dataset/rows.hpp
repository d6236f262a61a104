// Internal: the text of labels.csv, shared by DatasetWriter (written whole) and collect (appended
// frame by frame), so both write the same bytes for the same frames.
#pragma once

#include <map>
#include <string>
#include <vector>

namespace eigenskill::detail {

// The lines before the first frame: "# outputs:", "# units:", the caller's comment lines, the header row.
std::string labels_header(const std::vector<std::string>& image_columns, const std::vector<std::string>& numeric_columns,
                          const std::vector<std::string>& default_outputs, const std::map<std::string, std::string>& units,
                          const std::vector<std::string>& comments = {});
std::string image_file_name(const std::string& column, std::size_t row);  // image_00012.png
// One frame's line (with its '\n'): the image file names, then the numbers as %.17g (read back exactly).
std::string labels_row(const std::vector<std::string>& files, const std::vector<double>& numeric);

}  // namespace eigenskill::detail
