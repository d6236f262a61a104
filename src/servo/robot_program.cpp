// The robot program (robot_program.hpp, docs/robot-adapter.md).
#include "eigenskill/robot_program.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstring>

#include "../util/text.hpp"
#include "eigenskill/frame_files.hpp"

extern char** environ;

namespace eigenskill {
namespace {
using Clock = std::chrono::steady_clock;
constexpr double kGraceSeconds = 2;  // after quit, and again after SIGTERM

// SIGINT / SIGTERM while a robot program runs: the adapter's wait returns, the session ends and
// the program's group is stopped (it no longer shares the terminal's group, so Ctrl-C alone
// would not reach it).
volatile sig_atomic_t g_interrupted = 0;
void on_interrupt(int) { g_interrupted = g_interrupted + 1; }

Clock::time_point after(double seconds) {
  return Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
}
double seconds_left(Clock::time_point deadline) { return std::chrono::duration<double>(deadline - Clock::now()).count(); }

// Waits up to `seconds` for the program to exit; true when it has (and was reaped).
bool reaped(pid_t pid, double seconds) {
  const auto deadline = after(seconds);
  for (;;) {
    const pid_t r = ::waitpid(pid, nullptr, WNOHANG);
    if (r == pid || (r < 0 && errno == ECHILD)) return true;
    if (seconds_left(deadline) <= 0) return false;
    ::usleep(5000);
  }
}

// True while any process of group pgid is alive.
bool group_alive(pid_t pgid) { return ::kill(-pgid, 0) == 0 || errno == EPERM; }
}  // namespace

RobotProgram::RobotProgram(const std::string& command, const SkillModel& model, double timeout)
    : RobotProgram(command,
                   RobotGreeting{"servo", model.output_columns(), model.output_units(), model.input_columns(),
                                 model.image_columns().size()},
                   timeout) {
  model_ = &model;
}

RobotProgram::RobotProgram(const std::string& command, const RobotGreeting& greeting, double timeout)
    : timeout_(timeout), graceful_(greeting.mode == "collect"), outputs_(greeting.outputs.size()),
      images_(greeting.images), command_(command) {
  int in[2], out[2];
  if (::pipe2(in, O_CLOEXEC) != 0 || ::pipe2(out, O_CLOEXEC) != 0) throw Error("robot: cannot create pipes");
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, in[0], 0);
  posix_spawn_file_actions_adddup2(&fa, out[1], 1);
  posix_spawnattr_t attr;
  posix_spawnattr_init(&attr);
  posix_spawnattr_setflags(&attr, POSIX_SPAWN_SETPGROUP);
  posix_spawnattr_setpgroup(&attr, 0);  // a group of its own, led by the shell: every child it starts is in it
  const char* argv[] = {"/bin/sh", "-c", command.c_str(), nullptr};
  const int rc = posix_spawn(&pid_, "/bin/sh", &fa, &attr, const_cast<char* const*>(argv), environ);
  posix_spawn_file_actions_destroy(&fa);
  posix_spawnattr_destroy(&attr);
  ::close(in[0]);
  ::close(out[1]);
  to_ = in[1];
  from_ = out[0];
  if (rc != 0) {
    pid_ = -1;
    throw Error("robot: cannot start '" + command + "'");
  }
  ::fcntl(to_, F_SETFL, O_NONBLOCK);  // writes wait in poll, with the deadline, never in write()
  ::signal(SIGPIPE, SIG_IGN);  // a robot program that died is an error answer, not a dead eigenskill
  g_interrupted = 0;
  struct sigaction sa{};
  sa.sa_handler = on_interrupt;  // no SA_RESTART: poll returns EINTR and the session ends
  ::sigaction(SIGINT, &sa, &saved_int_);
  ::sigaction(SIGTERM, &sa, &saved_term_);
  handlers_ = true;
  try {  // a constructor that throws runs no destructor: the program must not be left running
    greet(greeting);
  } catch (...) {
    stop();
    throw;
  }
}

// hello eigenskill-robot 2 mode=M outputs=… units=… [images=N inputs=…] → hello [2] [abilities] [key=value …]
void RobotProgram::greet(const RobotGreeting& g) {
  std::string request = "hello eigenskill-robot " + std::to_string(kProtocol) + " mode=" + g.mode +
                        " outputs=" + util::join(g.outputs) + " units=" + util::join(g.units);
  if (g.mode == "servo") request += " images=" + std::to_string(g.images) + " inputs=" + util::join(g.inputs);
  const std::string hello = ask(request);
  const auto words = util::split(hello, ' ');
  if (words.empty() || words[0] != "hello") fail("answered '" + hello + "' to hello (docs/robot-adapter.md)");
  for (std::size_t i = 1; i < words.size(); ++i) {
    const auto& w = words[i];
    const auto eq = w.find('=');
    const std::string key = w.substr(0, eq), value = eq == std::string::npos ? "" : w.substr(eq + 1);
    int v = 0;
    if (i == 1 && util::parse_int(w, v)) version_ = v;
    confirm_ |= w == "confirm", truth_ |= w == "truth";
    if (g.mode != "collect" || eq == std::string::npos) continue;
    if (key == "images" && (!util::parse_int(value, v) || v < 0 || v > kMaxFrameImages))
      fail("said images=" + value + " in its hello; give the number of images each frame has (0.." +
           std::to_string(kMaxFrameImages) + ")");
    if (key == "images") images_ = static_cast<std::size_t>(v);
    if (key == "inputs")
      for (auto& name : util::split(value))
        if (!name.empty()) inputs_.push_back(std::move(name));
    if (key == "input_units") input_units_ = util::split(value);
  }
  if (g.mode == "collect") {
    if (version_ < 2)
      fail("speaks protocol " + std::to_string(version_) + "; collect needs 2: answer 'hello 2 images=N [inputs=…]' "
           "(docs/robot-adapter.md)");
    if (!input_units_.empty() && input_units_.size() != inputs_.size())
      fail("said " + std::to_string(input_units_.size()) + " input_units for " + std::to_string(inputs_.size()) + " inputs");
    if (images_ == 0 && inputs_.empty()) fail("said it senses no image (images=0) and no inputs: nothing to record");
  }
}

bool RobotProgram::interrupted() { return g_interrupted > 0; }

RobotProgram::~RobotProgram() { stop(); }

// quit, then the group's grace period, SIGTERM, another, SIGKILL.
void RobotProgram::stop() noexcept {
  if (to_ >= 0) {
    const std::string quit = "quit\n";  // best effort: the pipe is non-blocking
    [[maybe_unused]] const ssize_t n = ::write(to_, quit.data(), quit.size());
    ::close(to_);
  }
  if (from_ >= 0) ::close(from_);
  if (pid_ > 0) {
    // the shell may have exited while a program it started lives on in the group: stop the group
    const bool exited = g_interrupted <= (graceful_ ? 1 : 0) && reaped(pid_, kGraceSeconds);
    if (group_alive(pid_)) {
      ::kill(-pid_, SIGTERM);
      const auto deadline = after(kGraceSeconds);
      while ((!exited && !reaped(pid_, 0)) || group_alive(pid_)) {
        if (seconds_left(deadline) <= 0) {
          ::kill(-pid_, SIGKILL);
          break;
        }
        ::usleep(5000);
      }
    }
    if (!exited) ::waitpid(pid_, nullptr, 0);
  }
  to_ = from_ = pid_ = -1;
  if (handlers_) {
    ::sigaction(SIGINT, &saved_int_, nullptr);
    ::sigaction(SIGTERM, &saved_term_, nullptr);
    handlers_ = false;
  }
}

void RobotProgram::fail(const std::string& why) const { throw Error("robot '" + command_ + "': " + why); }
void RobotProgram::lost(const std::string& why) const {
  broken_ = true;
  fail(why);
}

void RobotProgram::send(const std::string& line, double seconds) const {
  const auto deadline = after(seconds);
  for (std::size_t done = 0; done < line.size();) {
    if (g_interrupted > (graceful_ ? 1 : 0)) lost("interrupted (SIGINT or SIGTERM)");
    const ssize_t w = ::write(to_, line.data() + done, line.size() - done);
    if (w > 0) {
      done += static_cast<std::size_t>(w);
      continue;
    }
    if (w < 0 && errno == EPIPE) {  // a failed write ends the session (review 2: it once went on for 50 steps)
      // ... unless the program answered before it ended ('echo nonsense'): that line is its answer,
      // whichever of the two came first; the next request finds the pipe closed and no answer
      for (char chunk[4096]; buffer_.size() <= (1u << 16);) {
        pollfd p{from_, POLLIN, 0};
        if (::poll(&p, 1, 0) <= 0) break;
        const ssize_t r = ::read(from_, chunk, sizeof chunk);
        if (r <= 0) break;
        buffer_.append(chunk, static_cast<std::size_t>(r));
      }
      if (buffer_.find('\n') != std::string::npos) return;
      lost("the program ended without answering '" + line.substr(0, line.size() - 1) + "' (its input is closed)");
    }
    if (w < 0 && errno != EAGAIN && errno != EINTR) lost(std::string("cannot write to the program (") + std::strerror(errno) + ")");
    const double left = seconds_left(deadline);
    pollfd p{to_, POLLOUT, 0};
    if (left <= 0 || (::poll(&p, 1, static_cast<int>(left * 1000) + 1) == 0 && seconds_left(deadline) <= 0))
      lost("did not read '" + line.substr(0, line.size() - 1) + "' within " + std::to_string(timeout_) + " s");
  }
}

std::string RobotProgram::ask(const std::string& request) const {
  if (broken_) fail("the session was lost by an earlier failure; '" + request + "' was not sent");
  const auto deadline = after(timeout_);
  send(request + "\n", timeout_);
  for (;;) {
    const auto nl = buffer_.find('\n');
    if (nl != std::string::npos) {
      std::string answer = buffer_.substr(0, nl);
      buffer_.erase(0, nl + 1);
      if (!answer.empty() && answer.back() == '\r') answer.pop_back();
      if (answer.rfind("error", 0) == 0) fail(answer + " (to '" + request + "')");
      return answer;
    }
    if (buffer_.size() > (1u << 16)) lost("answered '" + request + "' with a line over 65536 bytes");
    if (g_interrupted > (graceful_ ? 1 : 0)) lost("interrupted (SIGINT or SIGTERM)");
    const double left = seconds_left(deadline);
    pollfd p{from_, POLLIN, 0};
    const int ready = left > 0 ? ::poll(&p, 1, static_cast<int>(left * 1000) + 1) : 0;
    if (ready < 0 && errno == EINTR) continue;
    if (ready <= 0) lost("no answer to '" + request + "' within " + std::to_string(timeout_) + " s");
    char chunk[4096];
    const ssize_t r = ::read(from_, chunk, sizeof chunk);
    if (r < 0 && errno == EINTR) continue;
    if (r <= 0) lost("the program ended without answering '" + request + "'");
    buffer_.append(chunk, static_cast<std::size_t>(r));
  }
}

void RobotProgram::start(int trial) {
  const std::string a = ask("start " + std::to_string(trial));
  if (a != "ok") throw Error("robot '" + command_ + "': answered '" + a + "' to start (expected ok)");
}

void RobotProgram::goal() {
  const std::string a = ask("goal");
  if (a != "ok") throw Error("robot '" + command_ + "': answered '" + a + "' to goal (expected ok)");
}

Frame RobotProgram::sense() {
  const std::string a = ask("sense");
  const auto words = util::split(a, ' ');
  if (words.empty() || words[0] != "frame") throw Error("robot '" + command_ + "': answered '" + a + "' to sense (expected frame …)");
  Frame f;
  std::vector<std::string> paths;
  for (std::size_t i = 1; i < words.size(); ++i) {
    if (words[i].empty()) continue;
    if (words[i] == "values") {
      if (i + 1 < words.size())
        for (const auto& v : util::split(words[++i])) {
          double x = 0;
          if (!util::parse_double(v, x)) fail("sent the value '" + v + "', not a number");
          f.values.push_back(x);
        }
      continue;
    }
    paths.push_back(words[i]);
  }
  if (paths.size() != images_)
    fail("sent " + std::to_string(paths.size()) + " image(s), the model takes " + std::to_string(images_));
  if (model_) {
    last_refusal_ = read_frame_images(*model_, paths, f);  // headers checked before any pixel is decoded
    return f;
  }
  for (std::size_t i = 0; i < paths.size(); ++i) {  // collect: every frame has the first frame's shapes
    if (shapes_.size() <= i) {
      f.images.push_back(read_image(paths[i]));
      shapes_.push_back({f.images[i].width, f.images[i].height, f.images[i].channels});
      continue;
    }
    ImageShape found;
    auto img = read_image(paths[i], shapes_[i], found);
    if (!img)
      fail("sent image '" + paths[i] + "' of " + to_string(found) + "; the collection's first frame was " +
           to_string(shapes_[i]) + " (every frame of a dataset has one size)");
    f.images.push_back(std::move(*img));
  }
  return f;
}

void RobotProgram::move(const Eigen::VectorXd& c) {
  if (!c.allFinite()) fail("refused to send a move with NaN or Inf (a damaged model?)");
  std::string request = "move";
  char num[32];
  for (Eigen::Index i = 0; i < c.size(); ++i) {
    std::snprintf(num, sizeof num, " %.17g", c[i]);
    request += num;
  }
  const std::string a = ask(request);
  if (a != "done") throw Error("robot '" + command_ + "': answered '" + a + "' to move (expected done)");
}

std::optional<bool> RobotProgram::confirm() {
  if (!confirm_) return std::nullopt;
  const std::string a = ask("confirm");
  if (a == "yes") return true;
  if (a == "no") return false;
  throw Error("robot '" + command_ + "': answered '" + a + "' to confirm (expected yes or no)");
}

Eigen::VectorXd RobotProgram::pose_error() const {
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

}  // namespace eigenskill
