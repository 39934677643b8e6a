#include "ncs/dds/lcm_mirror.hpp"

#include "ncs/transport/translators.hpp"

namespace ncs::dds {

std::vector<std::unique_ptr<DdsSampleChannel>> mirror_dds_links_to_lcm(const Scenario& s,
                                                                       transport::EventLoop& loop,
                                                                       transport::LcmBus& bus) {
  std::vector<std::unique_ptr<DdsSampleChannel>> mirrors;
  const SampleShape shape{s.model->n(), s.model->m(), s.model->p()};
  struct Link {
    const LinkConfig* link;
    SampleKind kind;
  };
  for (const Link l :
       {Link{&s.links.sensor, SampleKind::kSensor}, Link{&s.links.estimate, SampleKind::kEstimate},
        Link{&s.links.actuation, SampleKind::kActuation}}) {
    if (l.link->transport != "dds") continue;
    // The launcher observes, it does not control: it keeps every sample of a backlog.
    LinkConfig observer = *l.link;
    observer.dds.history_depth = DdsSampleChannel::kReaderBacklog;
    auto channel = open_dds_sample_channel(observer, l.kind, shape, loop);
    const std::string lcm_channel = l.link->channel;
    channel->subscribe([&bus, lcm_channel](const transport::LinkMessage& w) {
      std::visit(
          [&](const auto& sample) {
            bus.publish(lcm_channel, transport::to_wire(sample, w.sent_ns));
          },
          w.sample);
    });
    mirrors.push_back(std::move(channel));
  }
  return mirrors;
}

}  // namespace ncs::dds
