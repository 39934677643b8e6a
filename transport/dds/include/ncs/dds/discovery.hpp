// Start-up synchronisation on DDS discovery: wait, on matched-status events and with a
// timeout, until endpoints have found their peers, instead of sleeping a fixed time.
#pragma once

#include <dds/dds.h>

#include <cstdint>
#include <string_view>

namespace ncs::dds {

/// Blocks until `writer` has at least `count` matched readers (publication-matched status,
/// woken by a waitset) or `timeout_ns` [ns] passed. Returns whether it got there. Throws
/// DdsError naming `what` when a dds_* call fails.
bool wait_for_matched_readers(dds_entity_t writer, std::uint32_t count, std::int64_t timeout_ns,
                              std::string_view what);
/// The same for a reader and its matched writers (subscription-matched status).
bool wait_for_matched_writers(dds_entity_t reader, std::uint32_t count, std::int64_t timeout_ns,
                              std::string_view what);

/// Current matched counts (publication/subscription matched status, current_count).
std::uint32_t matched_readers(dds_entity_t writer, std::string_view what);
std::uint32_t matched_writers(dds_entity_t reader, std::string_view what);

}  // namespace ncs::dds
