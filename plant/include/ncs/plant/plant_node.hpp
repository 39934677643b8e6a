// ncs-plant: the PlantNodeCore on absolute real-time deadlines, its links over their transports.
#pragma once

#include <memory>

#include "ncs/core/latency_recorder.hpp"
#include "ncs/plant/plant_node_core.hpp"
#include "ncs/transport/node.hpp"
#include "ncs/transport/node_main.hpp"

namespace ncs {

class PlantNode final : public transport::Node, private PlantNodeCore::Outputs {
 public:
  explicit PlantNode(const transport::NodeContext& ctx);

 private:
  void send_sensor(const SensorSample& sample, std::int64_t now_ns) override;
  void publish_truth(const TruthSample& truth, std::int64_t now_ns) override;
  void start();
  void tick(std::uint64_t missed);
  void on_actuation(const ActuationSample& command);

  const Scenario& scenario_;
  transport::EventLoop& loop_;
  transport::LcmBus& bus_;
  PlantNodeCore core_;
  transport::ProcessNode node_;
  std::unique_ptr<transport::SampleChannel> sensor_channel_, actuation_channel_;
  transport::ImpairedPublisher sensor_;
  const transport::RunClock& clock_;
  std::uint64_t deadline_misses_ = 0, early_commands_ = 0;
  std::uint64_t rejected_seen_ = 0;  // actuation-channel rejections already flagged
  // From sample k's instant to this process applying its command, wall time [ns]: stamped
  // where the loop closes, so no observer's wake-ups are inside it.
  LatencyRecorder end_to_end_;
};

}  // namespace ncs
