// Internal to the command: `eigenskill report` — exports what the figures need (CSV, JSON,
// PNG eigenimages) and has matplotlib (scripts/report.py) draw them into an index.html.
#pragma once

#include <string>
#include <vector>

namespace eigenskill::cli {

struct ReportArgs {
  std::string out;
  std::vector<std::string> models;       // model files
  std::vector<std::string> experiments;  // folders written by `experiment … --out`
};
int run_report(const ReportArgs& a);

}  // namespace eigenskill::cli
