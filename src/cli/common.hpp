// Internal to the command: what the subcommands share — usage errors, the progress bar, list
// parsing, the JSON form of a prediction, and one registration function per subcommand.
#pragma once

#include <CLI/CLI.hpp>
#include <Eigen/Core>
#include <chrono>
#include <fmt/core.h>
#include <fmt/ranges.h>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "../util/json_text.hpp"
#include "eigenskill/frame_files.hpp"
#include "eigenskill/skill.hpp"

namespace eigenskill::cli {

// Usage errors and bad input: exit code 2 with a one-line reason.
class UsageError : public Error {
 public:
  using Error::Error;
};

// Exit codes: 0 success; 2 bad usage or bad input; 3 the command ran, but some frame was refused
// (unfamiliar or bad input) or could not be read;
// servo: 3 some trial did not converge; 4 the session failed (the robot program ended, timed out or
// was interrupted) after the finished trials were reported.
inline constexpr int kExitOk = 0, kExitUsage = 2, kExitRefused = 3, kExitSession = 4;

bool& quiet();

// A progress bar on stderr: only on a terminal, only for work that takes more than a second.
class Progress {
 public:
  explicit Progress(std::string label);
  ~Progress() { done(); }
  void update(std::size_t done, std::size_t total, const std::string& stage = "");
  void done();
  ProgressFn fn() {
    return [this](const FitProgress& p) { update(p.done, p.total, p.stage); };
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

std::vector<std::string> split_names(const std::string& s);                   // "a,b" → {a, b}; empty → {}
std::vector<double> split_numbers(const std::string& s, const std::string& flag);  // finite numbers, else UsageError
std::vector<int> split_ints(const std::string& s, const std::string& flag);
Eigen::VectorXd parse_vector(const std::string& s, Eigen::Index n, const std::string& flag);
inline nlohmann::json to_json(const Eigen::VectorXd& v) { return std::vector<double>(v.data(), v.data() + v.size()); }

// One frame's prediction as `predict --json` and `serve` print it.
nlohmann::ordered_json prediction_json(const SkillModel& m, const Prediction& p);  // outputs in the model's order

// The answer for a frame that was not predicted because read_frame_images refused it.
nlohmann::ordered_json refusal_json(const SkillModel& m, PatternStatus status, const std::string& reason);
// The process exit code for a set of statuses: refusals give kExitRefused.
bool refused(PredictStatus s);

// The flag a library option field is set by ("EigenspaceOptions.components" → "--components"),
// so a library message can name what the user typed.
std::string flag_for(const std::string& field);

// One registration function per subcommand (each in its own file): it adds the options and the
// callback to the subcommand main() made. Only the subcommand being run is registered, so a
// one-shot command does not pay for building every other's options.
void register_sim(CLI::App* s);
void register_collect(CLI::App* s);
void register_train(CLI::App* s);
void register_predict(CLI::App* s);
void register_evaluate(CLI::App* s);
void register_inspect(CLI::App* s);
void register_servo(CLI::App* s);
void register_experiment(CLI::App* s);
void register_report(CLI::App* s);
void register_serve(CLI::App* s);

// The exit code a subcommand asks for (set by its callback; 0 by default).
int& exit_code();

}  // namespace eigenskill::cli
