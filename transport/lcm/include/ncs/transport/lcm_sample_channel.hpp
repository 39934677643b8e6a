// The "lcm" transport of a loop link: one LCM channel per link, one lcm-gen type per
// sample kind, sizes and finiteness checked by the translators.
#pragma once

#include <memory>
#include <string>

#include "ncs/transport/sample_channel.hpp"

namespace ncs::transport {

class LcmBus;

/// Bytes of one `kind` sample's LCM encoding with vectors of sizes a and b.
std::size_t lcm_wire_bytes(SampleKind kind, std::size_t a, std::size_t b);

/// A channel on `bus` named `channel`, carrying `kind` samples of `shape`.
std::unique_ptr<SampleChannel> open_lcm_sample_channel(LcmBus& bus, std::string channel,
                                                       SampleKind kind, SampleShape shape);

}  // namespace ncs::transport
