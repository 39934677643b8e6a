// One process (ncs-estimator) started alone in a private network namespace, as by hand
// (its run key in a file), fed good, foreign, truncated and malformed messages, and forged,
// unsigned and replayed control: it counts and drops the bad ones, never crashes, obeys
// only the signed START and STOP, and reports the counts in its DONE heartbeat.
#include <gtest/gtest.h>
#include <spawn.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <ncs/actuation_t.hpp>
#include <ncs/control_t.hpp>
#include <ncs/heartbeat_t.hpp>
#include <ncs/sensor_t.hpp>
#include <string>

#include "ncs/transport/child_process.hpp"
#include "ncs/transport/control_auth.hpp"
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

constexpr const char* kRunKeyHex = "000102030405060708090a0b0c0d0e0f";

class NodeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (::geteuid() != 0)
      GTEST_SKIP() << "needs root: LCM tests run inside a private network namespace";
    if (!can_create_network_namespace())
      GTEST_SKIP() << "unshare(CLONE_NEWNET) is not permitted here";
    enter_private_network_namespace();  // before any thread or child: they inherit it
    // The run key a process started by hand reads (protocol.hpp), private to its owner.
    key_file_ = std::filesystem::temp_directory_path() /
                ("ncs-node-test-" + std::to_string(::getpid()) + ".key");
    std::ofstream(key_file_) << kRunKeyHex << '\n';
    ASSERT_EQ(::chmod(key_file_.c_str(), 0600), 0);
    ASSERT_EQ(::setenv(kControlKeyFileEnv, key_file_.c_str(), 1), 0);
  }
  void TearDown() override {
    if (!key_file_.empty()) std::filesystem::remove(key_file_);
  }
  // The test speaks as the launcher, with the same run key.
  ControlAuthenticator launcher_{kLauncher,
                                 ControlKeys::from_run_key(parse_key_text(kRunKeyHex, "test"))};
  std::filesystem::path key_file_;
};

}  // namespace

TEST_F(NodeTest, EstimatorCountsAndDropsBadMessagesAndSurvives) {
  const std::string scenario = std::string(NCS_SOURCE_DIR) + "/scenarios/cart_pole.toml";
  EventLoop loop;
  LcmBus bus;
  bus.authenticate_with(&launcher_);
  bus.attach(loop);
  std::string state = "none";
  std::map<std::string, std::int64_t> done_counters;
  bus.subscribe_authenticated<ncs::heartbeat_t>(
      kHeartbeatChannel, {kEstimator}, [&](const ncs::heartbeat_t& hb, const std::string&) {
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
        return true;
      });
  const pid_t pid = spawn(std::string(NCS_BINARY_DIR) + "/bin/ncs-estimator", scenario);
  auto wait_for = [&](const std::string& s) {
    loop.run_until(monotonic_ns() + kGuardNs);
    ASSERT_EQ(state, s);
  };
  wait_for("ready");

  state = "started";
  ncs::control_t start{};
  start.command = ncs::control_t::START;
  start.t0_ns = monotonic_ns();
  start.speed = 1.0;
  bus.publish_authenticated(kControlChannel, start);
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

  ncs::control_t stop{};
  stop.command = ncs::control_t::STOP;
  bus.publish_authenticated(kControlChannel, stop);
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

TEST_F(NodeTest, OnlyTheLaunchersSignedControlIsObeyedAndEveryForgeryIsCounted) {
  const std::string scenario = std::string(NCS_SOURCE_DIR) + "/scenarios/cart_pole.toml";
  EventLoop loop;
  LcmBus bus;
  bus.authenticate_with(&launcher_);
  bus.attach(loop);
  std::int8_t state = -1;
  std::map<std::string, std::int64_t> counters;
  bus.subscribe_authenticated<ncs::heartbeat_t>(
      kHeartbeatChannel, {kEstimator}, [&](const ncs::heartbeat_t& hb, const std::string&) {
        state = hb.state;
        for (std::size_t i = 0; i < hb.counter_name.size(); ++i)
          counters[hb.counter_name[i]] = hb.counter[i];
        return true;
      });
  // What an attacker on the bus sees is what the test sees: raw datagrams on NCS_CONTROL.
  std::vector<std::vector<std::uint8_t>> control_seen;
  bus.lcm_for(kControlChannel).subscribeFunction(
      kControlChannel,
      +[](const lcm::ReceiveBuffer* rbuf, const std::string&,
          std::vector<std::vector<std::uint8_t>>* seen) {
        const auto* p = static_cast<const std::uint8_t*>(rbuf->data);
        seen->emplace_back(p, p + rbuf->data_size);
      },
      &control_seen);
  const pid_t pid = spawn(std::string(NCS_BINARY_DIR) + "/bin/ncs-estimator", scenario);
  const auto settle = [&] { loop.run_until(monotonic_ns() + 300'000'000); };
  const auto wait_for = [&](std::int8_t s) {
    for (const auto end = monotonic_ns() + kGuardNs; state != s && monotonic_ns() < end;)
      loop.run_until(monotonic_ns() + 20'000'000);
    ASSERT_EQ(state, s);
  };
  wait_for(ncs::heartbeat_t::READY);

  ncs::control_t start{};
  start.command = ncs::control_t::START;
  start.t0_ns = monotonic_ns();
  start.speed = 1.0;
  ncs::control_t stop{};
  stop.command = ncs::control_t::STOP;
  const auto body = [](const ncs::control_t& c) {
    std::vector<std::uint8_t> b(static_cast<std::size_t>(c.getEncodedSize()));
    c.encode(b.data(), 0, static_cast<int>(b.size()));
    return b;
  };
  ControlAuthenticator stranger(kLauncher, ControlKeys::from_run_key(random_run_key()));
  ControlAuthenticator plant(kPlant, ControlKeys::from_run_key(parse_key_text(kRunKeyHex, "t")));
  std::vector<std::uint8_t> sealed;

  // START unsigned, under another key, and signed by a process that is not the launcher.
  bus.publish(kControlChannel, start);
  stranger.seal(kControlChannel, body(start), sealed);
  bus.publish_bytes(kControlChannel, sealed.data(), sealed.size());
  plant.seal(kControlChannel, body(start), sealed);
  bus.publish_bytes(kControlChannel, sealed.data(), sealed.size());
  settle();
  EXPECT_EQ(state, static_cast<std::int8_t>(ncs::heartbeat_t::READY));  // none of them started it
  ASSERT_EQ(control_seen.size(), 3u);  // yet all three were on the bus

  // The genuine START, captured and replayed: obeyed once, the copy counted.
  launcher_.seal(kControlChannel, body(start), sealed);
  bus.publish_bytes(kControlChannel, sealed.data(), sealed.size());
  wait_for(ncs::heartbeat_t::RUNNING);
  bus.publish_bytes(kControlChannel, sealed.data(), sealed.size());

  // STOP unsigned and under another key: it keeps running.
  bus.publish(kControlChannel, stop);
  stranger.seal(kControlChannel, body(stop), sealed);
  bus.publish_bytes(kControlChannel, sealed.data(), sealed.size());
  settle();
  EXPECT_EQ(state, static_cast<std::int8_t>(ncs::heartbeat_t::RUNNING));
  int status = 0;
  EXPECT_EQ(::waitpid(pid, &status, WNOHANG), 0) << "a forged STOP stopped it";

  bus.publish_authenticated(kControlChannel, stop);
  wait_for(ncs::heartbeat_t::DONE);
  EXPECT_EQ(counters["control.accepted"], 2);  // the START and the STOP
  EXPECT_EQ(counters["control.malformed"], 2);
  EXPECT_EQ(counters["control.bad_mac"], 2);
  EXPECT_EQ(counters["control.unknown_sender"], 1);
  EXPECT_EQ(counters["control.replayed"], 1);
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "status " << status;
}

TEST_F(NodeTest, AProcessWithoutAKeyRefusesToStartAndSaysHow) {
  ASSERT_EQ(::unsetenv(kControlKeyFileEnv), 0);
  ChildOptions o;
  o.argv = {std::string(NCS_BINARY_DIR) + "/bin/ncs-estimator", "--scenario",
            std::string(NCS_SOURCE_DIR) + "/scenarios/cart_pole.toml"};
  const ChildResult r = run_child(o);
  EXPECT_TRUE(r.status.exited() && r.status.exit_code() == 3) << r.status.describe();
  EXPECT_NE(r.err.find("no control-plane key for estimator"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(kControlKeyFileEnv), std::string::npos) << r.err;
}
