// The fault table against `ncs run` (label hostile): a process killed or stopped, the
// launcher interrupted or killed, a full disk. Each run fails with its reason, or is left
// visibly incomplete, and the run directory loses nothing it claims. Then the control plane
// attacked (forge_control): forged STOP, DONE, counters, truth and residuals, a replay and
// a flood, each shown to reach the bus and to decode, each counted and without effect.
// Every wait is on an event (the event log growing, a line of the launcher's), never a
// fixed sleep.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/stat.h>
#include <time.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <lcm/lcm-cpp.hpp>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "ncs/transport/child_process.hpp"
#include "ncs/transport/file_descriptor.hpp"
#include "support/ncs_command.hpp"

namespace fs = std::filesystem;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

fs::path fresh_dir(const std::string& name) {
  const auto d =
      fs::temp_directory_path() / ("ncs-fault-" + name + "-" + std::to_string(::getpid()));
  fs::remove_all(d);
  fs::remove_all(d.string() + ".incomplete");
  return d;
}

json summary(const fs::path& dir) {
  std::ifstream in(dir / "summary.json");
  return json::parse(in);
}

std::int64_t realtime_us() {
  timespec ts{};
  ::clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000 + ts.tv_nsec / 1000;
}

// `ncs run` (the built-in cart-pole, 10 s, so its children name the run directory on
// their command line) with its stderr read by the test.
class Launcher {
 public:
  explicit Launcher(std::vector<std::string> argv) {
    ncs::transport::ChildOptions o;
    o.argv = std::move(argv);
    o.stderr_to = ncs::transport::ChildOutput::kPipe;
    child_.emplace(std::move(o));
    ::fcntl(child_->stderr_pipe().get(), F_SETFL, O_NONBLOCK);
  }
  // Reads stderr until `text` appears or `seconds` pass; true when it appeared.
  bool wait_for_stderr(const std::string& text, double seconds) {
    const auto end = Clock::now() + std::chrono::duration<double>(seconds);
    while (err_.find(text) == std::string::npos) {
      const auto left =
          std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now()).count();
      if (left <= 0) return false;
      pollfd p{child_->stderr_pipe().get(), POLLIN, 0};
      if (::poll(&p, 1, static_cast<int>(left)) <= 0) continue;
      if (!read_some()) return err_.find(text) != std::string::npos;
    }
    return true;
  }
  int wait() {
    while (read_some()) {
      pollfd p{child_->stderr_pipe().get(), POLLIN, 0};
      ::poll(&p, 1, 1000);
    }
    const auto status = child_->wait();
    return status.exited() ? status.exit_code() : 128 + status.signal();
  }
  void signal(int sig) { child_->signal(sig); }
  pid_t pid() const { return child_->pid(); }
  const std::string& stderr_text() const { return err_; }

 private:
  bool read_some() {  // false at end of file
    char buf[4096];
    for (;;) {
      const ssize_t n = ::read(child_->stderr_pipe().get(), buf, sizeof buf);
      if (n > 0) {
        err_.append(buf, static_cast<std::size_t>(n));
        continue;
      }
      return n < 0 && (errno == EAGAIN || errno == EINTR);
    }
  }
  std::optional<ncs::transport::ChildProcess> child_;
  std::string err_;
};

// Waits until `file` has at least `bytes` (the run is under way); false after 30 s.
bool wait_for_size(const fs::path& file, std::uintmax_t bytes) {
  const auto end = Clock::now() + std::chrono::seconds(30);
  while (Clock::now() < end) {
    std::error_code ec;
    if (fs::file_size(file, ec) >= bytes && !ec) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));  // polling, not a wait
  }
  return false;
}

// Processes whose command line mentions `needle` (the run's children name its directory).
std::vector<pid_t> processes_mentioning(const std::string& needle) {
  std::vector<pid_t> out;
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream in(e.path() / "cmdline");
    std::string cmd((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    if (cmd.find(needle) != std::string::npos) out.push_back(std::stoi(name));
  }
  return out;
}

// The child of `parent` running `comm`; -1 when none (yet).
pid_t child_named(pid_t parent, const std::string& comm) {
  for (const auto& e : fs::directory_iterator("/proc")) {
    const std::string name = e.path().filename().string();
    if (name.find_first_not_of("0123456789") != std::string::npos) continue;
    std::ifstream in(e.path() / "stat");
    std::string stat((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    const auto open = stat.find('('), close = stat.rfind(')');
    if (open == std::string::npos || close == std::string::npos) continue;
    std::istringstream rest(stat.substr(close + 2));
    char state = 0;
    pid_t ppid = 0;
    rest >> state >> ppid;
    if (ppid == parent && stat.substr(open + 1, close - open - 1) == comm) return std::stoi(name);
  }
  return -1;
}

// Every event of an LCM log with LCM's own reader: how many, and the last one's time.
std::pair<std::int64_t, std::int64_t> read_log(const fs::path& file) {
  lcm::LogFile log(file.string(), "r");
  EXPECT_TRUE(log.good()) << file;
  std::int64_t n = 0, last = 0;
  while (const lcm::LogEvent* ev = log.readNextEvent()) {
    ++n;
    last = ev->timestamp;
  }
  return {n, last};
}

std::string joined(const json& errors) {
  std::string s;
  for (const auto& e : errors) s += e.get<std::string>() + "\n";
  return s;
}

class Faults : public ::testing::Test {
 protected:
  void SetUp() override {
    if (::geteuid() != 0) GTEST_SKIP() << "needs root for the launcher's private network namespace";
  }
  const std::string ncs_ = ncs::test::ncs_executable();
};

}  // namespace

TEST_F(Faults, AKilledPlantFailsTheRunAndItsExpectationsWithTheReason) {
  const auto dir = fresh_dir("kill-plant");
  EXPECT_EQ(ncs::test::run_ncs({"run", "--out", dir.string(), "-q", "--kill", "plant@3"}), 3);
  const json j = summary(dir);
  EXPECT_NE(joined(j["errors"]).find("plant exited unexpectedly"), std::string::npos);
  EXPECT_EQ(j["processes"]["plant"]["signal"], 9);
  // About 700 of 1000 samples were never seen: [expect] must not pass them.
  EXPECT_GT(j["unscored_samples"].get<int>(), 600);
  EXPECT_FALSE(j["expect"]["passed"].get<bool>());
  EXPECT_NE(j["expect"]["failures"].dump().find("samples were not scored"), std::string::npos)
      << j["expect"].dump();
  // Nothing lost: the log holds every event the summary counts.
  EXPECT_EQ(read_log(dir / "events.lcmlog").first, j["events_logged"].get<std::int64_t>());
  fs::remove_all(dir);
}

TEST_F(Faults, AStoppedEstimatorIsAnError) {
  const auto dir = fresh_dir("sigstop");
  Launcher run({ncs_, "run", "--out", dir.string(), "-q"});
  // Under way: truth and heartbeats in the log, then SIGSTOP until the launcher notices.
  ASSERT_TRUE(wait_for_size(dir.string() + ".incomplete/events.lcmlog", 100'000));
  const pid_t estimator = child_named(run.pid(), "ncs-estimator");
  ASSERT_GT(estimator, 0);
  ASSERT_EQ(::kill(estimator, SIGSTOP), 0);
  const bool noticed = run.wait_for_stderr("estimator sent no heartbeat", 5.0);
  ::kill(estimator, SIGCONT);
  EXPECT_TRUE(noticed) << run.stderr_text();
  EXPECT_EQ(run.wait(), 3) << run.stderr_text();
  const json j = summary(dir);
  EXPECT_NE(joined(j["errors"]).find("estimator sent no heartbeat for"), std::string::npos)
      << j["errors"].dump();
  fs::remove_all(dir);
}

TEST_F(Faults, SigintOfTheLauncherFailsTheRunWithItsReasonAndKeepsItsRecord) {
  const auto dir = fresh_dir("sigint");
  Launcher run({ncs_, "run", "--out", dir.string(), "-q"});
  ASSERT_TRUE(wait_for_size(dir.string() + ".incomplete/events.lcmlog", 100'000));
  run.signal(SIGINT);
  EXPECT_EQ(run.wait(), 3) << run.stderr_text();
  const json j = summary(dir);  // stopped in order: a complete record of a failed run
  EXPECT_NE(joined(j["errors"]).find("interrupted by signal 2"), std::string::npos);
  EXPECT_GT(j["unscored_samples"].get<int>(), 0);
  EXPECT_FALSE(j["expect"]["passed"].get<bool>());
  EXPECT_EQ(read_log(dir / "events.lcmlog").first, j["events_logged"].get<std::int64_t>());
  EXPECT_TRUE(processes_mentioning(dir.string()).empty());
  fs::remove_all(dir);
}

TEST_F(Faults, SigkillOfTheLauncherLeavesAVisiblyIncompleteRunLosingUnderASecond) {
  const auto dir = fresh_dir("sigkill");
  const fs::path incomplete = dir.string() + ".incomplete";
  Launcher run({ncs_, "run", "--out", dir.string(), "-q"});
  ASSERT_TRUE(wait_for_size(incomplete / "events.lcmlog", 200'000));
  const std::int64_t killed_us = realtime_us();
  run.signal(SIGKILL);
  EXPECT_EQ(run.wait(), 128 + SIGKILL);
  // No directory that claims a run; the incomplete one keeps the log up to the kill.
  EXPECT_FALSE(fs::exists(dir));
  EXPECT_FALSE(fs::exists(incomplete / "summary.json"));
  const auto [events, last_us] = read_log(incomplete / "events.lcmlog");
  EXPECT_GT(events, 1000);
  EXPECT_LT(killed_us - last_us, 500'000) << "the log lost more than half a second";
  std::cout << "ncs run SIGKILLed: the log's last event " << (killed_us - last_us) / 1000
            << " ms before the kill, " << events << " events kept\n";
  // The children follow their parent (no orphans), and a rerun refuses to hide the record.
  const auto end = Clock::now() + std::chrono::seconds(10);
  while (!processes_mentioning(dir.string()).empty() && Clock::now() < end)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_TRUE(processes_mentioning(dir.string()).empty());
  EXPECT_EQ(ncs::test::run_ncs({"run", "--out", dir.string(), "-q"}), 2);
  EXPECT_TRUE(fs::exists(incomplete / "events.lcmlog"));
  fs::remove_all(incomplete);
}

TEST_F(Faults, AFullDiskStopsTheRunWithAClearError) {
  // A 300 kB tmpfs in a mount namespace of the run's own: the event log fills it in seconds.
  const auto mnt = fresh_dir("full");
  fs::create_directories(mnt);
  const std::string script =
      "mount -t tmpfs -o size=300k ncs-full \"$1\" && exec \"$2\" run --out \"$1/run\" -q";
  Launcher run({"/usr/bin/unshare", "--mount", "--propagation", "private", "/bin/sh", "-c", script,
                "sh", mnt.string(), ncs_});
  EXPECT_EQ(run.wait(), 3) << run.stderr_text();
  EXPECT_NE(run.stderr_text().find("No space left on device"), std::string::npos)
      << run.stderr_text();
  EXPECT_NE(run.stderr_text().find("events.lcmlog failed"), std::string::npos) << run.stderr_text();
  EXPECT_TRUE(processes_mentioning(mnt.string()).empty());
  fs::remove_all(mnt);
}

TEST_F(Faults, KillTimesOutsideTheRunAreRefusedBeforeAnythingStarts) {
  const auto dir = fresh_dir("kill-times");
  for (const char* bad :
       {"plant@1e400", "plant@-1", "plant@10", "plant@nan", "plant@", "plant@3x"}) {
    SCOPED_TRACE(bad);
    EXPECT_EQ(ncs::test::run_ncs({"run", "--out", dir.string(), "-q", "--kill", bad}), 2);
    EXPECT_FALSE(fs::exists(dir));
    EXPECT_FALSE(fs::exists(dir.string() + ".incomplete"));
  }
}

// --- The control plane under attack, from inside the run's own network namespace ---

namespace {

// What forge_control reported: how many of its datagrams it heard back over the bus and
// how many of those lcm-gen's own decoder takes (an unauthenticated receiver would act).
struct Forgery {
  bool ok = false;
  std::int64_t seen = -1, decoded = -1;
  std::string output;
};

// Plays `attack` with forge_control inside the network namespace of `run`'s launcher.
Forgery forge(const Launcher& run, const std::string& attack, int count,
              const std::string& process = "plant") {
  const std::string netns = "/proc/" + std::to_string(run.pid()) + "/ns/net";
  ncs::transport::FileDescriptor ns(::open(netns.c_str(), O_RDONLY | O_CLOEXEC));
  Forgery f;
  if (!ns.valid()) return f;
  ncs::transport::ChildOptions o;
  o.argv = {std::string(NCS_BINARY_DIR) + "/bin/forge_control", "udpm://239.255.76.67:7667?ttl=0",
            attack, std::to_string(count), process};
  o.network_namespace = ns.get();
  const auto r = ncs::transport::run_child(std::move(o));
  f.output = r.out + r.err;
  std::istringstream in(r.out);
  std::string seen, decoded;
  in >> seen >> f.seen >> decoded >> f.decoded;
  f.ok = r.status.success() && seen == "seen" && decoded == "decoded";
  return f;
}

// The forged datagrams really were on the bus, and would decode without authentication:
// the attack is live, so what the run survives below is not survived by default.
void expect_live(const Forgery& f, int count) {
  ASSERT_TRUE(f.ok) << f.output;
  EXPECT_EQ(f.seen, count) << f.output;
  EXPECT_EQ(f.decoded, count) << f.output;
}

// An attacked run whose result is that of an unattacked one: exit 0, no error, every one of
// the 1000 samples scored, a stable loop, [expect] passed, every process done.
void expect_unaffected(int rc, const json& j, const std::string& stderr_text) {
  EXPECT_EQ(rc, 0) << stderr_text;
  EXPECT_TRUE(j["errors"].empty()) << j["errors"].dump();
  EXPECT_EQ(j["samples"], 1000);
  EXPECT_EQ(j["unscored_samples"], 0);
  EXPECT_TRUE(j["stable"].get<bool>()) << j.dump();
  EXPECT_TRUE(j["expect"]["passed"].get<bool>()) << j["expect"].dump();
  for (const char* p : {"plant", "estimator", "controller"}) {
    EXPECT_TRUE(j["processes"][p]["done"].get<bool>()) << p;
    EXPECT_EQ(j["processes"][p]["exit_code"], 0) << p;
  }
}

std::int64_t refused(const json& j, const char* channel, const char* reason) {
  const auto& c = j["control_plane"]["channels"];
  return c.contains(channel) ? c[channel].value(reason, std::int64_t{0}) : 0;
}

std::int64_t process_refused(const json& j, const char* process, const char* reason) {
  return j["control_plane"]["processes"][process].value(reason, std::int64_t{0});
}

class ControlPlane : public Faults {
 protected:
  // `ncs run` under way: the event log has grown past its first 100 kB.
  void start(const std::string& name) {
    dir_ = fresh_dir(name);
    run_.emplace(std::vector<std::string>{ncs_, "run", "--out", dir_.string(), "-q"});
    ASSERT_TRUE(wait_for_size(dir_.string() + ".incomplete/events.lcmlog", 100'000));
  }
  json finish(int& rc) {
    rc = run_->wait();
    std::cout << "ncs run stderr:\n" << run_->stderr_text();
    return summary(dir_);
  }
  void TearDown() override {
    if (!dir_.empty()) fs::remove_all(dir_);
  }
  fs::path dir_;
  std::optional<Launcher> run_;
};

}  // namespace

// A forged STOP, unsigned or under another key, used to stop every process at once.
TEST_F(ControlPlane, AForgedStopStopsNothing) {
  start("forged-stop");
  const Forgery unsigned_stop = forge(*run_, "stop", 25);
  const Forgery wrong_key = forge(*run_, "stop-wrong-key", 25);
  expect_live(unsigned_stop, 25);
  expect_live(wrong_key, 25);
  int rc = 0;
  const json j = finish(rc);
  expect_unaffected(rc, j, run_->stderr_text());
  for (const char* p : {"plant", "estimator", "controller"}) {
    EXPECT_EQ(process_refused(j, p, "malformed"), 25) << p;
    EXPECT_EQ(process_refused(j, p, "bad_mac"), 25) << p;
    EXPECT_GT(process_refused(j, p, "accepted"), 0) << p;  // the genuine START and STOP
  }
}

// A forged DONE for the plant used to end the run at once with "passed", 594 samples
// unscored; then it was reported as an error. Unsigned, it is now refused and counted.
TEST_F(ControlPlane, AForgedDoneNeverEndsOrFailsTheRun) {
  start("forged-done");
  const Forgery f = forge(*run_, "done", 25, "plant");
  expect_live(f, 25);
  int rc = 0;
  const json j = finish(rc);
  expect_unaffected(rc, j, run_->stderr_text());
  EXPECT_EQ(run_->stderr_text().find("reported DONE"), std::string::npos);
  EXPECT_EQ(refused(j, "NCS_HEARTBEAT", "malformed"), 25);
}

// Forged heartbeat counters used to land in summary.json as the plant's own.
TEST_F(ControlPlane, ForgedHeartbeatCountersNeverReachTheSummary) {
  start("forged-counters");
  const Forgery f = forge(*run_, "counters", 25, "plant");
  expect_live(f, 25);
  int rc = 0;
  const json j = finish(rc);
  expect_unaffected(rc, j, run_->stderr_text());
  const auto& plant = j["processes"]["plant"]["counters"];
  EXPECT_EQ(plant["samples"], 1001);  // not the forged 999999
  EXPECT_NE(plant["deadline_misses"], 424242);
  EXPECT_EQ(plant["link.sensor.sent"], 1001);
  EXPECT_NE(j["deadline_misses"], 424242);
  EXPECT_EQ(refused(j, "NCS_HEARTBEAT", "malformed"), 25);
}

// Truth 2 s ahead of the plant with states of 1e6 would claim those samples first and
// make the loop "unstable"; residuals ahead in alarm would be false alarms. Neither counts.
TEST_F(ControlPlane, ForgedTruthAndResidualsNeverChangeTheVerdict) {
  start("forged-telemetry");
  const Forgery truth = forge(*run_, "truth", 50);
  const Forgery residual = forge(*run_, "residual", 50);
  expect_live(truth, 50);
  expect_live(residual, 50);
  int rc = 0;
  const json j = finish(rc);
  expect_unaffected(rc, j, run_->stderr_text());
  EXPECT_EQ(refused(j, "NCS_TRUTH", "bad_mac"), 50);  // signed, but under a stranger's key
  EXPECT_EQ(refused(j, "NCS_RESIDUAL", "malformed"), 50);
  EXPECT_EQ(process_refused(j, "controller", "malformed"), 50);  // it reads residuals too
}

// A genuine heartbeat, captured and sent again: its tag verifies, its sequence number
// does not move.
TEST_F(ControlPlane, AReplayedGenuineHeartbeatIsCountedAndIgnored) {
  start("replay");
  const Forgery f = forge(*run_, "replay", 25);
  expect_live(f, 25);
  int rc = 0;
  const json j = finish(rc);
  expect_unaffected(rc, j, run_->stderr_text());
  EXPECT_EQ(refused(j, "NCS_HEARTBEAT", "replayed"), 25);
}

// 8000 datagrams in 2 s over the control channels: garbage, unsigned STOPs and DONEs,
// STOPs under another key. No crash, each counted, the run as if unattacked.
TEST_F(ControlPlane, AFloodOfForgedControlIsCountedAndSurvived) {
  start("flood");
  const Forgery f = forge(*run_, "flood", 8000);
  ASSERT_TRUE(f.ok) << f.output;
  EXPECT_GT(f.seen, 7000) << f.output;
  int rc = 0;
  const json j = finish(rc);
  expect_unaffected(rc, j, run_->stderr_text());
  const auto& launcher = j["control_plane"]["launcher"];
  EXPECT_GT(launcher["malformed"].get<std::int64_t>(), 3000);  // garbage and unsigned DONEs
  for (const char* p : {"plant", "estimator", "controller"}) {
    EXPECT_GT(process_refused(j, p, "malformed"), 1500) << p;  // unsigned STOPs
    EXPECT_GT(process_refused(j, p, "bad_mac"), 1500) << p;    // STOPs under another key
  }
}

// --- The loop's own links under attack: no authentication there, so each receiver's
// bounds must hold (issue 11: a forged k = 2^62 command used to make the next 611 genuine
// ones stale, five sensor samples at 2^40 made the estimator bridge about 10^12 samples) ---

namespace {

std::int64_t counter(const json& j, const char* process, const std::string& name) {
  const auto& c = j["processes"][process]["counters"];
  return c.contains(name) ? c[name].get<std::int64_t>() : -1;
}

}  // namespace

// Sensor samples, estimates and commands with indices far ahead of every receiver's clock:
// each refused at the receiver, counted, and the loop's result that of an unattacked run.
TEST_F(ControlPlane, FutureIndicesOnTheLoopsLinksAreRefusedAndCounted) {
  start("future-indices");
  const Forgery sensor = forge(*run_, "future-sensor", 25);
  const Forgery estimate = forge(*run_, "future-estimate", 25);
  const Forgery actuation = forge(*run_, "future-actuation", 25);
  expect_live(sensor, 25);
  expect_live(estimate, 25);
  expect_live(actuation, 25);
  int rc = 0;
  const json j = finish(rc);
  expect_unaffected(rc, j, run_->stderr_text());
  EXPECT_EQ(counter(j, "estimator", "samples_future"), 25) << j["processes"].dump();
  EXPECT_EQ(counter(j, "controller", "estimates_future"), 25) << j["processes"].dump();
  EXPECT_EQ(counter(j, "plant", "commands_future"), 25) << j["processes"].dump();
  // Nothing was bridged: the estimator's missing samples are the link's own losses (none).
  EXPECT_EQ(counter(j, "estimator", "missing"), 0) << j["processes"]["estimator"].dump();
  // The launcher's recorder heard them too, and refused each as outside the run.
  EXPECT_EQ(j["recorder_refused"]["outside_run"], 75) << j["recorder_refused"].dump();
  EXPECT_EQ(j["recorder_refused"]["late_signed"], 0) << j["recorder_refused"].dump();
}

// Lengths no decoder may trust: a sensor sample claiming -32768 outputs, and the 47-byte
// heartbeat with a name length of INT32_MIN that used to crash the launcher. Each is
// refused before any allocation, counted where it arrives, and the run goes on.
TEST_F(ControlPlane, AbsurdLengthsAreRefusedAndCounted) {
  start("absurd-lengths");
  const Forgery sensor = forge(*run_, "short-sensor", 25);
  const Forgery heartbeat = forge(*run_, "negative-string", 25);
  ASSERT_TRUE(sensor.ok) << sensor.output;
  ASSERT_TRUE(heartbeat.ok) << heartbeat.output;
  EXPECT_EQ(sensor.seen, 25) << sensor.output;
  EXPECT_EQ(heartbeat.seen, 25) << heartbeat.output;
  int rc = 0;
  const json j = finish(rc);
  expect_unaffected(rc, j, run_->stderr_text());
  // Refused by the bounded decoder (a decode failure on the sensor link's receive side),
  // before the translator's checks of a decoded sample (malformed).
  EXPECT_EQ(counter(j, "estimator", "rx.sensor.decode_failures"), 25)
      << j["processes"]["estimator"].dump();
  EXPECT_EQ(counter(j, "estimator", "rx.sensor.malformed"), 0);
  EXPECT_EQ(counter(j, "estimator", "accepted"), 1001);  // every genuine sample
  EXPECT_EQ(refused(j, "NCS_HEARTBEAT", "malformed"), 25) << j["control_plane"].dump();
}
