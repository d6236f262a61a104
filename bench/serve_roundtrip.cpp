// The round trip of `eigenskill serve` as a client sees it: one 192×144 PGM path per request,
// over stdin/stdout and over a unix socket, with the time split into image decode, predict and
// the rest (I/O, JSON, the request parse). usage: serve_roundtrip EIGENSKILL_BINARY [REQUESTS]
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "frames.hpp"
#include "eigenskill/skill.hpp"

using namespace eigenskill;
using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

namespace {
double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}
double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

// Reads one line from fd (blocking).
bool read_line(int fd, std::string& buf, std::string& line) {
  for (;;) {
    const auto nl = buf.find('\n');
    if (nl != std::string::npos) {
      line = buf.substr(0, nl);
      buf.erase(0, nl + 1);
      return true;
    }
    char chunk[4096];
    const ssize_t r = ::read(fd, chunk, sizeof chunk);
    if (r <= 0) return false;
    buf.append(chunk, static_cast<std::size_t>(r));
  }
}

std::vector<double> round_trips(int in, int out, const std::string& request, int n) {
  std::vector<double> t;
  std::string buf, line;
  for (int i = 0; i < n + 50; ++i) {
    const auto t0 = Clock::now();
    if (::write(in, request.data(), request.size()) != static_cast<ssize_t>(request.size())) break;
    if (!read_line(out, buf, line)) break;
    if (i >= 50) t.push_back(std::chrono::duration<double, std::micro>(Clock::now() - t0).count());  // after warm-up
    if (line.find("\"ok\"") == std::string::npos && i == 0) std::fprintf(stderr, "answer: %s\n", line.c_str());
  }
  return t;
}

void report(const char* what, const std::vector<double>& t) {
  if (t.empty()) {
    std::printf("%-28s failed\n", what);
    return;
  }
  std::printf("%-28s median %7.1f µs   p90 %7.1f µs   (%zu requests)\n", what, median(t), percentile(t, 0.9), t.size());
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: serve_roundtrip EIGENSKILL_BINARY [REQUESTS]\n");
    return 2;
  }
  const std::string binary = argv[1];
  const int n = argc > 2 ? std::atoi(argv[2]) : 2000;
  const fs::path dir = fs::temp_directory_path() / ("eigenskill_serve_bench_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  {  // a 5-EV model of 200 frames, and one request frame as PGM
    DatasetWriter w((dir / "data").string(), {"image"}, {"dx", "dy", "dth"});
    std::mt19937_64 rng(4);
    std::uniform_real_distribution<double> u(-1, 1);
    for (int i = 0; i < 200; ++i) {
      const double x = u(rng), y = u(rng), th = u(rng);
      w.add(Frame{{bench_frame(x, y, th)}, {}}, {-x, -y, -th});
    }
    w.finish();
    SkillOptions o;
    o.eigenspace.components = 5;
    o.basis = {11, 7, 7, 5, 5};
    o.validation_folds = 0;
    SkillModel::fit(Dataset::open((dir / "data").string()), o).save((dir / "m.esk").string());
    write_image((dir / "f.pgm").string(), bench_frame(0.2, -0.1, 0.3));
  }
  const std::string model = (dir / "m.esk").string(), pgm = (dir / "f.pgm").string();

  // the split: decode and predict in this process
  const SkillModel m = SkillModel::load(model);
  Prediction p = m.make_prediction();
  std::vector<double> decode, predict;
  for (int i = 0; i < n; ++i) {
    const auto t0 = Clock::now();
    Frame f{{read_image(pgm)}, {}};
    const auto t1 = Clock::now();
    m.predict(f, p);
    const auto t2 = Clock::now();
    decode.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
    predict.push_back(std::chrono::duration<double, std::micro>(t2 - t1).count());
  }

  // over stdin/stdout
  int to[2], from[2];
  if (::pipe(to) != 0 || ::pipe(from) != 0) return 1;
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::dup2(to[0], 0);
    ::dup2(from[1], 1);
    ::close(to[1]);
    ::close(from[0]);
    ::execl(binary.c_str(), binary.c_str(), "serve", "--model", model.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  ::close(to[0]);
  ::close(from[1]);
  const auto stdio = round_trips(to[1], from[0], pgm + "\n", n);
  ::close(to[1]);
  ::waitpid(pid, nullptr, 0);

  // over a unix socket
  const std::string sock = (dir / "s.sock").string();
  const pid_t spid = ::fork();
  if (spid == 0) {
    const std::string listen = "unix:" + sock;
    ::execl(binary.c_str(), binary.c_str(), "-q", "serve", "--model", model.c_str(), "--listen", listen.c_str(),
            static_cast<char*>(nullptr));
    _exit(127);
  }
  int fd = -1;
  for (int tries = 0; tries < 200 && fd < 0; ++tries) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::strncpy(addr.sun_path, sock.c_str(), sizeof addr.sun_path - 1);
    fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
    if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) ::close(fd), fd = -1;
  }
  std::vector<double> socket;
  if (fd >= 0) socket = round_trips(fd, fd, pgm + "\n", n);
  ::close(fd);
  ::kill(spid, SIGTERM);
  ::waitpid(spid, nullptr, 0);

  std::printf("eigenskill serve, one 192x144 PGM path per request (5 EV, 11x7x7x5x5):\n");
  report("round trip, stdin/stdout", stdio);
  report("round trip, unix socket", socket);
  report("  of which: decode (PGM)", decode);
  report("  of which: predict", predict);
  std::printf("  the rest (request parse, JSON, pipe/socket I/O, scheduling): %.1f µs of the stdin round trip\n",
              stdio.empty() ? 0.0 : median(stdio) - median(decode) - median(predict));
  fs::remove_all(dir);
  return stdio.empty() || socket.empty() ? 1 : 0;
}
