#include "ncs/dds/qos.hpp"

#include <fmt/format.h>

#include <cmath>
#include <stdexcept>

namespace ncs::dds {

LinkQos link_qos(const LinkConfig& link) {
  const DdsLinkConfig& d = link.dds;
  LinkQos q;
  if (d.reliability == "reliable") {
    q.reliability = Reliability::kReliable;
  } else if (d.reliability == "best_effort" || d.reliability.empty()) {
    const bool loop_link =
        link.name == "sensor" || link.name == "estimate" || link.name == "actuation";
    q.reliability =
        d.reliability.empty() && !loop_link ? Reliability::kReliable : Reliability::kBestEffort;
  } else {
    throw std::invalid_argument(fmt::format(
        "link {}: dds.reliability '{}' is not best_effort or reliable", link.name, d.reliability));
  }
  if (d.history_depth < 1)
    throw std::invalid_argument(
        fmt::format("link {}: dds.history_depth {} must be >= 1", link.name, d.history_depth));
  q.history_depth = d.history_depth;
  if (!(d.deadline_s >= 0.0) || !std::isfinite(d.deadline_s))
    throw std::invalid_argument(
        fmt::format("link {}: dds.deadline_s {} must be >= 0", link.name, d.deadline_s));
  q.deadline_ns = static_cast<std::int64_t>(std::llround(d.deadline_s * 1e9));
  q.partition = d.partition;
  return q;
}

QosPtr endpoint_qos(const LinkQos& q) {
  QosPtr qos = make_qos();
  dds_qset_reliability(qos.get(),
                       q.reliability == Reliability::kReliable ? DDS_RELIABILITY_RELIABLE
                                                               : DDS_RELIABILITY_BEST_EFFORT,
                       DDS_MSECS(100));
  dds_qset_history(qos.get(), DDS_HISTORY_KEEP_LAST, q.history_depth);
  dds_qset_durability(qos.get(), DDS_DURABILITY_VOLATILE);
  dds_qset_deadline(qos.get(), q.deadline_ns > 0 ? q.deadline_ns : DDS_INFINITY);
  if (!q.partition.empty()) dds_qset_partition1(qos.get(), q.partition.c_str());
  dds_qset_ignorelocal(qos.get(), DDS_IGNORELOCAL_PARTICIPANT);
  // XCDR1 only, the encoding the dds_sample fuzz target covers. A writer then never sends
  // XCDR2 and a reader never matches a writer that announces it. It is not a filter on what
  // arrives: Cyclone 0.10.2 checks a sample's encapsulation against nothing but the type, so
  // a forged XCDR2 payload still reaches its normalizer (docs/fuzzing.md, "Findings").
  const dds_data_representation_id_t xcdr1[] = {DDS_DATA_REPRESENTATION_XCDR1};
  dds_qset_data_representation(qos.get(), 1, xcdr1);
  return qos;
}

}  // namespace ncs::dds
