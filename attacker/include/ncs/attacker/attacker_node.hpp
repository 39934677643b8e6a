// ncs-attacker: the AttackerNodeCore between the links it sits on, in real time. As a man
// in the middle it hears the sender's upstream channel and alone forwards to the link's
// channel; as an injector it listens on the link itself and adds its spoofs beside the
// genuine ones.
#pragma once

#include <memory>

#include "ncs/attacker/attacker_node_core.hpp"
#include "ncs/transport/node.hpp"
#include "ncs/transport/node_main.hpp"

namespace ncs {

class AttackerNode final : public transport::Node, private AttackerNodeCore::Outputs {
 public:
  explicit AttackerNode(const transport::NodeContext& ctx);

 private:
  // One intercepted link: where genuine samples come from and where they go.
  struct Tap {
    std::unique_ptr<transport::SampleChannel> in, out;  // no out when spoofing: in is the link
    transport::SampleChannel& wire() const { return out ? *out : *in; }
  };
  void forward_sensor(const SensorSample& sample, std::int64_t at_ns, bool tampered) override;
  void forward_actuation(const ActuationSample& sample, std::int64_t at_ns, bool tampered) override;
  void report_attack(const AttackEvent& event, std::int64_t now_ns) override;
  void forward(const Tap& tap, transport::LinkMessage message, std::int64_t at_ns);
  std::int64_t plant_time() const { return clock_.plant_ns(transport::monotonic_ns()); }

  const Scenario& scenario_;
  transport::EventLoop& loop_;
  transport::LcmBus& bus_;
  AttackerNodeCore core_;
  transport::ProcessNode node_;
  Tap sensor_, actuation_;
  std::uint64_t outside_run_ = 0;
  const transport::RunClock& clock_;
  // The send time of the sample being answered: a forwarded sample keeps its sender's, so
  // the hop latency counts from where it entered the link.
  std::int64_t heard_sent_ns_ = 0;
};

}  // namespace ncs
