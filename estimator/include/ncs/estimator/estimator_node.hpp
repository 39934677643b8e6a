// ncs-estimator: the EstimatorNodeCore over its links, in real time.
#pragma once

#include <memory>
#include <optional>

#include "ncs/estimator/estimator_node_core.hpp"
#include "ncs/transport/node.hpp"
#include "ncs/transport/node_main.hpp"

namespace ncs {

class EstimatorNode final : public transport::Node, private EstimatorNodeCore::Outputs {
 public:
  explicit EstimatorNode(const transport::NodeContext& ctx);

 private:
  void send_estimate(const EstimateSample& estimate, std::int64_t now_ns) override;
  void publish_residual(const ResidualReport& report, std::int64_t now_ns) override;
  void publish_filter_step(const FilterStep& step, std::int64_t now_ns) override;
  void on_sensor(const SensorSample& sample);
  /// Plant time of a CLOCK_MONOTONIC instant [ns].
  std::int64_t plant_time(std::int64_t monotonic) const { return clock_.plant_ns(monotonic); }

  const Scenario& scenario_;
  transport::EventLoop& loop_;
  transport::LcmBus& bus_;
  EstimatorNodeCore core_;
  transport::ProcessNode node_;
  std::unique_ptr<transport::SampleChannel> sensor_channel_, estimate_channel_, actuation_channel_;
  transport::ImpairedPublisher estimate_;
  const transport::RunClock& clock_;
  std::uint64_t outside_run_ = 0;
  std::uint64_t rejected_seen_ = 0;  // sensor-channel rejections already reported
};

}  // namespace ncs
