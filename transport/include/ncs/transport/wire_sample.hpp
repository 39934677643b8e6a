// The sample every transport carries between components: a header and its vectors, in the
// model's units. No wire type appears here; each transport translates to its own.
#pragma once

#include <cstdint>

#include "ncs/core/types.hpp"

namespace ncs::transport {

/// A vector-valued sample with its header, as carried by sensor/estimate/actuation/truth.
struct WireSample {
  SampleHeader header;
  Vector a;                  ///< y (sensor), x̂ (estimate), u (actuation), x (truth)
  Vector b;                  ///< u_applied (sensor, truth); empty otherwise
  std::int64_t sent_ns = 0;  ///< CLOCK_MONOTONIC when it entered its link [ns]
};

}  // namespace ncs::transport
