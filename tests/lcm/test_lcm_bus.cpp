// LcmBus over udpm inside a private network namespace: round trip, decode failures counted,
// one port per channel, and the namespace holds nothing but lo.
#include <gtest/gtest.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <iterator>
#include <ncs/actuation_t.hpp>
#include <ncs/sensor_t.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "ncs/transport/event_loop.hpp"
#include "ncs/transport/file_descriptor.hpp"
#include "ncs/transport/lcm_bus.hpp"
#include "ncs/transport/lcm_sample_channel.hpp"
#include "ncs/transport/netns.hpp"
#include "ncs/transport/protocol.hpp"

using namespace ncs::transport;

namespace {

constexpr std::int64_t kMs = 1'000'000;        // [ns]
constexpr std::int64_t kGuardNs = 2000 * kMs;  // a test that waits this long has failed

ncs::sensor_t make_sensor(std::int64_t k) {
  ncs::sensor_t s;
  s.k = k;
  s.t_ns = k * 10 * kMs;
  s.sent_ns = monotonic_ns();
  s.flags = 5;
  s.ny = 2;
  s.y = {0.25, -1.5};
  s.nu = 1;
  s.u_applied = {3.0};
  return s;
}

std::vector<std::uint8_t> encode(const ncs::sensor_t& s) {
  std::vector<std::uint8_t> bytes(static_cast<std::size_t>(s.getEncodedSize()));
  EXPECT_EQ(s.encode(bytes.data(), 0, static_cast<int>(bytes.size())),
            static_cast<int>(bytes.size()));
  return bytes;
}

// Every test runs in its own process (gtest_discover_tests) and first leaves the host's
// network namespace, so no datagram can reach a real interface.
class LcmBusTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (::geteuid() != 0)
      GTEST_SKIP() << "needs root: LCM tests run only inside a private network namespace";
    if (!can_create_network_namespace())
      GTEST_SKIP() << "unshare(CLONE_NEWNET) is not permitted here (needs CAP_SYS_ADMIN)";
    enter_private_network_namespace();
  }
};

}  // namespace

TEST_F(LcmBusTest, NamespaceHasOnlyMulticastLoopback) {
  // if_nameindex asks the kernel about the current namespace (/sys/class/net may still show
  // the host's interfaces, since sysfs belongs to the namespace that mounted it).
  struct if_nameindex* interfaces = ::if_nameindex();
  ASSERT_NE(interfaces, nullptr);
  std::vector<std::string> names;
  for (const struct if_nameindex* i = interfaces; i->if_index != 0; ++i)
    names.emplace_back(i->if_name);
  ::if_freenameindex(interfaces);
  EXPECT_EQ(names, std::vector<std::string>{"lo"});

  const FileDescriptor sock(::socket(AF_INET, SOCK_DGRAM, 0));
  ASSERT_TRUE(sock.valid());
  ifreq ifr{};
  std::strncpy(ifr.ifr_name, "lo", IFNAMSIZ - 1);
  ASSERT_EQ(::ioctl(sock.get(), SIOCGIFFLAGS, &ifr), 0);
  EXPECT_NE(ifr.ifr_flags & IFF_UP, 0);
  EXPECT_NE(ifr.ifr_flags & IFF_MULTICAST, 0);
}

TEST_F(LcmBusTest, SensorRoundTripThroughTheEventLoop) {
  EventLoop loop;
  LcmBus subscriber;
  LcmBus publisher;
  std::vector<ncs::sensor_t> received;
  subscriber.subscribe<ncs::sensor_t>(
      "SENSOR", [&](const ncs::sensor_t& msg, const lcm::ReceiveBuffer& rbuf) {
        EXPECT_GT(rbuf.data_size, 0u);
        received.push_back(msg);
        loop.stop();
      });
  subscriber.attach(loop);

  const ncs::sensor_t sent = make_sensor(7);
  loop.add_timer_at(monotonic_ns(), [&] { EXPECT_TRUE(publisher.publish("SENSOR", sent)); });
  loop.add_timer_at(monotonic_ns() + kGuardNs, [&] { loop.stop(); });
  loop.run();

  ASSERT_EQ(received.size(), 1u);
  const ncs::sensor_t& got = received[0];
  EXPECT_EQ(got.k, sent.k);
  EXPECT_EQ(got.t_ns, sent.t_ns);
  EXPECT_EQ(got.sent_ns, sent.sent_ns);
  EXPECT_EQ(got.flags, sent.flags);
  EXPECT_EQ(got.y, sent.y);
  EXPECT_EQ(got.u_applied, sent.u_applied);

  const ChannelCounters sub = subscriber.counters("SENSOR");
  EXPECT_EQ(sub.received, 1u);
  EXPECT_EQ(sub.decoded, 1u);
  EXPECT_EQ(sub.decode_failures, 0u);
  const ChannelCounters pub = publisher.counters("SENSOR");
  EXPECT_EQ(pub.published, 1u);
  EXPECT_EQ(pub.publish_failures, 0u);
  EXPECT_EQ(publisher.counters("OTHER").published, 0u);
}

TEST_F(LcmBusTest, UndecodableDatagramsAreCountedAndNeverReachTheHandler) {
  EventLoop loop;
  LcmBus subscriber;
  LcmBus publisher;
  std::vector<std::int64_t> handled_k;
  subscriber.subscribe<ncs::sensor_t>(
      "SENSOR",
      [&](const ncs::sensor_t& msg, const lcm::ReceiveBuffer&) { handled_k.push_back(msg.k); });
  subscriber.attach(loop);

  // Foreign fingerprint: a valid actuation_t on the sensor channel.
  ncs::actuation_t foreign;
  foreign.k = 1;
  foreign.nu = 1;
  foreign.u = {2.0};
  std::vector<std::uint8_t> foreign_bytes(static_cast<std::size_t>(foreign.getEncodedSize()));
  foreign.encode(foreign_bytes.data(), 0, static_cast<int>(foreign_bytes.size()));
  // Truncated: a sensor_t missing its last double.
  std::vector<std::uint8_t> truncated = encode(make_sensor(2));
  truncated.resize(truncated.size() - 8);
  // Trailing garbage: decodes, but does not use the whole datagram.
  std::vector<std::uint8_t> trailing = encode(make_sensor(3));
  trailing.push_back(0xAB);

  loop.add_timer_at(monotonic_ns(), [&] {
    EXPECT_TRUE(publisher.publish_bytes("SENSOR", foreign_bytes.data(), foreign_bytes.size()));
    EXPECT_TRUE(publisher.publish_bytes("SENSOR", truncated.data(), truncated.size()));
    EXPECT_TRUE(publisher.publish_bytes("SENSOR", trailing.data(), trailing.size()));
    EXPECT_TRUE(publisher.publish("SENSOR", make_sensor(42)));
  });
  // Wait on the counters rather than the handler, so arrival order does not matter.
  loop.add_periodic(monotonic_ns(), kMs, [&](std::uint64_t) {
    if (subscriber.counters("SENSOR").received >= 4) loop.stop();
  });
  loop.add_timer_at(monotonic_ns() + kGuardNs, [&] { loop.stop(); });
  loop.run();

  EXPECT_EQ(handled_k, std::vector<std::int64_t>{42});
  const ChannelCounters c = subscriber.counters("SENSOR");
  EXPECT_EQ(c.received, 4u);
  EXPECT_EQ(c.decoded, 1u);
  EXPECT_EQ(c.decode_failures, 3u);
  EXPECT_EQ(publisher.counters("SENSOR").published, 4u);
}

TEST_F(LcmBusTest, HandlerExceptionsSurfaceFromTheLoop) {
  EventLoop loop;
  LcmBus subscriber;
  LcmBus publisher;
  subscriber.subscribe<ncs::sensor_t>("SENSOR",
                                      [](const ncs::sensor_t&, const lcm::ReceiveBuffer&) {
                                        throw std::runtime_error("handler failed");
                                      });
  subscriber.attach(loop);
  loop.add_timer_at(monotonic_ns(), [&] { publisher.publish("SENSOR", make_sensor(1)); });
  EXPECT_THROW(loop.run_until(monotonic_ns() + kGuardNs), std::runtime_error);
  EXPECT_EQ(subscriber.counters("SENSOR").decoded, 1u);
}

// Each channel on a port of its own: an LCM instance on the sensor's port hears the sensor
// and none of the rest, while a recorder of the whole bus hears every channel, a name no
// one expects included.
TEST_F(LcmBusTest, EachChannelTravelsOnItsOwnPortAndTheRecorderHearsThemAll) {
  EventLoop loop;
  LcmBus publisher;
  LcmBus recorder;
  std::vector<std::string> recorded;
  recorder.subscribe_every_channel(
      +[](const lcm::ReceiveBuffer*, const std::string& channel, void* out) {
        static_cast<std::vector<std::string>*>(out)->push_back(channel);
      },
      &recorded);
  recorder.attach(loop);

  lcm::LCM sensor_port(lcm_channel_url(LcmBus::kDefaultUrl, "NCS_SENSOR"));
  ASSERT_TRUE(sensor_port.good());
  std::vector<std::string> on_sensor_port;
  sensor_port.subscribeFunction(
      ".*",
      +[](const lcm::ReceiveBuffer*, const std::string& channel, std::vector<std::string>* out) {
        out->push_back(channel);
      },
      &on_sensor_port);

  const auto sensor = encode(make_sensor(1));
  // The others first: each is queued at every socket of its port when publish returns, so
  // once the sensor has been heard on its port anything else sent there was heard before it.
  for (const char* other : {"NCS_HEARTBEAT", "NCS_CONTROL", "NCS_ACTUATION", "NO_SUCH_LINK"})
    ASSERT_TRUE(publisher.publish_bytes(other, sensor.data(), sensor.size()));
  ASSERT_TRUE(publisher.publish_bytes("NCS_SENSOR", sensor.data(), sensor.size()));

  for (const auto end = monotonic_ns() + kGuardNs; on_sensor_port.empty() && monotonic_ns() < end;)
    sensor_port.handleTimeout(10);
  while (sensor_port.handleTimeout(0) > 0) {
  }
  // What the buses send themselves: LCM checks multicast loopback on each port that starts
  // receiving, and the final drain sends a fence to itself on each port.
  const auto without_self_test = [](std::vector<std::string>& v) {
    v.erase(std::remove_if(v.begin(), v.end(),
                           [](const std::string& c) {
                             return c == "LCM_SELF_TEST" || c.rfind("NCS_FENCE_", 0) == 0;
                           }),
            v.end());
  };
  without_self_test(on_sensor_port);
  EXPECT_EQ(on_sensor_port, std::vector<std::string>{"NCS_SENSOR"});

  loop.add_periodic(monotonic_ns(), kMs, [&](std::uint64_t) {
    without_self_test(recorded);
    if (recorded.size() >= 5) loop.stop();
  });
  loop.run_until(monotonic_ns() + kGuardNs);
  ASSERT_TRUE(recorder.handle_all_sent_before_now(kGuardNs));
  without_self_test(recorded);
  std::sort(recorded.begin(), recorded.end());
  EXPECT_EQ(recorded, (std::vector<std::string>{"NCS_ACTUATION", "NCS_CONTROL", "NCS_HEARTBEAT",
                                                "NCS_SENSOR", "NO_SUCH_LINK"}));
}

// A node is set up before its READY: the first message of a run on a protocol channel or
// on a link opens nothing. Opened then, a port costs that sample a few syscalls, and a
// descriptor table grown then stalls a threaded process for an RCU grace period (a 10 ms
// pipe2 under strace; see child_process.cpp).
TEST_F(LcmBusTest, TheFirstSendOfARunOpensNoDescriptor) {
  const auto open_descriptors = [] {
    const std::filesystem::directory_iterator fds("/proc/self/fd");
    return std::distance(fds, std::filesystem::directory_iterator{});
  };
  LcmBus bus;
  const auto link = open_lcm_sample_channel(bus, "NCS_SENSOR", SampleKind::kSensor, {4, 1, 2});
  const auto before = open_descriptors();
  const std::uint8_t byte = 0;
  for (const char* channel : {kControlChannel, kHeartbeatChannel, kTruthChannel, kResidualChannel,
                              kFilterStepChannel, kAttackChannel})
    EXPECT_TRUE(bus.publish_bytes(channel, &byte, 1)) << channel;
  ncs::SensorSample sample;
  sample.y = ncs::Vector::Zero(2);
  sample.u_applied = ncs::Vector::Zero(1);
  EXPECT_TRUE(link->send({sample, monotonic_ns()}));
  EXPECT_EQ(open_descriptors(), before);
}

// The barrier a process needs at STOP: everything sent to it before the call is handled
// by the time it returns, though each port's receive thread queues on its own schedule.
TEST_F(LcmBusTest, EverythingSentBeforeTheFenceIsHandledWhenItReturns) {
  LcmBus subscriber;
  LcmBus publisher;
  std::vector<std::int64_t> handled_k;
  subscriber.subscribe<ncs::sensor_t>(
      "NCS_SENSOR",
      [&](const ncs::sensor_t& msg, const lcm::ReceiveBuffer&) { handled_k.push_back(msg.k); });
  subscriber.subscribe<ncs::actuation_t>(
      "NCS_ACTUATION", [&](const ncs::actuation_t&, const lcm::ReceiveBuffer&) {});
  ncs::actuation_t command;
  command.nu = 1;
  command.u = {0.5};
  // 100 per port: a burst the default socket buffer (about 200 kB) holds whole.
  constexpr std::int64_t kSamples = 100;
  for (std::int64_t k = 0; k < kSamples; ++k) {
    ASSERT_TRUE(publisher.publish("NCS_SENSOR", make_sensor(k)));
    command.k = k;
    ASSERT_TRUE(publisher.publish("NCS_ACTUATION", command));
  }
  ASSERT_TRUE(subscriber.handle_all_sent_before_now(kGuardNs));
  std::vector<std::int64_t> all(kSamples);
  for (std::int64_t k = 0; k < kSamples; ++k) all[static_cast<std::size_t>(k)] = k;
  EXPECT_EQ(handled_k, all) << handled_k.size() << " handled";
  EXPECT_EQ(subscriber.counters("NCS_ACTUATION").decoded, static_cast<std::uint64_t>(kSamples));
}

// The pid in a fence's channel is in every heartbeat: a forged fence, of any value, must
// neither end the drain early nor go uncounted.
TEST_F(LcmBusTest, AForgedFenceNeitherCutsTheDrainShortNorGoesUncounted) {
  LcmBus subscriber;
  LcmBus publisher;
  std::vector<std::int64_t> handled_k;
  subscriber.subscribe<ncs::sensor_t>(
      "NCS_SENSOR",
      [&](const ncs::sensor_t& msg, const lcm::ReceiveBuffer&) { handled_k.push_back(msg.k); });
  ASSERT_TRUE(subscriber.handle_all_sent_before_now(kGuardNs));  // subscribes the fences
  const std::string fence = "NCS_FENCE_" + std::to_string(::getpid());
  lcm::LCM& sensor_port = publisher.lcm_for("NCS_SENSOR");
  for (const std::uint64_t guess : {std::uint64_t{1}, ~std::uint64_t{0}})
    ASSERT_EQ(sensor_port.publish(fence, &guess, sizeof guess), 0);
  constexpr std::int64_t kSamples = 100;
  for (std::int64_t k = 0; k < kSamples; ++k)
    ASSERT_TRUE(publisher.publish("NCS_SENSOR", make_sensor(k)));
  ASSERT_TRUE(subscriber.handle_all_sent_before_now(kGuardNs));
  EXPECT_EQ(handled_k.size(), static_cast<std::size_t>(kSamples));
  EXPECT_EQ(subscriber.counters(fence).decode_failures, 2u);
}
