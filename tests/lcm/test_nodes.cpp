// One process (ncs-estimator) started alone in a private network namespace, fed good,
// foreign, truncated and malformed messages: it counts and drops the bad ones, never
// crashes, and reports the counts in its DONE heartbeat.
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <map>
#include <ncs/actuation_t.hpp>
#include <ncs/control_t.hpp>
#include <ncs/heartbeat_t.hpp>
#include <ncs/sensor_t.hpp>
#include <string>

#include "ncs/transport/event_loop.hpp"
#include "ncs/transport/lcm_bus.hpp"
#include "ncs/transport/netns.hpp"
#include "ncs/transport/protocol.hpp"
#include "ncs/transport/translators.hpp"

extern char** environ;

using namespace ncs;
using namespace ncs::transport;

namespace {

constexpr std::int64_t kGuardNs = 10'000'000'000;  // a test that waits this long has failed

constexpr std::int64_t kCartPolePeriodNs = 10'000'000;  // scenarios/cart_pole.toml: Ts = 0.01

pid_t spawn(const std::string& exe, const std::string& scenario) {
  std::vector<std::string> args{exe, "--scenario", scenario};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  EXPECT_EQ(posix_spawn(&pid, exe.c_str(), nullptr, nullptr, argv.data(), environ), 0) << exe;
  return pid;
}

class NodeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (::geteuid() != 0)
      GTEST_SKIP() << "needs root: LCM tests run inside a private network namespace";
    if (!can_create_network_namespace())
      GTEST_SKIP() << "unshare(CLONE_NEWNET) is not permitted here";
    enter_private_network_namespace();  // before any thread or child: they inherit it
  }
};

}  // namespace

TEST_F(NodeTest, EstimatorCountsAndDropsBadMessagesAndSurvives) {
  const std::string scenario = std::string(NCS_SOURCE_DIR) + "/scenarios/cart_pole.toml";
  EventLoop loop;
  LcmBus bus;
  bus.attach(loop);
  std::string state = "none";
  std::map<std::string, std::int64_t> done_counters;
  bus.subscribe<ncs::heartbeat_t>(
      kHeartbeatChannel, [&](const ncs::heartbeat_t& hb, const lcm::ReceiveBuffer&) {
        if (hb.process != kEstimator) return;
        if (hb.state == ncs::heartbeat_t::READY && state == "none") {
          state = "ready";
          loop.stop();
        } else if (hb.state == ncs::heartbeat_t::RUNNING && state == "started") {
          state = "running";
          loop.stop();
        } else if (hb.state == ncs::heartbeat_t::DONE) {
          for (int i = 0; i < hb.ncounters; ++i)
            done_counters[hb.counter_name[static_cast<std::size_t>(i)]] =
                hb.counter[static_cast<std::size_t>(i)];
          state = "done";
          loop.stop();
        }
      });
  const pid_t pid = spawn(std::string(NCS_BINARY_DIR) + "/bin/ncs-estimator", scenario);
  auto wait_for = [&](const std::string& s) {
    loop.run_until(monotonic_ns() + kGuardNs);
    ASSERT_EQ(state, s);
  };
  wait_for("ready");

  state = "started";
  ncs::control_t start;
  start.command = ncs::control_t::START;
  start.t0_ns = monotonic_ns();
  bus.publish(kControlChannel, start);
  wait_for("running");

  SampleHeader h;
  const Vector y = Vector::Zero(2), u = Vector::Zero(1);
  bus.publish("NCS_SENSOR", to_wire(SensorSample{h, y, u}, monotonic_ns()));  // good
  bus.publish("NCS_SENSOR", to_wire(ActuationSample{h, u}, monotonic_ns()));  // foreign fingerprint
  auto bytes = std::vector<std::uint8_t>(64, 0xab);
  bus.publish_bytes("NCS_SENSOR", bytes.data(), 5);  // truncated
  h.k = 1;
  bus.publish("NCS_SENSOR",
              to_wire(SensorSample{h, Vector::Zero(3), u}, monotonic_ns()));  // wrong size
  auto nan = to_wire(SensorSample{h, y, u}, monotonic_ns());
  nan.y[0] = std::nan("");
  bus.publish("NCS_SENSOR", nan);  // non-finite
  // Sample 2 exists from t0 + 2·Ts on; the estimator refuses an index more than one
  // period ahead of its clock (core/sample_clock.hpp), so wait for that instant.
  loop.run_until(start.t0_ns + 2 * kCartPolePeriodNs);
  h.k = 2;
  bus.publish("NCS_SENSOR", to_wire(SensorSample{h, y, u}, monotonic_ns()));  // good again
  bus.publish("NCS_SENSOR", to_wire(SensorSample{h, y, u}, monotonic_ns()));  // duplicate

  ncs::control_t stop;
  stop.command = ncs::control_t::STOP;
  bus.publish(kControlChannel, stop);
  wait_for("done");

  EXPECT_EQ(done_counters["accepted"], 2);
  EXPECT_EQ(done_counters["decode_failures"], 2);
  EXPECT_EQ(done_counters["malformed"], 2);
  EXPECT_EQ(done_counters["duplicate"], 1);
  EXPECT_EQ(done_counters["missing"], 1);  // k = 1 never arrived in a usable form
  EXPECT_EQ(done_counters["samples_future"], 0);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "status " << status;
}
