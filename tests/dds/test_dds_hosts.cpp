// Three "hosts" as network namespaces joined by veth pairs to a bridge: LCM with TTL 1 and
// DDS on the hosts' eth0 reach across them (and LCM with TTL 0 does not: the traffic really
// leaves each namespace through an interface). Processes are forked into the hosts.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <ifaddrs.h>
#include <net/if.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <functional>
#include <ncs/sensor_t.hpp>
#include <set>
#include <string>
#include <vector>

#include "ncs/dds/config.hpp"
#include "ncs/dds/hosts.hpp"
#include "ncs/dds/sample_channel.hpp"
#include "ncs/transport/event_loop.hpp"
#include "ncs/transport/lcm_bus.hpp"
#include "ncs/transport/netns.hpp"

using namespace ncs;
using namespace ncs::dds;
using transport::EventLoop;
using transport::monotonic_ns;

namespace {

constexpr std::int64_t kMs = 1'000'000;  // [ns]
constexpr SampleShape kShape{2, 1, 2};

// Forks a process into `host` with its environment; the child runs `body` and exits with its
// result (an exception exits 100).
pid_t in_host(const HostNetwork& net, const std::string& host, const std::function<int()>& body) {
  const pid_t pid = ::fork();
  if (pid != 0) return pid;
  const HostNetwork::Host& h = net.host(host);
  if (net.enter(h) != 0) ::_exit(99);
  for (const auto& kv : HostNetwork::environment(h)) ::putenv(::strdup(kv.c_str()));
  int code = 100;
  try {
    code = body();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", host.c_str(), e.what());
  }
  ::_exit(code);
}

int exit_code(pid_t pid) {
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) return -1;
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

void stop(pid_t pid) {
  ::kill(pid, SIGKILL);
  exit_code(pid);
}

// Publishes sensor_t k = 1, 2, ... every 10 ms on `url` until killed.
int lcm_publisher(const std::string& url) {
  EventLoop loop;
  transport::LcmBus bus(url);
  std::int64_t k = 0;
  loop.add_periodic(monotonic_ns(), 10 * kMs, [&](std::uint64_t) {
    ncs::sensor_t s;
    s.k = ++k;
    s.ny = 2;
    s.y = {0.5, -0.25};
    s.nu = 0;
    bus.publish("HOSTS_SENSOR", s);
  });
  loop.run();
  return 0;
}

// 0 when a well-formed sample arrives within `guard_ms`, 1 otherwise.
int lcm_receiver(const std::string& url, std::int64_t guard_ms) {
  EventLoop loop;
  transport::LcmBus bus(url);
  int result = 1;
  bus.subscribe<ncs::sensor_t>("HOSTS_SENSOR",
                               [&](const ncs::sensor_t& s, const lcm::ReceiveBuffer&) {
                                 if (s.k > 0 && s.y == std::vector<double>{0.5, -0.25}) result = 0;
                                 loop.stop();
                               });
  bus.attach(loop);
  loop.add_timer_at(monotonic_ns() + guard_ms * kMs, [&] { loop.stop(); });
  loop.run();
  return result;
}

LinkConfig dds_link() {
  LinkConfig l;
  l.name = "sensor";
  l.transport = "dds";
  l.dds.topic = "hosts_sensor";
  return l;
}

class HostNetworkTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (::geteuid() != 0) GTEST_SKIP() << "needs root: host namespaces, veth pairs and a bridge";
    if (!transport::can_create_network_namespace())
      GTEST_SKIP() << "unshare(CLONE_NEWNET) is not permitted here (needs CAP_SYS_ADMIN)";
    transport::enter_private_network_namespace();
    net_ = std::make_unique<HostNetwork>(std::vector<std::string>{"plant", "control", "attacker"});
  }
  std::unique_ptr<HostNetwork> net_;
};

}  // namespace

TEST_F(HostNetworkTest, EachHostHasLoopbackAndOneVethWithAPrivateAddress) {
  const pid_t pid = in_host(*net_, "control", [] {
    ifaddrs* list = nullptr;
    if (::getifaddrs(&list) != 0) return 2;
    std::set<std::string> names, addresses;
    for (const ifaddrs* a = list; a != nullptr; a = a->ifa_next) {
      names.insert(a->ifa_name);
      if (a->ifa_addr && a->ifa_addr->sa_family == AF_INET) {
        char buf[INET_ADDRSTRLEN];
        ::inet_ntop(AF_INET, &reinterpret_cast<const sockaddr_in*>(a->ifa_addr)->sin_addr, buf,
                    sizeof buf);
        addresses.insert(buf);
      }
    }
    ::freeifaddrs(list);
    const bool ok = names == std::set<std::string>{"lo", "eth0"} &&
                    addresses == std::set<std::string>{"127.0.0.1", "10.77.0.2"} &&
                    in_private_network_namespace() &&
                    network_from_environment().interface == "eth0" &&
                    network_from_environment().multicast;
    return ok ? 0 : 1;
  });
  EXPECT_EQ(exit_code(pid), 0);
}

TEST_F(HostNetworkTest, LcmWithTtl1CrossesTheBridgeAndTtl0StaysOnItsHost) {
  const std::string ttl1 = kMultiHostLcmUrl;
  pid_t pub = in_host(*net_, "plant", [&] { return lcm_publisher(ttl1); });
  const pid_t sub = in_host(*net_, "control", [&] { return lcm_receiver(ttl1, 5000); });
  EXPECT_EQ(exit_code(sub), 0) << "TTL 1 from host plant did not reach host control";
  // The launcher's namespace (on the bridge) hears it too.
  EXPECT_EQ(lcm_receiver(ttl1, 5000), 0);
  stop(pub);

  // TTL 0 never leaves the sending namespace: no bridge, no other host. (A negative result can
  // only be a timeout; 300 ms is 30 publishing periods.)
  const std::string ttl0 = "udpm://239.255.76.67:7667?ttl=0";
  pub = in_host(*net_, "plant", [&] { return lcm_publisher(ttl0); });
  const pid_t local = in_host(*net_, "plant", [&] { return lcm_receiver(ttl0, 5000); });
  EXPECT_EQ(exit_code(local), 0) << "TTL 0 on its own host";
  const pid_t remote = in_host(*net_, "control", [&] { return lcm_receiver(ttl0, 300); });
  EXPECT_EQ(exit_code(remote), 1) << "TTL 0 crossed to another host";
  stop(pub);
}

TEST_F(HostNetworkTest, DdsOnEachHostsVethFindsAndServesTheOtherHosts) {
  // Readers on two hosts; the writer on the third waits until it has matched both.
  const auto reader = [] {
    EventLoop loop;
    auto ch = open_dds_sample_channel(dds_link(), SampleKind::kSensor, kShape, loop);
    int result = 2;
    ch->on<SensorSample>([&](const SensorSample& s, std::int64_t) {
      result =
          s.header.k > 0 && s.y.size() == 2 && s.y(0) == 0.5 && s.u_applied.size() == 1 ? 0 : 1;
      loop.stop();
    });
    if (!ch->wait_for_peers(1, 10'000 * kMs)) return 3;
    loop.add_timer_at(monotonic_ns() + 10'000 * kMs, [&] { loop.stop(); });
    loop.run();
    return result;
  };
  const pid_t r1 = in_host(*net_, "control", reader);
  const pid_t r2 = in_host(*net_, "attacker", reader);
  const pid_t w = in_host(*net_, "plant", [] {
    EventLoop loop;
    auto ch = open_dds_sample_channel(dds_link(), SampleKind::kSensor, kShape, loop);
    if (!ch->wait_for_peers(2, 10'000 * kMs)) return 3;
    std::uint64_t k = 0;
    loop.add_periodic(monotonic_ns(), 10 * kMs, [&](std::uint64_t) {
      SensorSample s;
      s.header.k = ++k;
      s.y = Vector::Constant(2, 0.5);
      s.u_applied = Vector::Constant(1, 1.0);
      ch->send({s, monotonic_ns()});
    });
    loop.run();
    return 0;
  });
  EXPECT_EQ(exit_code(r1), 0) << "host control";
  EXPECT_EQ(exit_code(r2), 0) << "host attacker";
  stop(w);
}

TEST(HostPlacement, ParsesProcessHostPairsAndRefusesBadOnes) {
  const auto p = HostNetwork::parse_placements("plant=field,estimator=control,controller=control");
  ASSERT_EQ(p.size(), 3u);
  EXPECT_EQ(p[1], (std::pair<std::string, std::string>{"estimator", "control"}));
  EXPECT_EQ(HostNetwork::hosts_of(p), (std::vector<std::string>{"field", "control"}));
  for (const char* bad :
       {"plant", "plant=", "=field", "Plant=field", "plant=field,plant=edge", "plant=a b", ""}) {
    EXPECT_THROW(HostNetwork::parse_placements(bad), std::runtime_error) << bad;
  }
}

TEST_F(HostNetworkTest, APlacedProcessEntersItsHostBetweenForkAndExec) {
  net_->place("estimator", "control");
  EXPECT_STREQ(net_->environment_of("estimator"), "NCS_DDS_INTERFACE=eth0");
  EXPECT_EQ(net_->environment_of("plant"), nullptr);
  EXPECT_THROW(net_->place("controller", "nowhere"), std::out_of_range);
  const pid_t pid = ::fork();
  if (pid == 0) {
    if (net_->enter_host_of("estimator") != 0) ::_exit(2);
    ifaddrs* list = nullptr;
    if (::getifaddrs(&list) != 0) ::_exit(3);
    bool on_control = false;
    for (const ifaddrs* a = list; a != nullptr; a = a->ifa_next) {
      if (a->ifa_addr == nullptr || a->ifa_addr->sa_family != AF_INET) continue;
      char buf[INET_ADDRSTRLEN];
      ::inet_ntop(AF_INET, &reinterpret_cast<const sockaddr_in*>(a->ifa_addr)->sin_addr, buf,
                  sizeof buf);
      on_control = on_control || std::string(buf) == net_->host("control").address;
    }
    ::freeifaddrs(list);
    ::_exit(on_control ? 0 : 1);
  }
  EXPECT_EQ(exit_code(pid), 0);
  EXPECT_EQ(net_->enter_host_of("plant"), 0);  // placed nowhere: stays in this namespace
}
