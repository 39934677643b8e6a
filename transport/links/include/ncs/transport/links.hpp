// The link factory above the transports: opens a loop link over the transport its scenario
// names (lcm, can, dds). Nodes and the launcher call this; no transport reaches back.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "ncs/transport/sample_channel.hpp"

namespace ncs::transport {

/// Opens `link` for `kind` over link.transport; throws std::runtime_error naming the link
/// when the transport cannot be opened (no such CAN interface, DDS domain refused, ...).
/// `channel_override`, when not empty, replaces the link's LCM channel (the attacker's
/// man-in-the-middle position moves the plant's sensor link to a channel of its own).
std::unique_ptr<SampleChannel> open_sample_channel(const LinkConfig& link, SampleKind kind,
                                                   const ChannelContext& ctx,
                                                   const std::string& channel_override = {});

/// Bytes one `kind` sample takes on `link`'s transport (a CAN frame's stuffed bits / 8, an
/// LCM datagram, a DDS sample with its RTPS framing): what its bandwidth cap counts, in
/// ncs run and in ncs sim alike. Throws like open_sample_channel for an unknown transport.
std::size_t link_wire_bytes(const LinkConfig& link, SampleKind kind, SampleShape shape);

/// Blocks until every channel this process opened on a transport with discovery (DDS)
/// has matched a peer, up to timeout_ns [ns]; returns at once when there is none. Call
/// after every channel is open and subscribed, before reporting ready. Throws
/// std::runtime_error naming the links still without a peer.
void wait_for_links(std::int64_t timeout_ns);

/// The launcher's view of links that are not LCM: for each, a receiving channel whose
/// samples are republished on the link's LCM channel over ctx.bus, so the launcher's LCM
/// subscriptions (scoring, latency, event log) see every link alike. Keep the result
/// alive for the run. A transport that carries no send time (CAN) republishes sent_ns = 0,
/// which the launcher leaves out of its latency figures.
std::vector<std::unique_ptr<SampleChannel>> mirror_links_to_lcm(const ChannelContext& ctx);

/// How long a process waits for its links' peers at start-up [ns].
inline constexpr std::int64_t kDiscoveryTimeoutNs = 10'000'000'000;

}  // namespace ncs::transport
