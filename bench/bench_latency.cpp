// Whole-loop latency on loopback inside a private network namespace, in one run:
//  1. raw LCM one-way latency: ping-pong of a sensor_t between two processes (RTT / 2);
//  2. the testbed's end-to-end latency: `ncs run` of the cart-pole at Ts = 1 ms for 60 s.
// Prints both with the deadline-miss rate and writes them as JSON (--json FILE).
// Targets (issue 3): ≤ 0.1 % deadline misses; end-to-end p50 ≤ 2 × the three raw hops;
// p99 < 1 ms. This is a benchmark, not a test: the figures depend on the machine.
#include <fmt/format.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <ncs/sensor_t.hpp>
#include <nlohmann/json.hpp>

#include "ncs/launch/evaluation.hpp"
#include "ncs/launch/run.hpp"
#include "ncs/transport/event_loop.hpp"
#include "ncs/transport/lcm_bus.hpp"
#include "ncs/transport/translators.hpp"

extern char** environ;
using namespace ncs;
using namespace ncs::transport;

namespace {

// The child echoes every PING as a PONG until it is killed.
[[noreturn]] void ponger() {
  EventLoop loop;
  LcmBus bus;
  bus.attach(loop);
  bus.subscribe<ncs::sensor_t>(
      "BENCH_PING",
      [&](const ncs::sensor_t& m, const lcm::ReceiveBuffer&) { bus.publish("BENCH_PONG", m); });
  loop.run();
  std::_Exit(0);
}

nlohmann::json raw_lcm_latency(int round_trips) {
  const pid_t child = ::fork();
  if (child < 0) throw std::runtime_error("fork failed");
  if (child == 0) ponger();
  EventLoop loop;
  LcmBus bus;
  bus.attach(loop);
  LatencyRecorder one_way;
  int done = 0;
  SampleHeader h;
  const Vector y = Vector::Zero(2), u = Vector::Zero(1);  // the cart-pole's sensor_t
  auto ping = [&] { bus.publish("BENCH_PING", to_wire(SensorSample{h, y, u}, monotonic_ns())); };
  bool echoing = false;
  bus.subscribe<ncs::sensor_t>(
      "BENCH_PONG", [&](const ncs::sensor_t& m, const lcm::ReceiveBuffer&) {
        if (echoing) one_way.add((monotonic_ns() - m.sent_ns) / 2);
        echoing = true;  // the first echo only proves the ponger is subscribed
        if (++done > round_trips) {
          loop.stop();
          return;
        }
        ping();
      });
  // Until the ponger answers, offer a ping every 10 ms (its subscription may not exist yet).
  const auto warmup = loop.add_periodic(monotonic_ns(), 10'000'000, [&](std::uint64_t) {
    if (!echoing) ping();
  });
  loop.run_until(monotonic_ns() + 60'000'000'000);
  loop.cancel(warmup);
  ::kill(child, SIGKILL);
  ::waitpid(child, nullptr, 0);
  auto j = summary_us(one_way);
  j["round_trips"] = one_way.count();
  j["bytes"] = to_wire(SensorSample{h, y, u}, 0).getEncodedSize();
  return j;
}

int run_ncs(const std::string& ncs, const std::string& scenario, const std::string& out) {
  std::vector<std::string> args{ncs, "run", scenario, "--out", out, "-q"};
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_t pid = 0;
  if (posix_spawn(&pid, ncs.c_str(), nullptr, nullptr, argv.data(), environ) != 0) return -1;
  int status = 0;
  ::waitpid(pid, &status, 0);
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench_latency: raw LCM hop latency beside the testbed's end-to-end latency"};
  std::string scenario = std::string(NCS_SOURCE_DIR) + "/bench/scenarios/cart_pole_1khz.toml";
  std::string json_out;
  int round_trips = 10000;
  app.add_option("--scenario", scenario, "Scenario for the end-to-end run")->capture_default_str();
  app.add_option("--round-trips", round_trips, "Raw LCM ping-pongs")->capture_default_str();
  app.add_option("--json", json_out, "Also write the figures to this file");
  CLI11_PARSE(app, argc, argv);
  try {
    std::cerr << "bench_latency: network isolation: " << describe(isolate_network()) << '\n';
    nlohmann::json j;
    j["raw_lcm_one_way_us"] = raw_lcm_latency(round_trips);
    const auto out =
        std::filesystem::temp_directory_path() / fmt::format("ncs-bench-latency-{}", ::getpid());
    const std::string ncs = executable_directory() + "/ncs";
    const int rc = run_ncs(ncs, scenario, out.string());
    std::ifstream in(out / "summary.json");
    if (!in) throw std::runtime_error(fmt::format("ncs run failed (exit {})", rc));
    const auto s = nlohmann::json::parse(in);
    const double samples = s["processes"]["plant"]["counters"]["samples"].get<double>();
    j["end_to_end_us"] = s["end_to_end_latency_us"];
    j["links_us"] = {{"sensor", s["links"]["sensor"]["latency_us"]},
                     {"estimate", s["links"]["estimate"]["latency_us"]},
                     {"actuation", s["links"]["actuation"]["latency_us"]}};
    j["deadline_misses"] = s["deadline_misses"];
    j["samples"] = samples;
    j["deadline_miss_rate"] = s["deadline_misses"].get<double>() / samples;
    const double raw = j["raw_lcm_one_way_us"]["p50"].get<double>();
    const double e2e = j["end_to_end_us"]["p50"].get<double>();
    j["end_to_end_p50_over_three_raw_hops"] = e2e / (3 * raw);
    std::filesystem::remove_all(out);
    fmt::print(
        "raw LCM one-way ({} B, {} round trips): p50 {:.1f} us, p99 {:.1f} us, max {:.1f} us\n",
        j["raw_lcm_one_way_us"]["bytes"].get<int>(), round_trips, raw,
        j["raw_lcm_one_way_us"]["p99"].get<double>(), j["raw_lcm_one_way_us"]["max"].get<double>());
    fmt::print(
        "end to end (Ts = 1 ms, {:.0f} samples): p50 {:.1f} us, p99 {:.1f} us, max {:.1f} us\n",
        samples, e2e, j["end_to_end_us"]["p99"].get<double>(),
        j["end_to_end_us"]["max"].get<double>());
    fmt::print("  p50 / (3 raw hops) = {:.2f} (target <= 2); p99 target < 1000 us\n",
               j["end_to_end_p50_over_three_raw_hops"].get<double>());
    fmt::print("deadline misses: {} ({:.3f} %, target <= 0.1 %)\n",
               j["deadline_misses"].get<std::uint64_t>(),
               100 * j["deadline_miss_rate"].get<double>());
    if (!json_out.empty()) std::ofstream(json_out) << j.dump(2) << '\n';
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "bench_latency: " << e.what() << '\n';
    return 1;
  }
}
