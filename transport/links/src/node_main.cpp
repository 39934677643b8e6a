#include "ncs/transport/node_main.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <charconv>
#include <cstdlib>
#include <iostream>
#include <optional>

#include "ncs/core/design_codec.hpp"
#include "ncs/core/sample_clock.hpp"
#include "ncs/transport/control_auth.hpp"
#include "ncs/transport/protocol.hpp"
#include "ncs/transport/sealed_memory_file.hpp"

namespace ncs::transport {

std::int64_t decode_failures(const LcmBus& bus) {
  std::int64_t total = 0;
  for (const auto& [channel, c] : bus.all_counters())
    total += static_cast<std::int64_t>(c.decode_failures);
  return total;
}

bool design_handed_by_launcher() { return std::getenv(kDesignFdEnv) != nullptr; }

SystemDesign design_for_process(const Scenario& scenario, std::string_view scenario_text,
                                std::uint64_t seed) {
  const char* fd_text = std::getenv(kDesignFdEnv);
  if (fd_text == nullptr) return design_system(scenario);
  // Taken once: a second call must not read whatever descriptor has that number by then.
  const std::string digits(fd_text);
  ::unsetenv(kDesignFdEnv);
  int fd = -1;
  const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), fd);
  if (ec != std::errc{} || end != digits.data() + digits.size() || fd < 0)
    throw std::runtime_error(fmt::format("{}={}: not a descriptor number", kDesignFdEnv, digits));
  const FileDescriptor file(fd);  // read once; the process keeps no descriptor it does not use
  const std::string what = fmt::format("the launcher's design ({}={})", kDesignFdEnv, fd);
  const std::string bytes = read_sealed_memory_file(
      file.get(), max_encoded_design_bytes(scenario, scenario_text.size()), what);
  return decode_design(bytes, scenario_text, seed, scenario, what);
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
  std::uint64_t run_seed = 0;  // --seed, else the scenario's
  const bool from_launcher = design_handed_by_launcher();
  RunClock clock;
  try {
    const std::string text = read_scenario_text(scenario_path);
    s = load_scenario_string(text, scenario_path);
    run_seed = seed.value_or(s.seed);
    use_run_seed(s, run_seed);  // as ncs sim --seed runs it
    d = design_for_process(s, text, run_seed);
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
    const NodeContext ctx{s, d, run_seed, loop, bus, clock, from_launcher};
    const auto node = make(ctx);
    loop.run();
    return 0;
  } catch (const std::exception& e) {
    std::cerr << prog << ": " << e.what() << '\n';
    return 3;
  }
}

}  // namespace ncs::transport
