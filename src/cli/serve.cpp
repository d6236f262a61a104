// eigenskill serve: the model kept loaded, one request per line, one JSON line per answer
// (docs/serve.md). Over stdin/stdout, or on a local socket with several clients at once; a
// single-threaded poll loop answers each client in the order it asked. Nothing in the loop
// blocks: every client has its own bounded output buffer written without blocking, so a client
// that does not read stalls only itself (review 2: one such client once froze every other).
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <arpa/inet.h>
#include <cerrno>
#include <climits>
#include <cstring>
#include <list>

#include "../util/text.hpp"
#include "common.hpp"

namespace eigenskill::cli {
namespace {
using Clock = std::chrono::steady_clock;
constexpr std::size_t kMaxLine = 1 << 22;      // a longer request is refused once and skipped to its newline (4 MiB: an inline 1 Mpx RGB frame)
constexpr std::size_t kMaxClients = 128;       // beyond (or nearer the open-file limit): a new connection is told so and closed
constexpr std::size_t kBurst = 8;              // requests of one client answered before the next client's turn
constexpr std::size_t kMaxUnread = 1 << 16;    // bytes read ahead of the requests being answered
constexpr std::size_t kMaxPending = 1 << 20;   // unread answers beyond this: the client's requests wait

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
  double client_timeout = 10;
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
      std::vector<std::string> paths;
      std::vector<std::vector<std::uint8_t>> inline_files;
      if (line.empty()) throw UsageError("empty request");
      if (line == "info") return util::json_text(info());
      if (line.front() == '{') {  // {"id": …, "images": [paths] | "images_base64": [files], "values": [numbers]}
        const auto j = nlohmann::ordered_json::parse(line);
        if (!j.is_object()) throw UsageError("a JSON request is an object");
        if (j.contains("id")) id = j["id"];
        for (const auto& p : j.value("images", nlohmann::ordered_json::array())) paths.push_back(p.get<std::string>());
        if (j.contains("images_base64")) {  // the image files themselves: no file system needed
          if (!paths.empty()) throw UsageError("give images (paths) or images_base64 (files), not both");
          const auto& files = j["images_base64"];
          if (!files.is_array() || files.size() != m_.image_columns().size())  // the count before any decoding
            throw UsageError("images_base64: the model takes " + std::to_string(m_.image_columns().size()) + " image(s) per frame");
          for (std::size_t i = 0; i < files.size(); ++i) {
            auto bytes = util::base64_decode(files[i].get<std::string>());
            if (!bytes) throw UsageError("images_base64[" + std::to_string(i) + "] is not base64 (RFC 4648, with '=' padding)");
            inline_files.push_back(std::move(*bytes));
            paths.push_back("images_base64[" + std::to_string(i) + "]");
          }
        }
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
          paths.push_back(words[i]);
        }
      }
      const std::string mismatch = inline_files.empty() ? read_frame_images(m_, paths, frame)  // the count before any file is read
                                                        : decode_frame_images(m_, inline_files, paths, frame);
      nlohmann::ordered_json j;
      if (mismatch.empty()) {
        m_.predict(frame, p_);
        j = prediction_json(m_, p_);
      } else {
        j = refusal_json(m_, frame.status, mismatch);
      }
      if (!id.is_null()) j["id"] = id;
      return util::json_text(j);
    } catch (const std::exception& e) {
      return error(e.what(), id);
    }
  }

  static std::string error(const std::string& why, const nlohmann::ordered_json& id = {}) {
    nlohmann::ordered_json j{{"status", "error"}, {"error", why}};
    if (!id.is_null()) j["id"] = id;
    return util::json_text(j);  // the request's bytes need not be UTF-8
  }

 private:
  nlohmann::ordered_json info() const {
    nlohmann::ordered_json shapes = nlohmann::ordered_json::array();
    for (const auto& s : m_.preprocessor().input_shapes()) shapes.push_back({s[0], s[1], s[2]});
    return {{"status", "info"},
            {"outputs", m_.output_columns()},
            {"units", m_.output_units()},
            {"images", m_.image_columns().size()},
            {"image_shapes", shapes},  // width, height, channels of each image the model takes
            {"inputs", m_.input_columns()},
            {"components", m_.controller().inputs()},
            {"novelty", nlohmann::ordered_json::parse(to_json(m_.novelty()))},  // what the model states of itself
            {"fit", nlohmann::ordered_json::parse(to_json(m_.fit_summary()))}};
  }
  SkillModel m_;
  Prediction p_;
};

// One client: its unanswered input and its unread answers.
struct Client {
  int in = -1, out = -1;
  bool socket = false;
  std::string unread;        // bytes received, not yet looked at
  std::string input;         // the request being received
  bool discarding = false;   // inside a request over kMaxLine: skipped to its newline
  std::string output;        // answers not yet written, from `written` on
  std::size_t written = 0;
  Clock::time_point stalled_since;  // the last time the client took an answer while more waited
  bool ended = false;        // the client closed its side: answer what came, then close
  std::size_t pending() const { return output.size() - written; }
};

Client client(int in, int out, bool socket) {
  Client c;
  c.in = in, c.out = out, c.socket = socket;
  return c;
}

void queue(Client& c, const std::string& answer) {
  if (c.pending() == 0) c.stalled_since = Clock::now();
  c.output += answer;
  c.output += '\n';
}

// Answers at most kBurst requests of what the client sent, the rest on its next turns: a client
// that sends a thousand requests at once holds the others up for kBurst answers, not a thousand
// (review 2: 1–2 s for everyone else). A line over kMaxLine gets one error answer and the rest of
// it, up to its newline, is skipped (never run as a request of its own).
void work(Client& c, Answerer& a) {
  std::size_t answered = 0, at = 0;
  while (answered < kBurst && c.pending() < kMaxPending && at < c.unread.size()) {
    const std::size_t nl = c.unread.find('\n', at);
    const std::string_view part = std::string_view(c.unread).substr(at, nl == std::string::npos ? std::string::npos : nl - at);
    if (!c.discarding) {
      c.input.append(part.substr(0, std::min(part.size(), kMaxLine + 1 - c.input.size())));
      if (c.input.size() > kMaxLine) {
        queue(c, Answerer::error("request longer than " + std::to_string(kMaxLine) + " bytes: skipped to its end"));
        ++answered;
        c.input.clear();
        c.discarding = true;
      }
    }
    if (nl == std::string::npos) {
      at = c.unread.size();
      break;
    }
    if (!c.discarding) queue(c, a.answer(c.input)), ++answered;
    c.input.clear();
    c.discarding = false;
    at = nl + 1;
  }
  c.unread.erase(0, at);
  if (c.ended && c.unread.empty() && !c.input.empty() && answered < kBurst) {  // a last unterminated line is a request
    if (!c.discarding) queue(c, a.answer(c.input));
    c.input.clear();
  }
}

// A request waits to be answered (poll must not sleep).
bool backlog(const Client& c) {
  return c.pending() < kMaxPending && (c.unread.find('\n') != std::string::npos || (c.ended && !c.input.empty()));
}

// Reads what the client sent; false when the connection failed.
bool receive(Client& c) {
  char chunk[16384];
  const ssize_t r = ::read(c.in, chunk, sizeof chunk);
  if (r < 0) return errno == EINTR || errno == EAGAIN || errno == EWOULDBLOCK;
  if (r == 0) c.ended = true;
  else c.unread.append(chunk, static_cast<std::size_t>(r));
  return true;
}

// Writes what the client can take now, never blocking; false when the connection failed.
bool send_some(Client& c) {
  while (c.pending()) {
    // a socket is non-blocking; stdout may be a shared pipe or terminal, so at most PIPE_BUF per
    // POLLOUT (a pipe that polls writable has room for that much: the write cannot block)
    const std::size_t n = c.socket ? c.pending() : std::min<std::size_t>(c.pending(), PIPE_BUF);
    const ssize_t w = c.socket ? ::send(c.out, c.output.data() + c.written, n, MSG_NOSIGNAL | MSG_DONTWAIT)
                               : ::write(c.out, c.output.data() + c.written, n);
    if (w < 0 && errno == EINTR) continue;
    if (w < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return true;
    if (w <= 0) return false;
    c.written += static_cast<std::size_t>(w);
    c.stalled_since = Clock::now();
    if (!c.socket) break;
  }
  if (c.written == c.output.size()) c.output.clear(), c.written = 0;
  return true;
}

int listen_on(const std::string& spec, std::string& unix_path) {
  if (spec.rfind("unix:", 0) == 0) {
    unix_path = spec.substr(5);
    sockaddr_un addr{};
    if (unix_path.empty() || unix_path.size() >= sizeof addr.sun_path || unix_path.find('\0') != std::string::npos)
      throw UsageError("--listen unix:PATH: the path must have 1.." + std::to_string(sizeof addr.sun_path - 1) + " characters");
    addr.sun_family = AF_UNIX;
    std::memcpy(addr.sun_path, unix_path.c_str(), unix_path.size() + 1);
    const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    if (fd < 0 || ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 || ::listen(fd, 64) != 0)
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
    const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    const int yes = 1;
    ::setsockopt(fd, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
    if (fd < 0 || ::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 || ::listen(fd, 64) != 0)
      throw UsageError("--listen " + spec + ": " + std::strerror(errno));
    socklen_t len = sizeof addr;
    ::getsockname(fd, reinterpret_cast<sockaddr*>(&addr), &len);
    info("serve: listening on tcp:{}:{}\n", host, ntohs(addr.sin_port));
    return fd;
  }
  throw UsageError("--listen '" + spec + "': use unix:PATH or tcp:127.0.0.1:PORT");
}

// At the open-file limit accept() fails with the connection still queued, and poll reports it
// again at once: the loop would spin. A spare descriptor, given up for a moment, takes the
// connection to tell the client and close it.
class Acceptor {
 public:
  explicit Acceptor(int server) : server_(server), spare_(::open("/dev/null", O_RDONLY | O_CLOEXEC)) {}
  ~Acceptor() {
    if (spare_ >= 0) ::close(spare_);
  }
  bool paused() const { return Clock::now() < paused_until_; }
  static void refuse(int fd, const std::string& why) {
    const std::string line = Answerer::error(why) + "\n";
    [[maybe_unused]] const ssize_t n = ::send(fd, line.data(), line.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    ::close(fd);
  }
  // A new client, or -1 (none waiting, or refused: `full`, or the open-file limit).
  int accept(bool full) {
    const int c = ::accept4(server_, nullptr, nullptr, SOCK_CLOEXEC | SOCK_NONBLOCK);
    if (c >= 0 && !full) return c;
    if (c >= 0) {
      refuse(c, "serve: too many clients at once (the limit keeps descriptors for image files); try again later");
      return -1;
    }
    if (errno != EMFILE && errno != ENFILE) return -1;
    if (spare_ >= 0) {
      ::close(spare_);
      if (const int r = ::accept4(server_, nullptr, nullptr, SOCK_CLOEXEC | SOCK_NONBLOCK); r >= 0)
        refuse(r, "serve: too many clients (the open-file limit); try again later");
      spare_ = ::open("/dev/null", O_RDONLY | O_CLOEXEC);
    }
    paused_until_ = Clock::now() + std::chrono::milliseconds(100);  // no spare: wait for a client to go
    return -1;
  }

 private:
  int server_, spare_;
  Clock::time_point paused_until_{};
};

void run(const ServeArgs& a) {
  if (!(a.client_timeout > 0)) throw UsageError("--client-timeout must be a number of seconds > 0");
  set_online_threads(a.online_threads);
  Answerer answerer(a.model);
  if (::pipe2(g_wake, O_CLOEXEC | O_NONBLOCK) != 0) throw Error("serve: cannot create a pipe");
  struct sigaction sa{};
  sa.sa_handler = on_signal;  // no SA_RESTART: a blocked call returns and the loop sees the stop
  ::sigaction(SIGTERM, &sa, nullptr);
  ::sigaction(SIGINT, &sa, nullptr);
  ::signal(SIGPIPE, SIG_IGN);  // a client that went away is a failed write, not a dead server
  std::string unix_path;
  const int server = a.listen.empty() ? -1 : listen_on(a.listen, unix_path);
  std::optional<Acceptor> acceptor;
  if (server >= 0) acceptor.emplace(server);
  std::list<Client> clients;
  // descriptors kept for the image files the requests name: at the open-file limit the clients
  // once took them all, and no request could be answered (review 2)
  rlimit files{};
  const std::size_t max_clients =
      ::getrlimit(RLIMIT_NOFILE, &files) == 0 && files.rlim_cur != RLIM_INFINITY
          ? std::clamp<std::size_t>(files.rlim_cur > 16 ? static_cast<std::size_t>(files.rlim_cur) - 16 : 1, 1, kMaxClients)
          : kMaxClients;
  if (server < 0) clients.push_back(client(STDIN_FILENO, STDOUT_FILENO, false));
  const auto timeout = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(a.client_timeout));
  std::vector<pollfd> fds;
  std::vector<Client*> polled;
  while (!g_stop) {
    fds.assign({{g_wake[0], POLLIN, 0}});
    if (server >= 0 && !acceptor->paused()) fds.push_back({server, POLLIN, 0});
    const std::size_t first = fds.size();
    polled.clear();
    int wait_ms = server >= 0 && acceptor->paused() ? 100 : -1;
    for (Client& c : clients) {
      // beyond these bounds its requests wait in the kernel
      const bool reading = !c.ended && c.pending() < kMaxPending && c.unread.size() < kMaxUnread;
      if (backlog(c)) wait_ms = 0;
      if (c.in == c.out) {
        fds.push_back({c.in, static_cast<short>((reading ? POLLIN : 0) | (c.pending() ? POLLOUT : 0)), 0});
      } else {  // stdin and stdout
        fds.push_back({reading ? c.in : -1, POLLIN, 0});
        fds.push_back({c.pending() ? c.out : -1, POLLOUT, 0});
      }
      polled.push_back(&c);
      if (c.pending() && c.socket) {
        const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(c.stalled_since + timeout - Clock::now()).count();
        wait_ms = static_cast<int>(std::clamp<long long>(left + 1, 0, wait_ms < 0 ? INT_MAX : wait_ms));
      }
    }
    if (::poll(fds.data(), fds.size(), wait_ms) < 0 && errno != EINTR) break;
    if (server >= 0 && first > 1 && (fds[1].revents & POLLIN))
      if (const int c = acceptor->accept(clients.size() >= max_clients); c >= 0) clients.push_back(client(c, c, true));
    for (std::size_t i = 0, f = first; i < polled.size(); ++i) {
      Client& c = *polled[i];
      const short in_ev = fds[f].revents, out_ev = c.in == c.out ? fds[f].revents : fds[f + 1].revents;
      f += c.in == c.out ? 1 : 2;
      bool ok = true;
      if (in_ev & (POLLIN | POLLHUP | POLLERR)) ok = receive(c);
      if (ok) work(c, answerer);
      if (ok && c.pending() && (out_ev & (POLLOUT | POLLERR | POLLHUP) || c.socket)) ok = send_some(c);
      // a client that has left answers unread for client_timeout is disconnected (sockets only:
      // stdin/stdout belong to whoever started the server)
      const bool stalled = c.socket && c.pending() && Clock::now() - c.stalled_since > timeout;
      if (stalled) info("serve: disconnected a client that read no answer for {} s\n", a.client_timeout);
      if (!ok || stalled || (c.ended && !c.pending() && c.unread.empty() && c.input.empty())) c.in = -1;  // removed below
    }
    for (auto it = clients.begin(); it != clients.end();) {
      if (it->in >= 0) {
        ++it;
        continue;
      }
      if (it->socket) ::close(it->out);
      it = clients.erase(it);
    }
    if (server < 0 && clients.empty()) break;  // stdin ended and every answer is out
  }
  for (const Client& c : clients)
    if (c.socket) ::close(c.in);
  if (server >= 0) ::close(server);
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
  s->add_option("--client-timeout", a->client_timeout,
                "seconds a socket client may leave answers unread before it is disconnected (the others are served "
                "meanwhile; past 1 MiB of unread answers its further requests wait)")
      ->capture_default_str();
  s->footer("Requests, one per line (at most 4 MiB): IMAGE [IMAGE …] [values v1,v2,…] | values v1,v2,… | "
            "{\"id\": …, \"images\": [paths] or \"images_base64\": [image files], \"values\": [..]} | info. Answers: one JSON line each, as predict --json "
            "(docs/serve.md). EOF or SIGTERM ends the server.");
  s->callback([a] { run(*a); });
}

}  // namespace eigenskill::cli
