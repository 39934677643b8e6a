#include "ncs/transport/node_main.hpp"

#include <fmt/format.h>

#include <CLI/CLI.hpp>
#include <iostream>
#include <optional>

#include "ncs/core/sample_clock.hpp"
#include "ncs/transport/control_auth.hpp"

namespace ncs::transport {

std::int64_t decode_failures(const LcmBus& bus) {
  std::int64_t total = 0;
  for (const auto& [channel, c] : bus.all_counters())
    total += static_cast<std::int64_t>(c.decode_failures);
  return total;
}

int node_main(int argc, char** argv, const char* name, const NodeFactory& make) {
  const std::string prog = fmt::format("ncs-{}", name);
  CLI::App app{prog +
               ": one process of an ncs-testbed scenario (started by `ncs run`, or by hand)"};
  std::string scenario_path, url = LcmBus::kDefaultUrl;
  std::optional<std::uint64_t> seed;
  double speed = 1.0;
  app.add_option("--scenario", scenario_path, "Scenario TOML file")->required();
  app.add_option("--lcm-url", url, "LCM URL")->capture_default_str();
  app.add_option("--seed", seed, "Random seed (default: the scenario's)");
  app.add_option("--speed", speed,
                 "Plant seconds per wall second; the launcher's START must say the same")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  Scenario s;
  SystemDesign d;
  RunClock clock;
  try {
    s = load_scenario_file(scenario_path);
    use_run_seed(s, seed.value_or(s.seed));  // as ncs sim --seed runs it
    d = design_system(s);
    clock = RunClock(period_ns_of(s.plant.Ts), speed);
  } catch (const std::exception& e) {
    std::cerr << prog << ": " << e.what() << '\n';
    return 2;
  }
  try {
    // Keys first: a process without them could only be told apart from a forger by luck.
    ControlAuthenticator auth(name, control_keys_from_environment(name));
    EventLoop loop;
    LcmBus bus(url);
    bus.authenticate_with(&auth);
    bus.attach(loop);
    const NodeContext ctx{s, d, seed.value_or(s.seed), loop, bus, clock};
    const auto node = make(ctx);
    loop.run();
    return 0;
  } catch (const std::exception& e) {
    std::cerr << prog << ": " << e.what() << '\n';
    return 3;
  }
}

}  // namespace ncs::transport
