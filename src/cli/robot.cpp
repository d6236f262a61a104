#include "robot.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>

#include "../util/text.hpp"
#include "common.hpp"

extern char** environ;

namespace eigenskill::cli {

RobotAdapter::RobotAdapter(const std::string& command, const SkillModel& model, double timeout)
    : timeout_(timeout), outputs_(model.output_columns().size()), images_(model.image_columns().size()), command_(command) {
  int in[2], out[2];
  if (::pipe2(in, O_CLOEXEC) != 0 || ::pipe2(out, O_CLOEXEC) != 0) throw Error("robot: cannot create pipes");
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, in[0], 0);
  posix_spawn_file_actions_adddup2(&fa, out[1], 1);
  const char* argv[] = {"/bin/sh", "-c", command.c_str(), nullptr};
  const int rc = posix_spawn(&pid_, "/bin/sh", &fa, nullptr, const_cast<char* const*>(argv), environ);
  posix_spawn_file_actions_destroy(&fa);
  ::close(in[0]);
  ::close(out[1]);
  to_ = in[1];
  from_ = out[0];
  if (rc != 0) throw Error("robot: cannot start '" + command + "'");
  ::signal(SIGPIPE, SIG_IGN);  // a robot program that died is an error answer, not a dead eigenskill
  const std::string hello = ask("hello eigenskill-robot 1 outputs=" + util::join(model.output_columns()) +
                                " units=" + util::join(model.output_units()) + " images=" + std::to_string(images_) +
                                " inputs=" + util::join(model.input_columns()));
  const auto words = util::split(hello, ' ');
  if (words.empty() || words[0] != "hello")
    throw Error("robot '" + command + "': answered '" + hello + "' to hello (docs/robot-adapter.md)");
  for (const auto& w : words) confirm_ |= w == "confirm", truth_ |= w == "truth";
}

RobotAdapter::~RobotAdapter() {
  if (to_ >= 0) {
    const std::string quit = "quit\n";
    [[maybe_unused]] const ssize_t n = ::write(to_, quit.data(), quit.size());
    ::close(to_);
  }
  if (from_ >= 0) ::close(from_);
  if (pid_ > 0) {
    for (int i = 0; i < 100; ++i) {  // a second to finish, then it is stopped
      if (::waitpid(pid_, nullptr, WNOHANG) == pid_) return;
      ::usleep(10000);
    }
    ::kill(pid_, SIGTERM);
    ::waitpid(pid_, nullptr, 0);
  }
}

std::string RobotAdapter::ask(const std::string& request) const {
  const std::string line = request + "\n";
  for (std::size_t done = 0; done < line.size();) {
    const ssize_t w = ::write(to_, line.data() + done, line.size() - done);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) break;  // the program ended: what it wrote before still counts, else "ended without answering"
    done += static_cast<std::size_t>(w);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_);
  for (;;) {
    const auto nl = buffer_.find('\n');
    if (nl != std::string::npos) {
      std::string answer = buffer_.substr(0, nl);
      buffer_.erase(0, nl + 1);
      if (!answer.empty() && answer.back() == '\r') answer.pop_back();
      if (answer.rfind("error", 0) == 0) throw Error("robot '" + command_ + "': " + answer + " (to '" + request + "')");
      return answer;
    }
    const auto left = std::chrono::duration<double, std::milli>(deadline - std::chrono::steady_clock::now()).count();
    pollfd p{from_, POLLIN, 0};
    const int ready = left > 0 ? ::poll(&p, 1, static_cast<int>(left) + 1) : 0;
    if (ready < 0 && errno == EINTR) continue;
    if (ready <= 0) throw Error("robot '" + command_ + "': no answer to '" + request + "' within " + std::to_string(timeout_) + " s");
    char chunk[4096];
    const ssize_t r = ::read(from_, chunk, sizeof chunk);
    if (r <= 0) throw Error("robot '" + command_ + "': the program ended without answering '" + request + "'");
    buffer_.append(chunk, static_cast<std::size_t>(r));
  }
}

void RobotAdapter::start(int trial) {
  const std::string a = ask("start " + std::to_string(trial));
  if (a != "ok") throw Error("robot '" + command_ + "': answered '" + a + "' to start (expected ok)");
}

Frame RobotAdapter::sense() {
  const std::string a = ask("sense");
  const auto words = util::split(a, ' ');
  if (words.empty() || words[0] != "frame") throw Error("robot '" + command_ + "': answered '" + a + "' to sense (expected frame …)");
  Frame f;
  for (std::size_t i = 1; i < words.size(); ++i) {
    if (words[i].empty()) continue;
    if (words[i] == "values") {
      if (i + 1 < words.size()) f.values = split_numbers(words[++i], "robot values");
      continue;
    }
    f.images.push_back(read_image(words[i]));
  }
  if (f.images.size() != images_)
    throw Error("robot '" + command_ + "': sent " + std::to_string(f.images.size()) + " image(s), the model takes " +
                std::to_string(images_));
  return f;
}

void RobotAdapter::move(const Eigen::VectorXd& c) {
  if (!c.allFinite()) throw Error("robot '" + command_ + "': refused to send a move with NaN or Inf (a damaged model?)");
  std::string request = "move";
  char num[32];
  for (Eigen::Index i = 0; i < c.size(); ++i) {
    std::snprintf(num, sizeof num, " %.17g", c[i]);
    request += num;
  }
  const std::string a = ask(request);
  if (a != "done") throw Error("robot '" + command_ + "': answered '" + a + "' to move (expected done)");
}

std::optional<bool> RobotAdapter::confirm() {
  if (!confirm_) return std::nullopt;
  const std::string a = ask("confirm");
  if (a == "yes") return true;
  if (a == "no") return false;
  throw Error("robot '" + command_ + "': answered '" + a + "' to confirm (expected yes or no)");
}

Eigen::VectorXd RobotAdapter::pose_error() const {
  const std::string a = ask("truth");
  const auto words = util::split(a, ' ');
  if (words.empty() || words[0] != "truth" || words.size() != outputs_ + 1)
    throw Error("robot '" + command_ + "': answered '" + a + "' to truth (expected truth and " + std::to_string(outputs_) +
                " numbers)");
  Eigen::VectorXd e(static_cast<Eigen::Index>(outputs_));
  for (std::size_t i = 0; i < outputs_; ++i)
    if (!util::parse_double(words[i + 1], e[static_cast<Eigen::Index>(i)]))
      throw Error("robot '" + command_ + "': '" + words[i + 1] + "' in its truth is not a number");
  return e;
}

}  // namespace eigenskill::cli
