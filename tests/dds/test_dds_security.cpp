// DDS Security with a throw-away PKI: the loop's participants (certificates from the run's
// CA) exchange samples; an intruder with a certificate from another CA, even one that claims
// a legitimate name, is refused and injects nothing. Without security the same intruder
// injects freely, which is why the setting matters.
#include <gtest/gtest.h>
#include <sys/syscall.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "ncs/dds/config.hpp"
#include "ncs/dds/participant.hpp"
#include "ncs/dds/sample_channel.hpp"
#include "ncs/dds/security.hpp"
#include "ncs/transport/event_loop.hpp"
#include "ncs/transport/file_descriptor.hpp"
#include "ncs/transport/netns.hpp"

using namespace ncs;
using namespace ncs::dds;
using transport::EventLoop;
using transport::header_of;
using transport::LinkMessage;
using transport::monotonic_ns;

namespace fs = std::filesystem;

namespace {

constexpr std::int64_t kMs = 1'000'000;  // [ns]
constexpr SampleShape kShape{2, 1, 2};
constexpr std::uint64_t kInjectedK = 777'777;  // what only the intruder sends

LinkConfig sensor_link() {
  LinkConfig l;
  l.name = "sensor";
  l.transport = "dds";
  l.dds.topic = "secured_sensor";
  return l;
}

LinkMessage sample(std::uint64_t k) {
  SensorSample s;
  s.header.k = k;
  s.y = Vector::Constant(2, 0.5);
  s.u_applied = Vector::Constant(1, 0.0);
  return {s, monotonic_ns()};
}

// The intruder, in its own process: a writer on the loop's sensor topic that waits up to
// 3 s to be matched, then injects for 0.5 s. Exit 1 when it was matched, 0 when refused.
pid_t start_intruder(const SecurityFiles& security) {
  const pid_t pid = ::fork();
  if (pid != 0) return pid;
  int code = 100;
  try {
    EventLoop loop;
    auto p = std::make_shared<Participant>(Domain::open(0, network_from_environment()), security);
    DdsSampleChannel w(p, sensor_link(), SampleKind::kSensor, kShape, loop);
    const bool matched = w.wait_for_peers(1, 3000 * kMs);
    loop.add_periodic(monotonic_ns(), 10 * kMs, [&](std::uint64_t) { w.send(sample(kInjectedK)); });
    loop.run_until(monotonic_ns() + 500 * kMs);
    code = matched ? 1 : 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "intruder: %s\n", e.what());
  }
  ::_exit(code);
}

struct Outcome {
  int intruder_exit = -1;
  std::uint64_t legit = 0, injected = 0;
  std::uint32_t reader_peers = 0;
};

// Reader and legitimate writer in this process, the intruder in another; runs until the
// intruder has exited (an event: its pidfd becomes readable).
Outcome run_loop(const SecurityFiles& reader_id, const SecurityFiles& writer_id,
                 const SecurityFiles& intruder_id) {
  const pid_t intruder = start_intruder(intruder_id);  // before any Cyclone thread exists
  Outcome out;
  EventLoop loop;
  const auto domain = Domain::open(0, network_from_environment());
  auto rp = std::make_shared<Participant>(domain, reader_id);
  auto wp = std::make_shared<Participant>(domain, writer_id);
  DdsSampleChannel r(rp, sensor_link(), SampleKind::kSensor, kShape, loop);
  r.subscribe([&](const LinkMessage& m) {
    ++(header_of(m.sample).k == kInjectedK ? out.injected : out.legit);
  });
  DdsSampleChannel w(wp, sensor_link(), SampleKind::kSensor, kShape, loop);
  EXPECT_TRUE(w.wait_for_peers(1, 10'000 * kMs)) << "the legitimate writer found no reader";
  std::uint64_t k = 0;
  loop.add_periodic(monotonic_ns(), 10 * kMs, [&](std::uint64_t) { w.send(sample(++k)); });
  transport::FileDescriptor pidfd(static_cast<int>(::syscall(SYS_pidfd_open, intruder, 0)));
  EXPECT_TRUE(pidfd.valid());
  loop.add_reader(pidfd.get(), [&] { loop.stop(); });
  loop.add_timer_at(monotonic_ns() + 20'000 * kMs, [&] { loop.stop(); });
  loop.run();
  loop.remove_reader(pidfd.get());
  out.reader_peers = r.peers();
  int status = 0;
  ::waitpid(intruder, &status, 0);
  out.intruder_exit = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  return out;
}

class DdsSecurityTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (::geteuid() != 0)
      GTEST_SKIP() << "needs root: DDS tests run only inside a private network namespace";
    if (!transport::can_create_network_namespace())
      GTEST_SKIP() << "unshare(CLONE_NEWNET) is not permitted here (needs CAP_SYS_ADMIN)";
    transport::enter_private_network_namespace();
    dir_ = fs::temp_directory_path() / ("ncs-dds-pki-" + std::to_string(::getpid()));
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path dir_;
};

}  // namespace

TEST_F(DdsSecurityTest, SecuredLoopRunsAndAnIntruderFromAnotherCaInjectsNothing) {
  const ThrowAwayPki run_ca((dir_ / "run").string());
  const ThrowAwayPki other_ca((dir_ / "other").string(), "someone else's CA");
  // The intruder even claims the plant's name; only its CA differs.
  const Outcome o =
      run_loop(run_ca.identity("estimator"), run_ca.identity("plant"), other_ca.identity("plant"));
  EXPECT_EQ(o.intruder_exit, 0) << "the intruder's writer was matched";
  EXPECT_GT(o.legit, 0u) << "the secured loop delivered nothing";
  EXPECT_EQ(o.injected, 0u);
  EXPECT_EQ(o.reader_peers, 1u) << "the reader matched a writer besides the legitimate one";
}

TEST_F(DdsSecurityTest, AnIntruderWithoutCertificatesIsRefusedByASecuredLoop) {
  const ThrowAwayPki run_ca((dir_ / "run").string());
  const Outcome o = run_loop(run_ca.identity("estimator"), run_ca.identity("plant"), {});
  EXPECT_EQ(o.intruder_exit, 0);
  EXPECT_GT(o.legit, 0u);
  EXPECT_EQ(o.injected, 0u);
}

TEST_F(DdsSecurityTest, WithoutSecurityTheSameIntruderInjects) {
  const Outcome o = run_loop({}, {}, {});
  EXPECT_EQ(o.intruder_exit, 1) << "an unsecured loop should have matched the intruder";
  EXPECT_GT(o.legit, 0u);
  EXPECT_GT(o.injected, 0u) << "the intruder's samples should have reached the reader";
}
