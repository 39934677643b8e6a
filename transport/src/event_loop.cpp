// EventLoop over poll(2) with one timerfd for all timers and a signalfd for SIGINT/SIGTERM.
#include "ncs/transport/event_loop.hpp"

#include <fmt/format.h>
#include <pthread.h>
#include <sys/signalfd.h>
#include <sys/timerfd.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <stdexcept>
#include <utility>

namespace ncs::transport {

namespace {

constexpr std::int64_t kNsPerS = 1'000'000'000;

sigset_t handled_signals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  return set;
}

}  // namespace

std::int64_t monotonic_ns() {
  timespec ts{};
  check_syscall(::clock_gettime(CLOCK_MONOTONIC, &ts), "clock_gettime(CLOCK_MONOTONIC)");
  return std::int64_t{ts.tv_sec} * kNsPerS + ts.tv_nsec;
}

EventLoop::EventLoop(Options options) : options_(std::move(options)) {
  timerfd_ = FileDescriptor(check_syscall(
      ::timerfd_create(CLOCK_MONOTONIC, TFD_NONBLOCK | TFD_CLOEXEC), "timerfd_create(event loop)"));
  if (options_.handle_signals) {
    const sigset_t set = handled_signals();
    // Blocked, so the signals queue for the signalfd instead of killing the process.
    if (const int err = ::pthread_sigmask(SIG_BLOCK, &set, &old_mask_); err != 0)
      throw_errno(err, "pthread_sigmask(block SIGINT, SIGTERM)");
    mask_changed_ = true;
    const int fd = ::signalfd(-1, &set, SFD_NONBLOCK | SFD_CLOEXEC);
    if (fd < 0) {
      const int err = errno;
      ::pthread_sigmask(SIG_SETMASK, &old_mask_, nullptr);
      throw_errno(err, "signalfd(SIGINT, SIGTERM)");
    }
    signalfd_ = FileDescriptor(fd);
  }
}

EventLoop::~EventLoop() {
  if (!mask_changed_) return;
  // Unblocking with one pending would deliver it with the default action (terminate).
  try {
    drain_signals(false);
  } catch (...) {
  }
  sigset_t unblock;
  sigemptyset(&unblock);
  for (const int signo : {SIGINT, SIGTERM})
    if (sigismember(&old_mask_, signo) == 0) sigaddset(&unblock, signo);
  ::pthread_sigmask(SIG_UNBLOCK, &unblock, nullptr);
}

void EventLoop::add_reader(int fd, std::function<void()> on_readable) {
  if (fd < 0) throw std::invalid_argument(fmt::format("EventLoop::add_reader: bad fd {}", fd));
  if (!on_readable) throw std::invalid_argument("EventLoop::add_reader: empty callback");
  const auto [it, inserted] = readers_.try_emplace(
      fd,
      Reader{next_generation_, std::make_shared<std::function<void()>>(std::move(on_readable))});
  if (!inserted)
    throw std::logic_error(fmt::format("EventLoop::add_reader: fd {} already has a reader", fd));
  ++next_generation_;
}

void EventLoop::remove_reader(int fd) { readers_.erase(fd); }

TimerId EventLoop::add_timer_at(std::int64_t deadline_ns, std::function<void()> callback) {
  if (!callback) throw std::invalid_argument("EventLoop::add_timer_at: empty callback");
  return add_timer(deadline_ns, 0, [cb = std::move(callback)](std::uint64_t) { cb(); });
}

TimerId EventLoop::add_periodic(std::int64_t first_deadline_ns, std::int64_t period_ns,
                                std::function<void(std::uint64_t missed)> callback) {
  if (period_ns <= 0)
    throw std::invalid_argument(
        fmt::format("EventLoop::add_periodic: period_ns must be > 0, got {}", period_ns));
  if (!callback) throw std::invalid_argument("EventLoop::add_periodic: empty callback");
  return add_timer(first_deadline_ns, period_ns, std::move(callback));
}

TimerId EventLoop::add_timer(std::int64_t deadline_ns, std::int64_t period_ns,
                             std::function<void(std::uint64_t)> callback) {
  const TimerId id = next_timer_id_++;
  timers_.emplace(id,
                  Timer{deadline_ns, period_ns,
                        std::make_shared<std::function<void(std::uint64_t)>>(std::move(callback))});
  heap_.push({deadline_ns, id});
  return id;
}

bool EventLoop::cancel(TimerId id) { return timers_.erase(id) > 0; }

void EventLoop::run() {
  while (!stop_requested_) run_once();
  stop_requested_ = false;
}

void EventLoop::run_until(std::int64_t deadline_ns) {
  bool reached = false;
  const TimerId id = add_timer_at(deadline_ns, [&reached] { reached = true; });
  try {
    while (!reached && !stop_requested_) run_once();
  } catch (...) {
    cancel(id);
    throw;
  }
  cancel(id);
  stop_requested_ = false;
}

void EventLoop::rearm_timerfd() {
  // Drop stale heap entries so the timerfd never wakes the loop for nothing.
  std::int64_t wanted_ns = 0;
  while (!heap_.empty()) {
    const HeapEntry& top = heap_.top();
    const auto it = timers_.find(top.id);
    if (it != timers_.end() && it->second.deadline_ns == top.deadline_ns) {
      // it_value 0 would disarm; a deadline at or before 1 ns is in the past anyway.
      wanted_ns = top.deadline_ns < 1 ? 1 : top.deadline_ns;
      break;
    }
    heap_.pop();
  }
  if (wanted_ns == armed_deadline_ns_) return;
  itimerspec spec{};
  spec.it_value.tv_sec = static_cast<time_t>(wanted_ns / kNsPerS);
  spec.it_value.tv_nsec = static_cast<long>(wanted_ns % kNsPerS);
  check_syscall(::timerfd_settime(timerfd_.get(), TFD_TIMER_ABSTIME, &spec, nullptr),
                "timerfd_settime(event loop, absolute CLOCK_MONOTONIC)");
  armed_deadline_ns_ = wanted_ns;
}

void EventLoop::run_once() {
  rearm_timerfd();

  pollfds_.clear();
  poll_generations_.clear();
  pollfds_.push_back({timerfd_.get(), POLLIN, 0});
  pollfds_.push_back({signalfd_.get(), POLLIN, 0});  // fd -1 is ignored by poll
  for (const auto& [fd, reader] : readers_) {
    pollfds_.push_back({fd, POLLIN, 0});
    poll_generations_.push_back(reader.generation);
  }

  int n = 0;
  do {
    n = ::poll(pollfds_.data(), pollfds_.size(), -1);
  } while (n < 0 && errno == EINTR);
  check_syscall(n, "poll(event loop)");

  if (pollfds_[0].revents != 0) {
    std::uint64_t expirations = 0;
    const ssize_t r = ::read(timerfd_.get(), &expirations, sizeof expirations);
    if (r < 0 && errno != EAGAIN) check_syscall(r, "read(event loop timerfd)");
    armed_deadline_ns_ = 0;  // an expired timerfd is disarmed
  }
  if (pollfds_[1].revents != 0) drain_signals(true);

  for (std::size_t i = 2; i < pollfds_.size() && !stop_requested_; ++i) {
    const pollfd& p = pollfds_[i];
    if (p.revents == 0) continue;
    const auto it = readers_.find(p.fd);
    // Removed (or removed and re-added) by an earlier callback in this round: skip it.
    if (it == readers_.end() || it->second.generation != poll_generations_[i - 2]) continue;
    if ((p.revents & POLLNVAL) != 0)
      throw std::logic_error(fmt::format(
          "EventLoop: fd {} was closed while it had a reader (remove_reader first)", p.fd));
    const auto callback = it->second.callback;  // survives remove_reader from inside
    (*callback)();
  }

  dispatch_expired_timers();
}

void EventLoop::dispatch_expired_timers() {
  const std::int64_t now_ns = monotonic_ns();
  while (!heap_.empty() && !stop_requested_) {
    const HeapEntry top = heap_.top();
    const auto it = timers_.find(top.id);
    if (it == timers_.end() || it->second.deadline_ns != top.deadline_ns) {
      heap_.pop();
      continue;
    }
    if (top.deadline_ns > now_ns) break;
    heap_.pop();
    const auto callback = it->second.callback;
    std::uint64_t missed = 0;
    if (it->second.period_ns == 0) {
      timers_.erase(it);
    } else {
      // Stay on the grid first + n * period; every grid point already behind us is a miss.
      const std::int64_t period_ns = it->second.period_ns;
      const std::int64_t late_periods = (now_ns - top.deadline_ns) / period_ns;
      missed = static_cast<std::uint64_t>(late_periods);
      const std::int64_t next_ns = top.deadline_ns + (late_periods + 1) * period_ns;
      it->second.deadline_ns = next_ns;
      heap_.push({next_ns, top.id});
    }
    (*callback)(missed);
  }
}

void EventLoop::drain_signals(bool dispatch) {
  if (!signalfd_) return;
  for (;;) {
    signalfd_siginfo info{};
    const ssize_t r = ::read(signalfd_.get(), &info, sizeof info);
    if (r < 0) {
      if (errno == EAGAIN) return;
      if (errno == EINTR) continue;
      check_syscall(r, "read(event loop signalfd)");
    }
    if (r != static_cast<ssize_t>(sizeof info)) return;
    if (!dispatch) continue;
    const int signo = static_cast<int>(info.ssi_signo);
    if (options_.on_signal)
      options_.on_signal(signo);
    else
      stop();
  }
}

}  // namespace ncs::transport
