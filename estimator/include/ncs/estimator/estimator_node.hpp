// ncs-estimator: the Estimator and its residual monitor, event-driven over its links.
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
  void on_sensor(const transport::WireSample& msg);
  void on_actuation(const transport::WireSample& msg);
  void on_tick();
  void publish_residual(const SampleHeader& h, double z);

  const Scenario& s_;
  transport::EventLoop& loop_;
  transport::LcmBus& bus_;
  Estimator estimator_;
  transport::ProcessNode node_;
  std::unique_ptr<transport::SampleChannel> sensor_channel_, estimate_channel_,
      actuation_channel_;
  transport::ImpairedPublisher estimate_;
  std::uint64_t outside_run_ = 0;
  std::vector<transport::DetectorState> detectors_;
  std::int64_t t0_ns_ = 0;
  std::optional<std::uint64_t> last_accepted_;
  std::uint64_t rejected_seen_ = 0;  // sensor-channel rejections already reported

};

}  // namespace ncs
