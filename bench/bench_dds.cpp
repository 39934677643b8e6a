// Per-hop latency over Cyclone DDS beside ddsperf's own ping-pong and beside LCM, measured in
// one run inside a private network namespace (loopback with multicast):
//  1. DDS through the testbed's DdsSampleChannel: a sensor sample ping-pong between two
//     processes, each end dispatching from its EventLoop (listener -> eventfd -> dds_take);
//  2. ddsperf ping / pong (Cyclone's own tool, listener dispatch, 12-byte KS samples), with
//     the same generated configuration (CYCLONEDDS_URI);
//  3. LCM udpm ping-pong of the same sensor sample.
// One-way = round trip / 2. A benchmark, not a test: the figures depend on the machine.
#include <fmt/format.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <ncs/sensor_t.hpp>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>

#include "ncs/dds/config.hpp"
#include "ncs/dds/sample_channel.hpp"
#include "ncs/launch/evaluation.hpp"
#include "ncs/launch/run.hpp"
#include "ncs/transport/event_loop.hpp"
#include "ncs/transport/lcm_bus.hpp"
#include "ncs/transport/translators.hpp"

using namespace ncs;
using namespace ncs::transport;

namespace {

constexpr std::int64_t kMs = 1'000'000;      // [ns]
constexpr dds::SampleShape kShape{4, 1, 2};  // the cart-pole's sizes

LinkConfig bench_link(const std::string& topic) {
  LinkConfig l;
  l.name = "sensor";
  l.transport = "dds";
  l.dds.topic = topic;
  return l;
}

// The DDS ponger: echoes every ping sample as a pong until killed.
[[noreturn]] void dds_ponger() {
  try {
    EventLoop loop;
    auto pong =
        dds::open_dds_sample_channel(bench_link("bench_pong"), SampleKind::kSensor, kShape, loop);
    auto ping =
        dds::open_dds_sample_channel(bench_link("bench_ping"), SampleKind::kSensor, kShape, loop);
    ping->subscribe([&](const LinkMessage& message) { pong->send(message); });
    loop.run();
  } catch (const std::exception& e) {
    std::cerr << "bench_dds ponger: " << e.what() << '\n';
  }
  std::_Exit(1);
}

nlohmann::json dds_latency(pid_t ponger, int round_trips) {
  EventLoop loop;
  auto ping =
      dds::open_dds_sample_channel(bench_link("bench_ping"), SampleKind::kSensor, kShape, loop);
  auto pong =
      dds::open_dds_sample_channel(bench_link("bench_pong"), SampleKind::kSensor, kShape, loop);
  LatencyRecorder one_way;
  int done = 0;
  LinkMessage s{SensorSample{{}, Vector::Zero(2), Vector::Zero(1)}};
  auto send_ping = [&] {
    s.sent_ns = monotonic_ns();
    ping->send(s);
  };
  std::int64_t* last_pong = nullptr;
  pong->subscribe([&](const LinkMessage& m) {
    if (last_pong != nullptr) *last_pong = monotonic_ns();
    one_way.add((monotonic_ns() - m.sent_ns) / 2);
    if (++done >= round_trips) {
      loop.stop();
      return;
    }
    send_ping();
  });
  // Start once both directions are matched: the ponger's reader and its pong writer.
  if (!ping->wait_for_peers(1, 10'000 * kMs) || !pong->wait_for_peers(1, 10'000 * kMs))
    throw std::runtime_error("DDS ponger not discovered within 10 s");
  // Best effort may lose a ping or a pong; after 100 ms of silence ping again (counted).
  std::int64_t last_pong_ns = monotonic_ns();
  last_pong = &last_pong_ns;
  int lost = 0;
  const auto watchdog = loop.add_periodic(monotonic_ns(), 100 * kMs, [&](std::uint64_t) {
    if (monotonic_ns() - last_pong_ns < 100 * kMs) return;
    ++lost;
    send_ping();
  });
  send_ping();
  loop.run_until(monotonic_ns() + 60'000 * kMs);
  loop.cancel(watchdog);
  ::kill(ponger, SIGKILL);
  ::waitpid(ponger, nullptr, 0);
  auto j = summary_us(one_way);
  j["round_trips"] = one_way.count();
  j["bytes"] = ping->wire_bytes(s.sample);
  j["qos"] = "best_effort, keep_last 1";
  j["lost_round_trips"] = lost;
  return j;
}

[[noreturn]] void lcm_ponger() {
  EventLoop loop;
  LcmBus bus;
  bus.attach(loop);
  bus.subscribe<ncs::sensor_t>(
      "BENCH_PING",
      [&](const ncs::sensor_t& m, const lcm::ReceiveBuffer&) { bus.publish("BENCH_PONG", m); });
  loop.run();
  std::_Exit(0);
}

nlohmann::json lcm_latency(pid_t ponger, int round_trips) {
  EventLoop loop;
  LcmBus bus;
  bus.attach(loop);
  LatencyRecorder one_way;
  int done = 0;
  const SampleHeader h;
  const Vector y = Vector::Zero(2), u = Vector::Zero(1);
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
  // LCM has no discovery: offer a ping every 10 ms until the ponger answers.
  const auto warmup = loop.add_periodic(monotonic_ns(), 10 * kMs, [&](std::uint64_t) {
    if (!echoing) ping();
  });
  loop.run_until(monotonic_ns() + 60'000 * kMs);
  loop.cancel(warmup);
  ::kill(ponger, SIGKILL);
  ::waitpid(ponger, nullptr, 0);
  auto j = summary_us(one_way);
  j["round_trips"] = one_way.count();
  j["bytes"] = to_wire(SensorSample{h, y, u}, 0).getEncodedSize();
  return j;
}

// ddsperf ping / pong for `seconds`, with the run's generated configuration; the last
// per-second report of the pinger ("... size S mean M us min ... 50% P us 90% ... 99% Q us
// max X us cnt N", one-way figures: ddsperf halves the round trip itself).
nlohmann::json ddsperf_latency(int seconds) {
  const std::string xml = dds::cyclone_config_xml(dds::network_from_environment());
  ::setenv("CYCLONEDDS_URI", xml.c_str(), 1);
  const std::string pong_cmd = fmt::format("ddsperf -D {} pong >/dev/null 2>&1 &", seconds + 2);
  const std::string ping_cmd = fmt::format("ddsperf -D {} ping 2>&1", seconds);
  if (std::system(pong_cmd.c_str()) != 0) throw std::runtime_error("cannot start ddsperf pong");
  FILE* p = ::popen(ping_cmd.c_str(), "r");
  if (p == nullptr) throw std::runtime_error("cannot start ddsperf ping");
  std::string out;
  char buf[4096];
  while (std::fgets(buf, sizeof buf, p) != nullptr) out += buf;
  const int rc = ::pclose(p);
  ::unsetenv("CYCLONEDDS_URI");
  const std::regex line(
      R"(size (\d+) mean ([0-9.]+)us min ([0-9.]+)us 50% ([0-9.]+)us 90% ([0-9.]+)us 99% ([0-9.]+)us max ([0-9.]+)us cnt (\d+))");
  std::smatch m, last;
  for (auto it = out.cbegin(); std::regex_search(it, out.cend(), m, line); it = m.suffix().first)
    last = m;
  if (last.empty())
    throw std::runtime_error(
        fmt::format("ddsperf ping (exit {}) printed no latency:\n{}", rc, out));
  return {{"bytes", std::stoi(last[1])}, {"mean", std::stod(last[2])},
          {"p50", std::stod(last[4])},   {"p99", std::stod(last[6])},
          {"max", std::stod(last[7])},   {"round_trips_last_second", std::stoi(last[8])},
          {"seconds", seconds}};
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"bench_dds: per-hop latency over DDS beside ddsperf and beside LCM"};
  int round_trips = 10000;
  int ddsperf_seconds = 5;
  std::string json_out;
  app.add_option("--round-trips", round_trips, "Ping-pongs per transport")->capture_default_str();
  app.add_option("--ddsperf-seconds", ddsperf_seconds, "Length of the ddsperf run")
      ->capture_default_str();
  app.add_option("--json", json_out, "Also write the figures to this file");
  CLI11_PARSE(app, argc, argv);
  try {
    std::cerr << "bench_dds: network isolation: " << describe(isolate_network()) << '\n';
    // Children first: a process must fork before Cyclone starts its threads.
    const pid_t dds_child = ::fork();
    if (dds_child < 0) throw std::runtime_error("fork failed");
    if (dds_child == 0) dds_ponger();
    const pid_t lcm_child = ::fork();
    if (lcm_child < 0) throw std::runtime_error("fork failed");
    if (lcm_child == 0) lcm_ponger();
    nlohmann::json j;
    j["lcm_one_way_us"] = lcm_latency(lcm_child, round_trips);
    j["ddsperf_one_way_us"] = ddsperf_latency(ddsperf_seconds);
    j["dds_one_way_us"] = dds_latency(dds_child, round_trips);
    const auto show = [&](const char* what, const nlohmann::json& r) {
      fmt::print("{:<34} ({:>3} B): p50 {:7.1f} us, p99 {:7.1f} us, max {:8.1f} us\n", what,
                 r["bytes"].get<int>(), r["p50"].get<double>(), r["p99"].get<double>(),
                 r["max"].get<double>());
    };
    show("DDS, DdsSampleChannel + EventLoop", j["dds_one_way_us"]);
    show("DDS, ddsperf ping/pong (listener)", j["ddsperf_one_way_us"]);
    show("LCM udpm, LcmBus + EventLoop", j["lcm_one_way_us"]);
    if (!json_out.empty()) std::ofstream(json_out) << j.dump(2) << '\n';
    return 0;
  } catch (const std::exception& e) {
    std::cerr << "bench_dds: " << e.what() << '\n';
    return 1;
  }
}
