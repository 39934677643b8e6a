// The launcher's view of DDS links: every sample a DDS link carries, republished on the
// link's LCM channel inside the launcher's own process, so its LCM subscriptions (scoring,
// latency, event log) see DDS links exactly as they see LCM ones.
#pragma once

#include <memory>
#include <vector>

#include "ncs/core/scenario.hpp"
#include "ncs/dds/sample_channel.hpp"
#include "ncs/transport/event_loop.hpp"
#include "ncs/transport/lcm_bus.hpp"

namespace ncs::dds {

/// For each loop link with transport = "dds": a DDS reader on its topic whose samples are
/// encoded as the LCM type (translators.hpp) and published on link.channel over `bus`. Keep
/// the result alive for the run. Latencies the launcher measures from sent_ns then include
/// this extra loopback hop (tens of microseconds). Empty when no link uses DDS.
std::vector<std::unique_ptr<DdsSampleChannel>> mirror_dds_links_to_lcm(const Scenario& s,
                                                                       transport::EventLoop& loop,
                                                                       transport::LcmBus& bus);

}  // namespace ncs::dds
