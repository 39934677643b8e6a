// ncs-controller: the ControllerNodeCore over its links, in real time.
#pragma once

#include <memory>
#include <ncs/residual_t.hpp>

#include "ncs/controller/controller_node_core.hpp"
#include "ncs/transport/node.hpp"
#include "ncs/transport/node_main.hpp"

namespace ncs {

class ControllerNode final : public transport::Node, private ControllerNodeCore::Outputs {
 public:
  explicit ControllerNode(const transport::NodeContext& ctx);

 private:
  void send_command(const ActuationSample& command, std::int64_t now_ns) override;
  bool on_residual(const ncs::residual_t& msg);  // false: malformed
  std::int64_t plant_time() const { return clock_.plant_ns(transport::monotonic_ns()); }

  const Scenario& scenario_;
  transport::LcmBus& bus_;
  ControllerNodeCore core_;
  transport::ProcessNode node_;
  std::unique_ptr<transport::SampleChannel> estimate_channel_, actuation_channel_;
  transport::ImpairedPublisher actuation_;
  const transport::RunClock& clock_;
  std::uint64_t outside_run_ = 0, malformed_residuals_ = 0;
};

}  // namespace ncs
