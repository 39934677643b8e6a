// The system design as bytes: `ncs run` solves it once and hands it to its processes.
#pragma once

#include <cstddef>
#include <cstdint>
#include <stdexcept>
#include <string>
#include <string_view>

#include "ncs/core/system_design.hpp"

namespace ncs {

/// What decode_design refuses: the message names the source and the field, and where the
/// bytes themselves are wrong, the byte offset.
class DesignDecodeError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Every field of `design`, doubles bit for bit in this host's byte order (the bytes never
/// leave the host), after a header that ties them to the scenario text and the seed they
/// were solved for.
std::string encode_design(const SystemDesign& design, std::string_view scenario_text,
                          std::uint64_t seed);

/// The most bytes encode_design writes for a design of `scenario`'s model after a scenario
/// text of `text_size` bytes: a bound from the model's sizes, about four times the largest
/// (the joint loop's stationary covariances, (2n + m)² each, dominate).
std::size_t max_encoded_design_bytes(const Scenario& scenario, std::size_t text_size);

/// The design encode_design wrote, for `scenario` read from `scenario_text` and run with
/// `seed`. Throws DesignDecodeError, naming `source`, for bytes made for another scenario
/// text or seed, truncated or trailing bytes, an absurd size or flag, or matrices whose
/// sizes do not fit the scenario's model, a NaN or an infinity where the processes compute,
/// or a known delay other than the scenario's; allocates no more than the bytes hold.
SystemDesign decode_design(std::string_view bytes, std::string_view scenario_text,
                           std::uint64_t seed, const Scenario& scenario, std::string_view source);

}  // namespace ncs
