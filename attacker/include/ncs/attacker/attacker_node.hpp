// ncs-attacker: the Attacker between the links it sits on, in real time. As a man in the
// middle it hears the sender's upstream channel and alone forwards to the link's channel;
// as an injector it listens on the link itself and adds its spoofs beside the genuine ones.
#pragma once

#include <memory>

#include "ncs/attacker/attacker.hpp"
#include "ncs/transport/node.hpp"
#include "ncs/transport/node_main.hpp"

namespace ncs {

class AttackerNode final : public transport::Node {
 public:
  explicit AttackerNode(const transport::NodeContext& ctx);

 private:
  // One intercepted link: where genuine samples come from and where they go.
  struct Tap {
    bool sensor = true;
    std::unique_ptr<transport::SampleChannel> in, out;  // out == in when spoofing
    std::optional<std::uint64_t> last_k;  // newest sample seen: spoofs echo back to us
    std::uint64_t forwarded = 0, dropped = 0, held = 0, spoofed = 0, echoes = 0;
  };
  void on_sample(Tap& tap, const transport::WireSample& in);
  void publish_truth(const Tap& tap, std::uint64_t k, const AttackVerdict& v);

  const Scenario& s_;
  transport::EventLoop& loop_;
  transport::LcmBus& bus_;
  Attacker attacker_;
  transport::ProcessNode node_;
  Tap sensor_, actuation_;
  std::uint64_t outside_run_ = 0;
};

}  // namespace ncs
