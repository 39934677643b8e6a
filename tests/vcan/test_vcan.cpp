// On a real SocketCAN stack (natively, or inside the VM of tests/vcan/vm): loopback of classic
// and FD frames with ids, values and timestamps; bad frames counted and dropped; SecOC
// forgeries and replays rejected; the bus-load model at 500 kbit/s. Each test case runs in a
// private network namespace with its own vcan0, so cases and parallel runs never meet.
#include <gtest/gtest.h>
#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <signal.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "ncs/can/can_sample_channel.hpp"
#include "ncs/can/can_socket.hpp"
#include "ncs/can/codec.hpp"
#include "ncs/core/scenario.hpp"
#include "ncs/launch/vcan.hpp"
#include "ncs/transport/event_loop.hpp"
#include "ncs/transport/netns.hpp"
#include "ncs/transport/node.hpp"

using namespace ncs;
using namespace ncs::can;
using transport::EventLoop;
using transport::header_of;
using transport::SampleKind;
using transport::SampleShape;

namespace {

constexpr std::int64_t kMs = 1'000'000;  // [ns]
constexpr std::int64_t kPeriodNs = 10 * kMs;
// t0 = 0, speed 1: plant time is CLOCK_MONOTONIC, as these tests stamp it.
const transport::RunClock kRealTime;
constexpr std::int64_t kGuardNs = 20'000 * kMs;  // waiting this long for an event is a failure
const SampleShape kCartPole{4, 1, 2};

std::int64_t realtime_ns() {
  timespec ts{};
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

class Vcan : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!transport::can_create_network_namespace())
      GTEST_SKIP() << "needs root for a private network namespace (CAP_SYS_ADMIN)";
    transport::enter_private_network_namespace();
    try {
      vcan_up("vcan0", false);
      vcan_up("vcanfd0", true);
    } catch (const VcanError& e) {
      // ctest only runs these where `ip link add type vcan` works, or inside the VM.
      if (std::getenv("NCS_IN_VM") != nullptr) FAIL() << e.what();
      GTEST_SKIP() << e.what();
    }
  }
  // Runs the loop until `done()` (checked every millisecond) or the guard deadline; false on
  // timeout.
  static bool run_until(EventLoop& loop, const std::function<bool()>& done) {
    if (done()) return true;
    const std::int64_t now = transport::monotonic_ns();
    const auto check = loop.add_periodic(now + kMs, kMs, [&](std::uint64_t) {
      if (done()) loop.stop();
    });
    loop.run_until(now + kGuardNs);
    loop.cancel(check);
    return done();
  }
};

LinkConfig can_link(const std::string& name, const std::string& iface, bool fd,
                    CanProtection protection = CanProtection::kNone, std::string key_file = "") {
  LinkConfig link;
  link.name = name;
  link.transport = "can";
  link.can.iface = iface;
  link.can.fd = fd;
  link.can.base_id = fd ? 0x190 : 0x110;
  link.can.data_id = link.can.base_id;
  link.can.protection = protection;
  link.can.key_file = std::move(key_file);
  return link;
}

SensorSample sensor(std::uint64_t k) {
  SensorSample s;
  s.header.k = k;
  s.header.t_ns = static_cast<std::int64_t>(k) * kPeriodNs;
  s.header.flags = kFlagSafeInput;
  s.y = Vector{{0.001 * static_cast<double>(k % 1000), -0.25}};
  s.u_applied = Vector{{3.5}};
  return s;
}

// The decoder's last completed sample, as the link's sample type.
template <class S>
const S& decoded(const Decoder& decoder) {
  return std::get<S>(decoder.sample().sample);
}

std::string write_key_file() {
  const std::string path = "/tmp/ncs_vcan_key_" + std::to_string(::getpid());
  std::ofstream(path) << "000102030405060708090a0b0c0d0e0f\n";
  return path;
}

// MTU of an interface in this network namespace, -1 when there is none.
int iface_mtu(const std::string& iface) {
  const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return -1;
  ifreq ifr{};
  std::snprintf(ifr.ifr_name, sizeof ifr.ifr_name, "%s", iface.c_str());
  const int ok = ::ioctl(fd, SIOCGIFMTU, &ifr);
  const int mtu = ifr.ifr_mtu;  // ifr is a union: read it before the next ioctl
  int up = 0;
  if (ok == 0 && ::ioctl(fd, SIOCGIFFLAGS, &ifr) == 0) up = ifr.ifr_flags & IFF_UP;
  ::close(fd);
  if (ok < 0) return -1;
  return up ? mtu : -2;  // -2: there, but down
}

std::string read_file(const std::string& path) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// Runs a shell command, returns its exit status and its output (stdout and stderr).
int shell(const std::string& command, std::string& output) {
  const std::string out_file = "/tmp/ncs_vcan_shell_" + std::to_string(::getpid());
  const int status = std::system((command + " >" + out_file + " 2>&1").c_str());
  output = read_file(out_file);
  std::remove(out_file.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// The frame of one `candump -L` line: "(stamp) iface ID#DATA", CAN FD "ID##<flags>DATA";
// nullopt for anything else.
std::optional<Frame> parse_candump_line(const std::string& line) {
  std::istringstream fields(line);
  std::string stamp, iface, text;
  if (!(fields >> stamp >> iface >> text)) return std::nullopt;
  const auto hash = text.find('#');
  if (hash == std::string::npos || hash == 0) return std::nullopt;
  Frame f;
  f.id = static_cast<std::uint32_t>(std::stoul(text.substr(0, hash), nullptr, 16));
  std::string hex = text.substr(hash + 1);
  if (!hex.empty() && hex[0] == '#') {  // CAN FD: a second '#' and one hex digit of flags
    f.fd = true;
    hex = hex.size() >= 2 ? hex.substr(2) : "";
  }
  if (hex.size() % 2 != 0 || hex.size() / 2 > f.data.size()) return std::nullopt;
  f.len = static_cast<std::uint8_t>(hex.size() / 2);
  for (std::size_t i = 0; i < f.len; ++i)
    f.data[i] = static_cast<std::uint8_t>(std::stoul(hex.substr(2 * i, 2), nullptr, 16));
  return f;
}

std::int64_t counter(const transport::SampleChannel& ch, const std::string& name) {
  transport::Counters c;
  ch.append_counters("", c);
  for (const auto& [n, v] : c)
    if (n == name) return v;
  ADD_FAILURE() << "no counter " << name;
  return -1;
}

}  // namespace

TEST_F(Vcan, RawLoopbackClassicAndFdWithTimestamps) {
  for (const bool fd : {false, true}) {
    const std::string iface = fd ? "vcanfd0" : "vcan0";
    CanSocket tx(iface, {.fd = fd, .ids = {}});
    CanSocket rx(iface, {.fd = fd, .ids = {0x123, 0x7FF}});
    const std::int64_t before = realtime_ns();
    Frame a;
    a.id = 0x123;
    a.fd = fd;
    a.len = fd ? 64 : 8;
    for (std::size_t i = 0; i < a.len; ++i) a.data[i] = static_cast<std::uint8_t>(i * 7 + 1);
    Frame ignored = a;
    ignored.id = 0x124;  // not in the filter
    Frame b = a;
    b.id = 0x7FF;
    b.len = fd ? 12 : 3;
    ASSERT_TRUE(tx.send(a, transport::monotonic_ns()));
    ASSERT_TRUE(tx.send(ignored, transport::monotonic_ns()));
    ASSERT_TRUE(tx.send(b, transport::monotonic_ns()));
    const std::int64_t after = realtime_ns();
    // vcan delivers synchronously inside write(): both frames are queued by now.
    auto first = rx.receive();
    auto second = rx.receive();
    ASSERT_TRUE(first && second) << iface;
    EXPECT_FALSE(rx.receive().has_value()) << "the filter let 0x124 through";
    EXPECT_EQ(first->frame.id, 0x123u);
    EXPECT_EQ(first->frame.fd, fd);
    EXPECT_EQ(first->frame.len, a.len);
    EXPECT_TRUE(std::equal(a.data.begin(), a.data.begin() + a.len, first->frame.data.begin()));
    EXPECT_EQ(second->frame.id, 0x7FFu);
    EXPECT_EQ(second->frame.len, b.len);
    for (const auto& r : {*first, *second}) {
      EXPECT_GE(r.timestamp_ns, before);
      EXPECT_LE(r.timestamp_ns, after);
    }
    EXPECT_LE(first->timestamp_ns, second->timestamp_ns);
    EXPECT_EQ(tx.counters().frames_sent, 3u);
    EXPECT_EQ(rx.counters().frames_received, 2u);
  }
}

TEST_F(Vcan, FdSocketOnAClassicInterfaceIsRefusedWithAHint) {
  try {
    CanSocket s("vcan0", {.fd = true, .ids = {}});
    FAIL() << "an FD socket opened on an MTU 16 interface";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("vcan0 has MTU 16"), std::string::npos) << e.what();
  }
  try {
    CanSocket s("nosuchcan", {});
    FAIL() << "opened a missing interface";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("nosuchcan does not exist"), std::string::npos)
        << e.what();
  }
}

TEST_F(Vcan, SampleChannelLoopbackClassicAndFd) {
  for (const bool fd : {false, true}) {
    for (const auto protection :
         {CanProtection::kNone, CanProtection::kE2e, CanProtection::kSecoc}) {
      const std::string key = write_key_file();
      const auto link = can_link("sensor", fd ? "vcanfd0" : "vcan0", fd, protection,
                                 protection == CanProtection::kSecoc ? key : "");
      EventLoop loop(EventLoop::Options{.handle_signals = false, .on_signal = {}});
      CanSampleChannel tx(link, SampleKind::kSensor, kCartPole, kPeriodNs, loop);
      CanSampleChannel rx(link, SampleKind::kSensor, kCartPole, kPeriodNs, loop);
      std::vector<SensorSample> got;
      rx.on<SensorSample>([&](const SensorSample& s, std::int64_t) { got.push_back(s); });
      const int n = 600;  // k wraps past 255 twice
      for (int k = 0; k < n; ++k) {
        ASSERT_TRUE(tx.send({sensor(static_cast<std::uint64_t>(k))}));
        if (k % 50 == 49) {
          ASSERT_TRUE(run_until(loop, [&] { return static_cast<int>(got.size()) == k + 1; }));
        }
      }
      ASSERT_EQ(got.size(), static_cast<std::size_t>(n));
      for (int k = 0; k < n; ++k) {
        const auto& s = got[static_cast<std::size_t>(k)];
        EXPECT_EQ(s.header.k, static_cast<std::uint64_t>(k));
        EXPECT_EQ(s.header.t_ns, k * kPeriodNs);
        EXPECT_EQ(s.header.flags, kFlagSafeInput);
        EXPECT_NEAR(s.y(0), 0.001 * (k % 1000), fd ? 1e-7 : 1e-9);
        EXPECT_DOUBLE_EQ(s.y(1), -0.25);
        EXPECT_DOUBLE_EQ(s.u_applied(0), 3.5);
      }
      EXPECT_EQ(rx.rejected(), 0u);
      EXPECT_EQ(counter(tx, "frames_sent"), n * (fd ? 1 : 2));
      EXPECT_GT(rx.last_sample_timestamp_ns(), 0);
      std::remove(key.c_str());
    }
  }
}

TEST_F(Vcan, BadFramesAreCountedAndDropped) {
  const auto link = can_link("sensor", "vcan0", false, CanProtection::kE2e);
  EventLoop loop(EventLoop::Options{.handle_signals = false, .on_signal = {}});
  CanSampleChannel rx(link, SampleKind::kSensor, kCartPole, kPeriodNs, loop);
  std::vector<SensorSample> got;
  rx.on<SensorSample>([&](const SensorSample& s, std::int64_t) { got.push_back(s); });
  Encoder enc(LinkLayout(link.can, SampleKind::kSensor, kCartPole), std::nullopt);
  CanSocket raw("vcan0", {});
  const auto now = transport::monotonic_ns();

  auto good = enc.encode(sensor(1));
  Frame short_frame = good[0];
  short_frame.len = 6;  // wrong length
  Frame unknown = good[0];
  unknown.id = 0x115;  // in the link's block, not used by the sensor's two frames
  Frame corrupt = good[1];
  corrupt.data[6] ^= 0x40;  // bad CRC
  Frame other = good[0];
  other.id = 0x300;  // another link's id: the kernel filter keeps it out entirely
  for (const Frame& f : {short_frame, unknown, corrupt, other}) ASSERT_TRUE(raw.send(f, now));
  for (const Frame& f : good) ASSERT_TRUE(raw.send(f, now));
  auto repeated = good;  // the same counter again
  for (const Frame& f : repeated) ASSERT_TRUE(raw.send(f, now));
  ASSERT_TRUE(run_until(loop, [&] { return counter(rx, "frames_received") == 7; }));
  EXPECT_EQ(got.size(), 1u);
  EXPECT_EQ(counter(rx, "wrong_length"), 1);
  EXPECT_EQ(counter(rx, "unknown_id"), 1);
  EXPECT_EQ(counter(rx, "bad_crc"), 1);
  EXPECT_EQ(counter(rx, "repeated"), 2);
  EXPECT_EQ(rx.rejected(), 5u);
}

// 10^5 frames from a sender without the key: every one rejected and counted, the genuine
// stream interleaved with them all delivered, and a replayed genuine frame refused as not fresh.
// A forgery passes a 24-bit MAC with probability 2^-24: P(any of 10^5) = 0.6 %; the forger's
// seed is fixed and the interleaving deterministic, so the outcome does not vary between runs.
// The channels' period is 1 s, so the genuine stream (one sample per batch) stays ahead of the
// receiver's clock bound and no forgery gets resync candidates: the MAC checks per forgery,
// and so the outcome, do not depend on how fast this machine runs (the resync's own forgery
// bound is SecocResyncsAfterATenSecondOutage's and test_can_codec's business).
TEST_F(Vcan, SecocRejectsForgeriesAndReplays) {
  const std::string key = write_key_file();
  const auto link = can_link("sensor", "vcan0", false, CanProtection::kSecoc, key);
  EventLoop loop(EventLoop::Options{.handle_signals = false, .on_signal = {}});
  constexpr std::int64_t kSlowPeriodNs = 1000 * kMs;
  CanSampleChannel genuine(link, SampleKind::kSensor, kCartPole, kSlowPeriodNs, loop);
  CanSampleChannel rx(link, SampleKind::kSensor, kCartPole, kSlowPeriodNs, loop);
  std::vector<std::uint64_t> got;
  rx.on<SensorSample>([&](const SensorSample& s, std::int64_t) { got.push_back(s.header.k); });
  CanSocket forger("vcan0", {});
  CanSocket tap("vcan0", {.fd = false, .ids = {0x110, 0x111}, .receive_buffer_bytes = 8 << 20});
  std::mt19937_64 rng(20260101);

  // Batches small enough for the receiver's socket buffer: a flood beyond it is dropped by the
  // kernel (counted as kernel_drops), which would hide frames from the MAC check.
  const int forged_total = 100'000, batch = 200;
  std::uint64_t k = 0;
  std::vector<Frame> captured;  // the genuine frames, as a bus tap saw them
  for (int sent = 0; sent < forged_total; sent += batch) {
    while (tap.receive()) {
    }  // the previous batch's forgeries
    ASSERT_TRUE(genuine.send({sensor(k)}));
    for (int i = 0; i < 2; ++i) {
      auto f = tap.receive();
      ASSERT_TRUE(f.has_value());
      captured.push_back(f->frame);
    }
    ++k;
    for (int i = 0; i < batch; ++i) {
      Frame f;
      f.id = 0x110 + static_cast<std::uint32_t>(rng() % 2);
      f.len = 8;
      for (std::size_t b = 0; b < 8; ++b) f.data[b] = static_cast<std::uint8_t>(rng());
      ASSERT_TRUE(forger.send(f, transport::monotonic_ns()));
    }
    const auto expected = static_cast<std::int64_t>(sent + batch);
    ASSERT_TRUE(run_until(loop,
                          [&] {
                            return counter(rx, "auth_failures") + counter(rx, "not_fresh") >=
                                       expected &&
                                   got.size() == k;
                          }))
        << "after " << sent + batch << " forged frames: " << counter(rx, "auth_failures")
        << " auth failures, " << got.size() << " of " << k << " genuine samples";
  }
  EXPECT_EQ(counter(rx, "auth_failures"), forged_total);
  EXPECT_EQ(counter(rx, "not_fresh"), 0);
  EXPECT_EQ(counter(rx, "resync_attempts"), 0);
  EXPECT_EQ(counter(rx, "kernel_drops"), 0);
  ASSERT_EQ(got.size(), k);  // no genuine sample rejected
  for (std::uint64_t i = 0; i < k; ++i) EXPECT_EQ(got[i], i);

  // Replay the last genuine sample's frames and one from 10 samples back: authentic, not fresh.
  ASSERT_GE(captured.size(), 4u);
  for (const Frame& f :
       {captured[captured.size() - 2], captured.back(), captured[captured.size() - 20]})
    ASSERT_TRUE(forger.send(f, transport::monotonic_ns()));
  ASSERT_TRUE(run_until(loop, [&] { return counter(rx, "not_fresh") == 3; }));
  EXPECT_EQ(got.size(), k);
  // And the genuine stream goes on.
  ASSERT_TRUE(genuine.send({sensor(k)}));
  ASSERT_TRUE(run_until(loop, [&] { return got.size() == k + 1; }));
  std::remove(key.c_str());
}

// A 10 s outage of a 100 Hz SecOC link in real time, classic (vcan0) and CAN FD (vcanfd0)
// side by side: an ingress filter (tc matchall drop) takes every frame off each bus before any
// socket sees it, while the senders, paced by the clock through the nodes' ImpairedPublisher
// (500 kbit/s cap), go on unaware. Every sample sent before and after the cut must arrive,
// the first one after it already (one resync per id); a decoder without the receiver's clock
// bound, fed from a tap on the same bus, shows the old limit (nothing after the outage). Then
// replays from before and after the outage and random forgeries are all refused and the
// stream goes on.
TEST_F(Vcan, SecocResyncsAfterATenSecondOutage) {
  std::string out;
  if (shell("tc qdisc add dev vcan0 ingress && tc qdisc add dev vcanfd0 ingress", out) != 0) {
    if (std::getenv("NCS_IN_VM") != nullptr) FAIL() << "tc qdisc ingress: " << out;
    GTEST_SKIP() << "no ingress qdisc here (tc, sch_ingress): " << out;
  }
  const std::string key = write_key_file();
  EventLoop loop(EventLoop::Options{.handle_signals = false, .on_signal = {}});
  struct Side {
    LinkConfig link;
    std::unique_ptr<CanSampleChannel> tx, rx;
    std::unique_ptr<transport::ImpairedPublisher> publisher;
    std::unique_ptr<CanSocket> tap, injector;
    std::vector<std::uint64_t> got;
    std::int64_t first_after_ns = 0;  // CLOCK_MONOTONIC when the first sample after the cut came
  };
  std::vector<Side> sides(2);
  for (std::size_t i = 0; i < sides.size(); ++i) {
    const bool fd = i == 1;
    Side& side = sides[i];
    side.link = can_link("sensor", fd ? "vcanfd0" : "vcan0", fd, CanProtection::kSecoc, key);
    side.link.impair.rate_bps = 500'000;
    side.tx = std::make_unique<CanSampleChannel>(side.link, SampleKind::kSensor, kCartPole,
                                                 kPeriodNs, loop);
    side.rx = std::make_unique<CanSampleChannel>(side.link, SampleKind::kSensor, kCartPole,
                                                 kPeriodNs, loop);
    side.publisher =
        std::make_unique<transport::ImpairedPublisher>(*side.tx, loop, side.link, 1, kRealTime);
    std::vector<std::uint32_t> ids;
    for (int f = 0; f < LinkLayout(side.link.can, SampleKind::kSensor, kCartPole).frames(); ++f)
      ids.push_back(side.link.can.base_id + static_cast<std::uint32_t>(f));
    side.tap = std::make_unique<CanSocket>(
        side.link.can.iface,
        CanSocketOptions{.fd = fd, .ids = ids, .receive_buffer_bytes = 8 << 20});
    CanSocketOptions injector;
    injector.fd = fd;
    side.injector = std::make_unique<CanSocket>(side.link.can.iface, injector);
  }
  // Sample 0's instant, after the links opened (as in a run: links open before START).
  const std::int64_t t0 = transport::monotonic_ns() + 200 * kMs;

  // The clock gives k; a period the loop missed (a loaded machine, the tc commands) is not
  // sent, and `sent_*` say which were. 50 samples on the bus, then the cut until the clock
  // is 1000 samples (10 s) past the last one sent, then 100 samples after it.
  constexpr std::uint64_t kBefore = 50, kOutage = 1000, kAfter = 100;
  std::vector<std::uint64_t> sent_before, sent_after;
  std::uint64_t sent_during = 0;
  std::int64_t back_ns = 0;
  bool cut = false, back = false, tc_ok = true;
  std::uint64_t next_k = 0;
  for (Side& side : sides) {
    side.rx->on<SensorSample>([&side, &back](const SensorSample& sample, std::int64_t) {
      side.got.push_back(sample.header.k);
      if (back && side.first_after_ns == 0) side.first_after_ns = transport::monotonic_ns();
    });
  }
  const auto tick = loop.add_periodic(t0, kPeriodNs, [&](std::uint64_t) {
    const auto k = static_cast<std::uint64_t>((transport::monotonic_ns() - t0) / kPeriodNs);
    if (k < next_k || sent_after.size() >= kAfter) return;
    if (sent_before.size() >= kBefore && !cut) {
      cut = true;
      tc_ok = tc_ok && shell(
                           "tc filter add dev vcan0 parent ffff: matchall action drop && "
                           "tc filter add dev vcanfd0 parent ffff: matchall action drop",
                           out) == 0;
      return;  // this period is spent; the clock decides the next sample
    }
    if (cut && !back && k > sent_before.back() + kOutage) {
      back = true;
      tc_ok = tc_ok && shell(
                           "tc filter del dev vcan0 parent ffff: && "
                           "tc filter del dev vcanfd0 parent ffff:",
                           out) == 0;
      back_ns = transport::monotonic_ns();
      return;
    }
    for (Side& side : sides) side.publisher->send(sensor(k), transport::monotonic_ns());
    if (back)
      sent_after.push_back(k);
    else if (cut)
      ++sent_during;
    else
      sent_before.push_back(k);
    next_k = k + 1;
  });
  // Real time: 10 s of outage and about 1.5 s around it, more on a loaded machine.
  const std::int64_t guard = transport::monotonic_ns() + 120'000 * kMs;
  const auto all_in = [&] {
    const std::size_t n = sent_before.size() + sent_after.size();
    return sent_after.size() >= kAfter && sides[0].got.size() == n && sides[1].got.size() == n;
  };
  while (!all_in() && transport::monotonic_ns() < guard)
    loop.run_until(transport::monotonic_ns() + 10 * kMs);
  loop.cancel(tick);
  ASSERT_TRUE(all_in()) << "classic " << sides[0].got.size() << ", FD " << sides[1].got.size()
                        << " of " << sent_before.size() + sent_after.size() << " samples ("
                        << sent_during << " sent during the cut); tc " << (tc_ok ? "ok" : out);
  ASSERT_TRUE(tc_ok) << out;
  ASSERT_GT(sent_after.front() - sent_before.back(), kOutage);  // the outage: over 10 s
  ASSERT_GE(sent_during, 100u);                                 // the senders went on through it

  std::vector<std::uint64_t> expected = sent_before;
  expected.insert(expected.end(), sent_after.begin(), sent_after.end());
  for (std::size_t i = 0; i < sides.size(); ++i) {
    Side& side = sides[i];
    const char* kind = i == 1 ? "FD" : "classic";
    EXPECT_EQ(side.got, expected) << kind;
    const auto frames = LinkLayout(side.link.can, SampleKind::kSensor, kCartPole).frames();
    // One resync per id after the cut, and after any gap of 128 or more a stalled loop left.
    std::int64_t long_gaps = 0;
    for (std::size_t j = 1; j < expected.size(); ++j)
      if (expected[j] - expected[j - 1] >= 128) ++long_gaps;
    EXPECT_EQ(counter(*side.rx, "resyncs"), frames * long_gaps) << kind;
    EXPECT_EQ(counter(*side.rx, "auth_failures"), 0) << kind;
    EXPECT_EQ(counter(*side.rx, "not_fresh"), 0) << kind;
    EXPECT_EQ(counter(*side.rx, "kernel_drops"), 0) << kind;
    // The same bus through a decoder without the clock bound: nothing after the outage.
    Decoder plain(LinkLayout(side.link.can, SampleKind::kSensor, kCartPole), kPeriodNs,
                  read_key_file(key));
    std::vector<Frame> captured;
    int plain_after = 0, plain_before = 0;
    while (auto r = side.tap->receive()) {
      captured.push_back(r->frame);
      if (plain.accept(r->frame) == FrameVerdict::kSample)
        ++(header_of(plain.sample().sample).k >= sent_after.front() ? plain_after : plain_before);
    }
    EXPECT_EQ(captured.size(), expected.size() * static_cast<std::size_t>(frames)) << kind;
    EXPECT_GT(plain_before, 0) << kind;
    EXPECT_EQ(plain_after, 0) << kind << ": the outage was short enough for the nearest value";
    const auto lost = sent_after.front() - sent_before.back() - 1;
    std::printf(
        "%s: %llu samples lost in the cut (%.2f s); the first after it (k %llu) accepted %.1f ms "
        "after the bus came back, all %zu after it accepted; resyncs %lld, %lld extra MAC "
        "checks\n",
        kind, static_cast<unsigned long long>(lost), static_cast<double>(lost) * 0.01,
        static_cast<unsigned long long>(sent_after.front()),
        static_cast<double>(side.first_after_ns - back_ns) * 1e-6, sent_after.size(),
        static_cast<long long>(counter(*side.rx, "resyncs")),
        static_cast<long long>(counter(*side.rx, "resync_attempts")));

    // Replays of everything the tap saw and random forgeries: all refused.
    const auto before_counts = counter(*side.rx, "auth_failures") + counter(*side.rx, "not_fresh");
    std::mt19937_64 rng(99 + i);
    int injected = 0;
    for (const Frame& f : captured) {
      ASSERT_TRUE(side.injector->send(f, transport::monotonic_ns()));
      ++injected;
    }
    for (int n = 0; n < 1000; ++n) {
      Frame f = captured[static_cast<std::size_t>(n) % captured.size()];
      for (std::size_t b = 0; b < f.len; ++b) f.data[b] = static_cast<std::uint8_t>(rng());
      ASSERT_TRUE(side.injector->send(f, transport::monotonic_ns()));
      ++injected;
      if (n % 200 == 199) {  // within the receiver's socket buffer
        ASSERT_TRUE(run_until(loop, [&] {
          return counter(*side.rx, "auth_failures") + counter(*side.rx, "not_fresh") +
                     counter(*side.rx, "malformed") - before_counts >=
                 injected;
        }));
      }
    }
    ASSERT_TRUE(run_until(loop, [&] {
      return counter(*side.rx, "auth_failures") + counter(*side.rx, "not_fresh") +
                 counter(*side.rx, "malformed") - before_counts ==
             injected;
    })) << kind;
    EXPECT_EQ(side.got.size(), expected.size()) << kind << ": an injected frame was accepted";
    EXPECT_EQ(counter(*side.rx, "malformed"), 0) << kind;  // MAC first: nothing reached layout
    EXPECT_EQ(counter(*side.rx, "resyncs"), frames * long_gaps) << kind;
    // And the genuine stream goes on.
    const auto k = static_cast<std::uint64_t>((transport::monotonic_ns() - t0) / kPeriodNs);
    ASSERT_TRUE(side.tx->send({sensor(k)}));
    ASSERT_TRUE(run_until(loop, [&] { return side.got.size() == expected.size() + 1; })) << kind;
    EXPECT_EQ(side.got.back(), k) << kind;
  }
  std::remove(key.c_str());
}

// REFERENCE.md §5: at 500 kbit/s about 3,700-4,500 classic 8-byte frames/s. The actuation link
// (one 8-byte frame per sample) offered far faster than the bus carries, through the same
// ImpairedPublisher the nodes use, with its rate cap at the bus bit rate: the receiver's kernel
// timestamps give the delivered frame rate.
TEST_F(Vcan, BusLoadAt500kbitMatchesReference) {
  auto link = can_link("actuation", "vcan0", false);
  link.can.base_id = 0x100;
  link.impair.rate_bps = 500'000;
  EventLoop loop(EventLoop::Options{.handle_signals = false, .on_signal = {}});
  CanSampleChannel tx(link, SampleKind::kActuation, kCartPole, kPeriodNs, loop);
  CanSampleChannel rx(link, SampleKind::kActuation, kCartPole, kPeriodNs, loop);
  std::vector<std::int64_t> stamps;
  rx.subscribe(
      [&](const transport::LinkMessage&) { stamps.push_back(rx.last_sample_timestamp_ns()); });
  transport::ImpairedPublisher publisher(tx, loop, link, 1, kRealTime);
  const int frames = 2000;  // about 0.54 s of bus time
  // Offered all at once, a little ahead, so the first frame is not late behind the setup.
  const std::int64_t t0 = transport::monotonic_ns() + 200 * kMs;
  for (int k = 0; k < frames; ++k) {
    ActuationSample s;
    s.header.k = static_cast<std::uint64_t>(k);
    s.u = Vector{{0.5}};
    publisher.send(s, t0);  // all offered at once: the cap serialises them
  }
  ASSERT_TRUE(run_until(loop, [&] { return static_cast<int>(stamps.size()) == frames; }))
      << stamps.size() << " of " << frames << ", kernel drops " << counter(rx, "kernel_drops");
  const double seconds = static_cast<double>(stamps.back() - stamps.front()) * 1e-9;
  const double rate = (frames - 1) / seconds;
  const double modelled = 500'000.0 / 136.0;  // 135 bits worst-case stuffed, rounded to bytes
  RecordProperty("frames_per_second", std::to_string(rate));
  std::printf("delivered %.0f frames/s at 500 kbit/s (worst-case stuffing model: %.0f)\n", rate,
              modelled);
  EXPECT_NEAR(rate, 3704.0, 0.10 * 3704.0);  // REFERENCE.md §5, 135-bit frames
  EXPECT_GE(rate, 3700 * 0.9);
  EXPECT_LE(rate, 4500 * 1.1);
}

// The `ncs vcan` subcommand itself: create, reconfigure, remove, and refuse what is not CAN.
TEST_F(Vcan, NcsVcanUpDownCommand) {
  const std::string ncs = std::string(NCS_BINARY_DIR) + "/bin/ncs";
  std::string out;
  ASSERT_EQ(shell(ncs + " vcan up --fd ncsa ncsb", out), 0) << out;
  EXPECT_NE(out.find("ncsa: up, CAN FD (MTU 72)"), std::string::npos) << out;
  EXPECT_EQ(iface_mtu("ncsb"), 72);
  ASSERT_EQ(shell(ncs + " vcan up ncsa", out), 0) << out;  // exists: reconfigured to classic
  EXPECT_EQ(iface_mtu("ncsa"), 16);                        // and up
  EXPECT_EQ(shell(ncs + " vcan up lo", out), 1);
  EXPECT_NE(out.find("exists and is not CAN"), std::string::npos) << out;
  EXPECT_EQ(shell(ncs + " vcan down lo", out), 1);
  ASSERT_EQ(shell(ncs + " vcan down ncsa ncsb", out), 0) << out;
  EXPECT_NE(out.find("ncsa: removed"), std::string::npos) << out;
  EXPECT_EQ(iface_mtu("ncsa"), -1);
  ASSERT_EQ(shell(ncs + " vcan down ncsa", out), 0) << out;
  EXPECT_NE(out.find("ncsa: not present"), std::string::npos) << out;
  EXPECT_NE(shell(ncs + " vcan sideways ncsa", out), 0);
}

// candump (can-utils) records what the channel sends; each frame decodes with the codec and,
// where cantools is installed (NCS_CANTOOLS_PYTHON, else the build's pyenv, else python3), with
// msgs/ncs.dbc to the same values.
TEST_F(Vcan, CandumpLogDecodesWithTheDbc) {
  if (std::system("command -v candump >/dev/null") != 0)
    FAIL() << "candump missing (Debian package can-utils)";
  const std::string log = "/tmp/ncs_vcan_candump_" + std::to_string(::getpid()) + ".log";
  const pid_t candump = ::fork();
  ASSERT_GE(candump, 0);
  if (candump == 0) {
    ::execlp("sh", "sh", "-c", ("exec candump -L vcan0,110:7F0 > " + log).c_str(), nullptr);
    _exit(127);
  }
  const auto link = can_link("sensor", "vcan0", false, CanProtection::kE2e);
  EventLoop loop(EventLoop::Options{.handle_signals = false, .on_signal = {}});
  CanSampleChannel tx(link, SampleKind::kSensor, kCartPole, kPeriodNs, loop);
  // Synchronise on candump's own output: probe on an unused id of the block until it logs.
  CanSocket probe("vcan0", {});
  Frame marker;
  marker.id = 0x11F;
  marker.len = 1;
  const std::int64_t guard = transport::monotonic_ns() + kGuardNs;
  while (read_file(log).find("11F#") == std::string::npos) {
    ASSERT_LT(transport::monotonic_ns(), guard) << "candump logged nothing";
    ASSERT_TRUE(probe.send(marker, transport::monotonic_ns()));
    loop.run_until(transport::monotonic_ns() + 2 * kMs);
  }
  const int n = 20;
  for (int k = 0; k < n; ++k) ASSERT_TRUE(tx.send({sensor(static_cast<std::uint64_t>(k))}));
  marker.data[0] = 0xEE;  // the end
  ASSERT_TRUE(probe.send(marker, transport::monotonic_ns()));
  while (read_file(log).find("11F#EE") == std::string::npos) {
    ASSERT_LT(transport::monotonic_ns(), guard) << "candump did not log the end marker";
    loop.run_until(transport::monotonic_ns() + 2 * kMs);
  }
  ::kill(candump, SIGINT);
  int status = 0;
  ::waitpid(candump, &status, 0);

  // Our own decoder over candump's text.
  Decoder dec(LinkLayout(link.can, SampleKind::kSensor, kCartPole), kPeriodNs, std::nullopt);
  std::istringstream lines(read_file(log));
  std::string line;
  int samples = 0, frames = 0;
  while (std::getline(lines, line)) {
    const auto parsed = parse_candump_line(line);
    ASSERT_TRUE(parsed.has_value()) << line;
    const Frame& f = *parsed;
    if (f.id == 0x11F) continue;
    ++frames;
    if (dec.accept(f) == FrameVerdict::kSample) {
      const auto& got = decoded<SensorSample>(dec);
      EXPECT_EQ(got.header.k, static_cast<std::uint64_t>(samples));
      EXPECT_DOUBLE_EQ(got.y(0), sensor(got.header.k).y(0));
      ++samples;
    }
  }
  EXPECT_EQ(frames, 2 * n);
  EXPECT_EQ(samples, n);

  // cantools with the project's DBC.
  // launch/bootstrap test puts cantools in a venv of the build when PyPI answers.
  const char* py = std::getenv("NCS_CANTOOLS_PYTHON");
  const std::string venv = std::string(NCS_BINARY_DIR) + "/pyenv/bin/python3";
  const std::string python = py ? py : ::access(venv.c_str(), X_OK) == 0 ? venv : "python3";
  std::string out;
  if (shell(python + " -c 'import cantools'", out) != 0) {
    std::printf("cantools not installed for %s: decoded with the codec only\n", python.c_str());
  } else {
    ASSERT_EQ(shell(python +
                        " " NCS_SOURCE_DIR "/tests/vcan/decode_candump.py " NCS_SOURCE_DIR
                        "/msgs/ncs.dbc " +
                        log,
                    out),
              0)
        << out;
    // Sample 7: frame 0x110 carries FLAGS and y0 (the cart-pole's x), 0x111 carries y1
    // (theta) and the applied input F, named as the model names them.
    EXPECT_NE(out.find("110 SEQ=7 AUTH="), std::string::npos) << out;
    EXPECT_NE(out.find("FLAGS=2 x=0.007"), std::string::npos) << out;
    EXPECT_NE(out.find("111 SEQ=7 AUTH="), std::string::npos) << out;
    EXPECT_NE(out.find("theta=-0.25 F_applied=3.5"), std::string::npos) << out;
    std::printf("cantools decoded %zu lines\n",
                static_cast<std::size_t>(std::count(out.begin(), out.end(), '\n')));
  }
  std::remove(log.c_str());
}

// Error frames (CAN_ERR_FLAG) reach every CAN_RAW socket that subscribed to their class, as a
// controller reports bus errors; the channel counts them and hands on nothing.
TEST_F(Vcan, ErrorFramesAreCounted) {
  const auto link = can_link("sensor", "vcan0", false);
  EventLoop loop(EventLoop::Options{.handle_signals = false, .on_signal = {}});
  CanSampleChannel rx(link, SampleKind::kSensor, kCartPole, kPeriodNs, loop);
  CanSampleChannel tx(link, SampleKind::kSensor, kCartPole, kPeriodNs, loop);
  int samples = 0;
  rx.subscribe([&](const transport::LinkMessage&) { ++samples; });
  const int raw = ::socket(PF_CAN, SOCK_RAW | SOCK_CLOEXEC, CAN_RAW);
  ASSERT_GE(raw, 0);
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(::if_nametoindex("vcan0"));
  ASSERT_EQ(::bind(raw, reinterpret_cast<const sockaddr*>(&addr), sizeof addr), 0);
  can_frame error{};
  error.can_id = CAN_ERR_FLAG | CAN_ERR_CRTL;
  error.len = CAN_ERR_DLC;
  error.data[1] = CAN_ERR_CRTL_RX_WARNING;
  for (int i = 0; i < 3; ++i)
    ASSERT_EQ(::write(raw, &error, sizeof error), static_cast<ssize_t>(sizeof error));
  ::close(raw);
  ASSERT_TRUE(tx.send({sensor(0)}));
  ASSERT_TRUE(run_until(loop, [&] { return samples == 1 && counter(rx, "error_frames") == 3; }))
      << counter(rx, "error_frames") << " error frames, " << samples << " samples";
  EXPECT_EQ(counter(rx, "frames_received"), 2);  // the sample's two frames only
  EXPECT_EQ(rx.rejected(), 0u);
}

// QEMU's TCG (no usable KVM on the host) emulates the CPU tens of times slower: measured
// there, the launcher alone took 6.5 s of CPU in 9 s of a 100 Hz run, and the loop's
// commands reached the plant up to 16 periods late at times, so the cart-pole fell or the
// launcher saw every process silent for 0.5 s in most runs, whatever the code under test.
// The real-time loop cases need a real CPU; NCS_VCAN_REALTIME=1 runs them anyway.
bool emulated_cpu() {
  if (const char* force = std::getenv("NCS_VCAN_REALTIME"); force && std::string(force) == "1")
    return false;
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);)
    if (line.find("QEMU Virtual CPU") != std::string::npos) return true;
  return false;
}

// The whole loop as processes over CAN, classic and CAN FD: `ncs run` on the shipped
// scenarios (classic: sensor and actuation SecOC, estimate E2E; FD: every link one FD frame
// under SecOC; all at a 500 kbit/s cap). The launcher makes a fresh network namespace per run
// and creates vcan0 in it; the plant's --bin-dir wrapper records the bus with candump. The
// cart-pole must stay upright with every sample authenticated (and, with no outage, no
// freshness resync), and the sensor frames candump recorded must decode (with the key) to
// y_k = C x_k + v_k of the true states the plant logged: |v| < 6.5 mm or mrad (6.5 σ of the
// 1e-3 noise plus half an int16 step; P(a false failure in 2000 values) ≈ 1e-7).
struct FullLoopCase {
  const char* name;      ///< the case's suffix
  const char* scenario;  ///< under scenarios/
  bool fd;               ///< the sensor link's frames are CAN FD
};

class VcanFullLoop : public Vcan, public ::testing::WithParamInterface<FullLoopCase> {};

TEST_P(VcanFullLoop, StaysUprightAuthenticatedAndTheBusDecodes) {
  if (emulated_cpu()) GTEST_SKIP() << "a 100 Hz real-time loop on an emulated CPU (QEMU TCG)";
  const FullLoopCase& param = GetParam();
  const std::string bin = std::string(NCS_BINARY_DIR) + "/bin";
  const std::string dir =
      "/tmp/ncs_full_loop_" + std::string(param.name) + "_" + std::to_string(::getpid());
  std::string out;
  ASSERT_EQ(shell("mkdir -p " + dir + "/bin", out), 0) << out;
  for (const char* process : {"plant", "estimator", "controller"}) {
    std::ofstream w(dir + "/bin/ncs-" + process);
    w << "#!/bin/sh\n";
    // Only the sensor block (the kernel filters): all that is decoded below, and a third of
    // the frames, which matters on an emulated CPU where candump competes with the loop.
    if (std::string(process) == "plant")
      w << "timeout 60 candump -L vcan0," << (param.fd ? "190" : "110") << ":7F0 > " << dir
        << "/candump.log &\n";
    w << "exec " << bin << "/ncs-" << process << " \"$@\"\n";
  }
  ASSERT_EQ(shell("chmod +x " + dir + "/bin/*", out), 0);
  const std::string scenario = std::string(NCS_SOURCE_DIR) + "/scenarios/" + param.scenario;
  const int rc = shell(
      bin + "/ncs run " + scenario + " -q --bin-dir " + dir + "/bin --out " + dir + "/run", out);
  const auto summary_text = read_file(dir + "/run/summary.json");
  ASSERT_FALSE(summary_text.empty()) << out;
  const auto summary = nlohmann::json::parse(summary_text);
  // The launcher hears the CAN links through its mirrors, so it scores the run in full.
  EXPECT_EQ(rc, 0) << out << summary.at("expect").dump();
  EXPECT_TRUE(summary.at("expect").at("passed").get<bool>()) << summary.at("expect").dump();
  EXPECT_EQ(summary.at("links").at("sensor").at("received_by_launcher"),
            summary.at("processes").at("estimator").at("counters").at("accepted"));
  EXPECT_TRUE(summary.at("stable").get<bool>()) << out;
  EXPECT_LT(summary.at("cost").get<double>(), 1.0);
  for (const char* p : {"plant", "estimator", "controller"}) {
    const auto& proc = summary.at("processes").at(p);
    EXPECT_EQ(proc.at("exit_code"), 0) << p << "\n" << out;
  }
  const auto& counters = [&](const char* p) -> const nlohmann::json& {
    return summary.at("processes").at(p).at("counters");
  };
  EXPECT_GE(counters("estimator").at("accepted").get<int>(), 995);  // sensor samples accepted
  EXPECT_GE(counters("controller").at("estimates").get<int>(), 995);
  EXPECT_GE(counters("plant").at("commands_applied").get<int>(), 995);
  EXPECT_EQ(counters("estimator").at("rx.sensor.resyncs").get<int>(), 0);
  for (const char* p : {"plant", "estimator", "controller"}) {
    for (const auto& [name, value] : counters(p).items()) {
      if (name.ends_with("auth_failures") || name.ends_with("bad_crc") ||
          name.ends_with("not_fresh") || name.ends_with("resyncs")) {
        EXPECT_EQ(value.get<int>(), 0) << p << " " << name;
      }
    }
  }

  // The sensor frames candump saw, authenticated and decoded with the scenario's key.
  const auto s = load_scenario_file(scenario);
  ASSERT_EQ(s.links.sensor.can.fd, param.fd);
  const LinkLayout layout(s.links.sensor.can, SampleKind::kSensor, SampleShape{4, 1, 2});
  Decoder dec(layout, kPeriodNs, read_key_file(s.links.sensor.can.key_file));
  std::map<std::uint64_t, Vector> bus_y;
  std::istringstream lines(read_file(dir + "/candump.log"));
  std::string line;
  int sensor_frames = 0;
  while (std::getline(lines, line)) {
    const auto f = parse_candump_line(line);
    if (!f || f->id < layout.id(0) || f->id > layout.id(layout.frames() - 1)) continue;
    ++sensor_frames;
    EXPECT_EQ(f->fd, param.fd) << line;
    if (dec.accept(*f) == FrameVerdict::kSample)
      bus_y[decoded<SensorSample>(dec).header.k] = decoded<SensorSample>(dec).y;
  }
  EXPECT_GE(bus_y.size(), 1000u) << "10 s at 100 Hz";
  EXPECT_LE(static_cast<std::size_t>(sensor_frames),
            (bus_y.size() + 2) * static_cast<std::size_t>(layout.frames()));
  // timeseries.csv: t,k,x1..x4,... with the plant's true state; y = (x, theta) for the cart-pole.
  std::istringstream csv(read_file(dir + "/run/timeseries.csv"));
  std::string row;
  std::getline(csv, row);
  int compared = 0;
  while (std::getline(csv, row)) {
    std::vector<std::string> cells;
    std::stringstream ss(row);
    for (std::string c; std::getline(ss, c, ',');) cells.push_back(c);
    if (cells.size() < 6) continue;
    const auto k = std::stoull(cells[1]);
    if (!bus_y.count(k)) continue;
    EXPECT_NEAR(bus_y[k](0), std::stod(cells[2]), 0.0065) << "k " << k;
    EXPECT_NEAR(bus_y[k](1), std::stod(cells[4]), 0.0065) << "k " << k;
    ++compared;
  }
  EXPECT_GE(compared, 995);
  std::printf(
      "full loop over CAN (%s): stable, cost %.4f, %zu sensor samples on the bus, %d "
      "compared\n",
      param.name, summary.at("cost").get<double>(), bus_y.size(), compared);
  shell("rm -rf " + dir, out);
}

INSTANTIATE_TEST_SUITE_P(Links, VcanFullLoop,
                         ::testing::Values(FullLoopCase{"classic", "cart_pole_can.toml", false},
                                           FullLoopCase{"fd", "cart_pole_can_fd.toml", true}),
                         [](const ::testing::TestParamInfo<FullLoopCase>& c) {
                           return std::string(c.param.name);
                         });

// The attacker between CAN links: ncs-attacker hears the plant's sensor frames on the
// upstream ids and alone forwards them, biased, on the link's own ids. The launcher
// scores it from its mirror of the link like any other run.
TEST_F(Vcan, AttackerInTheMiddleOfCanLinksIsDetected) {
  if (emulated_cpu()) GTEST_SKIP() << "a 100 Hz real-time loop on an emulated CPU (QEMU TCG)";
  const std::string bin = std::string(NCS_BINARY_DIR) + "/bin";
  const std::string dir = "/tmp/ncs_can_attack_" + std::to_string(::getpid());
  const std::string scenario = std::string(NCS_SOURCE_DIR) + "/scenarios/cart_pole_can_bias.toml";
  std::string out;
  const int rc = shell(bin + "/ncs run " + scenario + " -q --out " + dir, out);
  const auto text = read_file(dir + "/summary.json");
  ASSERT_FALSE(text.empty()) << out;
  const auto summary = nlohmann::json::parse(text);
  EXPECT_EQ(rc, 0) << out << summary.at("expect").dump();
  EXPECT_TRUE(summary.at("detectors").at("chi2").at("detected").get<bool>());
  const auto& a = summary.at("counters").at("attacker");
  EXPECT_GT(a.at("sensor.forwarded").get<int>(), 990);
  EXPECT_EQ(a.at("sensor.forwarded"),
            summary.at("processes").at("estimator").at("counters").at("accepted"));
  shell("rm -rf " + dir, out);
}

// A full interface queue: with a token-bucket qdisc on vcan0 the kernel refuses writes with
// ENOBUFS (REFERENCE.md §5). The socket counts it and backs off instead of spinning: sends in
// the back-off window are refused without a syscall, and after it the socket tries again.
TEST_F(Vcan, EnobufsIsCountedAndBackedOff) {
  std::string out;
  if (shell("tc qdisc add dev vcan0 root tbf rate 8kbit burst 64 limit 64", out) != 0) {
    if (std::getenv("NCS_IN_VM") != nullptr) FAIL() << "tc qdisc tbf: " << out;
    GTEST_SKIP() << "no tbf qdisc here (tc, sch_tbf): " << out;
  }
  CanSocket tx("vcan0", {});
  Frame f;
  f.id = 0x123;
  f.len = 8;
  const std::int64_t start = transport::monotonic_ns();
  int refused = 0;
  for (int i = 0; i < 1000; ++i)
    if (!tx.send(f, transport::monotonic_ns())) ++refused;
  const std::int64_t took = transport::monotonic_ns() - start;
  const auto& c = tx.counters();
  EXPECT_GE(c.enobufs, 1u);
  EXPECT_EQ(c.enobufs + c.backoff_drops, static_cast<std::uint64_t>(refused));
  EXPECT_GT(c.backoff_drops, 0u);  // refused inside the back-off window, no write attempted
  EXPECT_LT(c.enobufs, 200u);      // exponential back-off: few real attempts while full
  EXPECT_LT(took, 2'000 * kMs);    // never blocked
  // Past the longest back-off the socket writes again (and is refused again: the queue drains
  // at 8 kbit/s, so it is still full).
  const std::uint64_t before = c.enobufs + c.frames_sent;
  tx.send(f, transport::monotonic_ns() + 100 * kMs);
  EXPECT_EQ(c.enobufs + c.frames_sent, before + 1);
  std::printf(
      "1000 sends into a full queue: %llu sent, %llu ENOBUFS, %llu refused while backing off, %.1f "
      "ms\n",
      static_cast<unsigned long long>(c.frames_sent), static_cast<unsigned long long>(c.enobufs),
      static_cast<unsigned long long>(c.backoff_drops), static_cast<double>(took) * 1e-6);
}
