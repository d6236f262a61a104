// eigenskill/report.hpp — pictures where people would rather look than read: figures like the
// paper's and an HTML page, from model files and experiment folders. The library exports what
// the figures need (CSV, JSON, PNG eigenimages) and matplotlib (scripts/report.py, Debian's
// python3-matplotlib) draws them into a self-contained folder with an index.html.
#pragma once

#include "eigenskill/export.hpp"

#include <optional>
#include <string>
#include <vector>

#include "eigenskill/error.hpp"

namespace eigenskill::report {

struct EIGENSKILL_EXPORT ReportOptions {
  std::string out;                       // the report folder (created)
  std::vector<std::string> models;       // model files: summary, spectrum, eigenimages, manifolds, control surfaces
  std::vector<std::string> experiments;  // folders written by experiments (fig3, table1, grasp) or `servo --trace`
  std::string holdout;                   // optional dataset: each model's held-out RMS and unfamiliar fraction on it
  std::string script;                    // the figure script; empty: the installed scripts/report.py
  std::optional<OptionError> check() const;
};

// Writes the report; returns the path of its index.html. Throws Error naming the input that
// cannot be used (every experiment folder must hold results).
EIGENSKILL_EXPORT std::string write_report(const ReportOptions& options);

}  // namespace eigenskill::report
