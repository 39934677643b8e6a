// Whether a link's receiver authenticates every sample: the one rule the plant, the
// estimator and the attacker apply (SecOC on a CAN link; LCM and DDS links do not).
#pragma once

#include "ncs/core/scenario.hpp"

namespace ncs {

inline bool authenticates_every_sample(const LinkConfig& link) {
  return link.transport == "can" && link.can.protection == CanProtection::kSecoc;
}

}  // namespace ncs
