// run_processes: spawn, handshake, run in real time, record, stop, score.
#include "ncs/launch/run.hpp"

#include <fcntl.h>
#include <fmt/format.h>
#include <fmt/ostream.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <memory>
#include <ncs/control_t.hpp>
#include <ncs/heartbeat_t.hpp>
#include <optional>
#include <stdexcept>

#include "ncs/core/design_codec.hpp"
#include "ncs/core/sample_clock.hpp"
#include "ncs/dds/hosts.hpp"
#include "ncs/transport/child_process.hpp"
#include "ncs/transport/control_auth.hpp"
#include "ncs/transport/event_loop.hpp"
#include "ncs/transport/file_descriptor.hpp"
#include "ncs/transport/lcm_bus.hpp"
#include "ncs/transport/protocol.hpp"
#include "ncs/transport/sealed_memory_file.hpp"
#include "progress_line.hpp"
#include "run_hosts.hpp"
#include "run_listener.hpp"

namespace ncs {

using transport::FileDescriptor;
using transport::monotonic_ns;

std::vector<std::string> process_argv(const std::string& exe, const std::string& scenario_path,
                                      const std::string& lcm_url, double speed) {
  std::vector<std::string> argv{exe, "--scenario", scenario_path, "--lcm-url", lcm_url};
  if (speed != 1.0) {
    argv.emplace_back("--speed");
    argv.push_back(fmt::format("{}", speed));  // shortest round trip: the child's is the same
  }
  return argv;
}

std::string run_lcm_url(const Scenario& scenario, const std::string& requested) {
  if (!requested.empty()) return requested;
  return scenario.hosts.empty() ? transport::LcmBus::kDefaultUrl : dds::kMultiHostLcmUrl;
}

std::string manual_host_commands(const Scenario& scenario, const std::string& scenario_path,
                                 const std::string& lcm_url, double speed) {
  const bool any_dds = scenario.links.sensor.transport == "dds" ||
                       scenario.links.estimate.transport == "dds" ||
                       scenario.links.actuation.transport == "dds";
  std::vector<std::pair<std::string, std::string>> placements;
  for (const char* process :
       {transport::kPlant, transport::kEstimator, transport::kController, transport::kAttacker}) {
    const auto it = scenario.hosts.find(process);
    if (it != scenario.hosts.end()) placements.emplace_back(it->first, it->second);
  }
  std::string out = fmt::format(
      "Start each process by hand on its host, from the same ncs build and a copy of the "
      "scenario file on every host (put it at {0} or change --scenario):\n",
      scenario_path);
  for (const auto& host : dds::HostNetwork::hosts_of(placements)) {
    fmt::format_to(std::back_inserter(out), "  on host {}:\n", host);
    for (const auto& [process, on] : placements) {
      if (on != host) continue;
      std::string env = fmt::format("{}=<key file> ", transport::kControlKeyFileEnv);
      if (any_dds) env += "NCS_DDS_INTERFACE=<its interface> ";
      if (scenario.dds.security)
        env += fmt::format("NCS_DDS_SECURITY_DIR=<pki dir> NCS_DDS_IDENTITY={} ", process);
      const auto argv = process_argv("ncs-" + process, scenario_path, lcm_url, speed);
      fmt::format_to(std::back_inserter(out), "    {}{} {} '{}' {} '{}'", env, argv[0], argv[1],
                     argv[2], argv[3], argv[4]);
      for (std::size_t i = 5; i + 1 < argv.size(); i += 2)
        fmt::format_to(std::back_inserter(out), " {} {}", argv[i], argv[i + 1]);
      out += '\n';
    }
  }
  out += fmt::format(
      "LCM with ttl=1 reaches hosts on one subnet (one router hop is ttl=2). The processes "
      "become READY and wait for START on {} from a launcher that starts nothing and "
      "coordinates, records and scores them (run_processes with RunOptions::spawn_processes "
      "= false), on a host of the same subnet.\n",
      transport::kControlChannel);
  out += fmt::format(
      "{0}: the control plane is authenticated. Make one run key for this run (`openssl rand "
      "-hex 16 > run.key; chmod 600 run.key`), copy it to every host (mode 0600, owned by the "
      "user who starts the process) and give the launcher the same file "
      "(RunOptions::control_key_file). Use a fresh key for every run: a datagram recorded "
      "under a reused key could be replayed into a later run.\n",
      transport::kControlKeyFileEnv);
  if (any_dds)
    out +=
        "DDS: NCS_DDS_INTERFACE names the interface facing the other hosts; where it has no "
        "multicast, also set NCS_DDS_PEERS=<the other hosts' addresses, comma-separated>.\n";
  if (scenario.dds.security)
    out +=
        "DDS Security: every host needs the CA's identity_ca.pem, permissions_ca.pem and "
        "governance.p7s and its processes' NAME_cert.pem, NAME_key.pem and "
        "NAME_permissions.p7s in <pki dir> (ncs::dds::ThrowAwayPki makes them).\n";
  return out;
}

std::string executable_directory() {
  std::error_code ec;
  const auto self = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) throw std::runtime_error("cannot read /proc/self/exe: " + ec.message());
  return self.parent_path().string();
}

namespace {

// Slack on top of the links' delays while the last sample drains out [ns].
constexpr std::int64_t kDrainMarginNs = 200'000'000;

constexpr std::int64_t kRunOverrunNs = 3'000'000'000;  // after t0 + duration: plant is late

// A running process that sends no heartbeat for this many heartbeat periods is silent
// (stopped, hung or starved): an error, as its death would be.
constexpr std::int64_t kSilentHeartbeats = 5;

const char* state_name(std::int8_t state) {
  switch (state) {
    case heartbeat_t::STARTING:
      return "STARTING";
    case heartbeat_t::READY:
      return "READY";
    case heartbeat_t::RUNNING:
      return "RUNNING";
    case heartbeat_t::DONE:
      return "DONE";
    default:
      return "?";
  }
}

struct Child {
  std::string name;
  std::string exe;
  std::optional<transport::ChildProcess> process;  // once started; kills and reaps on exit
  FileDescriptor out, err;                         // its output, read into the launcher's
  std::string out_buf, err_buf;
  bool spawned = false;   // exec succeeded
  bool external = false;  // started by someone else (spawn_processes off): heard, not owned
  bool exited = false;    // reaped, or never started
  std::optional<transport::ExitStatus> status;
  std::int8_t state = -1;     // last heartbeat state, -1: none yet
  std::int64_t heard_ns = 0;  // CLOCK_MONOTONIC of its last heartbeat
  bool silent = false;        // reported silent (once per silence)
  bool early_done = false;    // reported a DONE before the end (once)
  bool ready = false, running = false, done = false;
  std::map<std::string, std::int64_t> counters;
};

bool alive(const Child& c) { return c.process && c.process->running(); }

// A counter from the process's last heartbeat; 0 when it sent none (or a negative one).
std::uint64_t counter_of(const Child& c, const std::string& key) {
  const auto it = c.counters.find(key);
  return it == c.counters.end() || it->second < 0 ? 0 : static_cast<std::uint64_t>(it->second);
}

class Launcher {
 public:
  Launcher(const Scenario& s, const SystemDesign& d, const RunOptions& opt, std::ostream& err)
      : scenario_(s),
        design_(d),
        options_(opt),
        err_(err),
        loop_(transport::EventLoop::Options{true, [this](int signo) { on_signal(signo); }}),
        progress_line_(err, opt.progress_in_place),
        clock_(period_ns_of(s.plant.Ts), opt.speed),
        N_(s.samples()) {
    url_ = run_lcm_url(s, opt.lcm_url);
    bin_dir_ = opt.bin_dir.empty() ? executable_directory() : opt.bin_dir;
    std::vector<const char*> names = {transport::kPlant, transport::kEstimator,
                                      transport::kController};
    if (s.attack) names.push_back(transport::kAttacker);  // the fourth process, in its position
    for (const char* name : names) {
      Child c;
      c.name = name;
      c.exe = (std::filesystem::path(bin_dir_) / (std::string("ncs-") + name)).string();
      children_.push_back(std::move(c));
    }
  }

  RunResult run();
  RunResult coordinate();

 private:
  enum class Phase { kWaitingReady, kStarting, kRunning, kStopping, kFinished };

  void fail(std::string message) {
    progress_line_.clear();
    fmt::print(err_, "ncs run: {}\n", message);
    result_.errors.push_back(std::move(message));
  }
  // Plant time [s] (what the scenario's times are in), 0 before the start.
  double run_time_s(std::int64_t now) const {
    return t0_ns_ ? static_cast<double>(clock_.plant_ns(now)) * 1e-9 : 0.0;
  }
  Child* find(const std::string& name) {
    for (auto& c : children_)
      if (c.name == name) return &c;
    return nullptr;
  }
  bool all(bool Child::*flag) const {
    for (const auto& c : children_)
      if (!(c.*flag)) return false;
    return true;
  }
  std::string missing(bool Child::*flag) const {
    std::vector<std::string> names;
    for (const auto& c : children_)
      if (!(c.*flag)) names.push_back(c.name);
    return fmt::format("{}", fmt::join(names, ", "));
  }

  bool build_hosts();
  void open_bus();
  void hand_keys(const Child& c, transport::ChildOptions& o, FileDescriptor& read_end);
  void hand_design(transport::ChildOptions& o);
  nlohmann::json control_plane_json() const;
  std::vector<std::string> child_names() const;
  void spawn(Child& c);
  void watch_output(Child& c, FileDescriptor& fd, std::string& buf);
  void on_child_exit(Child& c);
  void on_heartbeat(const heartbeat_t& hb);
  void on_signal(int signo);
  void publish_control(std::int8_t command);
  void all_ready();
  void begin_stop();
  void drain_then_stop();
  void check_finished();
  void finish();
  void progress(bool final_line);
  void listen();
  void check_silence();
  void check_keeping_up(const Child& plant);
  bool early_done(const Child& c, std::int64_t now) const;

  const Scenario& scenario_;
  const SystemDesign& design_;
  const RunOptions& options_;
  std::ostream& err_;
  transport::EventLoop loop_;
  // [hosts]: one network namespace per host. Declared before the bus and the listener so
  // it outlives them: a DDS participant on a host's interface cannot wake its receive
  // threads to shut down once the interface is gone.
  std::unique_ptr<dds::HostNetwork> hosts_;
  std::string pki_dir_;         // [dds] security: the run's throw-away PKI
  FileDescriptor design_file_;  // hand_design's, made at the first spawn
  // The control plane's keys; before the bus and the listener, which hold it.
  std::optional<transport::ControlKeys> keys_;
  std::optional<transport::ControlAuthenticator> auth_;
  std::unique_ptr<transport::LcmBus> bus_;
  std::unique_ptr<RunListener> listener_;  // event log, recorder, latencies
  ProgressLine progress_line_;
  std::string url_, bin_dir_;
  std::vector<Child> children_;
  Phase phase_ = Phase::kWaitingReady;
  std::optional<std::int64_t> t0_ns_;
  transport::RunClock clock_;  // started with t0
  bool behind_ = false;        // stopped for missing deadlines at --speed (said once)
  std::int64_t wall_start_ns_ = 0;
  transport::TimerId start_timer_ = 0, stop_timer_ = 0, progress_timer_ = 0;
  std::vector<transport::TimerId> phase_timers_;
  std::uint64_t signals_ = 0;
  std::uint64_t stops_sent_ = 0;
  bool reached_running_ = false;  // every process acknowledged START

  std::uint64_t N_;
  bool draining_ = false;
  RunResult result_;
};

std::vector<std::string> Launcher::child_names() const {
  std::vector<std::string> names;
  for (const auto& c : children_) names.push_back(c.name);
  return names;
}

// [hosts]: false (after saying how to run on real hosts) when they cannot be made.
bool Launcher::build_hosts() {
  try {
    hosts_ = build_run_hosts(scenario_, child_names(), err_);
  } catch (const std::exception& e) {
    fail(fmt::format("cannot build the scenario's [hosts] as network namespaces{}: {}",
                     ::geteuid() == 0 ? "" : " (this needs root)", e.what()));
    fmt::print(err_, "{}",
               manual_host_commands(scenario_, options_.scenario_path, url_, options_.speed));
    return false;
  }
  return true;
}

void Launcher::open_bus() {
  auth_.emplace(transport::kLauncher, *keys_);
  bus_ = std::make_unique<transport::LcmBus>(url_);
  bus_->authenticate_with(&*auth_);
  bus_->attach(loop_);
  listen();
}

nlohmann::json Launcher::control_plane_json() const {
  const auto reasons = [](const transport::AuthCounters& c) {
    nlohmann::json r = nlohmann::json::object();
    for (const auto v : transport::kAuthVerdicts) r[transport::to_string(v)] = c[v];
    return r;
  };
  nlohmann::json j;
  j["launcher"] = reasons(auth_->totals());
  j["channels"] = nlohmann::json::object();
  for (const auto& [channel, c] : auth_->counters()) j["channels"][channel] = reasons(c);
  // Each process's own verdicts on what it received, from its heartbeats.
  j["processes"] = nlohmann::json::object();
  for (const auto& c : children_) {
    nlohmann::json p = nlohmann::json::object();
    for (const auto v : transport::kAuthVerdicts) {
      const auto it = c.counters.find(std::string("control.") + transport::to_string(v));
      if (it != c.counters.end()) p[transport::to_string(v)] = it->second;
    }
    j["processes"][c.name] = std::move(p);
  }
  return j;
}

void Launcher::listen() {
  RunListener::Hooks hooks;
  hooks.heartbeat = [this](const heartbeat_t& hb) { on_heartbeat(hb); };
  hooks.command_heard = [this](std::uint64_t k) {
    if (draining_ && k >= N_) begin_stop();
  };
  hooks.log_failed = [this](const std::string& message) {
    fail(message + "; stopping the run");
    begin_stop();
  };
  listener_ = std::make_unique<RunListener>(scenario_, design_, loop_, *bus_, options_.event_log,
                                            options_.timeseries_csv, child_names(),
                                            std::move(hooks), options_.speed);
}

void Launcher::progress(bool final_line) {
  std::uint64_t drops = 0;
  for (const auto& c : children_)
    for (const auto& [key, value] : c.counters)
      if (key.rfind("link.", 0) == 0 && key.size() > 8 &&
          key.compare(key.size() - 8, 8, ".dropped") == 0)
        drops += static_cast<std::uint64_t>(value);
  const double t = std::max(0.0, run_time_s(monotonic_ns()));
  progress_line_.show(
      fmt::format("t = {:6.2f} s / {:g} s  samples {}  alarms {}  drops {}", t,
                  scenario_.duration_s, listener_->truths(), listener_->alarms(), drops),
      final_line);
}

void Launcher::spawn(Child& c) {
  transport::ChildOptions o;
  o.argv = process_argv(c.exe, options_.scenario_path, url_, options_.speed);
  o.environment = child_environment(c.name, hosts_.get(), pki_dir_);
  FileDescriptor key_pipe;  // the read end, open in the child only after exec
  hand_keys(c, o, key_pipe);
  hand_design(o);
  o.stdout_to = o.stderr_to = transport::ChildOutput::kPipe;
  if (hosts_) o.network_namespace = hosts_->host(scenario_.hosts.at(c.name)).netns.get();
  o.own_process_group = true;  // a terminal's Ctrl-C reaches the launcher only, which stops them
  o.parent_death_signal = SIGTERM;
  o.name = "ncs-" + c.name;
  try {
    c.process.emplace(std::move(o));
  } catch (const transport::SpawnError& e) {
    c.exited = true;
    throw std::runtime_error(e.step() == transport::SpawnError::Step::kSetns
                                 ? fmt::format("cannot move ncs-{} into host {}: setns: {}", c.name,
                                               scenario_.hosts.at(c.name),
                                               std::strerror(e.code().value()))
                                 : fmt::format("cannot start ncs-{} ({}): {}", c.name, c.exe,
                                               std::strerror(e.code().value())));
  }
  c.spawned = true;
  c.out = std::move(c.process->stdout_pipe());
  c.err = std::move(c.process->stderr_pipe());
  loop_.add_reader(c.process->pidfd(), [this, &c] { on_child_exit(c); });
  watch_output(c, c.out, c.out_buf);
  watch_output(c, c.err, c.err_buf);
}

// The child's keys through a pipe it inherits: written whole (far below PIPE_BUF, so the
// write never blocks) and closed here before it starts, so it reads them to end of file.
void Launcher::hand_keys(const Child& c, transport::ChildOptions& o, FileDescriptor& read_end) {
  std::vector<std::string> senders = transport::control_senders_read_by(c.name);
  senders.push_back(c.name);
  const std::string text = keys_->subset(senders).serialize();
  std::array<int, 2> ends{};
  transport::check_syscall(::pipe2(ends.data(), O_CLOEXEC), "pipe2(keys of ncs-" + c.name + ")");
  read_end.reset(ends[0]);
  FileDescriptor write_end(ends[1]);
  if (::write(write_end.get(), text.data(), text.size()) != static_cast<ssize_t>(text.size()))
    throw std::runtime_error(
        fmt::format("cannot write the keys of ncs-{}: {}", c.name, std::strerror(errno)));
  o.environment->push_back(fmt::format("{}={}", transport::kControlKeyFdEnv, read_end.get()));
  o.inherited_fds.push_back(read_end.get());
}

// The design solved once, here, for every child: at n = 200 each child solving its own
// took seconds of the start on two cores. One sealed memory file, read by each child.
void Launcher::hand_design(transport::ChildOptions& o) {
  if (options_.scenario_text.empty()) return;
  if (!design_file_)
    design_file_ = transport::sealed_memory_file(
        "ncs design", encode_design(design_, options_.scenario_text, scenario_.seed));
  o.environment->push_back(fmt::format("{}={}", transport::kDesignFdEnv, design_file_.get()));
  o.inherited_fds.push_back(design_file_.get());
}

void Launcher::watch_output(Child& c, FileDescriptor& fd, std::string& buf) {
  ::fcntl(fd.get(), F_SETFL, ::fcntl(fd.get(), F_GETFL) | O_NONBLOCK);
  loop_.add_reader(fd.get(), [this, &c, &fd, &buf] {
    char chunk[4096];
    const ssize_t n = ::read(fd.get(), chunk, sizeof chunk);
    if (n < 0 && (errno == EAGAIN || errno == EINTR)) return;
    if (n > 0) buf.append(chunk, static_cast<std::size_t>(n));
    const bool eof = n <= 0;
    std::size_t start = 0;
    for (std::size_t nl; (nl = buf.find('\n', start)) != std::string::npos; start = nl + 1) {
      progress_line_.clear();
      fmt::print(err_, "[{}] {}\n", c.name, std::string_view(buf).substr(start, nl - start));
    }
    buf.erase(0, start);
    if (eof) {
      if (!buf.empty()) {
        progress_line_.clear();
        fmt::print(err_, "[{}] {}\n", c.name, buf);
        buf.clear();
      }
      loop_.remove_reader(fd.get());
      fd.reset();
    }
    err_.flush();
  });
}

void Launcher::on_child_exit(Child& c) {
  const int pidfd = c.process->pidfd();
  const auto status = c.process->try_wait();
  if (!status) return;  // not yet (spurious wake-up)
  loop_.remove_reader(pidfd);
  c.exited = true;
  c.status = status;
  if (phase_ < Phase::kStopping) {
    const std::int64_t now = monotonic_ns();
    fail(t0_ns_ ? fmt::format("{} exited unexpectedly at t = {:.3f} s ({})", c.name,
                              run_time_s(now), c.status->describe())
                : fmt::format("{} exited unexpectedly during start-up, {:.3f} s after launch ({})",
                              c.name, static_cast<double>(now - wall_start_ns_) * 1e-9,
                              c.status->describe()));
    // Before the start, or without the plant, the run cannot go on; otherwise it continues
    // until the plant finishes (on its safe input).
    if (phase_ != Phase::kRunning || c.name == transport::kPlant) begin_stop();
  }
  check_finished();
}

// DONE before the run's last sample is due (the plant) or before STOP (the others) is
// no end of the run: an error, and ignored.
bool Launcher::early_done(const Child& c, std::int64_t now) const {
  if (phase_ >= Phase::kStopping || !t0_ns_) return false;
  if (c.name != transport::kPlant) return true;
  const auto period = period_ns_of(scenario_.plant.Ts);
  return now < clock_.monotonic_at(static_cast<std::int64_t>(N_) * period);
}

// --speed above 1 promises the scenario's timing on a faster clock; a plant that misses
// deadlines beyond the bound is not running that scenario any more, so the run stops.
void Launcher::check_keeping_up(const Child& plant) {
  if (clock_.speed() <= 1.0 || behind_ || phase_ != Phase::kRunning) return;
  const std::uint64_t missed = counter_of(plant, "deadline_misses");
  const std::uint64_t samples = counter_of(plant, "samples");
  if (missed <= kSpeedMissAllowance ||
      static_cast<double>(missed) <= kMaxSpeedMissShare * static_cast<double>(samples))
    return;
  behind_ = true;
  fail(fmt::format(
      "this machine cannot keep up with --speed {:g}: the plant missed {} of {} sample deadlines "
      "(wall period {:.3f} ms) by t = {:.3f} s, more than {:g} %; stopping the run (run it "
      "slower)",
      clock_.speed(), missed, samples, static_cast<double>(clock_.wall_period_ns()) * 1e-6,
      run_time_s(monotonic_ns()), 100.0 * kMaxSpeedMissShare));
  begin_stop();
}

void Launcher::check_silence() {
  const std::int64_t now = monotonic_ns();
  for (auto& c : children_) {
    if (c.exited || !c.running || c.done) continue;
    const std::int64_t quiet = now - c.heard_ns;
    if (quiet <= kSilentHeartbeats * transport::kHeartbeatPeriodNs) {
      c.silent = false;
      continue;
    }
    if (c.silent) continue;
    c.silent = true;
    fail(fmt::format("{} sent no heartbeat for {:.2f} s at t = {:.3f} s (stopped or hung)", c.name,
                     static_cast<double>(quiet) * 1e-9, run_time_s(now)));
  }
}

void Launcher::on_heartbeat(const heartbeat_t& hb) {
  Child* c = find(hb.process);
  if (c == nullptr) return;
  const std::int64_t now = monotonic_ns();
  // Alive when it sent, not when a busy launcher got round to reading it: for a child of
  // ours the sender's CLOCK_MONOTONIC is this host's (authenticated, so not forged). A
  // process started by hand may run on another host, whose clock is not this one: there,
  // and for a time ahead of now or behind the last heard, the arrival time.
  const bool own_clock = c->spawned && hb.sent_ns > c->heard_ns && hb.sent_ns <= now;
  c->heard_ns = own_clock ? hb.sent_ns : now;
  if (hb.state == heartbeat_t::DONE && !c->done && early_done(*c, now)) {
    // Once per process: a flood of them must not flood the summary.
    if (!c->early_done)
      fail(
          fmt::format("{} reported DONE at t = {:.3f} s, before the end of the run; ignored "
                      "(and any later early DONE)",
                      c->name, run_time_s(now)));
    c->early_done = true;
    return;
  }
  c->state = hb.state;
  for (std::size_t i = 0; i < hb.counter_name.size() && i < hb.counter.size(); ++i)
    c->counters[hb.counter_name[i]] = hb.counter[i];
  if (hb.state >= heartbeat_t::READY) c->ready = true;
  if (hb.state >= heartbeat_t::RUNNING && t0_ns_) c->running = true;
  if (hb.state == heartbeat_t::DONE) c->done = true;
  // A process we did not start has left once it says DONE after our STOP.
  if (c->external && hb.state == heartbeat_t::DONE && stops_sent_ > 0) c->exited = true;

  if (phase_ == Phase::kWaitingReady && all(&Child::ready)) all_ready();
  if (phase_ == Phase::kStarting && all(&Child::running)) {
    phase_ = Phase::kRunning;
    reached_running_ = true;
    loop_.cancel(start_timer_);
    phase_timers_.push_back(
        loop_.add_periodic(now, transport::kHeartbeatPeriodNs, [this](std::uint64_t missed) {
          // Late itself (starved, not the children):
          // read what queued first, judge next tick.
          if (missed == 0) check_silence();
        }));
  }
  if (c->name == transport::kPlant) check_keeping_up(*c);
  if (phase_ == Phase::kRunning && c->name == transport::kPlant && c->done) drain_then_stop();
  if (phase_ == Phase::kStopping) check_finished();
}

void Launcher::on_signal(int signo) {
  if (++signals_ > 1) {
    for (auto& c : children_)
      if (alive(c)) c.process->signal(SIGKILL);
    return;
  }
  fail(fmt::format("interrupted by signal {}, stopping the processes", signo));
  begin_stop();
}

void Launcher::publish_control(std::int8_t command) {
  control_t msg{};
  msg.command = command;
  msg.t0_ns = t0_ns_.value_or(0);
  msg.speed = clock_.speed();
  bus_->publish_authenticated(transport::kControlChannel, msg);
  if (command == control_t::STOP) ++stops_sent_;
}

void Launcher::all_ready() {
  phase_ = Phase::kStarting;
  t0_ns_ = monotonic_ns() + transport::kStartLeadNs;
  clock_.start(*t0_ns_);
  listener_->start(clock_);
  start_timer_ = loop_.add_periodic(monotonic_ns(), transport::kHeartbeatPeriodNs,
                                    [this](std::uint64_t) { publish_control(control_t::START); });
  phase_timers_.push_back(loop_.add_timer_at(*t0_ns_ + options_.ready_timeout_ns, [this] {
    if (phase_ != Phase::kStarting) return;
    fail(fmt::format("no RUNNING heartbeat within {:g} s of START from: {}",
                     static_cast<double>(options_.ready_timeout_ns) * 1e-9,
                     missing(&Child::running)));
    begin_stop();
  }));
  const auto run_end = clock_.monotonic_at(nanoseconds_of(scenario_.duration_s)) + kRunOverrunNs;
  phase_timers_.push_back(loop_.add_timer_at(run_end, [this] {
    if (phase_ >= Phase::kStopping) return;
    fail(fmt::format("the plant did not report DONE by t = {:.3f} s", run_time_s(monotonic_ns())));
    begin_stop();
  }));
  for (const auto& [name, at_s] : options_.kill_at) {
    // An init-capture: Clang 14 (the sanitized tree) cannot capture a structured binding.
    phase_timers_.push_back(
        loop_.add_timer_at(clock_.monotonic_at(nanoseconds_of(at_s)), [this, victim = name] {
          Child* c = find(victim);
          if (c == nullptr || c->exited || !alive(*c)) return;
          err_ << fmt::format("ncs run: fault injection: killing {} at t = {:.3f} s\n", victim,
                              run_time_s(monotonic_ns()));
          c->process->signal(SIGKILL);
        }));
  }
  if (options_.progress) {
    const std::int64_t period = options_.progress_in_place ? 250'000'000 : 1'000'000'000;
    progress_timer_ =
        loop_.add_periodic(*t0_ns_ + period, period, [this](std::uint64_t) { progress(false); });
  }
}

// The plant's last sample may still be on its way through estimator and controller: stop
// when the command answering it has been heard, or after the links' worst-case delay.
void Launcher::drain_then_stop() {
  if (draining_) return;
  draining_ = true;
  if (const auto k = listener_->last_command_k(); k && *k >= N_) {
    begin_stop();
    return;
  }
  double worst_s = 0.0;  // plant time
  for (const auto* l :
       {&scenario_.links.sensor, &scenario_.links.estimate, &scenario_.links.actuation}) {
    worst_s += l->impair.delay_s + 4 * l->impair.jitter_s;
  }
  const std::int64_t worst_ns = kDrainMarginNs + clock_.wall_ns(nanoseconds_of(worst_s));
  phase_timers_.push_back(loop_.add_timer_at(monotonic_ns() + worst_ns, [this] { begin_stop(); }));
}

void Launcher::begin_stop() {
  if (phase_ >= Phase::kStopping) return;
  phase_ = Phase::kStopping;
  loop_.cancel(start_timer_);
  for (const auto id : phase_timers_) loop_.cancel(id);
  phase_timers_.clear();
  if (progress_timer_) {
    loop_.cancel(progress_timer_);
    progress_timer_ = 0;
    if (t0_ns_) progress(true);
  }
  stop_timer_ = loop_.add_periodic(monotonic_ns(), transport::kHeartbeatPeriodNs,
                                   [this](std::uint64_t) { publish_control(control_t::STOP); });
  const std::int64_t term_at = monotonic_ns() + options_.stop_grace_ns;
  phase_timers_.push_back(loop_.add_timer_at(term_at, [this] {
    for (auto& c : children_) {
      if (!alive(c)) continue;
      fail(fmt::format("{} did not exit within {:g} s of STOP, sending SIGTERM", c.name,
                       static_cast<double>(options_.stop_grace_ns) * 1e-9));
      c.process->signal(SIGTERM);
    }
  }));
  phase_timers_.push_back(loop_.add_timer_at(term_at + options_.term_grace_ns, [this] {
    for (auto& c : children_) {
      if (c.external && !c.exited) {  // not ours to signal: stop waiting for it
        fail(fmt::format(
            "{} sent no DONE heartbeat within {:g} s of STOP", c.name,
            static_cast<double>(options_.stop_grace_ns + options_.term_grace_ns) * 1e-9));
        c.exited = true;
      }
      if (!alive(c)) continue;
      fail(fmt::format("{} ignored SIGTERM for {:g} s, sending SIGKILL", c.name,
                       static_cast<double>(options_.term_grace_ns) * 1e-9));
      c.process->signal(SIGKILL);
    }
  }));
  check_finished();
}

void Launcher::check_finished() {
  if (phase_ != Phase::kStopping || !all(&Child::exited)) return;
  // A clean exit comes after the DONE heartbeat; whatever is still queued is read in finish().
  phase_ = Phase::kFinished;
  loop_.cancel(stop_timer_);
  for (const auto id : phase_timers_) loop_.cancel(id);
  phase_timers_.clear();
  loop_.stop();
}

void Launcher::finish() {
  // Messages sent before the processes exited (their last DONE heartbeats): each port has
  // its own receive thread, which may not yet have queued what its socket holds.
  bus_->handle_all_sent_before_now(10 * transport::kHeartbeatPeriodNs);
  if (listener_) listener_->close_log();  // a failure is an error of the run (log_failed)
  progress_line_.clear();
  for (const auto& c : children_)
    if (!c.done && c.exited && c.spawned)
      fmt::print(err_,
                 "ncs run: no DONE heartbeat from {} (last state {}); its counters are "
                 "from its last heartbeat\n",
                 c.name, c.state < 0 ? "none" : state_name(c.state));

  auto counter = [this](const char* process, const std::string& key) -> std::uint64_t {
    for (const auto& c : children_)
      if (c.name == process) return counter_of(c, key);
    return std::uint64_t{0};
  };
  result_.links = listener_->links([&](const char* process, const std::string& prefix) {
    LinkCounters lc;
    lc.sent = counter(process, prefix + "sent");
    lc.delivered = counter(process, prefix + "delivered");
    lc.dropped = counter(process, prefix + "dropped");
    lc.duplicated = counter(process, prefix + "duplicated");
    lc.reordered = counter(process, prefix + "reordered");
    lc.late = counter(process, prefix + "late");
    return lc;
  });
  // End to end as the plant measured it, where the loop closes; what the launcher heard
  // (its own two wake-ups inside) only when the plant reported none (an external one).
  // Its counters then leave the plant's: summary.json has them once, as the latency.
  result_.end_to_end_latency_us = listener_->end_to_end_latency_us();
  for (auto& c : children_) {
    if (c.name != transport::kPlant) continue;
    std::uint64_t refused = 0;
    if (const auto e2e =
            LatencyRecorder::from_counters(c.counters, transport::kEndToEndCounter, refused))
      result_.end_to_end_latency_us = latency_json_us(*e2e);
    if (refused > 0)
      fmt::print(err_, "ncs run: {} of the plant's end-to-end latency counters refused\n", refused);
    const std::string prefix = std::string(transport::kEndToEndCounter) + ".";
    std::erase_if(c.counters, [&](const auto& kv) { return kv.first.starts_with(prefix); });
  }
  result_.deadline_misses = counter(transport::kPlant, "deadline_misses");
  // The nodes' counters under the names each reports, as ncs sim reports them.
  result_.counters = nlohmann::json::object();
  for (const auto& c : children_) result_.counters[c.name] = c.counters;
  if (scenario_.attack)
    result_.counters[transport::kAttacker]["ground_truth_messages"] = listener_->attack_messages();
  result_.processes = nlohmann::json::object();
  for (const auto& c : children_) {
    nlohmann::json j;
    j["exit_code"] = c.spawned && c.status && c.status->exited()
                         ? nlohmann::json(c.status->exit_code())
                         : nlohmann::json();
    j["signal"] = c.spawned && c.status && c.status->signaled() ? nlohmann::json(c.status->signal())
                                                                : nlohmann::json();
    j["started"] = c.spawned || (c.external && c.ready);
    j["done"] = c.done;
    j["counters"] = c.counters;
    result_.processes[c.name] = std::move(j);
  }
  result_.started = reached_running_;
  result_.events_logged = listener_->events_logged();
  result_.control_plane = control_plane_json();
  if (const auto refused = auth_->totals(); refused.refused() > 0)
    fmt::print(err_,
               "ncs run: refused {} control-plane datagrams ({} malformed or unsigned, {} from "
               "an unknown sender, {} with a bad tag, {} replayed)\n",
               refused.refused(), refused[transport::AuthVerdict::kMalformed],
               refused[transport::AuthVerdict::kUnknownSender],
               refused[transport::AuthVerdict::kBadMac],
               refused[transport::AuthVerdict::kReplayed]);
  if (result_.started) result_.score = listener_->score(err_);
}

RunResult Launcher::run() {
  wall_start_ns_ = monotonic_ns();
  if (!options_.spawn_processes) return coordinate();
  // Nothing starts unless every executable is there.
  std::vector<std::string> absent;
  for (const auto& c : children_)
    if (::access(c.exe.c_str(), X_OK) != 0) absent.push_back(c.exe);
  if (!absent.empty()) {
    fail(fmt::format("missing executable{} {} (build the targets, or give --bin-dir)",
                     absent.size() > 1 ? "s" : "", fmt::join(absent, ", ")));
    return std::move(result_);
  }

  // Hosts and PKI before the launcher's own LCM and DDS: both read the environment set here.
  if (!scenario_.hosts.empty() && !build_hosts()) return std::move(result_);
  if (scenario_.dds.security) {
    // The PKI lives in the run directory: the given one, else the event log's.
    std::string run_dir = options_.run_dir;
    if (run_dir.empty() && !options_.event_log.empty())
      run_dir = std::filesystem::path(options_.event_log).parent_path().string();
    pki_dir_ = make_run_pki(run_dir, child_names(), err_);
  }

  keys_ = transport::ControlKeys::from_run_key(transport::random_run_key());
  open_bus();

  try {
    for (auto& c : children_) spawn(c);
  } catch (const std::exception& e) {
    fail(e.what());
    for (auto& c : children_)
      if (!c.spawned) c.exited = true;  // nothing to wait for
    begin_stop();
  }
  if (phase_ == Phase::kWaitingReady) {
    phase_timers_.push_back(loop_.add_timer_at(wall_start_ns_ + options_.ready_timeout_ns, [this] {
      if (phase_ != Phase::kWaitingReady) return;
      fail(fmt::format("no READY heartbeat within {:g} s from: {}",
                       static_cast<double>(options_.ready_timeout_ns) * 1e-9,
                       missing(&Child::ready)));
      begin_stop();
    }));
  }
  try {
    if (phase_ != Phase::kFinished) loop_.run();
  } catch (...) {
    // The launcher itself failed (LCM error, a handler threw): never leave a child running.
    for (auto& c : children_)
      if (alive(c)) c.process->kill_and_wait(SIGKILL);
    throw;
  }
  finish();
  result_.wall_time_s = static_cast<double>(monotonic_ns() - wall_start_ns_) * 1e-9;
  return std::move(result_);
}

// spawn_processes off: the processes were started by hand (on their hosts); the launcher
// only runs the handshake, records and scores.
RunResult Launcher::coordinate() {
  for (auto& c : children_) c.external = true;
  // The run key the hand-started processes were given (manual_host_commands).
  std::string key_file = options_.control_key_file;
  if (key_file.empty())
    if (const char* env = std::getenv(transport::kControlKeyFileEnv)) key_file = env;
  if (key_file.empty()) {
    fail(
        fmt::format("processes started by hand need a control-plane run key: give the launcher "
                    "the file their {} names (RunOptions::control_key_file)",
                    transport::kControlKeyFileEnv));
    return std::move(result_);
  }
  try {
    keys_ = transport::ControlKeys::from_run_key(transport::read_private_key_file(key_file));
  } catch (const std::exception& e) {
    fail(e.what());
    return std::move(result_);
  }
  open_bus();
  fmt::print(err_, "ncs run: waiting for {} to report READY on {}\n", missing(&Child::ready), url_);
  phase_timers_.push_back(loop_.add_timer_at(wall_start_ns_ + options_.ready_timeout_ns, [this] {
    if (phase_ != Phase::kWaitingReady) return;
    fail(fmt::format("no READY heartbeat within {:g} s from: {}",
                     static_cast<double>(options_.ready_timeout_ns) * 1e-9,
                     missing(&Child::ready)));
    begin_stop();
  }));
  loop_.run();
  finish();
  result_.wall_time_s = static_cast<double>(monotonic_ns() - wall_start_ns_) * 1e-9;
  return std::move(result_);
}

}  // namespace

RunResult run_processes(const Scenario& scenario, const SystemDesign& design,
                        const RunOptions& options, std::ostream& err) {
  Launcher launcher(scenario, design, options, err);
  return launcher.run();
}

}  // namespace ncs
