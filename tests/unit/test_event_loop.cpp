// EventLoop: timer order and lateness, missed periods, cancel, readers, signals, stop().
#include <gtest/gtest.h>
#include <signal.h>
#include <unistd.h>

#include <cstdint>
#include <stdexcept>
#include <utility>
#include <vector>

#include "ncs/transport/event_loop.hpp"
#include "ncs/transport/file_descriptor.hpp"

using namespace ncs::transport;

namespace {

constexpr std::int64_t kMs = 1'000'000;  // [ns]
// Upper bound for any single test [ns]; a test that reaches it has failed.
constexpr std::int64_t kGuardNs = 1000 * kMs;

void busy_wait_ns(std::int64_t duration_ns) {
  const std::int64_t end_ns = monotonic_ns() + duration_ns;
  while (monotonic_ns() < end_ns) {
  }
}

}  // namespace

TEST(EventLoop, OneShotTimersFireInDeadlineOrderAndNotEarly) {
  EventLoop loop;
  const std::int64_t t0 = monotonic_ns();
  const std::vector<std::int64_t> offsets_ns{30 * kMs, 10 * kMs, 20 * kMs, 10 * kMs};
  std::vector<std::pair<std::size_t, std::int64_t>> fired;  // (index, time [ns])
  for (std::size_t i = 0; i < offsets_ns.size(); ++i)
    loop.add_timer_at(t0 + offsets_ns[i], [&fired, i] { fired.emplace_back(i, monotonic_ns()); });
  loop.run_until(t0 + 40 * kMs);

  ASSERT_EQ(fired.size(), 4u);
  // Equal deadlines keep creation order.
  EXPECT_EQ(fired[0].first, 1u);
  EXPECT_EQ(fired[1].first, 3u);
  EXPECT_EQ(fired[2].first, 2u);
  EXPECT_EQ(fired[3].first, 0u);
  for (const auto& [i, t_ns] : fired) EXPECT_GE(t_ns, t0 + offsets_ns[i]) << "timer " << i;
  EXPECT_EQ(loop.pending_timers(), 0u);
}

TEST(EventLoop, RunUntilReturnsAtItsDeadline) {
  EventLoop loop;
  const std::int64_t deadline_ns = monotonic_ns() + 5 * kMs;
  loop.run_until(deadline_ns);
  EXPECT_GE(monotonic_ns(), deadline_ns);
  EXPECT_EQ(loop.pending_timers(), 0u);
}

TEST(EventLoop, PastDeadlineFiresAtOnce) {
  EventLoop loop;
  bool fired = false;
  loop.add_timer_at(monotonic_ns() - 10 * kMs, [&] {
    fired = true;
    loop.stop();
  });
  bool guard_hit = false;
  loop.add_timer_at(monotonic_ns() + kGuardNs, [&] {
    guard_hit = true;
    loop.stop();
  });
  loop.run();
  EXPECT_TRUE(fired);
  EXPECT_FALSE(guard_hit);
}

TEST(EventLoop, PeriodicReportsMissedPeriodsWhenACallbackBlocks) {
  EventLoop loop;
  constexpr std::int64_t kPeriodNs = 5 * kMs;
  const std::int64_t first_ns = monotonic_ns() + kPeriodNs;
  struct Call {
    std::uint64_t missed;
    std::int64_t t_ns;
  };
  std::vector<Call> calls;
  loop.add_periodic(first_ns, kPeriodNs, [&](std::uint64_t missed) {
    calls.push_back({missed, monotonic_ns()});
    if (calls.size() == 2) busy_wait_ns(17 * kMs);  // 3.4 periods: deadlines 3, 4, 5 pass
    if (calls.size() == 6) loop.stop();
  });
  loop.add_timer_at(monotonic_ns() + kGuardNs, [&] { loop.stop(); });
  loop.run();

  ASSERT_EQ(calls.size(), 6u);
  // No claim about calls without the busy section: a loaded machine may deschedule the test.
  EXPECT_GE(calls[2].missed, 2u) << "three deadlines passed during the busy callback";
  // Every call serves one grid point first + g * period; the misses account for the rest.
  std::uint64_t grid = 0;
  for (std::size_t i = 0; i < calls.size(); ++i) {
    grid += (i == 0 ? 0 : 1) + calls[i].missed;
    EXPECT_GE(calls[i].t_ns, first_ns + static_cast<std::int64_t>(grid) * kPeriodNs) << i;
  }
  EXPECT_GE(grid, 7u);
}

TEST(EventLoop, CancelStopsOneShotAndPeriodicTimers) {
  EventLoop loop;
  const std::int64_t t0 = monotonic_ns();
  bool cancelled_fired = false;
  const TimerId cancelled = loop.add_timer_at(t0 + 5 * kMs, [&] { cancelled_fired = true; });
  EXPECT_TRUE(loop.cancel(cancelled));
  EXPECT_FALSE(loop.cancel(cancelled));
  EXPECT_FALSE(loop.cancel(12345));

  // Ticks count the grid points a late wake-up skipped too, and the run ends on a stopper
  // timer rather than a deadline: a machine that descheduled us for 30 ms passes as well.
  std::uint64_t ticks = 0;
  int calls_after_cancel = 0;
  TimerId periodic = 0;
  periodic = loop.add_periodic(t0 + kMs, kMs, [&](std::uint64_t missed) {
    if (ticks >= 3) ++calls_after_cancel;
    ticks += 1 + missed;
    if (ticks >= 3 && calls_after_cancel == 0) {
      EXPECT_TRUE(loop.cancel(periodic));  // from its own callback
    }
  });
  bool one_shot_fired = false;
  const TimerId one_shot = loop.add_timer_at(t0 + 2 * kMs, [&] { one_shot_fired = true; });
  loop.add_timer_at(t0 + 20 * kMs, [&] { loop.stop(); });
  loop.run_until(t0 + 60'000 * kMs);

  EXPECT_FALSE(cancelled_fired);
  EXPECT_GE(ticks, 3u);
  EXPECT_EQ(calls_after_cancel, 0);
  EXPECT_TRUE(one_shot_fired);
  EXPECT_FALSE(loop.cancel(one_shot)) << "a fired one-shot is gone";
  EXPECT_EQ(loop.pending_timers(), 0u);
}

TEST(EventLoop, CallbacksCanAddTimers) {
  EventLoop loop;
  std::vector<int> order;
  const std::int64_t t0 = monotonic_ns();
  loop.add_timer_at(t0 + 10 * kMs, [&] { order.push_back(3); });
  loop.add_timer_at(t0 + kMs, [&] {
    order.push_back(1);
    // Earlier than the pending 10 ms timer: the timerfd must be re-armed for it.
    loop.add_timer_at(t0 + 3 * kMs, [&] { order.push_back(2); });
  });
  loop.run_until(t0 + 15 * kMs);
  EXPECT_EQ(order, (std::vector<int>{1, 2, 3}));
}

TEST(EventLoop, PipeReaderRunsWhenReadable) {
  EventLoop loop;
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  const FileDescriptor read_end(fds[0]);
  const FileDescriptor write_end(fds[1]);

  const std::int64_t t0 = monotonic_ns();
  std::int64_t written_ns = 0;
  std::int64_t read_ns = 0;
  char received = 0;
  loop.add_reader(read_end.get(), [&] {
    ASSERT_EQ(::read(read_end.get(), &received, 1), 1);
    read_ns = monotonic_ns();
    loop.remove_reader(read_end.get());  // removing itself from inside is allowed
    loop.stop();
  });
  EXPECT_THROW(loop.add_reader(read_end.get(), [] {}), std::logic_error);
  loop.add_timer_at(t0 + 5 * kMs, [&] {
    written_ns = monotonic_ns();
    const char byte = 'x';
    ASSERT_EQ(::write(write_end.get(), &byte, 1), 1);
  });
  loop.add_timer_at(t0 + kGuardNs, [&] { loop.stop(); });
  loop.run();

  EXPECT_EQ(received, 'x');
  EXPECT_GT(written_ns, 0);
  EXPECT_GE(read_ns, written_ns);
}

TEST(EventLoop, SigtermStopsRunThroughTheSignalfd) {
  EventLoop loop;
  bool guard_hit = false;
  loop.add_timer_at(monotonic_ns() + kMs, [] { ::raise(SIGTERM); });
  loop.add_timer_at(monotonic_ns() + kGuardNs, [&] {
    guard_hit = true;
    loop.stop();
  });
  loop.run();  // the process would die of SIGTERM if it were not blocked and read
  EXPECT_FALSE(guard_hit);
}

TEST(EventLoop, OnSignalCallbackSeesTheSignal) {
  int seen = 0;
  EventLoop::Options options;
  EventLoop* loop_ptr = nullptr;
  options.on_signal = [&](int signo) {
    seen = signo;
    loop_ptr->stop();
  };
  EventLoop loop(options);
  loop_ptr = &loop;
  loop.add_timer_at(monotonic_ns() + kMs, [] { ::raise(SIGINT); });
  loop.add_timer_at(monotonic_ns() + kGuardNs, [&] { loop.stop(); });
  loop.run();
  EXPECT_EQ(seen, SIGINT);
}

TEST(EventLoop, StopFromInsideACallbackAndRunAgain) {
  EventLoop loop;
  int calls = 0;
  loop.add_periodic(monotonic_ns(), kMs, [&](std::uint64_t) {
    if (++calls % 3 == 0) loop.stop();
  });
  loop.add_timer_at(monotonic_ns() + kGuardNs, [&] { loop.stop(); });
  loop.run();
  EXPECT_EQ(calls, 3);
  loop.run();  // stop() is consumed by the run() it ended
  EXPECT_EQ(calls, 6);
}

TEST(EventLoop, RejectsBadArguments) {
  EventLoop loop;
  EXPECT_THROW(loop.add_periodic(monotonic_ns(), 0, [](std::uint64_t) {}), std::invalid_argument);
  EXPECT_THROW(loop.add_reader(-1, [] {}), std::invalid_argument);
}

TEST(EventLoop, CallbackExceptionsPropagateOutOfRun) {
  EventLoop loop;
  loop.add_timer_at(monotonic_ns(), [] { throw std::runtime_error("boom"); });
  EXPECT_THROW(loop.run_until(monotonic_ns() + kGuardNs), std::runtime_error);
}
