// eigenskill serve: the model kept loaded, one request per line, one JSON line per answer
// (docs/serve.md). Over stdin/stdout, or on a local socket with several clients at once; a
// single-threaded poll loop answers each client in the order it asked.
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <arpa/inet.h>
#include <cerrno>
#include <cstring>
#include <map>

#include "../util/text.hpp"
#include "common.hpp"

namespace eigenskill::cli {
namespace {
constexpr std::size_t kMaxLine = 1 << 16;  // a request longer than this is refused

volatile sig_atomic_t g_stop = 0;
int g_wake[2] = {-1, -1};  // self-pipe: a signal wakes the poll loop
void on_signal(int) {
  g_stop = 1;
  if (g_wake[1] >= 0) {
    const ssize_t n = ::write(g_wake[1], "x", 1);
    (void)n;
  }
}

struct ServeArgs {
  std::string model, listen;
  int online_threads = 1;
};

// Answers one request line (stateless: every client shares the model and one Prediction buffer).
class Answerer {
 public:
  explicit Answerer(const std::string& path) : m_(SkillModel::load(path)), p_(m_.make_prediction()) {}

  std::string answer(std::string_view line) {
    while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.remove_suffix(1);
    nlohmann::ordered_json id;
    try {
      Frame frame;
      if (line.empty()) throw UsageError("empty request");
      if (line == "info") return info().dump();
      if (line.front() == '{') {  // {"id": …, "images": [paths], "values": [numbers]}
        const auto j = nlohmann::ordered_json::parse(line);
        if (j.contains("id")) id = j["id"];
        for (const auto& p : j.value("images", nlohmann::ordered_json::array())) frame.images.push_back(read_image(p.get<std::string>()));
        for (const auto& v : j.value("values", nlohmann::ordered_json::array())) frame.values.push_back(v.get<double>());
      } else {  // PATH [PATH …] [values v1,v2,…]
        const auto words = util::split(line, ' ');
        for (std::size_t i = 0; i < words.size(); ++i) {
          if (words[i].empty()) continue;
          if (words[i] == "values") {
            if (i + 1 >= words.size()) throw UsageError("'values' needs a comma-separated list");
            frame.values = split_numbers(words[++i], "values");
            continue;
          }
          frame.images.push_back(read_image(words[i]));
        }
      }
      if (frame.images.size() != m_.image_columns().size())
        throw UsageError("the model takes " + std::to_string(m_.image_columns().size()) + " image(s) per frame, the request gave " +
                         std::to_string(frame.images.size()));
      m_.predict(frame, p_);
      nlohmann::ordered_json j = prediction_json(m_, p_);
      if (!id.is_null()) j["id"] = id;
      return j.dump();
    } catch (const std::exception& e) {
      nlohmann::ordered_json j{{"status", "error"}, {"error", e.what()}};
      if (!id.is_null()) j["id"] = id;
      return j.dump();
    }
  }

 private:
  nlohmann::json info() const {
    return {{"status", "info"},
            {"outputs", m_.output_columns()},
            {"units", m_.output_units()},
            {"images", m_.image_columns().size()},
            {"inputs", m_.input_columns()},
            {"components", m_.controller().inputs()}};
  }
  SkillModel m_;
  Prediction p_;
};

bool write_all(int fd, const std::string& s) {
  for (std::size_t done = 0; done < s.size();) {
    const ssize_t w = ::write(fd, s.data() + done, s.size() - done);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return false;
    done += static_cast<std::size_t>(w);
  }
  return true;
}

// Splits buffered input into lines and answers each; false when the peer is gone.
bool pump(int in, int out, std::string& buf, Answerer& a) {
  char chunk[8192];
  const ssize_t r = ::read(in, chunk, sizeof chunk);
  if (r < 0 && (errno == EINTR || errno == EAGAIN)) return true;
  if (r <= 0) {  // EOF: a last unterminated line is still a request
    if (!buf.empty()) write_all(out, a.answer(buf) + "\n");
    return false;
  }
  buf.append(chunk, static_cast<std::size_t>(r));
  std::size_t start = 0, nl;
  while ((nl = buf.find('\n', start)) != std::string::npos) {
    if (!write_all(out, a.answer(std::string_view(buf).substr(start, nl - start)) + "\n")) return false;
    start = nl + 1;
  }
  buf.erase(0, start);
  if (buf.size() > kMaxLine) {
    buf.clear();
    return write_all(out, R"({"status":"error","error":"request longer than 65536 bytes"})"
                          "\n");
  }
  return true;
}

int listen_on(const std::string& spec, std::string& unix_path) {
  if (spec.rfind("unix:", 0) == 0) {
    unix_path = spec.substr(5);
    sockaddr_un addr{};
    if (unix_path.empty() || unix_path.size() >= sizeof addr.sun_path)
      throw UsageError("--listen unix:PATH: the path must have 1.." + std::to_string(sizeof addr.sun_path - 1) + " characters");
    addr.sun_family = AF_UNIX;
    std::memcpy(addr.sun_path, unix_path.c_str(), unix_path.size() + 1);
    const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd < 0 || ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 || ::listen(fd, 16) != 0)
      throw UsageError("--listen " + spec + ": " + std::strerror(errno) + " (remove a stale socket file first)");
    // once listening: the file exists from bind() on, and a connect before listen() is refused
    info("serve: listening on unix:{}\n", unix_path);
    return fd;
  }
  if (spec.rfind("tcp:", 0) == 0) {
    const auto colon = spec.rfind(':');
    const std::string host = spec.substr(4, colon - 4);
    int port = 0;
    if (colon <= 4 || !util::parse_int(spec.substr(colon + 1), port) || port < 0 || port > 65535)
      throw UsageError("--listen " + spec + ": expected tcp:127.0.0.1:PORT");
    sockaddr_in addr{};
    addr.sin_family = AF_INET;
    addr.sin_port = htons(static_cast<std::uint16_t>(port));
    if (::inet_pton(AF_INET, host.c_str(), &addr.sin_addr) != 1 || (ntohl(addr.sin_addr.s_addr) >> 24) != 127)
      throw UsageError("--listen " + spec + ": only loopback addresses (127.x.x.x) are served");
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    const int yes = 1;
    ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    if (fd < 0 || ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 || ::listen(fd, 16) != 0)
      throw UsageError("--listen " + spec + ": " + std::strerror(errno));
    socklen_t len = sizeof addr;
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
    info("serve: listening on tcp:{}:{}\n", host, ntohs(addr.sin_port));
    return fd;
  }
  throw UsageError("--listen '" + spec + "': use unix:PATH or tcp:127.0.0.1:PORT");
}

void run(const ServeArgs& a) {
  set_online_threads(a.online_threads);
  Answerer answerer(a.model);
  if (::pipe2(g_wake, O_CLOEXEC | O_NONBLOCK) != 0) throw Error("serve: cannot create a pipe");
  struct sigaction sa{};
  sa.sa_handler = on_signal;  // no SA_RESTART: a blocked read returns and the loop sees the stop
  ::sigaction(SIGTERM, &sa, nullptr);
  ::sigaction(SIGINT, &sa, nullptr);
  ::signal(SIGPIPE, SIG_IGN);  // a client that went away is a failed write, not a dead server
  if (a.listen.empty()) {
    std::string buf;
    while (!g_stop) {
      pollfd fds[2] = {{STDIN_FILENO, POLLIN, 0}, {g_wake[0], POLLIN, 0}};
      if (::poll(fds, 2, -1) < 0 && errno != EINTR) break;
      if (fds[0].revents && !pump(STDIN_FILENO, STDOUT_FILENO, buf, answerer)) break;
    }
    return;
  }
  std::string unix_path;
  const int server = listen_on(a.listen, unix_path);
  std::map<int, std::string> clients;  // fd → unanswered input
  while (!g_stop) {
    std::vector<pollfd> fds = {{server, POLLIN, 0}, {g_wake[0], POLLIN, 0}};
    for (const auto& [fd, buf] : clients) fds.push_back({fd, POLLIN, 0});
    if (::poll(fds.data(), fds.size(), -1) < 0 && errno != EINTR) break;
    if (fds[0].revents & POLLIN) {
      const int c = ::accept4(server, nullptr, nullptr, SOCK_CLOEXEC);
      if (c >= 0) clients[c];
    }
    for (std::size_t i = 2; i < fds.size(); ++i)
      if (fds[i].revents && !pump(fds[i].fd, fds[i].fd, clients[fds[i].fd], answerer)) {
        ::close(fds[i].fd);
        clients.erase(fds[i].fd);
      }
  }
  for (const auto& [fd, buf] : clients) ::close(fd);
  ::close(server);
  if (!unix_path.empty()) ::unlink(unix_path.c_str());
}
}  // namespace

void register_serve(CLI::App* s) {
  auto a = std::make_shared<ServeArgs>();
  s->add_option("--model", a->model, "model file")->required();
  s->add_option("--listen", a->listen,
                "serve a local socket instead of stdin/stdout: unix:PATH or tcp:127.0.0.1:PORT (loopback only; "
                "port 0 picks a free one)");
  s->add_option("--online-threads", a->online_threads,
                "threads per prediction: 1, or 2 to split each projection with a helper thread (same answers, "
                "bit for bit; the helper spins 1 ms after each request, then sleeps)")
      ->capture_default_str();
  s->footer("Requests, one per line: IMAGE [IMAGE …] [values v1,v2,…] | values v1,v2,… | "
            "{\"id\": …, \"images\": [..], \"values\": [..]} | info. Answers: one JSON line each, as predict --json "
            "(docs/serve.md). EOF or SIGTERM ends the server.");
  s->callback([a] { run(*a); });
}

}  // namespace eigenskill::cli
