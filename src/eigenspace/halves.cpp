// The online helper thread (halves.hpp, set_online_threads in eigenspace.hpp).
#include "halves.hpp"

#include <atomic>
#include <chrono>
#include <cstdint>
#include <mutex>
#include <string>
#include <thread>

#include "eigenskill/eigenspace.hpp"

namespace eigenskill {
namespace detail {
namespace {

inline void cpu_relax() noexcept {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#elif defined(__aarch64__)
  asm volatile("yield");
#endif
}

// One job at a time: a caller takes `busy`, stores the job, bumps `posted`; whoever moves
// `claimed` from posted − 1 to posted runs half 1 (the helper or, when it is late, the caller);
// the helper reports it in `finished`. The job's fields are read only by the claim's winner, and
// the caller does not return before half 1 is done, so they are never overwritten while read.
struct Helper {
  std::atomic<bool> busy{false};
  std::atomic<std::uint64_t> posted{0}, claimed{0}, finished{0};
  std::atomic<void (*)(void*, int)> fn{nullptr};
  std::atomic<void*> ctx{nullptr};
  std::atomic<bool> sleeping{false};
  std::atomic<int> threads{1};
  std::atomic<std::int64_t> spin_ns{0};

  // The thread lives as long as the process (detached: a join at exit could wait on a caller
  // that exit() interrupted); it sleeps on `posted` when idle.
  void start() {
    std::thread([this] { loop(); }).detach();
  }

  void loop() {
    using clock = std::chrono::steady_clock;
    std::uint64_t seen = posted.load();
    auto last = clock::now();
    for (unsigned polls = 0;; ++polls) {
      const std::uint64_t s = posted.load(std::memory_order_acquire);
      if (s != seen) {
        seen = s;
        std::uint64_t expected = s - 1;
        if (claimed.compare_exchange_strong(expected, s, std::memory_order_acq_rel)) {
          fn.load(std::memory_order_relaxed)(ctx.load(std::memory_order_relaxed), 1);
          finished.store(s, std::memory_order_release);
        }
        last = clock::now();
        continue;
      }
      cpu_relax();
      if (polls % 64) continue;  // the clock every 64 polls
      if (threads.load(std::memory_order_relaxed) > 1 &&
          clock::now() - last < std::chrono::nanoseconds(spin_ns.load(std::memory_order_relaxed)))
        continue;
      // Sleep. A caller stores `posted` before it reads `sleeping`, and this thread sets
      // `sleeping` before it reads `posted` (both sequentially consistent): one of them sees
      // the other, so a job is never left waiting for a thread that missed its notification.
      sleeping.store(true);
      if (posted.load() == seen) posted.wait(seen);
      sleeping.store(false);
      last = clock::now();
    }
  }
};

// Set by the first set_online_threads(2); never destroyed: the detached thread uses it until the
// process ends.
std::atomic<Helper*> g_started{nullptr};

}  // namespace

void run_halves(void (*f)(void*, int), void* c) noexcept {
  Helper* h = g_started.load(std::memory_order_acquire);
  if (!h || h->threads.load(std::memory_order_relaxed) < 2 || h->busy.exchange(true, std::memory_order_acquire)) {
    f(c, 0);
    f(c, 1);
    return;
  }
  const std::uint64_t s = h->posted.load(std::memory_order_relaxed) + 1;
  h->fn.store(f, std::memory_order_relaxed);
  h->ctx.store(c, std::memory_order_relaxed);
  h->posted.store(s);  // sequentially consistent: see Helper::loop
  if (h->sleeping.load()) h->posted.notify_one();
  f(c, 0);
  std::uint64_t expected = s - 1;
  if (h->claimed.compare_exchange_strong(expected, s, std::memory_order_acq_rel))
    f(c, 1);  // the helper was late: half 1 here
  else
    while (h->finished.load(std::memory_order_acquire) != s) cpu_relax();
  h->busy.store(false, std::memory_order_release);
}

}  // namespace detail

void set_online_threads(int threads, std::chrono::microseconds spin) {
  if (threads < 1 || threads > 2)
    throw OptionError("online threads", std::to_string(threads) +
                                            "; 1 (the caller's thread alone) or 2 (and one helper thread)");
  if (spin.count() < 0) throw OptionError("online threads", "a negative spin time; 0 or more microseconds");
  static std::mutex m;  // two first calls at once start one helper
  const std::lock_guard lock(m);
  detail::Helper* h = detail::g_started.load();
  if (!h && threads == 1) return;
  if (!h) h = new detail::Helper;
  h->spin_ns.store(std::chrono::nanoseconds(spin).count());
  h->threads.store(threads);
  if (!detail::g_started.load()) {
    h->start();
    detail::g_started.store(h);
  }
}

int online_threads() noexcept {
  const detail::Helper* h = detail::g_started.load();
  return h ? h->threads.load() : 1;
}

}  // namespace eigenskill
