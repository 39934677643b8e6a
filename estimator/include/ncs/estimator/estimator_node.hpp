// ncs-estimator: the Estimator and its residual monitor, event-driven over LCM.
#pragma once

#include "ncs/estimator/estimator.hpp"
#include "ncs/transport/node.hpp"
#include "ncs/transport/node_main.hpp"
#include "ncs/transport/translators.hpp"

namespace ncs {

class EstimatorNode final : public transport::Node {
 public:
  explicit EstimatorNode(const transport::NodeContext& ctx);

 private:
  void on_sensor(const ncs::sensor_t& msg);
  void on_actuation(const ncs::actuation_t& msg);

  const Scenario& s_;
  transport::LcmBus& bus_;
  Estimator estimator_;
  transport::ProcessNode node_;
  transport::ImpairedPublisher estimate_;
  std::uint64_t malformed_ = 0, outside_run_ = 0;
  transport::WireSample in_;
  std::vector<transport::DetectorState> detectors_;
};

}  // namespace ncs
