// The shared main() of every ncs-* process: parses --scenario/--lcm-url/--seed/--speed, loads and
// designs the scenario, builds the node and runs its event loop.
#pragma once

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string_view>

#include "ncs/core/system_design.hpp"
#include "ncs/transport/event_loop.hpp"
#include "ncs/transport/lcm_bus.hpp"
#include "ncs/transport/links.hpp"
#include "ncs/transport/run_clock.hpp"

namespace ncs::transport {

struct NodeContext {
  const Scenario& scenario;
  const SystemDesign& design;
  std::uint64_t seed;
  EventLoop& loop;
  LcmBus& bus;
  /// Plant time of the run; the node's ProcessNode starts it at START.
  RunClock& clock;
  /// `design` is the one `ncs run` handed this process (design_for_process).
  bool design_from_launcher = false;

  ChannelContext channels() const { return {scenario, loop, bus, clock.speed()}; }
};

/// A process's logic; it lives for the duration of the event loop.
class Node {
 public:
  virtual ~Node() = default;
};

using NodeFactory = std::function<std::unique_ptr<Node>(const NodeContext&)>;

/// Exit codes: 0 done, 2 bad scenario or design, 3 runtime failure (message on stderr).
int node_main(int argc, char** argv, const char* name, const NodeFactory& make);

/// The design `scenario` (read from `scenario_text`) runs with `seed`: the launcher's, when
/// it handed one (protocol.hpp, kDesignFdEnv), else solved here. Throws std::runtime_error
/// when the handed one is not a sealed memory file, is larger than any design of the model
/// (max_encoded_design_bytes), or was solved for another scenario text or seed
/// (design_codec.hpp). The variable is unset once read.
SystemDesign design_for_process(const Scenario& scenario, std::string_view scenario_text,
                                std::uint64_t seed);

/// Whether design_for_process will take the launcher's design (kDesignFdEnv is set).
bool design_handed_by_launcher();

/// Sum of decode failures over every channel the bus subscribed to.
std::int64_t decode_failures(const LcmBus& bus);

}  // namespace ncs::transport
