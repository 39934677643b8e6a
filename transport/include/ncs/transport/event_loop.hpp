// Single-threaded poll(2) event loop: fd readers, CLOCK_MONOTONIC timers on one timerfd, signals.
#pragma once

#include <poll.h>
#include <signal.h>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <queue>
#include <unordered_map>
#include <vector>

#include "ncs/transport/file_descriptor.hpp"

namespace ncs::transport {

/// CLOCK_MONOTONIC now [ns]; the time base of every deadline in EventLoop.
std::int64_t monotonic_ns();

/// Identifies a timer for cancel(); never reused within one loop, never 0.
using TimerId = std::uint64_t;

/// Runs callbacks when fds become readable, at absolute CLOCK_MONOTONIC deadlines, and on
/// SIGINT/SIGTERM. Everything runs on the thread that calls run(); callbacks may add and
/// remove readers and timers, and call stop(). Not thread-safe. Blocks in poll(2) only.
class EventLoop {
 public:
  struct Options {
    /// Block SIGINT and SIGTERM (pthread_sigmask) and receive them through a signalfd. Create
    /// the loop before any other thread, so threads started later inherit the blocked mask.
    bool handle_signals = true;
    /// Called with the signal number; empty means stop().
    std::function<void(int signo)> on_signal;
  };

  EventLoop() : EventLoop(Options{}) {}
  explicit EventLoop(Options options);
  /// Restores the signal mask it changed, after discarding any SIGINT/SIGTERM still pending.
  ~EventLoop();
  EventLoop(const EventLoop&) = delete;
  EventLoop& operator=(const EventLoop&) = delete;

  /// Calls `on_readable` whenever `fd` is readable (or hung up / in error, so the reader sees
  /// EOF). One reader per fd; adding a second one for the same fd throws std::logic_error.
  void add_reader(int fd, std::function<void()> on_readable);
  /// No-op when `fd` has no reader. Call it before closing the fd.
  void remove_reader(int fd);

  /// One-shot timer at `deadline_ns` [CLOCK_MONOTONIC ns]; a past deadline fires at once.
  TimerId add_timer_at(std::int64_t deadline_ns, std::function<void()> callback);
  /// Periodic timer at first_deadline_ns + n * period_ns [ns], period_ns > 0. `missed` is how
  /// many deadlines passed unserved since the previous call (0 when on time); the schedule
  /// stays on the original grid, the missed ones are skipped rather than fired late in a burst.
  TimerId add_periodic(std::int64_t first_deadline_ns, std::int64_t period_ns,
                       std::function<void(std::uint64_t missed)> callback);
  /// Returns false when the timer already fired (one-shot), was cancelled or never existed.
  bool cancel(TimerId id);
  [[nodiscard]] std::size_t pending_timers() const { return timers_.size(); }

  /// Dispatches until stop(). A stop() before run() makes it return at once.
  void run();
  /// Dispatches until `deadline_ns` [CLOCK_MONOTONIC ns] has passed or stop() is called.
  void run_until(std::int64_t deadline_ns);
  /// Makes run()/run_until() return after the callback in progress.
  void stop() { stop_requested_ = true; }

 private:
  struct Timer {
    std::int64_t deadline_ns;
    std::int64_t period_ns;  // 0: one-shot
    // shared_ptr: the callback may cancel its own timer while it runs.
    std::shared_ptr<std::function<void(std::uint64_t)>> callback;
  };
  struct HeapEntry {
    std::int64_t deadline_ns;
    TimerId id;
    // Min-heap on (deadline, id): ties fire in creation order.
    bool operator>(const HeapEntry& o) const {
      return deadline_ns != o.deadline_ns ? deadline_ns > o.deadline_ns : id > o.id;
    }
  };
  struct Reader {
    std::uint64_t generation;  // tells a re-added reader from the one poll() saw
    std::shared_ptr<std::function<void()>> callback;
  };

  TimerId add_timer(std::int64_t deadline_ns, std::int64_t period_ns,
                    std::function<void(std::uint64_t)> callback);
  void run_once();
  void dispatch_expired_timers();
  void rearm_timerfd();
  void drain_signals(bool dispatch);

  Options options_;
  FileDescriptor timerfd_;
  FileDescriptor signalfd_;
  sigset_t old_mask_{};
  bool mask_changed_ = false;
  bool stop_requested_ = false;

  std::unordered_map<TimerId, Timer> timers_;
  // Lazy deletion: entries whose id is gone or whose deadline moved are skipped when popped.
  std::priority_queue<HeapEntry, std::vector<HeapEntry>, std::greater<>> heap_;
  TimerId next_timer_id_ = 1;
  std::int64_t armed_deadline_ns_ = 0;  // 0: timerfd disarmed

  std::map<int, Reader> readers_;
  std::uint64_t next_generation_ = 1;
  // Rebuilt per poll; members so a steady loop does not allocate.
  std::vector<pollfd> pollfds_;
  std::vector<std::uint64_t> poll_generations_;
};

}  // namespace ncs::transport
