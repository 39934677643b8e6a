// `ncs run` against the raw hop it rides on (issue 14, item 4), in one run inside a private
// network namespace: for each sample period, alternating for --rounds rounds,
//  1. a raw three-process chain in plain C liblcm, the shape of the loop: a "plant" wakes on
//     an absolute timerfd grid and publishes 64 bytes (a cart-pole sensor_t's size) holding
//     the sample instant; an "estimator" and a "controller" each republish what they
//     receive on the next channel; the plant stamps sample instant → arrival of the reply.
//     Twice: with every channel on one port (every process wakes for every datagram), and
//     with each channel on its own port, as ncs's LcmBus lays them out (lcm_channel_url);
//     the ratios are against the second, the same shape as `ncs run`;
//  2. `ncs run` of the cart-pole at the same period, its end-to-end latency as the plant
//     stamps it (sample instant → command applied);
// then cyclictest (Debian rt-tests) at the same interval: the machine's own wake-up floor.
// Prints p50 and p99 of each and the ratios (goals: p50 ≤ 1.1×, p99 ≤ 1.3× the raw chain):
// of the medians over the rounds, and the median of each round's own ratio (its two
// measurements are adjacent, so the machine's drift cancels) with a distribution-free 95 %
// interval, from which a goal is met (interval below it), missed (above) or undecided.
// A benchmark, not a test: the figures are the machine's.
#include <fcntl.h>
#include <fmt/format.h>
#include <lcm/lcm.h>
#include <poll.h>
#include <spawn.h>
#include <sys/timerfd.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <array>
#include <boost/math/distributions/binomial.hpp>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <tuple>
#include <vector>

#include "ncs/core/latency_recorder.hpp"
#include "ncs/launch/run.hpp"
#include "ncs/transport/event_loop.hpp"
#include "ncs/transport/lcm_bus.hpp"

extern char** environ;
namespace fs = std::filesystem;
using ncs::LatencyRecorder;
using ncs::transport::monotonic_ns;

namespace {

constexpr std::size_t kPayloadBytes = 64;  // an encoded cart-pole sensor_t

struct Forward {
  lcm_t* lcm;
  const char* to;
};

// The URL `channel` travels on in the chosen layout.
std::string url_of(const char* channel, bool port_per_channel) {
  return port_per_channel
             ? ncs::transport::lcm_channel_url(ncs::transport::LcmBus::kDefaultUrl, channel)
             : std::string(ncs::transport::LcmBus::kDefaultUrl);
}

// An instance for publishing on `to`: `in` itself when both share a URL.
lcm_t* instance_for(lcm_t* in, const std::string& in_url, const std::string& to_url) {
  return to_url == in_url ? in : lcm_create(to_url.c_str());
}

void forward(const lcm_recv_buf_t* rbuf, const char*, void* user) {
  const auto* f = static_cast<const Forward*>(user);
  lcm_publish(f->lcm, f->to, rbuf->data, rbuf->data_size);
}

// A forwarding node: subscribes, says so on `ready`, then republishes until killed.
[[noreturn]] void forwarder(const char* from, const char* to, bool port_per_channel, int ready) {
  const std::string in_url = url_of(from, port_per_channel);
  lcm_t* lcm = lcm_create(in_url.c_str());
  if (lcm == nullptr) std::_Exit(2);
  lcm_t* out = instance_for(lcm, in_url, url_of(to, port_per_channel));
  if (out == nullptr) std::_Exit(2);
  Forward f{out, to};
  lcm_subscribe(lcm, from, forward, &f);
  const char byte = 1;
  if (::write(ready, &byte, 1) != 1) std::_Exit(2);
  ::close(ready);
  for (;;)
    if (lcm_handle(lcm) != 0) std::_Exit(3);
}

struct PlantState {
  LatencyRecorder e2e;
  std::uint64_t received = 0;
};

void on_reply(const lcm_recv_buf_t* rbuf, const char*, void* user) {
  auto* s = static_cast<PlantState*>(user);
  if (rbuf->data_size != kPayloadBytes) return;
  std::int64_t sample_ns = 0;
  std::memcpy(&sample_ns, rbuf->data, sizeof sample_ns);
  ++s->received;
  s->e2e.add(monotonic_ns() - sample_ns);
}

pid_t spawn_forwarder(const char* from, const char* to, bool port_per_channel) {
  int fds[2];
  if (::pipe(fds) != 0) throw std::runtime_error("pipe failed");
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error("fork failed");
  if (pid == 0) {
    ::close(fds[0]);
    forwarder(from, to, port_per_channel, fds[1]);
  }
  ::close(fds[1]);
  char byte = 0;
  const bool ok = ::read(fds[0], &byte, 1) == 1;  // subscribed: an event, not a sleep
  ::close(fds[0]);
  if (!ok) throw std::runtime_error("a forwarder of the raw chain did not start");
  return pid;
}

// The raw chain for `samples` periods of `period_ns`; its sample → reply latency.
LatencyRecorder::Summary raw_chain(std::int64_t period_ns, std::uint64_t samples,
                                   bool port_per_channel) {
  const pid_t estimator = spawn_forwarder("RAW_SENSOR", "RAW_ESTIMATE", port_per_channel);
  const pid_t controller = spawn_forwarder("RAW_ESTIMATE", "RAW_ACTUATION", port_per_channel);
  const std::string in_url = url_of("RAW_ACTUATION", port_per_channel);
  lcm_t* lcm = lcm_create(in_url.c_str());
  if (lcm == nullptr) throw std::runtime_error("lcm_create failed");
  lcm_t* out = instance_for(lcm, in_url, url_of("RAW_SENSOR", port_per_channel));
  if (out == nullptr) throw std::runtime_error("lcm_create failed");
  PlantState state;
  lcm_subscribe(lcm, "RAW_ACTUATION", on_reply, &state);
  const int tfd = ::timerfd_create(CLOCK_MONOTONIC, TFD_CLOEXEC);
  if (tfd < 0) throw std::runtime_error("timerfd_create failed");
  const std::int64_t t0 = monotonic_ns() + 50'000'000;
  itimerspec spec{};
  spec.it_value = {static_cast<time_t>(t0 / 1'000'000'000), static_cast<long>(t0 % 1'000'000'000)};
  spec.it_interval = {static_cast<time_t>(period_ns / 1'000'000'000),
                      static_cast<long>(period_ns % 1'000'000'000)};
  if (::timerfd_settime(tfd, TFD_TIMER_ABSTIME, &spec, nullptr) != 0)
    throw std::runtime_error("timerfd_settime failed");
  std::array<std::uint8_t, kPayloadBytes> payload{};
  std::uint64_t k = 0;
  const std::int64_t end = t0 + static_cast<std::int64_t>(samples + 20) * period_ns;
  while (monotonic_ns() < end) {
    pollfd fds[2] = {{tfd, POLLIN, 0}, {lcm_get_fileno(lcm), POLLIN, 0}};
    if (::poll(fds, 2, 100) < 0) continue;
    if (fds[0].revents & POLLIN) {
      std::uint64_t expirations = 0;
      if (::read(tfd, &expirations, sizeof expirations) != sizeof expirations) continue;
      k += expirations;  // a late wake-up sends for the newest instant only, as the plant would
      if (k <= samples) {
        const std::int64_t sample_ns = t0 + static_cast<std::int64_t>(k - 1) * period_ns;
        std::memcpy(payload.data(), &sample_ns, sizeof sample_ns);
        lcm_publish(out, "RAW_SENSOR", payload.data(), payload.size());
      }
    }
    if (fds[1].revents & POLLIN) lcm_handle(lcm);
  }
  ::close(tfd);
  if (out != lcm) lcm_destroy(out);
  lcm_destroy(lcm);
  for (const pid_t pid : {estimator, controller}) {
    ::kill(pid, SIGKILL);
    ::waitpid(pid, nullptr, 0);
  }
  return state.e2e.summary();
}

int run_process(std::vector<std::string> args, const std::string& stdout_file = {}) {
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  if (!stdout_file.empty())
    posix_spawn_file_actions_addopen(&actions, 1, stdout_file.c_str(), O_WRONLY | O_CREAT | O_TRUNC,
                                     0644);
  pid_t pid = 0;
  const int rc = posix_spawnp(&pid, argv[0], &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) return -1;
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

struct Quantiles {
  double p50 = 0, p99 = 0, max = 0;  // [µs]
};

Quantiles of(const LatencyRecorder::Summary& s) {
  return {static_cast<double>(s.p50_ns.value_or(0)) * 1e-3,
          static_cast<double>(s.p99_ns.value_or(0)) * 1e-3,
          static_cast<double>(s.max_ns.value_or(0)) * 1e-3};
}

// `ncs run` of the cart-pole at this period; its end-to-end latency.
Quantiles ncs_run(const std::string& ncs, const std::string& scenario, double ts_s,
                  double duration_s, const fs::path& out) {
  fs::remove_all(out);
  const int rc = run_process({ncs, "run", scenario, "--out", out.string(), "-q", "--set",
                              fmt::format("plant.Ts={}", ts_s), "--set",
                              fmt::format("duration_s={}", duration_s)});
  std::ifstream in(out / "summary.json");
  if (!in) throw std::runtime_error(fmt::format("ncs run failed (exit {})", rc));
  const auto s = nlohmann::json::parse(in);
  const auto& e = s["end_to_end_latency_us"];
  return {e["p50"].get<double>(), e["p99"].get<double>(), e["max"].get<double>()};
}

// cyclictest at `interval_us` for `loops` wake-ups; quantiles from its 1 µs histogram.
Quantiles cyclictest(int interval_us, std::uint64_t loops, const fs::path& out) {
  const int rc = run_process({"cyclictest", "-q", "-m", "-t1", fmt::format("-i{}", interval_us),
                              fmt::format("-l{}", loops), "-h20000"},
                             out.string());
  if (rc != 0) throw std::runtime_error(fmt::format("cyclictest failed (exit {})", rc));
  std::ifstream in(out);
  std::vector<std::pair<double, double>> bins;  // latency [µs], count
  double total = 0, max = 0, overflows = 0;
  for (std::string line; std::getline(in, line);) {
    if (line.empty()) continue;
    if (line[0] == '#') {
      std::istringstream ls(line);
      std::string hash, what;
      ls >> hash >> what;
      if (what == "Max" && line.find("Latencies:") != std::string::npos)
        max = std::stod(line.substr(line.find(':') + 1));
      if (what == "Histogram" && line.find("Overflows:") != std::string::npos)
        overflows = std::stod(line.substr(line.find(':') + 1));
      continue;
    }
    std::istringstream ls(line);
    double us = 0, n = 0;
    if (ls >> us >> n && n > 0) {
      bins.emplace_back(us, n);
      total += n;
    }
  }
  if (total == 0) throw std::runtime_error("cyclictest printed no histogram");
  total += overflows;
  auto quantile = [&](double q) {
    double seen = 0;
    for (const auto& [us, n] : bins)
      if ((seen += n) >= q * total) return us;
    return max;
  };
  return {quantile(0.5), quantile(0.99), max};
}

// The median of `v` and a distribution-free interval for it of coverage ≥ 95 %: the order
// statistics x(l) and x(n+1-l), l the largest with P(Binomial(n, 1/2) < l) ≤ 2.5 %. Without
// enough rounds for one (n < 6) the interval is the whole range and `exact` is false.
struct MedianInterval {
  double median = 0, lo = 0, hi = 0, coverage = 0;
  bool exact = false;
};

MedianInterval median_interval(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  MedianInterval m;
  if (n == 0) return m;
  m.median = n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  const boost::math::binomial_distribution<double> b(static_cast<double>(n), 0.5);
  std::size_t l = 0;  // 1-based rank; 0: none
  while (l + 1 <= n / 2 && boost::math::cdf(b, static_cast<double>(l)) <= 0.025) ++l;
  if (l == 0) {
    m.lo = v.front();
    m.hi = v.back();
    m.coverage = 1.0 - 2.0 * std::pow(0.5, static_cast<double>(n));
    return m;
  }
  m.lo = v[l - 1];
  m.hi = v[n - l];
  m.coverage = 1.0 - 2.0 * boost::math::cdf(b, static_cast<double>(l - 1));
  m.exact = true;
  return m;
}

// Issue 14's goals for `ncs run` over the raw chain.
constexpr double kP50Goal = 1.1, kP99Goal = 1.3;

std::string verdict(const MedianInterval& m, double goal) {
  if (!m.exact) return "undecided (too few rounds for a 95 % interval)";
  if (m.hi <= goal) return "met";
  if (m.lo > goal) return "missed";
  return "undecided";
}

nlohmann::json interval_json(const MedianInterval& m, double goal) {
  return {{"median", m.median},     {"lo", m.lo},   {"hi", m.hi},
          {"coverage", m.coverage}, {"goal", goal}, {"verdict", verdict(m, goal)}};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench_raw_chain: ncs run against a raw C liblcm chain and cyclictest"};
  std::string scenario = std::string(NCS_SOURCE_DIR) + "/bench/scenarios/cart_pole_1khz.toml";
  std::vector<double> periods_ms{10.0, 1.0};
  double duration_s = 20.0;
  int rounds = 2;
  std::string json_out;
  app.add_option("--scenario", scenario, "Scenario for `ncs run`")->capture_default_str();
  app.add_option("--periods-ms", periods_ms, "Sample periods [ms]")
      ->delimiter(',')
      ->capture_default_str();
  app.add_option("--duration", duration_s, "Seconds per measurement")->capture_default_str();
  app.add_option("--rounds", rounds, "Alternations of raw chain and ncs run per period")
      ->capture_default_str();
  app.add_option("--json", json_out, "Also write the figures to this file");
  CLI11_PARSE(app, argc, argv);
  try {
    std::cerr << "bench_raw_chain: network isolation: " << ncs::describe(ncs::isolate_network())
              << '\n';
    const fs::path dir = fs::temp_directory_path() / fmt::format("ncs-bench-chain-{}", ::getpid());
    fs::create_directories(dir);
    const std::string ncs = ncs::executable_directory() + "/ncs";
    nlohmann::json j = nlohmann::json::array();
    fmt::print("| Ts | measured | p50 µs | p99 µs | max µs | p50 / raw | p99 / raw |\n");
    fmt::print("|---|---|---|---|---|---|---|\n");
    for (const double ms : periods_ms) {
      const auto period_ns = static_cast<std::int64_t>(std::llround(ms * 1e6));
      const auto samples = static_cast<std::uint64_t>(duration_s * 1e3 / ms);
      std::vector<Quantiles> raw, raw_one_port, run;
      for (int r = 0; r < rounds; ++r) {
        raw_one_port.push_back(of(raw_chain(period_ns, samples, false)));
        raw.push_back(of(raw_chain(period_ns, samples, true)));
        run.push_back(ncs_run(ncs, scenario, ms * 1e-3, duration_s, dir / "run"));
      }
      const Quantiles floor =
          cyclictest(static_cast<int>(std::llround(ms * 1e3)), samples, dir / "cyclictest.txt");
      auto median = [](std::vector<double> v) {
        std::sort(v.begin(), v.end());
        return v.size() % 2 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
      };
      auto med = [&](const std::vector<Quantiles>& q, double Quantiles::*f) {
        std::vector<double> v;
        for (const auto& x : q) v.push_back(x.*f);
        return median(v);
      };
      const Quantiles raw_m{med(raw, &Quantiles::p50), med(raw, &Quantiles::p99),
                            med(raw, &Quantiles::max)};
      const Quantiles run_m{med(run, &Quantiles::p50), med(run, &Quantiles::p99),
                            med(run, &Quantiles::max)};
      const Quantiles one_m{med(raw_one_port, &Quantiles::p50), med(raw_one_port, &Quantiles::p99),
                            med(raw_one_port, &Quantiles::max)};
      fmt::print("| {:g} ms | raw chain, one port | {:.0f} | {:.0f} | {:.0f} | {:.2f} | {:.2f} |\n",
                 ms, one_m.p50, one_m.p99, one_m.max, one_m.p50 / raw_m.p50, one_m.p99 / raw_m.p99);
      fmt::print("| {:g} ms | raw chain, a port per channel | {:.0f} | {:.0f} | {:.0f} | 1 | 1 |\n",
                 ms, raw_m.p50, raw_m.p99, raw_m.max);
      fmt::print(
          "| {:g} ms | `ncs run` end to end | {:.0f} | {:.0f} | {:.0f} | {:.2f} | {:.2f} |\n", ms,
          run_m.p50, run_m.p99, run_m.max, run_m.p50 / raw_m.p50, run_m.p99 / raw_m.p99);
      fmt::print("| {:g} ms | cyclictest wake-up | {:.0f} | {:.0f} | {:.0f} | | |\n", ms, floor.p50,
                 floor.p99, floor.max);
      std::vector<double> p50_ratios, p99_ratios;
      for (std::size_t r = 0; r < run.size(); ++r) {
        p50_ratios.push_back(run[r].p50 / raw[r].p50);
        p99_ratios.push_back(run[r].p99 / raw[r].p99);
      }
      const MedianInterval p50_ratio = median_interval(p50_ratios);
      const MedianInterval p99_ratio = median_interval(p99_ratios);
      for (const auto& [what, m, goal] :
           {std::tuple{"p50", p50_ratio, kP50Goal}, std::tuple{"p99", p99_ratio, kP99Goal}})
        fmt::print(
            "{:g} ms: {} / raw, each round's ratio: median {:.3f}, [{:.3f}, {:.3f}] "
            "({:.1f} %, {} rounds); goal {:g}: {}\n",
            ms, what, m.median, m.lo, m.hi, 100.0 * m.coverage, run.size(), goal, verdict(m, goal));
      j.push_back(
          {{"period_ms", ms},
           {"samples", samples},
           {"rounds", rounds},
           {"raw_us", {{"p50", raw_m.p50}, {"p99", raw_m.p99}, {"max", raw_m.max}}},
           {"raw_one_port_us", {{"p50", one_m.p50}, {"p99", one_m.p99}, {"max", one_m.max}}},
           {"ncs_run_us", {{"p50", run_m.p50}, {"p99", run_m.p99}, {"max", run_m.max}}},
           {"cyclictest_us", {{"p50", floor.p50}, {"p99", floor.p99}, {"max", floor.max}}},
           {"p50_ratio", run_m.p50 / raw_m.p50},
           {"p99_ratio", run_m.p99 / raw_m.p99},
           {"p50_ratios", p50_ratios},
           {"p99_ratios", p99_ratios},
           {"p50_ratio_median", interval_json(p50_ratio, kP50Goal)},
           {"p99_ratio_median", interval_json(p99_ratio, kP99Goal)}});
    }
    fs::remove_all(dir);
    fmt::print("goals: p50 / raw <= {:g}, p99 / raw <= {:g} (medians of {} rounds)\n", kP50Goal,
               kP99Goal, rounds);
    if (!json_out.empty()) std::ofstream(json_out) << j.dump(2) << '\n';
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "bench_raw_chain: " << e.what() << '\n';
    return 1;
  }
}
