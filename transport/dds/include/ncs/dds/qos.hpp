// A link's DDS QoS: the scenario's [links.NAME.dds] keys mapped onto Cyclone QoS policies.
#pragma once

#include <cstdint>
#include <string>

#include "ncs/core/scenario.hpp"
#include "ncs/dds/entity.hpp"

namespace ncs::dds {

enum class Reliability { kBestEffort, kReliable };

/// The policies one link's writer and reader share (so they always match).
struct LinkQos {
  Reliability reliability = Reliability::kBestEffort;
  int history_depth = 1;         ///< KEEP_LAST depth
  std::int64_t deadline_ns = 0;  ///< DEADLINE period [ns]; 0: infinite (none)
  std::string partition;         ///< "": the default partition
};

/// From the scenario; throws std::invalid_argument naming the link for values the scenario
/// parser would have refused (a hand-built LinkConfig).
LinkQos link_qos(const LinkConfig& link);

/// dds_qos_t for the link's endpoints: reliability (reliable blocks a writer at most 100 ms),
/// KEEP_LAST history of the depth, VOLATILE durability (a late joiner wants no stale
/// samples), the deadline, the partition, and ignore-local so a process never hears its
/// own writer (LCM would loop it back; a loop link has one sender and one receiver process),
/// and the XCDR1 data representation only (writers encode XCDR1; readers match no writer
/// announcing XCDR2, which does not stop a forged XCDR2 sample: docs/fuzzing.md).
QosPtr endpoint_qos(const LinkQos& qos);

}  // namespace ncs::dds
