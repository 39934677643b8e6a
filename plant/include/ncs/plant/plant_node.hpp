// ncs-plant: the PlantSimulator on absolute real-time deadlines, its links over their transports.
#pragma once

#include "ncs/plant/plant_simulator.hpp"
#include "ncs/transport/node.hpp"
#include "ncs/transport/node_main.hpp"
#include "ncs/transport/translators.hpp"

namespace ncs {

class PlantNode final : public transport::Node {
 public:
  explicit PlantNode(const transport::NodeContext& ctx);

 private:
  void start(std::int64_t t0_ns);
  void tick(std::uint64_t missed);
  void take_sample();
  void on_actuation(const transport::WireSample& msg);

  const Scenario& s_;
  transport::EventLoop& loop_;
  transport::LcmBus& bus_;
  PlantSimulator sim_;
  transport::ProcessNode node_;
  std::unique_ptr<transport::SampleChannel> sensor_channel_, actuation_channel_;
  transport::ImpairedPublisher sensor_;
  std::int64_t t0_ns_ = 0;
  std::uint64_t deadline_misses_ = 0, samples_ = 0, early_commands_ = 0;
};

}  // namespace ncs
