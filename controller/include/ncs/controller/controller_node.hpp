// ncs-controller: state feedback on each estimate that arrives, commands over the actuation link.
#pragma once

#include "ncs/controller/state_feedback.hpp"
#include "ncs/transport/node.hpp"
#include "ncs/transport/node_main.hpp"
#include "ncs/transport/translators.hpp"

namespace ncs {

class ControllerNode final : public transport::Node {
 public:
  explicit ControllerNode(const transport::NodeContext& ctx);

 private:
  void on_estimate(const transport::WireSample& msg);
  void on_residual(const ncs::residual_t& msg);

  const Scenario& s_;
  transport::LcmBus& bus_;
  StateFeedbackController controller_;
  transport::ProcessNode node_;
  std::unique_ptr<transport::SampleChannel> estimate_channel_, actuation_channel_;
  transport::ImpairedPublisher actuation_;
  std::uint64_t estimates_ = 0, outside_run_ = 0;
};

}  // namespace ncs
