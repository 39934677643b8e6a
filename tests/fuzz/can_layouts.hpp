// The CAN links the can_decoder fuzz target decodes, shared with the corpus generator: the
// id blocks msgs/ncs.dbc describes (dbc_links() of the built-in cart-pole: every link,
// classic and FD) under each protection, plus a wide estimate (30 states: 16 classic
// frames, 3 FD frames) so multi-frame FD reassembly is reached too.
#pragma once

#include <cstdint>
#include <optional>
#include <vector>

#include "ncs/can/codec.hpp"
#include "ncs/can/dbc.hpp"
#include "ncs/core/sample_clock.hpp"
#include "ncs/core/scenario.hpp"

namespace ncs::fuzz {

struct CanFuzzLink {
  can::LinkLayout layout;
  std::optional<can::AesKey> key;  ///< protection secoc only
};

/// The SecOC key of every fuzzed link (a fixed test key: the target forges nothing, it
/// checks what the decoder does with what arrives).
inline can::AesKey can_fuzz_key() {
  can::AesKey key{};
  for (std::size_t i = 0; i < key.size(); ++i) key[i] = static_cast<std::uint8_t>(0xA0 + i);
  return key;
}

/// Sample period of the built-in scenario [ns]: the decoder's t_ns = k * period.
inline std::int64_t can_fuzz_period_ns() { return period_ns_of(default_scenario().plant.Ts); }

/// Every fuzzed link; the input's first byte picks one (modulo the count).
inline const std::vector<CanFuzzLink>& can_fuzz_links() {
  static const std::vector<CanFuzzLink> links = [] {
    const Scenario scenario = default_scenario();
    std::vector<CanFuzzLink> out;
    const auto add = [&](CanLinkConfig config, transport::SampleKind kind,
                         transport::SampleShape shape) {
      for (const CanProtection p :
           {CanProtection::kNone, CanProtection::kE2e, CanProtection::kSecoc}) {
        config.protection = p;
        out.push_back({can::LinkLayout(config, kind, shape),
                       p == CanProtection::kSecoc ? std::optional(can_fuzz_key()) : std::nullopt});
      }
    };
    const transport::SampleShape shape{scenario.model->n(), scenario.model->m(),
                                       scenario.model->p()};
    for (const can::DbcLink& link : can::dbc_links(scenario)) add(link.config, link.kind, shape);
    for (const bool fd : {false, true}) {
      CanLinkConfig wide;
      wide.fd = fd;
      wide.base_id = 0x300;
      wide.data_id = 0x300;
      add(wide, transport::SampleKind::kEstimate, transport::SampleShape{30, 1, 1});
    }
    return out;
  }();
  return links;
}

}  // namespace ncs::fuzz
