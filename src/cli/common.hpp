// Internal to the command: progress bar, list parsing, JSON helpers shared by the subcommands.
#pragma once

#include <fmt/core.h>
#include <fmt/ranges.h>
#include <unistd.h>

#include <Eigen/Core>
#include <chrono>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

namespace eigenskill::cli {

// Usage errors and bad input: exit code 2 with a one-line reason.
struct UsageError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

inline bool& quiet() {
  static bool q = false;
  return q;
}

// A progress bar on stderr: only on a terminal, only for work that takes more than a second.
class Progress {
 public:
  explicit Progress(std::string label) : label_(std::move(label)), start_(std::chrono::steady_clock::now()) {
    enabled_ = !quiet() && isatty(STDERR_FILENO);
  }
  ~Progress() { done(); }
  void update(std::size_t done, std::size_t total, const std::string& stage = "") {
    if (!enabled_ || total == 0) return;
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
    if (t < 1.0 || (done != total && t - last_ < 0.1)) return;
    last_ = t;
    const int width = 30, fill = static_cast<int>(width * static_cast<double>(done) / total);
    const double eta = done ? t * (static_cast<double>(total) / done - 1) : 0;
    std::fprintf(stderr, "\r%s %s [%s%s] %zu/%zu %.0fs left   ", label_.c_str(), stage.c_str(),
                 std::string(static_cast<std::size_t>(fill), '#').c_str(),
                 std::string(static_cast<std::size_t>(width - fill), '.').c_str(), done, total, eta);
    shown_ = true;
  }
  void done() {
    if (shown_) std::fprintf(stderr, "\r%*s\r", 100, "");
    shown_ = false;
  }

 private:
  std::string label_;
  std::chrono::steady_clock::time_point start_;
  double last_ = -1;
  bool enabled_ = false, shown_ = false;
};

// Informational lines go to stderr so stdout stays clean for --json.
template <typename... Args>
void info(fmt::format_string<Args...> f, Args&&... args) {
  if (!quiet()) fmt::print(stderr, f, std::forward<Args>(args)...);
}

inline std::vector<std::string> split_names(const std::string& s) {
  std::vector<std::string> out;
  std::string item;
  std::istringstream in(s);
  while (std::getline(in, item, ','))
    if (!item.empty()) out.push_back(item);
  return out;
}

inline std::vector<double> split_numbers(const std::string& s, const std::string& what) {
  std::vector<double> out;
  for (const auto& item : split_names(s)) {
    try {
      std::size_t used = 0;
      out.push_back(std::stod(item, &used));
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      throw UsageError(what + ": '" + item + "' is not a number (expected a comma-separated list)");
    }
  }
  return out;
}

inline std::vector<int> split_ints(const std::string& s, const std::string& what) {
  std::vector<int> out;
  for (double v : split_numbers(s, what)) {
    if (v != static_cast<int>(v)) throw UsageError(what + ": " + std::to_string(v) + " is not a whole number");
    out.push_back(static_cast<int>(v));
  }
  return out;
}

inline nlohmann::json to_json(const Eigen::VectorXd& v) { return std::vector<double>(v.data(), v.data() + v.size()); }

}  // namespace eigenskill::cli
